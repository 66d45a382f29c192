//! `glint run`: the newcomer's main job, a thin front of the runner. It builds a sampled
//! experiment (one attempt per trial, on a scene of `--objects` objects that the cell draws
//! from `--set` by the trial's seed `--seed + i`), starts a whole simulated cell in this
//! process (router, camera, perception, planner and arm, each on its own loopback Zenoh
//! session) and hands the experiment to the runner with an in-memory store; the grasp
//! comes from a perception method on a captured frame (`--method fc-gqcnn`, the default)
//! or from the scene's ground truth (`--method truth`). It prints each attempt's outcome
//! and a summary.

use std::sync::{Arc, Mutex};

use glint_shared::config::CellConfig;

use crate::runner::spec::{Experiment, PaperTable, PolicySpec, Protocol, SampledSpec, Timeouts};
use crate::runner::store::{AttemptRow, Store};
use crate::runner::{Cells, execute};

#[derive(Debug, Clone)]
pub struct RunOptions {
    pub method: String,
    pub attempts: usize,
    pub set: String,
    pub objects: u32,
    pub seed: u64,
    /// Also record every message into this folder (MCAP).
    pub record: Option<std::path::PathBuf>,
}

impl RunOptions {
    /// The experiment `glint run` hands to the runner.
    pub fn experiment(&self) -> Experiment {
        Experiment {
            name: "run".into(),
            protocol: Protocol::Sampled,
            methods: vec![self.method.clone()],
            sets: vec![self.set.clone()],
            lighting: vec!["standard".into()],
            trials: self.attempts as u32,
            seed: self.seed,
            paper_table: PaperTable::None,
            policy: PolicySpec { name: "argmax".into(), crop_side_m: None, threshold: None, max_crops: None },
            clutter: None,
            sampled: Some(SampledSpec { objects: self.objects }),
            timeouts: Timeouts::default(),
        }
    }
}

/// One attempt's line: the object, what became of it, the simulated and the wall time.
pub fn row_line(r: &AttemptRow) -> String {
    format!(
        "trial {:>3} seed {}: {:<28} {} (sim {:.2} s, {:.0} ms wall)",
        r.key.trial,
        r.seed,
        r.target.as_deref().unwrap_or("(no object in the workspace)"),
        if r.success { "held and removed" } else { &r.reason },
        r.sim_time_s,
        r.wall_ms
    )
}

/// Returns whether the run completed (a recording, with `record`, holds every message).
pub async fn run(cfg: &CellConfig, opts: &RunOptions) -> anyhow::Result<bool> {
    let e = opts.experiment();
    e.validate(cfg)?;
    let store = Arc::new(Mutex::new(Store::in_memory(&e)?));
    let t0 = std::time::Instant::now();
    let report =
        execute(cfg, &e, store.clone(), Cells::Local(1), opts.record.as_deref(), &indicatif::ProgressBar::hidden())
            .await?;
    let rows = store.lock().map_err(|_| anyhow::anyhow!("store poisoned"))?.attempts()?;
    println!("cell {} on {}: {} attempts", cfg.cell.id, cfg.zenoh.router, rows.len());
    for r in &rows {
        println!("{}", row_line(r));
    }
    let held = rows.iter().filter(|r| r.success).count();
    let secs = t0.elapsed().as_secs_f64();
    println!(
        "summary: {held}/{} {} grasps held on set {} ({:.1}%), {:.2} s per attempt over Zenoh ({} incidents)",
        rows.len(),
        opts.method,
        opts.set,
        100.0 * held as f64 / rows.len().max(1) as f64,
        secs / rows.len().max(1) as f64,
        report.incidents
    );
    Ok(true)
}
