//! The binary runs outside its checkout: the built `glint` copied with a cell folder
//! (`cell.toml` as committed, its `models/`, an experiment file) to a temporary folder
//! outside the repository, with an empty home and no data directory, runs a short
//! experiment there and records the rows the checkout records for the same file.

use std::path::Path;
use std::process::{Command, Stdio};

use glint_tests::runner::{Clutter, endpoint, glint, outcomes, temp_dir, wait_ok};

const BIN: &str = env!("CARGO_BIN_EXE_glint-cell");

fn copy(from: &Path, to: &Path) {
    std::fs::create_dir_all(to.parent().expect("a folder")).expect("folder");
    std::fs::copy(from, to).unwrap_or_else(|e| panic!("copy {} -> {}: {e}", from.display(), to.display()));
}

#[test]
fn a_copied_binary_with_a_cell_folder_records_the_checkouts_rows() {
    let d = temp_dir("anywhere");
    let repo = glint_tests::cell_toml().parent().expect("repository").canonicalize().expect("repository");
    assert!(!d.starts_with(&repo), "the temporary folder {} is outside the checkout", d.display());
    let (cell, home) = (d.join("cell"), d.join("home"));
    std::fs::create_dir_all(&home).expect("home");
    let bin = d.join("bin/glint");
    copy(Path::new(BIN), &bin);
    copy(&repo.join("cell.toml"), &cell.join("cell.toml"));
    for m in ["teacher", "rgb-st", "rgbd-st"] {
        let w = format!("models/{m}/weights.cbor");
        copy(&repo.join(&w), &cell.join(&w));
    }
    let exp = Clutter {
        name: "anywhere",
        set: "test-opaque",
        trials: 1,
        seed: 41,
        objects: 2,
        max_attempts: 3,
        crops: false,
        extra: "",
    }
    .text();
    std::fs::write(cell.join("small.toml"), exp).expect("experiment file");

    // In the checkout, as the other process tests run it.
    let here = d.join("checkout.sqlite");
    let f = cell.join("small.toml");
    let router = endpoint();
    wait_ok(
        glint(
            BIN,
            &[
                "--router",
                &router,
                "experiment",
                "run",
                f.to_str().expect("utf-8"),
                "--db",
                here.to_str().expect("utf-8"),
            ],
        ),
        "the run in the checkout",
    );

    // The copy, from the cell folder: ./cell.toml, models beside it, nothing else.
    let router = endpoint();
    let log = std::fs::File::create(d.join("anywhere.log")).expect("log");
    let run = |db: &str, log: std::fs::File| {
        Command::new(&bin)
            .current_dir(&cell)
            .env_clear()
            .env("HOME", &home)
            .env("PATH", std::env::var_os("PATH").unwrap_or_default())
            .args(["--router", &router, "experiment", "run", "small.toml", "--db", db])
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .stderr(log)
            .spawn()
            .expect("spawn the copied binary")
    };
    let ok = std::panic::catch_unwind(|| wait_ok(run("rows.sqlite", log), "the copied binary's run"));
    let said = std::fs::read_to_string(d.join("anywhere.log")).unwrap_or_default();
    assert!(ok.is_ok(), "the copied binary failed; it said:\n{said}");

    // Without the teacher's weights in the cell folder it stops and says where it looked,
    // instead of finding the checkout's (the build folder is never searched).
    let teacher = cell.join("models/teacher/weights.cbor");
    std::fs::rename(&teacher, d.join("teacher.cbor")).expect("move the weights away");
    let log = std::fs::File::create(d.join("missing.log")).expect("log");
    let status = run("none.sqlite", log).wait().expect("wait");
    let said = std::fs::read_to_string(d.join("missing.log")).unwrap_or_default();
    assert!(!status.success(), "ran without its teacher's weights; it said:\n{said}");
    assert!(said.contains("looked for models/teacher/weights.cbor"), "the error names the search:\n{said}");

    let (want, got) = (outcomes(&here), outcomes(&cell.join("rows.sqlite")));
    assert!(want.len() >= 2, "2 objects take at least 2 attempts: {}", want.len());
    assert_eq!(got, want, "the copy's rows differ from the checkout's");
}
