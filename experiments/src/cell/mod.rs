//! Running nodes: the router, one node, or the whole simulated cell in one process
//! (each node with its own Zenoh session, as if they were separate processes).
//!
//! - [`client`]: a typed client of a running cell;
//! - [`record`], [`replay`]: the recorder node on its own session, and replaying its files.

pub mod client;
pub mod differ;
pub mod record;
pub mod replay;
pub mod view;

use std::time::Duration;

use anyhow::{Context, bail};
use tokio::task::JoinSet;

use glint_planner::Planner;
use glint_shared::bus;
use glint_shared::config::CellConfig;
use glint_shared::keys::NodeName;

/// How long a node waits for the router at start-up.
pub const CONNECT_WAIT: Duration = Duration::from_secs(10);

/// The nodes `glint cell up` can run in this build.
pub const SIM_NODES: [NodeName; 4] = [NodeName::Camera, NodeName::Perception, NodeName::Planner, NodeName::Arm];

/// Opens the cell's router session, with a clear message when its port is taken.
pub async fn open_router(cfg: &CellConfig) -> anyhow::Result<zenoh::Session> {
    bus::open_router(&cfg.zenoh).await.with_context(|| {
        format!(
            "cannot start the cell router on {} (is another cell running there? pass --router tcp/127.0.0.1:<port>)",
            cfg.zenoh.router
        )
    })
}

/// Runs one node until its session closes.
pub async fn run_node(node: NodeName, mut cfg: CellConfig) -> anyhow::Result<()> {
    // With access control on, the node speaks with its own identity.
    cfg.zenoh.identity = Some(node.as_str().to_string());
    let session = bus::open_client(&cfg.zenoh, CONNECT_WAIT).await.with_context(|| format!("node {node}"))?;
    use tracing::Instrument;
    // The span routes the node's log lines to glint/<cell>/log/<node>.
    let span = tracing::info_span!("node", cell = %cfg.cell.id, node = %node);
    run_node_inner(node, cfg, session).instrument(span).await
}

async fn run_node_inner(node: NodeName, cfg: CellConfig, session: zenoh::Session) -> anyhow::Result<()> {
    match node {
        NodeName::Planner => glint_planner::node::run(session, cfg).await,
        NodeName::Arm => {
            let home = Planner::new(&cfg).context("home pose")?.home;
            glint_arm::node::run(session, cfg, home).await
        }
        NodeName::Camera => glint_camera::node::run(session, cfg).await,
        NodeName::Perception => {
            glint_perception::node::run(session, cfg.clone(), crate::models::load_perception(&cfg)?).await
        }
        other => bail!("node {other} does not run in a cell's process (available: camera, perception, planner, arm)"),
    }
}

/// A running cell: a session (the router's, or a client's when the cell joins another
/// router) plus node tasks. Dropping it stops everything.
#[derive(Debug)]
pub struct RunningCell {
    pub session: zenoh::Session,
    pub nodes: JoinSet<anyhow::Result<()>>,
}

impl RunningCell {
    /// Starts the router and `nodes` in this process.
    pub async fn start(cfg: &CellConfig, nodes: &[NodeName]) -> anyhow::Result<Self> {
        let router = open_router(cfg).await?;
        let mut cell = Self { session: router, nodes: JoinSet::new() };
        cell.add_cell(cfg, nodes);
        Ok(cell)
    }

    /// Starts `nodes` in this process as clients of a router that is already running
    /// (another process's `glint cell up` or `glint cell router`, or a router of another machine).
    pub async fn join(cfg: &CellConfig, nodes: &[NodeName]) -> anyhow::Result<Self> {
        let session = bus::open_client(&cfg.zenoh, CONNECT_WAIT).await.context("joining the cell")?;
        let mut cell = Self { session, nodes: JoinSet::new() };
        cell.add_cell(cfg, nodes);
        Ok(cell)
    }

    /// Starts `nodes` of another cell (`cfg.cell.id`) on this router, in this process.
    pub fn add_cell(&mut self, cfg: &CellConfig, nodes: &[NodeName]) {
        for &n in nodes {
            let c = cfg.clone();
            let id = cfg.cell.id.clone();
            self.nodes.spawn(async move { run_node(n, c).await.with_context(|| format!("cell {id}: node {n}")) });
        }
    }

    /// Starts `nodes` in this process, waits up to `wait` until they are live, and connects a
    /// client to them.
    pub async fn start_ready(
        cfg: &CellConfig,
        nodes: &[NodeName],
        wait: Duration,
    ) -> anyhow::Result<(Self, client::CellClient)> {
        let mut cell = Self::start(cfg, nodes).await?;
        cell.wait_ready(cfg, nodes, wait).await?;
        let client = client::CellClient::connect(cfg, Duration::from_secs(5)).await?;
        Ok((cell, client))
    }

    /// Waits until every node's liveliness token is visible, or fails after `wait`; a
    /// node of this process that stopped on the way (missing weights, a bad config)
    /// fails it at once with that node's error.
    pub async fn wait_ready(&mut self, cfg: &CellConfig, nodes: &[NodeName], wait: Duration) -> anyhow::Result<()> {
        let keys = glint_shared::keys::Keys::new(&cfg.cell.id);
        let t0 = std::time::Instant::now();
        loop {
            if let Some(done) = self.nodes.try_join_next() {
                match done {
                    Ok(Err(e)) => return Err(e.context("a node stopped before the cell was ready")),
                    Ok(Ok(())) => bail!("a node stopped before the cell was ready"),
                    Err(e) => bail!("a node stopped before the cell was ready: {e}"),
                }
            }
            let live = bus::live_nodes(&self.session, &keys.alive_all(), Duration::from_millis(500)).await?;
            if nodes.iter().all(|n| live.iter().any(|l| l == n.as_str())) {
                return Ok(());
            }
            if t0.elapsed() > wait {
                bail!("nodes not ready after {:?}: live = {live:?}", wait);
            }
            tokio::time::sleep(Duration::from_millis(50)).await;
        }
    }

    /// Stops the nodes and closes the session (the router, when this cell started it).
    pub async fn stop(mut self) {
        self.nodes.abort_all();
        while self.nodes.join_next().await.is_some() {}
        let _ = self.session.close().await;
    }
}

/// A free loopback TCP port (for self-contained runs and tests).
pub fn free_loopback_port() -> anyhow::Result<u16> {
    let l = std::net::TcpListener::bind("127.0.0.1:0").context("no free loopback port")?;
    Ok(l.local_addr()?.port())
}
