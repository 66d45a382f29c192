fn main() {
    let mut cfg = glint_shared::config::CellConfig::default();
    if let Ok(v) = std::env::var("MINZ") {
        cfg.planner.min_tcp_height_m = v.parse().unwrap();
    }
    if let Ok(v) = std::env::var("FORCE") {
        cfg.gripper.force_n = v.parse().unwrap();
    }
    if let Ok(v) = std::env::var("ITERS") {
        cfg.sim.solver_iterations = v.parse().unwrap();
    }
    if let Ok(v) = std::env::var("HZ") {
        cfg.sim.contact_hz = v.parse().unwrap();
    }
    if let Ok(v) = std::env::var("DT") {
        cfg.sim.dt_s = 1.0 / v.parse::<f64>().unwrap();
    }
    let planner = glint_planner::Planner::new(&cfg).expect("planner");
    let objs: Vec<String> = glint_shared::catalogue::Catalogue::standard()
        .set("test-opaque")
        .unwrap()
        .iter()
        .map(|o| o.name.clone())
        .collect();
    let kind = match std::env::args().nth(1).as_deref() {
        Some("pad") => glint_experiments::trials::GraspKind::OffsetAlongPad,
        Some("table") => glint_experiments::trials::GraspKind::EmptyTable,
        Some("guard") => glint_experiments::trials::GraspKind::TruthGuarded,
        _ => glint_experiments::trials::GraspKind::Truth,
    };
    if std::env::var("MASS").is_ok() {
        masses();
        return;
    }
    let n: usize = std::env::var("N")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(45);
    let t0 = std::time::Instant::now();
    let trials = glint_experiments::trials::parallel(n, 2, |i| {
        glint_experiments::trials::scripted_attempt(
            &cfg,
            &planner,
            &objs[(i + std::env::var("S")
                .ok()
                .and_then(|v| v.parse::<usize>().ok())
                .unwrap_or(1000)
                - 1000)
                % objs.len()],
            std::env::var("S")
                .ok()
                .and_then(|v| v.parse::<u64>().ok())
                .unwrap_or(1000)
                + i as u64,
            kind,
        )
    });
    let ok = trials.iter().filter(|t| t.success()).count();
    for t in &trials {
        if !t.success() {
            if let Some(g) = &t.grasp {
                println!(
                    "  grasp {:.3} {:.3} th {:.2} z {:?}",
                    g.x_m, g.y_m, g.angle_rad, g.z_m
                );
            }
            if let Ok(o) = &t.outcome {
                println!(
                    "  final {:?} guarded {:?}",
                    o.final_poses.first().map(|p| p.1.position_m),
                    o.guarded
                );
            }
            println!(
                "{} {} {:?}",
                t.seed,
                t.object,
                t.outcome.as_ref().map(|o| (
                    o.held,
                    o.invalid.clone(),
                    o.finger_gap_m,
                    o.contacts
                        .iter()
                        .map(|c| format!("{}@{}:{}", c.part, c.step, c.other))
                        .collect::<Vec<_>>()
                ))
            );
        }
    }
    println!("{ok}/{n} in {:?}", t0.elapsed());
}
#[allow(dead_code)]
fn masses() {
    for o in glint_shared::catalogue::Catalogue::standard()
        .set("test-opaque")
        .unwrap()
    {
        println!("{} {:.3} {:?}", o.name, o.mass_kg, o.shape.half_extents());
    }
}
