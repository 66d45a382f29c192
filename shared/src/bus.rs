//! Zenoh setup and request/reply helpers.
//!
//! Topology: each cell has one Zenoh router (started by `glint cell up` or `glint cell router`)
//! listening on `zenoh.router`; every node is a Zenoh *client* of it. Multicast
//! scouting and gossip are off in every session, so nothing is ever sent beyond the
//! configured endpoints; by default those are loopback only, and [`crate::endpoint::check_endpoint`]
//! refuses anything else unless `allow_non_loopback` is set.

use std::time::Duration;

use zenoh::Session;

use crate::codec::{CodecError, decode, encode};
use crate::config::ZenohConfig;
use crate::endpoint::{EndpointError, check_endpoint};
use crate::msg::{ErrorKind, ErrorReply, Message, QueryTrace};

/// Problems opening or using the Zenoh bus.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum BusError {
    #[error(transparent)]
    Endpoint(#[from] EndpointError),
    #[error("zenoh config: {0}")]
    Config(String),
    #[error("zenoh: {0}")]
    Zenoh(String),
    #[error(
        "no Zenoh router answers at {endpoint}: start the cell with `glint cell up` (or only its router with `glint cell router`), or name another with --router"
    )]
    NoRouter { endpoint: String },
    #[error("no reply from {key} within {timeout_ms} ms")]
    Timeout { key: String, timeout_ms: u64 },
    #[error("no reply from {key}: no node serves it (not running, or it left during the request)")]
    NoReply { key: String },
    #[error("{key} replied with an error: {kind:?}: {message}")]
    Remote { key: String, kind: ErrorKind, message: String },
    /// An error reply whose payload is no `ErrorReply` (not a Glint node's).
    #[error("{key} replied with an error Glint cannot read: {message}")]
    Undecodable { key: String, message: String },
    #[error(transparent)]
    Codec(#[from] CodecError),
}

fn insert(cfg: &mut zenoh::Config, key: &str, value: &str) -> Result<(), BusError> {
    cfg.insert_json5(key, value).map_err(|e| BusError::Config(format!("{key} = {value}: {e}")))
}

fn base_config(mode: &str) -> Result<zenoh::Config, BusError> {
    let mut cfg = zenoh::Config::default();
    insert(&mut cfg, "mode", &format!("{mode:?}"))?;
    insert(&mut cfg, "scouting/multicast/enabled", "false")?;
    insert(&mut cfg, "scouting/gossip/enabled", "false")?;
    Ok(cfg)
}

/// Config of the cell router: listens on `router` only, connects to the `peers` routers
/// (other machines' cells) only.
pub fn router_config(z: &ZenohConfig) -> Result<zenoh::Config, BusError> {
    check_endpoint(&z.router, z.allow_non_loopback)?;
    for p in &z.peers {
        check_endpoint(p, z.allow_non_loopback)?;
    }
    let mut cfg = base_config("router")?;
    insert(&mut cfg, "listen/endpoints", &serde_json::json!([z.router]).to_string())?;
    insert(&mut cfg, "connect/endpoints", &serde_json::json!(z.peers).to_string())?;
    if z.access_control {
        let (path, _) = z
            .secrets
            .as_ref()
            .ok_or_else(|| BusError::Config("zenoh.access_control is on but the credentials were not loaded".into()))?;
        insert(&mut cfg, "transport/auth/usrpwd/dictionary_file", &serde_json::json!(path).to_string())?;
        insert(&mut cfg, "access_control", &crate::access::acl().to_string())?;
    }
    Ok(cfg)
}

/// Config of a node: a client of the router that listens nowhere. It waits up to
/// `connect_wait` for the router to come up.
pub fn client_config(z: &ZenohConfig, connect_wait: Duration) -> Result<zenoh::Config, BusError> {
    check_endpoint(&z.router, z.allow_non_loopback)?;
    let mut cfg = base_config("client")?;
    insert(&mut cfg, "listen/endpoints", "[]")?;
    insert(&mut cfg, "connect/endpoints", &serde_json::json!([z.router]).to_string())?;
    insert(&mut cfg, "connect/timeout_ms", &connect_wait.as_millis().to_string())?;
    if z.access_control {
        let user = z.identity.as_deref().unwrap_or("runner");
        let (path, map) = z
            .secrets
            .as_ref()
            .ok_or_else(|| BusError::Config("zenoh.access_control is on but the credentials were not loaded".into()))?;
        let password = map
            .get(user)
            .ok_or_else(|| BusError::Config(format!("{}: no password for the identity {user}", path.display())))?;
        insert(&mut cfg, "transport/auth/usrpwd/user", &serde_json::json!(user).to_string())?;
        insert(&mut cfg, "transport/auth/usrpwd/password", &serde_json::json!(password).to_string())?;
    }
    Ok(cfg)
}

pub async fn open(cfg: zenoh::Config) -> Result<Session, BusError> {
    zenoh::open(cfg).await.map_err(|e| BusError::Zenoh(e.to_string()))
}

/// Opens the cell router session.
pub async fn open_router(z: &ZenohConfig) -> Result<Session, BusError> {
    open(router_config(z)?).await
}

/// Opens a node's client session.
pub async fn open_client(z: &ZenohConfig, connect_wait: Duration) -> Result<Session, BusError> {
    zenoh::open(client_config(z, connect_wait)?).await.map_err(|e| {
        // Zenoh's own text names its source file; say what it means instead.
        if e.to_string().contains("Unable to connect") {
            BusError::NoRouter { endpoint: z.router.clone() }
        } else {
            BusError::Zenoh(e.to_string())
        }
    })
}

/// Sends `req` to the queryable at `key` and decodes the reply: a `Rep` on success, or
/// the [`ErrorReply`] the node sent as [`BusError::Remote`].
pub async fn request<Req: Message, Rep: Message>(
    session: &Session,
    key: &str,
    req: &Req,
    timeout: Duration,
) -> Result<Rep, BusError> {
    request_raw(session, key, encode(req)?, timeout).await
}

/// Like [`request`] with a payload that is already bytes (tests send garbage this way).
pub async fn request_raw<Rep: Message>(
    session: &Session,
    key: &str,
    payload: Vec<u8>,
    timeout: Duration,
) -> Result<Rep, BusError> {
    let replies =
        session.get(key).payload(payload).timeout(timeout).await.map_err(|e| BusError::Zenoh(e.to_string()))?;
    let t0 = std::time::Instant::now();
    let timed_out = || BusError::Timeout { key: key.to_string(), timeout_ms: timeout.as_millis() as u64 };
    // The reply stream also ends early when no queryable serves the key (or it left
    // mid-query): that is not a timeout, and says so.
    let reply = tokio::time::timeout(timeout + Duration::from_millis(500), replies.recv_async())
        .await
        .map_err(|_| timed_out())?
        .map_err(|_| if t0.elapsed() < timeout { BusError::NoReply { key: key.to_string() } } else { timed_out() })?;
    match reply.result() {
        Ok(sample) => Ok(decode::<Rep>(&sample.payload().to_bytes())?),
        Err(err) => {
            let bytes = err.payload().to_bytes();
            match decode::<ErrorReply>(&bytes) {
                Ok(e) => Err(BusError::Remote { key: key.to_string(), kind: e.kind, message: e.message }),
                // Zenoh itself answers a query that ran out of time with an error reply whose
                // payload is "Timeout": that is our timeout, not the node's error.
                Err(_) if &bytes[..] == b"Timeout" => Err(timed_out()),
                Err(_) => Err(BusError::Undecodable {
                    key: key.to_string(),
                    message: String::from_utf8_lossy(&bytes).into_owned(),
                }),
            }
        }
    }
}

/// Serves the queryable at `key` until the session closes: decodes each request as
/// `Req`, runs `handler` on a blocking thread, and replies with the encoded `Rep`, or
/// with an [`ErrorReply`] (via `reply_err`) naming the problem. Undecodable requests
/// and panics inside the handler become error replies; the loop keeps serving.
pub async fn serve<Req, Rep, F>(session: &Session, key: &str, handler: F) -> Result<(), BusError>
where
    Req: Message,
    Rep: Message,
    F: FnMut(Req) -> Result<Rep, ErrorReply>,
{
    serve_traced(session, key, None::<&NoTrace>, handler).await
}

/// [`serve`], also publishing every query answered as a [`crate::msg::QueryTrace`] on
/// `trace` (the request's and reply's bytes as they crossed the bus).
pub async fn serve_traced<Req, Rep, F, T: TraceSink>(
    session: &Session,
    key: &str,
    trace: Option<&T>,
    mut handler: F,
) -> Result<(), BusError>
where
    Req: Message,
    Rep: Message,
    F: FnMut(Req) -> Result<Rep, ErrorReply>,
{
    let queryable = session.declare_queryable(key).await.map_err(|e| BusError::Zenoh(e.to_string()))?;
    tracing::debug!(key, "serving");
    while let Ok(query) = queryable.recv_async().await {
        let t0 = std::time::Instant::now();
        let payload = query.payload().map(|p| p.to_bytes());
        let request: &[u8] = payload.as_deref().unwrap_or_default();
        let result = answer(key, payload.is_some(), request, &mut handler);
        let handler_ms = t0.elapsed().as_secs_f64() * 1e3;
        let (sent, reply, error) = match result {
            Ok(bytes) => {
                // A copy of the reply only when it is traced.
                let kept = trace.map(|_| bytes.clone()).unwrap_or_default();
                (query.reply(query.key_expr().clone(), bytes).await, kept, None)
            }
            Err(err) => {
                tracing::warn!(key, kind = ?err.kind, message = %err.message, "request refused");
                (query.reply_err(encode(&err)?).await, Vec::new(), Some(err))
            }
        };
        if let Err(e) = sent {
            tracing::warn!(key, error = %e, "could not send reply");
        }
        if let Some(t) = trace {
            let rec = QueryTrace {
                schema: crate::msg::SCHEMA_VERSION,
                header: crate::msg::Header::new(0, ""),
                key: key.to_string(),
                request: request.to_vec(),
                reply,
                error,
                handler_ms,
                frame_ref: None,
            };
            if let Err(e) = t.put_trace(&rec).await {
                tracing::warn!(key, error = %e, "could not publish the query trace");
            }
        }
    }
    Ok(())
}

/// Where [`serve_traced`] publishes its query traces (the telemetry's topic,
/// `glint_shared::telemetry::Topic`).
pub trait TraceSink: Sync {
    fn put_trace(&self, t: &QueryTrace) -> impl std::future::Future<Output = Result<(), BusError>> + Send;
}

/// No traces ([`serve`]).
#[derive(Debug, Clone, Copy)]
pub struct NoTrace;

impl TraceSink for NoTrace {
    async fn put_trace(&self, _: &QueryTrace) -> Result<(), BusError> {
        Ok(())
    }
}

/// One request's reply bytes, or the error reply: decoding, then `handler` on a blocking
/// thread with its panics caught.
fn answer<Req, Rep, F>(key: &str, has_payload: bool, request: &[u8], handler: &mut F) -> Result<Vec<u8>, ErrorReply>
where
    Req: Message,
    Rep: Message,
    F: FnMut(Req) -> Result<Rep, ErrorReply>,
{
    use crate::msg::ErrorKind;
    if !has_payload {
        return Err(ErrorReply::new(
            ErrorKind::BadInput,
            format!("empty request to {key}: expected a CBOR {}", Req::NAME),
        ));
    }
    let req = decode::<Req>(request).map_err(|e| {
        let kind = if matches!(e, crate::codec::CodecError::SchemaVersion { .. }) {
            ErrorKind::SchemaVersion
        } else {
            ErrorKind::BadInput
        };
        ErrorReply::new(kind, e.to_string())
    })?;
    let run = std::panic::AssertUnwindSafe(|| handler(req));
    let rep = tokio::task::block_in_place(|| std::panic::catch_unwind(run)).unwrap_or_else(|panic| {
        let what = panic
            .downcast_ref::<&str>()
            .map(|s| s.to_string())
            .or_else(|| panic.downcast_ref::<String>().cloned())
            .unwrap_or_default();
        Err(ErrorReply::new(ErrorKind::Internal, format!("{key} failed internally: {what}")))
    })?;
    encode(&rep).map_err(|e| ErrorReply::new(ErrorKind::Internal, e.to_string()))
}

/// Declares the node's liveliness token; presence lasts as long as the token lives.
pub async fn declare_alive(session: &Session, key: &str) -> Result<zenoh::liveliness::LivelinessToken, BusError> {
    session.liveliness().declare_token(key.to_string()).await.map_err(|e| BusError::Zenoh(e.to_string()))
}

/// Names of the nodes whose liveliness tokens are visible under `glint/<cell>/alive/*`.
pub async fn live_nodes(session: &Session, pattern: &str, timeout: Duration) -> Result<Vec<String>, BusError> {
    let mut out: Vec<String> = live_tokens(session, pattern, timeout)
        .await?
        .iter()
        .map(|k| k.rsplit('/').next().unwrap_or_default().to_string())
        .collect();
    out.sort();
    out.dedup();
    Ok(out)
}

/// The liveliness tokens matching `pattern`, whole keys, sorted.
pub async fn live_tokens(session: &Session, pattern: &str, timeout: Duration) -> Result<Vec<String>, BusError> {
    let replies =
        session.liveliness().get(pattern).timeout(timeout).await.map_err(|e| BusError::Zenoh(e.to_string()))?;
    let mut out = Vec::new();
    while let Ok(r) = replies.recv_async().await {
        if let Ok(s) = r.result() {
            out.push(s.key_expr().as_str().to_string());
        }
    }
    out.sort();
    out.dedup();
    Ok(out)
}
