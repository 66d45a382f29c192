//! `glint data teacher` and `glint train teacher` (its check: `glint check teacher`).

use std::path::{Path, PathBuf};

use glint_arm::ArmSim;
use glint_camera::Renderer;
use glint_perception::dataset::{Dataset, Labeller, Manifest, ROBUST, Sample, SceneInfo};
use glint_perception::heightmap::HeightMap;
use glint_perception::train::TrainConfig;
use glint_planner::Planner;
use glint_shared::config::CellConfig;
use glint_shared::grasp_quality::{Jaw, QualityParams};
use glint_shared::msg::ObjectSelection;
use glint_shared::rng::Rng;

use crate::models::cell_grid;
use crate::work::{bar, parallel};

/// What `glint data teacher` makes.
#[derive(Debug, Clone)]
pub struct DataArgs {
    pub out: PathBuf,
    pub scenes: usize,
    pub per_scene: usize,
    pub seed: u64,
    pub threads: usize,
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
    let renderer = Renderer::new(cfg)?;
    let grid = cell_grid(cfg);
    let labeller = Labeller {
        grid,
        jaw: Jaw::sawyer(&planner.robot),
        params: QualityParams::default(),
        max_width_m: planner.robot.max_grasp_width_m(),
        min_tcp_m: cfg.planner.min_tcp_height_m,
        half_size: glint_shared::cell::CellGeometry::new(cfg).half_size,
    };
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
        let samples = labeller.label_scene(&hm, &scene.objects, s as u32, seed, a.per_scene, &mut r)?;
        let objs: Vec<_> = scene.objects.iter().filter(|o| o.in_workspace).collect();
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
    let positives = samples.iter().filter(|s| glint_perception::dataset::is_robust(s.quality)).count();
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
            labeller.params.samples, labeller.params.friction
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
        "command": format!("glint train teacher --data {} --out {} --seed {} --epochs {} --device {}", data.display(), out.display(), tc.seed, tc.epochs, tc.device),
        "train_config": tc,
        "trainer": tc.device.trainer(),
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
