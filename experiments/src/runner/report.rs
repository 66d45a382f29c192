//! `glint experiment report`: tables (Markdown, CSV), a bar chart (PNG) and a page (HTML, with
//! a gallery of attempts) from an experiment's database, the paper's figures beside.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use anyhow::Context;

use super::cells::{Cell, agrees, cells};
use super::page::{Written, page};
use super::spec::{Experiment, PaperTable, Protocol};
use super::store::{AttemptRow, Store};
use crate::figures::bars::plot;
use crate::figures::gallery::{Pictures, gallery};

fn category(set: &str) -> &str {
    set.trim_start_matches("test-")
}

fn pm(x: (f64, f64)) -> String {
    format!("{:.2} ± {:.2}", x.0, x.1)
}

/// The Markdown report.
pub fn markdown(e: &Experiment, cells: &[Cell], shadows: &[&AttemptRow], incidents: usize) -> String {
    let mut s = String::new();
    let table = match e.paper_table {
        PaperTable::I => "Table I (isolated objects)",
        PaperTable::II => "Table II (clutter, random crops)",
        PaperTable::III => "Table III (clutter without random crops)",
        PaperTable::Lighting => "the lighting table (RGBD-M, isolated objects)",
        PaperTable::None => "no table of the paper",
    };
    let _ = writeln!(s, "# {}\n", e.name);
    let _ = writeln!(
        s,
        "Protocol {:?}, policy {}, {} trials per method, set and lighting, seed {}; beside: the paper's {table} \
         (real robot, mean ± std over 5 trials). Success is per trial, then mean ± population std over trials.\n",
        e.protocol, e.policy.name, e.trials, e.seed
    );
    let clutter = e.protocol == Protocol::Clutter;
    let _ = writeln!(
        s,
        "| method | lighting | category | success | paper | attempts | grasp chosen | mean p | {}MPPH sim | MPPH wall | planning ms | shadow grasps |",
        if clutter { "cleared | " } else { "" }
    );
    let _ = writeln!(s, "|{}", " --- |".repeat(if clutter { 13 } else { 12 }));
    for c in cells {
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} | {} | {} | {} | {:.2} | {}{:.0} | {:.0} | {:.0} | {} |",
            c.method,
            c.lighting,
            category(&c.set),
            pm(c.success),
            c.paper.map_or("-".into(), pm),
            c.attempts,
            c.proposed,
            c.predicted,
            c.cleared.map_or(String::new(), |x| format!("{} | ", pm(x))),
            c.mpph_sim,
            c.mpph_wall,
            c.planning_ms,
            c.shadow_grasps
        );
    }
    let (agree, differ): (Vec<&Cell>, Vec<&Cell>) =
        cells.iter().filter(|c| c.paper.is_some()).partition(|c| c.paper.is_some_and(|p| agrees(c.success, p)));
    let name = |c: &Cell| format!("{} {} {}", c.method, c.lighting, category(&c.set));
    let _ = writeln!(
        s,
        "\nSimulation and paper agree (within one std) on {}: {}. They differ on {}: {}.",
        agree.len(),
        if agree.is_empty() { "none".into() } else { agree.iter().map(|c| name(c)).collect::<Vec<_>>().join(", ") },
        differ.len(),
        if differ.is_empty() {
            "none".into()
        } else {
            differ
                .iter()
                .map(|c| format!("{} ({:+.2})", name(c), c.success.0 - c.paper.map_or(0.0, |p| p.0)))
                .collect::<Vec<_>>()
                .join(", ")
        }
    );
    let _ = writeln!(
        s,
        "\nMPPH sim counts the robot's simulated motion time only; MPPH wall the whole attempt \
         (reset, render, perception, planning, physics) on this machine. Planning = propose + plan. \
         Grasp chosen: attempts where the policy chose a grasp (random crops: a crop's best reached the \
         threshold); mean p: the chosen grasps' mean predicted probability (the method's own scale)."
    );
    let _ =
        writeln!(s, "\nShadow grasps (centre on no object, in an object's shadow from the lamp): {}.", shadows.len());
    for r in shadows {
        let (x, y) = r.grasp.map_or((f64::NAN, f64::NAN), |g| (g.x_m, g.y_m));
        let _ = writeln!(
            s,
            "- {} attempt {}: grasp at ({:.3}, {:.3}) m, {}",
            r.key,
            r.attempt,
            x,
            y,
            if r.success { "held" } else { "failed" }
        );
    }
    if incidents > 0 {
        let _ = writeln!(s, "\nIncidents (steps without an answer, attempts run again): {incidents}.");
    }
    s
}

/// The CSV table: one row per method, lighting and set.
pub fn csv(cells: &[Cell]) -> anyhow::Result<String> {
    let mut w = csv::Writer::from_writer(Vec::new());
    w.write_record([
        "method",
        "lighting",
        "set",
        "trials",
        "attempts",
        "successes",
        "success_mean",
        "success_std",
        "cleared_mean",
        "cleared_std",
        "paper_mean",
        "paper_std",
        "mpph_sim",
        "mpph_wall",
        "planning_ms_median",
        "shadow_grasps",
    ])?;
    let f = |x: Option<f64>| x.map_or(String::new(), |x| format!("{x:.4}"));
    for c in cells {
        w.write_record([
            c.method.clone(),
            c.lighting.clone(),
            c.set.clone(),
            c.trials.to_string(),
            c.attempts.to_string(),
            c.successes.to_string(),
            f(Some(c.success.0)),
            f(Some(c.success.1)),
            f(c.cleared.map(|x| x.0)),
            f(c.cleared.map(|x| x.1)),
            f(c.paper.map(|x| x.0)),
            f(c.paper.map(|x| x.1)),
            f(Some(c.mpph_sim)),
            f(Some(c.mpph_wall)),
            f(Some(c.planning_ms)),
            c.shadow_grasps.to_string(),
        ])?;
    }
    Ok(String::from_utf8(w.into_inner().map_err(|e| anyhow::anyhow!("csv: {e}"))?)?)
}

/// Where an experiment's database is: a path to a `.sqlite` file, or an experiment name
/// (then `results/<name>.sqlite`).
pub fn resolve_db(arg: &str) -> PathBuf {
    let p = PathBuf::from(arg);
    if p.extension().is_some_and(|x| x == "sqlite") || p.exists() {
        p
    } else {
        PathBuf::from("results").join(format!("{arg}.sqlite"))
    }
}

/// Writes `<out>/<name>.md`, `.csv`, `.png` and `.html` (the page, with the gallery of
/// attempts `pics` gives); returns what it wrote.
pub fn write(db: &Path, out: &Path, pics: &Pictures) -> anyhow::Result<Written> {
    let (store, e) = Store::open_read(db)?;
    let rows = store.attempts()?;
    let incidents = store.incidents()?.len();
    let cells = cells(&e, &rows);
    let shadows: Vec<&AttemptRow> = rows.iter().filter(|r| r.shadow_grasp).collect();
    let md = markdown(&e, &cells, &shadows, incidents);
    std::fs::create_dir_all(out).with_context(|| format!("cannot create {}", out.display()))?;
    let base = out.join(&e.name);
    std::fs::write(base.with_extension("md"), &md).context("writing the Markdown report")?;
    std::fs::write(base.with_extension("csv"), csv(&cells)?).context("writing the CSV table")?;
    let plot = plot(&cells);
    plot.save(base.with_extension("png")).context("writing the plot")?;
    let gallery = gallery(pics, &e, &rows)?;
    let w = Written { markdown: md, plot, experiment: e, rows, gallery };
    let html = page(&w.experiment.name, None, std::slice::from_ref(&w), None)?;
    std::fs::write(base.with_extension("html"), html).context("writing the HTML report")?;
    Ok(w)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::runner::attempt::StepTimes;
    use crate::runner::protocol::TrialKey;
    use crate::runner::store::RowGrasp;

    fn row(method: &str, set: &str, trial: u32, attempt: u32, success: bool) -> AttemptRow {
        let key = TrialKey { method: method.into(), set: set.into(), lighting: "standard".into(), trial };
        AttemptRow {
            // The first attempt of a trial found a grasp (predicted 0.6), the others none.
            grasp: (attempt == 0).then_some(RowGrasp { x_m: 0.0, y_m: 0.0, angle_rad: 0.0, z_m: None }),
            predicted: (attempt == 0).then_some(0.6),
            sim_time_s: 10.0,
            shadow_grasp: !success && attempt == 1,
            cell: "c".into(),
            steps: StepTimes { propose_ms: 100.0, plan_ms: 20.0, ..Default::default() },
            wall_ms: 2000.0,
            ..AttemptRow::bare(key, attempt, success)
        }
    }

    #[test]
    fn success_is_per_trial_then_mean_and_spread_and_the_paper_sits_beside() {
        let text = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/isolated.toml")).expect("file");
        let e = Experiment::parse(&text, &glint_shared::config::CellConfig::default()).expect("parses");
        // Trial 0: 2 of 2, trial 1: 1 of 2 -> 1.0 and 0.5 -> 0.75 +- 0.25.
        let rows = vec![
            row("fc-gqcnn", "test-transparent", 0, 0, true),
            row("fc-gqcnn", "test-transparent", 0, 1, true),
            row("fc-gqcnn", "test-transparent", 1, 0, true),
            row("fc-gqcnn", "test-transparent", 1, 1, false),
        ];
        let c = cells(&e, &rows);
        assert_eq!(c.len(), 1);
        let c0 = &c[0];
        assert_eq!((c0.trials, c0.attempts, c0.successes), (2, 4, 3));
        assert!((c0.success.0 - 0.75).abs() < 1e-12 && (c0.success.1 - 0.25).abs() < 1e-12, "{:?}", c0.success);
        assert_eq!(c0.paper, Some((0.40, 0.08)));
        // 3 picks in 40 simulated seconds; 3 in 8 wall seconds.
        assert!((c0.mpph_sim - 270.0).abs() < 1e-9 && (c0.mpph_wall - 1350.0).abs() < 1e-9);
        assert_eq!((c0.planning_ms, c0.shadow_grasps), (120.0, 1));
        // Two attempts chose a grasp, each predicted 0.6.
        assert_eq!(c0.proposed, 2);
        assert!((c0.predicted - 0.6).abs() < 1e-12, "{}", c0.predicted);
        assert!(!agrees(c0.success, c0.paper.expect("paper")), "0.75 +- 0.25 is 0.35 from 0.40");
        assert!(agrees((0.45, 0.05), (0.40, 0.08)));
        let md = markdown(&e, &c, &[], 0);
        assert!(
            md.contains("| fc-gqcnn | standard | transparent | 0.75 ± 0.25 | 0.40 ± 0.08 | 4 | 2 | 0.60 |"),
            "{md}"
        );
        assert!(md.contains("They differ on 1: fc-gqcnn standard transparent (+0.35)"), "{md}");
        let table = csv(&c).expect("csv");
        assert!(table.lines().nth(1).expect("row").starts_with("fc-gqcnn,standard,test-transparent,2,4,3,0.7500"));
        let img = plot(&c);
        assert!(img.width() >= 300 && img.pixels().any(|p| p.0 == [40, 140, 220]), "the transparent bar is drawn");
    }
}
