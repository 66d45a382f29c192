//! The runner across hosts: a second host as a network namespace of its own, joined to
//! this one by a veth pair, with a cell and its own Zenoh router inside. The two routers
//! link by explicit endpoints on the veth addresses only (the one exception to Glint's
//! loopback rule: a test standing in for a second machine); the runner, on this host,
//! spreads a small experiment over both cells and gets the rows one cell gets. The test
//! removes the namespace and the link it made.
//!
//! It needs root (or CAP_NET_ADMIN) and `ip`; where it cannot make a namespace it prints
//! SKIPPED and returns. `#[ignore]`d so the newcomer's `cargo test --workspace` does not
//! touch the network setup; `.ci/run` runs it with `--ignored --nocapture`, which shows
//! SKIPPED where it did not run.

use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::time::Duration;

use glint_tests::Procs;
use glint_tests::runner::{Clutter, endpoint, outcomes, rows, temp_dir, wait_live, wait_ok};

const BIN: &str = env!("CARGO_BIN_EXE_glint-cell");

/// The namespace, the veth pair and its /30: removed again when dropped.
struct Host2 {
    ns: String,
    veth: String,
    here: String,
    there: String,
}

fn ip(args: &[&str]) -> Result<(), String> {
    let out = Command::new("ip").args(args).output().map_err(|e| format!("ip: {e}"))?;
    if out.status.success() {
        Ok(())
    } else {
        Err(format!("ip {}: {}", args.join(" "), String::from_utf8_lossy(&out.stderr).trim()))
    }
}

impl Host2 {
    fn make() -> Result<Self, String> {
        let id = std::process::id();
        let net = 16 + id % 200;
        let h = Host2 {
            ns: format!("glint-{id}"),
            veth: format!("gv{}", id % 1_000_000),
            here: format!("10.231.{net}.1"),
            there: format!("10.231.{net}.2"),
        };
        let peer = format!("{}p", h.veth);
        ip(&["netns", "add", &h.ns])?;
        let steps: [&[&str]; 7] = [
            &["link", "add", &h.veth, "type", "veth", "peer", "name", &peer],
            &["link", "set", &peer, "netns", &h.ns],
            &["addr", "add", &format!("{}/30", h.here), "dev", &h.veth],
            &["link", "set", &h.veth, "up"],
            &["-n", &h.ns, "addr", "add", &format!("{}/30", h.there), "dev", &peer],
            &["-n", &h.ns, "link", "set", &peer, "up"],
            &["-n", &h.ns, "link", "set", "lo", "up"],
        ];
        for s in steps {
            ip(s)?;
        }
        Ok(h)
    }
}

impl Drop for Host2 {
    fn drop(&mut self) {
        let _ = ip(&["link", "del", &self.veth]);
        let _ = ip(&["netns", "del", &self.ns]);
    }
}

/// 4 trials of 2 opaque objects.
fn small() -> String {
    Clutter {
        name: "hosts",
        set: "test-opaque",
        trials: 4,
        seed: 21,
        objects: 2,
        max_attempts: 4,
        crops: false,
        extra: "[timeouts]\ncell_lost_s = 30.0\n",
    }
    .text()
}

/// `glint --config <cfg> <args>` on this host, or inside namespace `ns`.
fn glint(cfg: &Path, ns: Option<&str>, args: &[&str]) -> Child {
    let mut c = match ns {
        Some(ns) => {
            let mut c = Command::new("ip");
            c.args(["netns", "exec", ns, BIN]);
            c
        }
        None => Command::new(BIN),
    };
    c.arg("--config").arg(cfg).args(args).stdin(Stdio::null()).stdout(Stdio::null()).stderr(Stdio::null());
    c.spawn().expect("spawn glint")
}

#[test]
#[ignore = "makes a network namespace (root): .ci/run runs it with --ignored"]
fn an_experiment_spread_over_a_cell_in_another_network_namespace_gets_the_rows_of_one_cell() {
    let host2 = match Host2::make() {
        Ok(h) => h,
        Err(why) => {
            eprintln!("SKIPPED: no network namespace could be made here ({why})");
            return;
        }
    };
    let d = temp_dir("namespace");
    let file = d.join("hosts.toml");
    std::fs::write(&file, small()).expect("experiment file");
    let f = file.to_str().expect("utf-8 path");
    // The committed cell config, its model paths made absolute, non-loopback endpoints
    // allowed (only the veth pair's are ever named).
    let text =
        glint_tests::cell_toml_text_anywhere().replacen("allow_non_loopback = false", "allow_non_loopback = true", 1);
    assert!(text.contains("allow_non_loopback = true"), "cell.toml names allow_non_loopback");
    let cfg = d.join("cell.toml");
    std::fs::write(&cfg, text).expect("cell.toml");

    // The reference: one cell, on loopback.
    let one = d.join("one.sqlite");
    let ref_args = ["--router", &endpoint(), "experiment", "run", f, "--db", one.to_str().expect("path")];
    wait_ok(glint(&cfg, None, &ref_args), "the one-cell run");
    let want = outcomes(&one);

    let (a, b) = (format!("tcp/{}:17461", host2.here), format!("tcp/{}:17462", host2.there));
    let mut procs = Procs::default();
    procs.0.push(glint(&cfg, None, &["--router", &a, "--cell", "cell-a", "up"]));
    std::thread::sleep(Duration::from_millis(500));
    procs.0.push(glint(&cfg, Some(&host2.ns), &["--router", &b, "--peer", &a, "--cell", "cell-b", "up"]));
    // Both cells up, seen through the first router, before the runner looks (it takes
    // whichever are live).
    for cell in ["cell-a", "cell-b"] {
        wait_live(BIN, &cfg, &a, cell);
    }
    let two = d.join("two.sqlite");
    let run = ["--router", &a, "experiment", "run", f, "--db", two.to_str().expect("path"), "--attach"];
    wait_ok(glint(&cfg, None, &run), "the two-host run");
    let got = rows(&two);
    let cells: std::collections::BTreeSet<&str> = got.iter().map(|r| r.cell.as_str()).collect();
    eprintln!("cells that recorded attempts: {cells:?} ({} attempts)", got.len());
    assert!(cells.contains("cell-b"), "the cell in the other namespace ran trials: {cells:?}");
    assert!(cells.contains("cell-a"), "{cells:?}");
    assert_eq!(outcomes(&two), want, "the same rows as on one cell, each attempt once");
    drop(procs);
    drop(host2);
}
