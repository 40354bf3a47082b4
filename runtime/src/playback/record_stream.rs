//! `--record` on disk while the loop runs: rows go from the output loop through a wait-free
//! ring to a writer thread, which appends them to the partial `.npz` once a second as a new
//! member (`rows_000000.npy`, ...), each a complete array, the archive valid after every
//! append. A run that dies however it dies leaves what it had recorded up to the last second;
//! [`crate::eval::tracking::read_recording`] reads such a file like a finished one.
//!
//! A row is `t`, `phase`, goal ticks, present ticks (NaN where not read), goal radians,
//! present radians: `2 + 4 × joints` float32 values.

use crate::bus::{Goal, Reading, Ticks};
use crate::eval::tracking::ROWS_PREFIX;
use crate::motion::MotionError;
use crate::npy;
use crate::robot::Joint;
use std::fs::OpenOptions;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::thread::JoinHandle;
use std::time::Duration;

/// How often rows reach the disk.
const EVERY: Duration = Duration::from_secs(1);
/// Rows the ring holds: 40 s at 100 Hz, far more than a second's worth.
const RING_ROWS: usize = 4096;

/// The loop's end of a stream.
#[derive(Debug)]
pub struct RecordStream {
    producer: rtrb::Producer<f32>,
    row_len: usize,
    dropped: u64,
    stop: Arc<AtomicBool>,
    writer: Option<JoinHandle<Result<u64, MotionError>>>,
    path: PathBuf,
}

impl RecordStream {
    /// Start streaming to `path`, an `.npz` holding `meta` and `ids` already (the writer
    /// appends to it) for servos of `joints`.
    pub fn start(path: &Path, joints: Vec<Joint>) -> Result<Self, MotionError> {
        let row_len = 2 + 2 * joints.len();
        let (producer, consumer) = rtrb::RingBuffer::new(row_len * RING_ROWS);
        let stop = Arc::new(AtomicBool::new(false));
        let writer = {
            let stop = Arc::clone(&stop);
            let to = path.to_path_buf();
            std::thread::Builder::new()
                .name("pamd-record".into())
                .spawn(move || write_rows(&to, &joints, consumer, &stop))
                .map_err(|source| MotionError::Io {
                    path: path.to_path_buf(),
                    source,
                })?
        };
        Ok(RecordStream {
            producer,
            row_len,
            dropped: 0,
            stop,
            writer: Some(writer),
            path: path.to_path_buf(),
        })
    }

    /// Queue one row of ticks (never blocks or allocates; a full ring drops and counts it).
    pub fn push(&mut self, t_s: f32, phase: u8, goals: &[Goal], present: &[Reading]) {
        if self.producer.slots() < self.row_len {
            self.dropped += 1;
            return;
        }
        let mut put = |v: f32| {
            let _ = self.producer.push(v);
        };
        put(t_s);
        put(f32::from(phase));
        for g in goals {
            put(g.position.0 as f32);
        }
        for r in present {
            put(r.ticks().map_or(f32::NAN, |p| p.0 as f32));
        }
    }

    /// Rows the ring had no room for.
    pub fn dropped(&self) -> u64 {
        self.dropped
    }

    /// Write what is queued and stop; the rows written in all.
    pub fn finish(mut self) -> Result<u64, MotionError> {
        self.stop.store(true, Ordering::Relaxed);
        match self.writer.take().map(JoinHandle::join) {
            Some(Ok(result)) => result,
            Some(Err(_)) => Err(MotionError::Zip {
                path: self.path.clone(),
                reason: "the recording's writer thread panicked".into(),
            }),
            None => Ok(0),
        }
    }
}

impl Drop for RecordStream {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(writer) = self.writer.take() {
            let _ = writer.join();
        }
    }
}

/// The writer thread: every [`EVERY`], the rows queued so far as one more member.
fn write_rows(
    path: &Path,
    joints: &[Joint],
    mut consumer: rtrb::Consumer<f32>,
    stop: &AtomicBool,
) -> Result<u64, MotionError> {
    let ticks_len = 2 + 2 * joints.len();
    let mut queued: Vec<f32> = Vec::new();
    let mut chunk = 0usize;
    let mut written = 0u64;
    loop {
        let last = stop.load(Ordering::Relaxed);
        let waited = std::time::Instant::now();
        while waited.elapsed() < EVERY && !stop.load(Ordering::Relaxed) {
            drain(&mut consumer, &mut queued);
            std::thread::sleep(Duration::from_millis(50));
        }
        drain(&mut consumer, &mut queued);
        let rows = queued.len() / ticks_len;
        if rows > 0 {
            let values = with_radians(&queued[..rows * ticks_len], joints);
            append(path, chunk, rows, 2 + 4 * joints.len(), &values)?;
            queued.drain(..rows * ticks_len);
            chunk += 1;
            written += rows as u64;
        }
        if last {
            return Ok(written);
        }
    }
}

fn drain(consumer: &mut rtrb::Consumer<f32>, into: &mut Vec<f32>) {
    while let Ok(v) = consumer.pop() {
        into.push(v);
    }
}

/// Rows of ticks with each joint's goal and present radians appended.
fn with_radians(rows: &[f32], joints: &[Joint]) -> Vec<f32> {
    let n = joints.len();
    let radians = |t: f32, j: &Joint| {
        if t.is_nan() {
            f32::NAN
        } else {
            j.from_ticks(Ticks(t as i32)).0
        }
    };
    let mut out = Vec::with_capacity(rows.len() / (2 + 2 * n) * (2 + 4 * n));
    for row in rows.chunks_exact(2 + 2 * n) {
        out.extend_from_slice(row);
        out.extend(
            row[2..2 + n]
                .iter()
                .zip(joints)
                .map(|(&t, j)| radians(t, j)),
        );
        out.extend(row[2 + n..].iter().zip(joints).map(|(&t, j)| radians(t, j)));
    }
    out
}

/// Append `rows_{chunk}.npy` to the archive at `path`.
fn append(
    path: &Path,
    chunk: usize,
    rows: usize,
    columns: usize,
    values: &[f32],
) -> Result<(), MotionError> {
    let io = |source| MotionError::Io {
        path: path.into(),
        source,
    };
    let zip_err = |e: zip::result::ZipError| MotionError::Zip {
        path: path.into(),
        reason: e.to_string(),
    };
    let file = OpenOptions::new()
        .read(true)
        .write(true)
        .open(path)
        .map_err(io)?;
    let mut zip = zip::ZipWriter::new_append(file).map_err(zip_err)?;
    let options = zip::write::SimpleFileOptions::default()
        .compression_method(zip::CompressionMethod::Stored)
        .large_file(true);
    zip.start_file(format!("{ROWS_PREFIX}{chunk:06}.npy"), options)
        .map_err(zip_err)?;
    npy::write_f32(&mut zip, &[rows, columns], values).map_err(io)?;
    let file = zip.finish().map_err(zip_err)?;
    file.sync_data().map_err(io)
}
