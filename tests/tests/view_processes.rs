//! The live view as a user runs it: a cell (`glint cell up`), `glint view` on a free
//! loopback port, and a clutter trial (`glint experiment run --attach`). With
//! `GLINT_PYTHON` set (CI), an outside Foxglove client in Python (`scripts/check_view.py`:
//! the `websockets` package speaking the Foxglove WebSocket protocol, which the `foxglove`
//! crate's server names `foxglove.sdk.v1`, `foxglove-schemas-protobuf` decoding) subscribes to the colour image, the score map and the scene while the trial
//! runs, and a second client connecting mid-trial must get the scene and the calibration
//! at once (messages logged before it subscribed). Without it, the view's own counts are
//! checked and the client part says SKIPPED.

use std::path::PathBuf;
use std::process::{Command, Stdio};
use std::time::Duration;

use glint_tests::runner::{Clutter, endpoint, glint, temp_dir, wait_ok};
use glint_tests::watched::{Reaped, Watched, interrupt};

const BIN: &str = env!("CARGO_BIN_EXE_glint-cell");

/// The port of the view's "viewing ... on ws://127.0.0.1:<port>" line.
fn port_of(lines: &[String]) -> u16 {
    lines
        .iter()
        .find_map(|l| l.split("ws://127.0.0.1:").nth(1)?.split(|c: char| !c.is_ascii_digit()).next()?.parse().ok())
        .unwrap_or_else(|| panic!("no port in {lines:?}"))
}

#[test]
fn a_foxglove_client_watches_a_clutter_trial_live_and_a_late_one_gets_the_scene_at_once() {
    let d = temp_dir("view");
    let file = d.join("one.toml");
    let trial = Clutter {
        name: "viewed",
        set: "test-opaque",
        trials: 1,
        seed: 3,
        objects: 4,
        max_attempts: 10,
        crops: true,
        extra: "",
    };
    std::fs::write(&file, trial.text()).expect("experiment file");
    let router = endpoint();
    let _cell = Reaped(glint(BIN, &["--router", &router, "--cell", "view", "up"]));
    let mut view = Watched::spawn(BIN, &["--router", &router, "--cell", "view", "view", "--port", "0"], "warn");
    view.wait_for("viewing cell view on ws://127.0.0.1:", Duration::from_secs(60));
    let port = port_of(&view.lines());
    glint_tests::runner::wait_live(BIN, &glint_tests::cell_toml(), &router, "view");

    let python = std::env::var_os("GLINT_PYTHON");
    let script = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../scripts/check_view.py");
    let url = format!("ws://127.0.0.1:{port}");
    let mut client = python.as_ref().map(|py| {
        Command::new(py)
            .arg(&script)
            .args(["--url", &url, "--cell", "view", "--late-after", "2"])
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(Stdio::inherit())
            .spawn()
            .expect("python")
    });
    // The client is connected (it has the server's channels) before the trial begins.
    std::thread::sleep(Duration::from_millis(500));

    let db = d.join("one.sqlite");
    let (f, db_s) = (file.to_str().expect("utf-8"), db.to_str().expect("utf-8"));
    wait_ok(glint(BIN, &["--router", &router, "experiment", "run", f, "--db", db_s, "--attach"]), "the clutter trial");
    let attempts = glint_tests::runner::count(&db);
    assert!(attempts >= 3, "a clutter trial of 4 objects takes at least 3 attempts: {attempts}");
    // The last attempt's messages reach the client.
    std::thread::sleep(Duration::from_millis(500));

    match client.take() {
        None => eprintln!("GLINT_PYTHON not set: the Python Foxglove client check SKIPPED (CI runs it)"),
        Some(mut c) => {
            drop(c.stdin.take());
            let out = c.wait_with_output().expect("client output");
            let text = String::from_utf8_lossy(&out.stdout);
            eprintln!("client: {text}");
            assert!(out.status.success(), "the Python client failed");
            let v: serde_json::Value = serde_json::from_str(text.trim()).expect("the client's JSON");
            assert_eq!(v["subprotocol"], "foxglove.sdk.v1");
            assert_eq!(v["errors"].as_array().map(Vec::len), Some(0), "decoding: {}", v["errors"]);
            let advertised: Vec<&str> =
                v["advertised"].as_array().expect("advertised").iter().filter_map(|t| t.as_str()).collect();
            for topic in [
                "camera/color",
                "camera/depth",
                "camera/calibration",
                "tf",
                "scene",
                "grasp",
                "joint_states",
                "score_map",
                "score_grid",
                "attempt",
            ] {
                assert!(advertised.contains(&format!("/view/{topic}").as_str()), "/view/{topic} in {advertised:?}");
            }
            let n = |t: &str| v["counts"][format!("/view/{t}")].as_u64().unwrap_or(0);
            // One frame and one proposal per attempt at least (a crop policy may capture again).
            assert!(n("camera/color") >= attempts as u64, "{} colour images, {attempts} attempts", n("camera/color"));
            assert!(n("score_map") >= attempts as u64, "{} score maps, {attempts} attempts", n("score_map"));
            assert!(n("scene") >= 1, "the scene");
            let late = &v["late"];
            assert_eq!(late["errors"].as_array().map(Vec::len), Some(0), "late client: {late}");
            for t in ["scene", "camera/calibration"] {
                let first = &late[format!("/view/{t}")];
                assert_eq!(first["logged_before_subscribe"], true, "{t} latched: {late}");
                let ms = first["after_subscribe_ms"].as_f64().expect("ms");
                assert!(ms < 1000.0, "{t} {ms} ms after subscribing: {late}");
            }
        }
    }

    interrupt(&view.child);
    let status = view.child.wait().expect("wait");
    let lines = view.lines();
    assert!(status.success(), "the view failed: {lines:?}");
    let summary = lines.iter().find(|l| l.starts_with("summary:")).unwrap_or_else(|| panic!("{lines:?}"));
    let channels: usize = summary
        .split(" on ")
        .nth(1)
        .and_then(|s| s.split(' ').next())
        .and_then(|s| s.parse().ok())
        .unwrap_or_else(|| panic!("{summary}"));
    assert!(channels >= 10, "{summary}");
}
