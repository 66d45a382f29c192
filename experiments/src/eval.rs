//! `glint eval isolated`: success per test category through the whole cell over Zenoh
//! (capture -> propose -> plan -> execute), each test object alone, several times.

use std::time::Duration;

use anyhow::Context;

use glint_shared::catalogue::Catalogue;
use glint_shared::config::CellConfig;
use glint_shared::msg::{Grasp, GraspOutcome, ObjectSelection};

use crate::cell::{RunningCell, SIM_NODES};
use crate::client::CellClient;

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

/// One attempt through the cell: capture, propose, plan, execute. Gives the proposed
/// grasp (if any) and the outcome: `Err` when perception found no grasp or the planner
/// refused it (a failed attempt, with the reason).
pub async fn attempt(
    client: &mut CellClient,
    scenario: &str,
    method: &str,
    policy: &str,
    seed: u64,
    joints: [f64; 7],
) -> anyhow::Result<(Option<Grasp>, Result<GraspOutcome, String>)> {
    let frame = client.capture(scenario, Some(seed)).await.context("capture")?;
    let p = client.propose(frame, method, policy, seed).await.context("propose")?;
    let Some(g) = p.grasp else { return Ok((None, Err(format!("no grasp: {}", p.reason)))) };
    match client.plan(g.clone(), Some(joints)).await {
        Ok(plan) => Ok((Some(g), Ok(client.execute(plan).await.context("execute")?))),
        Err(e) => Ok((Some(g), Err(format!("not planned: {e}")))),
    }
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

pub async fn isolated(cfg: &CellConfig, o: &EvalOptions) -> anyhow::Result<bool> {
    let mut cell = RunningCell::start(cfg, &SIM_NODES).await?;
    cell.wait_ready(cfg, &SIM_NODES, Duration::from_secs(30)).await?;
    let mut client = CellClient::connect(cfg, Duration::from_secs(5)).await?;
    let cat = Catalogue::standard();
    let renderer =
        if o.explain { Some(glint_camera::Renderer::new(cfg).context("camera for --explain")?) } else { None };
    let t0 = std::time::Instant::now();
    let mut rates = Vec::new();
    for set in &o.sets {
        let objects = cat.set(set).with_context(|| format!("unknown set {set}"))?;
        let (mut ok, mut n) = (0usize, 0usize);
        // Trial t is attempt t on every object of the set (the paper's trials).
        let mut per_trial = vec![(0usize, 0usize); o.per_object];
        let mut explained: Vec<(Evidence, f64, bool)> = Vec::new();
        for (i, obj) in objects.iter().enumerate() {
            let mut line = String::new();
            for (t, trial) in per_trial.iter_mut().enumerate() {
                let seed = o.seed + 1000 * i as u64 + t as u64;
                let scene = client
                    .reset(seed, ObjectSelection::Named { names: vec![obj.name.clone()] })
                    .await
                    .context("reset")?;
                let (g, r) = attempt(&mut client, &o.scenario, &o.method, &o.policy, seed, scene.joints_rad).await?;
                let good = matches!(&r, Ok(out) if out.held && out.invalid.is_none());
                ok += good as usize;
                n += 1;
                trial.0 += good as usize;
                trial.1 += 1;
                line.push(if good { '+' } else { '.' });
                if let Some(renderer) = &renderer {
                    // The camera node renders the same scene with the same seed.
                    let frame = renderer.render_depth(&scene, seed).context("explain: render")?;
                    let e = evidence(&frame, &renderer.model, g.as_ref());
                    let why = match &r {
                        Ok(_) if good => "held".to_string(),
                        Ok(out) => out.invalid.clone().unwrap_or_else(|| "not held".into()),
                        Err(e) => e.clone(),
                    };
                    println!(
                        "    {} seed {seed}: depth on {:.2} of the object, within 1 cm {:.2}; grasp centre {} with {:?} depth, z {}: {why}",
                        obj.name,
                        e.with_depth,
                        e.within,
                        if e.centre_on_object { "on the object" } else { "off the object" },
                        e.centre,
                        g.as_ref().and_then(|g| g.z_m).map_or("guarded".into(), |z| format!("{:.3} m", z)),
                    );
                    explained.push((e, obj.material.roughness, good));
                }
            }
            println!("  {:<28} {line}", obj.name);
        }
        let rate = ok as f64 / n.max(1) as f64;
        let (mean, sd) = mean_sd(&per_trial.iter().map(|(k, m)| *k as f64 / (*m).max(1) as f64).collect::<Vec<_>>());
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
    cell.stop().await;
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
