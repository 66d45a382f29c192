//! Two runs of an experiment side by side, cell by cell: whether their success rates
//! differ by more than chance. Each cell's attempts are taken as Bernoulli trials, its
//! successes out of its attempts against the other run's by Fisher's exact test
//! (two-sided), and the cells' p-values corrected together by Holm's step-down method, so
//! that the chance of calling any cell different when none is stays at most `alpha`.
//!
//! What this is for: a reproduction's table against the one it reproduces. A band of one
//! trial std around the other run's mean (what `agrees` asks of the paper's figures, whose
//! counts are not published) leaves about one cell in seven outside by chance alone when
//! the two runs are draws of the same rates (14% in a simulation of 5 trials of 15
//! attempts at rates 0.1 to 0.9), so a table of 15 cells has two outside on average and
//! no count of them tells a real difference from chance; the test asks the question with
//! its error rate stated. Attempts of one clutter trial depend on each other (the objects left), so
//! there the test is approximate.

use std::fmt::Write as _;
use std::path::Path;

use anyhow::{Context, bail};

use super::cells::cells;
use super::store::Store;

/// The family-wise error rate of [`compare`] unless asked otherwise.
pub const ALPHA: f64 = 0.05;

/// One cell's counts: method, lighting, set, successes, attempts.
#[derive(Debug, Clone, PartialEq)]
pub struct Counts {
    pub method: String,
    pub lighting: String,
    pub set: String,
    pub successes: u64,
    pub attempts: u64,
}

impl Counts {
    fn key(&self) -> (&str, &str, &str) {
        (&self.method, &self.lighting, &self.set)
    }

    fn rate(&self) -> f64 {
        self.successes as f64 / self.attempts.max(1) as f64
    }
}

/// The cells of a run: from its database (`.sqlite`, or an experiment name as `glint
/// experiment report` takes it) or from the CSV table its report wrote (`.csv`; lines
/// starting with `#` are comments, as in the shipped runs' tables).
pub fn counts_of(arg: &str) -> anyhow::Result<Vec<Counts>> {
    if arg.ends_with(".csv") {
        let text = std::fs::read_to_string(arg).with_context(|| format!("cannot read {arg}"))?;
        return counts_from_csv(&text).with_context(|| format!("the table {arg}"));
    }
    let db = super::report::resolve_db(arg);
    let (store, e) = Store::open_read(&db)?;
    let rows = store.attempts()?;
    Ok(cells(&e, &rows)
        .into_iter()
        .map(|c| Counts {
            method: c.method,
            lighting: c.lighting,
            set: c.set,
            successes: c.successes as u64,
            attempts: c.attempts as u64,
        })
        .collect())
}

/// The cells of a report's CSV table (its `method`, `lighting`, `set`, `successes` and
/// `attempts` columns).
pub fn counts_from_csv(text: &str) -> anyhow::Result<Vec<Counts>> {
    let mut r = csv::ReaderBuilder::new().comment(Some(b'#')).from_reader(text.as_bytes());
    let head = r.headers()?.clone();
    let col = |name: &str| head.iter().position(|h| h == name).with_context(|| format!("no column {name:?}"));
    let (m, l, s, ok, n) = (col("method")?, col("lighting")?, col("set")?, col("successes")?, col("attempts")?);
    let mut out = Vec::new();
    for (i, rec) in r.records().enumerate() {
        let rec = rec?;
        let field = |k: usize| rec.get(k).unwrap_or("");
        let int = |k: usize| -> anyhow::Result<u64> {
            field(k).parse().with_context(|| format!("row {}: {:?} is not a count", i + 1, field(k)))
        };
        let c = Counts {
            method: field(m).to_string(),
            lighting: field(l).to_string(),
            set: field(s).to_string(),
            successes: int(ok)?,
            attempts: int(n)?,
        };
        if c.successes > c.attempts {
            bail!("row {}: {} successes of {} attempts", i + 1, c.successes, c.attempts);
        }
        out.push(c);
    }
    Ok(out)
}

/// ln k! for k = 0..=n.
fn ln_factorials(n: u64) -> Vec<f64> {
    let mut v = Vec::with_capacity(n as usize + 1);
    let mut acc = 0.0f64;
    v.push(0.0);
    for k in 1..=n {
        acc += (k as f64).ln();
        v.push(acc);
    }
    v
}

/// Fisher's exact test, two-sided, of a successes out of n1 against b out of n2: the
/// probability, with both runs' attempts and the total successes fixed, of a table no
/// more likely than the one seen (tables within a relative 1e-7 of its probability
/// count as equally likely, as R's `fisher.test` takes them).
pub fn fisher_two_sided(a: u64, n1: u64, b: u64, n2: u64) -> f64 {
    let k = a + b;
    let n = n1 + n2;
    if n == 0 {
        return 1.0;
    }
    let lf = ln_factorials(n);
    let ln_c = |n: u64, r: u64| lf[n as usize] - lf[r as usize] - lf[(n - r) as usize];
    let ln_p = |x: u64| ln_c(n1, x) + ln_c(n2, k - x) - ln_c(n, k);
    let seen = ln_p(a);
    let (lo, hi) = (k.saturating_sub(n2), k.min(n1));
    let p: f64 = (lo..=hi).map(ln_p).filter(|&l| l <= seen + 1e-7f64.ln_1p()).map(f64::exp).sum();
    p.min(1.0)
}

/// Holm's step-down adjustment: each p-value's adjusted value (the running maximum of
/// (m - i) p over the sorted values, at most 1), in the order given.
pub fn holm(ps: &[f64]) -> Vec<f64> {
    let m = ps.len();
    let mut order: Vec<usize> = (0..m).collect();
    order.sort_by(|&i, &j| ps[i].total_cmp(&ps[j]));
    let mut out = vec![0.0; m];
    let mut running = 0.0f64;
    for (rank, &i) in order.iter().enumerate() {
        running = running.max(((m - rank) as f64 * ps[i]).min(1.0));
        out[i] = running;
    }
    out
}

/// One cell of both runs.
#[derive(Debug, Clone)]
pub struct Row {
    pub a: Counts,
    pub b: Counts,
    pub p: f64,
    /// Holm-adjusted over the cells both runs have.
    pub p_holm: f64,
}

impl Row {
    /// Whether the runs differ in this cell beyond chance at family-wise level `alpha`.
    pub fn differs(&self, alpha: f64) -> bool {
        self.p_holm < alpha
    }
}

/// The cells both runs have, in the first run's order, each tested; and the cells only
/// one of them has (method / lighting / set).
pub fn compare(a: &[Counts], b: &[Counts]) -> (Vec<Row>, Vec<String>) {
    let name = |c: &Counts| format!("{} / {} / {}", c.method, c.lighting, c.set);
    let mut rows: Vec<Row> = a
        .iter()
        .filter_map(|x| {
            let y = b.iter().find(|y| y.key() == x.key())?;
            let p = fisher_two_sided(x.successes, x.attempts, y.successes, y.attempts);
            Some(Row { a: x.clone(), b: y.clone(), p, p_holm: p })
        })
        .collect();
    let adjusted = holm(&rows.iter().map(|r| r.p).collect::<Vec<_>>());
    for (r, q) in rows.iter_mut().zip(adjusted) {
        r.p_holm = q;
    }
    let only = |from: &[Counts], other: &[Counts], side: &str| -> Vec<String> {
        from.iter()
            .filter(|x| !other.iter().any(|y| y.key() == x.key()))
            .map(|x| format!("{} (only in {side})", name(x)))
            .collect()
    };
    let mut missing = only(a, b, "the first");
    missing.extend(only(b, a, "the second"));
    (rows, missing)
}

/// A p-value to three decimals, or two significant digits below 0.001.
fn p_value(p: f64) -> String {
    if p >= 0.001 { format!("{p:.3}") } else { format!("{p:.1e}") }
}

/// The comparison as Markdown: a table of the cells and a line saying how many differ.
pub fn markdown(rows: &[Row], missing: &[String], alpha: f64, names: (&str, &str)) -> String {
    let mut s = format!(
        "| method | lighting | set | {} | {} | difference | p (Fisher) | p (Holm) | |\n| --- | --- | --- | --- | --- | --- | --- | --- | --- |\n",
        names.0, names.1
    );
    for r in rows {
        let c = |x: &Counts| format!("{}/{} ({:.2})", x.successes, x.attempts, x.rate());
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} | {} | {:+.2} | {} | {} | {} |",
            r.a.method,
            r.a.lighting,
            r.a.set,
            c(&r.a),
            c(&r.b),
            r.a.rate() - r.b.rate(),
            p_value(r.p),
            p_value(r.p_holm),
            if r.differs(alpha) { "differs" } else { "" }
        );
    }
    let differ = rows.iter().filter(|r| r.differs(alpha)).count();
    let _ = writeln!(
        s,
        "\n{differ} of {} cells differ beyond chance (Fisher's exact test, Holm-corrected, family-wise alpha {alpha}).",
        rows.len()
    );
    for m in missing {
        let _ = writeln!(s, "- {m}");
    }
    s
}

/// The section of `glint reproduce`'s report that sets each experiment's run (`runs`:
/// name and database) against the shipped models' run of the same file, where `shipped`
/// holds its table (`<name>.csv`, the report's CSV of that run): per experiment the
/// comparison, and a line each saying how many cells differ (None when no table is there).
pub fn against_shipped(
    shipped: &Path,
    runs: &[(&str, std::path::PathBuf)],
    alpha: f64,
) -> anyhow::Result<Option<(String, Vec<String>)>> {
    let (mut s, mut lines) = (String::new(), Vec::new());
    for (name, db) in runs {
        let table = shipped.join(format!("{name}.csv"));
        if !table.exists() {
            continue;
        }
        let theirs = counts_of(&table.to_string_lossy())?;
        let ours = counts_of(&db.to_string_lossy())?;
        let (rows, missing) = compare(&ours, &theirs);
        let differ = rows.iter().filter(|r| r.differs(alpha)).count();
        lines.push(format!(
            "{name} against the shipped models' run: {differ} of {} cells differ beyond chance",
            rows.len()
        ));
        let _ = write!(s, "### {name}\n\n{}\n", markdown(&rows, &missing, alpha, ("this run", "shipped")));
    }
    Ok((!s.is_empty()).then(|| {
        let section = format!(
            "## Against the shipped models' runs\n\nEach experiment's cells against the same file run with the \
             shipped models (`{}`): successes of attempts, Fisher's exact test per cell, Holm-corrected over the \
             experiment's cells.\n\n{s}",
            shipped.display()
        );
        (section, lines)
    }))
}

/// `glint experiment compare A B`: prints the comparison; true when no cell differs.
pub fn run(a: &str, b: &str, alpha: f64) -> anyhow::Result<bool> {
    if !(alpha > 0.0 && alpha < 1.0) {
        bail!("--alpha {alpha}: a family-wise error rate lies strictly between 0 and 1");
    }
    let (x, y) = (counts_of(a)?, counts_of(b)?);
    let (rows, missing) = compare(&x, &y);
    if rows.is_empty() {
        bail!("{a} and {b} have no cell (method, lighting, set) in common");
    }
    println!("first: {a}\nsecond: {b}\n");
    print!("{}", markdown(&rows, &missing, alpha, ("first", "second")));
    Ok(!rows.iter().any(|r| r.differs(alpha)))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cell(method: &str, set: &str, successes: u64, attempts: u64) -> Counts {
        Counts { method: method.into(), lighting: "standard".into(), set: set.into(), successes, attempts }
    }

    /// Fisher's test against values computed exactly (rational arithmetic over the
    /// hypergeometric tables): Fisher's own tea-tasting table, 75 of 75 against 68 of 75,
    /// 49 of 75 against 68 of 75, equal counts, and the degenerate tables.
    #[test]
    fn fishers_test_gives_the_exact_two_sided_p_values() {
        let close = |a: f64, b: f64| (a - b).abs() <= 1e-9 * b.max(1e-300);
        // [[3, 1], [1, 3]]: 34 / 70.
        assert!(close(fisher_two_sided(3, 4, 1, 4), 34.0 / 70.0), "{}", fisher_two_sided(3, 4, 1, 4));
        assert!(
            close(fisher_two_sided(75, 75, 68, 75), 0.013_497_206_334_512_514),
            "{}",
            fisher_two_sided(75, 75, 68, 75)
        );
        assert!(
            close(fisher_two_sided(49, 75, 68, 75), 0.000_294_188_633_835_537_8),
            "{}",
            fisher_two_sided(49, 75, 68, 75)
        );
        assert!(close(fisher_two_sided(75, 75, 72, 75), 73.0 / 298.0));
        // Equal counts: every table is as likely or less, so all of them count.
        for (a, n1, b, n2) in [(40, 75, 40, 75), (0, 0, 3, 5), (5, 5, 5, 5)] {
            assert!(close(fisher_two_sided(a, n1, b, n2), 1.0), "{a}/{n1} against {b}/{n2}");
        }
        // Symmetric in the runs and in success / failure.
        assert!(close(fisher_two_sided(68, 75, 75, 75), fisher_two_sided(75, 75, 68, 75)));
        assert!(close(fisher_two_sided(7, 75, 0, 75), fisher_two_sided(75, 75, 68, 75)));
    }

    /// Holm's method: the sorted p-values times m, m - 1, ..., made monotone, at most 1,
    /// handed back in the order given.
    #[test]
    fn holms_adjustment_steps_down_and_stays_monotone() {
        let q = holm(&[0.04, 0.001, 0.03, 0.5]);
        let want = [0.09, 0.004, 0.09, 0.5];
        assert!(q.iter().zip(want).all(|(a, b)| (a - b).abs() < 1e-12), "{q:?}");
        assert_eq!(holm(&[0.6, 0.9]), vec![1.0, 1.0]);
        assert!(holm(&[]).is_empty());
    }

    /// Cells are joined on method, lighting and set; a cell far apart differs, one a few
    /// attempts apart does not, and cells only one run has are named.
    #[test]
    fn runs_are_compared_cell_by_cell_and_the_differences_beyond_chance_named() {
        let a =
            vec![cell("rgb-st", "test-opaque", 75, 75), cell("adaptive", "test-opaque", 49, 75), cell("x", "s", 1, 2)];
        let b = vec![cell("adaptive", "test-opaque", 68, 75), cell("rgb-st", "test-opaque", 72, 75)];
        let (rows, missing) = compare(&a, &b);
        assert_eq!(rows.len(), 2);
        assert_eq!((rows[0].a.method.as_str(), rows[0].b.successes), ("rgb-st", 72));
        // p 0.000294 x 2, and 73 / 298 = 0.245 (75 of 75 against 72 of 75).
        assert!(!rows[0].differs(ALPHA) && rows[1].differs(ALPHA), "{rows:?}");
        assert!((rows[1].p_holm - 2.0 * rows[1].p).abs() < 1e-15);
        assert_eq!(missing, vec!["x / standard / s (only in the first)".to_string()]);
        // One cell alone, p 0.0135: beyond chance at the default family-wise 0.05, not at 0.01.
        let (one, _) = compare(&a[..1], &[cell("rgb-st", "test-opaque", 68, 75)]);
        assert!(one[0].differs(ALPHA) && !one[0].differs(0.01), "{one:?}");
        let md = markdown(&rows, &missing, ALPHA, ("a", "b"));
        assert!(md.contains("| adaptive | standard | test-opaque | 49/75 (0.65) | 68/75 (0.91) | -0.25 |"), "{md}");
        assert!(md.contains("1 of 2 cells differ beyond chance"), "{md}");
    }

    /// A report's CSV reads back as its counts (comment lines skipped); a count that is
    /// not one, or more successes than attempts, is named.
    #[test]
    fn a_reports_table_reads_back_and_bad_rows_are_named() {
        let table = "# shipped run\nmethod,lighting,set,trials,attempts,successes,success_mean\nrgb-st,standard,test-opaque,5,75,75,1.0\n";
        assert_eq!(counts_from_csv(table).expect("reads"), vec![cell("rgb-st", "test-opaque", 75, 75)]);
        let bad = counts_from_csv("method,lighting,set,attempts,successes\na,b,c,75,x\n").expect_err("not a count");
        assert!(format!("{bad:#}").contains("\"x\" is not a count"), "{bad:#}");
        let more = counts_from_csv("method,lighting,set,attempts,successes\na,b,c,5,6\n").expect_err("too many");
        assert!(format!("{more:#}").contains("6 successes of 5 attempts"), "{more:#}");
        assert!(format!("{:#}", counts_from_csv("method,set\n").expect_err("columns")).contains("no column"));
    }

    /// `glint reproduce`'s section: a run's database against the table the report's own
    /// CSV writer made of another run (the shipped one), through the files; an experiment
    /// without a shipped table is left out, and none at all gives no section.
    #[test]
    fn a_runs_database_is_set_against_the_shipped_runs_table() {
        use crate::runner::protocol::TrialKey;
        use crate::runner::store::AttemptRow;
        let text = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/isolated.toml")).expect("file");
        let e =
            super::super::spec::Experiment::parse(&text, &glint_shared::config::CellConfig::default()).expect("parses");
        let dir = std::env::temp_dir().join(format!("glint-compare-{}", std::process::id()));
        std::fs::create_dir_all(dir.join("shipped")).expect("dir");
        let rows = |held: u32| -> Vec<AttemptRow> {
            (0..5u32)
                .flat_map(|trial| {
                    (0..15u32).map(move |i| {
                        let key = TrialKey {
                            method: "rgb-st".into(),
                            set: "test-opaque".into(),
                            lighting: "standard".into(),
                            trial,
                        };
                        AttemptRow::bare(key, i, trial * 15 + i < held)
                    })
                })
                .collect()
        };
        let db = dir.join("isolated.sqlite");
        let _ = std::fs::remove_file(&db);
        let mut store = Store::open(&db, &e).expect("store");
        for r in rows(49) {
            store.record(&r).expect("record");
        }
        drop(store);
        let shipped = super::super::report::csv(&cells(&e, &rows(68))).expect("csv");
        std::fs::write(dir.join("shipped/isolated.csv"), format!("# the shipped run\n{shipped}")).expect("write");
        let runs = [("isolated", db.clone()), ("clutter", dir.join("clutter.sqlite"))];
        let (md, lines) = against_shipped(&dir.join("shipped"), &runs, ALPHA).expect("compares").expect("a section");
        assert_eq!(
            lines,
            vec!["isolated against the shipped models' run: 1 of 1 cells differ beyond chance".to_string()]
        );
        assert!(md.contains("### isolated") && !md.contains("### clutter"), "{md}");
        assert!(md.contains("| rgb-st | standard | test-opaque | 49/75 (0.65) | 68/75 (0.91) |"), "{md}");
        assert!(md.contains("1 of 1 cells differ beyond chance"), "{md}");
        assert!(against_shipped(&dir.join("none"), &runs, ALPHA).expect("no tables").is_none());
        std::fs::remove_dir_all(&dir).expect("clean");
    }
}
