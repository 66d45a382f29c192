//! The camera's Zenoh adapter: `camera/capture` (CaptureRequest -> RgbdFrame), every
//! frame also published on `camera/frames`. The scene comes from the arm node
//! (`arm/scene/get`), so what is captured is always the current scene.

use std::sync::Mutex;
use std::time::Duration;

use anyhow::Context;
use zenoh::Wait;

use glint_shared::bus;
use glint_shared::codec::{decode, encode};
use glint_shared::config::CellConfig;
use glint_shared::keys::{Keys, NodeName};
use glint_shared::msg::{
    CaptureRequest, ErrorKind, ErrorReply, Header, RgbdFrame, SCHEMA_VERSION, SceneRequest, SceneState,
};

use crate::render::Renderer;

/// Everything checked before a capture renders: the lighting scenario must be one of the
/// cell's (bad input otherwise).
pub fn validate_request(
    lighting: &glint_shared::config::LightingConfig,
    req: &CaptureRequest,
) -> Result<(), crate::CameraError> {
    lighting.scenario(&req.scenario).map(|_| ()).map_err(|e| crate::CameraError::Scenario(e.to_string()))
}

/// Runs the camera node until the session closes.
pub async fn run(session: zenoh::Session, cfg: CellConfig) -> anyhow::Result<()> {
    let keys = Keys::new(&cfg.cell.id);
    let renderer = Renderer::new(&cfg).context("camera setup")?;
    let bus_io = glint_shared::telemetry::NodeBus::start(&session, &keys, NodeName::Camera).await?;
    let publisher = bus_io.topic(keys.frames()).await?;
    let _alive = bus::declare_alive(&session, &keys.alive(NodeName::Camera)).await?;
    tracing::info!(cell = %cfg.cell.id, "camera ready");
    let seq = Mutex::new(0u64);
    let timeout = Duration::from_millis(cfg.zenoh.query_timeout_ms);
    let scene_key = keys.scene_query();
    bus::serve(&session, &keys.capture(), |req: CaptureRequest| -> Result<RgbdFrame, ErrorReply> {
        let scene = fetch_scene(&session, &scene_key, timeout)?;
        let n = {
            let mut s = seq.lock().map_err(|_| ErrorReply::new(ErrorKind::Internal, "poisoned"))?;
            *s += 1;
            *s
        };
        let seed = req.seed.unwrap_or(n);
        let t0 = std::time::Instant::now();
        let render = renderer.render(&scene, &req.scenario, seed, None).map_err(|e| {
            let kind =
                if matches!(e, crate::CameraError::Scenario(_)) { ErrorKind::BadInput } else { ErrorKind::Internal };
            ErrorReply::new(kind, e.to_string())
        })?;
        let rendered = t0.elapsed();
        let frame = renderer.frame(&render, &req.scenario, seed, scene.seed, n);
        publisher.put(&frame);
        tracing::debug!(
            seq = n,
            render_ms = rendered.as_secs_f64() * 1e3,
            carried_nodes = render.carried_nodes,
            carried_pixels = render.carried_pixels,
            carried_light = render.carried_light,
            carried_hits = render.carried_hits,
            published_ms = t0.elapsed().as_secs_f64() * 1e3,
            "captured"
        );
        Ok(frame)
    })
    .await?;
    Ok(())
}

/// Asks the arm for the current scene (blocking; called from the request handler).
fn fetch_scene(session: &zenoh::Session, key: &str, timeout: Duration) -> Result<SceneState, ErrorReply> {
    let req = SceneRequest { schema: SCHEMA_VERSION, header: Header::new(0, "world") };
    let bytes = encode(&req).map_err(|e| ErrorReply::new(ErrorKind::Internal, e.to_string()))?;
    let replies = session
        .get(key)
        .payload(bytes)
        .timeout(timeout)
        .wait()
        .map_err(|e| ErrorReply::new(ErrorKind::Internal, format!("scene query: {e}")))?;
    let reply = replies.recv_timeout(timeout + Duration::from_millis(200)).ok().flatten();
    let reply = reply.ok_or_else(|| {
        ErrorReply::new(ErrorKind::NotReady, format!("no scene from {key}: is the arm node running?"))
    })?;
    match reply.result() {
        Ok(s) => decode::<SceneState>(&s.payload().to_bytes())
            .map_err(|e| ErrorReply::new(ErrorKind::Internal, e.to_string())),
        Err(e) => {
            let msg = decode::<ErrorReply>(&e.payload().to_bytes()).map(|r| r.message).unwrap_or_default();
            Err(ErrorReply::new(ErrorKind::NotReady, format!("the arm has no scene: {msg}")))
        }
    }
}
