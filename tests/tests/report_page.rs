//! `report.html` as a reader gets it: a recorded clutter experiment (fc-gqcnn on
//! transparent and on opaque objects, so that some attempts fail and some hold), its
//! report written twice, once with its pictures from the recording (which the database
//! names) and once rendered again from the seeds (`--render-again`, on one thread): both pages must show the same pictures,
//! byte for byte, and a card with both pictures for every failed attempt; and in the
//! recording, each attempt's captures after the attempt before it and of its own reset's
//! scene (no camera work runs ahead across a reset, issue 21). Then, where
//! Chromium and a Python 3 are installed (`GLINT_CHROMIUM`, `GLINT_PYTHON`, else
//! `chromium` and `python3` on the path; CI installs Chromium), the page is opened in
//! headless Chromium (`scripts/check_report.py`, the standard library only, Chromium on
//! its DevTools pipe in a network namespace of its own where one can be made): no console
//! error, no network request,
//! every table row of the Markdown report in the page, every failed attempt's pictures
//! decoded, and the outcome filter hiding the other cards; elsewhere that part says
//! SKIPPED.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;

use glint_experiments::runner::store::Store;
use glint_tests::runner::{glint, temp_dir, wait_ok};

const BIN: &str = env!("CARGO_BIN_EXE_glint-cell");

const EXPERIMENT: &str = "name = \"pictured\"
protocol = \"clutter\"
methods = [\"fc-gqcnn\"]
sets = [\"test-transparent\", \"test-opaque\"]
trials = 1
seed = 3
[policy]
name = \"random-crop\"
crop_side_m = 0.2
threshold = 0.4
max_crops = 50
[clutter]
objects = 3
consecutive_failures = 3
max_attempts = 6
";

/// Every card of a page: its id, its picture sources (data URIs) and its caption's
/// frame source.
fn cards(page: &str) -> BTreeMap<String, (Vec<String>, String)> {
    let mut out = BTreeMap::new();
    for chunk in page.split("<figure class=\"card ").skip(1) {
        let body = chunk.split("</figure>").next().expect("a card ends");
        let id = body.split("id=\"").nth(1).and_then(|s| s.split('"').next()).expect("an id").to_string();
        let srcs: Vec<String> =
            body.split("src=\"").skip(1).filter_map(|s| s.split('"').next()).map(str::to_string).collect();
        let source = body.split("<small>").nth(1).and_then(|s| s.split(" · ").next()).unwrap_or("").to_string();
        out.insert(id, (srcs, source));
    }
    out
}

/// `glint experiment report`: the pictures from the recording the database names, or
/// (`again`) rendered again on one thread (the cell rendered on every core: the same
/// bytes whatever the count); what it printed.
fn report(db: &str, out: &Path, again: bool) -> String {
    let mut c = Command::new(BIN);
    c.arg("--config").arg(glint_tests::cell_toml()).args(["experiment", "report", db, "--out"]).arg(out);
    if again {
        c.arg("--render-again").env("RAYON_NUM_THREADS", "1");
    }
    let out = c.output().expect("glint experiment report");
    assert!(out.status.success(), "glint experiment report: {}", String::from_utf8_lossy(&out.stderr));
    String::from_utf8_lossy(&out.stdout).to_string()
}

/// No camera work ahead of an attempt (issue 21, `docs/experiments.md`): in a recorded
/// run, each cell's attempts, ordered by their records' time stamps, had their captures
/// after the record of the attempt before it (none ran ahead across the next reset), and
/// every capture between two records shows the scene the later attempt's reset dropped
/// (the frame's scene seed is that attempt's). The stamps are each message's own, made in
/// causal order on one clock, so the check does not hang on the order the recorder
/// received them in. Returns how many attempts it checked.
fn each_capture_follows_the_attempt_before(rec: &Path) -> usize {
    use glint_recorder::topics::{Kind, classify};
    use glint_shared::codec::decode;
    use glint_shared::msg::{AttemptRecord, RgbdFrame};
    let files = glint_experiments::cell::replay::mcap_files(&[rec.to_path_buf()]).expect("the recording's files");
    let (mut frames, mut records) = (BTreeMap::<String, Vec<(u64, u64)>>::new(), BTreeMap::<String, Vec<_>>::new());
    // A recording cut short would lose records: the caller counts them against the rows.
    for m in glint_experiments::cell::replay::messages(files) {
        let m = m.expect("a recorded message");
        let Some(t) = classify(&m.key) else { continue };
        if t.kind == Kind::Frame {
            let fr: RgbdFrame = decode(&m.data).expect("a frame");
            frames.entry(t.cell.to_string()).or_default().push((fr.header.stamp_ns, fr.scene_seed));
        } else if t.kind == Kind::Attempt {
            let a: AttemptRecord = decode(&m.data).expect("an attempt record");
            records.entry(t.cell.to_string()).or_default().push((a.header.stamp_ns, a.seed, a.trial, a.attempt));
        }
    }
    let mut checked = 0;
    for (cell, mut recs) in records {
        recs.sort_unstable();
        let caps = frames.remove(&cell).unwrap_or_default();
        let mut after = 0;
        for (stamp, seed, trial, attempt) in recs {
            // One capture, or more where a step timed out and the attempt ran again (from
            // the same seed, so the same scene).
            let mine: Vec<_> = caps.iter().filter(|(s, _)| *s > after && *s < stamp).collect();
            assert!(!mine.is_empty(), "{cell}, trial {trial} attempt {attempt}: no capture");
            assert!(
                mine.iter().all(|(_, scene)| *scene == seed),
                "{cell}, trial {trial} attempt {attempt}: a capture of another scene before its record: {mine:?}"
            );
            after = stamp;
            checked += 1;
        }
        let late = caps.iter().filter(|(s, _)| *s > after).count();
        assert_eq!(late, 0, "{cell}: {late} captures after its last attempt's record");
    }
    assert!(frames.is_empty(), "captures of cells with no attempt: {:?}", frames.keys());
    checked
}

/// A program: the variable `var`, else the first of `names` on the path.
fn program(var: &str, names: &[&str]) -> Option<PathBuf> {
    if let Some(c) = std::env::var_os(var) {
        return Some(PathBuf::from(c));
    }
    let path = std::env::var_os("PATH")?;
    std::env::split_paths(&path).flat_map(|d| names.iter().map(move |n| d.join(n))).find(|p| p.is_file())
}

#[test]
fn the_page_shows_every_failure_pictured_alike_from_the_recording_and_from_the_seed() {
    let d = temp_dir("report-page");
    let file = d.join("pictured.toml");
    std::fs::write(&file, EXPERIMENT).expect("experiment file");
    let (db, rec) = (d.join("pictured.sqlite"), d.join("rec"));
    let db_s = db.to_str().expect("utf-8");
    wait_ok(
        glint(
            BIN,
            &[
                "experiment",
                "run",
                file.to_str().expect("utf-8"),
                "--db",
                db_s,
                "--record",
                rec.to_str().expect("utf-8"),
            ],
        ),
        "the recorded clutter experiment",
    );
    let rows = Store::open_read(&db).expect("database").0.attempts().expect("rows");
    assert_eq!(each_capture_follows_the_attempt_before(&rec), rows.len(), "every recorded attempt checked");
    let failed: Vec<String> =
        rows.iter().filter(|r| !r.success).map(|r| glint_experiments::figures::html::card_id("pictured", r)).collect();
    let held = rows.len() - failed.len();
    assert!(!failed.is_empty() && held > 0, "{} attempts, {} failed: the page needs both", rows.len(), failed.len());

    let (from_rec, from_seed) = (d.join("from-recording"), d.join("from-seed"));
    let said = report(db_s, &from_rec, false);
    assert!(said.contains(&format!("pictures from the recording in {}", rec.display())), "{said}");
    report(db_s, &from_seed, true);
    let page = |dir: &Path| std::fs::read_to_string(dir.join("pictured.html")).expect("the page");
    let (a, b) = (cards(&page(&from_rec)), cards(&page(&from_seed)));
    // Every failure has a card with its two pictures (colour, depth), from where it says.
    for id in &failed {
        let (srcs, source) = a.get(id).unwrap_or_else(|| panic!("no card for the failed attempt {id}"));
        assert_eq!(srcs.len(), 2, "{id}: {srcs:?}");
        assert!(srcs[0].starts_with("data:image/jpeg;base64,") && srcs[1].starts_with("data:image/png;base64,"));
        assert_eq!(source, "recording", "{id}");
        assert_eq!(b[id].1, "rendered again from the seed", "{id}");
    }
    assert_eq!(a.keys().collect::<Vec<_>>(), b.keys().collect::<Vec<_>>(), "the same attempts shown");
    let differ: Vec<&String> = a.keys().filter(|k| a[*k].0 != b[*k].0).collect();
    assert!(differ.is_empty(), "pictures differ between the recording and the render from the seed: {differ:?}");
    eprintln!(
        "{} attempts ({} failed), {} cards, pictures from the recording and from the seed byte-identical",
        rows.len(),
        failed.len(),
        a.len()
    );

    let python = program("GLINT_PYTHON", &["python3"]);
    let (Some(python), Some(browser)) = (python, program("GLINT_CHROMIUM", &["chromium", "chromium-browser"])) else {
        eprintln!("Chromium or Python 3 absent: the headless-browser check of report.html SKIPPED (CI runs it)");
        return;
    };
    let script = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../scripts/check_report.py");
    let shot = d.join("report.png");
    let out = Command::new(python)
        .arg(&script)
        .arg("--html")
        .arg(from_rec.join("pictured.html"))
        .arg("--markdown")
        .arg(from_rec.join("pictured.md"))
        .args(["--failed", &failed.len().to_string()])
        .arg("--chromium")
        .arg(&browser)
        .arg("--screenshot")
        .arg(&shot)
        .output()
        .expect("python");
    let text = String::from_utf8_lossy(&out.stdout);
    eprintln!("browser: {text}{}", String::from_utf8_lossy(&out.stderr));
    assert!(out.status.success(), "report.html failed in headless Chromium: {text}");
    assert!(std::fs::metadata(&shot).map(|m| m.len() > 10_000).unwrap_or(false), "a screenshot was taken");
}
