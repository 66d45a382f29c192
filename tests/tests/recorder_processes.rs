//! The recorder as a user runs it: a cell (`glint cell up`), two `glint record` processes, and
//! a clutter trial run by `glint experiment run --attach`. One recorder is stopped with
//! Ctrl-C after the trial: its file holds every message each node says it published, per
//! key, and `glint replay --check` re-runs every proposal and plan in it bit for bit
//! (and a tampered copy is caught). The other is killed with SIGKILL mid-trial: its file
//! reads up to its last flush. With `GLINT_PYTHON` set (CI), the official Python MCAP
//! reader and the Foxglove schemas check both files too.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::Arc;
use std::time::{Duration, Instant};

use glint_recorder::read::read;
use glint_shared::codec::{decode, encode};
use glint_shared::msg::{ArmPlan, PlanStep, QueryTrace};
use glint_tests::runner::{Clutter, endpoint, glint, temp_dir, wait_ok};
use glint_tests::watched::{Reaped, Watched, interrupt};

const BIN: &str = env!("CARGO_BIN_EXE_glint-cell");

/// One clutter trial of five opaque objects with the paper's rules.
fn one_trial() -> String {
    Clutter {
        name: "recorded",
        set: "test-opaque",
        trials: 1,
        seed: 2,
        objects: 5,
        max_attempts: 15,
        crops: true,
        extra: "",
    }
    .text()
}

/// Raw messages the recorder last reported flushed.
fn flushed(w: &Watched) -> Option<u64> {
    w.lines().iter().rev().find(|l| l.contains("flushed")).and_then(|l| {
        let v = l.split("raw=").nth(1)?;
        v.split(|c: char| !c.is_ascii_digit()).next()?.parse().ok()
    })
}

fn python_check(file: &Path, extra: &[String]) {
    let Some(py) = std::env::var_os("GLINT_PYTHON") else {
        eprintln!("GLINT_PYTHON not set: the Python MCAP reader check is left to CI");
        return;
    };
    let script = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../scripts/check_mcap.py");
    let out = Command::new(py).arg(script).arg(file).args(extra).output().expect("python");
    let text = String::from_utf8_lossy(&out.stdout);
    eprintln!("{text}{}", String::from_utf8_lossy(&out.stderr));
    assert!(out.status.success(), "the Python MCAP check failed on {}", file.display());
}

#[test]
fn a_recorded_clutter_trial_holds_every_published_message_replays_bit_for_bit_and_survives_sigkill() {
    let d = temp_dir("recorder");
    let file = d.join("one.toml");
    std::fs::write(&file, one_trial()).expect("experiment file");
    let router = endpoint();
    let (clean_dir, killed_dir) = (d.join("clean"), d.join("killed"));
    let cell = Reaped(glint(BIN, &["--router", &router, "--cell", "rec", "up"]));
    let rec = |dir: &Path| {
        let dir = dir.to_str().expect("utf-8").to_string();
        Watched::spawn(
            BIN,
            &["--router", &router, "--cell", "rec", "record", "--out", &dir],
            "warn,glint_recorder=debug",
        )
    };
    let (mut clean, mut killed) = (rec(&clean_dir), rec(&killed_dir));
    clean.wait_for("recording", Duration::from_secs(60));
    killed.wait_for("recording", Duration::from_secs(60));

    // The cell's four nodes up before anything is asked of them.
    glint_tests::runner::wait_live(BIN, &glint_tests::cell_toml(), &router, "rec");

    // A refused request makes the planner log a warning: the log topic is recorded too.
    let refused = Command::new(BIN)
        .arg("--config")
        .arg(glint_tests::cell_toml())
        .args(["--router", &router, "--cell", "rec", "grasp", "--seed", "1", "--x", "5", "--y", "5"])
        .output()
        .expect("glint cell grasp");
    assert!(!refused.status.success(), "a grasp 5 m away must be refused");

    let db = d.join("one.sqlite");
    let (f, db_s) = (file.to_str().expect("utf-8"), db.to_str().expect("utf-8"));
    let mut run = glint(BIN, &["--router", &router, "experiment", "run", f, "--db", db_s, "--attach"]);
    // Kill the second recorder after its second flush, with the trial still running.
    let t0 = Instant::now();
    let mut flushes = 0;
    let mut last = None;
    while flushes < 2 {
        assert!(run.try_wait().expect("wait").is_none(), "the trial ended before the recorder was killed");
        assert!(t0.elapsed() < Duration::from_secs(300), "no flush");
        let n = killed.lines().iter().filter(|l| l.contains("flushed")).count();
        if n != flushes {
            (flushes, last) = (n, flushed(&killed));
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    killed.child.kill().expect("SIGKILL");
    let _ = killed.child.wait();
    // What it reported last before dying (a flush may have landed after we looked).
    let flushed = flushed(&killed).or(last).expect("a flush count");
    wait_ok(run, "the clutter trial");

    // The killed file: readable up to its last flush.
    let kfile = killed_dir.join("glint-000.mcap");
    let (kmsgs, cut) = read(&kfile).expect("the killed file reads");
    eprintln!("killed recorder: {} raw messages read (flushed {flushed}); then {cut:?}", kmsgs.len());
    assert!(kmsgs.len() as u64 >= flushed, "{} read, {flushed} flushed", kmsgs.len());
    python_check(&kfile, &["--killed".into(), flushed.to_string()]);

    // The cleanly stopped one: every message, and the replay check.
    interrupt(&clean.child);
    let status = clean.child.wait().expect("wait");
    let lines = clean.lines();
    assert!(status.success(), "the recorder failed: {lines:?}");
    assert!(
        lines.iter().any(|l| l.contains("every message the nodes published is there")),
        "the recorder's own count check: {lines:?}"
    );
    let cfile = clean_dir.join("glint-000.mcap");
    let (msgs, cut) = read(&cfile).expect("the recording reads");
    assert!(cut.is_none(), "a cleanly finished file reads to its end: {cut:?}");
    let keys = |s: &str| msgs.iter().filter(|m| m.key.ends_with(s)).count();
    assert!(keys("runner/attempt") >= 3, "a clutter trial of 5 objects takes at least 3 attempts");
    assert!(keys("log/planner") >= 1, "the planner's warning was recorded");
    assert_eq!(keys("trace/planner/plan"), keys("planner/plans") + 1, "every plan, and the refused query");
    python_check(&cfile, &[]);

    let out = Command::new(BIN)
        .arg("--config")
        .arg(glint_tests::cell_toml())
        .args(["replay", cfile.to_str().expect("utf-8"), "--check"])
        .output()
        .expect("glint replay --check");
    let text = String::from_utf8_lossy(&out.stdout);
    eprintln!("{text}");
    assert!(out.status.success() && text.contains(", 0 differ"), "replay --check: {text}");

    // A plan changed by one ulp in one joint is caught.
    let cfg = glint_tests::checkout_config();
    let mut tampered = msgs.clone();
    let m = tampered
        .iter_mut()
        .find(|m| {
            m.key.ends_with("trace/planner/plan") && decode::<QueryTrace>(&m.data).is_ok_and(|t| t.error.is_none())
        })
        .expect("a plan trace");
    let mut trace = decode::<QueryTrace>(&m.data).expect("trace");
    let mut plan = decode::<ArmPlan>(&trace.reply).expect("plan");
    let point = plan
        .steps
        .iter_mut()
        .find_map(|s| match s {
            PlanStep::Move { trajectory, .. } => trajectory.points_rad.last_mut(),
            _ => None,
        })
        .expect("a move");
    point[3] = f64::from_bits(point[3].to_bits() + 1);
    trace.reply = encode(&plan).expect("encode");
    m.data = encode(&trace).expect("encode");
    let r = glint_experiments::cell::replay::check(&cfg, &tampered, None).expect("check");
    assert_eq!(r.differ.len(), 1, "one changed plan is found: {:?}", r.differ);
    assert!(r.proposals_same >= 3 && r.plans_same >= 2, "{r:?}");

    // Republished as fast as possible onto another cell's keys: every raw message arrives.
    let rt = tokio::runtime::Builder::new_multi_thread().worker_threads(2).enable_all().build().expect("runtime");
    let got = rt.block_on(async {
        let mut z = cfg.zenoh.clone();
        z.router = router.clone();
        let session = glint_shared::bus::open_client(&z, Duration::from_secs(10)).await.expect("session");
        let n = Arc::new(std::sync::atomic::AtomicUsize::new(0));
        let counted = n.clone();
        let sub = session
            .declare_subscriber("glint/again/**")
            .callback(move |_| {
                counted.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
            })
            .await
            .expect("subscriber");
        let out = Command::new(BIN)
            .arg("--config")
            .arg(glint_tests::cell_toml())
            .args(["--router", &router, "replay", cfile.to_str().expect("utf-8"), "--fast", "--to-cell", "again"])
            .output()
            .expect("glint replay");
        assert!(out.status.success(), "replay: {}", String::from_utf8_lossy(&out.stderr));
        tokio::time::sleep(Duration::from_millis(500)).await;
        let _ = sub.undeclare().await;
        let _ = session.close().await;
        n.load(std::sync::atomic::Ordering::Relaxed)
    });
    assert_eq!(got, msgs.len(), "every recorded message republished on glint/again/...");

    interrupt(&cell.0);
}
