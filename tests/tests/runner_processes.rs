//! The experiment runner as a user runs it: `glint experiment run` in its own process,
//! killed with SIGKILL at random points and started again, and spread over two cells.
//! Every run of the same file must leave the same attempts in its database, each once.

use std::path::Path;
use std::process::Child;
use std::time::{Duration, Instant};

use glint_shared::rng::Rng;
use glint_tests::runner::{Clutter, count, endpoint, glint, outcomes, rows, temp_dir, wait_ok};

const BIN: &str = env!("CARGO_BIN_EXE_glint-cell");

/// A small clutter experiment: 3 trials of 3 opaque objects, the paper's stop rule.
fn small() -> String {
    Clutter {
        name: "resume",
        set: "test-opaque",
        trials: 3,
        seed: 5,
        objects: 3,
        max_attempts: 6,
        crops: true,
        extra: "",
    }
    .text()
}

fn spawn(file: &Path, db: &Path, extra: &[&str]) -> Child {
    let (f, d) = (file.to_str().expect("utf-8 path"), db.to_str().expect("utf-8 path"));
    let router = endpoint();
    let mut args = vec!["--router", &router, "experiment", "run", f, "--db", d];
    args.extend_from_slice(extra);
    glint(BIN, &args)
}

#[test]
fn a_runner_killed_three_times_resumes_to_the_rows_of_an_uninterrupted_run_and_two_cells_give_them_too() {
    let d = temp_dir("runner");
    let file = d.join("resume.toml");
    std::fs::write(&file, small()).expect("experiment file");

    let whole = d.join("whole.sqlite");
    wait_ok(spawn(&file, &whole, &[]), "the uninterrupted run");
    let want = outcomes(&whole);
    let n = want.len();
    assert!(n >= 6, "3 trials of 3 objects take at least 3 attempts each: {n}");
    let stops = want.iter().filter(|r| r.stop.is_some()).count();
    assert_eq!(stops, 3, "each trial ends once");

    // Three kills, each after a random number of new attempts and a random moment inside
    // the next one.
    let killed = d.join("killed.sqlite");
    let mut r = Rng::new(2026);
    let mut kills = Vec::new();
    for _ in 0..3 {
        let before = count(&killed);
        let target = (before + 1 + r.below(2) as usize).min(n - 1);
        let mut c = spawn(&file, &killed, &[]);
        let t0 = Instant::now();
        // The time one attempt takes, from the last two new rows seen (a first guess until
        // then): the kill lands at a random moment in the first half of the next attempt,
        // however fast attempts are.
        let (mut seen, mut last_row, mut attempt) = (before, None::<Instant>, Duration::from_millis(300));
        loop {
            let now = count(&killed);
            if now > seen {
                let t = Instant::now();
                if let Some(l) = last_row {
                    attempt = (t - l) / (now - seen) as u32;
                }
                (seen, last_row) = (now, Some(t));
            }
            if now >= target {
                break;
            }
            assert!(c.try_wait().expect("wait").is_none(), "the runner ended before it was killed");
            assert!(t0.elapsed() < Duration::from_secs(300), "no progress");
            std::thread::sleep(Duration::from_millis(10));
        }
        let half_ms = (attempt.as_millis() as u64 / 2).max(1);
        std::thread::sleep(Duration::from_millis(r.below(half_ms)));
        c.kill().expect("SIGKILL");
        let _ = c.wait();
        kills.push(count(&killed));
    }
    eprintln!("killed with {kills:?} of {n} attempts recorded");
    assert!(kills.windows(2).all(|w| w[0] <= w[1]) && kills[2] < n, "killed mid-run each time: {kills:?}");
    wait_ok(spawn(&file, &killed, &[]), "the resumed run");
    let got = outcomes(&killed);
    assert_eq!(got.len(), n, "every attempt once (killed after {kills:?})");
    assert_eq!(got, want, "the resumed run's rows equal the uninterrupted run's");

    let two = d.join("two.sqlite");
    wait_ok(spawn(&file, &two, &["--cells", "2"]), "the two-cell run");
    let cells: std::collections::BTreeSet<String> = rows(&two).into_iter().map(|r| r.cell).collect();
    assert_eq!(cells.len(), 2, "both cells ran trials: {cells:?}");
    assert_eq!(outcomes(&two), want, "two cells give the rows of one");
}

#[test]
fn a_step_that_never_answers_in_time_stops_the_run_after_five_incidents_with_the_reason() {
    let d = temp_dir("stuck");
    let file = d.join("stuck.toml");
    // A frame takes about 0.5 s to render: a 0.1 s capture timeout never holds.
    let text = small().replace("name = \"resume\"", "name = \"stuck\"") + "[timeouts]\ncapture_s = 0.1\n";
    std::fs::write(&file, text).expect("file");
    let db = d.join("stuck.sqlite");
    let out = std::process::Command::new(BIN)
        .arg("--config")
        .arg(glint_tests::cell_toml())
        .args(["--router", &endpoint(), "experiment", "run"])
        .arg(&file)
        .arg("--db")
        .arg(&db)
        .output()
        .expect("run");
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "the run must fail");
    assert!(
        err.contains("5 incidents") && err.contains("capture") && err.contains("run the same command again"),
        "{err}"
    );
    let (s, _) = glint_experiments::runner::store::Store::open_read(&db).expect("db");
    assert_eq!(s.count().expect("count"), 0, "nothing recorded as an outcome");
    assert_eq!(s.incidents().expect("incidents").len(), glint_experiments::runner::work::MAX_INCIDENTS);
}
