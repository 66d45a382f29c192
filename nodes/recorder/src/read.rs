//! Reading a recording back, streamed (a file of any size in bounded memory): the raw
//! CBOR messages in file order, exactly as they crossed the bus, a killed recorder's file
//! up to its last flush.
//!
//! The recorder stores each frame's pixels once ([`crate::sink`]): a frame's raw message
//! comes with empty buffers and its pixels follow in the Foxglove colour and depth images
//! of the same log time; a `perception/propose` trace names its request's frame by
//! sequence number. [`Reader`] puts both back (and checks the request's checksum), so what
//! it yields is the bus's bytes. Recordings made before this carry full messages and read
//! as they are.

use std::collections::{HashMap, VecDeque};
use std::fs::File;
use std::io::{Read, Seek};
use std::path::{Path, PathBuf};

use foxglove::Decode;
use foxglove::messages as fx;
use mcap::records::Record;
use mcap::sans_io::linear_reader::{LinearReadEvent, LinearReader, LinearReaderOptions};

use glint_shared::codec::{decode, encode, fnv1a64};
use glint_shared::msg::{ProposeRequest, QueryTrace, RgbdFrame};

use crate::RecorderError;
use crate::sink::FRAMES_KEPT;
use crate::topics::{Kind, classify};

/// One raw message of a recording.
#[derive(Debug, Clone)]
pub struct Recorded {
    pub key: String,
    pub log_time_ns: u64,
    pub data: Vec<u8>,
}

/// The raw (CBOR) messages of `file` in file order, and why reading stopped early (a
/// recorder killed mid-chunk), if it did.
pub fn read(file: &Path) -> Result<(Vec<Recorded>, Option<String>), RecorderError> {
    let mut r = Reader::open(file)?;
    let out = r.by_ref().collect::<Result<Vec<_>, _>>()?;
    Ok((out, r.cut))
}

/// A frame whose pixels are still to come: its raw message (decoded) and where it sits.
struct Pending {
    key: String,
    cell: String,
    log_time_ns: u64,
    frame: RgbdFrame,
    rgb: bool,
    depth: bool,
}

/// The raw messages of one file, one at a time.
pub struct Reader {
    path: PathBuf,
    file: File,
    linear: LinearReader,
    /// Channel id: (topic, message encoding, schema name).
    channels: HashMap<u16, (String, String, String)>,
    schemas: HashMap<u16, String>,
    pending: Option<Pending>,
    /// Per cell, the last frames read (for the traces that name them).
    frames: HashMap<String, VecDeque<RgbdFrame>>,
    ready: VecDeque<Recorded>,
    /// Why reading stopped before the file's end, if it did.
    pub cut: Option<String>,
    done: bool,
    restore: bool,
}

impl std::fmt::Debug for Reader {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Reader").field("path", &self.path).field("cut", &self.cut).finish()
    }
}

impl Reader {
    pub fn open(path: &Path) -> Result<Self, RecorderError> {
        let io = |e: std::io::Error| RecorderError::Io(format!("reading {}: {e}", path.display()));
        let mut file = File::open(path).map_err(io)?;
        let mut magic = [0u8; 8];
        let n = (&file).take(8).read(&mut magic).map_err(io)?;
        if n < 8 || magic[..] != *mcap::MAGIC {
            return Err(RecorderError::Mcap(format!("{}: not an MCAP file (no MCAP magic)", path.display())));
        }
        file.rewind().map_err(io)?;
        Ok(Self {
            path: path.to_path_buf(),
            file,
            linear: LinearReader::new_with_options(LinearReaderOptions::default().with_skip_end_magic(true)),
            channels: HashMap::new(),
            schemas: HashMap::new(),
            pending: None,
            frames: HashMap::new(),
            ready: VecDeque::new(),
            cut: None,
            done: false,
            restore: true,
        })
    }

    /// Messages as stored, frames without their pixels and traces naming their frame
    /// (a pass that only needs keys and small messages: no image is decoded).
    pub fn as_stored(self) -> Self {
        Self { restore: false, ..self }
    }

    fn bad(&self, what: String) -> RecorderError {
        RecorderError::Mcap(format!("{}: {what}", self.path.display()))
    }

    /// Reads records until a raw message is ready (or the file ends).
    fn fill(&mut self) -> Result<(), RecorderError> {
        while self.ready.is_empty() && !self.done {
            let Some(event) = self.linear.next_event() else {
                self.done = true;
                break;
            };
            let record = match event {
                Ok(LinearReadEvent::ReadRequest(need)) => {
                    let n = self.file.read(self.linear.insert(need)).map_err(|e| self.bad(e.to_string()))?;
                    self.linear.notify_read(n);
                    continue;
                }
                Ok(LinearReadEvent::Record { opcode, data }) => {
                    mcap::parse_record(opcode, data).map(Record::into_owned)
                }
                Err(e) => Err(e),
            };
            match record {
                Ok(r) => self.record(r)?,
                Err(e) => {
                    // A killed recorder: everything up to its last flush has been read.
                    self.cut = Some(e.to_string());
                    self.done = true;
                }
            }
        }
        if self.done
            && self.ready.is_empty()
            && self.cut.is_none()
            && let Some(p) = self.pending.take()
        {
            let (seq, at) = (p.frame.header.seq, p.log_time_ns);
            return Err(self.bad(format!("frame {seq} at {at} ns: its pixels are not in the file")));
        }
        Ok(())
    }

    fn record(&mut self, r: Record<'static>) -> Result<(), RecorderError> {
        match r {
            Record::Schema { header, .. } => {
                self.schemas.insert(header.id, header.name);
            }
            Record::Channel(c) => {
                let schema = self.schemas.get(&c.schema_id).cloned().unwrap_or_default();
                self.channels.insert(c.id, (c.topic, c.message_encoding, schema));
            }
            Record::Message { header, data } => {
                let Some((topic, encoding, schema)) = self.channels.get(&header.channel_id).cloned() else {
                    return Err(self.bad(format!("a message on unknown channel {}", header.channel_id)));
                };
                if encoding == "cbor" {
                    self.raw(topic, header.log_time, data.into_owned())?;
                } else {
                    self.image(&topic, &schema, header.log_time, &data)?;
                }
            }
            _ => {}
        }
        Ok(())
    }

    fn raw(&mut self, key: String, log_time_ns: u64, data: Vec<u8>) -> Result<(), RecorderError> {
        if let Some(p) = &self.pending {
            return Err(
                self.bad(format!("frame {} at {} ns: its pixels are not beside it", p.frame.header.seq, p.log_time_ns))
            );
        }
        let Some(t) = classify(&key).filter(|_| self.restore) else {
            self.ready.push_back(Recorded { key, log_time_ns, data });
            return Ok(());
        };
        let cell = t.cell.to_string();
        match t.kind {
            Kind::Frame => match decode::<RgbdFrame>(&data) {
                Ok(frame) if frame.rgb.is_empty() && frame.depth_m.is_empty() && frame.intrinsics.width > 0 => {
                    self.pending = Some(Pending { key, cell, log_time_ns, frame, rgb: false, depth: false });
                }
                Ok(frame) => {
                    self.keep(&cell, frame);
                    self.ready.push_back(Recorded { key, log_time_ns, data });
                }
                Err(_) => self.ready.push_back(Recorded { key, log_time_ns, data }),
            },
            Kind::Trace => {
                let data = match decode::<QueryTrace>(&data) {
                    Ok(trace) if trace.frame_ref.is_some() => self.restore_trace(&cell, trace, log_time_ns)?,
                    _ => data,
                };
                self.ready.push_back(Recorded { key, log_time_ns, data });
            }
            _ => self.ready.push_back(Recorded { key, log_time_ns, data }),
        }
        Ok(())
    }

    /// A Foxglove message: the pixels of the pending frame when it is one of its images.
    fn image(&mut self, topic: &str, schema: &str, log_time_ns: u64, data: &[u8]) -> Result<(), RecorderError> {
        let Some(p) = self.pending.as_mut() else { return Ok(()) };
        if log_time_ns != p.log_time_ns {
            return Ok(());
        }
        let (w, h) = (p.frame.intrinsics.width, p.frame.intrinsics.height);
        let at = format!("frame {} at {log_time_ns} ns", p.frame.header.seq);
        let bad = |what: String| RecorderError::Mcap(format!("{at}: {what}"));
        if topic == format!("/{}/camera/color", p.cell) {
            p.frame.rgb = match schema {
                "foxglove.CompressedImage" => {
                    let m = fx::CompressedImage::decode(data).map_err(|e| bad(format!("colour image: {e}")))?;
                    let img = image::load_from_memory_with_format(&m.data, image::ImageFormat::Png)
                        .map_err(|e| bad(format!("colour PNG: {e}")))?;
                    img.to_rgb8().into_raw()
                }
                _ => fx::RawImage::decode(data).map_err(|e| bad(format!("colour image: {e}")))?.data.to_vec(),
            };
            p.rgb = true;
        } else if topic == format!("/{}/camera/depth", p.cell) {
            p.frame.depth_m = fx::RawImage::decode(data).map_err(|e| bad(format!("depth image: {e}")))?.data.to_vec();
            p.depth = true;
        }
        if p.rgb && p.depth {
            let p = self.pending.take().ok_or_else(|| bad("no frame".into()))?;
            p.frame.validate().map_err(|e| bad(format!("its images: {e} ({w}x{h})")))?;
            let data = encode(&p.frame).map_err(|e| bad(e.to_string()))?;
            self.keep(&p.cell, p.frame);
            self.ready.push_back(Recorded { key: p.key, log_time_ns: p.log_time_ns, data });
        }
        Ok(())
    }

    fn keep(&mut self, cell: &str, frame: RgbdFrame) {
        let f = self.frames.entry(cell.to_string()).or_default();
        f.push_back(frame);
        if f.len() > FRAMES_KEPT {
            f.pop_front();
        }
    }

    /// A propose trace that names its frame: the request's bytes as they crossed the bus.
    fn restore_trace(&self, cell: &str, mut t: QueryTrace, at_ns: u64) -> Result<Vec<u8>, RecorderError> {
        let r = t.frame_ref.take().ok_or_else(|| self.bad("no frame reference".into()))?;
        let what = format!("the propose trace at {at_ns} ns");
        let frame = self
            .frames
            .get(cell)
            .and_then(|f| f.iter().rev().find(|f| f.header.seq == r.seq))
            .ok_or_else(|| self.bad(format!("{what} names frame {}, not in the file before it", r.seq)))?;
        let mut req = decode::<ProposeRequest>(&t.request).map_err(|e| self.bad(format!("{what}: {e}")))?;
        req.frame = frame.clone();
        t.request = encode(&req).map_err(|e| self.bad(e.to_string()))?;
        if fnv1a64(&t.request) != r.request_fnv {
            return Err(self.bad(format!("{what}: its request with frame {} put back differs from the bus's", r.seq)));
        }
        encode(&t).map_err(|e| self.bad(e.to_string()))
    }
}

impl Iterator for Reader {
    type Item = Result<Recorded, RecorderError>;

    fn next(&mut self) -> Option<Self::Item> {
        if let Err(e) = self.fill() {
            self.done = true;
            self.ready.clear();
            return Some(Err(e));
        }
        self.ready.pop_front().map(Ok)
    }
}
