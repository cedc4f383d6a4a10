//! Crash-safe recording: everything received, appended in the recording format (plus the
//! device's own time in `device_t_s`), synced at least once a second by a writer thread of its
//! own, so a crash or an unplug loses at most a second and the reader never waits. Only whole
//! lines reach the file: each batch is formatted first and written at once, and a write that
//! fails (a full disk) is cut back to the last whole line and stops the recording, which the
//! capture sees at once ([`Recorder::failure`]).

use super::reader::Batch;
use super::recording::CsvWriter;
use crossbeam_channel::{bounded, Receiver, Sender};
use std::fs::File;
use std::io::Write;
use std::path::Path;
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// What the file holds so far, kept by the writer thread.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Written {
    /// Samples in the file, each a whole line.
    pub samples: u64,
    /// The time of the first of them, s (NaN before the first).
    pub first_t_s: f64,
    /// The time of the last of them, s (NaN before the first).
    pub last_t_s: f64,
    /// Why the recording stopped, when a write failed (the file keeps its whole lines).
    pub failure: Option<String>,
}

impl Written {
    /// Seconds of data in the file.
    pub fn seconds(&self) -> f64 {
        if self.samples == 0 {
            0.0
        } else {
            self.last_t_s - self.first_t_s
        }
    }
}

/// The writer of one recording, fed batches by the reader's consumer.
pub struct Recorder {
    tx: Option<Sender<Batch>>,
    handle: Option<JoinHandle<std::io::Result<u64>>>,
    dropped: u64,
    written: Arc<Mutex<Written>>,
}

const SYNC_EVERY: Duration = Duration::from_millis(500);

/// The columns of a recording.
enum Layout {
    /// `temp_c`, `device_t_s`.
    DeviceTime,
    /// `temp_c`, `device_t_s`, the table's rate (and whether it is the one commanded).
    Table(bool),
    /// `temp_c`, `mx,my,mz`.
    Mag,
}

/// What a recording's file holds, seen from another thread than its writer's.
#[derive(Clone)]
pub struct Watch {
    written: Arc<Mutex<Written>>,
}

impl Watch {
    /// Wait until the file holds `n` samples, at most `timeout`: what it holds then (its
    /// `failure` says why it stopped short, when it did).
    pub fn wait_for(&self, n: u64, timeout: Duration) -> Written {
        let until = Instant::now() + timeout;
        loop {
            let now = self.written.lock().map(|w| w.clone()).unwrap_or_default();
            if now.samples >= n || now.failure.is_some() || Instant::now() >= until {
                return now;
            }
            std::thread::sleep(Duration::from_millis(2));
        }
    }
}

impl Recorder {
    /// Start a new recording at `path`; an existing file is refused, never truncated (it may be
    /// the only copy of an earlier unit's data).
    pub fn create(path: &Path) -> std::io::Result<Recorder> {
        Recorder::create_as(path, None)
    }

    /// Start a new recording of a run driven by a rate table: the batches' `table_dps` is written
    /// after `device_t_s`, marked `table_commanded` when `commanded` (a table that reports no
    /// measured rate). An existing file is refused, as by [`Recorder::create`].
    pub fn create_with_table(path: &Path, commanded: bool) -> std::io::Result<Recorder> {
        Recorder::create_as(path, Some(commanded))
    }

    /// Start a new recording that keeps every channel of a sample: `temp_c` and the
    /// magnetometer's `mx,my,mz` (empty where the unit sends none), with no device time. What
    /// the wizard records, and reads back for its fits: every number reads back as it was.
    /// An existing file is refused, as by [`Recorder::create`].
    pub fn create_with_mag(path: &Path) -> std::io::Result<Recorder> {
        Recorder::create_in(path, Layout::Mag)
    }

    fn create_as(path: &Path, table: Option<bool>) -> std::io::Result<Recorder> {
        Recorder::create_in(
            path,
            match table {
                Some(commanded) => Layout::Table(commanded),
                None => Layout::DeviceTime,
            },
        )
    }

    fn create_in(path: &Path, layout: Layout) -> std::io::Result<Recorder> {
        let file = super::files::create_new(path).map_err(|e| {
            if e.kind() == std::io::ErrorKind::AlreadyExists {
                std::io::Error::new(
                    e.kind(),
                    "already exists, and a recording is never replaced: give a new name",
                )
            } else {
                e
            }
        })?;
        let buf = Vec::with_capacity(1 << 16);
        let writer = match layout {
            Layout::Table(commanded) => CsvWriter::live_with_table(buf, true, commanded)?,
            Layout::DeviceTime => CsvWriter::with_device_time(buf, true)?,
            Layout::Mag => CsvWriter::with_mag(buf, true)?,
        };
        // 6000 batches of 10 ms: a minute of slack for a slow disk.
        let (tx, rx) = bounded(6000);
        let written = Arc::new(Mutex::new(Written {
            first_t_s: f64::NAN,
            last_t_s: f64::NAN,
            ..Written::default()
        }));
        let shared = written.clone();
        let handle = std::thread::Builder::new()
            .name(format!("recorder {}", path.display()))
            .spawn(move || write_loop(file, writer, rx, &shared))?;
        Ok(Recorder {
            tx: Some(tx),
            handle: Some(handle),
            dropped: 0,
            written,
        })
    }

    /// Queue a batch for the file; never blocks. False (and counted) when the writer is behind
    /// or has stopped.
    pub fn record(&mut self, batch: &Batch) -> bool {
        let ok = self
            .tx
            .as_ref()
            .is_some_and(|tx| tx.try_send(batch.clone()).is_ok());
        if !ok {
            self.dropped += 1;
        }
        ok
    }

    /// Batches not queued because the writer was behind (a minute of slack used up) or had
    /// stopped: their samples are not in the file.
    pub fn dropped(&self) -> u64 {
        self.dropped
    }

    /// What the file holds now.
    pub fn written(&self) -> Written {
        self.written.lock().map(|w| w.clone()).unwrap_or_default()
    }

    /// A handle on what the file holds, for another thread that reads the file back
    /// ([`Watch::wait_for`]).
    pub fn watch(&self) -> Watch {
        Watch {
            written: self.written.clone(),
        }
    }

    /// Why the recording stopped, once a write has failed: the capture must stop too.
    pub fn failure(&self) -> Option<String> {
        self.written().failure
    }

    /// Write what is queued, sync, and return the number of samples in the file.
    pub fn finish(mut self) -> std::io::Result<u64> {
        self.tx.take();
        match self.handle.take() {
            Some(h) => h
                .join()
                .unwrap_or_else(|_| Err(std::io::Error::other("the recorder thread panicked"))),
            None => Ok(0),
        }
    }
}

impl Drop for Recorder {
    fn drop(&mut self) {
        self.tx.take();
        if let Some(h) = self.handle.take() {
            let _ = h.join();
        }
    }
}

/// The file and how much of it is whole lines.
struct Sink {
    file: File,
    whole: u64,
}

impl Sink {
    /// Append whole lines; on failure cut the file back to its last whole line.
    fn append(&mut self, bytes: &[u8]) -> std::io::Result<()> {
        match self.file.write_all(bytes) {
            Ok(()) => {
                self.whole += bytes.len() as u64;
                Ok(())
            }
            Err(e) => {
                let _ = self.file.set_len(self.whole);
                let _ = self.file.sync_all();
                Err(e)
            }
        }
    }
}

fn write_loop(
    file: File,
    mut w: CsvWriter<Vec<u8>>,
    rx: Receiver<Batch>,
    written: &Mutex<Written>,
) -> std::io::Result<u64> {
    let mut sink = Sink { file, whole: 0 };
    let result = fill(&mut sink, &mut w, &rx, written);
    if let Err(e) = &result {
        if let Ok(mut s) = written.lock() {
            s.failure = Some(e.to_string());
        }
    }
    result
}

fn fill(
    sink: &mut Sink,
    w: &mut CsvWriter<Vec<u8>>,
    rx: &Receiver<Batch>,
    written: &Mutex<Written>,
) -> std::io::Result<u64> {
    let mut n = 0u64;
    let mut last_sync = Instant::now();
    // The header first, so even an empty recording reads.
    sink.append(&std::mem::take(w.get_mut()))?;
    loop {
        let open = match rx.recv_timeout(SYNC_EVERY) {
            Ok(batch) => {
                for (k, (s, d)) in batch
                    .samples
                    .readings()
                    .zip(&batch.device_time_s)
                    .enumerate()
                {
                    let table = batch.table_dps.get(k).copied().unwrap_or(f64::NAN);
                    w.write_live(&s, *d, table)?;
                }
                sink.append(w.get_mut())?;
                w.get_mut().clear();
                let k = batch.samples.len().min(batch.device_time_s.len());
                n += k as u64;
                if let (Ok(mut s), true) = (written.lock(), k > 0) {
                    if s.samples == 0 {
                        s.first_t_s = batch.samples[0].t_s;
                    }
                    s.samples = n;
                    s.last_t_s = batch.samples[k - 1].t_s;
                }
                true
            }
            Err(crossbeam_channel::RecvTimeoutError::Timeout) => true,
            Err(crossbeam_channel::RecvTimeoutError::Disconnected) => false,
        };
        if !open || last_sync.elapsed() >= SYNC_EVERY {
            sink.file.sync_data()?;
            last_sync = Instant::now();
        }
        if !open {
            return Ok(n);
        }
    }
}
