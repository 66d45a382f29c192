//! `glint check ...`: each prints its figures, ends with one summary line, and returns
//! whether every figure meets what the issues require.

use glint_planner::Planner;
use glint_planner::check::ik_coverage;
use glint_shared::catalogue::Catalogue;
use glint_shared::config::CellConfig;
use glint_shared::robot::FK_VECTORS;

use crate::trials::{GraspKind, Trial, parallel, scripted_attempt};

/// FK against sawyer.md §5 and IK coverage of the workspace.
pub fn kinematics(cfg: &CellConfig, nx: usize, ny: usize, angles: usize) -> anyhow::Result<bool> {
    let planner = Planner::new(cfg)?;
    println!("forward kinematics against reference/sawyer.md §5 (tolerance 1e-4 m, 1e-3 rad):");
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
        ("3 cm off along the pad axis", &pad),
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
    // The pad offset stays on long objects: report it for compact ones separately.
    let compact: Vec<&Trial> =
        pad.iter().filter(|t| cat.get(&t.object).is_some_and(|o| longest_extent(o) < 0.06)).collect();
    if !compact.is_empty() {
        let ok = compact.iter().filter(|t| t.success()).count();
        println!(
            "  3 cm off, objects shorter than 6 cm  {ok:>3}/{} succeeded ({:.1}%)",
            compact.len(),
            100.0 * ok as f64 / compact.len() as f64
        );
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

fn longest_extent(o: &glint_shared::scene::ObjectSpec) -> f64 {
    let h = o.shape.half_extents();
    2.0 * h.iter().copied().fold(0.0, f64::max)
}
