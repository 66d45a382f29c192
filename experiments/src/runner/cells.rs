//! An experiment's table: one cell per method, lighting and set, over its trials, the
//! paper's figure beside.

use super::paper;
use super::spec::{Experiment, Protocol};
use super::store::AttemptRow;
use crate::runner::eval::mean_sd;

/// One method on one set under one lighting condition, over its trials.
#[derive(Debug, Clone)]
pub struct Cell {
    pub method: String,
    pub set: String,
    pub lighting: String,
    pub trials: usize,
    pub attempts: usize,
    pub successes: usize,
    /// Success rate per trial: mean and population std.
    pub success: (f64, f64),
    /// Clutter: successes / objects per trial.
    pub cleared: Option<(f64, f64)>,
    /// Picks per hour of the robot's simulated motion time, and of the attempts' wall time.
    pub mpph_sim: f64,
    pub mpph_wall: f64,
    /// Median perception + planning time per attempt, ms.
    pub planning_ms: f64,
    pub shadow_grasps: usize,
    /// Attempts where the policy chose a grasp (with random crops: a crop reached the
    /// threshold), and the chosen grasps' mean predicted probability.
    pub proposed: usize,
    pub predicted: f64,
    pub paper: Option<(f64, f64)>,
}

fn median(mut v: Vec<f64>) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n % 2 == 1 { v[n / 2] } else { 0.5 * (v[n / 2 - 1] + v[n / 2]) }
}

/// The table of an experiment: one cell per method, lighting and set, in file order.
pub fn cells(e: &Experiment, rows: &[AttemptRow]) -> Vec<Cell> {
    let mut out = Vec::new();
    for method in &e.methods {
        for lighting in &e.lighting {
            for set in &e.sets {
                let mine: Vec<&AttemptRow> = rows
                    .iter()
                    .filter(|r| &r.key.method == method && &r.key.set == set && &r.key.lighting == lighting)
                    .collect();
                if mine.is_empty() {
                    continue;
                }
                let mut trials: Vec<u32> = mine.iter().map(|r| r.key.trial).collect();
                trials.dedup();
                let per_trial = |f: &dyn Fn(&[&AttemptRow]) -> f64| -> Vec<f64> {
                    trials
                        .iter()
                        .map(|t| {
                            let v: Vec<&AttemptRow> = mine.iter().copied().filter(|r| r.key.trial == *t).collect();
                            f(&v)
                        })
                        .collect()
                };
                let successes = |v: &[&AttemptRow]| v.iter().filter(|r| r.success).count() as f64;
                let rate = per_trial(&|v| successes(v) / v.len().max(1) as f64);
                let cleared = (e.protocol == Protocol::Clutter).then(|| {
                    mean_sd(&per_trial(&|v| successes(v) / v.first().map_or(1, |r| r.objects_present.max(1)) as f64))
                });
                let ok = mine.iter().filter(|r| r.success).count();
                let sim_h: f64 = mine.iter().map(|r| r.sim_time_s).sum::<f64>() / 3600.0;
                let wall_h: f64 = mine.iter().map(|r| r.wall_ms).sum::<f64>() / 3.6e6;
                out.push(Cell {
                    method: method.clone(),
                    set: set.clone(),
                    lighting: lighting.clone(),
                    trials: trials.len(),
                    attempts: mine.len(),
                    successes: ok,
                    success: mean_sd(&rate),
                    cleared,
                    mpph_sim: if sim_h > 0.0 { ok as f64 / sim_h } else { 0.0 },
                    mpph_wall: if wall_h > 0.0 { ok as f64 / wall_h } else { 0.0 },
                    planning_ms: median(mine.iter().map(|r| r.steps.propose_ms + r.steps.plan_ms).collect()),
                    shadow_grasps: mine.iter().filter(|r| r.shadow_grasp).count(),
                    proposed: mine.iter().filter(|r| r.grasp.is_some()).count(),
                    predicted: {
                        let p: Vec<f64> =
                            mine.iter().filter(|r| r.grasp.is_some()).filter_map(|r| r.predicted).collect();
                        if p.is_empty() { f64::NAN } else { p.iter().sum::<f64>() / p.len() as f64 }
                    },
                    paper: paper::figure(e.paper_table, method, set, lighting),
                });
            }
        }
    }
    out
}

/// Simulation and paper agree where they lie within one standard deviation (the larger of
/// the two) of each other.
pub fn agrees(sim: (f64, f64), paper: (f64, f64)) -> bool {
    (sim.0 - paper.0).abs() <= sim.1.max(paper.1)
}
