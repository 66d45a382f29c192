//! `[view]`: where `glint view` serves the Foxglove WebSocket protocol.

use serde::{Deserialize, Serialize};

use super::ConfigError;

/// The live view's server: loopback by default, on Foxglove's own default port.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ViewConfig {
    /// The address the server listens on (an IP address or `localhost`).
    pub host: String,
    /// Its port; 0 picks a free one (printed at start).
    pub port: u16,
    /// Must be set to listen on an address that is not loopback (a viewer on another
    /// machine); the server then accepts anyone who reaches it (no authentication).
    pub allow_non_loopback: bool,
}

/// Foxglove's default port for its WebSocket connections.
pub const FOXGLOVE_PORT: u16 = 8765;

impl Default for ViewConfig {
    fn default() -> Self {
        Self { host: "127.0.0.1".into(), port: FOXGLOVE_PORT, allow_non_loopback: false }
    }
}

impl ViewConfig {
    /// The loopback rule of [`crate::endpoint`], on the server's address.
    pub fn check(&self) -> Result<(), ConfigError> {
        let host = if self.host.contains(':') { format!("[{}]", self.host) } else { self.host.clone() };
        crate::endpoint::check_endpoint(&format!("tcp/{host}:{}", self.port.max(1)), self.allow_non_loopback).map_err(
            |e| {
                let reason = match e {
                    crate::endpoint::EndpointError::NotLoopback(_) => format!(
                        "{} is not loopback: the view listens on 127.0.0.1, ::1 or localhost unless \
                         view.allow_non_loopback (or --allow-non-loopback) is set",
                        self.host
                    ),
                    other => format!("{}: {other}", self.host),
                };
                ConfigError::Invalid { field: "view.host".into(), reason }
            },
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_view_listens_on_loopback_and_foxgloves_port_unless_told_otherwise() {
        let v = ViewConfig::default();
        assert_eq!((v.host.as_str(), v.port, FOXGLOVE_PORT), ("127.0.0.1", 8765, 8765));
        assert!(v.check().is_ok());
        for host in ["localhost", "::1", "127.0.0.2"] {
            assert!(ViewConfig { host: host.into(), ..v.clone() }.check().is_ok(), "{host}");
        }
        // Every other address is refused by name unless allowed explicitly.
        for host in ["0.0.0.0", "192.168.1.20", "::"] {
            let bad = ViewConfig { host: host.into(), ..v.clone() };
            let e = bad.check().expect_err(host).to_string();
            assert!(e.contains("view.host") && e.contains(&format!("{host} is not loopback")), "{e}");
            assert!(e.contains("--allow-non-loopback"), "{e}");
            assert!(ViewConfig { allow_non_loopback: true, ..bad }.check().is_ok(), "{host}");
        }
    }
}
