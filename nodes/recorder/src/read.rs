//! Reading a recording back: the raw CBOR messages in file order, a killed recorder's
//! file up to its last flush.

use std::path::Path;

use crate::RecorderError;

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
    let buf = std::fs::read(file).map_err(|e| RecorderError::Io(format!("reading {}: {e}", file.display())))?;
    let stream = mcap::MessageStream::new_with_options(&buf, mcap::read::Options::IgnoreEndMagic.into())
        .map_err(|e| RecorderError::Mcap(format!("{}: not an MCAP file: {e}", file.display())))?;
    let mut out = Vec::new();
    for m in stream {
        match m {
            Ok(m) if m.channel.message_encoding == "cbor" => {
                out.push(Recorded { key: m.channel.topic.clone(), log_time_ns: m.log_time, data: m.data.into_owned() })
            }
            Ok(_) => {}
            Err(e) => return Ok((out, Some(e.to_string()))),
        }
    }
    Ok((out, None))
}
