//! The report's pictures of attempts: the colour and the depth around each attempt's grasp,
//! the grasp drawn on both (the closing axis across the open jaws, the jaws at its ends),
//! taken from the frame the attempt's method saw. That frame comes from the run's
//! recording when there is one (the last `camera/frames` of the attempt's cell before the
//! runner's record of the attempt, its seed checked), and is rendered again otherwise:
//! every attempt resets its cell with its own seed and objects, which the protocol gives
//! again from the records (as the runner rebuilds a trial to resume), so the cell's scene
//! and frame follow (the process test checks both ways give the same pictures).

use std::collections::HashMap;
use std::path::PathBuf;

use anyhow::Context;
use rayon::prelude::*;

use glint_arm::ArmSim;
use glint_camera::Renderer;
use glint_planner::Planner;
use glint_recorder::read::Reader;
use glint_recorder::topics::{Kind, classify};
use glint_shared::codec::decode;
use glint_shared::config::CellConfig;
use glint_shared::msg::{AttemptRecord, RgbdFrame};

use super::shot::{Shot, Source, shot};
use crate::runner::protocol::{AttemptPlan, TrialKey};
use crate::runner::spec::Experiment;
use crate::runner::store::AttemptRow;

/// Successful attempts shown per experiment (evenly spaced over its records), beside
/// every failure.
pub const SUCCESS_SAMPLE: usize = 24;
/// Failed attempts shown per experiment by default (`--gallery-max`): a page of about
/// 30 KB per attempt shown (measured: 13 cards and a plot, 383 KB).
pub const GALLERY_MAX: usize = 300;

/// An attempt: its trial and its index.
pub type AttemptId = (TrialKey, u32);

/// `n` of `v` evenly spaced (all of it when it has no more).
fn spread(v: &[usize], n: usize) -> Vec<usize> {
    if v.len() <= n { v.to_vec() } else { (0..n).map(|k| v[k * v.len() / n]).collect() }
}

/// The attempts a gallery shows (indices into `rows`, in record order): every failure
/// (`max_failures` of them evenly spaced where there are more) and [`SUCCESS_SAMPLE`]
/// successes evenly spaced; and how many failures were left out.
pub fn chosen(rows: &[AttemptRow], max_failures: usize) -> (Vec<usize>, usize) {
    let failed: Vec<usize> = (0..rows.len()).filter(|&i| !rows[i].success).collect();
    let held: Vec<usize> = (0..rows.len()).filter(|&i| rows[i].success).collect();
    let left_out = failed.len().saturating_sub(max_failures);
    let mut out = spread(&failed, max_failures);
    out.extend(spread(&held, SUCCESS_SAMPLE));
    out.sort_unstable();
    (out, left_out)
}

/// The pictures of the attempts `want` of experiment `experiment` found in the recording
/// `files` (read in order, as one).
pub fn recorded(
    files: &[PathBuf],
    experiment: &str,
    want: &HashMap<AttemptId, &AttemptRow>,
    jaw_m: f64,
) -> anyhow::Result<HashMap<AttemptId, Shot>> {
    // Per cell, the last frame's message, decoded only for an attempt shown.
    let mut last: HashMap<String, Vec<u8>> = HashMap::new();
    let mut out = HashMap::new();
    for f in files {
        let reader = Reader::open(f).with_context(|| format!("the recording {}", f.display()))?;
        for m in reader {
            let m = m.with_context(|| format!("reading {}", f.display()))?;
            let Some(t) = classify(&m.key) else { continue };
            match t.kind {
                Kind::Frame => {
                    last.insert(t.cell.to_string(), m.data);
                }
                Kind::Attempt => {
                    let Ok(a) = decode::<AttemptRecord>(&m.data) else { continue };
                    let frame = last.remove(t.cell);
                    if a.experiment != experiment {
                        continue;
                    }
                    let key = TrialKey { method: a.method, set: a.set, lighting: a.lighting, trial: a.trial };
                    let id = (key, a.attempt);
                    let Some(row) = want.get(&id) else { continue };
                    let frame = frame.and_then(|b| decode::<RgbdFrame>(&b).ok()).filter(|f| f.seed == a.seed);
                    if let Some(frame) = frame {
                        out.insert(id, shot(&frame, row.grasp.as_ref(), row.success, jaw_m, Source::Recording)?);
                    }
                }
                _ => {}
            }
        }
    }
    Ok(out)
}

/// The frame of attempt `plan` rendered again: the cell reset with the attempt's seed and
/// objects, the capture under its lighting with its seed, as the runner asks the cell.
pub fn render_again(
    cfg: &CellConfig,
    home: &[f64; glint_shared::robot::DOF],
    renderer: &Renderer,
    plan: &AttemptPlan,
    lighting: &str,
) -> anyhow::Result<RgbdFrame> {
    let scene = ArmSim::new(cfg, *home).reset(plan.seed, &plan.selection())?;
    let render = renderer.render(&scene, lighting, plan.seed, None)?;
    Ok(renderer.frame(&render, lighting, plan.seed, scene.seed, 0))
}

/// The pictures of every attempt in `want` that `have` lacks, rendered again (attempts
/// side by side: each its own scene, so the same bytes whatever the thread count). An
/// attempt that cannot be rendered (a catalogue without its objects, say) is left without
/// a picture; the reasons are returned.
pub fn rendered(
    cfg: &CellConfig,
    e: &Experiment,
    rows: &[AttemptRow],
    want: &HashMap<AttemptId, &AttemptRow>,
    have: &mut HashMap<AttemptId, Shot>,
    jaw_m: f64,
) -> anyhow::Result<Vec<String>> {
    let mut plans: Vec<(AttemptId, AttemptPlan)> = Vec::new();
    crate::runner::work::rebuild(e, rows, |r, plan| {
        let id = (r.key.clone(), r.attempt);
        if want.contains_key(&id) && !have.contains_key(&id) {
            plans.push((id, plan.clone()));
        }
    })?;
    if plans.is_empty() {
        return Ok(Vec::new());
    }
    let home = Planner::new(cfg)?.home;
    let renderer = Renderer::new(cfg)?;
    let bar = crate::work::bar(plans.len() as u64, &format!("{}: frames rendered again", e.name));
    let shots: Vec<(AttemptId, anyhow::Result<Shot>)> = plans
        .into_par_iter()
        .map(|(id, plan)| {
            let row = want[&id];
            let s = render_again(cfg, &home, &renderer, &plan, &id.0.lighting)
                .and_then(|frame| shot(&frame, row.grasp.as_ref(), row.success, jaw_m, Source::Rendered));
            bar.inc(1);
            (id, s)
        })
        .collect();
    bar.finish_and_clear();
    let mut failed = Vec::new();
    for (id, s) in shots {
        match s {
            Ok(s) => {
                have.insert(id, s);
            }
            Err(err) => {
                failed.push(format!("{} attempt {}: no picture, rendering it again failed: {err:#}", id.0, id.1))
            }
        }
    }
    Ok(failed)
}

/// Where a report's pictures come from.
#[derive(Debug, Clone)]
pub struct Pictures<'a> {
    /// The cell's configuration (the camera and lighting that render a frame again).
    pub cfg: &'a CellConfig,
    /// The run's recording, its files in order (none: every frame is rendered again).
    pub recordings: &'a [PathBuf],
    /// Failed attempts shown per experiment at most.
    pub max_failures: usize,
}

/// An experiment's gallery: the attempts shown (indices into its rows), their pictures,
/// how many failures were left out, and why an attempt shown has no picture.
#[derive(Debug, Default)]
pub struct Gallery {
    pub shown: Vec<usize>,
    pub shots: HashMap<AttemptId, Shot>,
    pub left_out: usize,
    pub unpictured: Vec<String>,
}

/// The gallery of experiment `e`: pictures from the recording where it has the attempt,
/// rendered again for the others.
pub fn gallery(p: &Pictures, e: &Experiment, rows: &[AttemptRow]) -> anyhow::Result<Gallery> {
    let (shown, left_out) = chosen(rows, p.max_failures);
    let want: HashMap<AttemptId, &AttemptRow> =
        shown.iter().map(|&i| ((rows[i].key.clone(), rows[i].attempt), &rows[i])).collect();
    let jaw_m = glint_shared::robot::Sawyer::load()?.max_grasp_width_m();
    let mut shots = recorded(p.recordings, &e.name, &want, jaw_m)?;
    let unpictured = rendered(p.cfg, e, rows, &want, &mut shots, jaw_m)?;
    Ok(Gallery { shown, shots, left_out, unpictured })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_failure_and_an_even_sample_of_successes_are_chosen() {
        let key = TrialKey { method: "m".into(), set: "s".into(), lighting: "standard".into(), trial: 0 };
        let row = |i: u32, success: bool| AttemptRow::bare(key.clone(), i, success);
        // 10 failures, 100 successes.
        let rows: Vec<AttemptRow> = (0..110).map(|i| row(i, i % 11 != 0)).collect();
        let (all, left) = chosen(&rows, usize::MAX);
        assert_eq!(left, 0);
        assert_eq!(all.iter().filter(|&&i| !rows[i].success).count(), 10);
        assert_eq!(all.iter().filter(|&&i| rows[i].success).count(), SUCCESS_SAMPLE);
        // Four failures of ten, spread over the records (0, 22, 55, 77: every method of
        // a long experiment gets its share), six left out.
        let (some, left) = chosen(&rows, 4);
        let failed: Vec<usize> = some.into_iter().filter(|&i| !rows[i].success).collect();
        assert_eq!((failed, left), (vec![0, 22, 55, 77], 6));
        assert_eq!(SUCCESS_SAMPLE, 24);
    }
}
