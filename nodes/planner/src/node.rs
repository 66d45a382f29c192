//! The planner's Zenoh adapter: `glint/<cell>/planner/plan` (PlanRequest -> ArmPlan),
//! every plan also published on `glint/<cell>/planner/plans` and every query on
//! `glint/<cell>/trace/planner/plan`.

use anyhow::Context;

use glint_shared::bus;
use glint_shared::config::CellConfig;
use glint_shared::keys::{Keys, NodeName};
use glint_shared::msg::{ArmPlan, ErrorReply, Header, PlanRequest};

use crate::plan::Planner;

/// Runs the planner node on `session` until the session closes.
pub async fn run(session: zenoh::Session, cfg: CellConfig) -> anyhow::Result<()> {
    let keys = Keys::new(&cfg.cell.id);
    let planner = Planner::new(&cfg).context("planner setup")?;
    let bus_io = glint_shared::telemetry::NodeBus::start(&session, &keys, NodeName::Planner).await?;
    let publisher = bus_io.topic(keys.plans()).await?;
    let trace = bus_io.topic(keys.trace(NodeName::Planner, "plan")).await?;
    let _alive = bus::declare_alive(&session, &keys.alive(NodeName::Planner)).await?;
    tracing::info!(cell = %cfg.cell.id, "planner ready");
    let mut seq = 0u64;
    bus::serve_traced(&session, &keys.plan(), Some(&trace), |req: PlanRequest| -> Result<ArmPlan, ErrorReply> {
        seq += 1;
        let mut plan = planner.plan(&req.grasp, req.start_rad).map_err(|e| ErrorReply::new(e.kind(), e.to_string()))?;
        plan.header = Header::new(seq, "world");
        publisher.put(&plan);
        Ok(plan)
    })
    .await?;
    Ok(())
}
