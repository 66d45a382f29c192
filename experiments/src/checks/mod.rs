//! `glint check ...`: each prints its figures, ends with one summary line, and returns
//! whether every figure meets what the issues require.
//!
//! This module: kinematics, the label metric, grasps in physics; [`sensor`] and [`colour`]:
//! the camera's depth and colour against their lines and the real frames; [`parallax`]:
//! the students' labels against the colour they see; [`real`]: the real PrimeSense frames;
//! [`trials`]: in-process scripted attempts (the planner and arm cores, no Zenoh).

pub mod colour;
pub mod parallax;
pub mod real;
pub mod sensor;
pub mod students;
pub mod teacher;
pub mod trials;

use glint_planner::Planner;
use glint_planner::check::ik_coverage;
use glint_shared::catalogue::Catalogue;
use glint_shared::config::CellConfig;
use glint_shared::robot::FK_VECTORS;

use crate::checks::trials::{GraspKind, Trial, scripted_attempt};
use crate::work::parallel;

/// A check's verdict on its summary line: PASS, or FAIL with the lines it failed.
pub(crate) fn verdict(failed: &[&str]) -> String {
    if failed.is_empty() { "PASS".to_string() } else { format!("FAIL ({})", failed.join("; ")) }
}

/// FK against sawyer.md §5 and IK coverage of the workspace.
pub fn kinematics(cfg: &CellConfig, nx: usize, ny: usize, angles: usize) -> anyhow::Result<bool> {
    let planner = Planner::new(cfg)?;
    println!("forward kinematics against `docs/sources.md` (Sawyer) (tolerance 1e-4 m, 1e-3 rad):");
    let mut fk_ok = true;
    let (mut worst_p, mut worst_a) = (0.0f64, 0.0f64);
    for v in &FK_VECTORS {
        let (dp, da) = v.errors(&planner.robot);
        let ok = dp < 1e-4 && da < 1e-3;
        fk_ok &= ok;
        worst_p = worst_p.max(dp);
        worst_a = worst_a.max(da);
        println!(
            "  {:<22} position error {:.2e} m, orientation error {:.2e} rad {}",
            v.name,
            dp,
            da,
            if ok { "ok" } else { "FAIL" }
        );
    }
    let heights = [0.02, 0.02 + cfg.planner.approach_height_m];
    println!(
        "inverse kinematics: {} x {} positions over the workspace, {angles} angles, TCP heights {:?} m, from the home pose:",
        nx, ny, heights
    );
    let c = ik_coverage(&planner, nx, ny, angles, &heights);
    println!(
        "  solved {}/{} ({:.2}%) within {} m and {} rad and the joint limits; worst accepted error {:.2e} m, {:.2e} rad; median {:.0} us per solve",
        c.solved,
        c.attempts,
        100.0 * c.rate(),
        cfg.planner.ik_position_tol_m,
        cfg.planner.ik_angle_tol_rad,
        c.worst_position_err_m,
        c.worst_angle_err_rad,
        c.median_us
    );
    for f in &c.failures {
        println!("  unsolved: x {:.3} y {:.3} z {:.3} angle {:.3}", f[0], f[1], f[2], f[3]);
    }
    let ik_ok = c.rate() >= 0.99 && c.positions >= 200;
    println!(
        "summary: FK {} ({} vectors, worst {:.1e} m / {:.1e} rad); IK {:.2}% of {} targets (need >= 99% over >= 200 positions): {}",
        if fk_ok { "ok" } else { "FAIL" },
        FK_VECTORS.len(),
        worst_p,
        worst_a,
        100.0 * c.rate(),
        c.attempts,
        if fk_ok && ik_ok { "PASS" } else { "FAIL" }
    );
    Ok(fk_ok && ik_ok)
}

fn rate(trials: &[Trial]) -> f64 {
    trials.iter().filter(|t| t.success()).count() as f64 / trials.len().max(1) as f64
}

fn describe(t: &Trial) -> String {
    match &t.outcome {
        Ok(o) if o.invalid.is_some() => {
            format!("invalid: {}", o.invalid.clone().unwrap_or_default())
        }
        Ok(o) if o.held => "held".into(),
        Ok(o) => format!("not held (gap {:.1} mm)", o.finger_gap_m * 1e3),
        Err(e) => e.clone(),
    }
}

/// Ground-truth and deliberately bad grasps on isolated opaque test objects.
pub fn grasps(cfg: &CellConfig, attempts: usize, threads: usize, seed: u64, verbose: bool) -> anyhow::Result<bool> {
    let planner = Planner::new(cfg)?;
    let cat = Catalogue::standard();
    let objects: Vec<String> = cat.set("test-opaque").unwrap_or_default().iter().map(|o| o.name.clone()).collect();
    let run = |kind: GraspKind| {
        parallel(attempts, threads, |i| {
            scripted_attempt(cfg, &planner, &objects[i % objects.len()], seed + i as u64, kind)
        })
    };
    let t0 = std::time::Instant::now();
    let truth = run(GraspKind::Truth);
    let guarded = run(GraspKind::TruthGuarded);
    let pad = run(GraspKind::OffsetAlongPad);
    let table = run(GraspKind::EmptyTable);
    let secs = t0.elapsed().as_secs_f64();
    println!(
        "isolated opaque test objects ({} distinct), dropped at random, seeds {seed}..{}:",
        objects.len().min(attempts),
        seed + attempts as u64 - 1
    );
    for (name, set) in [
        ("ground truth (known depth)", &truth),
        ("ground truth, guarded descent", &guarded),
        ("both pads off the object", &pad),
        ("empty table", &table),
    ] {
        let fails: Vec<&Trial> = set.iter().filter(|t| !t.success()).collect();
        println!("  {name:<32} {:>3}/{} succeeded ({:.1}%)", set.len() - fails.len(), set.len(), 100.0 * rate(set));
        if verbose || name.starts_with("ground") {
            for t in fails.iter().take(if verbose { usize::MAX } else { 5 }) {
                println!("      seed {} {}: {}", t.seed, t.object, describe(t));
            }
        }
    }
    let bad: Vec<Trial> = pad.iter().chain(&table).cloned().collect();
    let (rt, rb) = (rate(&truth), rate(&bad));
    let pass = rt >= 0.95 && rb <= 0.10 && attempts >= 100;
    println!(
        "summary: ground truth {:.1}% (need >= 95%), bad grasps {:.1}% (need <= 10%), {} attempts each, {:.1} s: {}",
        100.0 * rt,
        100.0 * rb,
        attempts,
        secs,
        if pass { "PASS" } else { "FAIL" }
    );
    Ok(pass)
}

/// One label-vs-physics comparison.
#[derive(Debug, Clone)]
struct LabelTrial {
    quality: f64,
    robust: bool,
    success: bool,
    verdict: String,
    /// Family of the object aimed at, and the grasp's TCP height, m.
    family: String,
    z_m: f64,
}

/// The label metric against physics rollouts on sampled grasps over training scenes
/// (issue 4: agreement >= 85%, and >= 90% of the grasps it calls robust hold).
pub fn labels(cfg: &CellConfig, grasps: usize, threads: usize, first_seed: u64, verbose: bool) -> anyhow::Result<bool> {
    use glint_shared::grasp_quality::{Jaw, MetricScene, QualityParams, robust_quality};
    use glint_shared::grasp_truth::truth_grasps;
    use glint_shared::msg::{Grasp, ObjectSelection};
    use glint_shared::rng::Rng;
    let planner = Planner::new(cfg)?;
    let jaw = Jaw::sawyer(&planner.robot);
    let params = QualityParams::default();
    let per_scene = 4;
    // Some sampled grasps cannot be planned (out of reach): sample 10% more scenes and keep
    // the first `grasps` trials in scene order.
    let scenes = (grasps + grasps / 10).div_ceil(per_scene);
    let t0 = std::time::Instant::now();
    let results: Vec<Vec<LabelTrial>> = parallel(scenes, threads, |s| {
        let seed = first_seed + s as u64;
        let count = if s % 3 == 0 { 3 } else { 1 };
        let sel = ObjectSelection::FromSet { set: "train".into(), count };
        let mut r = Rng::fork(seed, 7);
        let mut out = Vec::new();
        let Ok(scene) = glint_arm::ArmSim::new(cfg, planner.home).reset(seed, &sel) else { return out };
        let Ok(metric) = MetricScene::new(&scene.objects) else { return out };
        let objs: Vec<_> = scene.objects.iter().filter(|o| o.in_workspace).collect();
        if objs.is_empty() {
            return out;
        }
        for k in 0..per_scene {
            // A mix: perturbed ground-truth grasps (mostly good), and random grasps near
            // an object (often bad), so that both labels are well represented.
            let o = objs[r.below(objs.len() as u64) as usize];
            let truth = truth_grasps(o, planner.robot.max_grasp_width_m(), cfg.planner.min_tcp_height_m);
            let g = if k % 2 == 0 && !truth.is_empty() {
                let mut g = truth[r.below(truth.len() as u64) as usize].grasp.clone();
                g.x_m += 0.006 * r.normal();
                g.y_m += 0.006 * r.normal();
                g.angle_rad += 0.25 * r.normal();
                g
            } else {
                let p = o.pose.position_m;
                let top = truth.first().map_or(0.03, |t| t.top_m);
                Grasp {
                    x_m: p[0] + r.uniform(-0.04, 0.04),
                    y_m: p[1] + r.uniform(-0.04, 0.04),
                    angle_rad: r.uniform(0.0, std::f64::consts::PI),
                    z_m: Some((top - r.uniform(0.0, 0.04)).max(cfg.planner.min_tcp_height_m)),
                    quality: None,
                    ray_from_m: None,
                }
            };
            let Ok(plan) = planner.plan(&g, None) else { continue };
            let q = robust_quality(&metric, &g, &jaw, &params, seed * 31 + k as u64);
            let nominal = glint_shared::grasp_quality::evaluate(&metric, &g, &jaw, params.friction);
            let mut arm = glint_arm::ArmSim::new(cfg, planner.home);
            if arm.reset(seed, &sel).is_err() {
                continue;
            }
            let ex = arm.execute(&plan);
            let success = ex.as_ref().is_ok_and(|e| e.outcome.succeeded());
            if verbose && !success && q >= params.robust_threshold {
                let why = match &ex {
                    Ok(e) => e
                        .outcome
                        .invalid
                        .clone()
                        .unwrap_or_else(|| format!("not held, gap {:.1} mm", e.outcome.finger_gap_m * 1e3)),
                    Err(e) => e.to_string(),
                };
                println!(
                    "    robust but failed: seed {seed} q {q:.2} {}: {why} grasp {:.4} {:.4} {:.3} {:?} {nominal:?}",
                    o.spec.name, g.x_m, g.y_m, g.angle_rad, g.z_m
                );
            }
            let verdict = format!("{nominal:?}");
            let verdict = verdict.split([' ', '{']).next().unwrap_or_default().to_string();
            out.push(LabelTrial {
                quality: q,
                robust: q >= params.robust_threshold,
                success,
                verdict,
                family: o.spec.family.clone(),
                z_m: g.z_m.unwrap_or_default(),
            });
        }
        out
    });
    let all: Vec<LabelTrial> = results.into_iter().flatten().take(grasps).collect();
    let n = all.len();
    let agree = all.iter().filter(|t| t.robust == t.success).count();
    let robust: Vec<&LabelTrial> = all.iter().filter(|t| t.robust).collect();
    let robust_ok = robust.iter().filter(|t| t.success).count();
    let (tp, fp) = (robust_ok, robust.len() - robust_ok);
    let fneg = all.iter().filter(|t| !t.robust && t.success).count();
    let tn = n - tp - fp - fneg;
    println!(
        "label metric vs physics on {n} sampled grasps over training scenes {first_seed}.. ({:.0} s):",
        t0.elapsed().as_secs_f64()
    );
    println!("  metric robust & physics held {tp:>5}   metric robust & dropped {fp:>5}");
    println!("  metric not robust & held     {fneg:>5}   metric not robust & dropped {tn:>5}");
    if verbose {
        let mut hist = [0usize; 11];
        for t in &all {
            hist[(t.quality * 10.0).round() as usize] += 1;
        }
        println!("  quality histogram (0.0 .. 1.0): {hist:?}");
        for th in [0.3, 0.4, 0.45, 0.5, 0.6, 0.7, 0.8, 0.9] {
            let rb: Vec<_> = all.iter().filter(|t| t.quality >= th).collect();
            let ok = rb.iter().filter(|t| t.success).count();
            let ag = all.iter().filter(|t| (t.quality >= th) == t.success).count();
            println!(
                "  threshold {th:.2}: {} robust, precision {:.1}%, agreement {:.1}%",
                rb.len(),
                100.0 * ok as f64 / rb.len().max(1) as f64,
                100.0 * ag as f64 / n.max(1) as f64
            );
        }
        let low = cfg.planner.min_tcp_height_m + 0.0005;
        for fam in glint_shared::catalogue::FAMILIES {
            let f = |lowest: bool| {
                let c: Vec<_> =
                    all.iter().filter(|t| t.robust && t.family == fam && (t.z_m <= low) == lowest).collect();
                format!("{}/{}", c.iter().filter(|t| t.success).count(), c.len())
            };
            println!(
                "  metric-robust {fam:<9} held/all: at the lowest TCP height {:>7}, higher {:>7}",
                f(true),
                f(false)
            );
        }
        let mut kinds: std::collections::BTreeMap<(bool, bool, String), usize> = Default::default();
        for t in &all {
            *kinds.entry((t.robust, t.success, format!("{} {}", t.family, t.verdict))).or_default() += 1;
        }
        for ((rb, ok, v), c) in kinds {
            println!("  robust {rb:<5} held {ok:<5} nominal {v:<14} {c}");
        }
    }
    let agreement = agree as f64 / n.max(1) as f64;
    let precision = robust_ok as f64 / robust.len().max(1) as f64;
    let pass = n >= 1000 && agreement >= 0.85 && precision >= 0.9;
    println!(
        "summary: agreement {:.1}% (need >= 85%), {:.1}% of metric-robust grasps held (need >= 90%), {n} grasps: {}",
        100.0 * agreement,
        100.0 * precision,
        if pass { "PASS" } else { "FAIL" }
    );
    Ok(pass)
}
