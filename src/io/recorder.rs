//! Crash-safe recording: everything received, appended in the recording format (plus the
//! device's own time in `device_t_s`), flushed and synced at least once a second by a writer
//! thread of its own, so a crash or an unplug loses at most a second and the reader never waits.

use super::reader::Batch;
use super::recording::CsvWriter;
use crossbeam_channel::{bounded, Receiver, Sender};
use std::fs::File;
use std::io::BufWriter;
use std::path::Path;
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// The writer of one recording, fed batches by the reader's consumer.
pub struct Recorder {
    tx: Option<Sender<Batch>>,
    handle: Option<JoinHandle<std::io::Result<u64>>>,
    dropped: u64,
}

const SYNC_EVERY: Duration = Duration::from_millis(500);

impl Recorder {
    /// Start a new recording at `path`; an existing file is refused, never truncated (it may be
    /// the only copy of an earlier unit's data).
    pub fn create(path: &Path) -> std::io::Result<Recorder> {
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
        let writer = CsvWriter::with_device_time(BufWriter::with_capacity(1 << 16, file), true)?;
        // 6000 batches of 10 ms: a minute of slack for a slow disk.
        let (tx, rx) = bounded(6000);
        let handle = std::thread::Builder::new()
            .name(format!("recorder {}", path.display()))
            .spawn(move || write_loop(writer, rx))?;
        Ok(Recorder {
            tx: Some(tx),
            handle: Some(handle),
            dropped: 0,
        })
    }

    /// Queue a batch for the file; never blocks. False (and counted) when the writer is behind.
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

    pub fn dropped(&self) -> u64 {
        self.dropped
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

fn write_loop(mut w: CsvWriter<BufWriter<File>>, rx: Receiver<Batch>) -> std::io::Result<u64> {
    let mut n = 0u64;
    let mut last_sync = Instant::now();
    loop {
        match rx.recv_timeout(SYNC_EVERY) {
            Ok(batch) => {
                for (s, d) in batch.samples.iter().zip(&batch.device_time_s) {
                    w.write_with_device_time(s, *d)?;
                    n += 1;
                }
            }
            Err(crossbeam_channel::RecvTimeoutError::Timeout) => {}
            Err(crossbeam_channel::RecvTimeoutError::Disconnected) => break,
        }
        if last_sync.elapsed() >= SYNC_EVERY {
            sync(&mut w)?;
            last_sync = Instant::now();
        }
    }
    sync(&mut w)?;
    Ok(n)
}

fn sync(w: &mut CsvWriter<BufWriter<File>>) -> std::io::Result<()> {
    w.flush()?;
    w.get_mut().get_ref().sync_data()
}
