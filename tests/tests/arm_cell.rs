//! Whole-attempt physics tests of the arm core, driven by real plans.

use glint_arm::{ArmError, ArmSim};
use glint_planner::Planner;
use glint_shared::config::CellConfig;
use glint_shared::grasp_truth::{truth_grasp, truth_grasps};
use glint_shared::msg::{Grasp, GraspOutcome, ObjectSelection, PlanStep};

fn setup() -> (CellConfig, Planner) {
    let cfg = CellConfig::default();
    let planner = Planner::new(&cfg).expect("planner");
    (cfg, planner)
}

fn attempt(cfg: &CellConfig, planner: &Planner, seed: u64, objects: ObjectSelection) -> GraspOutcome {
    let mut arm = ArmSim::new(cfg, planner.home);
    let scene = arm.reset(seed, &objects).expect("reset");
    // The first object with a ground-truth grasp that plans (one may lie against a wall).
    let max_w = planner.robot.max_grasp_width_m();
    let plan = scene
        .objects
        .iter()
        .filter(|o| o.in_workspace)
        .flat_map(|o| truth_grasps(o, max_w, cfg.planner.min_tcp_height_m))
        .find_map(|t| planner.plan(&t.grasp, None).ok())
        .expect("a plannable grasp");
    arm.execute(&plan).expect("execute").outcome
}

#[test]
fn same_seed_gives_bit_identical_outcomes_and_poses() {
    let (cfg, planner) = setup();
    let sel = ObjectSelection::FromSet { set: "test-opaque".into(), count: 4 };
    let a = attempt(&cfg, &planner, 77, sel.clone());
    let b = attempt(&cfg, &planner, 77, sel.clone());
    assert_eq!(a.held, b.held);
    assert_eq!(a.object, b.object);
    assert_eq!(a.contacts, b.contacts);
    assert_eq!(a.finger_gap_m.to_bits(), b.finger_gap_m.to_bits());
    assert_eq!(a.final_poses.len(), b.final_poses.len());
    for ((ia, pa), (ib, pb)) in a.final_poses.iter().zip(&b.final_poses) {
        assert_eq!(ia, ib);
        for k in 0..3 {
            assert_eq!(pa.position_m[k].to_bits(), pb.position_m[k].to_bits(), "object {ia} position {k}");
        }
        for k in 0..4 {
            assert_eq!(
                pa.orientation_xyzw[k].to_bits(),
                pb.orientation_xyzw[k].to_bits(),
                "object {ia} orientation {k}"
            );
        }
    }
    // A different seed gives a different scene.
    let c = attempt(&cfg, &planner, 78, sel);
    assert_ne!(a.final_poses, c.final_poses);
}

#[test]
fn ground_truth_grasp_on_a_box_holds_and_removes_it() {
    let (cfg, planner) = setup();
    let o = attempt(&cfg, &planner, 5, ObjectSelection::Named { names: vec!["opaque-008-box".into()] });
    assert!(o.succeeded(), "{o:?}");
    assert!(o.removed, "a held object is carried out of the workspace");
    assert_eq!(o.object_name.as_deref(), Some("opaque-008-box"));
}

/// Height of the pads' lowest point below the TCP, m.
fn pad_below_tcp(planner: &Planner) -> f64 {
    let r = &planner.robot;
    let lowest = r
        .finger
        .iter()
        .filter_map(|c| match c.primitive {
            glint_shared::robot::Primitive::Box { size } => Some(c.origin.translation.vector.z + size[2] / 2.0),
            _ => None,
        })
        .fold(f64::NEG_INFINITY, f64::max);
    r.hand_to_finger.translation.vector.z + lowest - r.hand_to_tcp.translation.vector.z
}

#[test]
fn guarded_descent_stops_within_5_mm_of_first_contact() {
    let (cfg, planner) = setup();
    let pad = pad_below_tcp(&planner);
    // On the empty table (an object is in the scene, the grasp is far from it).
    let mut arm = ArmSim::new(&cfg, planner.home);
    let scene = arm.reset(3, &ObjectSelection::Named { names: vec!["opaque-008-box".into()] }).expect("reset");
    let p = scene.objects[0].pose.position_m;
    let x = if p[0] > 0.0 { -0.1 } else { 0.1 };
    let y = if p[1] > 0.0 { -0.15 } else { 0.15 };
    let g = Grasp { x_m: x, y_m: y, angle_rad: 0.3, z_m: None, quality: None, ray_from_m: None };
    let plan = planner.plan(&g, None).expect("plan");
    assert!(plan.steps.iter().any(|s| matches!(s, PlanStep::Move { guarded: true, .. })));
    let o = arm.execute(&plan).expect("execute").outcome;
    let stop = o.guarded.expect("the descent touched something");
    assert_eq!(stop.touched, "table");
    // The first contact is where the pads reach the table (within the 1 mm contact band).
    assert!((stop.contact_z_m - pad).abs() < 0.002, "contact at TCP z {} (pads {pad} below TCP)", stop.contact_z_m);
    let d = (stop.contact_z_m - stop.stop_z_m).abs();
    println!(
        "guarded descent onto the table: first contact at TCP z {:.2} mm, stopped at {:.2} mm ({:.2} mm later)",
        stop.contact_z_m * 1e3,
        stop.stop_z_m * 1e3,
        d * 1e3
    );
    assert!(d < 0.005, "stopped {d} m from the first contact");
    assert!(!o.held);

    // On top of an object: closing axis along its length so the pads land on it.
    let mut arm = ArmSim::new(&cfg, planner.home);
    let scene = arm.reset(4, &ObjectSelection::Named { names: vec!["opaque-008-box".into()] }).expect("reset");
    let obj = &scene.objects[0];
    let t = truth_grasp(obj, 0.055, 0.006).expect("graspable");
    let along = t.grasp.angle_rad + std::f64::consts::FRAC_PI_2;
    let g = Grasp { angle_rad: along, z_m: None, ..t.grasp.clone() };
    // Only run the descent: plan, then keep the steps up to the guarded move.
    let mut plan = planner.plan(&g, None).expect("plan");
    let k = plan.steps.iter().position(|s| matches!(s, PlanStep::Move { guarded: true, .. })).expect("guarded step");
    plan.steps.truncate(k + 1);
    let o = arm.execute(&plan).expect("execute").outcome;
    let stop = o.guarded.expect("touched");
    assert_eq!(stop.touched, "opaque-008-box");
    let d = (stop.contact_z_m - stop.stop_z_m).abs();
    println!(
        "guarded descent onto a box: first contact at TCP z {:.2} mm (top {:.2} mm + pads {:.2} mm), stopped {:.2} mm later",
        stop.contact_z_m * 1e3,
        t.top_m * 1e3,
        pad * 1e3,
        d * 1e3
    );
    assert!(d < 0.005, "stopped {d} m from the first contact");
    // The pads met the object's top (which the pads may have pushed down a little).
    assert!(
        (stop.contact_z_m - pad - t.top_m).abs() < 0.006,
        "contact at {} for a top at {}",
        stop.contact_z_m,
        t.top_m
    );
}

#[test]
fn bad_plans_and_requests_are_refused_with_the_reason() {
    let (cfg, planner) = setup();
    let mut arm = ArmSim::new(&cfg, planner.home);
    let g = Grasp { x_m: 0.0, y_m: 0.0, angle_rad: 0.0, z_m: Some(0.02), quality: None, ray_from_m: None };
    let plan = planner.plan(&g, None).expect("plan");
    assert_eq!(arm.execute(&plan).unwrap_err(), ArmError::NoScene);
    arm.reset(1, &ObjectSelection::FromSet { set: "test-opaque".into(), count: 1 }).expect("reset");
    let mut nan = plan.clone();
    if let Some(PlanStep::Move { trajectory, .. }) = nan.steps.iter_mut().find(|s| matches!(s, PlanStep::Move { .. })) {
        trajectory.points_rad[3][2] = f64::NAN;
    }
    assert!(arm.execute(&nan).unwrap_err().to_string().contains("non-finite"));
    let mut empty = plan.clone();
    empty.steps.clear();
    assert!(arm.execute(&empty).unwrap_err().to_string().contains("no steps"));
    let e = arm.reset(1, &ObjectSelection::FromSet { set: "nope".into(), count: 1 }).unwrap_err();
    assert!(e.to_string().contains("nope"), "{e}");
    let e = arm.reset(1, &ObjectSelection::Named { names: vec!["ghost".into()] }).unwrap_err();
    assert!(e.to_string().contains("ghost"), "{e}");
    // A plan from somewhere else than where the arm is.
    let mut other = planner.home;
    other[0] += 0.3;
    let off = planner.plan(&g, Some(other)).expect("plan");
    assert!(matches!(arm.execute(&off), Err(ArmError::WrongStart { .. })));
    // After all that the arm still works.
    assert!(arm.execute(&plan).is_ok());
}
