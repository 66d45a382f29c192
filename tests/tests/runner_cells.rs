//! One experiment over several cells the way a lab spreads it: a cell in its own process
//! on the runner's router, a second process joining that router (`glint cell up --join`), and
//! a third behind its own router connected to the first (a stand-in for another machine,
//! on loopback). One cell is killed mid-run: its trial is taken back by the others, and
//! the database ends with the rows of a run on one cell.

use std::process::Child;
use std::time::Duration;

use glint_experiments::runner::store::Store;
use glint_tests::Procs;
use glint_tests::runner::{Clutter, endpoint as port, outcomes, rows, temp_dir, wait_for_attempts, wait_ok};

const BIN: &str = env!("CARGO_BIN_EXE_glint-cell");

/// 6 trials of 3 opaque objects; a lost cell is given up after 5 s.
fn small() -> String {
    Clutter {
        name: "cells",
        set: "test-opaque",
        trials: 6,
        seed: 8,
        objects: 3,
        max_attempts: 6,
        crops: false,
        extra: "[timeouts]\nreset_s = 30.0\ncapture_s = 30.0\npropose_s = 30.0\nplan_s = 30.0\nexecute_s = 60.0\ncell_lost_s = 5.0\n",
    }.text()
}

fn glint(args: &[&str]) -> Child {
    glint_tests::runner::glint(BIN, args)
}

#[test]
fn cells_in_other_processes_and_behind_another_router_share_an_experiment_and_a_lost_cell_gives_its_trial_back() {
    let d = temp_dir("cells");
    let file = d.join("cells.toml");
    std::fs::write(&file, small()).expect("file");
    let f = file.to_str().expect("utf-8 path");

    // The reference: one cell started by the runner itself.
    let one = d.join("one.sqlite");
    let one_s = one.to_str().expect("path");
    wait_ok(glint(&["--router", &port(), "experiment", "run", f, "--db", one_s]), "the one-cell run");
    let want = outcomes(&one);

    let (a, b) = (port(), port());
    let mut procs = Procs::default();
    procs.0.push(glint(&["--router", &a, "--cell", "cell-a", "up"]));
    std::thread::sleep(Duration::from_millis(500));
    procs.0.push(glint(&["--router", &a, "--cell", "cell-c", "up", "--join"]));
    // "Another machine": its own router, connected to the first.
    procs.0.push(glint(&["--router", &b, "--peer", &a, "--cell", "cell-b", "up"]));
    let three = d.join("three.sqlite");
    let three_s = three.to_str().expect("path");
    // Give the cells time to come up before the runner looks (it takes whichever are live).
    std::thread::sleep(Duration::from_secs(8));
    let runner = glint(&["--router", &a, "experiment", "run", f, "--db", three_s, "--attach"]);
    wait_for_attempts(&three, 3);
    // Kill the joined cell (cell-c) in the middle of whatever it is doing.
    let mut c = procs.0.remove(1);
    c.kill().expect("kill cell-c");
    let _ = c.wait();
    wait_ok(runner, "the three-cell run");
    let got = rows(&three);
    let cells: std::collections::BTreeSet<&str> = got.iter().map(|r| r.cell.as_str()).collect();
    eprintln!("cells that recorded attempts: {cells:?}");
    assert!(cells.contains("cell-b"), "the cell behind the second router ran trials: {cells:?}");
    assert!(cells.len() >= 2, "{cells:?}");
    assert_eq!(outcomes(&three), want, "the same rows as on one cell, each attempt once");
    // cell-c was inside a trial (6 trials, 3 cells, 3 attempts done): its next request found
    // no node, and after cell_lost_s its trial went back to the queue.
    let (s, _) = Store::open_read(&three).expect("db");
    let incidents = s.incidents().expect("incidents");
    eprintln!("incidents: {incidents:?}");
    assert!(incidents.iter().any(|(c, _, _)| c == "cell-c"), "{incidents:?}");
    drop(procs);
}

/// 3 trials of 2 objects; a silent node is waited for up to 60 s.
fn node() -> String {
    Clutter {
        name: "node",
        set: "test-specular",
        trials: 3,
        seed: 9,
        objects: 2,
        max_attempts: 4,
        crops: false,
        extra: "[timeouts]\ncell_lost_s = 60.0\n",
    }
    .text()
}

#[test]
fn a_node_that_stops_answering_is_an_incident_and_the_attempt_runs_again_when_it_is_back() {
    let d = temp_dir("node");
    let file = d.join("node.toml");
    std::fs::write(&file, node()).expect("file");
    let f = file.to_str().expect("utf-8 path");
    let one = d.join("one.sqlite");
    wait_ok(glint(&["--router", &port(), "experiment", "run", f, "--db", one.to_str().expect("p")]), "reference");
    let want = outcomes(&one);

    // A cell of separate node processes, as on a real robot.
    let r = port();
    let node = |name: &str| glint(&["--router", &r, "--cell", "nodes", "node", name]);
    let mut procs = Procs::default();
    procs.0.push(glint(&["--router", &r, "--cell", "nodes", "router"]));
    std::thread::sleep(Duration::from_millis(500));
    for n in ["camera", "perception", "planner", "arm"] {
        procs.0.push(node(n));
    }
    std::thread::sleep(Duration::from_secs(6));
    let db = d.join("node.sqlite");
    let runner = glint(&["--router", &r, "experiment", "run", f, "--db", db.to_str().expect("p"), "--attach"]);
    wait_for_attempts(&db, 2);
    // Perception goes away until the runner has met the outage (at least 3 s, and until
    // an incident is recorded: a slow frame can keep the runner in other steps for the
    // first seconds), then a new perception process takes its place.
    let mut p = procs.0.remove(2);
    p.kill().expect("kill perception");
    let _ = p.wait();
    let t0 = std::time::Instant::now();
    std::thread::sleep(Duration::from_secs(3));
    while Store::open_read(&db).ok().and_then(|(s, _)| s.incidents().ok()).is_none_or(|i| i.is_empty()) {
        assert!(t0.elapsed() < Duration::from_secs(180), "the runner never met the outage");
        std::thread::sleep(Duration::from_millis(100));
    }
    procs.0.push(node("perception"));
    wait_ok(runner, "the run across the outage");
    let (s, _) = Store::open_read(&db).expect("db");
    let incidents = s.incidents().expect("incidents");
    eprintln!("incidents: {incidents:?}");
    assert_eq!(outcomes(&db), want, "the outage changes no row");
    // The runner kept proposing during the outage: each try found no perception, was an
    // incident, and waited for the new process.
    assert!(!incidents.is_empty(), "the outage was seen");
    assert!(incidents.iter().all(|(c, step, _)| c == "nodes" && step == "propose"), "{incidents:?}");
    drop(procs);
}
