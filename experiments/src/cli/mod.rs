//! The `glint` command line, by verbs: each group is a module owning its arguments
//! (`cell`, `data` and `train`, `experiment` and `run`, `check`, `figures`; recording and
//! replay own theirs in `crate::cell::record` and `crate::cell::replay`). The names from before the
//! groups (`glint up`, `glint capture-pairs`, ...) stay as hidden aliases for one release.

pub mod cell;
pub mod check;
pub mod data;
pub mod experiment;
pub mod figures;

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Args, Parser, Subcommand};

use glint_shared::config::CellConfig;

pub use crate::cell::replay::ReplayArgs;
use cell::{CellCmd, GraspArgs, NodeArgs, UpArgs};
use check::Check;
use data::{DataCmd, PairsArgs, TeacherDataArgs, Train};
use experiment::{Eval, ExperimentCmd, ReportArgs, RunArgs};
use figures::{CaptureArgs, CatalogueArgs, FigureCmd, HeatmapsArgs};

#[derive(Debug, Parser)]
#[command(
    name = "glint",
    version,
    about = "Glint: a simulated Sawyer cell that learns to grasp transparent and specular objects"
)]
pub struct Cli {
    #[command(flatten)]
    pub common: Common,
    #[command(subcommand)]
    pub command: Command,
}

/// Options every command shares.
#[derive(Debug, Args)]
pub struct Common {
    /// Cell config file (default: ./cell.toml if present, else the built-in defaults).
    #[arg(long, global = true)]
    pub config: Option<PathBuf>,
    /// Override the router endpoint, e.g. tcp/127.0.0.1:7448.
    #[arg(long, global = true)]
    pub router: Option<String>,
    /// Override the cell id.
    #[arg(long, global = true)]
    pub cell: Option<String>,
    /// Another router for this cell's router to connect to (repeatable): cells on other
    /// machines joining one experiment.
    #[arg(long, global = true)]
    pub peer: Vec<String>,
}

#[derive(Debug, Subcommand)]
pub enum Command {
    /// Start a cell in this process and run grasp trials over Zenoh (the main job).
    Run(RunArgs),
    /// The cell: run it (`up`), only its router, or one node; list its nodes; one grasp.
    #[command(subcommand)]
    Cell(CellCmd),
    /// Training data: the depth teacher's, and the paired images for the students.
    #[command(subcommand)]
    Data(DataCmd),
    /// Train a network.
    #[command(subcommand)]
    Train(Train),
    /// Experiment files (`experiments/*.toml`) over Zenoh into their databases, their
    /// reports, and the isolated eval.
    #[command(subcommand)]
    Experiment(ExperimentCmd),
    /// The whole paper from nothing: teacher data, teacher, pairs, students, every
    /// experiment file, and the report, into one folder.
    Reproduce {
        #[arg(long, default_value = "reproduction")]
        out: PathBuf,
        /// Keep the steps whose output is already in the folder.
        #[arg(long)]
        reuse: bool,
        /// Where the teacher and the students train: cpu (Glint's own steps, the same bits
        /// whatever the thread count) or wgpu (burn's steps on a GPU; a build with `--features wgpu`).
        #[arg(long, default_value = "cpu")]
        device: glint_perception::device::TrainDevice,
        /// Seed of the teacher's and both students' training (the shipped models': 7); the
        /// data keep theirs. Another seed shows how far the figures move with training alone.
        #[arg(long, default_value_t = crate::reproduce::TRAIN_SEED)]
        train_seed: u64,
    },
    /// Print figures and check them against what the issues require.
    #[command(subcommand)]
    Check(Check),
    /// Record every message of the cell (or of every cell) to MCAP until Ctrl-C: raw
    /// CBOR channels for replay plus Foxglove channels (images, scene, grasp, joints,
    /// logs). Flushed at every attempt; a clean stop adds the nodes' own counts.
    Record(crate::cell::record::RecordArgs),
    /// Watch the cell (or every cell) live in Foxglove until Ctrl-C: a Foxglove WebSocket
    /// server (loopback, port 8765 by default) with the channels a recording has (images,
    /// calibration, scene, transforms, grasp, joints, logs, score map, attempts); a client
    /// that connects late gets the latest of each at once.
    View(crate::cell::view::ViewArgs),
    /// Republish a recording onto the cell's keys, or re-run perception and planning on
    /// its frames and compare (--check).
    Replay(ReplayArgs),
    /// Figures: one RGB-D frame as files, the catalogue sheet, the paper's Figure 4.
    #[command(subcommand)]
    Figure(FigureCmd),
    /// The speed of a frame's stages and of the proposals, medians, beside another build's.
    Bench(crate::bench::BenchArgs),
    // The names from before the verb groups, hidden, for one release.
    #[command(hide = true)]
    Up(UpArgs),
    #[command(hide = true)]
    Router,
    #[command(hide = true)]
    Node(NodeArgs),
    #[command(hide = true)]
    Status,
    #[command(hide = true)]
    Grasp(GraspArgs),
    #[command(hide = true)]
    TeacherData(TeacherDataArgs),
    #[command(hide = true)]
    CapturePairs(PairsArgs),
    #[command(hide = true)]
    Capture(CaptureArgs),
    #[command(hide = true)]
    Catalogue(CatalogueArgs),
    #[command(hide = true)]
    Heatmaps(HeatmapsArgs),
    #[command(hide = true)]
    Report(ReportArgs),
    #[command(hide = true, subcommand)]
    Eval(Eval),
}

impl Command {
    /// The command under its verb group (an old name becomes its new one).
    pub fn grouped(self) -> Self {
        match self {
            Self::Up(a) => Self::Cell(CellCmd::Up(a)),
            Self::Router => Self::Cell(CellCmd::Router),
            Self::Node(a) => Self::Cell(CellCmd::Node(a)),
            Self::Status => Self::Cell(CellCmd::Status),
            Self::Grasp(a) => Self::Cell(CellCmd::Grasp(a)),
            Self::TeacherData(a) => Self::Data(DataCmd::Teacher(a)),
            Self::CapturePairs(a) => Self::Data(DataCmd::Pairs(a)),
            Self::Capture(a) => Self::Figure(FigureCmd::Capture(a)),
            Self::Catalogue(a) => Self::Figure(FigureCmd::Catalogue(a)),
            Self::Heatmaps(a) => Self::Figure(FigureCmd::Heatmaps(a)),
            Self::Report(a) => Self::Experiment(ExperimentCmd::Report(a)),
            Self::Eval(e) => Self::Experiment(ExperimentCmd::Eval(e)),
            other => other,
        }
    }
}

/// Loads the config named on the command line (or ./cell.toml, or the defaults) and
/// applies the overrides.
pub fn load_config(c: &Common) -> anyhow::Result<CellConfig> {
    let file = c.config.clone().or_else(|| Some(PathBuf::from("cell.toml")).filter(|p| p.exists()));
    let mut cfg = match &file {
        Some(p) => {
            let mut cfg = CellConfig::load(p)?;
            cfg.anchor(p.parent().filter(|d| !d.as_os_str().is_empty()).unwrap_or(std::path::Path::new(".")));
            cfg
        }
        None => CellConfig::default(),
    };
    if let Some(r) = &c.router {
        cfg.zenoh.router = r.clone();
    }
    if let Some(id) = &c.cell {
        cfg.cell.id = id.clone();
    }
    cfg.zenoh.peers.extend(c.peer.iter().cloned());
    cfg.validate()?;
    cfg.resolve_access()?;
    Ok(cfg)
}

/// Ctrl-C or SIGTERM (how a supervisor stops a recorder cleanly).
pub(crate) async fn wait_for_stop() {
    #[cfg(unix)]
    {
        use tokio::signal::unix::{SignalKind, signal};
        if let Ok(mut term) = signal(SignalKind::terminate()) {
            tokio::select! {
                _ = wait_for_ctrl_c() => {}
                _ = term.recv() => {}
            }
            return;
        }
    }
    wait_for_ctrl_c().await;
}

async fn wait_for_ctrl_c() {
    if let Err(e) = tokio::signal::ctrl_c().await {
        tracing::warn!(error = %e, "no Ctrl-C handler; running until killed");
        std::future::pending::<()>().await;
    }
}

/// Runs the command line; the exit code is non-zero on error or a failed check.
pub async fn run(cli: Cli) -> anyhow::Result<ExitCode> {
    let mut cfg = load_config(&cli.common)?;
    let router_given = cli.common.router.is_some();
    let ok = match cli.command.grouped() {
        Command::Run(a) => experiment::main_job(&mut cfg, a, router_given).await?,
        Command::Cell(c) => cell::run(&cfg, c).await?,
        Command::Data(d) => data::run(&cfg, d).await?,
        Command::Train(t) => data::train(t)?,
        Command::Experiment(e) => experiment::run(&mut cfg, e, router_given).await?,
        Command::Reproduce { out, reuse, device, train_seed } => {
            let how = crate::reproduce::Training { device, seed: train_seed };
            crate::reproduce::reproduce(&cfg, &out, reuse, how, &crate::reproduce::experiments_dir()?).await?
        }
        Command::Check(c) => check::run(&cfg, c)?,
        Command::Record(a) => {
            let opts = crate::cell::record::options(&cfg, &a.out, a.all_cells, a.max_mb);
            crate::cell::record::report(&crate::cell::record::record(&cfg, opts, wait_for_stop()).await?)
        }
        Command::View(a) => {
            crate::cell::view::view(&cfg, &a, wait_for_stop()).await?;
            true
        }
        Command::Replay(a) => crate::cell::replay::replay(&cfg, &a).await?,
        Command::Figure(f) => figures::run(&cfg, f).await?,
        Command::Bench(a) => crate::bench::bench(&cfg, &a, cli.common.config.as_ref()).await?,
        old => anyhow::bail!("{old:?} has no verb group (a bug of the command line)"),
    };
    Ok(code(ok))
}

fn code(ok: bool) -> ExitCode {
    if ok { ExitCode::SUCCESS } else { ExitCode::FAILURE }
}

/// The whole binary: logging, runtime, command line. Shared by `glint` and the test
/// harness's copy of it.
/// Log lines to stderr (filtered by `GLINT_LOG`), and the nodes' own lines at info and
/// above also to their `glint/<cell>/log/<node>` topics.
fn init_logging(filter: tracing_subscriber::EnvFilter) {
    use tracing_subscriber::Layer;
    use tracing_subscriber::layer::SubscriberExt;
    use tracing_subscriber::util::SubscriberInitExt;
    let stderr = tracing_subscriber::fmt::layer()
        .with_ansi(std::io::IsTerminal::is_terminal(&std::io::stderr()))
        .with_writer(std::io::stderr)
        .with_filter(filter);
    let bus = glint_shared::telemetry::BusLogLayer.with_filter(tracing_subscriber::filter::LevelFilter::INFO);
    let _ = tracing_subscriber::registry().with(stderr).with(bus).try_init();
}

pub fn main_entry() -> ExitCode {
    let filter = tracing_subscriber::EnvFilter::try_from_env("GLINT_LOG")
        // Zenoh's connection warnings repeat what our errors say (with its source paths).
        .unwrap_or_else(|_| {
            tracing_subscriber::EnvFilter::new("warn,glint=info,zenoh::net::runtime::orchestrator=error")
        });
    init_logging(filter);
    let cli = Cli::parse();
    let rt = match tokio::runtime::Builder::new_multi_thread().worker_threads(2).enable_all().build() {
        Ok(rt) => rt,
        Err(e) => {
            eprintln!("error: cannot start the async runtime: {e}");
            return ExitCode::FAILURE;
        }
    };
    match rt.block_on(run(cli)) {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}

#[cfg(test)]
mod tests {
    use clap::{CommandFactory, Parser};

    use super::Cli;

    fn parsed(args: &[&str]) -> String {
        let cli = Cli::try_parse_from(std::iter::once("glint").chain(args.iter().copied()))
            .unwrap_or_else(|e| panic!("{args:?}: {e}"));
        format!("{:?}", cli.command.grouped())
    }

    #[test]
    fn the_old_names_are_hidden_aliases_of_their_verb_groups() {
        let pairs: [(&[&str], &[&str]); 12] = [
            (&["up", "--join"], &["cell", "up", "--join"]),
            (&["router"], &["cell", "router"]),
            (&["node", "arm"], &["cell", "node", "arm"]),
            (&["status"], &["cell", "status"]),
            (&["grasp", "--seed", "3", "--truth"], &["cell", "grasp", "--seed", "3", "--truth"]),
            (&["teacher-data", "--scenes", "4"], &["data", "teacher", "--scenes", "4"]),
            (&["capture-pairs"], &["data", "pairs"]),
            (&["capture", "--truth"], &["figure", "capture", "--truth"]),
            (&["catalogue"], &["figure", "catalogue"]),
            (&["heatmaps"], &["figure", "heatmaps"]),
            (&["report", "isolated"], &["experiment", "report", "isolated"]),
            (&["eval", "isolated", "--explain"], &["experiment", "eval", "isolated", "--explain"]),
        ];
        for (old, new) in pairs {
            assert_eq!(parsed(old), parsed(new), "{old:?}");
        }
        let help = Cli::command().render_help().to_string();
        for group in ["run", "cell", "data", "train", "experiment", "reproduce", "check", "record", "replay", "figure"]
        {
            assert!(help.contains(&format!("\n  {group} ")), "--help lists {group}:\n{help}");
        }
        for old in ["teacher-data", "capture-pairs", "heatmaps", "catalogue", "status"] {
            assert!(!help.contains(&format!("\n  {old} ")), "--help hides {old}:\n{help}");
        }
        // Methods, policies, nodes and the catalogue's sets are checked by name when the line
        // is parsed, from the one list of each.
        for bad in [
            &["run", "--method", "depth"][..],
            &["cell", "node", "router2"],
            &["cell", "grasp", "--policy", "x"],
            &["cell", "grasp", "--set", "glass"],
            &["experiment", "eval", "isolated", "--set", "test-opaque", "--set", "glass"],
            &["figure", "capture", "--set", "glass"],
        ] {
            let e = Cli::try_parse_from(std::iter::once("glint").chain(bad.iter().copied())).expect_err("refused");
            assert!(e.to_string().contains("possible values"), "{bad:?}: {e}");
        }
        let e = Cli::try_parse_from(["glint", "run", "--method", "depth"]).expect_err("refused").to_string();
        for m in glint_shared::method::Method::NAMES.into_iter().chain(["truth"]) {
            assert!(e.contains(m), "the error lists {m}: {e}");
        }
        let e = Cli::try_parse_from(["glint", "run", "--set", "glass"]).expect_err("refused").to_string();
        for set in glint_shared::catalogue::Catalogue::standard().set_names() {
            assert!(e.contains(set), "the error lists {set}: {e}");
        }
        // Lighting scenarios are the cell config's own (it may name more), so they are checked
        // against the loaded config before any work starts (the experiment's validation, and
        // `figure capture|catalogue`).
    }
}
