//! The `glint` command line.

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Duration;

use anyhow::{Context, bail};
use clap::{Args, Parser, Subcommand};

use glint_shared::config::CellConfig;
use glint_shared::keys::NodeName;
use glint_shared::msg::{Grasp, ObjectSelection};

use crate::cell::{self, RunningCell, SIM_NODES};
use crate::client::CellClient;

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
    /// Run the whole simulated cell (router, camera, perception, planner, arm) in this
    /// process until Ctrl-C.
    Up {
        /// Join the router on the configured endpoint instead of starting one (a second
        /// cell in another process: `glint --cell cell2 up --join`).
        #[arg(long)]
        join: bool,
    },
    /// Run only the cell's Zenoh router.
    Router,
    /// Run one node as its own process (a client of the router).
    Node { name: String },
    /// List the live nodes of the cell.
    Status,
    /// Record every message of the cell (or of every cell) to MCAP until Ctrl-C: raw
    /// CBOR channels for replay plus Foxglove channels (images, scene, grasp, joints,
    /// logs). Flushed at every attempt; a clean stop adds the nodes' own counts.
    Record {
        #[arg(long, default_value = "recordings")]
        out: PathBuf,
        /// Every cell on the bus instead of this one.
        #[arg(long)]
        all_cells: bool,
        /// Start a new file past this size (MiB of messages).
        #[arg(long, default_value_t = 2048)]
        max_mb: u64,
    },
    /// Republish a recording onto the cell's keys, or re-run perception and planning on
    /// its frames and compare (--check).
    Replay(ReplayArgs),
    /// Ask the running cell for one grasp attempt and print the outcome.
    Grasp(GraspArgs),
    /// Start a cell in this process and run grasp trials over Zenoh.
    Run {
        /// How grasps are chosen: fc-gqcnn (perception on a captured frame) or truth.
        #[arg(long, default_value = "fc-gqcnn")]
        method: String,
        #[arg(long, default_value_t = 15)]
        attempts: usize,
        #[arg(long, default_value = "test-opaque")]
        set: String,
        /// Objects per scene.
        #[arg(long, default_value_t = 1)]
        objects: u32,
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Use the configured router endpoint instead of a free loopback port.
        #[arg(long)]
        fixed_port: bool,
        /// Also record every message into this folder (MCAP).
        #[arg(long)]
        record: Option<PathBuf>,
    },
    /// Render one RGB-D frame and save it as PNG files (colour, 16-bit depth in mm,
    /// depth preview) plus the intrinsics as JSON.
    Capture(CaptureArgs),
    /// Write a contact sheet of every test object, colour beside depth.
    Catalogue {
        #[arg(long, default_value = "catalogue.png")]
        out: PathBuf,
        #[arg(long, default_value = "standard")]
        scenario: String,
    },
    /// Make the depth teacher's training data (seeded scenes of the opaque training objects,
    /// depth frames, labelled grasps).
    TeacherData {
        #[arg(long, default_value = "data/teacher")]
        out: PathBuf,
        #[arg(long, default_value_t = 1200)]
        scenes: usize,
        #[arg(long, default_value_t = 96)]
        per_scene: usize,
        #[arg(long, default_value_t = 1)]
        seed: u64,
        #[arg(long, default_value_t = 2)]
        threads: usize,
    },
    /// Paired RGB-D images of opaque training clutter for supervision transfer, captured
    /// over Zenoh from a cell started here, filtered (D -> D') and labelled by the teacher.
    CapturePairs {
        #[arg(long, default_value = "data/pairs")]
        out: PathBuf,
        #[arg(long, default_value_t = 200)]
        train: usize,
        #[arg(long, default_value_t = 50)]
        val: usize,
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Clutter frames of each test set captured only to check the filter.
        #[arg(long, default_value_t = 10)]
        check: usize,
    },
    /// The paper's Figure 4: colour, depth and every method's score map for test objects.
    Heatmaps {
        #[arg(long, default_value = "heatmaps.png")]
        out: PathBuf,
        #[arg(long, default_value_t = 4)]
        seed: u64,
    },
    /// Train a network.
    #[command(subcommand)]
    Train(Train),
    /// Run an experiment file (`experiments/*.toml`) over Zenoh into its database.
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
    },
    /// Tables (Markdown, CSV) and a plot from an experiment's database, the paper beside.
    Report {
        /// An experiment name (its database `results/<name>.sqlite`) or a database path.
        experiment: String,
        #[arg(long, default_value = "results")]
        out: PathBuf,
    },
    /// Success rates through a cell started in this process.
    #[command(subcommand)]
    Eval(Eval),
    /// Print figures and check them against what the issues require.
    #[command(subcommand)]
    Check(Check),
}

#[derive(Debug, Subcommand)]
pub enum Eval {
    /// Each test object alone, several attempts, per category (opaque, transparent, specular).
    Isolated {
        #[arg(long, default_value = "fc-gqcnn")]
        method: String,
        #[arg(long, default_value = "argmax")]
        policy: String,
        #[arg(long, default_value_t = 5)]
        per_object: usize,
        #[arg(long, default_value_t = 5000)]
        seed: u64,
        #[arg(long, default_value = "standard")]
        scenario: String,
        /// The object sets, one category each (repeatable).
        #[arg(long = "set", default_values_t = ["test-opaque".to_string(), "test-transparent".into(), "test-specular".into()])]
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

#[derive(Debug, Subcommand)]
pub enum ExperimentCmd {
    /// Run (or resume) an experiment: its trials are handed to the live cells.
    Run {
        file: PathBuf,
        /// The database (default: results/<name>.sqlite); an existing one is resumed.
        #[arg(long)]
        db: Option<PathBuf>,
        /// Simulated cells to start in this process, on one router.
        #[arg(long, default_value_t = 1)]
        cells: usize,
        /// Start no cell: use the cells already on the configured router.
        #[arg(long)]
        attach: bool,
        /// Use the configured router endpoint instead of a free loopback port (always so
        /// with --attach).
        #[arg(long)]
        fixed_port: bool,
        /// Also record every message of the run into this folder (MCAP).
        #[arg(long)]
        record: Option<PathBuf>,
    },
}

#[derive(Debug, Args)]
pub struct ReplayArgs {
    /// An MCAP file written by `glint record`.
    pub file: PathBuf,
    /// Only this trial (the runner's trial number; with several methods or sets in the
    /// file, every trial of that number).
    #[arg(long)]
    pub trial: Option<u32>,
    /// Re-run perception and planning on the recorded requests and compare the replies
    /// bit for bit instead of republishing.
    #[arg(long)]
    pub check: bool,
    /// Republish as fast as possible instead of with the recorded timing.
    #[arg(long)]
    pub fast: bool,
    /// Republish onto this cell's keys (default: the cells recorded).
    #[arg(long)]
    pub to_cell: Option<String>,
}

#[derive(Debug, Subcommand)]
pub enum Train {
    /// The FC-GQCNN-style depth teacher, from `glint teacher-data`'s folder.
    Teacher {
        #[arg(long, default_value = "data/teacher")]
        data: PathBuf,
        #[arg(long, default_value = "models/teacher")]
        out: PathBuf,
        #[arg(long, default_value_t = 7)]
        seed: u64,
        #[arg(long, default_value_t = 6)]
        epochs: usize,
        #[arg(long, default_value_t = 64)]
        batch: usize,
        #[arg(long, default_value_t = 1e-3)]
        lr: f64,
    },
    /// RGB-ST: the colour student, from `glint capture-pairs`'s folder.
    RgbSt(StudentArgs),
    /// RGBD-ST: the colour-and-depth student.
    RgbdSt(StudentArgs),
}

#[derive(Debug, Args)]
pub struct StudentArgs {
    #[arg(long, default_value = "data/pairs")]
    pub data: PathBuf,
    /// Output folder (default models/rgb-st or models/rgbd-st).
    #[arg(long)]
    pub out: Option<PathBuf>,
    #[arg(long, default_value_t = 7)]
    pub seed: u64,
    /// At most this many epochs (training stops earlier when the validation loss has not
    /// improved for two).
    #[arg(long, default_value_t = 30)]
    pub epochs: usize,
    /// Augmented crops per epoch.
    #[arg(long, default_value_t = 4096)]
    pub crops: usize,
    #[arg(long, default_value_t = 64)]
    pub batch: usize,
    /// Adam's learning rate (the paper: 1e-5).
    #[arg(long, default_value_t = 1e-5)]
    pub lr: f64,
}

#[derive(Debug, Args)]
pub struct GraspArgs {
    /// Reset the scene first with this seed.
    #[arg(long)]
    pub seed: Option<u64>,
    /// Catalogue set to draw objects from on reset.
    #[arg(long, default_value = "test-opaque")]
    pub set: String,
    #[arg(long, default_value_t = 1)]
    pub objects: u32,
    /// Grasp the first object in the workspace at its ground-truth grasp.
    #[arg(long, conflicts_with_all = ["x", "y"])]
    pub truth: bool,
    #[arg(long, allow_hyphen_values = true)]
    pub x: Option<f64>,
    #[arg(long, allow_hyphen_values = true)]
    pub y: Option<f64>,
    /// Closing-axis angle about vertical, rad.
    #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
    pub angle: f64,
    /// TCP height above the table, m; omit for a guarded descent.
    #[arg(long)]
    pub z: Option<f64>,
    /// Let perception choose the grasp from a captured frame ("fc-gqcnn").
    #[arg(long, conflicts_with_all = ["x", "y", "truth"])]
    pub method: Option<String>,
    /// Policy of the method: argmax or random-crop.
    #[arg(long, default_value = "argmax")]
    pub policy: String,
}

#[derive(Debug, Args)]
pub struct CaptureArgs {
    /// Lighting scenario (standard, dim, bright, extreme).
    #[arg(long, default_value = "standard")]
    pub scenario: String,
    /// Sensor-noise seed.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Scene seed (objects dropped with it) when rendering in this process.
    #[arg(long, default_value_t = 1)]
    pub scene_seed: u64,
    #[arg(long, default_value = "test-opaque")]
    pub set: String,
    #[arg(long, default_value_t = 5)]
    pub objects: u32,
    /// Capture from the running cell over Zenoh instead of rendering here.
    #[arg(long)]
    pub live: bool,
    /// Also write the ground truth: true depth, object-id mask, legend, IR image.
    #[arg(long)]
    pub truth: bool,
    #[arg(long, default_value = "capture")]
    pub out: PathBuf,
    /// File name stem (default: the scenario).
    #[arg(long)]
    pub name: Option<String>,
}

#[derive(Debug, Subcommand)]
pub enum Check {
    /// FK test vectors and IK coverage of the workspace.
    Kinematics {
        #[arg(long, default_value_t = 11)]
        nx: usize,
        #[arg(long, default_value_t = 20)]
        ny: usize,
        #[arg(long, default_value_t = 16)]
        angles: usize,
    },
    /// The grasp label metric against physics rollouts.
    Labels {
        #[arg(long, default_value_t = 1000)]
        grasps: usize,
        #[arg(long, default_value_t = 2)]
        threads: usize,
        /// First scene seed (scenes are seed, seed + 1, ...).
        #[arg(long, default_value_t = 20_000)]
        seed: u64,
        #[arg(long)]
        verbose: bool,
    },
    /// The depth teacher: average precision on fresh held-out scenes, real frames.
    Teacher {
        #[arg(long, default_value = "models/teacher/weights.cbor")]
        weights: String,
        #[arg(long, default_value_t = 60)]
        scenes: usize,
        #[arg(long, default_value_t = 2)]
        threads: usize,
    },
    /// RGB-ST's top grasp on the real PrimeSense colour frames.
    Students,
    /// Depth and colour figures of the camera per object category.
    Sensor {
        #[arg(long, default_value_t = 20)]
        scenes: usize,
    },
    /// How visible each category is in colour; the colour camera against the real frames.
    Colour {
        #[arg(long, default_value_t = 20)]
        scenes: usize,
        /// First scene seed (the renders use seed + 100 + i).
        #[arg(long, default_value_t = 5000)]
        seed: u64,
    },
    /// How far the students' labels lie from the object's colour (tall objects at the
    /// workspace's edge), before and after the labels are put on the camera's rays.
    Parallax {
        #[arg(long, default_value_t = 4000)]
        seed: u64,
    },
    /// Ground-truth and deliberately bad grasps in physics.
    Grasps {
        #[arg(long, default_value_t = 150)]
        attempts: usize,
        #[arg(long, default_value_t = 2)]
        threads: usize,
        #[arg(long, default_value_t = 1000)]
        seed: u64,
        #[arg(long)]
        verbose: bool,
    },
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
async fn wait_for_stop() {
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

/// `glint grasp`: one attempt on a running cell through the attempt engine (no experiment,
/// nothing recorded), with the grasp from a method, the truth, or the command line.
async fn grasp(cfg: &CellConfig, a: &GraspArgs) -> anyhow::Result<bool> {
    use crate::runner::attempt::{AttemptSpec, GraspSource, Outcome, SceneSource, TRUTH, attempt};
    let mut client = CellClient::connect(cfg, Duration::from_secs(5)).await?;
    let (seed, scene) = match a.seed {
        Some(seed) => (seed, SceneSource::Reset(ObjectSelection::FromSet { set: a.set.clone(), count: a.objects })),
        None => (client.scene().await.context("no scene: pass --seed to reset one")?.seed, SceneSource::Current),
    };
    let source = match (&a.method, a.truth, a.x, a.y) {
        (Some(m), _, _, _) => GraspSource::named(m, &a.policy, None),
        (None, true, _, _) => GraspSource::Truth,
        (None, false, Some(x), Some(y)) => {
            GraspSource::Fixed(Grasp { x_m: x, y_m: y, angle_rad: a.angle, z_m: a.z, quality: None, ray_from_m: None })
        }
        _ => bail!("give --method, --truth, or --x and --y"),
    };
    let spec = AttemptSpec { seed, scene, lighting: "standard".into(), source: source.clone() };
    let robot = glint_shared::robot::Sawyer::load()?;
    let timeouts = crate::runner::spec::Timeouts::default();
    let at = match attempt(&mut client, &spec, &timeouts, &cfg.lighting, &robot, cfg.planner.min_tcp_height_m).await? {
        Ok(at) => at,
        Err(inc) => bail!("{}: {}", inc.step.as_str(), inc.reason),
    };
    println!("scene seed {}: {} objects", at.scene.seed, at.objects_present());
    if source == GraspSource::Truth {
        println!("target {}", at.first_object.as_deref().unwrap_or("(none)"));
    }
    if let Some(g) = &at.grasp {
        println!(
            "grasp x {:.3} y {:.3} angle {:.3} z {}: planned in {:.1} ms",
            g.x_m,
            g.y_m,
            g.angle_rad,
            g.z_m.map_or("guarded".into(), |z| format!("{z:.3}")),
            at.steps.plan_ms
        );
    }
    if let Some(o) = &at.executed {
        println!("outcome: {}", serde_json::to_string_pretty(o).unwrap_or_default());
    }
    let what = match &at.outcome {
        Outcome::Held { object } => format!("held {}", object.as_deref().unwrap_or_default()),
        other => other.reason(),
    };
    let by = match &source {
        GraspSource::Method { method, .. } => format!("{method}: "),
        GraspSource::Truth => format!("{TRUTH}: "),
        GraspSource::Fixed(_) => String::new(),
    };
    println!("summary: {by}{what}");
    Ok(at.outcome.success())
}

/// Runs the command line; the exit code is non-zero on error or a failed check.
pub async fn run(cli: Cli) -> anyhow::Result<ExitCode> {
    let mut cfg = load_config(&cli.common)?;
    let ok = match cli.command {
        Command::Up { join } => {
            let mut cell = if join {
                RunningCell::join(&cfg, &SIM_NODES).await?
            } else {
                RunningCell::start(&cfg, &SIM_NODES).await?
            };
            cell.wait_ready(&cfg, &SIM_NODES, Duration::from_secs(30)).await?;
            println!(
                "cell {} up ({} {}): camera, perception, planner, arm; Ctrl-C to stop",
                cfg.cell.id,
                if join { "joined the router at" } else { "router on" },
                cfg.zenoh.router
            );
            wait_for_stop().await;
            cell.stop().await;
            true
        }
        Command::Router => {
            let s = cell::open_router(&cfg).await?;
            println!("router for cell {} listening on {}; Ctrl-C to stop", cfg.cell.id, cfg.zenoh.router);
            wait_for_stop().await;
            let _ = s.close().await;
            true
        }
        Command::Node { name } => {
            let node = NodeName::parse(&name)
                .with_context(|| format!("unknown node {name:?} (camera, perception, planner, arm, recorder)"))?;
            if node == NodeName::Recorder {
                let opts = crate::record::options(&cfg, &crate::record::default_dir(&cfg), false, 2048);
                return Ok(code(crate::record::report(&crate::record::record(&cfg, opts, wait_for_stop()).await?)));
            }
            tokio::select! {
                r = cell::run_node(node, cfg.clone()) => r?,
                _ = wait_for_stop() => {}
            }
            true
        }
        Command::Status => {
            let client = CellClient::connect(&cfg, Duration::from_secs(3)).await?;
            let live = client.live_nodes().await?;
            for n in NodeName::ALL {
                println!("{:<11} {}", n.as_str(), if live.iter().any(|l| l == n.as_str()) { "alive" } else { "-" });
            }
            println!("summary: {} live node(s) in cell {}", live.len(), cfg.cell.id);
            !live.is_empty()
        }
        Command::Record { out, all_cells, max_mb } => {
            let opts = crate::record::options(&cfg, &out, all_cells, max_mb);
            crate::record::report(&crate::record::record(&cfg, opts, wait_for_stop()).await?)
        }
        Command::Replay(a) => crate::replay::replay(&cfg, &a).await?,
        Command::Grasp(a) => grasp(&cfg, &a).await?,
        Command::Run { method, attempts, set, objects, seed, fixed_port, record } => {
            if !fixed_port && cli.common.router.is_none() {
                cfg.zenoh.router = format!("tcp/127.0.0.1:{}", cell::free_loopback_port()?);
            }
            crate::run::run(&cfg, &crate::run::RunOptions { method, attempts, set, objects, seed, record }).await?
        }
        Command::Capture(a) => crate::camera::capture(&cfg, &a).await?,
        Command::Catalogue { out, scenario } => crate::camera::catalogue(&cfg, &out, &scenario)?,
        Command::Eval(Eval::Isolated { method, policy, per_object, seed, scenario, sets, fixed_port, explain }) => {
            if !fixed_port && cli.common.router.is_none() {
                cfg.zenoh.router = format!("tcp/127.0.0.1:{}", cell::free_loopback_port()?);
            }
            crate::eval::isolated(
                &cfg,
                &crate::eval::EvalOptions { method, policy, per_object, seed, scenario, sets, explain },
            )
            .await?
        }
        Command::TeacherData { out, scenes, per_scene, seed, threads } => {
            crate::teacher::teacher_data(&cfg, &crate::teacher::DataArgs { out, scenes, per_scene, seed, threads })?
        }
        Command::Train(Train::Teacher { data, out, seed, epochs, batch, lr }) => {
            let tc =
                glint_perception::train::TrainConfig { seed, epochs, batch, learning_rate: lr, ..Default::default() };
            crate::teacher::train_teacher(&data, &out, &tc)?
        }
        Command::CapturePairs { out, train, val, seed, check } => {
            crate::pairs::capture_pairs(&cfg, &crate::pairs::PairArgs { out, train, val, seed, check }).await?
        }
        Command::Experiment(ExperimentCmd::Run { file, db, cells, attach, fixed_port, record }) => {
            if !attach && !fixed_port && cli.common.router.is_none() {
                cfg.zenoh.router = format!("tcp/127.0.0.1:{}", cell::free_loopback_port()?);
            }
            let how = if attach { crate::runner::Cells::Attach } else { crate::runner::Cells::Local(cells) };
            crate::runner::run_file(&cfg, &file, db.as_deref(), how, record.as_deref()).await?;
            true
        }
        Command::Reproduce { out, reuse } => {
            crate::reproduce::reproduce(&cfg, &out, reuse, &crate::reproduce::experiments_dir()?).await?
        }
        Command::Report { experiment, out } => {
            let db = crate::runner::report::resolve_db(&experiment);
            print!("{}", crate::runner::report::write(&db, &out)?);
            println!("(written to {})", out.display());
            true
        }
        Command::Heatmaps { out, seed } => crate::heatmaps::heatmaps(&cfg, &out, seed)?,
        Command::Train(Train::RgbSt(a)) => student(&a, "rgb-st", 3)?,
        Command::Train(Train::RgbdSt(a)) => student(&a, "rgbd-st", 4)?,
        Command::Check(Check::Kinematics { nx, ny, angles }) => crate::checks::kinematics(&cfg, nx, ny, angles)?,
        Command::Check(Check::Labels { grasps, threads, seed, verbose }) => {
            crate::checks::labels(&cfg, grasps, threads, seed, verbose)?
        }
        Command::Check(Check::Teacher { weights, scenes, threads }) => {
            crate::teacher::check_teacher(&cfg, &crate::teacher::resolve(&weights), scenes, threads)?
        }
        Command::Check(Check::Students) => crate::pairs::check_students(&cfg, &crate::real::real_frames_dir())?,
        Command::Check(Check::Sensor { scenes }) => crate::sensor_check::sensor(&cfg, scenes)?,
        Command::Check(Check::Colour { scenes, seed }) => crate::colour_check::colour(&cfg, scenes, seed)?,
        Command::Check(Check::Parallax { seed }) => crate::parallax::parallax(&cfg, seed)?,
        Command::Check(Check::Grasps { attempts, threads, seed, verbose }) => {
            crate::checks::grasps(&cfg, attempts, threads, seed, verbose)?
        }
    };
    Ok(code(ok))
}

fn code(ok: bool) -> ExitCode {
    if ok { ExitCode::SUCCESS } else { ExitCode::FAILURE }
}

/// The whole binary: logging, runtime, command line. Shared by `glint` and the test
/// harness's copy of it.
fn student(a: &StudentArgs, name: &str, channels: usize) -> anyhow::Result<bool> {
    let sc = glint_perception::student::StudentConfig {
        seed: a.seed,
        epochs: a.epochs,
        crops_per_epoch: a.crops,
        batch: a.batch,
        learning_rate: a.lr,
        ..glint_perception::student::StudentConfig::new(channels)
    };
    let out = a.out.clone().unwrap_or_else(|| PathBuf::from("models").join(name));
    crate::pairs::train(&a.data, &out, name, &sc)
}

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
