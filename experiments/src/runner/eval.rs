//! `glint experiment eval isolated`: success per test category through the whole cell over Zenoh,
//! each test object alone, several times: a thin front of the runner (an isolated
//! experiment, an in-memory store), with `--explain` a pass over the rows it recorded.

use std::sync::{Arc, Mutex};

use anyhow::Context;

use glint_shared::catalogue::Catalogue;
use glint_shared::config::CellConfig;
use glint_shared::msg::{Grasp, ObjectSelection};

use crate::runner::spec::{Experiment, PaperTable, PolicySpec, Protocol, Timeouts};
use crate::runner::store::{AttemptRow, Store};
use crate::runner::{Cells, execute};

#[derive(Debug, Clone)]
pub struct EvalOptions {
    pub method: String,
    pub policy: String,
    pub per_object: usize,
    pub seed: u64,
    pub scenario: String,
    pub sets: Vec<String>,
    /// Per attempt: what the depth camera gave on the object and where the grasp went
    /// (renders each scene once more in-process, with the frame's seed).
    pub explain: bool,
}

/// What the depth camera gave on the one object of an isolated scene, and where the
/// grasp went: the evidence for why depth-only grasping succeeds or fails.
#[derive(Debug, Clone, Copy)]
struct Evidence {
    /// Object pixels with any depth, and within 1 cm of the true surface.
    with_depth: f64,
    within: f64,
    /// At the grasp centre's pixel: on the object's silhouette, and the depth there.
    centre_on_object: bool,
    centre: PixelDepth,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum PixelDepth {
    True,
    Hole,
    Wrong,
    Outside,
}

fn evidence(r: &glint_camera::Render, model: &glint_camera::model::CameraModel, g: Option<&Grasp>) -> Evidence {
    // The isolated scene's one object has mask code 10.
    let obj: Vec<usize> = (0..r.mask.len()).filter(|i| r.mask[*i] == 10).collect();
    let n = obj.len().max(1) as f64;
    let ok = |i: usize| r.depth[i] > 0.0 && (r.depth[i] - r.truth_depth[i]).abs() <= 0.01;
    let with_depth = obj.iter().filter(|i| r.depth[**i] > 0.0).count() as f64 / n;
    let within = obj.iter().filter(|i| ok(**i)).count() as f64 / n;
    let mut e = Evidence { with_depth, within, centre_on_object: false, centre: PixelDepth::Outside };
    let Some(g) = g else { return e };
    let p = nalgebra::Point3::new(g.x_m, g.y_m, g.z_m.unwrap_or(0.0).max(0.0));
    let Some((u, v, _)) = model.project(&p) else { return e };
    let (w, h) = (r.width as i64, r.height as i64);
    let (u, v) = (u.round() as i64, v.round() as i64);
    if u < 0 || v < 0 || u >= w || v >= h {
        return e;
    }
    let i = (v * w + u) as usize;
    e.centre_on_object = r.mask[i] == 10;
    e.centre = if r.depth[i] <= 0.0 {
        PixelDepth::Hole
    } else if ok(i) {
        PixelDepth::True
    } else {
        PixelDepth::Wrong
    };
    e
}

/// Success rates of attempts grouped by a key, as "key k/n".
fn rates_by<K: Ord + std::fmt::Display>(rows: &[(K, bool)]) -> String {
    let mut keys: Vec<&K> = rows.iter().map(|r| &r.0).collect();
    keys.sort();
    keys.dedup();
    keys.iter()
        .map(|k| {
            let n = rows.iter().filter(|r| &r.0 == *k).count();
            let ok = rows.iter().filter(|r| &r.0 == *k && r.1).count();
            format!("{k} {ok}/{n}")
        })
        .collect::<Vec<_>>()
        .join(", ")
}

/// Mean and (population) standard deviation.
pub fn mean_sd(v: &[f64]) -> (f64, f64) {
    let n = v.len().max(1) as f64;
    let m = v.iter().sum::<f64>() / n;
    (m, (v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / n).sqrt())
}

impl EvalOptions {
    /// The experiment `glint experiment eval isolated` hands to the runner: the isolated protocol, so
    /// its scenes are those of `experiments/isolated.toml` at the same seed.
    pub fn experiment(&self) -> Experiment {
        let crop = (self.policy == "random-crop").then_some(glint_shared::msg::CropPolicy::PAPER);
        Experiment {
            name: "eval-isolated".into(),
            protocol: Protocol::Isolated,
            methods: vec![self.method.clone()],
            sets: self.sets.clone(),
            lighting: vec![self.scenario.clone()],
            trials: self.per_object as u32,
            seed: self.seed,
            paper_table: PaperTable::None,
            policy: PolicySpec {
                name: self.policy.clone(),
                crop_side_m: crop.map(|c| c.side_m),
                threshold: crop.map(|c| c.threshold),
                max_crops: crop.map(|c| c.max_crops),
            },
            clutter: None,
            sampled: None,
            timeouts: Timeouts::default(),
        }
    }
}

/// `--explain`: a pass over the recorded rows. Each attempt's scene is dropped again in
/// this process from its seed (the cell is deterministic) and rendered once more with the
/// frame's seed; what the depth camera gave on the object is set beside the grasp.
struct Explainer {
    renderer: glint_camera::Renderer,
    cfg: CellConfig,
    home: [f64; 7],
}

impl Explainer {
    fn new(cfg: &CellConfig) -> anyhow::Result<Self> {
        Ok(Self {
            renderer: glint_camera::Renderer::new(cfg).context("camera for --explain")?,
            cfg: cfg.clone(),
            home: glint_planner::Planner::new(cfg).context("home pose for --explain")?.home,
        })
    }

    fn explain(&self, r: &AttemptRow) -> anyhow::Result<Evidence> {
        let target = r.target.clone().context("an isolated row without its object")?;
        let mut arm = glint_arm::ArmSim::new(&self.cfg, self.home);
        let scene = arm
            .reset(r.seed, &ObjectSelection::Named { names: vec![target] })
            .map_err(|e| anyhow::anyhow!("explain: reset: {e}"))?;
        let frame = self.renderer.render_depth(&scene, r.seed).context("explain: render")?;
        let g = r.grasp.map(|g| Grasp {
            x_m: g.x_m,
            y_m: g.y_m,
            angle_rad: g.angle_rad,
            z_m: g.z_m,
            quality: None,
            ray_from_m: None,
        });
        Ok(evidence(&frame, &self.renderer.model, g.as_ref()))
    }
}

pub async fn isolated(cfg: &CellConfig, o: &EvalOptions) -> anyhow::Result<bool> {
    let e = o.experiment();
    e.validate(cfg)?;
    let store = Arc::new(Mutex::new(Store::in_memory(&e)?));
    let t0 = std::time::Instant::now();
    execute(cfg, &e, store.clone(), Cells::Local(1), None, &indicatif::ProgressBar::hidden()).await?;
    let rows = store.lock().map_err(|_| anyhow::anyhow!("store poisoned"))?.attempts()?;
    let explainer = if o.explain { Some(Explainer::new(cfg)?) } else { None };
    let cat = Catalogue::standard();
    let mut rates = Vec::new();
    for set in &o.sets {
        let objects = cat.set(set).with_context(|| format!("unknown set {set}"))?;
        let mine: Vec<&AttemptRow> = rows.iter().filter(|r| &r.key.set == set).collect();
        let (ok, n) = (mine.iter().filter(|r| r.success).count(), mine.len());
        let mut explained: Vec<(Evidence, f64, bool)> = Vec::new();
        // Attempt i of a trial is object i of the set; trial t its t-th attempt.
        for (i, obj) in objects.iter().enumerate() {
            let mut attempts: Vec<&&AttemptRow> = mine.iter().filter(|r| r.attempt as usize == i).collect();
            attempts.sort_by_key(|r| r.key.trial);
            let line: String = attempts.iter().map(|r| if r.success { '+' } else { '.' }).collect();
            if let Some(x) = &explainer {
                for r in &attempts {
                    let ev = x.explain(r)?;
                    let why = if r.success { "held" } else { &r.reason };
                    println!(
                        "    {} seed {}: depth on {:.2} of the object, within 1 cm {:.2}; grasp centre {} with {:?} depth, z {}: {why}",
                        obj.name,
                        r.seed,
                        ev.with_depth,
                        ev.within,
                        if ev.centre_on_object { "on the object" } else { "off the object" },
                        ev.centre,
                        r.grasp.and_then(|g| g.z_m).map_or("guarded".into(), |z| format!("{z:.3} m")),
                    );
                    explained.push((ev, obj.material.roughness, r.success));
                }
            }
            println!("  {:<28} {line}", obj.name);
        }
        let rate = ok as f64 / n.max(1) as f64;
        let per_trial: Vec<f64> = (0..o.per_object as u32)
            .map(|t| {
                let of: Vec<_> = mine.iter().filter(|r| r.key.trial == t).collect();
                of.iter().filter(|r| r.success).count() as f64 / of.len().max(1) as f64
            })
            .collect();
        let (mean, sd) = mean_sd(&per_trial);
        println!("{set:<18} {ok}/{n} = {rate:.3}; over {} trials {mean:.3} +- {sd:.3}", per_trial.len());
        if !explained.is_empty() {
            let by = |f: &dyn Fn(&(Evidence, f64, bool)) -> String| {
                rates_by(&explained.iter().map(|x| (f(x), x.2)).collect::<Vec<_>>())
            };
            println!("  held by depth at the grasp centre: {}", by(&|x| format!("{:?}", x.0.centre)));
            println!(
                "  held by the object's pixels within 1 cm: {}",
                by(&|x| match x.0.within {
                    w if w < 0.1 => "<0.1".into(),
                    w if w < 0.3 => "0.1-0.3".into(),
                    _ => ">=0.3".into(),
                })
            );
            if set.contains("specular") {
                println!(
                    "  held by roughness: {}",
                    by(&|x| if x.1 <= 0.1 { "polished(<=0.1)".into() } else { "brushed(>0.1)".into() })
                );
            }
        }
        rates.push((set.clone(), rate, n));
    }
    let opaque = rates.iter().find(|r| r.0 == "test-opaque").map(|r| r.1);
    let pass = opaque.is_some_and(|r| r >= 0.85) && o.per_object >= 5;
    println!(
        "summary: {} success through the cell ({} policy, {} attempts per object, {:.0} s): {} (need opaque >= 0.85, >= 5 per object): {}",
        o.method,
        o.policy,
        o.per_object,
        t0.elapsed().as_secs_f64(),
        rates.iter().map(|r| format!("{} {:.3}", r.0.trim_start_matches("test-"), r.1)).collect::<Vec<_>>().join(", "),
        if pass { "PASS" } else { "FAIL" }
    );
    Ok(pass)
}

#[cfg(test)]
mod tests {
    #[test]
    fn trials_are_summarised_by_their_mean_and_population_spread() {
        let (m, sd) = super::mean_sd(&[0.8, 1.0, 0.8, 1.0]);
        assert!((m - 0.9).abs() < 1e-12 && (sd - 0.1).abs() < 1e-12, "{m} {sd}");
    }
}
