//! The live view: what the recorder derives ([`crate::derive::Deriver::sample`], the same
//! code), served while the cell runs through the `foxglove` crate's own WebSocket server
//! (the Foxglove app, or any client of `foxglove.websocket.v1`, connects to it).
//!
//! Every derived topic is a channel, advertised when its first message arrives. The
//! latest message of each topic (of each latch of a topic, see
//! [`crate::derive::Derived::latch`]) is kept, and a client that subscribes is sent those
//! at once: one that connects mid-trial sees the scene, the calibration, the last frame and
//! the arm's transforms without waiting for them to change.
//!
//! The view lives in the recorder's crate because it is the recorder's derivation put on
//! another sink; it is a node of its own at run time (`glint view`).

use std::collections::{BTreeMap, HashMap};
use std::sync::{Arc, Mutex, PoisonError};

use foxglove::websocket::{ChannelView, Client, ServerListener};
use foxglove::{ChannelBuilder, ChannelId, Context, PartialMetadata, RawChannel, Schema, WebSocketServer};

use glint_shared::config::CellConfig;
use glint_shared::keys::Keys;

use crate::RecorderError;
use crate::derive::{Derived, Deriver};

/// Where the view listens and what it shows.
#[derive(Debug, Clone)]
pub struct ViewOptions {
    /// Checked by the caller against the loopback rule (`ViewConfig::check`).
    pub host: String,
    /// 0: a free port.
    pub port: u16,
    /// One cell, or every cell on the bus (`None`).
    pub cell: Option<String>,
}

/// What a view served over its life.
#[derive(Debug, Clone, Default)]
pub struct ViewSummary {
    /// Bus samples received.
    pub samples: u64,
    /// Messages logged per channel topic (whether or not a client was subscribed).
    pub logged: BTreeMap<String, u64>,
}

/// A channel and its latest messages (per latch: log time and bytes).
struct Latched {
    channel: Arc<RawChannel>,
    latest: BTreeMap<&'static str, (u64, Vec<u8>)>,
}

type Latest = Arc<Mutex<HashMap<ChannelId, Latched>>>;

/// Sends a subscribing client the channel's latest messages.
struct Latch(Latest);

impl ServerListener for Latch {
    fn on_subscribe(&self, client: Client, channel: ChannelView) {
        let (raw, messages) = {
            let map = self.0.lock().unwrap_or_else(PoisonError::into_inner);
            let Some(l) = map.get(&channel.id()) else { return };
            (l.channel.clone(), l.latest.values().cloned().collect::<Vec<_>>())
        };
        for (t, data) in messages {
            raw.log_with_meta_to_sink(&data, PartialMetadata { log_time: Some(t) }, client.sink_id());
        }
    }
}

/// The channels of one server, created as their topics first appear.
struct Channels {
    ctx: Arc<Context>,
    by_topic: HashMap<String, Arc<RawChannel>>,
    latest: Latest,
    summary: ViewSummary,
}

impl Channels {
    fn log(&mut self, d: Derived, time_ns: u64) -> Result<(), RecorderError> {
        let channel = match self.by_topic.get(&d.topic) {
            Some(c) => c.clone(),
            None => {
                let c = ChannelBuilder::new(d.topic.clone())
                    .message_encoding(d.message_encoding.clone())
                    .schema(Schema::new(d.schema_name.clone(), d.schema_encoding.clone(), d.schema_data.clone()))
                    .context(&self.ctx)
                    .build_raw()
                    .map_err(|e| RecorderError::Io(format!("view: channel {}: {e}", d.topic)))?;
                self.by_topic.insert(d.topic.clone(), c.clone());
                c
            }
        };
        channel.log_with_meta(&d.data, PartialMetadata { log_time: Some(time_ns) });
        *self.summary.logged.entry(d.topic).or_default() += 1;
        let mut map = self.latest.lock().unwrap_or_else(PoisonError::into_inner);
        let l = map.entry(channel.id()).or_insert_with(|| Latched { channel, latest: BTreeMap::new() });
        l.latest.insert(d.latch, (time_ns, d.data));
        Ok(())
    }
}

/// A running view: its server, its bus subscription and the thread that derives.
#[derive(Debug)]
pub struct View {
    port: u16,
    server: foxglove::WebSocketServerHandle,
    subscriber: zenoh::pubsub::Subscriber<()>,
    worker: std::thread::JoinHandle<Result<ViewSummary, RecorderError>>,
}

impl View {
    /// Starts the server on `opts.host:opts.port` and serves every message of the cell (or
    /// of every cell) from then on.
    pub async fn start(session: &zenoh::Session, cfg: &CellConfig, opts: &ViewOptions) -> Result<Self, RecorderError> {
        let ctx = Context::new();
        let latest: Latest = Arc::default();
        let server = WebSocketServer::new()
            .name(format!("glint view ({})", opts.cell.as_deref().unwrap_or("every cell")))
            .bind(opts.host.clone(), opts.port)
            .context(&ctx)
            .listener(Arc::new(Latch(latest.clone())))
            .start()
            .await
            .map_err(|e| RecorderError::Io(format!("view: cannot serve on {}:{}: {e}", opts.host, opts.port)))?;
        let port = server.port();
        let (tx, rx) = std::sync::mpsc::channel::<(String, Vec<u8>, u64)>();
        let deriver = Deriver::new(cfg);
        let mut channels = Channels { ctx, by_topic: HashMap::new(), latest, summary: ViewSummary::default() };
        let worker = std::thread::spawn(move || -> Result<ViewSummary, RecorderError> {
            let mut last_ns = 0;
            while let Ok((key, payload, t)) = rx.recv() {
                // Log times never go backwards (the recorder's rule).
                last_ns = t.max(last_ns);
                channels.summary.samples += 1;
                for d in deriver.sample(&key, &payload, last_ns) {
                    // A channel the server refuses is left out; the others go on.
                    if let Err(e) = channels.log(d, last_ns) {
                        tracing::warn!(error = %e, "view: a message left out");
                    }
                }
            }
            Ok(channels.summary)
        });
        let pattern = match &opts.cell {
            Some(c) => Keys::new(c).everything(),
            None => "glint/**".to_string(),
        };
        let subscriber = session
            .declare_subscriber(pattern)
            .callback(move |s| {
                let key = s.key_expr().as_str().to_string();
                let _ = tx.send((key, s.payload().to_bytes().into_owned(), crate::now_ns()));
            })
            .await
            .map_err(|e| RecorderError::Bus(e.to_string()))?;
        Ok(Self { port, server, subscriber, worker })
    }

    /// The port the server listens on.
    pub fn port(&self) -> u16 {
        self.port
    }

    /// Stops serving: the bus subscription first, then what was received is logged, then
    /// the server closes its connections.
    pub async fn stop(self) -> Result<ViewSummary, RecorderError> {
        // Undeclaring drops the callback and with it the channel's only sender.
        let _ = self.subscriber.undeclare().await;
        let worker = self.worker;
        let summary = tokio::task::spawn_blocking(move || worker.join())
            .await
            .map_err(|e| RecorderError::Io(e.to_string()))?
            .map_err(|_| RecorderError::Io("the view's thread panicked".into()))??;
        self.server.stop().wait().await;
        Ok(summary)
    }
}
