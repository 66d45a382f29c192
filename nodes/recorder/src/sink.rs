//! The MCAP file: every message's raw CBOR on a channel named by its key (message
//! encoding `cbor`, schemaless, the message type in the channel's metadata), the derived
//! Foxglove channels beside them, files rolled by size, flushed on demand so that a killed
//! recorder leaves a file readable up to its last flush.

use std::collections::{BTreeMap, HashMap};
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

use glint_shared::codec::decode;
use glint_shared::config::CellConfig;
use glint_shared::msg::{ArmPlan, JointState, LogLine, RgbdFrame, SceneState};

use crate::RecorderError;
use crate::derive::{Derived, Deriver};
use crate::topics::{Kind, classify};

/// Messages written, per channel topic, over the recorder's life.
pub type Written = BTreeMap<String, u64>;

/// An MCAP file being written, and the rules for the next one.
#[derive(Debug)]
pub struct Sink {
    dir: PathBuf,
    prefix: String,
    max_bytes: u64,
    deriver: Deriver,
    file: Option<Open>,
    files: Vec<PathBuf>,
    /// Raw messages written per key (derived channels not counted).
    pub written: Written,
    last_log_ns: u64,
}

struct Open {
    writer: mcap::Writer<BufWriter<File>>,
    channels: HashMap<String, (u16, u32)>,
    schemas: HashMap<String, u16>,
    bytes: u64,
}

impl Sink {
    /// Files go to `dir` as `<prefix>-000.mcap`, `<prefix>-001.mcap`, ... of at most about
    /// `max_bytes` each (payload bytes before compression).
    pub fn new(dir: &Path, prefix: &str, max_bytes: u64, cfg: &CellConfig) -> Result<Self, RecorderError> {
        std::fs::create_dir_all(dir).map_err(|e| RecorderError::Io(format!("creating {}: {e}", dir.display())))?;
        Ok(Self {
            dir: dir.to_path_buf(),
            prefix: prefix.to_string(),
            max_bytes: max_bytes.max(1 << 20),
            deriver: Deriver::new(cfg),
            file: None,
            files: Vec::new(),
            written: Written::new(),
            last_log_ns: 0,
        })
    }

    /// Every file written so far, in order.
    pub fn files(&self) -> &[PathBuf] {
        &self.files
    }

    fn open(&mut self) -> Result<&mut Open, RecorderError> {
        if self.file.is_none() {
            let path = self.dir.join(format!("{}-{:03}.mcap", self.prefix, self.files.len()));
            let f = File::create(&path).map_err(|e| RecorderError::Io(format!("creating {}: {e}", path.display())))?;
            let writer = mcap::WriteOptions::new()
                .compression(Some(mcap::Compression::Lz4))
                .profile("glint")
                .library(format!("glint-recorder {}", env!("CARGO_PKG_VERSION")))
                .create(BufWriter::with_capacity(1 << 20, f))
                .map_err(|e| RecorderError::Mcap(format!("{}: {e}", path.display())))?;
            self.files.push(path);
            self.file = Some(Open { writer, channels: HashMap::new(), schemas: HashMap::new(), bytes: 0 });
        }
        self.file.as_mut().ok_or_else(|| RecorderError::Io("no file".into()))
    }

    /// Writes one sample of `key` received at `now_ns` (log times never go backwards).
    /// Returns true when the sample ends an attempt (a flush point).
    pub fn write(&mut self, key: &str, payload: &[u8], now_ns: u64) -> Result<bool, RecorderError> {
        let log_ns = now_ns.max(self.last_log_ns);
        self.last_log_ns = log_ns;
        let topic = classify(key);
        let derived = match &topic {
            Some(t) => self.derive(t.cell, t.kind, t.detail, payload, log_ns),
            None => Vec::new(),
        };
        let message = topic.as_ref().map_or("unknown", |t| t.kind.message());
        let open = self.open()?;
        let meta = BTreeMap::from([("glint.message".to_string(), message.to_string())]);
        write_one(open, key, 0, "cbor", &meta, payload, log_ns)?;
        for d in derived {
            let schema = match open.schemas.get(&d.schema_name) {
                Some(id) => *id,
                None => {
                    let id = open
                        .writer
                        .add_schema(&d.schema_name, &d.schema_encoding, &d.schema_data)
                        .map_err(|e| RecorderError::Mcap(e.to_string()))?;
                    open.schemas.insert(d.schema_name.clone(), id);
                    id
                }
            };
            write_one(open, &d.topic, schema, &d.message_encoding, &BTreeMap::new(), &d.data, log_ns)?;
        }
        *self.written.entry(key.to_string()).or_default() += 1;
        let ends_attempt = matches!(topic.map(|t| t.kind), Some(Kind::Attempt | Kind::Outcome));
        if self.file.as_ref().is_some_and(|f| f.bytes >= self.max_bytes) {
            self.close(&BTreeMap::new())?;
        }
        Ok(ends_attempt)
    }

    fn derive(&self, cell: &str, kind: Kind, detail: &str, payload: &[u8], t: u64) -> Vec<Derived> {
        let d = &self.deriver;
        match kind {
            Kind::Frame => decode::<RgbdFrame>(payload).map(|m| d.frame(cell, &m, t)),
            Kind::Scene => decode::<SceneState>(payload).map(|m| d.scene(cell, &m, t)),
            Kind::Plan => decode::<ArmPlan>(payload).map(|m| d.plan(cell, &m, t)),
            Kind::JointState => decode::<JointState>(payload).map(|m| d.joints(cell, &m, t)),
            Kind::Log => decode::<LogLine>(payload).map(|m| d.log(cell, detail, &m, t)),
            _ => Ok(Vec::new()),
        }
        // A message that does not decode is still recorded raw; nothing to display.
        .unwrap_or_default()
    }

    /// Closes the current chunk and flushes it to the file (readable up to here).
    pub fn flush(&mut self) -> Result<(), RecorderError> {
        if let Some(f) = self.file.as_mut() {
            f.writer.flush().map_err(|e| RecorderError::Mcap(e.to_string()))?;
        }
        Ok(())
    }

    /// Writes `metadata` (if any) and finishes the current file with its summary.
    pub fn close(&mut self, metadata: &BTreeMap<String, BTreeMap<String, String>>) -> Result<(), RecorderError> {
        if metadata.is_empty() && self.file.is_none() {
            return Ok(());
        }
        let open = self.open()?;
        for (name, map) in metadata {
            open.writer
                .write_metadata(&mcap::records::Metadata { name: name.clone(), metadata: map.clone() })
                .map_err(|e| RecorderError::Mcap(e.to_string()))?;
        }
        if let Some(mut f) = self.file.take() {
            f.writer.finish().map_err(|e| RecorderError::Mcap(e.to_string()))?;
        }
        Ok(())
    }
}

impl std::fmt::Debug for Open {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Open").field("channels", &self.channels.len()).field("bytes", &self.bytes).finish()
    }
}

fn write_one(
    open: &mut Open,
    topic: &str,
    schema: u16,
    encoding: &str,
    meta: &BTreeMap<String, String>,
    data: &[u8],
    log_ns: u64,
) -> Result<(), RecorderError> {
    let (id, seq) = match open.channels.get(topic) {
        Some(c) => *c,
        None => {
            let id = open
                .writer
                .add_channel(schema, topic, encoding, meta)
                .map_err(|e| RecorderError::Mcap(e.to_string()))?;
            (id, 0)
        }
    };
    let header = mcap::records::MessageHeader { channel_id: id, sequence: seq, log_time: log_ns, publish_time: log_ns };
    open.writer.write_to_known_channel(&header, data).map_err(|e| RecorderError::Mcap(e.to_string()))?;
    open.channels.insert(topic.to_string(), (id, seq.wrapping_add(1)));
    open.bytes += data.len() as u64;
    Ok(())
}
