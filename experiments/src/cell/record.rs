//! `glint record`, `glint cell node recorder` and `--record`: the recorder node
//! (`glint-recorder`) on its own client session of the cell's router.

use std::path::{Path, PathBuf};
use std::time::Duration;

use anyhow::Context;

use glint_recorder::{Options, Summary};
use glint_shared::bus;
use glint_shared::config::CellConfig;

use crate::cell::CONNECT_WAIT;

/// `glint record`'s arguments.
#[derive(Debug, clap::Args)]
pub struct RecordArgs {
    #[arg(long, default_value = "recordings")]
    pub out: PathBuf,
    /// Every cell on the bus instead of this one.
    #[arg(long)]
    pub all_cells: bool,
    /// Start a new file past this size (MiB of messages).
    #[arg(long, default_value_t = 2048)]
    pub max_mb: u64,
}

/// Recorder options for the command line: `--all-cells` records every cell on the bus.
pub fn options(cfg: &CellConfig, out: &Path, all_cells: bool, max_mb: u64) -> Options {
    let mut o = Options::new(out.to_path_buf(), (!all_cells).then(|| cfg.cell.id.clone()));
    o.max_bytes = max_mb.saturating_mul(1 << 20);
    o
}

/// Records until `stop` completes; prints what was written and whether the nodes' own
/// counts match.
pub async fn record(
    cfg: &CellConfig,
    opts: Options,
    stop: impl std::future::Future<Output = ()>,
) -> anyhow::Result<Summary> {
    let mut z = cfg.zenoh.clone();
    z.identity = Some(glint_shared::keys::NodeName::Recorder.as_str().to_string());
    let session = bus::open_client(&z, CONNECT_WAIT).await.context("recorder")?;
    let summary = glint_recorder::run(session.clone(), cfg, opts, stop).await?;
    let _ = session.close().await;
    Ok(summary)
}

/// Prints a recording's summary; false when a key lost messages.
pub fn report(s: &Summary) -> bool {
    let total: u64 = s.written.values().sum();
    for f in &s.files {
        println!("recorded {}", f.display());
    }
    let missing = s.missing();
    for (k, p, w) in &missing {
        println!("MISSING {k}: the node published {p}, {w} recorded");
    }
    println!(
        "summary: {total} messages on {} keys in {} file(s); {}",
        s.written.len(),
        s.files.len(),
        if missing.is_empty() {
            "every message the nodes published is there".to_string()
        } else {
            format!("{} keys short", missing.len())
        }
    );
    missing.is_empty()
}

/// A recorder running beside a job in this process (`--record`).
#[derive(Debug)]
pub struct Background {
    stop: tokio::sync::oneshot::Sender<()>,
    task: tokio::task::JoinHandle<anyhow::Result<Summary>>,
}

impl Background {
    /// Starts recording the cell(s) of `cfg` into `out` and waits until it is subscribed.
    pub async fn start(cfg: &CellConfig, out: &Path, all_cells: bool) -> anyhow::Result<Self> {
        let (stop, rx) = tokio::sync::oneshot::channel::<()>();
        let (c, opts) = (cfg.clone(), options(cfg, out, all_cells, 2048));
        let task = tokio::spawn(async move {
            record(&c, opts, async {
                let _ = rx.await;
            })
            .await
        });
        // The recorder declares its liveliness token once it is subscribed.
        let probe = bus::open_client(&cfg.zenoh, CONNECT_WAIT).await?;
        let key = glint_shared::keys::Keys::new(&cfg.cell.id).alive(glint_shared::keys::NodeName::Recorder);
        let t0 = std::time::Instant::now();
        while bus::live_tokens(&probe, &key, Duration::from_millis(300)).await?.is_empty() {
            anyhow::ensure!(t0.elapsed() < Duration::from_secs(20), "the recorder did not start in 20 s");
            tokio::time::sleep(Duration::from_millis(50)).await;
        }
        let _ = probe.close().await;
        Ok(Self { stop, task })
    }

    /// Stops it, finishes the file and prints the summary.
    pub async fn finish(self) -> anyhow::Result<bool> {
        let _ = self.stop.send(());
        let s = self.task.await.context("the recorder task failed")??;
        Ok(report(&s))
    }
}

/// The default folder of `glint cell node recorder`.
pub fn default_dir(cfg: &CellConfig) -> PathBuf {
    PathBuf::from("recordings").join(&cfg.cell.id)
}
