//! `[zenoh]`: how the nodes reach each other, and the credentials of access control.

use std::path::Path;

use serde::{Deserialize, Serialize};

use super::ConfigError;

/// How nodes reach each other: every node is a Zenoh client of the cell's router.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ZenohConfig {
    /// The router's endpoint: `glint cell up` and `glint cell router` listen here, nodes connect here.
    pub router: String,
    /// How long a request waits for its reply, ms.
    pub query_timeout_ms: u64,
    /// Must be set to use an endpoint that is not loopback (a multi-machine deployment).
    pub allow_non_loopback: bool,
    /// Other routers this cell's router connects to (other machines' cells joining one
    /// experiment): explicit endpoints, checked like `router`; no scouting.
    pub peers: Vec<String>,
    /// Zenoh's own user/password authentication and access control on the router: one
    /// identity per node, `arm/execute` and `arm/reset` only for the planner and the
    /// runner, the camera publishing only its frames (see `docs/nodes.md`).
    pub access_control: bool,
    /// `user:password` per line, one per identity (camera, perception, planner, arm,
    /// runner, recorder). Empty: `$XDG_CONFIG_HOME/glint/<cell>.credentials` (else
    /// `~/.config/glint/...`), generated with random passwords on first use. Keep it
    /// outside the repository.
    pub credentials: String,
    /// The identity this process's sessions use (set per node; `runner` for the command
    /// line's clients). Not read from the file.
    #[serde(skip)]
    pub identity: Option<String>,
    /// The credentials file in use and its entries, once loaded ([`CellConfig::resolve_access`]).
    #[serde(skip)]
    pub secrets: Option<(std::path::PathBuf, std::collections::BTreeMap<String, String>)>,
}

impl Default for ZenohConfig {
    fn default() -> Self {
        Self {
            router: "tcp/127.0.0.1:7447".into(),
            query_timeout_ms: 30_000,
            allow_non_loopback: false,
            peers: Vec::new(),
            access_control: false,
            credentials: String::new(),
            identity: None,
            secrets: None,
        }
    }
}

/// Writes a credentials file with a random 128-bit password per identity, readable by
/// its owner only.
pub(crate) fn generate_credentials(path: &Path) -> Result<(), ConfigError> {
    use std::io::Read;
    let p = path.display().to_string();
    let err = |e: std::io::Error| ConfigError::Read { path: p.clone(), reason: e.to_string() };
    if let Some(dir) = path.parent() {
        std::fs::create_dir_all(dir).map_err(err)?;
    }
    let mut random = std::fs::File::open("/dev/urandom").map_err(err)?;
    let mut text = String::from("# Glint cell credentials (user:password), generated; keep outside the repository.\n");
    for id in crate::keys::NodeName::ALL {
        let mut b = [0u8; 16];
        random.read_exact(&mut b).map_err(err)?;
        let hex: String = b.iter().map(|x| format!("{x:02x}")).collect();
        text.push_str(&format!("{id}:{hex}\n"));
    }
    let mut opts = std::fs::OpenOptions::new();
    opts.write(true).create_new(true);
    #[cfg(unix)]
    std::os::unix::fs::OpenOptionsExt::mode(&mut opts, 0o600);
    let mut f = opts.open(path).map_err(err)?;
    std::io::Write::write_all(&mut f, text.as_bytes()).map_err(err)?;
    Ok(())
}
