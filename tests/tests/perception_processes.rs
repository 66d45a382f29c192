//! The closed loop between processes: router, camera, perception, planner and arm each in
//! its own `glint-cell` process; this test captures, asks perception for a grasp with the
//! shipped teacher weights, plans and executes it, then sends perception bad input of every
//! kind and checks that it keeps serving.

use std::time::Duration;

use glint_experiments::cell::client::CellClient;
use glint_shared::BusError;
use glint_shared::bus::request_raw;
use glint_shared::msg::{ErrorKind, ObjectSelection, Proposal};
use glint_tests::{Procs, STEP, remote_kind, spawn, test_config};
use tokio::time::timeout;

const BIN: &str = env!("CARGO_BIN_EXE_glint-cell");

fn remote(e: BusError) -> (ErrorKind, String) {
    remote_kind(&e)
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn capture_propose_plan_execute_between_processes_and_bad_frames_are_refused() {
    let cfg = test_config("proc-perception");
    let mut procs = Procs::default();
    procs.0.push(spawn(BIN, &cfg, &["router"]));
    for n in ["camera", "perception", "planner", "arm"] {
        procs.0.push(spawn(BIN, &cfg, &["node", n]));
    }
    let mut c =
        timeout(STEP, CellClient::connect(&cfg, Duration::from_secs(20))).await.expect("in time").expect("connects");
    let t0 = std::time::Instant::now();
    loop {
        let live = timeout(STEP, c.live_nodes()).await.expect("in time").expect("liveliness");
        if ["camera", "perception", "planner", "arm"].iter().all(|n| live.contains(&n.to_string())) {
            break;
        }
        assert!(t0.elapsed() < Duration::from_secs(60), "nodes never came up: {live:?}");
        tokio::time::sleep(Duration::from_millis(100)).await;
    }

    let scene = timeout(STEP, c.reset(21, ObjectSelection::Named { names: vec!["opaque-008-box".into()] }))
        .await
        .expect("in time")
        .expect("reset");
    let obj = scene.objects.iter().find(|o| o.in_workspace).expect("object");
    let frame = timeout(STEP, c.capture("standard", Some(21))).await.expect("in time").expect("capture");
    let p = timeout(STEP, c.propose(frame.clone(), "fc-gqcnn", "argmax", 1)).await.expect("in time").expect("propose");
    let g = p.grasp.clone().expect("a grasp on an isolated opaque object");
    let [ox, oy, _] = obj.pose.position_m;
    assert!((g.x_m - ox).hypot(g.y_m - oy) < 0.05, "grasp {g:?} far from the object at {ox:.3}, {oy:.3}");
    assert!(
        p.quality > 0.0
            && p.quality <= 1.0
            && p.score_map.values.len() == 4 * (p.score_map.rows * p.score_map.cols) as usize
    );
    assert!(p.pixel[0] > 0.0 && p.pixel[0] < 640.0 && p.pixel[1] > 0.0 && p.pixel[1] < 480.0, "{:?}", p.pixel);
    let plan = timeout(STEP, c.plan(g, Some(scene.joints_rad))).await.expect("in time").expect("plan");
    let outcome = timeout(STEP, c.execute(plan)).await.expect("in time").expect("execute");
    assert!(outcome.sim_time_s > 0.0);

    // Bad frames and requests: each a BadInput reply naming the problem.
    let mut zeros = frame.clone();
    zeros.depth_m = vec![0; zeros.depth_m.len()];
    let (k, m) = remote(timeout(STEP, c.propose(zeros, "fc-gqcnn", "argmax", 1)).await.expect("in time").unwrap_err());
    assert!(k == ErrorKind::BadInput && m.contains("no valid depth"), "{k:?}: {m}");
    let mut nan = frame.clone();
    nan.depth_m[400..404].copy_from_slice(&f32::NAN.to_le_bytes());
    let (k, m) = remote(timeout(STEP, c.propose(nan, "fc-gqcnn", "argmax", 1)).await.expect("in time").unwrap_err());
    assert!(k == ErrorKind::BadInput && m.contains("non-finite"), "{k:?}: {m}");
    let mut short = frame.clone();
    short.depth_m.truncate(1000);
    let (k, m) = remote(timeout(STEP, c.propose(short, "fc-gqcnn", "argmax", 1)).await.expect("in time").unwrap_err());
    assert!(k == ErrorKind::BadInput && m.contains("depth"), "{k:?}: {m}");
    let (k, m) =
        remote(timeout(STEP, c.propose(frame.clone(), "dex-net", "argmax", 1)).await.expect("in time").unwrap_err());
    assert!(k == ErrorKind::BadInput && m.contains("unknown method") && m.contains("rgbd-m"), "{k:?}: {m}");
    // The colour methods: no colour, colour of the wrong size, NaN depth for RGB-D.
    let mut no_colour = frame.clone();
    no_colour.rgb.clear();
    let (k, m) =
        remote(timeout(STEP, c.propose(no_colour, "rgb-st", "argmax", 1)).await.expect("in time").unwrap_err());
    assert!(k == ErrorKind::BadInput && m.contains("rgb has 0 bytes"), "{k:?}: {m}");
    let mut wrong = frame.clone();
    wrong.rgb.truncate(3 * 320 * 240);
    let (k, m) = remote(timeout(STEP, c.propose(wrong, "rgbd-m", "argmax", 1)).await.expect("in time").unwrap_err());
    assert!(k == ErrorKind::BadInput && m.contains("rgb has 230400 bytes"), "{k:?}: {m}");
    let mut nan = frame.clone();
    nan.depth_m[800..804].copy_from_slice(&f32::NAN.to_le_bytes());
    for method in ["rgbd-st", "rgbd-m", "adaptive"] {
        let (k, m) =
            remote(timeout(STEP, c.propose(nan.clone(), method, "argmax", 1)).await.expect("in time").unwrap_err());
        assert!(k == ErrorKind::BadInput && m.contains("non-finite"), "{method}: {k:?}: {m}");
    }
    let (k, m) =
        remote(timeout(STEP, c.propose(frame.clone(), "fc-gqcnn", "greedy", 1)).await.expect("in time").unwrap_err());
    assert!(k == ErrorKind::BadInput && m.contains("unknown policy"), "{k:?}: {m}");
    let key = c.keys.propose();
    let garbage = timeout(STEP, request_raw::<Proposal>(&c.session, &key, b"\xa1\x00junk".to_vec(), STEP))
        .await
        .expect("in time")
        .unwrap_err();
    let (k, m) = remote(garbage);
    assert!(k == ErrorKind::BadInput && m.contains("ProposeRequest"), "{k:?}: {m}");

    // Still serving, with the paper's policy too, and the shipped RGB-ST answers.
    let p =
        timeout(STEP, c.propose(frame.clone(), "fc-gqcnn", "random-crop", 4)).await.expect("in time").expect("propose");
    assert!(p.grasp.is_some() || p.reason.contains("random crops"), "{p:?}");
    let p = timeout(STEP, c.propose(frame, "rgb-st", "argmax", 1)).await.expect("in time").expect("rgb-st");
    assert!(p.grasp.as_ref().is_some_and(|g| g.z_m.is_none()), "RGB-ST grasps with the guarded descent: {p:?}");
    for p in &mut procs.0 {
        assert!(p.try_wait().expect("status").is_none(), "a node process exited");
    }
}
