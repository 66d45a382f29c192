//! The one codec entry point: CBOR (RFC 8949) via ciborium.
//!
//! Why CBOR: it is an IETF standard with decoders in every language (Python `cbor2`,
//! C `tinycbor`, JavaScript `cbor-x`), it is self-describing (a notebook can decode a
//! sample without our schema file), it has a native byte-string type so images travel
//! without base64, and it is compact. JSON was rejected for images (base64, slow);
//! protobuf/FlatBuffers need generated code and a schema compiler in every client.

use crate::msg::{Message, SCHEMA_VERSION};

/// Problems decoding or encoding a message.
#[derive(Debug, thiserror::Error)]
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

/// Encodes a message.
pub fn encode<T: Message>(msg: &T) -> Result<Vec<u8>, CodecError> {
    let mut out = Vec::with_capacity(256);
    ciborium::into_writer(msg, &mut out).map_err(|e| CodecError::Encode { what: T::NAME, reason: e.to_string() })?;
    Ok(out)
}

#[derive(serde::Deserialize)]
struct Probe {
    schema: Option<u32>,
}

/// Decodes a message, checking its schema version first so that a client of another
/// version gets a clear error instead of a field mismatch.
pub fn decode<T: Message>(bytes: &[u8]) -> Result<T, CodecError> {
    if bytes.is_empty() {
        return Err(CodecError::Empty { expected: T::NAME });
    }
    let malformed = |e: String| CodecError::Malformed { expected: T::NAME, reason: e };
    let probe: Probe = ciborium::from_reader(bytes).map_err(|e| malformed(e.to_string()))?;
    match probe.schema {
        Some(v) if v == SCHEMA_VERSION => {}
        Some(v) => {
            return Err(CodecError::SchemaVersion { expected: T::NAME, got: v, want: SCHEMA_VERSION });
        }
        None => return Err(malformed("no `schema` field".into())),
    }
    ciborium::from_reader(bytes).map_err(|e| malformed(e.to_string()))
}

/// FNV-1a, 64 bits: a checksum of bytes (not a cryptographic hash), the same on every
/// machine and every Rust release.
pub fn fnv1a64(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325, |h, &b| (h ^ b as u64).wrapping_mul(0x0000_0100_0000_01b3))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::msg::*;

    fn plan_request() -> PlanRequest {
        PlanRequest {
            schema: SCHEMA_VERSION,
            header: Header { seq: 3, stamp_ns: 1_700_000_000_000_000_000, frame_id: "world".into() },
            grasp: Grasp { x_m: 0.05, y_m: -0.1, angle_rad: 0.5, z_m: Some(0.02), quality: None, ray_from_m: None },
            start_rad: None,
        }
    }

    #[test]
    fn fnv1a64_is_the_published_function() {
        // The FNV-1a test vectors of its authors (the empty string, "a", "foobar").
        assert_eq!(fnv1a64(b""), 0xcbf2_9ce4_8422_2325);
        assert_eq!(fnv1a64(b"a"), 0xaf63_dc4c_8601_ec8c);
        assert_eq!(fnv1a64(b"foobar"), 0x8594_4171_f739_67e8);
    }

    #[test]
    fn round_trip() {
        let m = plan_request();
        let bytes = encode(&m).expect("encodes");
        let back: PlanRequest = decode(&bytes).expect("decodes");
        assert_eq!(back, m);
    }

    #[test]
    fn empty_truncated_garbage_and_wrong_version_are_named() {
        let bytes = encode(&plan_request()).expect("encodes");
        assert!(matches!(decode::<PlanRequest>(&[]), Err(CodecError::Empty { .. })));
        let e = decode::<PlanRequest>(&bytes[..bytes.len() / 2]).unwrap_err();
        assert!(matches!(e, CodecError::Malformed { .. }), "{e}");
        let e = decode::<PlanRequest>(b"\xff\x00garbage").unwrap_err();
        assert!(e.to_string().contains("PlanRequest"), "{e}");
        let mut old = plan_request();
        old.schema = 99;
        let e = decode::<PlanRequest>(&encode(&old).expect("encodes")).unwrap_err();
        assert!(matches!(e, CodecError::SchemaVersion { got: 99, .. }), "{e}");
        // A valid message of another type is malformed as this type.
        let other = encode(&ErrorReply::new(ErrorKind::Internal, "x")).expect("encodes");
        assert!(matches!(decode::<PlanRequest>(&other), Err(CodecError::Malformed { .. })));
    }
}
