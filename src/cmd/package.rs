//! What the Debian package carries besides the binary, made from the command line itself: the
//! man pages (`clap_mangen`) and the shell completions (`clap_complete`). Hidden subcommands
//! (`memscal manpage DIR`, `memscal completions SHELL`); `packaging/generate.sh` runs them.

use super::Failure;
use std::path::Path;

/// Write `memscal.1` and a page per subcommand (`memscal-calibrate.1`, `memscal-device-write.1`)
/// into `dir`, made if missing; hidden subcommands have none.
pub fn manpages(cli: clap::Command, dir: &Path) -> Result<(), Failure> {
    std::fs::create_dir_all(dir).map_err(|e| fail(dir, e))?;
    let mut cli = cli.disable_help_subcommand(true);
    // Built, every subcommand knows its display name ("memscal-device-write").
    cli.build();
    page(&cli, dir)
}

fn fail(p: &Path, e: std::io::Error) -> Failure {
    Failure::error(format!("{}: {e}", p.display()))
}

/// One command's page, then its subcommands'.
fn page(cmd: &clap::Command, dir: &Path) -> Result<(), Failure> {
    for sub in cmd.get_subcommands().filter(|s| !s.is_hide_set()) {
        page(sub, dir)?;
    }
    let name = cmd.get_display_name().unwrap_or_else(|| cmd.get_name());
    let path = dir.join(format!("{name}.1"));
    let mut roff = Vec::new();
    clap_mangen::Man::new(cmd.clone())
        .render(&mut roff)
        .map_err(|e| fail(&path, e))?;
    crate::io::files::write_bytes(&path, &roff).map_err(|e| fail(&path, e))
}

/// The completion script of `shell` on standard output.
pub fn completions(mut cli: clap::Command, shell: clap_complete::Shell) -> Result<(), Failure> {
    clap_complete::generate(shell, &mut cli, "memscal", &mut std::io::stdout());
    Ok(())
}
