//! The perception node: `perception/propose` over Zenoh.

use glint_shared::msg::{ErrorKind, Header, Proposal, ProposeRequest};

use crate::{Perception, PerceptionError, Policy};

/// Everything checked before any network runs: the method, the policy and its crop
/// parameters, and the frame (sizes, pose, intrinsics, depth values). All of it is bad
/// input when it fails.
pub fn validate_request(
    workspace: &glint_shared::config::WorkspaceConfig,
    req: &ProposeRequest,
) -> Result<(), PerceptionError> {
    crate::propose::parse_method(&req.method)?;
    Policy::parse(&req.policy, req.seed, req.crop.as_ref(), workspace.max_crop_side_m())?;
    crate::heightmap::HeightMap::check_frame(&req.frame)
}

/// Answers one propose request (decoded), or the error reply's kind and text.
pub fn answer(p: &Perception, req: &ProposeRequest, seq: u64) -> Result<Proposal, (ErrorKind, String)> {
    let policy = Policy::parse(&req.policy, req.seed, req.crop.as_ref(), p.max_crop_side_m)
        .map_err(|e| (ErrorKind::BadInput, e.to_string()))?;
    let mut c = p.propose(&req.frame, &req.method, policy).map_err(|e| {
        let kind = match e {
            PerceptionError::Weights(_) | PerceptionError::Data(_) => ErrorKind::Internal,
            _ => ErrorKind::BadInput,
        };
        (kind, e.to_string())
    })?;
    c.header = Header::new(seq, "world");
    Ok(c)
}

/// Runs the perception node on `session` until the session closes.
pub async fn run(
    session: zenoh::Session,
    cfg: glint_shared::config::CellConfig,
    perception: Perception,
) -> anyhow::Result<()> {
    use glint_shared::bus;
    use glint_shared::keys::{Keys, NodeName};
    use glint_shared::msg::ErrorReply;
    let keys = Keys::new(&cfg.cell.id);
    let bus_io = glint_shared::telemetry::NodeBus::start(&session, &keys, NodeName::Perception).await?;
    let publisher = bus_io.topic(keys.proposals()).await?;
    let trace = bus_io.topic(keys.trace(NodeName::Perception, "propose")).await?;
    let _alive = bus::declare_alive(&session, &keys.alive(NodeName::Perception)).await?;
    tracing::info!(cell = %cfg.cell.id, "perception ready");
    let mut seq = 0u64;
    bus::serve_traced(&session, &keys.propose(), Some(&trace), |req: ProposeRequest| -> Result<Proposal, ErrorReply> {
        seq += 1;
        let p = answer(&perception, &req, seq).map_err(|(k, m)| ErrorReply::new(k, m))?;
        publisher.put(&p);
        Ok(p)
    })
    .await?;
    Ok(())
}
