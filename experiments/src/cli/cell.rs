//! `glint cell`: run the cell (or its router, or one node), list its nodes, one grasp.

use std::time::Duration;

use anyhow::{Context, bail};
use clap::{Args, Subcommand};

use glint_shared::config::CellConfig;
use glint_shared::keys::NodeName;
use glint_shared::msg::{Grasp, ObjectSelection};

use super::wait_for_stop;
use crate::cell::client::CellClient;
use crate::cell::{self, RunningCell, SIM_NODES};

#[derive(Debug, Subcommand)]
pub enum CellCmd {
    /// Run the whole simulated cell (router, camera, perception, planner, arm) in this
    /// process until Ctrl-C.
    Up(UpArgs),
    /// Run only the cell's Zenoh router.
    Router,
    /// Run one node as its own process (a client of the router).
    Node(NodeArgs),
    /// List the live nodes of the cell.
    Status,
    /// Ask the running cell for one grasp attempt and print the outcome.
    Grasp(GraspArgs),
}

#[derive(Debug, Args)]
pub struct UpArgs {
    /// Join the router on the configured endpoint instead of starting one (a second
    /// cell in another process: `glint --cell cell2 cell up --join`).
    #[arg(long)]
    pub join: bool,
}

#[derive(Debug, Args)]
pub struct NodeArgs {
    #[arg(value_parser = nodes())]
    pub name: String,
}

/// The nodes a process can run alone: every node but the runner.
fn nodes() -> clap::builder::PossibleValuesParser {
    clap::builder::PossibleValuesParser::new(
        NodeName::ALL.into_iter().filter(|n| *n != NodeName::Runner).map(NodeName::as_str),
    )
}

#[derive(Debug, Args)]
pub struct GraspArgs {
    /// Reset the scene first with this seed.
    #[arg(long)]
    pub seed: Option<u64>,
    /// Catalogue set to draw objects from on reset.
    #[arg(long, default_value = "test-opaque", value_parser = crate::names::sets())]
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
    /// Let perception choose the grasp from a captured frame.
    #[arg(long, conflicts_with_all = ["x", "y", "truth"], value_parser = crate::names::grasp_sources())]
    pub method: Option<String>,
    /// Policy of the method.
    #[arg(long, default_value = "argmax", value_parser = crate::names::policies())]
    pub policy: String,
}

/// Runs a `glint cell` command; false when it found nothing (no live node, a failed grasp).
pub async fn run(cfg: &CellConfig, cmd: CellCmd) -> anyhow::Result<bool> {
    Ok(match cmd {
        CellCmd::Up(UpArgs { join }) => {
            let mut cell = if join {
                RunningCell::join(cfg, &SIM_NODES).await?
            } else {
                RunningCell::start(cfg, &SIM_NODES).await?
            };
            cell.wait_ready(cfg, &SIM_NODES, Duration::from_secs(30)).await?;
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
        CellCmd::Router => {
            let s = cell::open_router(cfg).await?;
            println!("router for cell {} listening on {}; Ctrl-C to stop", cfg.cell.id, cfg.zenoh.router);
            wait_for_stop().await;
            let _ = s.close().await;
            true
        }
        CellCmd::Node(NodeArgs { name }) => {
            let node = NodeName::parse(&name)
                .with_context(|| format!("unknown node {name:?} (camera, perception, planner, arm, recorder)"))?;
            if node == NodeName::Recorder {
                let opts = crate::cell::record::options(cfg, &crate::cell::record::default_dir(cfg), false, 2048);
                return Ok(crate::cell::record::report(
                    &crate::cell::record::record(cfg, opts, wait_for_stop()).await?,
                ));
            }
            tokio::select! {
                r = cell::run_node(node, cfg.clone()) => r?,
                _ = wait_for_stop() => {}
            }
            true
        }
        CellCmd::Status => {
            let client = CellClient::connect(cfg, Duration::from_secs(3)).await?;
            let live = client.live_nodes().await?;
            for n in NodeName::ALL {
                println!("{:<11} {}", n.as_str(), if live.iter().any(|l| l == n.as_str()) { "alive" } else { "-" });
            }
            println!("summary: {} live node(s) in cell {}", live.len(), cfg.cell.id);
            !live.is_empty()
        }
        CellCmd::Grasp(a) => grasp(cfg, &a).await?,
    })
}

/// `glint cell grasp`: one attempt on a running cell through the attempt engine (no
/// experiment, nothing recorded), with the grasp from a method, the truth, or the command
/// line.
async fn grasp(cfg: &CellConfig, a: &GraspArgs) -> anyhow::Result<bool> {
    use crate::names::TRUTH;
    use crate::runner::attempt::{AttemptSpec, GraspSource, Outcome, SceneSource, attempt};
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
