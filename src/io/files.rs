//! The one way memscal writes a file: beside the target, synced, then renamed over it. A write
//! that fails (disk full, a file-size limit, a bug half-way) leaves the old file as it was and no
//! temporary file behind; a reader never sees half a file. Also: refusing to write over an input.

use std::fs::File;
use std::io::{self, BufWriter, Write};
use std::path::{Path, PathBuf};

/// Write `path` whole from what `fill` writes, atomically: the old file (if any) stays until the
/// new one is complete and synced. `fill` gets a buffered writer; its error aborts the write.
pub fn write_with<F>(path: &Path, fill: F) -> io::Result<()>
where
    F: FnOnce(&mut BufWriter<&File>) -> io::Result<()>,
{
    let dir = parent_dir(path);
    let name = path
        .file_name()
        .ok_or_else(|| io::Error::new(io::ErrorKind::InvalidInput, "not a file name"))?;
    // A dot-name beside the target: the rename stays on one file system, and a crash leaves
    // only a hidden `.NAME.*.tmp` that nothing reads.
    let mut prefix = std::ffi::OsString::from(".");
    prefix.push(name);
    prefix.push(".");
    if !dir.is_dir() {
        let why = format!("the folder {} does not exist", dir.display());
        return Err(io::Error::new(io::ErrorKind::NotFound, why));
    }
    let tmp = tempfile::Builder::new()
        .prefix(&prefix)
        .suffix(".tmp")
        .tempfile_in(&dir)?;
    {
        let mut w = BufWriter::with_capacity(1 << 20, tmp.as_file());
        fill(&mut w)?;
        w.flush()?;
    }
    keep_permissions(path, tmp.as_file())?;
    tmp.as_file().sync_all()?;
    // On failure the temporary file is removed by its guard; the target is untouched.
    tmp.persist(path).map_err(|e| e.error)?;
    // The rename itself is durable only once the folder is synced.
    if let Ok(d) = File::open(&dir) {
        let _ = d.sync_all();
    }
    Ok(())
}

/// Write `path` whole from `bytes`, atomically (see [`write_with`]).
pub fn write_bytes(path: &Path, bytes: &[u8]) -> io::Result<()> {
    write_with(path, |w| w.write_all(bytes))
}

/// A new file that must not exist yet (a recording): never truncates what is there.
pub fn create_new(path: &Path) -> io::Result<File> {
    std::fs::OpenOptions::new()
        .write(true)
        .create_new(true)
        .open(path)
}

fn parent_dir(path: &Path) -> PathBuf {
    match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    }
}

/// A replaced file keeps its mode; a new one gets the usual 0644 (the temporary file is 0600).
fn keep_permissions(path: &Path, file: &File) -> io::Result<()> {
    use std::os::unix::fs::PermissionsExt;
    let mode = std::fs::metadata(path)
        .map(|m| m.permissions().mode())
        .unwrap_or(0o644);
    file.set_permissions(std::fs::Permissions::from_mode(mode))
}

/// Whether two paths name the same existing file (also through links and `..`).
pub fn same_file(a: &Path, b: &Path) -> bool {
    use std::os::unix::fs::MetadataExt;
    match (std::fs::metadata(a), std::fs::metadata(b)) {
        (Ok(x), Ok(y)) => x.dev() == y.dev() && x.ino() == y.ino(),
        // A file not there yet is the same as another only by its spelled-out location.
        _ => absolute(a).is_some_and(|x| absolute(b).is_some_and(|y| x == y)),
    }
}

/// The path with its folder resolved (the file itself may not exist yet).
fn absolute(p: &Path) -> Option<PathBuf> {
    let dir = std::fs::canonicalize(parent_dir(p)).ok()?;
    Some(dir.join(p.file_name()?))
}

/// Two roles given the same file: an output that would replace an input, or two outputs.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{output_role} {output} is the same file as {other_role} {other}: nothing written")]
pub struct SamePath {
    /// What the output is for, e.g. `--out`.
    pub output_role: String,
    /// The output as given.
    pub output: String,
    /// What the other path is for, e.g. `the recording` or `--save-segments`.
    pub other_role: String,
    /// The other path as given.
    pub other: String,
}

/// Refuse before anything is opened for writing: every output against every input, and the
/// outputs against each other. Each path comes with the role it plays, for the message.
pub fn check_distinct(inputs: &[(&str, &Path)], outputs: &[(&str, &Path)]) -> Result<(), SamePath> {
    for (i, (out_role, out)) in outputs.iter().enumerate() {
        let others = inputs.iter().chain(&outputs[..i]);
        if let Some((role, other)) = others.into_iter().find(|(_, p)| same_file(out, p)) {
            return Err(SamePath {
                output_role: out_role.to_string(),
                output: out.display().to_string(),
                other_role: role.to_string(),
                other: other.display().to_string(),
            });
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn replaces_whole_and_keeps_old_on_failure() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("cal.json");
        write_bytes(&p, b"old").unwrap();
        let err = write_with(&p, |w| {
            w.write_all(b"half")?;
            Err(io::Error::other("disk full"))
        });
        assert!(err.is_err());
        assert_eq!(std::fs::read(&p).unwrap(), b"old");
        let names: Vec<_> = std::fs::read_dir(dir.path()).unwrap().collect();
        assert_eq!(names.len(), 1, "no temporary file is left");
        write_bytes(&p, b"new").unwrap();
        assert_eq!(std::fs::read(&p).unwrap(), b"new");
    }

    #[test]
    fn same_file_through_a_link_and_dots() {
        let dir = tempfile::tempdir().unwrap();
        let a = dir.path().join("a.csv");
        std::fs::write(&a, "x").unwrap();
        let link = dir.path().join("l.csv");
        std::os::unix::fs::symlink(&a, &link).unwrap();
        let dotted = dir.path().join(".").join("sub").join("..").join("a.csv");
        std::fs::create_dir(dir.path().join("sub")).unwrap();
        assert!(same_file(&a, &link));
        assert!(same_file(&a, &dotted));
        let new = dir.path().join("new.json");
        assert!(!same_file(&a, &new));
        assert!(same_file(&new, &dir.path().join("sub/../new.json")));
        let e = check_distinct(&[("the recording", &a)], &[("--out", &link)]).unwrap_err();
        assert_eq!(e.other_role, "the recording");
        let e = check_distinct(&[], &[("--out", &new), ("--save-segments", &new)]).unwrap_err();
        assert_eq!(e.output_role, "--save-segments");
    }

    #[test]
    fn create_new_refuses_an_existing_file() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("rec.csv");
        std::fs::write(&p, "keep me").unwrap();
        assert!(create_new(&p).is_err());
        assert_eq!(std::fs::read(&p).unwrap(), b"keep me");
    }
}
