//! `glint bench` gives every stage it names, each a positive time, as JSON for a second
//! build to be compared with (`--against` reads this).

use std::collections::BTreeMap;
use std::process::Command;

const BIN: &str = env!("CARGO_BIN_EXE_glint-cell");

#[test]
fn the_bench_times_every_stage_of_a_frame_a_proposal_an_attempt_and_a_training_step() {
    let out = Command::new(BIN)
        .arg("--config")
        .arg(glint_tests::cell_toml())
        .args(["bench", "--rounds", "1", "--json", "--attempts", "--training"])
        .output()
        .expect("glint bench");
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let rounds: Vec<BTreeMap<String, f64>> = serde_json::from_slice(&out.stdout).expect("JSON rounds");
    assert_eq!(rounds.len(), 1);
    let r = &rounds[0];
    for stage in [
        "frame",
        "frame.ir",
        "frame.match",
        "frame.colour",
        "propose.fc-gqcnn",
        "propose.rgb-st",
        "propose.rgbd-m",
        "propose.height_map",
        "net.teacher_8_heights",
        "attempt",
        "attempt.capture",
        "attempt.propose",
        "attempt.execute",
        "train.student_step",
        "train.student_step_burn",
        "train.teacher_step",
        "train.teacher_step_burn",
    ] {
        let v = r.get(stage).unwrap_or_else(|| panic!("no {stage} in {r:?}"));
        assert!(v.is_finite() && *v > 0.0, "{stage}: {v}");
    }
    // The parts are parts: a frame's stages within the frame, an attempt's within it.
    assert!(r["frame.ir"] + r["frame.match"] <= r["frame"] * 1.05, "{r:?}");
    assert!(r["attempt.capture"] + r["attempt.propose"] + r["attempt.execute"] <= r["attempt"], "{r:?}");
    // Bad input is a named error.
    let out = Command::new(BIN).args(["bench", "--rounds", "0"]).output().expect("glint bench");
    assert!(!out.status.success() && String::from_utf8_lossy(&out.stderr).contains("--rounds"));
}
