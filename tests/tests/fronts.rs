//! `glint run` and `glint experiment eval isolated` are thin fronts of the runner and its one attempt
//! engine: for the same seeds they give the outcomes the commands gave before the engine
//! (`tests/golden/`, recorded with the binary of 4db9d3e, whose `run` and `eval` each had
//! their own attempt loop): the same objects, the same outcome or reason, the same
//! simulated time. A change meant to move the outcomes (the sensors' noise draws, issue
//! 21) re-records the camera-dependent ones with `scripts/record_goldens.py` and says so in
//! their headers; the truth's run is still the first record.

use std::process::Command;

const BIN: &str = env!("CARGO_BIN_EXE_glint-cell");

fn golden(name: &str) -> Vec<String> {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("golden").join(name);
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    text.lines().filter(|l| !l.starts_with('#')).map(str::to_string).collect()
}

/// The command's stdout lines that `keep` selects, wall times taken out.
fn lines(args: &[&str], keep: impl Fn(&str) -> bool) -> Vec<String> {
    let out = Command::new(BIN)
        .arg("--config")
        .arg(glint_tests::cell_toml())
        .args(args)
        .output()
        .unwrap_or_else(|e| panic!("{args:?}: {e}"));
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success() || args[0] == "eval", "{args:?}: {}", String::from_utf8_lossy(&out.stderr));
    text.lines().filter(|l| keep(l)).map(without_wall).collect()
}

/// Drops ", N ms wall" from a line (the one machine-dependent figure).
fn without_wall(l: &str) -> String {
    match (l.rfind(", "), l.ends_with(" ms wall)")) {
        (Some(i), true) => format!("{})", &l[..i]),
        _ => l.to_string(),
    }
}

// One test per case: they run side by side (most of each is a cell starting and waiting).
#[test]
fn run_gives_the_outcomes_it_gave_before_the_engine_fc_gqcnn_on_glass() {
    let args = ["run", "--attempts", "8", "--seed", "3", "--set", "test-transparent"];
    assert_eq!(lines(&args, |l| l.starts_with("trial")), golden("run-fc-gqcnn-glass.txt"));
}

#[test]
fn run_gives_the_outcomes_it_gave_before_the_engine_rgbd_m_on_three_metal_objects() {
    let args =
        ["run", "--attempts", "4", "--seed", "7", "--objects", "3", "--set", "test-specular", "--method", "rgbd-m"];
    assert_eq!(lines(&args, |l| l.starts_with("trial")), golden("run-rgbd-m-three.txt"));
}

#[test]
fn run_gives_the_outcomes_it_gave_before_the_engine_truth_on_glass() {
    let args = ["run", "--attempts", "6", "--seed", "1", "--method", "truth", "--set", "test-transparent"];
    assert_eq!(lines(&args, |l| l.starts_with("trial")), golden("run-truth-glass.txt"));
}

#[test]
fn eval_isolated_gives_the_outcomes_it_gave_before_the_engine() {
    let args = [
        "eval",
        "isolated",
        "--per-object",
        "1",
        "--seed",
        "5000",
        "--set",
        "test-transparent",
        "--set",
        "test-specular",
    ];
    let got =
        lines(&args, |l| l.starts_with("  transparent-") || l.starts_with("  specular-") || l.starts_with("test-"));
    assert_eq!(got, golden("eval-isolated.txt"));
}

/// `glint cell grasp` on a running cell gives, for the same seeds, the outcome `glint grasp`
/// gave before the engine (`tests/golden/grasp.txt`, recorded with the binary of 2b6b09a):
/// the truth, a method on depth, a colour method on glass, a given grasp with a guarded
/// descent. The whole outcome is compared (contacts, poses, times) but its header and wall time.
#[test]
fn grasp_gives_the_outcomes_it_gave_before_the_engine() {
    use glint_tests::runner::{endpoint, glint, wait_live};
    let (router, cell) = (endpoint(), "fronts-grasp");
    let _cell = glint_tests::Procs(vec![glint(BIN, &["--router", &router, "--cell", cell, "cell", "up"])]);
    wait_live(BIN, &glint_tests::cell_toml(), &router, cell);
    for line in golden("grasp.txt") {
        let (args, want) = line.split_once('\t').expect("args, a tab, the outcome");
        let mut cmd = vec!["--router", router.as_str(), "--cell", cell, "cell", "grasp"];
        cmd.extend(args.split(' '));
        let out = Command::new(BIN)
            .arg("--config")
            .arg(glint_tests::cell_toml())
            .args(&cmd)
            .output()
            .unwrap_or_else(|e| panic!("{args}: {e}"));
        let text = String::from_utf8_lossy(&out.stdout);
        let json = text
            .split_once("outcome: ")
            .and_then(|(_, rest)| rest.split_once("\nsummary:"))
            .unwrap_or_else(|| panic!("{args}: no outcome in {text}"))
            .0;
        let mut got: serde_json::Value = serde_json::from_str(json).expect("outcome JSON");
        let o = got.as_object_mut().expect("an object");
        o.remove("header");
        o.remove("wall_ms");
        let want: serde_json::Value = serde_json::from_str(want).expect("golden JSON");
        assert_eq!(got, want, "{args}");
    }
}
