//! `glint check teacher`: the depth teacher's average precision on fresh held-out scenes,
//! its top grasp on the real PrimeSense frames, and its score on bare table and at the
//! sensor's artefacts.

use std::path::{Path, PathBuf};

use glint_arm::ArmSim;
use glint_camera::Renderer;
use glint_perception::dataset::ROBUST;
use glint_perception::heightmap::HeightMap;
use glint_perception::net::Weights;
use glint_perception::policy::{bin_angle, depth_bins};
use glint_planner::Planner;
use glint_shared::config::CellConfig;
use glint_shared::grasp_quality::{Jaw, MetricScene, QualityParams, robust_quality};
use glint_shared::msg::{Grasp, ObjectSelection};

use crate::data::teacher::{DataArgs, make_data};
use crate::models::{cell_grid, load_weights};

/// Top grasp of the teacher on each real frame: (frame, pixel, on the segmask).
pub fn real_frame_grasps(cfg: &CellConfig, w: &Weights, dir: &Path) -> anyhow::Result<Vec<(usize, [f64; 2], bool)>> {
    use glint_perception::{Perception, Policy};
    let p = Perception::new(cfg, w)?;
    let mut out = Vec::new();
    for f in crate::checks::real::read_frames(dir)? {
        let (i, k, depth) = (f.index, f.intrinsics, &f.depth);
        let pose = glint_perception::heightmap::pose_from_table(depth, &k)?;
        let hm = HeightMap::from_depth(depth, &k, &pose, &p.grid)?;
        let inv = pose.inverse();
        let c = p.choose(&hm, Policy::Argmax, |x, y, z| {
            let q = inv * nalgebra::Point3::new(x, y, z);
            ([k.fx * q.x / q.z + k.cx, k.fy * q.y / q.z + k.cy], q.z)
        });
        let on = c.grasp.is_some() && f.on_mask(c.pixel);
        out.push((i, c.pixel, on));
    }
    Ok(out)
}

/// `glint check teacher`: average precision on freshly made held-out opaque scenes (seeds
/// never used for training) and the real-frame check.
pub fn check_teacher(cfg: &CellConfig, weights: &Path, scenes: usize, threads: usize) -> anyhow::Result<bool> {
    let w = load_weights(weights)?;
    let a = DataArgs { out: PathBuf::new(), scenes, per_scene: 96, seed: 9_999, threads };
    let mut ds = make_data(cfg, &a)?;
    for s in &mut ds.manifest.scenes {
        s.heldout = true;
    }
    let device = glint_perception::device();
    let net = w.to_net(&device)?;
    let idx: Vec<usize> = (0..ds.samples.len()).collect();
    let m = glint_perception::train::evaluate(&net, &ds, &idx, w.input_mean, w.input_std, &device);
    println!(
        "held-out opaque scenes (seed {}): {} grasps, {} robust: AP {:.3}, precision {:.3}, recall {:.3}, accuracy {:.3}",
        a.seed, m.samples, m.positives, m.average_precision, m.precision, m.recall, m.accuracy
    );
    print_background(&background(cfg, &w, BACKGROUND_SCENES, 8_000)?);
    let dir = crate::checks::real::real_frames_dir();
    let real = if dir.join("depth_0.npy").exists() {
        let r = real_frame_grasps(cfg, &w, &dir)?;
        for (i, px, on) in &r {
            println!(
                "  real frame {i}: top grasp at pixel ({:.0}, {:.0}) {}",
                px[0],
                px[1],
                if *on { "on the object" } else { "OFF the object" }
            );
        }
        Some(r.iter().filter(|r| r.2).count())
    } else {
        println!("  real frames: ABSENT at {} (set GLINT_REAL_FRAMES); not checked", dir.display());
        None
    };
    let pass = m.average_precision >= 0.8 && real.is_some_and(|n| n >= 4);
    println!(
        "summary: held-out AP {:.3} (need >= 0.8), real frames {} (need >= 4/5 on the segmask): {}",
        m.average_precision,
        real.map_or("absent".into(), |n| format!("{n}/5")),
        if pass { "PASS" } else { "FAIL" }
    );
    Ok(pass)
}

/// The teacher's score where there is nothing to grasp, and what its label metric says
/// there: per category, the best score over angles and grasp heights of every output cell
/// whose grasp centre lies on bare table (the truth), split into cells with a sound depth
/// reading and no object within `BARE_CLEAR_M`, and cells at a sensor artefact (a hole or a
/// reading more than `ARTEFACT_M` from the truth in the 2 x 2 cells at the centre).
#[derive(Debug, Clone, Default)]
pub struct Background {
    pub bare: Vec<f32>,
    pub artefact: Vec<f32>,
    /// The label metric's robustness of each cell's best grasp, same order.
    pub bare_label: Vec<f32>,
    pub artefact_label: Vec<f32>,
}

/// Single-object scenes per category for the background figures of `glint check teacher`.
pub const BACKGROUND_SCENES: usize = 8;
/// Bare-table cells lie this far from every object cell (beyond an open jaw's reach).
pub const BARE_CLEAR_M: f64 = 0.06;
/// A reading this far from the true height is an artefact, m.
pub const ARTEFACT_M: f32 = 0.01;

/// [`Background`] over `scenes` single-object scenes of each test category.
pub fn background(
    cfg: &CellConfig,
    w: &Weights,
    scenes: usize,
    seed: u64,
) -> anyhow::Result<Vec<(String, Background)>> {
    use glint_perception::net::ANGLES;
    use glint_perception::pairs::OBJECT_M;
    use glint_perception::policy::{ScoreMap, Teacher};
    let planner = Planner::new(cfg)?;
    let jaw = Jaw::sawyer(&planner.robot);
    let params = QualityParams::default();
    let renderer = Renderer::new(cfg)?;
    let grid = cell_grid(cfg);
    let half_size = glint_shared::cell::CellGeometry::new(cfg).half_size;
    let teacher = Teacher::from_weights(w, glint_perception::device())?;
    let min_tcp = cfg.planner.min_tcp_height_m as f32;
    let cat = glint_shared::catalogue::Catalogue::standard();
    let clear = (BARE_CLEAR_M / grid.res).ceil() as i64;
    let mut out = Vec::new();
    for name in ["opaque", "transparent", "specular"] {
        let set = cat.set(&format!("test-{name}")).unwrap_or_default();
        anyhow::ensure!(!set.is_empty(), "no test set for category {name}");
        let mut b = Background::default();
        for s in 0..scenes {
            let spec = &set[s % set.len()];
            let sseed = seed + s as u64;
            let scene = ArmSim::new(cfg, planner.home)
                .reset(sseed, &ObjectSelection::Named { names: vec![spec.name.clone()] })?;
            let render = renderer.render_depth(&scene, sseed)?;
            let frame = renderer.frame(&render, "standard", sseed, sseed, 0);
            let hm = HeightMap::from_frame(&frame, &grid, None)?;
            let pose = frame.camera_pose.to_isometry();
            let truth = HeightMap::from_depth(&render.truth_depth, &frame.intrinsics, &pose, &grid)?;
            let metric = MetricScene::new(&scene.objects)?;
            let zs = depth_bins(&hm, min_tcp);
            let map = teacher.score(&hm, &zs);
            let object = |r: i64, c: i64| {
                r >= 0
                    && c >= 0
                    && (r as usize) < grid.rows
                    && (c as usize) < grid.cols
                    && truth.at(r as usize, c as usize) > OBJECT_M
            };
            for i in 0..map.oh {
                for j in 0..map.ow {
                    let (r, c) = ScoreMap::corner(i, j);
                    let (x, y) = grid.corner(r, c);
                    if x.abs() > half_size[0] || y.abs() > half_size[1] {
                        continue;
                    }
                    let centre = [(r - 1, c - 1), (r - 1, c), (r, c - 1), (r, c)];
                    if centre.iter().any(|&(rr, cc)| object(rr as i64, cc as i64)) {
                        continue;
                    }
                    let artefact = centre.iter().any(|&(rr, cc)| {
                        let q = rr * grid.cols + cc;
                        !hm.valid[q] || (hm.h[q] - truth.h[q]).abs() > ARTEFACT_M
                    });
                    let near =
                        (-clear..=clear).any(|dr| (-clear..=clear).any(|dc| object(r as i64 + dr, c as i64 + dc)));
                    if !artefact && near {
                        continue;
                    }
                    let (mut p, mut best) = (f32::NEG_INFINITY, (0, 0));
                    for (zb, _) in zs.iter().enumerate() {
                        for k in 0..ANGLES {
                            let v = map.get(zb, k, i, j);
                            if v > p {
                                (p, best) = (v, (zb, k));
                            }
                        }
                    }
                    let g = Grasp {
                        x_m: x,
                        y_m: y,
                        angle_rad: bin_angle(best.1),
                        z_m: Some(zs[best.0] as f64),
                        quality: None,
                        ray_from_m: None,
                    };
                    let label =
                        robust_quality(&metric, &g, &jaw, &params, sseed * 131 + (i * map.ow + j) as u64) as f32;
                    if artefact {
                        b.artefact.push(p);
                        b.artefact_label.push(label);
                    } else {
                        b.bare.push(p);
                        b.bare_label.push(label);
                    }
                }
            }
        }
        out.push((name.to_string(), b));
    }
    Ok(out)
}

/// The `q`-quantile of `v` (nearest rank), NaN when empty.
pub fn quantile(v: &[f32], q: f64) -> f32 {
    let mut s = v.to_vec();
    s.sort_by(f32::total_cmp);
    if s.is_empty() {
        return f32::NAN;
    }
    s[((q * (s.len() - 1) as f64).round() as usize).min(s.len() - 1)]
}

/// Prints [`background`]'s figures.
pub fn print_background(bg: &[(String, Background)]) {
    println!("teacher on bare table (nothing under the jaw; best score over angles and heights per cell):");
    println!(
        "  {:<12} {:>7} {:>7} {:>7} {:>7} {:>9}   {:>9} {:>7} {:>7} {:>7} {:>9}",
        "category", "bare", "median", "p95", "max", "label>=.5", "artefact", "median", "p95", "max", "label>=.5"
    );
    for (name, b) in bg {
        let robust = |l: &[f32]| l.iter().filter(|v| **v >= ROBUST).count();
        println!(
            "  {name:<12} {:>7} {:>7.3} {:>7.3} {:>7.3} {:>9}   {:>9} {:>7.3} {:>7.3} {:>7.3} {:>9}",
            b.bare.len(),
            quantile(&b.bare, 0.5),
            quantile(&b.bare, 0.95),
            quantile(&b.bare, 1.0),
            robust(&b.bare_label),
            b.artefact.len(),
            quantile(&b.artefact, 0.5),
            quantile(&b.artefact, 0.95),
            quantile(&b.artefact, 1.0),
            robust(&b.artefact_label)
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quantiles_are_nearest_rank() {
        let v = [5.0, 1.0, 3.0, 2.0, 4.0];
        assert_eq!(quantile(&v, 0.5), 3.0);
        assert_eq!(quantile(&v, 0.95), 5.0);
        assert!(quantile(&[], 0.5).is_nan());
    }

    #[test]
    fn bare_and_artefact_thresholds_are_the_documented_ones() {
        assert_eq!((BARE_CLEAR_M, ARTEFACT_M), (0.06, 0.01));
    }
}
