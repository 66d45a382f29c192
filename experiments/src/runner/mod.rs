//! Experiments as files, run over Zenoh, recorded in SQLite, reported as tables.
//!
//! - [`attempt`]: the one attempt engine (every grasp attempt's steps, in one place);
//! - [`run`], [`eval`]: `glint run` and `glint experiment eval isolated`, thin fronts that
//!   build an experiment and hand it to the runner with an in-memory store;
//! - [`spec`]: the experiment files (`experiments/*.toml`), validated;
//! - [`protocol`]: trials as pure state machines (which attempt next, stop rules);
//! - [`store`]: the attempt records (SQLite, WAL, one transaction per attempt);
//! - [`work`]: the runner, handing trials to live cells and driving attempts over Zenoh;
//! - [`shadow`]: shadow grasps from the true scene and the capture's lamp;
//! - [`cells`]: an experiment's table, one cell per method, lighting and set;
//! - [`report`]: tables (Markdown, CSV), plots and the page with the paper's numbers beside;
//! - [`page`]: a written report as the page shows it (its gallery's cards);
//! - [`claims`]: the combined report, with the paper's qualitative claims checked.

pub mod attempt;
pub mod cells;
pub mod claims;
pub mod compare;
pub mod eval;
pub mod page;
pub mod paper;
pub mod protocol;
pub mod report;
pub mod run;
pub mod shadow;
pub mod spec;
pub mod store;
pub mod work;

use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};
use std::time::Duration;

use anyhow::Context;

use glint_shared::config::CellConfig;

use crate::cell::{RunningCell, SIM_NODES};

/// How `glint experiment` finds its cells.
#[derive(Debug, Clone)]
pub enum Cells {
    /// Start this many simulated cells in this process (`<cell id>`, `<cell id>-1`, ...),
    /// all on one router on the configured endpoint.
    Local(usize),
    /// Use the cells already on the configured router (`glint cell up --cell cellK`, other
    /// machines' routers connected to it).
    Attach,
}

/// The database an experiment file records into by default: `results/<name>.sqlite`.
pub fn default_db(e: &spec::Experiment) -> PathBuf {
    PathBuf::from("results").join(format!("{}.sqlite", e.name))
}

/// Runs an experiment file to the end (resuming what its database holds).
/// `record`: also record every message of the run (every cell on the router) into that
/// folder as MCAP.
pub async fn run_file(
    cfg: &CellConfig,
    file: &Path,
    db: Option<&Path>,
    cells: Cells,
    record: Option<&Path>,
) -> anyhow::Result<()> {
    let e = spec::Experiment::load(file, cfg)?;
    let db = db.map(Path::to_path_buf).unwrap_or_else(|| default_db(&e));
    let store = Arc::new(Mutex::new(store::Store::open(&db, &e)?));
    let t0 = std::time::Instant::now();
    let bar = crate::work::bar(0, &format!("{} trials", e.name));
    let r = execute(cfg, &e, store, cells, record, &bar).await;
    bar.finish_and_clear();
    let r = r?;
    println!(
        "{}: {} attempts recorded now ({} before) over {} trials on cells {:?}, {} incidents, {:.0} s -> {}",
        e.name,
        r.attempts_recorded,
        r.attempts_before,
        r.trials,
        r.cells_used,
        r.incidents,
        t0.elapsed().as_secs_f64(),
        db.display()
    );
    Ok(())
}

/// Runs experiment `e` on `cells` to the end, recording into `store` (which the caller
/// shares, to read the rows back); `record`: also record every message into that folder
/// as MCAP. Every command that makes attempts comes through here or, for a lone attempt
/// outside any experiment (`glint cell grasp`), through [`attempt::attempt`] directly.
pub async fn execute(
    cfg: &CellConfig,
    e: &spec::Experiment,
    store: Arc<Mutex<store::Store>>,
    cells: Cells,
    record: Option<&Path>,
    bar: &indicatif::ProgressBar,
) -> anyhow::Result<work::RunReport> {
    let local = match cells {
        Cells::Local(n) => {
            let mut cell = RunningCell::start(cfg, &SIM_NODES).await?;
            let mut ids = vec![cfg.clone()];
            for k in 1..n.max(1) {
                let mut c = cfg.clone();
                c.cell.id = format!("{}-{k}", cfg.cell.id);
                cell.add_cell(&c, &SIM_NODES);
                ids.push(c);
            }
            // Every local cell ready before the first trial is handed out, so the trials
            // spread over all of them from the start.
            for c in &ids {
                cell.wait_ready(c, &SIM_NODES, Duration::from_secs(60)).await?;
            }
            Some(cell)
        }
        Cells::Attach => None,
    };
    let recorder = match record {
        Some(dir) => {
            store.lock().map_err(|_| anyhow::anyhow!("store poisoned"))?.note_recording(dir)?;
            Some(crate::cell::record::Background::start(cfg, dir, true).await?)
        }
        None => None,
    };
    let session = glint_shared::bus::open_client(&cfg.zenoh, Duration::from_secs(10)).await.context("the runner")?;
    let result = work::run(e, cfg, session.clone(), store, bar).await;
    // The recorder asks every node (the runner's stats on this session too) for its counts
    // before anything closes.
    let recorded = match recorder {
        Some(r) => Some(r.finish().await),
        None => None,
    };
    let _ = session.close().await;
    if let Some(cell) = local {
        cell.stop().await;
    }
    let r = result?;
    if let Some(rec) = recorded {
        anyhow::ensure!(rec?, "the recording lacks messages the nodes published (listed above)");
    }
    Ok(r)
}
