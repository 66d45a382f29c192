//! Errors shared by every Glint crate.

use thiserror::Error;

/// Problems with the robot model.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum ModelError {
    #[error("URDF does not parse: {0}")]
    Urdf(String),
    #[error("URDF lacks {0}")]
    Missing(String),
    #[error("URDF chain: {0}")]
    Chain(String),
    #[error("unsupported in the URDF: {0}")]
    Unsupported(String),
    #[error("joint {joint} is not finite")]
    NotFinite { joint: &'static str },
    #[error("joint {joint} = {value:.4} rad is outside its limits [{lower:.4}, {upper:.4}]")]
    OutOfLimits { joint: &'static str, value: f64, lower: f64, upper: f64 },
}

/// Problems decoding or encoding a message.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum CodecError {
    #[error("empty payload (expected a CBOR-encoded {expected})")]
    Empty { expected: &'static str },
    #[error("payload is not a valid CBOR {expected}: {reason}")]
    Malformed { expected: &'static str, reason: String },
    #[error("{expected} has schema version {got}, this build speaks version {want}")]
    SchemaVersion { expected: &'static str, got: u32, want: u32 },
    #[error("could not encode {what}: {reason}")]
    Encode { what: &'static str, reason: String },
}

/// Problems with a cell configuration.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum ConfigError {
    #[error("cannot read config file {path}: {reason}")]
    Read { path: String, reason: String },
    #[error("config {path} does not parse: {reason}")]
    Parse { path: String, reason: String },
    #[error("config value {field} is invalid: {reason}")]
    Invalid { field: String, reason: String },
}

/// Problems opening or using the Zenoh bus.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum BusError {
    #[error(
        "endpoint {endpoint} is not loopback: Glint only listens and connects on tcp/127.0.0.1:<port>, tcp/[::1]:<port> or unix sockets unless allow_non_loopback is set"
    )]
    NotLoopback { endpoint: String },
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
    Remote { key: String, kind: crate::msg::ErrorKind, message: String },
    /// An error reply whose payload is no `ErrorReply` (not a Glint node's).
    #[error("{key} replied with an error Glint cannot read: {message}")]
    Undecodable { key: String, message: String },
    #[error(transparent)]
    Codec(#[from] CodecError),
}
