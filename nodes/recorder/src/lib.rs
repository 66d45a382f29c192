//! `glint-recorder`: records every message a cell (or every cell on the bus) publishes to
//! MCAP files that the official readers and Foxglove open.
//!
//! - [`topics`]: what each key carries;
//! - [`sink`]: the MCAP file (raw CBOR channels plus derived Foxglove channels, rolled by
//!   size, flushed at every attempt);
//! - [`derive`]: the Foxglove channels (images, calibration, scene, transforms, grasp,
//!   joint states, logs, score maps, attempts);
//! - [`view`]: the same channels served live over the Foxglove WebSocket protocol;
//! - [`run`]: the node: subscribes, writes on its own thread, and at a clean stop writes
//!   the nodes' own publication counts (`glint/<cell>/stats/<node>`) as metadata, then the
//!   summary.

pub mod derive;
pub mod read;
pub mod sink;
pub mod topics;
pub mod view;

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::time::{Duration, Instant};

use glint_shared::bus;
use glint_shared::codec::{decode, encode};
use glint_shared::config::CellConfig;
use glint_shared::keys::{Keys, NodeName};
use glint_shared::msg::{Header, PublishStats, SCHEMA_VERSION, StatsRequest};

#[derive(Debug, thiserror::Error)]
pub enum RecorderError {
    #[error("recorder: {0}")]
    Io(String),
    #[error("recorder: MCAP: {0}")]
    Mcap(String),
    #[error("recorder: bus: {0}")]
    Bus(String),
}

/// What to record and where.
#[derive(Debug, Clone)]
pub struct Options {
    pub out: PathBuf,
    /// File names: `<prefix>-000.mcap`, ...
    pub prefix: String,
    /// A file is closed and the next begun past this many payload bytes.
    pub max_bytes: u64,
    /// One cell, or every cell on the bus (`None`).
    pub cell: Option<String>,
    /// Unflushed messages are flushed at least this often (besides every attempt).
    pub flush_every: Duration,
}

impl Options {
    pub fn new(out: PathBuf, cell: Option<String>) -> Self {
        Self { out, prefix: "glint".into(), max_bytes: 2 << 30, cell, flush_every: Duration::from_secs(2) }
    }
}

/// What a finished recording holds.
#[derive(Debug, Clone, Default)]
pub struct Summary {
    pub files: Vec<PathBuf>,
    /// Messages recorded per key.
    pub written: BTreeMap<String, u64>,
    /// Messages the nodes say they published per key while recording (end minus start).
    pub published: BTreeMap<String, u64>,
}

impl Summary {
    /// Keys whose recorded count differs from the published one: (key, published, recorded).
    pub fn missing(&self) -> Vec<(String, u64, u64)> {
        self.published
            .iter()
            .filter_map(|(k, &p)| {
                let w = self.written.get(k).copied().unwrap_or(0);
                (w != p).then(|| (k.clone(), p, w))
            })
            .collect()
    }
}

pub(crate) fn now_ns() -> u64 {
    std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map(|d| d.as_nanos() as u64).unwrap_or(0)
}

/// Whether `key` is a node's stats key (`glint/<cell>/stats/<node>`).
fn is_stats_key(key: &str) -> bool {
    let parts: Vec<&str> = key.split('/').collect();
    parts.len() == 4 && parts[0] == "glint" && parts[2] == "stats"
}

/// The publication counts of every node answering `pattern` (`glint/<cell>/stats/*`).
pub async fn published(session: &zenoh::Session, pattern: &str) -> Result<BTreeMap<String, u64>, RecorderError> {
    let req = StatsRequest { schema: SCHEMA_VERSION, header: Header::new(0, "") };
    let bytes = encode(&req).map_err(|e| RecorderError::Bus(e.to_string()))?;
    let replies = session
        .get(pattern)
        .payload(bytes)
        // Every node's stats queryable answers, not only the best-matching one.
        .target(zenoh::query::QueryTarget::All)
        .consolidation(zenoh::query::ConsolidationMode::None)
        .timeout(Duration::from_secs(5))
        .await
        .map_err(|e| RecorderError::Bus(e.to_string()))?;
    let mut out = BTreeMap::new();
    while let Ok(r) = replies.recv_async().await {
        if let Ok(s) = r.result()
            && let Ok(stats) = decode::<PublishStats>(&s.payload().to_bytes())
        {
            out.extend(stats.published);
        }
    }
    Ok(out)
}

/// Keeps, per key, the highest count any answer gave (counts only grow while a node lives).
fn merge(into: &mut BTreeMap<String, u64>, from: BTreeMap<String, u64>) {
    for (k, v) in from {
        let e = into.entry(k).or_default();
        *e = (*e).max(v);
    }
}

enum Work {
    Sample(String, Vec<u8>, u64),
    Stop(BTreeMap<String, BTreeMap<String, String>>),
}

/// Records until `stop` completes, then finishes the file with the nodes' counts.
pub async fn run(
    session: zenoh::Session,
    cfg: &CellConfig,
    opts: Options,
    stop: impl std::future::Future<Output = ()>,
) -> Result<Summary, RecorderError> {
    let (pattern, stats_pattern) = match &opts.cell {
        Some(c) => (Keys::new(c).everything(), Keys::new(c).stats_all()),
        None => ("glint/**".to_string(), "glint/*/stats/*".to_string()),
    };
    let mut sink = sink::Sink::new(&opts.out, &opts.prefix, opts.max_bytes, cfg)?;
    let (tx, rx) = std::sync::mpsc::channel::<Work>();
    let flush_every = opts.flush_every;
    let writer = std::thread::spawn(move || -> Result<sink::Sink, RecorderError> {
        let mut dirty = false;
        let mut last = Instant::now();
        loop {
            match rx.recv_timeout(flush_every) {
                Ok(Work::Sample(key, payload, t)) => {
                    let ends_attempt = sink.write(&key, &payload, t)?;
                    dirty = true;
                    if ends_attempt || last.elapsed() >= flush_every {
                        sink.flush()?;
                        tracing::debug!(raw = sink.written.values().sum::<u64>(), "flushed");
                        (dirty, last) = (false, Instant::now());
                    }
                }
                Ok(Work::Stop(meta)) => {
                    sink.close(&meta)?;
                    return Ok(sink);
                }
                Err(std::sync::mpsc::RecvTimeoutError::Timeout) => {
                    if dirty {
                        sink.flush()?;
                        tracing::debug!(raw = sink.written.values().sum::<u64>(), "flushed");
                        (dirty, last) = (false, Instant::now());
                    }
                }
                Err(std::sync::mpsc::RecvTimeoutError::Disconnected) => {
                    sink.close(&BTreeMap::new())?;
                    return Ok(sink);
                }
            }
        }
    });
    let sample_tx = tx.clone();
    // Asked for the nodes' counts at every attempt record (and every few seconds), so that
    // a node that leaves before the stop (a runner in its own process) is still counted;
    // a node that leaves says its final counts on its stats key (`NodeBus::finish`),
    // taken here instead of recorded.
    let ask = std::sync::Arc::new(tokio::sync::Notify::new());
    let asked = ask.clone();
    let latest = std::sync::Arc::new(std::sync::Mutex::new(BTreeMap::new()));
    let finals = latest.clone();
    let subscriber = session
        .declare_subscriber(pattern.clone())
        .callback(move |s| {
            let key = s.key_expr().as_str().to_string();
            if is_stats_key(&key) {
                if let Ok(stats) = decode::<PublishStats>(&s.payload().to_bytes())
                    && let Ok(mut l) = finals.lock()
                {
                    merge(&mut l, stats.published);
                }
                return;
            }
            if key.ends_with("/runner/attempt") {
                asked.notify_one();
            }
            let _ = sample_tx.send(Work::Sample(key, s.payload().to_bytes().into_owned(), now_ns()));
        })
        .await
        .map_err(|e| RecorderError::Bus(e.to_string()))?;
    let alive_cell = opts.cell.clone().unwrap_or_else(|| cfg.cell.id.clone());
    let _alive = bus::declare_alive(&session, &Keys::new(&alive_cell).alive(NodeName::Recorder))
        .await
        .map_err(|e| RecorderError::Bus(e.to_string()))?;
    let start = published(&session, &stats_pattern).await?;
    tracing::info!(pattern, out = %opts.out.display(), "recording");
    let take = |now: BTreeMap<String, u64>| {
        if let Ok(mut l) = latest.lock() {
            merge(&mut l, now);
        }
    };
    take(start.clone());
    let poll = async {
        loop {
            tokio::select! {
                _ = ask.notified() => {}
                _ = tokio::time::sleep(Duration::from_secs(2)) => {}
            }
            if let Ok(now) = published(&session, &stats_pattern).await {
                take(now);
            }
        }
    };
    tokio::select! {
        _ = stop => {}
        _ = poll => {}
    }
    take(published(&session, &stats_pattern).await?);
    // Samples (and final counts) published before the nodes answered may still be on
    // their way.
    tokio::time::sleep(Duration::from_millis(300)).await;
    let _ = subscriber.undeclare().await;
    let end = latest.lock().map(|l| l.clone()).unwrap_or_default();
    let mut diff = BTreeMap::new();
    for (k, &n) in &end {
        let d = n.saturating_sub(start.get(k).copied().unwrap_or(0));
        if d > 0 {
            diff.insert(k.clone(), d);
        }
    }
    let as_text = |m: &BTreeMap<String, u64>| m.iter().map(|(k, v)| (k.clone(), v.to_string())).collect();
    let meta = BTreeMap::from([
        ("glint.published.start".to_string(), as_text(&start)),
        ("glint.published.end".to_string(), as_text(&end)),
        ("glint.published".to_string(), as_text(&diff)),
        ("glint.recorder".to_string(), BTreeMap::from([("pattern".to_string(), pattern.clone())])),
    ]);
    let _ = tx.send(Work::Stop(meta));
    drop(tx);
    let sink = tokio::task::spawn_blocking(move || writer.join())
        .await
        .map_err(|e| RecorderError::Io(e.to_string()))?
        .map_err(|_| RecorderError::Io("the writer thread panicked".into()))??;
    Ok(Summary { files: sink.files().to_vec(), written: sink.written.clone(), published: diff })
}
