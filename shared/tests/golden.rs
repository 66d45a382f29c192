//! Golden bytes: pins the wire format (CBOR) of every message type. A change that
//! alters any of these bytes breaks every client in other languages, so it must come
//! with a schema version bump. Regenerate deliberately with `GLINT_BLESS=1`.

use std::path::PathBuf;

use glint_shared::codec::{decode, encode};
use glint_shared::geometry::Pose;
use glint_shared::msg::*;
use glint_shared::scene::{Category, Material, ObjectSpec, SceneObject, Shape};

fn header() -> Header {
    Header { seq: 7, stamp_ns: 1_765_000_000_123_456_789, frame_id: "world".into() }
}

fn grasp() -> Grasp {
    Grasp { x_m: 0.05, y_m: -0.125, angle_rad: 0.75, z_m: Some(0.02), quality: Some(0.5), ray_from_m: None }
}

fn pose() -> Pose {
    Pose { position_m: [0.1, -0.2, 0.015], orientation_xyzw: [0.0, 0.0, 0.5, 0.8660254037844386] }
}

fn plan() -> ArmPlan {
    ArmPlan {
        schema: SCHEMA_VERSION,
        header: header(),
        grasp: grasp(),
        grasp_pose: pose(),
        joint_names: vec!["right_j0".into(), "right_j1".into()],
        steps: vec![
            PlanStep::Gripper { action: GripperAction::Open, force_n: 10.0, speed_mps: 0.08, duration_s: 0.3 },
            PlanStep::Move {
                label: "approach".into(),
                trajectory: JointTrajectory {
                    dt_s: 0.25,
                    points_rad: vec![[0.0, -1.0, 0.0, 2.0, 0.0, 0.5, 3.0], [0.25, -1.0, 0.0, 2.0, 0.0, 0.5, 3.0]],
                },
                guarded: true,
            },
            PlanStep::CheckHold,
        ],
        planning_ms: 1.5,
    }
}

fn object() -> SceneObject {
    SceneObject {
        id: 3,
        spec: ObjectSpec {
            name: "opaque-000-box".into(),
            family: "box".into(),
            shape: Shape::Box { half_extents_m: [0.02, 0.015, 0.04] },
            material: Material {
                category: Category::Opaque,
                color_rgb: [0.5, 0.25, 0.125],
                ior: 1.5,
                roughness: 0.5,
                friction: 0.5,
                pattern: glint_shared::scene::Pattern::Stripes { period_m: 0.01, color_rgb: [1.0, 1.0, 0.0] },
            },
            mass_kg: 0.125,
        },
        pose: pose(),
        in_workspace: true,
    }
}

fn check<T: Message + PartialEq + std::fmt::Debug>(name: &str, msg: &T) {
    let bytes = encode(msg).expect("encodes");
    let back: T = decode(&bytes).expect("decodes");
    assert_eq!(&back, msg, "{name} round trip");
    let hex: String = bytes.iter().map(|b| format!("{b:02x}")).collect();
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/golden").join(format!("{name}.hex"));
    if std::env::var_os("GLINT_BLESS").is_some() {
        std::fs::write(&path, format!("{hex}\n")).expect("write golden file");
        return;
    }
    let want = std::fs::read_to_string(&path)
        .unwrap_or_else(|e| panic!("{}: {e} (run with GLINT_BLESS=1 to create)", path.display()));
    assert_eq!(hex, want.trim(), "{name}: wire format changed; bump SCHEMA_VERSION and re-bless deliberately");
}

#[test]
fn every_message_type_has_pinned_bytes() {
    check(
        "PlanRequest",
        &PlanRequest {
            schema: SCHEMA_VERSION,
            header: header(),
            grasp: grasp(),
            start_rad: Some([0.0, -1.18, 0.0, 2.18, 0.0, 0.57, 3.3161]),
        },
    );
    check("ArmPlan", &plan());
    check(
        "ResetRequest",
        &ResetRequest {
            schema: SCHEMA_VERSION,
            header: header(),
            seed: 42,
            objects: ObjectSelection::FromSet { set: "test-opaque".into(), count: 2 },
        },
    );
    check(
        "ResetRequestNamed",
        &ResetRequest {
            schema: SCHEMA_VERSION,
            header: header(),
            seed: 42,
            objects: ObjectSelection::Named { names: vec!["opaque-000-box".into()] },
        },
    );
    check("SceneRequest", &SceneRequest { schema: SCHEMA_VERSION, header: header() });
    check(
        "SceneState",
        &SceneState {
            schema: SCHEMA_VERSION,
            header: header(),
            seed: 42,
            sim_time_s: 1.25,
            objects: vec![object()],
            links: vec![LinkPose { name: "right_hand".into(), pose: pose() }],
            joints_rad: [0.0, -1.18, 0.0, 2.18, 0.0, 0.57, 3.3161],
            finger_gap_m: 0.0572,
        },
    );
    check(
        "JointState",
        &JointState {
            schema: SCHEMA_VERSION,
            header: header(),
            sim_time_s: 0.5,
            names: vec!["right_j0".into()],
            positions_rad: [0.0; 7],
            finger_gap_m: 0.02,
        },
    );
    check("ExecuteRequest", &ExecuteRequest { schema: SCHEMA_VERSION, header: header(), plan: plan() });
    check(
        "GraspOutcome",
        &GraspOutcome {
            schema: SCHEMA_VERSION,
            header: header(),
            held: true,
            object: Some(3),
            object_name: Some("opaque-000-box".into()),
            removed: true,
            invalid: None,
            guarded: Some(GuardedStop { contact_z_m: 0.0028, stop_z_m: 0.0015, touched: "table".into() }),
            contacts: vec![ContactEvent {
                sim_time_s: 2.5,
                step: "close".into(),
                part: "left_finger".into(),
                other: "opaque-000-box".into(),
            }],
            finger_gap_m: 0.03,
            sim_time_s: 7.5,
            wall_ms: 40.0,
            final_poses: vec![(3, pose())],
        },
    );
    let frame = RgbdFrame {
        schema: SCHEMA_VERSION,
        header: Header { frame_id: "camera_optical".into(), ..header() },
        intrinsics: Intrinsics { width: 2, height: 1, fx: 500.0, fy: 500.0, cx: 0.5, cy: 0.0 },
        camera_pose: pose(),
        rgb: vec![1, 2, 3, 4, 5, 6],
        depth_m: [0.5f32, 0.0].iter().flat_map(|d| d.to_le_bytes()).collect(),
        scenario: "standard".into(),
        seed: 3,
        scene_seed: 4,
        lux: 500.0,
    };
    check(
        "ProposeRequest",
        &ProposeRequest {
            schema: SCHEMA_VERSION,
            header: header(),
            frame,
            method: "fc-gqcnn".into(),
            policy: "argmax".into(),
            seed: 9,
            crop: None,
        },
    );
    check(
        "Proposal",
        &Proposal {
            schema: SCHEMA_VERSION,
            header: header(),
            grasp: Some(grasp()),
            reason: String::new(),
            pixel: [320.5, 240.0],
            image_angle_rad: -0.75,
            depth_m: 0.68,
            quality: 0.875,
            crops_tried: 0,
            score_map: ScoreMapMsg {
                rows: 1,
                cols: 2,
                origin_m: [-0.3, -0.2],
                cell_m: 0.012,
                values: [0.25f32, 0.875].iter().flat_map(|d| d.to_le_bytes()).collect(),
            },
        },
    );
    check(
        "ErrorReply",
        &ErrorReply {
            schema: SCHEMA_VERSION,
            header: header(),
            kind: ErrorKind::OutsideWorkspace,
            message: "grasp outside".into(),
        },
    );
    check("StatsRequest", &StatsRequest { schema: SCHEMA_VERSION, header: header() });
    check(
        "PublishStats",
        &PublishStats {
            schema: SCHEMA_VERSION,
            header: header(),
            node: "arm".into(),
            published: [("glint/cell0/arm/scene".to_string(), 12u64)].into_iter().collect(),
        },
    );
    check(
        "LogLine",
        &LogLine {
            schema: SCHEMA_VERSION,
            header: header(),
            level: LogLevel::Warn,
            target: "glint_planner::node".into(),
            message: "request refused kind=Unreachable".into(),
            file: "nodes/planner/src/node.rs".into(),
            line: 21,
        },
    );
    check(
        "QueryTrace",
        &QueryTrace {
            schema: SCHEMA_VERSION,
            header: header(),
            key: "glint/cell0/planner/plan".into(),
            request: vec![0xa1, 0x61, 0x61, 0x01],
            reply: vec![],
            error: Some(ErrorReply {
                schema: SCHEMA_VERSION,
                header: header(),
                kind: ErrorKind::Unreachable,
                message: "no IK".into(),
            }),
            handler_ms: 0.25,
            frame_ref: None,
        },
    );
    check(
        "AttemptRecord",
        &AttemptRecord {
            schema: SCHEMA_VERSION,
            header: header(),
            experiment: "clutter".into(),
            method: "fc-gqcnn".into(),
            set: "test-opaque".into(),
            lighting: "standard".into(),
            trial: 2,
            attempt: 3,
            seed: 99,
            success: true,
            reason: String::new(),
        },
    );
}
