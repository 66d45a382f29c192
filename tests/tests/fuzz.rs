//! Fuzzed decoders and request validators: every message decoder is fed random bytes,
//! mutations of the golden messages (`shared/tests/golden/*.hex`) and splices of two; every
//! queryable's request goes through all a node does before real work (decoding, then the
//! node's own validation: camera, perception, planner, arm reset and execute), for those
//! inputs and for structurally valid requests with random fields (NaN, infinities, huge
//! counts, unknown names, buffers of the wrong size). Nothing may panic or run away with
//! memory; every decoding error names the message type, every refusal is a bad-input
//! kind with a message naming the problem. The counts are printed
//! (`cargo test -p glint-tests --test fuzz -- --nocapture`).

use std::sync::OnceLock;
use std::sync::atomic::{AtomicU64, Ordering};

use glint_shared::codec::{decode, encode};
use glint_shared::config::CellConfig;
use glint_shared::msg::*;
use proptest::prelude::*;
use proptest::test_runner::{Config, RngAlgorithm, TestRng, TestRunner};

static INPUTS: AtomicU64 = AtomicU64::new(0);
static DECODES: AtomicU64 = AtomicU64::new(0);
static VALIDATED: AtomicU64 = AtomicU64::new(0);
static REFUSED: AtomicU64 = AtomicU64::new(0);

/// Inputs per property (four properties).
const CASES: u32 = 260_000;

fn golden() -> Vec<Vec<u8>> {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/tests/golden");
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
    assert!(v.len() >= 17, "every message type has a golden example");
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

/// The validating parts of the nodes, built once.
struct Nodes {
    cfg: CellConfig,
    planner: glint_planner::Planner,
    arm: glint_arm::ArmSim,
}

fn nodes() -> &'static Nodes {
    static N: OnceLock<Nodes> = OnceLock::new();
    N.get_or_init(|| {
        let cfg = CellConfig::default();
        let planner = glint_planner::Planner::new(&cfg).expect("planner");
        let arm = glint_arm::ArmSim::new(&cfg, planner.home);
        Nodes { cfg, planner, arm }
    })
}

/// A node's refusal: a bad-input kind (the specific ones included) with a message that
/// says what is wrong.
fn refused(queryable: &str, kind: ErrorKind, message: &str) -> Result<(), String> {
    REFUSED.fetch_add(1, Ordering::Relaxed);
    let bad_input = matches!(kind, ErrorKind::BadInput | ErrorKind::OutsideWorkspace | ErrorKind::SchemaVersion);
    if !bad_input || message.trim().len() < 8 {
        return Err(format!("{queryable}: refusal {kind:?} {message:?} is not a bad-input error naming the problem"));
    }
    Ok(())
}

/// What a node does with `bytes` before real work: decode, then validate.
fn request<T: Message>(
    queryable: &str,
    bytes: &[u8],
    validate: impl Fn(&T) -> Result<(), (ErrorKind, String)>,
) -> Result<(), String> {
    let Ok(req) = decode::<T>(bytes) else { return Ok(()) };
    VALIDATED.fetch_add(1, Ordering::Relaxed);
    match validate(&req) {
        Ok(()) => Ok(()),
        Err((k, m)) => refused(queryable, k, &m),
    }
}

/// Every queryable's request validation on one input.
fn validators(bytes: &[u8]) -> Result<(), String> {
    let n = nodes();
    request::<CaptureRequest>("camera/capture", bytes, |r| {
        glint_camera::node::validate_request(&n.cfg.lighting, r).map_err(|e| (ErrorKind::BadInput, e.to_string()))
    })?;
    request::<ProposeRequest>("perception/propose", bytes, |r| {
        glint_perception::node::validate_request(&n.cfg.workspace, r).map_err(|e| (ErrorKind::BadInput, e.to_string()))
    })?;
    request::<PlanRequest>("planner/plan", bytes, |r| {
        n.planner.validate_request(r).map_err(|e| (e.kind(), e.to_string()))
    })?;
    request::<ResetRequest>("arm/reset", bytes, |r| {
        n.arm.select(r.seed, &r.objects).map(|_| ()).map_err(|e| (e.kind(), e.to_string()))
    })?;
    request::<ExecuteRequest>("arm/execute", bytes, |r| {
        glint_arm::execution::validate_plan(&r.plan).map_err(|e| (e.kind(), e.to_string()))
    })
}

/// Every decoder of the wire on one input, then every request validator.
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
    one::<ErrorReply>(bytes)?;
    one::<StatsRequest>(bytes)?;
    one::<PublishStats>(bytes)?;
    one::<LogLine>(bytes)?;
    one::<QueryTrace>(bytes)?;
    one::<AttemptRecord>(bytes)?;
    validators(bytes)
}

/// A number that is often out of range or not finite.
fn wild() -> impl Strategy<Value = f64> {
    prop_oneof![
        Just(f64::NAN),
        Just(f64::INFINITY),
        Just(f64::NEG_INFINITY),
        Just(0.0),
        Just(-0.0),
        Just(1e300),
        -2.0..2.0f64,
        any::<f64>(),
    ]
}

fn name() -> impl Strategy<Value = String> {
    prop_oneof![
        Just("fc-gqcnn".to_string()),
        Just("rgbd-m".to_string()),
        Just("argmax".to_string()),
        Just("random-crop".to_string()),
        Just("standard".to_string()),
        Just("test-opaque".to_string()),
        Just(String::new()),
        "[a-z-]{0,12}",
    ]
}

fn header() -> Header {
    Header { seq: 1, stamp_ns: 0, frame_id: "world".into() }
}

/// Requests that decode, with random fields: what the validators must sort out.
fn random_request() -> impl Strategy<Value = Vec<u8>> {
    let grasp = || {
        (wild(), wild(), wild(), prop::option::of(wild())).prop_map(|(x, y, a, z)| Grasp {
            x_m: x,
            y_m: y,
            angle_rad: a,
            z_m: z,
            quality: None,
            ray_from_m: None,
        })
    };
    let plan_req = (grasp(), prop::option::of(prop::array::uniform7(wild()))).prop_map(|(grasp, start_rad)| {
        encode(&PlanRequest { schema: SCHEMA_VERSION, header: header(), grasp, start_rad }).expect("encode")
    });
    let reset = (any::<u64>(), name(), any::<u32>(), prop::collection::vec(name(), 0..25)).prop_map(
        |(seed, set, count, names)| {
            let objects = if count % 2 == 0 {
                ObjectSelection::FromSet { set, count: count % 40 }
            } else {
                ObjectSelection::Named { names }
            };
            encode(&ResetRequest { schema: SCHEMA_VERSION, header: header(), seed, objects }).expect("encode")
        },
    );
    let capture = (name(), prop::option::of(any::<u64>())).prop_map(|(scenario, seed)| {
        encode(&CaptureRequest { schema: SCHEMA_VERSION, header: header(), scenario, seed }).expect("encode")
    });
    let step = prop_oneof![
        (wild(), prop::collection::vec(prop::array::uniform7(wild()), 0..6), any::<bool>()).prop_map(
            |(dt_s, points_rad, guarded)| {
                PlanStep::Move { label: "m".into(), trajectory: JointTrajectory { dt_s, points_rad }, guarded }
            }
        ),
        (wild(), wild(), wild()).prop_map(|(force_n, speed_mps, duration_s)| PlanStep::Gripper {
            action: GripperAction::Close,
            force_n,
            speed_mps,
            duration_s,
        }),
        Just(PlanStep::CheckHold),
    ];
    let execute = (grasp(), prop::collection::vec(step, 0..5)).prop_map(|(grasp, steps)| {
        let plan = ArmPlan {
            schema: SCHEMA_VERSION,
            header: header(),
            grasp,
            grasp_pose: glint_shared::geometry::Pose::IDENTITY,
            joint_names: vec![],
            steps,
            planning_ms: 0.0,
        };
        encode(&ExecuteRequest { schema: SCHEMA_VERSION, header: header(), plan }).expect("encode")
    });
    let propose = (
        (1u32..6, 1u32..6, any::<bool>(), any::<bool>()),
        (wild(), wild(), wild(), wild()),
        prop::array::uniform4(wild()),
        prop::collection::vec(wild(), 0..4),
        (name(), name(), any::<u64>()),
        prop::option::of((wild(), wild(), any::<u32>())),
    )
        .prop_map(|((w, h, rgb_ok, depth_ok), (fx, fy, cx, cy), q, depth, (method, policy, seed), crop)| {
            let n = (w * h) as usize;
            let depth_m: Vec<u8> = (0..if depth_ok { n } else { n + 1 })
                .flat_map(|i| (depth.get(i).copied().unwrap_or(0.5) as f32).to_le_bytes())
                .collect();
            let frame = RgbdFrame {
                schema: SCHEMA_VERSION,
                header: header(),
                intrinsics: Intrinsics { width: w, height: h, fx, fy, cx, cy },
                camera_pose: glint_shared::geometry::Pose { position_m: [0.0, 0.0, 0.7], orientation_xyzw: q },
                rgb: vec![0; if rgb_ok { 3 * n } else { 3 * n + 2 }],
                depth_m,
                scenario: "standard".into(),
                seed: 0,
                scene_seed: 0,
                lux: 0.0,
            };
            let crop = crop.map(|(side_m, threshold, max_crops)| CropPolicy { side_m, threshold, max_crops });
            encode(&ProposeRequest { schema: SCHEMA_VERSION, header: header(), frame, method, policy, seed, crop })
                .expect("encode")
        });
    prop_oneof![plan_req, reset, capture, execute, propose]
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

/// `cases` inputs drawn from `strategy` with seed `seed` (each run its own stream), every
/// one through [`all`].
fn run(name: &str, strategy: impl Strategy<Value = Vec<u8>>, cases: u32, seed: u8) {
    let t = std::time::Instant::now();
    let rng = TestRng::from_seed(RngAlgorithm::ChaCha, &[seed; 32]);
    let mut runner = TestRunner::new_with_rng(Config { cases, failure_persistence: None, ..Config::default() }, rng);
    runner.run(&strategy, |bytes| all(&bytes).map_err(TestCaseError::fail)).unwrap_or_else(|e| panic!("{name}: {e}"));
    println!("  {name} (seed {seed}): {cases} inputs in {:.1} s", t.elapsed().as_secs_f64());
}

#[test]
fn every_decoder_and_request_validator_rejects_bad_input_without_panicking_and_names_the_problem() {
    let g = golden();
    // The golden messages go through every decoder too.
    for b in &g {
        all(b).expect("golden");
    }
    let before = peak_rss_kib();
    // Seven runs on two threads, the longest first: the random requests (most of the time:
    // they decode and reach the validators) in four parts of their own seeds.
    let (gm, gs) = (g.clone(), g.clone());
    let job = |i: usize| match i {
        0..=3 => run("random requests", random_request(), CASES / 4, 10 + i as u8),
        4 => run(
            "spliced messages",
            // Golden messages with one type's header grafted onto another's body, and a valid
            // CBOR map prefix followed by random bytes.
            (0..gs.len(), 0..gs.len(), any::<usize>(), any::<usize>()).prop_map(|(a, b, i, j)| {
                let (x, y) = (&gs[a], &gs[b]);
                let (i, j) = (i % (x.len() + 1), j % (y.len() + 1));
                [&x[..i], &y[j..]].concat()
            }),
            CASES,
            4,
        ),
        5 => run(
            "mutated golden messages",
            (0..gm.len(), prop::collection::vec((any::<u8>(), any::<usize>(), any::<u8>()), 1..6))
                .prop_map(|(i, edits)| mutate(gm[i].clone(), &edits)),
            CASES,
            5,
        ),
        _ => run("random bytes", prop::collection::vec(any::<u8>(), 0..512), CASES, 6),
    };
    glint_experiments::work::parallel(7, 2, job);
    let inputs = INPUTS.load(Ordering::Relaxed);
    let decodes = DECODES.load(Ordering::Relaxed);
    let (validated, refusals) = (VALIDATED.load(Ordering::Relaxed), REFUSED.load(Ordering::Relaxed));
    let after = peak_rss_kib();
    println!(
        "fuzz: {inputs} inputs, {decodes} decoder calls over 18 message types, {validated} requests through the 5 \
         queryables' validation ({refusals} refused, each a bad-input error naming the problem), 0 panics; peak \
         memory {} KiB (before {} KiB)",
        after.unwrap_or(0),
        before.unwrap_or(0)
    );
    assert!(inputs >= 1_000_000, "{inputs} inputs");
    assert!(validated >= 250_000, "{validated} requests reached the validators");
    if let (Some(b), Some(a)) = (before, after) {
        assert!(a < b + 256 * 1024, "memory grew from {b} to {a} KiB");
    }
}
