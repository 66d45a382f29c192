//! The combined report of `glint reproduce`: every experiment's tables, then the paper's
//! qualitative claims checked on the simulated figures.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use anyhow::Context;

use super::cells::{Cell, cells};
use super::page::page;
use super::report::write;
use super::spec::PaperTable;
use crate::figures::gallery::Pictures;

/// The paper's qualitative claims, each checked on the simulated figures: `(claim, holds,
/// the figures)`. `isolated` holds Table I's cells, `lighting` the lighting experiment's.
pub fn claims(isolated: &[Cell], lighting: &[Cell]) -> Vec<(String, bool, String)> {
    let get = |cells: &[Cell], m: &str, set: &str, l: &str| {
        cells.iter().find(|c| c.method == m && c.set == set && c.lighting == l).map(|c| c.success.0)
    };
    let iso = |m: &str, set: &str| get(isolated, m, set, "standard");
    let mut out = Vec::new();
    if let (Some(o), Some(t), Some(s)) =
        (iso("fc-gqcnn", "test-opaque"), iso("fc-gqcnn", "test-transparent"), iso("fc-gqcnn", "test-specular"))
    {
        out.push((
            "depth-only (FC-GQCNN) fails on transparent and specular objects while opaque stays high".to_string(),
            o >= 0.85 && t < o - 0.25 && s < o - 0.25,
            format!("opaque {o:.2}, transparent {t:.2}, specular {s:.2} (paper 0.92 / 0.40 / 0.48)"),
        ));
    }
    for m in ["rgb-st", "rgbd-m"] {
        let (Some(dt), Some(ds)) = (iso("fc-gqcnn", "test-transparent"), iso("fc-gqcnn", "test-specular")) else {
            continue;
        };
        if let (Some(t), Some(s)) = (iso(m, "test-transparent"), iso(m, "test-specular")) {
            out.push((
                format!("{m} lifts transparent and specular above depth-only"),
                t > dt && s > ds,
                format!("transparent {t:.2} vs {dt:.2} ({:+.2}), specular {s:.2} vs {ds:.2} ({:+.2})", t - dt, s - ds),
            ));
        }
    }
    let light = |l: &str| {
        let v: Vec<f64> =
            ["test-transparent", "test-specular"].iter().filter_map(|s| get(lighting, "rgbd-m", s, l)).collect();
        (v.len() == 2).then(|| v.iter().sum::<f64>() / 2.0)
    };
    if let (Some(st), Some(br), Some(ex)) = (light("standard"), light("bright"), light("extreme")) {
        let shadows: usize = lighting.iter().filter(|c| c.lighting == "extreme").map(|c| c.shadow_grasps).sum();
        out.push((
            "bright light costs little (within 0.1 of standard) and extreme light costs more".to_string(),
            (st - br).abs() <= 0.1 && st - ex > (st - br).max(0.0),
            format!(
                "RGBD-M mean of transparent and specular: standard {st:.2}, bright {br:.2}, extreme {ex:.2} \
                 (paper 0.83 / 0.80 / 0.56); shadow grasps in extreme light: {shadows}"
            ),
        ));
    }
    out
}

/// The whole report of `glint reproduce`: every experiment's tables, then the claims and
/// `more` (Markdown, e.g. the runs against the shipped ones), as `report.md` and
/// `report.html` (with every experiment's gallery of attempts).
pub fn write_all(dbs: &[PathBuf], out: &Path, pics: &Pictures, more: Option<&str>) -> anyhow::Result<String> {
    let title = "Glint: the paper's experiments in simulation";
    let mut md = format!("# {title}\n\n");
    let (mut iso, mut light) = (Vec::new(), Vec::new());
    let mut written = Vec::new();
    for db in dbs {
        let mut part = write(db, out, pics)?;
        let c = cells(&part.experiment, &part.rows);
        match part.experiment.paper_table {
            PaperTable::I => iso = c,
            PaperTable::Lighting => light = c,
            _ => {}
        }
        part.markdown = part.markdown.replacen("# ", "## ", 1);
        md.push_str(&part.markdown);
        md.push('\n');
        written.push(part);
    }
    let mut tail = String::from("## The paper's claims, checked\n\n");
    for (claim, holds, figures) in claims(&iso, &light) {
        let _ = writeln!(tail, "- {} {claim}: {figures}", if holds { "HOLDS:" } else { "DOES NOT HOLD:" });
    }
    if let Some(more) = more {
        tail.push('\n');
        tail.push_str(more);
    }
    md.push_str(&tail);
    std::fs::write(out.join("report.md"), &md).context("writing report.md")?;
    std::fs::write(out.join("report.html"), page(title, Some(&format!("# {title}\n")), &written, Some(&tail))?)
        .context("writing report.html")?;
    Ok(md)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cell(method: &str, set: &str, lighting: &str, success: f64, shadows: usize) -> Cell {
        Cell {
            method: method.into(),
            set: set.into(),
            lighting: lighting.into(),
            trials: 5,
            attempts: 75,
            successes: 0,
            success: (success, 0.05),
            cleared: None,
            mpph_sim: 0.0,
            mpph_wall: 0.0,
            planning_ms: 0.0,
            shadow_grasps: shadows,
            proposed: 75,
            predicted: 0.5,
            paper: None,
        }
    }

    #[test]
    fn the_claims_hold_on_the_papers_own_figures_and_fail_when_depth_sees_glass() {
        let paper = |m: &str, f: [f64; 3]| {
            ["test-opaque", "test-transparent", "test-specular"]
                .iter()
                .zip(f)
                .map(|(s, v)| cell(m, s, "standard", v, 0))
                .collect::<Vec<_>>()
        };
        let mut iso = paper("fc-gqcnn", [0.92, 0.40, 0.48]);
        iso.extend(paper("rgb-st", [0.89, 0.79, 0.71]));
        iso.extend(paper("rgbd-m", [0.91, 0.85, 0.81]));
        let mut light = Vec::new();
        for (l, t, s, sh) in [("standard", 0.85, 0.81, 0), ("bright", 0.81, 0.79, 0), ("extreme", 0.52, 0.60, 4)] {
            light.push(cell("rgbd-m", "test-transparent", l, t, sh));
            light.push(cell("rgbd-m", "test-specular", l, s, 0));
        }
        let c = claims(&iso, &light);
        assert_eq!(c.len(), 4);
        assert!(c.iter().all(|x| x.1), "{c:?}");
        assert!(c[3].2.contains("shadow grasps in extreme light: 4"), "{}", c[3].2);
        // Depth that reads glass: the first claim fails.
        let mut seeing = paper("fc-gqcnn", [0.92, 0.80, 0.48]);
        seeing.extend(paper("rgb-st", [0.89, 0.79, 0.71]));
        assert!(!claims(&seeing, &[])[0].1);
    }

    #[test]
    fn the_reproduction_report_is_one_page_of_every_experiment_its_gallery_and_the_claims() {
        use crate::runner::protocol::{TrialKey, isolated_seed};
        use crate::runner::store::{AttemptRow, RowGrasp, Store};
        let text = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/isolated.toml")).expect("file");
        let cfg = glint_shared::config::CellConfig::default();
        let e = crate::runner::spec::Experiment::parse(&text, &cfg).expect("parses");
        let dir = std::env::temp_dir().join(format!("glint-claims-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let db = dir.join("isolated.sqlite");
        {
            let mut store = Store::open(&db, &e).expect("store");
            // Three attempts of one trial, as the protocol plans them: two failures, one held.
            let key =
                TrialKey { method: "rgb-st".into(), set: "test-opaque".into(), lighting: "standard".into(), trial: 0 };
            for (attempt, success) in [(0, false), (1, false), (2, true)] {
                store
                    .record(&AttemptRow {
                        seed: isolated_seed(e.seed, attempt, 0),
                        grasp: Some(RowGrasp { x_m: 0.0, y_m: 0.0, angle_rad: 0.5, z_m: None }),
                        predicted: Some(0.7),
                        reason: if success { String::new() } else { "not held".into() },
                        sim_time_s: 1.0,
                        cell: "c".into(),
                        wall_ms: 1.0,
                        ..AttemptRow::bare(key.clone(), attempt, success)
                    })
                    .expect("record");
            }
        }
        let pics = Pictures { cfg: &cfg, recordings: &[], max_failures: 1 };
        let more = "## Against the shipped models' runs\n\nnone here\n";
        let md = write_all(&[db], &dir, &pics, Some(more)).expect("report");
        assert!(md.starts_with("# Glint: the paper's experiments in simulation\n\n## isolated\n"), "{md}");
        // The section handed in ends the report, after the claims.
        assert!(md.ends_with(more) && md.find("## The paper's claims") < md.find(more), "{md}");
        let html = std::fs::read_to_string(dir.join("report.html")).expect("page");
        assert!(
            html.contains("<h1>Glint: the paper&#39;s experiments in simulation</h1>\n<h2>isolated</h2>"),
            "{html}"
        );
        assert!(html.contains("<h2>The paper&#39;s claims, checked</h2>"));
        assert!(html.contains("<h2>Against the shipped models&#39; runs</h2>"), "{html}");
        // One failure (the gallery's limit) and the success, both rendered again; the
        // failure left out is said.
        assert_eq!(html.matches("<figure class=\"card failed\"").count(), 1);
        assert_eq!(html.matches("<figure class=\"card held\"").count(), 1);
        assert_eq!(html.matches("rendered again from the seed").count(), 2);
        assert!(html.contains("isolated: 1 more failed attempts are not shown (--gallery-max)."));
        assert!(dir.join("isolated.html").is_file() && dir.join("report.md").is_file());
        let _ = std::fs::remove_dir_all(&dir);
    }
}
