//! With no router running, a client command says so in one line: the endpoint, how to
//! start a router, and nothing of Zenoh's internals (no source paths, no type names).

use std::process::{Command, Stdio};

use glint_tests::runner::{endpoint, temp_dir};

const BIN: &str = env!("CARGO_BIN_EXE_glint-cell");

#[test]
fn client_commands_say_in_one_line_that_no_router_answers() {
    let d = temp_dir("no-router");
    let out = d.join("rec");
    let commands: [&[&str]; 3] =
        [&["status"], &["grasp", "--seed", "1", "--truth"], &["record", "--out", out.to_str().expect("utf-8")]];
    // All three at once: each waits out Zenoh's connect timeout.
    let runs: Vec<_> = commands
        .iter()
        .map(|args| {
            let router = endpoint();
            let c = Command::new(BIN)
                .arg("--config")
                .arg(glint_tests::cell_toml())
                .args(["--router", &router])
                .args(*args)
                .env_remove("GLINT_LOG")
                .stdout(Stdio::piped())
                .stderr(Stdio::piped())
                .spawn();
            (args, router, c)
        })
        .collect();
    for (args, router, child) in runs {
        let out = child.and_then(|c| c.wait_with_output()).expect("run glint");
        let err = String::from_utf8_lossy(&out.stderr);
        let lines: Vec<&str> = err.lines().filter(|l| !l.trim().is_empty()).collect();
        assert!(!out.status.success(), "{args:?} succeeded without a router");
        assert_eq!(lines.len(), 1, "{args:?}: one line, got:\n{err}");
        let line = lines[0];
        assert!(line.contains(&format!("no Zenoh router answers at {router}")), "{args:?}: {line}");
        assert!(line.contains("glint cell up"), "{args:?} names how to start one: {line}");
        assert_eq!(line.matches(&router).count(), 1, "{args:?} names the endpoint once: {line}");
        assert!(!line.contains(".rs:") && !line.contains("Single("), "{args:?}: no Zenoh internals: {line}");
    }
}
