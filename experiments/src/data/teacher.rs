//! `glint data teacher`, `glint train teacher`, `glint check teacher`.

use std::path::{Path, PathBuf};

use glint_arm::ArmSim;
use glint_camera::Renderer;
use glint_perception::heightmap::{Grid, HeightMap};
use glint_perception::net::{CROP, Weights};
use glint_perception::policy::{angle_bin, bin_angle, depth_bins};
use glint_perception::train::{Dataset, Manifest, ROBUST, Sample, SceneInfo, TrainConfig};
use glint_planner::Planner;
use glint_shared::config::CellConfig;
use glint_shared::grasp_quality::{Jaw, MetricScene, QualityParams, robust_quality};
use glint_shared::grasp_truth::truth_grasps;
use glint_shared::msg::{Grasp, ObjectSelection};
use glint_shared::rng::Rng;
use indicatif::{ProgressBar, ProgressStyle};

use crate::checks::trials::parallel;

/// What `glint data teacher` makes.
#[derive(Debug, Clone)]
pub struct DataArgs {
    pub out: PathBuf,
    pub scenes: usize,
    pub per_scene: usize,
    pub seed: u64,
    pub threads: usize,
}

pub(crate) fn bar(n: u64, what: &str) -> ProgressBar {
    let b = ProgressBar::new(n);
    b.set_style(
        ProgressStyle::with_template(&format!("{what} {{bar:40}} {{pos}}/{{len}} [{{elapsed}} < {{eta}}] {{msg}}"))
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    b
}

/// The grid perception uses for this cell.
pub fn cell_grid(cfg: &CellConfig) -> Grid {
    let [hx, hy] = glint_shared::cell::CellGeometry::new(cfg).half_size;
    Grid::centred(hx, hy, CROP / 2)
}

/// Where a scene's k-th labelled grasp is drawn.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SampleKind {
    /// A ground-truth grasp of an object, perturbed (mostly positives).
    Truth,
    /// Anywhere within 5 cm of an object (its rims, the table beside it, shadow holes).
    Near,
    /// Anywhere in the workspace: bare table far from every object and the sensor's holes
    /// there, which the teacher otherwise never saw (issue 19: it scored bare table at a
    /// median 0.11 and in-front readings at up to 0.58, where its labels say nothing).
    Anywhere,
}

/// One grasp in `ANYWHERE_EVERY` is drawn anywhere in the workspace.
pub const ANYWHERE_EVERY: usize = 4;

impl SampleKind {
    /// Even grasps are perturbed ground truth, the rest near an object, except every
    /// `ANYWHERE_EVERY`-th, which lies anywhere.
    pub fn of(k: usize) -> Self {
        if k % ANYWHERE_EVERY == ANYWHERE_EVERY - 1 {
            Self::Anywhere
        } else if k.is_multiple_of(2) {
            Self::Truth
        } else {
            Self::Near
        }
    }
}

struct SceneData {
    info: SceneInfo,
    map: Vec<f32>,
    samples: Vec<Sample>,
}

/// Seeded scenes of the opaque training objects (every other one isolated, the rest clutter
/// of 2 to 5), rendered by the camera's depth model, with labelled grasps on the network's
/// grid: half perturbed ground-truth grasps, half random grasps near an object.
pub fn make_data(cfg: &CellConfig, a: &DataArgs) -> anyhow::Result<Dataset> {
    let planner = Planner::new(cfg)?;
    let jaw = Jaw::sawyer(&planner.robot);
    let params = QualityParams::default();
    let renderer = Renderer::new(cfg)?;
    let grid = cell_grid(cfg);
    let min_tcp = cfg.planner.min_tcp_height_m;
    let half_size = glint_shared::cell::CellGeometry::new(cfg).half_size;
    let held_from = a.scenes - (a.scenes * 15).div_ceil(100);
    let t0 = std::time::Instant::now();
    let pb = bar(a.scenes as u64, "teacher data");
    let made: Vec<anyhow::Result<SceneData>> = parallel(a.scenes, a.threads, |s| {
        let seed = a.seed * 1_000_000 + s as u64;
        let mut r = Rng::fork(seed, 3);
        let count = if s % 2 == 0 { 1 } else { 2 + r.below(4) as u32 };
        let sel = ObjectSelection::FromSet { set: "train".into(), count };
        let scene = ArmSim::new(cfg, planner.home).reset(seed, &sel)?;
        // The teacher sees depth only: the colour pass is skipped (same depth).
        let render = renderer.render_depth(&scene, seed)?;
        let frame = renderer.frame(&render, "standard", seed, seed, 0);
        let hm = HeightMap::from_frame(&frame, &grid, None)?;
        let metric = MetricScene::new(&scene.objects).map_err(anyhow::Error::msg)?;
        let zs = depth_bins(&hm, min_tcp as f32);
        let objs: Vec<_> = scene.objects.iter().filter(|o| o.in_workspace).collect();
        let mut samples = Vec::with_capacity(a.per_scene);
        for k in 0..a.per_scene {
            if objs.is_empty() {
                break;
            }
            let o = objs[r.below(objs.len() as u64) as usize];
            let truth = truth_grasps(o, planner.robot.max_grasp_width_m(), min_tcp);
            let kind = SampleKind::of(k);
            let (x, y, angle, zb) = if kind == SampleKind::Truth && !truth.is_empty() {
                let t = &truth[r.below(truth.len() as u64) as usize].grasp;
                let tz = t.z_m.unwrap_or(min_tcp) as f32;
                let near = (0..zs.len()).min_by(|&i, &j| (zs[i] - tz).abs().total_cmp(&(zs[j] - tz).abs()));
                let zb = if r.below(2) == 0 { near.unwrap_or(0) } else { r.below(zs.len() as u64) as usize };
                (t.x_m + 0.006 * r.normal(), t.y_m + 0.006 * r.normal(), t.angle_rad + 0.15 * r.normal(), zb)
            } else if kind == SampleKind::Anywhere {
                (
                    r.uniform(-half_size[0], half_size[0]),
                    r.uniform(-half_size[1], half_size[1]),
                    r.uniform(0.0, std::f64::consts::PI),
                    r.below(zs.len() as u64) as usize,
                )
            } else {
                let p = o.pose.position_m;
                (
                    p[0] + r.uniform(-0.05, 0.05),
                    p[1] + r.uniform(-0.05, 0.05),
                    r.uniform(0.0, std::f64::consts::PI),
                    r.below(zs.len() as u64) as usize,
                )
            };
            let (row, col) = grid.nearest_corner(x, y);
            let half = (CROP / 2) as i64;
            if row < half || col < half || row + half > grid.rows as i64 || col + half > grid.cols as i64 {
                continue;
            }
            let bin = angle_bin(angle);
            let (gx, gy) = grid.corner(row as usize, col as usize);
            let g = Grasp {
                x_m: gx,
                y_m: gy,
                angle_rad: bin_angle(bin),
                z_m: Some(zs[zb] as f64),
                quality: None,
                ray_from_m: None,
            };
            let q = robust_quality(&metric, &g, &jaw, &params, seed * 131 + k as u64) as f32;
            samples.push(Sample {
                scene: s as u32,
                row: row as u16,
                col: col as u16,
                angle: bin as u8,
                depth_bin: zb as u8,
                z_m: zs[zb],
                quality: q,
            });
        }
        pb.inc(1);
        Ok(SceneData {
            info: SceneInfo {
                seed,
                objects: objs.iter().map(|o| o.spec.name.clone()).collect(),
                heldout: s >= held_from,
            },
            map: hm.h,
            samples,
        })
    });
    pb.finish_and_clear();
    let mut scenes = Vec::new();
    let mut maps = Vec::new();
    let mut samples = Vec::new();
    for d in made {
        let d = d?;
        scenes.push(d.info);
        maps.push(d.map);
        samples.extend(d.samples);
    }
    let positives = samples.iter().filter(|s| glint_perception::train::is_robust(s.quality)).count();
    let manifest = Manifest {
        schema: 1,
        made_by: format!("glint data teacher --scenes {} --per-scene {} --seed {}", a.scenes, a.per_scene, a.seed),
        seed: a.seed,
        object_set: "train".into(),
        scenario: "standard".into(),
        grid: [grid.x0, grid.y0, grid.res],
        rows: grid.rows,
        cols: grid.cols,
        scenes,
        samples: samples.len(),
        positives,
        label_metric: format!(
            "glint_shared::grasp_quality::robust_quality ({} perturbed copies, friction {}), robust >= {ROBUST}",
            params.samples, params.friction
        ),
        seconds: t0.elapsed().as_secs_f64(),
    };
    Ok(Dataset { manifest, maps, samples })
}

/// `glint data teacher`.
pub fn teacher_data(cfg: &CellConfig, a: &DataArgs) -> anyhow::Result<bool> {
    let ds = make_data(cfg, a)?;
    ds.save(&a.out)?;
    let m = &ds.manifest;
    println!(
        "summary: {} scenes ({} held out), {} grasps, {:.1}% robust, {:.0} s -> {}",
        m.scenes.len(),
        m.scenes.iter().filter(|s| s.heldout).count(),
        m.samples,
        100.0 * m.positives as f64 / m.samples.max(1) as f64,
        m.seconds,
        a.out.display()
    );
    Ok(m.samples > 0)
}

/// `glint train teacher`.
pub fn train_teacher(data: &Path, out: &Path, tc: &TrainConfig) -> anyhow::Result<bool> {
    let ds = Dataset::load(data)?;
    let (tr, va) = ds.split();
    println!("training on {} grasps, validating on {} from held-out scenes", tr.len(), va.len());
    let steps = (tr.len() / tc.batch * tc.epochs) as u64;
    let pb = bar(steps, "train teacher");
    let t0 = std::time::Instant::now();
    let (w, history) = glint_perception::train::train(&ds, tc, |p| {
        pb.inc(1);
        if p.step % 20 == 0 {
            pb.set_message(format!("epoch {} loss {:.4}", p.epoch + 1, p.loss));
        }
    })?;
    pb.finish_and_clear();
    for (e, m) in history.iter().enumerate() {
        println!(
            "  epoch {}: held-out AP {:.3}, precision {:.3}, recall {:.3}, accuracy {:.3}, loss {:.4}",
            e + 1,
            m.average_precision,
            m.precision,
            m.recall,
            m.accuracy,
            m.loss
        );
    }
    std::fs::create_dir_all(out)?;
    w.save(&out.join("weights.cbor"))?;
    let last = history.last().cloned().unwrap_or_default();
    let prov = serde_json::json!({
        "command": format!("glint train teacher --data {} --out {} --seed {} --epochs {}", data.display(), out.display(), tc.seed, tc.epochs),
        "train_config": tc,
        "architecture": glint_perception::net::ARCH,
        "input_mean": w.input_mean,
        "input_std": w.input_std,
        "data": { "made_by": ds.manifest.made_by, "scenes": ds.manifest.scenes.len(), "samples": ds.manifest.samples,
                  "positives": ds.manifest.positives, "label_metric": ds.manifest.label_metric,
                  "train_samples": tr.len(), "heldout_samples": va.len() },
        "heldout_metrics_per_epoch": history,
        "seconds": t0.elapsed().as_secs_f64(),
    });
    std::fs::write(out.join("teacher.json"), serde_json::to_string_pretty(&prov)?)?;
    println!(
        "summary: held-out AP {:.3} (need >= 0.8), precision {:.3}, recall {:.3}, {:.0} s -> {}",
        last.average_precision,
        last.precision,
        last.recall,
        t0.elapsed().as_secs_f64(),
        out.display()
    );
    Ok(last.average_precision >= 0.8)
}

/// Loads teacher weights, naming where they were looked for and the command that makes
/// them when they are missing.
pub fn load_weights(path: &Path) -> anyhow::Result<Weights> {
    Weights::load(path).map_err(|e| {
        anyhow::anyhow!(
            "{e}; {} (make them with `glint data teacher` then `glint train teacher`)",
            glint_shared::paths::searched(path)
        )
    })
}

/// A config's relative path from the working directory or the data directory
/// ([`glint_shared::paths`]; the config loader has anchored those beside its file).
pub fn resolve(p: &str) -> PathBuf {
    glint_shared::paths::resolve(p)
}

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
            let metric = MetricScene::new(&scene.objects).map_err(anyhow::Error::msg)?;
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
    fn one_grasp_in_four_lies_anywhere_half_are_perturbed_truth() {
        let kinds: Vec<_> = (0..8).map(SampleKind::of).collect();
        use SampleKind::*;
        assert_eq!(kinds, [Truth, Near, Truth, Anywhere, Truth, Near, Truth, Anywhere]);
    }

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
