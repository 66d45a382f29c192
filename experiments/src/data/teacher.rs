//! `glint data teacher` and `glint train teacher` (its check: `crate::checks::teacher`).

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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn one_grasp_in_four_lies_anywhere_half_are_perturbed_truth() {
        let kinds: Vec<_> = (0..8).map(SampleKind::of).collect();
        use SampleKind::*;
        assert_eq!(kinds, [Truth, Near, Truth, Anywhere, Truth, Near, Truth, Anywhere]);
    }
}
