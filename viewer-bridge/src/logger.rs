//! A Rerun thread: takes step records from its bounded channel, batches them and logs them
//! columnar to one RecordingStream, then flushes it when the channel closes.

use crate::content::{self, Context, Memory};
use crate::pairing::StepRecord;
use crossbeam_channel::{Receiver, RecvTimeoutError};
use rerun::RecordingStream;
use std::path::PathBuf;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;
use std::thread;
use std::time::{Duration, Instant};

/// What a logger thread did.
#[derive(Clone, Debug, Default)]
pub struct LoggerStats {
    pub steps_logged: u64,
    /// Files written (segments: 1 unless the stream is cut into segments).
    pub segments: u32,
    pub batches: u64,
    pub errors: u64,
    pub last_error: Option<String>,
    /// The final flush did not complete in time (data may be missing at the end).
    pub flush_failed: Option<String>,
}

/// A file recording cut into segments: every `steps` logged steps (at a batch boundary) the
/// stream moves on to the next file ([`crate::sinks::segment_path`] of `base`). Rerun's file sink
/// keeps a manifest entry per chunk in memory until its file closes (the footer), so a segment
/// bounds that memory; each segment carries the static scene and the blueprint, and all segments
/// share the recording id (a viewer given all of them shows one recording).
#[derive(Clone, Debug)]
pub struct Segments {
    pub base: PathBuf,
    pub steps: u64,
}

/// How a logger batches.
#[derive(Clone, Debug)]
pub struct LoggerCfg {
    pub name: &'static str,
    /// Records per batch (one chunk per entity per batch).
    pub batch: usize,
    /// A batch is sent at the latest this long after its first record arrived.
    pub max_latency: Duration,
    /// Final flush timeout.
    pub flush_timeout: Duration,
    /// Wait (at most this long) after each batch until the sink has written it (None: push it
    /// on without waiting). Without it nothing bounds what the SDK holds in flight but its
    /// byte quota (about 150 MiB for a file stream): a sink slower than the bus piles chunks up
    /// in the SDK's queues, and the bridge's memory grows with them.
    pub batch_flush: Option<Duration>,
    /// Cut the file into segments (None: one stream, never switched).
    pub segments: Option<Segments>,
    /// The sink writes its end when the stream is closed (an .rrd file's footer): the thread
    /// reports done only once it is. Otherwise (the live viewer) done comes after the final
    /// flush, and the stream is closed after: closing a gRPC stream whose viewer is gone waits
    /// on the connection far longer than the flush's timeout.
    pub done_after_close: bool,
}

/// A running logger thread.
pub struct Logger {
    done: Receiver<LoggerStats>,
    name: &'static str,
    consumed: Arc<AtomicU64>,
}

/// `consumed` before the first record.
pub const NONE_CONSUMED: u64 = u64::MAX;

impl Logger {
    pub fn spawn(
        rec: RecordingStream,
        rx: Receiver<StepRecord>,
        ctx: Arc<Context>,
        cfg: LoggerCfg,
    ) -> Logger {
        let (done_tx, done) = crossbeam_channel::bounded(1);
        let consumed = Arc::new(AtomicU64::new(NONE_CONSUMED));
        let mark = consumed.clone();
        let name = cfg.name;
        thread::Builder::new()
            .name(format!("rerun-{}", cfg.name))
            .spawn(move || {
                let done_after_close = cfg.done_after_close;
                let stats = run(&rec, &rx, &ctx, cfg, &mark);
                if done_after_close {
                    drop(rec);
                    let _ = done_tx.send(stats);
                } else {
                    let _ = done_tx.send(stats);
                    drop(rec);
                }
            })
            .expect("spawn a logger thread");
        Logger {
            done,
            name,
            consumed,
        }
    }

    /// Sequence number of the last record taken from the channel (None before the first).
    pub fn consumed(&self) -> Option<u64> {
        let c = self.consumed.load(Ordering::Relaxed);
        (c != NONE_CONSUMED).then_some(c)
    }

    pub fn name(&self) -> &'static str {
        self.name
    }

    /// Wait for the thread to log what is queued and flush (after its channel was closed).
    /// None: it did not finish in time (a live viewer that does not take data, say).
    pub fn finish(self, timeout: Duration) -> Option<LoggerStats> {
        self.done.recv_timeout(timeout).ok()
    }
}

fn run(
    rec: &RecordingStream,
    rx: &Receiver<StepRecord>,
    ctx: &Context,
    cfg: LoggerCfg,
    mark: &AtomicU64,
) -> LoggerStats {
    let mut stats = LoggerStats::default();
    let note = |stats: &mut LoggerStats, r: rerun::RecordingStreamResult<()>| {
        if let Err(e) = r {
            stats.errors += 1;
            if stats.last_error.is_none() {
                eprintln!(
                    "dfav-viewer-bridge: {}: rerun logging error: {}",
                    cfg.name,
                    crate::chain(&e)
                );
            }
            stats.last_error = Some(crate::chain(&e));
        }
    };
    note(&mut stats, content::log_static(rec, ctx));
    note(&mut stats, crate::blueprint::send(rec));
    let mut in_segment = 0u64;
    stats.segments = 1;
    let mut mem = Memory::default();
    let mut batch: Vec<StepRecord> = Vec::with_capacity(cfg.batch);
    let mut first_at = Instant::now();
    loop {
        let wait = if batch.is_empty() {
            Duration::from_millis(500)
        } else {
            cfg.max_latency.saturating_sub(first_at.elapsed())
        };
        let closed = match rx.recv_timeout(wait) {
            Ok(r) => {
                if batch.is_empty() {
                    first_at = Instant::now();
                }
                batch.push(r);
                // Take what is already queued without waiting.
                while batch.len() < cfg.batch {
                    match rx.try_recv() {
                        Ok(r) => batch.push(r),
                        Err(_) => break,
                    }
                }
                if let Some(last) = batch.last() {
                    mark.store(last.seq(), Ordering::Relaxed);
                }
                false
            }
            Err(RecvTimeoutError::Timeout) => false,
            Err(RecvTimeoutError::Disconnected) => true,
        };
        let due = batch.len() >= cfg.batch
            || (!batch.is_empty() && first_at.elapsed() >= cfg.max_latency);
        if due || (closed && !batch.is_empty()) {
            // A full segment moves on to the next file before the batch that would not fit
            // (so no segment is left empty at the end).
            if let Some(seg) = cfg.segments.as_ref().filter(|s| in_segment >= s.steps) {
                next_segment(rec, ctx, seg, &mut stats);
                in_segment = 0;
            }
            note(&mut stats, content::log_batch(rec, ctx, &mut mem, &batch));
            // Push the batch through to the sink now: a bridge killed later loses at most one
            // batch; with `batch_flush`, wait until it is written (the SDK then never holds more
            // than one batch, and a slow sink holds back this thread, not memory).
            let flushed = match cfg.batch_flush {
                Some(timeout) => rec.flush_with_timeout(timeout),
                None => rec.flush_async(),
            };
            if let Err(e) = flushed {
                stats.errors += 1;
                stats.last_error = Some(crate::chain(&e));
            }
            stats.steps_logged += batch.len() as u64;
            stats.batches += 1;
            in_segment += batch.len() as u64;
            batch.clear();
        }
        if closed {
            break;
        }
    }
    if let Err(e) = rec.flush_with_timeout(cfg.flush_timeout) {
        stats.flush_failed = Some(crate::chain(&e));
    }
    stats
}

/// Close the current segment and open the next, which starts with the static scene and the
/// blueprint like the first. A segment that cannot be created leaves the stream on the current
/// file (counted as an error; the next cut tries again).
fn next_segment(rec: &RecordingStream, ctx: &Context, seg: &Segments, stats: &mut LoggerStats) {
    let path = crate::sinks::segment_path(&seg.base, stats.segments);
    match crate::sinks::switch_file(rec, &path) {
        Ok(()) => {
            stats.segments += 1;
            let resent = content::log_static(rec, ctx).and_then(|()| crate::blueprint::send(rec));
            if let Err(e) = resent {
                stats.errors += 1;
                stats.last_error = Some(crate::chain(&e));
            }
        }
        Err(e) => {
            stats.errors += 1;
            if stats.last_error.is_none() {
                eprintln!(
                    "dfav-viewer-bridge: file: next segment: {}",
                    crate::chain(&e)
                );
            }
            stats.last_error = Some(crate::chain(&e));
        }
    }
}
