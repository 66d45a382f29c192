//! The MCAP file: every message's raw CBOR on a channel named by its key (message
//! encoding `cbor`, schemaless, the message type in the channel's metadata), the derived
//! Foxglove channels beside them, zstd chunks, files rolled by size, flushed on demand so
//! that a killed recorder leaves a file readable up to its last flush.
//!
//! Each frame's pixels are stored once: in the Foxglove images (colour as lossless PNG,
//! depth as raw 32-bit floats) written right after the frame's raw message, whose own
//! buffers are left empty; a `perception/propose` trace refers to its request's frame by
//! the frame's sequence number ([`glint_shared::msg::FrameRef`]) when the frame is in the
//! same file, byte for byte. [`crate::read`] puts both back, so every reader of raw
//! messages sees exactly what crossed the bus.

use std::borrow::Cow;
use std::collections::{BTreeMap, HashMap, VecDeque};
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

use glint_shared::config::CellConfig;

use glint_shared::codec::{decode, encode, fnv1a64};
use glint_shared::msg::{FrameRef, ProposeRequest, QueryTrace, RgbdFrame};

use crate::RecorderError;
use crate::derive::Deriver;
use crate::topics::{Kind, classify};

/// Frames per cell a propose trace may refer to (the runner proposes on the frame it
/// just captured; a crop policy's retries on the same one).
pub const FRAMES_KEPT: usize = 4;

/// Channel metadata of `camera/frames`: the frames' pixels are in the Foxglove images.
pub const PIXELS_META: (&str, &str) = ("glint.pixels", "foxglove-images");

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
    /// Per cell, the open file's last frames (whole).
    recent: HashMap<String, VecDeque<RgbdFrame>>,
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
            deriver: Deriver::new(cfg).with_png_colour(true),
            file: None,
            files: Vec::new(),
            written: Written::new(),
            last_log_ns: 0,
            recent: HashMap::new(),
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
                .compression(Some(mcap::Compression::Zstd))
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
        let message = topic.as_ref().map_or("unknown", |t| t.kind.message());
        let mut meta = BTreeMap::from([("glint.message".to_string(), message.to_string())]);
        self.open()?;
        // A frame is decoded once: for its Foxglove images and for storing it once.
        let frame = topic.as_ref().filter(|t| t.kind == Kind::Frame).and_then(|_| decode::<RgbdFrame>(payload).ok());
        let derived = match (&topic, &frame) {
            (Some(t), Some(f)) => self.deriver.frame(t.cell, f, log_ns),
            _ => self.deriver.sample(key, payload, log_ns),
        };
        let stored = match (&topic, frame) {
            (Some(t), Some(f)) => {
                meta.insert(PIXELS_META.0.into(), PIXELS_META.1.into());
                self.frame_once(t.cell, f, payload, derived.len())
            }
            (Some(t), None) if t.kind == Kind::Trace && t.detail == "perception/propose" => {
                self.trace_by_ref(t.cell, payload)
            }
            _ => Cow::Borrowed(payload),
        };
        let open = self.open()?;
        write_one(open, key, 0, "cbor", &meta, &stored, log_ns)?;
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

    /// The raw message of a frame whose pixels go into its Foxglove images (`images`: the
    /// derived messages): the frame with empty buffers, and the frame kept for the traces
    /// that follow.
    fn frame_once<'a>(&mut self, cell: &str, mut f: RgbdFrame, payload: &'a [u8], images: usize) -> Cow<'a, [u8]> {
        if images == 0 || f.rgb.is_empty() || f.depth_m.is_empty() {
            return Cow::Borrowed(payload);
        }
        let (rgb, depth_m) = (std::mem::take(&mut f.rgb), std::mem::take(&mut f.depth_m));
        let Ok(slim) = encode(&f) else { return Cow::Borrowed(payload) };
        let recent = self.recent.entry(cell.to_string()).or_default();
        recent.push_back(RgbdFrame { rgb, depth_m, ..f });
        if recent.len() > FRAMES_KEPT {
            recent.pop_front();
        }
        Cow::Owned(slim)
    }

    /// A propose trace whose request's frame is one of the open file's (equal field for
    /// field, so encoded byte for byte): the trace with that frame's buffers left out and
    /// a [`FrameRef`]; any other as it is.
    fn trace_by_ref<'a>(&self, cell: &str, payload: &'a [u8]) -> Cow<'a, [u8]> {
        let slim = || -> Option<Vec<u8>> {
            let mut t = decode::<QueryTrace>(payload).ok()?;
            let mut req = decode::<ProposeRequest>(&t.request).ok()?;
            let seq = req.frame.header.seq;
            self.recent.get(cell)?.iter().rev().find(|f| f.header.seq == seq).filter(|f| **f == req.frame)?;
            (req.frame.rgb, req.frame.depth_m) = (Vec::new(), Vec::new());
            t.frame_ref = Some(FrameRef { seq, request_fnv: fnv1a64(&t.request) });
            t.request = encode(&req).ok()?;
            encode(&t).ok()
        };
        slim().map_or(Cow::Borrowed(payload), Cow::Owned)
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
        // A trace refers only to frames of its own file.
        self.recent.clear();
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

#[cfg(test)]
mod tests {
    use super::*;
    use glint_shared::geometry::Pose;
    use glint_shared::keys::{Keys, NodeName};
    use glint_shared::msg::{Header, Intrinsics, SCHEMA_VERSION};

    fn frame(seq: u64, shade: u8) -> RgbdFrame {
        let (w, h) = (8u32, 6u32);
        let n = (w * h) as usize;
        RgbdFrame {
            schema: SCHEMA_VERSION,
            header: Header { seq, stamp_ns: 7, frame_id: "camera_optical".into() },
            intrinsics: Intrinsics { width: w, height: h, fx: 10.0, fy: 10.0, cx: 4.0, cy: 3.0 },
            camera_pose: Pose::default(),
            rgb: (0..3 * n).map(|i| (i as u8).wrapping_mul(37).wrapping_add(shade)).collect(),
            depth_m: (0..n).flat_map(|i| (0.5 + i as f32 * 1e-3).to_le_bytes()).collect(),
            scenario: "standard".into(),
            seed: 1,
            scene_seed: 2,
            lux: 500.0,
        }
    }

    fn trace_of(f: &RgbdFrame) -> Vec<u8> {
        let req = ProposeRequest {
            schema: SCHEMA_VERSION,
            header: Header::default(),
            frame: f.clone(),
            method: "fc-gqcnn".into(),
            policy: "argmax".into(),
            seed: 3,
            crop: None,
        };
        let t = QueryTrace {
            schema: SCHEMA_VERSION,
            header: Header::default(),
            key: "glint/c/perception/propose".into(),
            request: encode(&req).expect("request"),
            reply: vec![1, 2, 3],
            error: None,
            handler_ms: 12.5,
            frame_ref: None,
        };
        encode(&t).expect("trace")
    }

    #[test]
    fn each_frame_is_stored_once_and_reads_back_as_the_bus_carried_it() {
        let dir = std::env::temp_dir().join(format!("glint-sink-once-{}", std::process::id()));
        let mut sink = Sink::new(&dir, "t", 1 << 30, &CellConfig::default()).expect("sink");
        let k = Keys::new("c");
        let (f1, f2) = (frame(1, 0), frame(2, 9));
        let propose = k.trace(NodeName::Perception, "propose");
        // A trace of a frame that is in the file, one of a frame that is not (another
        // camera's, same sequence number but other pixels), and a frame on its own.
        let msgs = [
            (k.frames(), encode(&f1).expect("f1")),
            (propose.clone(), trace_of(&f1)),
            (propose.clone(), trace_of(&frame(1, 5))),
            (k.frames(), encode(&f2).expect("f2")),
        ];
        for (i, (key, bytes)) in msgs.iter().enumerate() {
            sink.write(key, bytes, 1_000 + i as u64).expect("write");
        }
        sink.close(&BTreeMap::new()).expect("close");
        let file = &sink.files()[0];
        let (back, cut) = crate::read::read(file).expect("reads");
        assert!(cut.is_none(), "{cut:?}");
        assert_eq!(back.len(), msgs.len());
        for ((key, bytes), r) in msgs.iter().zip(&back) {
            assert_eq!((&r.key, &r.data), (key, bytes), "{key} reads back bit for bit");
        }
        // As stored: the frames without pixels, the first trace by reference, the second whole.
        let stored: Vec<_> =
            crate::read::Reader::open(file).expect("open").as_stored().map(|m| m.expect("m")).collect();
        let f = decode::<RgbdFrame>(&stored[0].data).expect("frame");
        assert!(f.rgb.is_empty() && f.depth_m.is_empty() && f.intrinsics.width == 8);
        let t = decode::<QueryTrace>(&stored[1].data).expect("trace");
        assert_eq!(t.frame_ref.map(|r| r.seq), Some(1));
        // The pixels left out (336 bytes), a reference of a few tens of bytes put in.
        let saved = msgs[1].1.len() - stored[1].data.len();
        assert!(saved + 48 >= f1.rgb.len() + f1.depth_m.len(), "{saved} bytes saved");
        assert_eq!(decode::<QueryTrace>(&stored[2].data).expect("trace").frame_ref, None);
        assert_eq!(stored[2].data, msgs[2].1);
        let _ = std::fs::remove_dir_all(&dir);
    }
}
