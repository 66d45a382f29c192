//! The arm's Zenoh adapter: queryables `arm/reset`, `arm/execute`, `arm/scene/get`;
//! topics `arm/scene` (after every reset and attempt), `arm/joint_states` (the joint
//! states of each attempt at 30 Hz of simulated time) and `arm/outcome`; every reset and
//! execute query on `trace/arm/reset` and `trace/arm/execute`.

use std::sync::{Arc, Mutex};

use anyhow::Context;

use glint_shared::bus;
use glint_shared::config::CellConfig;
use glint_shared::keys::{Keys, NodeName};
use glint_shared::msg::{ErrorKind, ErrorReply, ExecuteRequest, GraspOutcome, ResetRequest, SceneRequest, SceneState};

use crate::sim::ArmSim;

fn lock(sim: &Mutex<ArmSim>) -> Result<std::sync::MutexGuard<'_, ArmSim>, ErrorReply> {
    sim.lock().map_err(|_| ErrorReply::new(ErrorKind::Internal, "arm state poisoned by an earlier failure"))
}

/// Runs the simulated arm node on `session` until the session closes. `home` is the
/// configuration the arm rests in (the planner's home).
pub async fn run(session: zenoh::Session, cfg: CellConfig, home: [f64; 7]) -> anyhow::Result<()> {
    let keys = Keys::new(&cfg.cell.id);
    let sim = Arc::new(Mutex::new(ArmSim::new(&cfg, home)));
    let bus_io = glint_shared::telemetry::NodeBus::start(&session, &keys, NodeName::Arm).await?;
    let scene_pub = Arc::new(bus_io.topic(keys.scene()).await.context("scene topic")?);
    let joints_pub = bus_io.topic(keys.joint_states()).await.context("joint_states topic")?;
    let outcome_pub = bus_io.topic(keys.outcomes()).await.context("outcome topic")?;
    let reset_trace = bus_io.topic(keys.trace(NodeName::Arm, "reset")).await?;
    let execute_trace = bus_io.topic(keys.trace(NodeName::Arm, "execute")).await?;
    let _alive = bus::declare_alive(&session, &keys.alive(NodeName::Arm)).await?;
    tracing::info!(cell = %cfg.cell.id, "arm ready");

    let reset = {
        let (sim, scene_pub, session, key) = (sim.clone(), scene_pub.clone(), session.clone(), keys.reset());
        async move {
            bus::serve_traced(
                &session,
                &key,
                Some(&reset_trace),
                |req: ResetRequest| -> Result<SceneState, ErrorReply> {
                    let scene = lock(&sim)?
                        .reset(req.seed, &req.objects)
                        .map_err(|e| ErrorReply::new(e.kind(), e.to_string()))?;
                    scene_pub.put(&scene);
                    Ok(scene)
                },
            )
            .await
        }
    };
    let execute = {
        let (sim, session, key) = (sim.clone(), session.clone(), keys.execute());
        let scene_pub = scene_pub.clone();
        async move {
            bus::serve_traced(
                &session,
                &key,
                Some(&execute_trace),
                |req: ExecuteRequest| -> Result<GraspOutcome, ErrorReply> {
                    let mut sim = lock(&sim)?;
                    let ex = sim.execute(&req.plan).map_err(|e| ErrorReply::new(e.kind(), e.to_string()))?;
                    for js in &ex.joint_states {
                        joints_pub.put(js);
                    }
                    outcome_pub.put(&ex.outcome);
                    if let Some(scene) = sim.scene_state() {
                        scene_pub.put(&scene);
                    }
                    Ok(ex.outcome)
                },
            )
            .await
        }
    };
    let scene = {
        let (sim, session, key) = (sim.clone(), session.clone(), keys.scene_query());
        async move {
            bus::serve(&session, &key, |_: SceneRequest| -> Result<SceneState, ErrorReply> {
                lock(&sim)?
                    .scene_state()
                    .ok_or_else(|| ErrorReply::new(ErrorKind::NotReady, "no scene yet: send arm/reset first"))
            })
            .await
        }
    };
    let (a, b, c) = tokio::join!(reset, execute, scene);
    a?;
    b?;
    c?;
    Ok(())
}
