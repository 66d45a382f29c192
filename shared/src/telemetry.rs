//! What a node publishes besides its replies, so that a recorder sees the whole run and
//! can prove it missed nothing:
//! - [`Topic`]: a publisher that counts what it sent, per key;
//! - [`NodeBus`]: a node's counts, answered on `glint/<cell>/stats/<node>`
//!   ([`PublishStats`]), and its log lines, published on `glint/<cell>/log/<node>`;
//! - [`BusLogLayer`]: the `tracing` layer that routes a node's events (those inside its
//!   `node` span, with fields `cell` and `node`) to that node's log topic;
//! - query traces: [`crate::bus::serve_traced`] publishes every query a node answered on a
//!   [`Topic`] (its [`crate::bus::TraceSink`]).

use std::collections::{BTreeMap, HashMap};
use std::sync::{Arc, Mutex, OnceLock};

use tracing::field::{Field, Visit};
use tracing_subscriber::layer::Context;
use tracing_subscriber::registry::LookupSpan;
use zenoh::Session;

use crate::bus::{BusError, TraceSink};
use crate::codec::encode;
use crate::keys::{Keys, NodeName};
use crate::msg::{Header, LogLevel, LogLine, Message, PublishStats, QueryTrace, SCHEMA_VERSION, StatsRequest};

/// Messages published per key by one node since it started.
#[derive(Debug, Clone, Default)]
pub struct Counts(Arc<Mutex<BTreeMap<String, u64>>>);

impl Counts {
    fn add(&self, key: &str) {
        if let Ok(mut m) = self.0.lock() {
            *m.entry(key.to_string()).or_default() += 1;
        }
    }

    pub fn snapshot(&self) -> BTreeMap<String, u64> {
        self.0.lock().map(|m| m.clone()).unwrap_or_default()
    }
}

/// A publisher on one key whose successful puts are counted in its node's [`Counts`].
#[derive(Debug)]
pub struct Topic {
    publisher: zenoh::pubsub::Publisher<'static>,
    key: String,
    counts: Counts,
}

impl TraceSink for Topic {
    fn put_trace(&self, t: &QueryTrace) -> impl std::future::Future<Output = Result<(), BusError>> + Send {
        self.put_async(t)
    }
}

impl Topic {
    pub async fn declare(session: &Session, key: String, counts: &Counts) -> Result<Self, BusError> {
        // Block, not drop, when a subscriber's queue is full: a recorder must see every
        // message (a slow recorder slows the cell instead of losing data).
        let publisher = session
            .declare_publisher(key.clone())
            .congestion_control(zenoh::qos::CongestionControl::Block)
            .await
            .map_err(|e| BusError::Zenoh(e.to_string()))?;
        Ok(Self { publisher, key, counts: counts.clone() })
    }

    pub fn key(&self) -> &str {
        &self.key
    }

    /// Publishes `msg` from a blocking context (a request handler). A failure is logged,
    /// never fatal: topics are for recorders, replies carry the results.
    pub fn put<T: Message>(&self, msg: &T) {
        match encode(msg) {
            Ok(bytes) => self.put_bytes(bytes),
            Err(e) => tracing::warn!(error = %e, what = T::NAME, "cannot encode for publishing"),
        }
    }

    /// Like [`Topic::put`] for bytes already encoded.
    pub fn put_bytes(&self, bytes: Vec<u8>) {
        use zenoh::Wait;
        match self.publisher.put(bytes).wait() {
            Ok(()) => self.counts.add(&self.key),
            Err(e) => tracing::warn!(error = %e, key = %self.key, "publish failed"),
        }
    }

    /// [`Topic::put`] from async code.
    pub async fn put_async<T: Message>(&self, msg: &T) -> Result<(), BusError> {
        let bytes = encode(msg)?;
        self.publisher.put(bytes).await.map_err(|e| BusError::Zenoh(e.to_string()))?;
        self.counts.add(&self.key);
        Ok(())
    }
}

/// Log lines waiting to be published, per (cell, node), filled by [`BusLogLayer`].
type Routes = HashMap<(String, String), (u64, tokio::sync::mpsc::Sender<LogLine>)>;

fn routes() -> &'static Mutex<Routes> {
    static ROUTES: OnceLock<Mutex<Routes>> = OnceLock::new();
    ROUTES.get_or_init(|| Mutex::new(HashMap::new()))
}

/// Log lines a node may have waiting before the oldest new ones are dropped.
const LOG_QUEUE: usize = 1024;

/// A node's side of the bus beyond its queryables: its publication counts (answered on
/// `glint/<cell>/stats/<node>`) and its log topic. Dropping it stops routing the node's
/// log lines.
#[derive(Debug)]
pub struct NodeBus {
    session: Session,
    route: (String, String),
    generation: u64,
    /// `glint/<cell>/stats/<node>` and the node's name.
    stats: (String, NodeName),
    pub counts: Counts,
}

impl NodeBus {
    /// Declares the node's stats queryable and starts publishing its log lines.
    pub async fn start(session: &Session, keys: &Keys, node: NodeName) -> Result<Self, BusError> {
        let counts = Counts::default();
        let log = Topic::declare(session, keys.log(node), &counts).await?;
        let (tx, mut rx) = tokio::sync::mpsc::channel::<LogLine>(LOG_QUEUE);
        tokio::spawn(async move {
            while let Some(line) = rx.recv().await {
                if log.put_async(&line).await.is_err() {
                    break;
                }
            }
        });
        static GENERATION: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);
        let generation = GENERATION.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        let route = (keys.cell().to_string(), node.as_str().to_string());
        if let Ok(mut r) = routes().lock() {
            r.insert(route.clone(), (generation, tx));
        }
        let (s, key, c) = (session.clone(), keys.stats(node), counts.clone());
        tokio::spawn(async move {
            let served = crate::bus::serve(&s, &key, |_: StatsRequest| Ok(stats_of(node, &c))).await;
            if let Err(e) = served {
                tracing::warn!(error = %e, "stats queryable stopped");
            }
        });
        Ok(Self { session: session.clone(), route, generation, stats: (keys.stats(node), node), counts })
    }

    /// Publishes the node's final counts on its stats key, for a recorder to take when
    /// the node leaves before the recorder's last stats query (a runner that finishes
    /// first). Call it after the node's last publication.
    pub async fn finish(&self) -> Result<(), BusError> {
        let bytes = crate::codec::encode(&stats_of(self.stats.1, &self.counts))?;
        self.session.put(&self.stats.0, bytes).await.map_err(|e| BusError::Zenoh(e.to_string()))
    }

    /// A counted publisher on `key`.
    pub async fn topic(&self, key: String) -> Result<Topic, BusError> {
        Topic::declare(&self.session, key, &self.counts).await
    }
}

/// A node's counts as its stats queryable answers them.
fn stats_of(node: NodeName, c: &Counts) -> PublishStats {
    PublishStats {
        schema: SCHEMA_VERSION,
        header: Header::new(0, ""),
        node: node.as_str().to_string(),
        published: c.snapshot(),
    }
}

impl Drop for NodeBus {
    fn drop(&mut self) {
        if let Ok(mut r) = routes().lock()
            && r.get(&self.route).is_some_and(|(g, _)| *g == self.generation)
        {
            r.remove(&self.route);
        }
    }
}

/// The (cell, node) of a `node` span, kept in the span's extensions.
#[derive(Debug, Clone, Default)]
struct NodeTag {
    cell: String,
    node: String,
}

impl Visit for NodeTag {
    fn record_str(&mut self, field: &Field, value: &str) {
        self.record(field, value.to_string());
    }
    fn record_debug(&mut self, field: &Field, value: &dyn std::fmt::Debug) {
        self.record(field, format!("{value:?}"));
    }
}

impl NodeTag {
    fn record(&mut self, field: &Field, value: String) {
        match field.name() {
            "cell" => self.cell = value,
            "node" => self.node = value,
            _ => {}
        }
    }
}

/// The text of an event: its message, then `name=value` for every other field.
#[derive(Debug, Default)]
struct Text(String, String);

impl Visit for Text {
    fn record_debug(&mut self, field: &Field, value: &dyn std::fmt::Debug) {
        if field.name() == "message" {
            self.0 = format!("{value:?}");
        } else {
            self.1.push_str(&format!(" {}={value:?}", field.name()));
        }
    }
    fn record_str(&mut self, field: &Field, value: &str) {
        if field.name() == "message" {
            self.0 = value.to_string();
        } else {
            self.1.push_str(&format!(" {}={value}", field.name()));
        }
    }
}

/// Routes the events of Glint's own crates (target `glint*`) emitted inside a node's
/// span to that node's log topic. Events outside any node span stay local.
#[derive(Debug, Default)]
pub struct BusLogLayer;

impl<S> tracing_subscriber::Layer<S> for BusLogLayer
where
    S: tracing::Subscriber + for<'a> LookupSpan<'a>,
{
    fn on_new_span(&self, attrs: &tracing::span::Attributes<'_>, id: &tracing::span::Id, ctx: Context<'_, S>) {
        if attrs.metadata().name() != "node" {
            return;
        }
        let mut tag = NodeTag::default();
        attrs.record(&mut tag);
        if let Some(span) = ctx.span(id)
            && !tag.node.is_empty()
        {
            span.extensions_mut().insert(tag);
        }
    }

    fn on_event(&self, event: &tracing::Event<'_>, ctx: Context<'_, S>) {
        let meta = event.metadata();
        if !meta.target().starts_with("glint") {
            return;
        }
        let Some(scope) = ctx.event_scope(event) else { return };
        let Some(tag) = scope.into_iter().find_map(|s| s.extensions().get::<NodeTag>().cloned()) else { return };
        let Some(tx) = routes().lock().ok().and_then(|r| r.get(&(tag.cell, tag.node)).map(|(_, tx)| tx.clone())) else {
            return;
        };
        let mut text = Text::default();
        event.record(&mut text);
        let level = match *meta.level() {
            tracing::Level::TRACE => LogLevel::Trace,
            tracing::Level::DEBUG => LogLevel::Debug,
            tracing::Level::INFO => LogLevel::Info,
            tracing::Level::WARN => LogLevel::Warn,
            tracing::Level::ERROR => LogLevel::Error,
        };
        let line = LogLine {
            schema: SCHEMA_VERSION,
            header: Header::new(0, ""),
            level,
            target: meta.target().to_string(),
            message: format!("{}{}", text.0, text.1),
            file: meta.file().unwrap_or_default().to_string(),
            line: meta.line().unwrap_or(0),
        };
        // A full queue drops the line rather than block the node.
        let _ = tx.try_send(line);
    }
}
