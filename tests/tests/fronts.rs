//! `glint run` and `glint experiment eval isolated` are thin fronts of the runner and its one attempt
//! engine: for the same seeds they give the outcomes the commands gave before the engine
//! (`tests/golden/`, recorded with the binary of 4db9d3e, whose `run` and `eval` each had
//! their own attempt loop): the same objects, the same outcome or reason, the same
//! simulated time. A change meant to move the outcomes (the sensors' noise draws, issue
//! 21) re-records the camera-dependent ones with `scripts/record_goldens.py` and says so in
//! their headers; the truth's run is still the first record. Each file names its own case
//! (the `#> ` line: the arguments and the lines kept), which the test and the script both
//! read, so a case cannot be added to one and not the other.

use std::process::Command;

const BIN: &str = env!("CARGO_BIN_EXE_glint-cell");

fn golden(name: &str) -> Vec<String> {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("golden").join(name);
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    text.lines().map(str::to_string).collect()
}

/// Runs the case of golden file `name` and compares its lines with the file's. The case is
/// the file's `#> ` header line, which `scripts/record_goldens.py` reads too: a JSON object
/// of the command's arguments (`args`) and the prefixes of the stdout lines compared
/// (`keep`).
fn check(name: &str) {
    let all = golden(name);
    let head = all.iter().find_map(|l| l.strip_prefix("#> ")).unwrap_or_else(|| panic!("{name}: no `#> ` case"));
    let case: serde_json::Value = serde_json::from_str(head).unwrap_or_else(|e| panic!("{name}: the case {head}: {e}"));
    let strings = |key: &str| -> Vec<String> {
        let v = case[key].as_array().unwrap_or_else(|| panic!("{name}: the case has no list {key:?}"));
        v.iter().map(|s| s.as_str().unwrap_or_else(|| panic!("{name}: {key}: {s} is no string")).to_string()).collect()
    };
    let (args, keep) = (strings("args"), strings("keep"));
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    let want: Vec<String> = all.into_iter().filter(|l| !l.starts_with('#')).collect();
    assert_eq!(lines(&args, |l| keep.iter().any(|k| l.starts_with(k.as_str()))), want, "{name}");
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
    check("run-fc-gqcnn-glass.txt");
}

#[test]
fn run_gives_the_outcomes_it_gave_before_the_engine_rgbd_m_on_three_metal_objects() {
    check("run-rgbd-m-three.txt");
}

#[test]
fn run_gives_the_outcomes_it_gave_before_the_engine_truth_on_glass() {
    check("run-truth-glass.txt");
}

#[test]
fn eval_isolated_gives_the_outcomes_it_gave_before_the_engine() {
    check("eval-isolated.txt");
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
    for line in golden("grasp.txt").into_iter().filter(|l| !l.starts_with('#')) {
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
