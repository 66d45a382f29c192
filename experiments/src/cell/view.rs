//! `glint view`: the cell (or every cell) live in Foxglove, the view node
//! (`glint_recorder::view`) on its own client session of the cell's router.

use anyhow::Context;

use glint_recorder::view::{View, ViewOptions, ViewSummary};
use glint_shared::bus;
use glint_shared::config::CellConfig;

use crate::cell::CONNECT_WAIT;

/// `glint view`'s arguments (each overrides `cell.toml`'s `[view]`).
#[derive(Debug, clap::Args)]
pub struct ViewArgs {
    /// Every cell on the bus instead of this one.
    #[arg(long)]
    pub all_cells: bool,
    /// The address to listen on (default: view.host, 127.0.0.1).
    #[arg(long)]
    pub host: Option<String>,
    /// The port (default: view.port, 8765, Foxglove's own); 0 picks a free one.
    #[arg(long)]
    pub port: Option<u16>,
    /// Listen on an address that is not loopback (anyone who reaches it sees the cell).
    #[arg(long)]
    pub allow_non_loopback: bool,
}

/// Serves the view until `stop` completes; prints where it listens (the line a script
/// waits for) and, at the end, what it served.
pub async fn view(
    cfg: &CellConfig,
    a: &ViewArgs,
    stop: impl std::future::Future<Output = ()>,
) -> anyhow::Result<ViewSummary> {
    let mut v = cfg.view.clone();
    v.host = a.host.clone().unwrap_or(v.host);
    v.port = a.port.unwrap_or(v.port);
    v.allow_non_loopback |= a.allow_non_loopback;
    v.check()?;
    let mut z = cfg.zenoh.clone();
    // An observer with the recorder's rights (and its credentials under access control).
    z.identity = Some(glint_shared::keys::NodeName::Recorder.as_str().to_string());
    let session = bus::open_client(&z, CONNECT_WAIT).await.context("view")?;
    let cell = (!a.all_cells).then(|| cfg.cell.id.clone());
    let opts = ViewOptions { host: v.host.clone(), port: v.port, cell: cell.clone() };
    let view = View::start(&session, cfg, &opts).await?;
    let host = if v.host.contains(':') { format!("[{}]", v.host) } else { v.host.clone() };
    println!(
        "viewing {} on ws://{host}:{} (Foxglove: Open connection, Foxglove WebSocket); Ctrl-C to stop",
        cell.as_deref().map_or("every cell".to_string(), |c| format!("cell {c}")),
        view.port()
    );
    stop.await;
    let summary = view.stop().await?;
    let _ = session.close().await;
    let total: u64 = summary.logged.values().sum();
    println!("summary: {} bus messages, {total} messages on {} channels", summary.samples, summary.logged.len());
    Ok(summary)
}
