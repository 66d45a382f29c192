//! `glint experiment`: run an experiment file, report on its database, the isolated eval;
//! and `glint run`, the newcomer's main job.

use std::path::PathBuf;

use clap::{Args, Subcommand};

use glint_shared::config::CellConfig;

use crate::cell;

#[derive(Debug, Subcommand)]
pub enum ExperimentCmd {
    /// Run (or resume) an experiment: its trials are handed to the live cells.
    Run(ExperimentRunArgs),
    /// Tables (Markdown, CSV) and a plot from an experiment's database, the paper beside.
    Report(ReportArgs),
    /// Success rates through a cell started in this process.
    #[command(subcommand)]
    Eval(Eval),
    /// Two runs side by side, cell by cell: whether their success rates differ beyond
    /// chance (Fisher's exact test per cell, Holm-corrected over the cells). Exits 1 when
    /// any cell differs.
    Compare(CompareArgs),
}

#[derive(Debug, Args)]
pub struct CompareArgs {
    /// A run: an experiment name, a database path, or the CSV table its report wrote.
    pub a: String,
    /// The other run, the same way.
    pub b: String,
    /// The family-wise error rate: the chance of calling any cell different when none is.
    #[arg(long, default_value_t = crate::runner::compare::ALPHA)]
    pub alpha: f64,
}

#[derive(Debug, Args)]
pub struct ExperimentRunArgs {
    pub file: PathBuf,
    /// The database (default: results/<name>.sqlite); an existing one is resumed.
    #[arg(long)]
    pub db: Option<PathBuf>,
    /// Simulated cells to start in this process, on one router.
    #[arg(long, default_value_t = 1)]
    pub cells: usize,
    /// Start no cell: use the cells already on the configured router.
    #[arg(long)]
    pub attach: bool,
    /// Use the configured router endpoint instead of a free loopback port (always so
    /// with --attach).
    #[arg(long)]
    pub fixed_port: bool,
    /// Also record every message of the run into this folder (MCAP).
    #[arg(long)]
    pub record: Option<PathBuf>,
}

#[derive(Debug, Args)]
pub struct ReportArgs {
    /// An experiment name (its database `results/<name>.sqlite`) or a database path.
    pub experiment: String,
    #[arg(long, default_value = "results")]
    pub out: PathBuf,
    /// The run's recording (its files in order, or a folder of them): the gallery's
    /// pictures come from it; an attempt it lacks is rendered again from its seed.
    /// Default: the folders the database's runs were recorded into (`--record`), where
    /// they still are.
    #[arg(long, num_args = 1.., conflicts_with = "render_again")]
    pub recording: Vec<PathBuf>,
    /// Render every picture again from its attempt's seed, whatever was recorded.
    #[arg(long)]
    pub render_again: bool,
    /// Failed attempts shown in the page's gallery at most.
    #[arg(long, default_value_t = crate::figures::gallery::GALLERY_MAX)]
    pub gallery_max: usize,
}

#[derive(Debug, Subcommand)]
pub enum Eval {
    /// Each test object alone, several attempts, per category (opaque, transparent, specular).
    Isolated {
        #[arg(long, default_value = "fc-gqcnn", value_parser = crate::names::grasp_sources())]
        method: String,
        #[arg(long, default_value = "argmax", value_parser = crate::names::policies())]
        policy: String,
        #[arg(long, default_value_t = 5)]
        per_object: usize,
        #[arg(long, default_value_t = 5000)]
        seed: u64,
        #[arg(long, default_value = "standard")]
        scenario: String,
        /// The object sets, one category each (repeatable).
        #[arg(long = "set", default_values_t = ["test-opaque".to_string(), "test-transparent".into(), "test-specular".into()], value_parser = crate::names::sets())]
        sets: Vec<String>,
        /// Use the configured router endpoint instead of a free loopback port.
        #[arg(long)]
        fixed_port: bool,
        /// Per attempt, print the object's depth (share with depth, within 1 cm) and the
        /// depth at the grasp centre, then success rates grouped by them.
        #[arg(long)]
        explain: bool,
    },
}

#[derive(Debug, Args)]
pub struct RunArgs {
    /// How grasps are chosen: a perception method on a captured frame, or the truth.
    #[arg(long, default_value = "fc-gqcnn", value_parser = crate::names::grasp_sources())]
    pub method: String,
    #[arg(long, default_value_t = 15)]
    pub attempts: usize,
    #[arg(long, default_value = "test-opaque", value_parser = crate::names::sets())]
    pub set: String,
    /// Objects per scene.
    #[arg(long, default_value_t = 1)]
    pub objects: u32,
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Use the configured router endpoint instead of a free loopback port.
    #[arg(long)]
    pub fixed_port: bool,
    /// Also record every message into this folder (MCAP).
    #[arg(long)]
    pub record: Option<PathBuf>,
}

/// A free loopback port for a cell this command starts, unless one was asked for.
fn own_port(cfg: &mut CellConfig, fixed: bool, router_given: bool) -> anyhow::Result<()> {
    if !fixed && !router_given {
        cfg.zenoh.router = format!("tcp/127.0.0.1:{}", cell::free_loopback_port()?);
    }
    Ok(())
}

pub async fn run(cfg: &mut CellConfig, cmd: ExperimentCmd, router_given: bool) -> anyhow::Result<bool> {
    Ok(match cmd {
        ExperimentCmd::Run(ExperimentRunArgs { file, db, cells, attach, fixed_port, record }) => {
            own_port(cfg, attach || fixed_port, router_given)?;
            let how = if attach { crate::runner::Cells::Attach } else { crate::runner::Cells::Local(cells) };
            crate::runner::run_file(cfg, &file, db.as_deref(), how, record.as_deref()).await?;
            true
        }
        ExperimentCmd::Report(ReportArgs { experiment, out, recording, render_again, gallery_max }) => {
            let db = crate::runner::report::resolve_db(&experiment);
            let recording = match (render_again, recording.is_empty()) {
                (true, _) => Vec::new(),
                (false, false) => recording,
                (false, true) => crate::runner::page::recorded_into(&db)?,
            };
            let recordings = crate::cell::replay::mcap_files(&recording)?;
            let pics = crate::figures::gallery::Pictures { cfg, recordings: &recordings, max_failures: gallery_max };
            let w = crate::runner::report::write(&db, &out, &pics)?;
            print!("{}", w.markdown);
            let from = w.gallery.shots.values().filter(|s| s.source == crate::figures::shot::Source::Recording).count();
            println!(
                "(written to {}; the page shows {} attempts, {from} pictured from the recording, {} rendered again)",
                out.display(),
                w.gallery.shown.len(),
                w.gallery.shots.len() - from
            );
            true
        }
        ExperimentCmd::Compare(CompareArgs { a, b, alpha }) => crate::runner::compare::run(&a, &b, alpha)?,
        ExperimentCmd::Eval(Eval::Isolated {
            method,
            policy,
            per_object,
            seed,
            scenario,
            sets,
            fixed_port,
            explain,
        }) => {
            own_port(cfg, fixed_port, router_given)?;
            let o = crate::runner::eval::EvalOptions { method, policy, per_object, seed, scenario, sets, explain };
            crate::runner::eval::isolated(cfg, &o).await?
        }
    })
}

/// `glint run`.
pub async fn main_job(cfg: &mut CellConfig, a: RunArgs, router_given: bool) -> anyhow::Result<bool> {
    let RunArgs { method, attempts, set, objects, seed, fixed_port, record } = a;
    own_port(cfg, fixed_port, router_given)?;
    crate::runner::run::run(cfg, &crate::runner::run::RunOptions { method, attempts, set, objects, seed, record }).await
}
