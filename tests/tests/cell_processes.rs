//! The cell as separate processes on loopback: router, planner and arm each in its own
//! `glint-cell` process; this test is the runner. One attempt end to end over Zenoh,
//! then bad input of every kind, checking that the nodes keep serving.

use std::time::Duration;

use glint_experiments::cell::client::CellClient;
use glint_shared::bus::request_raw;
use glint_shared::codec::encode;
use glint_shared::grasp_truth::truth_grasps;
use glint_shared::msg::{
    ArmPlan, ErrorKind, ExecuteRequest, Grasp, GraspOutcome, Header, ObjectSelection, PlanRequest, SCHEMA_VERSION,
};
use glint_tests::{Procs, STEP, listening_addresses, remote_kind, spawn, test_config};
use tokio::time::timeout;

const BIN: &str = env!("CARGO_BIN_EXE_glint-cell");

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn attempt_over_zenoh_between_processes_and_bad_input_is_refused() {
    let cfg = test_config("proc-e2e");
    let mut procs = Procs::default();
    procs.0.push(spawn(BIN, &cfg, &["router"]));
    procs.0.push(spawn(BIN, &cfg, &["node", "planner"]));
    procs.0.push(spawn(BIN, &cfg, &["node", "arm"]));
    procs.0.push(spawn(BIN, &cfg, &["node", "camera"]));
    let mut c =
        timeout(STEP, CellClient::connect(&cfg, Duration::from_secs(20))).await.expect("in time").expect("connects");
    let t0 = std::time::Instant::now();
    loop {
        let live = timeout(STEP, c.live_nodes()).await.expect("in time").expect("liveliness");
        if ["planner", "arm", "camera"].iter().all(|n| live.contains(&n.to_string())) {
            break;
        }
        assert!(t0.elapsed() < Duration::from_secs(60), "nodes never came up: {live:?}");
        tokio::time::sleep(Duration::from_millis(100)).await;
    }

    // The router listens on loopback only (and nothing else is listening).
    let addrs = listening_addresses(procs.0[0].id());
    assert_eq!(procs.0.len(), 4);
    assert!(!addrs.is_empty(), "router has a listening socket");
    for a in &addrs {
        assert!(a.starts_with("127."), "router listens on {a}");
    }
    for p in &procs.0[1..] {
        assert!(listening_addresses(p.id()).is_empty(), "a node listens: {:?}", listening_addresses(p.id()));
    }

    // One attempt, end to end.
    let scene = timeout(STEP, c.reset(11, ObjectSelection::Named { names: vec!["opaque-008-box".into()] }))
        .await
        .expect("in time")
        .expect("reset");
    let obj = scene.objects.iter().find(|o| o.in_workspace).expect("object");
    let g = truth_grasps(obj, 0.053, 0.006).remove(0).grasp;
    let plan = timeout(STEP, c.plan(g.clone(), Some(scene.joints_rad))).await.expect("in time").expect("plan");
    let outcome = timeout(STEP, c.execute(plan.clone())).await.expect("in time").expect("execute");
    assert!(outcome.held, "{outcome:?}");
    assert!(outcome.removed);

    // Bad input to the planner: outside the workspace, NaN, garbage, truncated, wrong version.
    let far = Grasp { x_m: 0.6, ..g.clone() };
    let (k, m) = remote_kind(&timeout(STEP, c.plan(far, None)).await.expect("in time").unwrap_err());
    assert_eq!(k, ErrorKind::OutsideWorkspace, "{m}");
    let nan = Grasp { y_m: f64::NAN, ..g.clone() };
    let (k, m) = remote_kind(&timeout(STEP, c.plan(nan, None)).await.expect("in time").unwrap_err());
    assert!(k == ErrorKind::BadInput && m.contains("y_m"), "{k:?}: {m}");
    let key = c.keys.plan();
    let garbage = timeout(STEP, request_raw::<ArmPlan>(&c.session, &key, b"\x9f\x00not cbor".to_vec(), STEP))
        .await
        .expect("in time");
    let (k, m) = remote_kind(&garbage.unwrap_err());
    assert!(k == ErrorKind::BadInput && m.contains("PlanRequest"), "{k:?}: {m}");
    let good = encode(&PlanRequest {
        schema: SCHEMA_VERSION,
        header: Header::new(1, "world"),
        grasp: g.clone(),
        start_rad: None,
    })
    .expect("encode");
    let cut = timeout(STEP, request_raw::<ArmPlan>(&c.session, &key, good[..good.len() / 3].to_vec(), STEP))
        .await
        .expect("in time");
    assert_eq!(remote_kind(&cut.unwrap_err()).0, ErrorKind::BadInput);
    let old = encode(&PlanRequest {
        schema: SCHEMA_VERSION + 1,
        header: Header::new(1, "world"),
        grasp: g.clone(),
        start_rad: None,
    })
    .expect("encode");
    let (k, m) = remote_kind(
        &timeout(STEP, request_raw::<ArmPlan>(&c.session, &key, old, STEP)).await.expect("in time").unwrap_err(),
    );
    assert!(k == ErrorKind::SchemaVersion && m.contains("version"), "{k:?}: {m}");
    let empty = timeout(STEP, request_raw::<ArmPlan>(&c.session, &key, Vec::new(), STEP)).await.expect("in time");
    assert_eq!(remote_kind(&empty.unwrap_err()).0, ErrorKind::BadInput);

    // Bad input to the arm: NaN in a pose of the plan, garbage, a plan from elsewhere.
    let mut bad = plan.clone();
    if let Some(glint_shared::msg::PlanStep::Move { trajectory, .. }) = bad.steps.get_mut(1) {
        trajectory.points_rad[0][0] = f64::NAN;
    }
    let (k, m) = remote_kind(&timeout(STEP, c.execute(bad)).await.expect("in time").unwrap_err());
    assert!(k == ErrorKind::BadInput && m.contains("non-finite"), "{k:?}: {m}");
    let ekey = c.keys.execute();
    let g2 =
        timeout(STEP, request_raw::<GraspOutcome>(&c.session, &ekey, vec![0xa1, 0x61], STEP)).await.expect("in time");
    assert!(remote_kind(&g2.unwrap_err()).1.contains("ExecuteRequest"));
    let wrong = ExecuteRequest { schema: 0, header: Header::new(1, "world"), plan: plan.clone() };
    let w = timeout(STEP, request_raw::<GraspOutcome>(&c.session, &ekey, encode(&wrong).expect("encode"), STEP))
        .await
        .expect("in time");
    assert_eq!(remote_kind(&w.unwrap_err()).0, ErrorKind::SchemaVersion);
    let (k, _) = remote_kind(
        &timeout(STEP, c.reset(1, ObjectSelection::FromSet { set: "nope".into(), count: 1 }))
            .await
            .expect("in time")
            .unwrap_err(),
    );
    assert_eq!(k, ErrorKind::BadInput);

    // The camera: a frame of the current scene, the same bytes for the same seed; an
    // unknown scenario is refused by name and the camera keeps serving.
    let f1 = timeout(STEP, c.capture("standard", Some(3))).await.expect("in time").expect("capture");
    f1.validate().expect("buffers match the intrinsics");
    assert_eq!((f1.intrinsics.width, f1.intrinsics.height), (640, 480));
    let depth = f1.depth_values();
    assert!(depth.iter().filter(|d| **d > 0.0).count() > depth.len() / 2, "most pixels have depth");
    let (k, m) = remote_kind(&timeout(STEP, c.capture("disco", None)).await.expect("in time").unwrap_err());
    assert!(k == ErrorKind::BadInput && m.contains("disco"), "{k:?}: {m}");
    let ckey = c.keys.capture();
    let g3 = timeout(STEP, request_raw::<glint_shared::msg::RgbdFrame>(&c.session, &ckey, vec![1, 2, 3], STEP))
        .await
        .expect("in time");
    assert_eq!(remote_kind(&g3.unwrap_err()).0, ErrorKind::BadInput);
    let f2 = timeout(STEP, c.capture("standard", Some(3))).await.expect("in time").expect("capture again");
    assert_eq!(f1.rgb, f2.rgb);
    assert_eq!(f1.depth_m, f2.depth_m);

    // Every node still serves: a fresh attempt works.
    let scene = timeout(STEP, c.reset(12, ObjectSelection::Named { names: vec!["opaque-008-box".into()] }))
        .await
        .expect("in time")
        .expect("reset again");
    let obj = scene.objects.iter().find(|o| o.in_workspace).expect("object");
    let g = truth_grasps(obj, 0.053, 0.006).remove(0).grasp;
    let plan = timeout(STEP, c.plan(g, Some(scene.joints_rad))).await.expect("in time").expect("plan again");
    let outcome = timeout(STEP, c.execute(plan)).await.expect("in time").expect("execute again");
    assert!(outcome.held, "{outcome:?}");
    for p in &mut procs.0 {
        assert!(p.try_wait().expect("status").is_none(), "a node process exited");
    }
}
