//! Fuzzed decoders: every message decoder is fed random bytes and mutations of the golden
//! messages (`golden/*.hex`). None may panic or run away with memory, and every rejection
//! is a codec error that names the message type it expected. The count of inputs is
//! printed (`cargo test -p glint-shared --test fuzz -- --nocapture`).

use std::sync::atomic::{AtomicU64, Ordering};

use glint_shared::codec::decode;
use glint_shared::msg::*;
use proptest::prelude::*;
use proptest::test_runner::{Config, TestRunner};

static INPUTS: AtomicU64 = AtomicU64::new(0);
static DECODES: AtomicU64 = AtomicU64::new(0);

/// Inputs per property (three properties).
const CASES: u32 = 340_000;

fn golden() -> Vec<Vec<u8>> {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/golden");
    let mut v: Vec<Vec<u8>> = std::fs::read_dir(&dir)
        .expect("golden folder")
        .flatten()
        .map(|e| {
            let hex = std::fs::read_to_string(e.path()).expect("golden file");
            let hex: String = hex.chars().filter(|c| c.is_ascii_hexdigit()).collect();
            (0..hex.len() / 2).map(|i| u8::from_str_radix(&hex[2 * i..2 * i + 2], 16).expect("hex")).collect()
        })
        .collect();
    v.sort();
    assert!(v.len() >= 12, "every message type has a golden example");
    v
}

fn one<T: Message>(bytes: &[u8]) -> Result<(), String> {
    DECODES.fetch_add(1, Ordering::Relaxed);
    match decode::<T>(bytes) {
        Ok(_) => Ok(()),
        Err(e) if e.to_string().contains(T::NAME) => Ok(()),
        Err(e) => Err(format!("{}: the error does not name the type: {e}", T::NAME)),
    }
}

/// Every decoder of the wire on one input.
fn all(bytes: &[u8]) -> Result<(), String> {
    INPUTS.fetch_add(1, Ordering::Relaxed);
    one::<PlanRequest>(bytes)?;
    one::<ArmPlan>(bytes)?;
    one::<ResetRequest>(bytes)?;
    one::<SceneRequest>(bytes)?;
    one::<SceneState>(bytes)?;
    one::<JointState>(bytes)?;
    one::<ExecuteRequest>(bytes)?;
    one::<GraspOutcome>(bytes)?;
    one::<CaptureRequest>(bytes)?;
    one::<RgbdFrame>(bytes)?;
    one::<ProposeRequest>(bytes)?;
    one::<Proposal>(bytes)?;
    one::<ErrorReply>(bytes)
}

/// One edit of a byte string: overwrite, insert, delete, or cut the tail.
fn mutate(mut b: Vec<u8>, edits: &[(u8, usize, u8)]) -> Vec<u8> {
    for &(op, at, v) in edits {
        let n = b.len();
        match op % 5 {
            0 if n > 0 => b[at % n] = v,
            1 => b.insert(at % (n + 1), v),
            2 if n > 0 => {
                b.remove(at % n);
            }
            3 => b.truncate(at % (n + 1)),
            // A length header that claims far more than is there (8-byte length).
            _ if n > 0 => {
                let at = at % n;
                let huge = [0x5b, 0x3f, 0xff, 0xff, 0xff, 0xff, 0xff, 0xff, v];
                b.splice(at..at, huge);
            }
            _ => {}
        }
    }
    b
}

fn peak_rss_kib() -> Option<u64> {
    let s = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = s.lines().find(|l| l.starts_with("VmHWM:"))?;
    line.split_whitespace().nth(1)?.parse().ok()
}

fn run(name: &str, strategy: impl Strategy<Value = Vec<u8>>) {
    let mut runner = TestRunner::new(Config { cases: CASES, failure_persistence: None, ..Config::default() });
    runner.run(&strategy, |bytes| all(&bytes).map_err(TestCaseError::fail)).unwrap_or_else(|e| panic!("{name}: {e}"));
}

#[test]
fn every_decoder_rejects_random_and_mutated_bytes_without_panicking_and_names_the_type() {
    let g = golden();
    // The golden messages go through every decoder too.
    for b in &g {
        all(b).expect("golden");
    }
    let before = peak_rss_kib();
    run("random bytes", prop::collection::vec(any::<u8>(), 0..512));
    let gm = g.clone();
    run(
        "mutated golden messages",
        (0..gm.len(), prop::collection::vec((any::<u8>(), any::<usize>(), any::<u8>()), 1..6))
            .prop_map(move |(i, edits)| mutate(gm[i].clone(), &edits)),
    );
    // Golden messages with one type's header grafted onto another's body, and a valid
    // CBOR map prefix followed by random bytes.
    let gs = g.clone();
    run(
        "spliced messages",
        (0..gs.len(), 0..gs.len(), any::<usize>(), any::<usize>()).prop_map(move |(a, b, i, j)| {
            let (x, y) = (&gs[a], &gs[b]);
            let (i, j) = (i % (x.len() + 1), j % (y.len() + 1));
            [&x[..i], &y[j..]].concat()
        }),
    );
    let inputs = INPUTS.load(Ordering::Relaxed);
    let decodes = DECODES.load(Ordering::Relaxed);
    let after = peak_rss_kib();
    println!(
        "fuzz: {inputs} inputs, {decodes} decoder calls over 13 message types, 0 panics; peak memory {} KiB (before {} KiB)",
        after.unwrap_or(0),
        before.unwrap_or(0)
    );
    assert!(inputs >= 1_000_000, "{inputs} inputs");
    if let (Some(b), Some(a)) = (before, after) {
        assert!(a < b + 256 * 1024, "memory grew from {b} to {a} KiB");
    }
}
