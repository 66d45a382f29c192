//! Access control as Zenoh enforces it: a cell (`glint cell up`, its own process) whose
//! router has user/password authentication and the cell's ACL on. A client with the
//! camera's identity that asks `arm/execute` for a valid plan gets no reply and the arm
//! does not move; the planner's identity gets the motion. Without credentials, or with a
//! wrong password, the router refuses the session. The camera's identity cannot publish
//! where only the arm may.

use std::process::Child;
use std::time::Duration;

use glint_experiments::cell::client::CellClient;
use glint_shared::BusError;
use glint_shared::bus;
use glint_shared::config::CellConfig;
use glint_shared::msg::ObjectSelection;
use glint_tests::runner::{endpoint, temp_dir};

const BIN: &str = env!("CARGO_BIN_EXE_glint-cell");

struct Reaped(Child);

impl Drop for Reaped {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

fn as_identity(cfg: &CellConfig, who: &str) -> CellConfig {
    let mut c = cfg.clone();
    c.zenoh.identity = Some(who.to_string());
    c
}

#[test]
fn only_the_planner_and_runner_identities_move_the_arm_and_strangers_are_refused() {
    let d = temp_dir("acl");
    let creds = d.join("cell.credentials");
    let ids = ["camera", "perception", "planner", "arm", "runner", "recorder"];
    let text: String = ids.iter().enumerate().map(|(i, id)| format!("{id}:pw-{i}-{id}-secret\n")).collect();
    std::fs::write(&creds, text).expect("credentials");
    let base = glint_tests::cell_toml_text_anywhere();
    let toml = base
        .replace("access_control = false", "access_control = true")
        .replace("credentials = \"\"", &format!("credentials = {:?}", creds.to_str().expect("utf-8")));
    assert!(toml.contains("access_control = true"), "cell.toml has the access_control key");
    let file = d.join("cell.toml");
    std::fs::write(&file, &toml).expect("config");
    let router = endpoint();
    let mut cfg = CellConfig::parse(&toml, "acl cell.toml").expect("config");
    cfg.zenoh.router = router.clone();
    cfg.cell.id = "acl".into();
    cfg.resolve_access().expect("credentials");

    let f = file.to_str().expect("utf-8");
    let log = std::fs::File::create(d.join("cell.log")).expect("log");
    let _cell = Reaped(
        std::process::Command::new(BIN)
            .args(["--config", f, "--router", &router, "--cell", "acl", "up"])
            .stdin(std::process::Stdio::null())
            .stdout(std::process::Stdio::null())
            .stderr(log)
            .spawn()
            .expect("spawn the cell"),
    );
    let rt = tokio::runtime::Builder::new_multi_thread().worker_threads(2).enable_all().build().expect("runtime");
    rt.block_on(async {
        let wait = Duration::from_secs(30);
        let mut runner = CellClient::connect(&as_identity(&cfg, "runner"), wait).await.unwrap_or_else(|e| {
            panic!(
                "the runner connects: {e}; the cell said: {}",
                std::fs::read_to_string(d.join("cell.log")).unwrap_or_default()
            )
        });
        let t0 = std::time::Instant::now();
        while runner.live_nodes().await.expect("live").len() < 4 {
            assert!(t0.elapsed() < wait, "the cell did not come up");
            tokio::time::sleep(Duration::from_millis(100)).await;
        }
        // Strangers: no credentials, a wrong password, an unknown user.
        let mut none = cfg.zenoh.clone();
        none.access_control = false;
        let refused = bus::open_client(&none, Duration::from_secs(2)).await;
        assert!(refused.is_err(), "a session without credentials must be refused");
        let mut wrong = as_identity(&cfg, "planner").zenoh;
        if let Some((_, m)) = wrong.secrets.as_mut() {
            m.insert("planner".into(), "not-the-password".into());
        }
        assert!(bus::open_client(&wrong, Duration::from_secs(2)).await.is_err(), "a wrong password is refused");
        let mut stranger = as_identity(&cfg, "mallory").zenoh;
        if let Some((_, m)) = stranger.secrets.as_mut() {
            m.insert("mallory".into(), "x".into());
        }
        assert!(bus::open_client(&stranger, Duration::from_secs(2)).await.is_err(), "an unknown user is refused");

        // A valid plan, made as the runner.
        let scene = runner
            .reset(3, ObjectSelection::FromSet { set: "test-opaque".into(), count: 1 })
            .await
            .expect("the runner may reset");
        let target = scene.objects.iter().find(|o| o.in_workspace).expect("an object");
        let max_w = glint_shared::robot::Sawyer::load().expect("model").max_grasp_width_m();
        let mut plan = None;
        for c in glint_shared::grasp_truth::truth_grasps(target, max_w, cfg.planner.min_tcp_height_m) {
            if let Ok(p) = runner.plan(c.grasp, Some(scene.joints_rad)).await {
                plan = Some(p);
                break;
            }
        }
        let plan = plan.expect("a plan");

        // The camera's identity: no reply, and the arm has not moved.
        let mut camera = CellClient::connect(&as_identity(&cfg, "camera"), wait).await.expect("camera connects");
        camera.timeout = Duration::from_secs(3);
        let e = camera.execute(plan.clone()).await.expect_err("the camera must not move the arm");
        assert!(matches!(e, BusError::NoReply { .. } | BusError::Timeout { .. }), "no reply, got {e}");
        let e = camera
            .reset(4, ObjectSelection::FromSet { set: "test-opaque".into(), count: 1 })
            .await
            .expect_err("the camera must not reset");
        assert!(matches!(e, BusError::NoReply { .. } | BusError::Timeout { .. }), "no reply, got {e}");
        let after = runner.scene().await.expect("scene");
        assert_eq!(after.sim_time_s, scene.sim_time_s, "no motion: simulated time unchanged");
        assert_eq!(after.joints_rad, scene.joints_rad, "no motion: joints unchanged");
        assert_eq!(after.seed, scene.seed, "no reset");

        // The camera may not publish where the arm publishes: a runner subscriber sees nothing.
        let sub = runner.session.declare_subscriber(runner.keys.outcomes()).await.expect("subscriber");
        camera.session.put(camera.keys.outcomes(), vec![1u8, 2, 3]).await.expect("put is sent");
        tokio::time::sleep(Duration::from_millis(500)).await;
        assert!(sub.try_recv().expect("subscriber").is_none(), "the router dropped the camera's forged outcome");

        // The perception identity may not either; the planner's may.
        let mut perception = CellClient::connect(&as_identity(&cfg, "perception"), wait).await.expect("perception");
        perception.timeout = Duration::from_secs(3);
        assert!(perception.execute(plan.clone()).await.is_err(), "perception must not move the arm");
        let mut planner = CellClient::connect(&as_identity(&cfg, "planner"), wait).await.expect("planner connects");
        let outcome = planner.execute(plan).await.expect("the planner may move the arm");
        assert!(outcome.sim_time_s > 0.0, "the arm moved");
        let moved = runner.scene().await.expect("scene");
        assert!(moved.sim_time_s > scene.sim_time_s, "simulated time advanced");
        for c in [runner, camera, perception, planner] {
            let _ = c.session.close().await;
        }
    });
}
