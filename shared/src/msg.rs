//! Every message that crosses the bus. Wire format: CBOR (RFC 8949) maps with the field
//! names below, produced and read by [`crate::codec`]. Every message carries `schema`
//! ([`SCHEMA_VERSION`]) and a [`Header`]. Units are SI and named in the fields.
//! The schema is documented for non-Rust clients in `docs/wire.md`.

use serde::{Deserialize, Serialize};

use crate::geometry::Pose;
use crate::robot::DOF;
use crate::scene::SceneObject;

/// Version of every message schema in this build. Bumped on any incompatible change.
pub const SCHEMA_VERSION: u32 = 1;

/// Sequence, time stamp and frame of a message.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
pub struct Header {
    /// Per-publisher sequence number.
    pub seq: u64,
    /// Nanoseconds since the Unix epoch when the message was made (wall clock).
    pub stamp_ns: u64,
    /// Frame the message's geometry is expressed in ("world" = workspace frame).
    pub frame_id: String,
}

impl Header {
    pub fn new(seq: u64, frame_id: &str) -> Self {
        let stamp_ns = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map(|d| d.as_nanos() as u64)
            .unwrap_or(0);
        Self { seq, stamp_ns, frame_id: frame_id.to_string() }
    }
}

/// Implemented by every top-level message type; gives the codec its name.
pub trait Message: Serialize + serde::de::DeserializeOwned {
    const NAME: &'static str;
    fn schema(&self) -> u32;
}

macro_rules! message {
    ($t:ident, $name:literal) => {
        impl Message for $t {
            const NAME: &'static str = $name;
            fn schema(&self) -> u32 {
                self.schema
            }
        }
    };
}

/// A top-down parallel-jaw grasp in the world (workspace) frame.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Grasp {
    pub x_m: f64,
    pub y_m: f64,
    /// Angle of the finger-closing axis about world z, measured from world x.
    pub angle_rad: f64,
    /// Height of the TCP (the point between the finger tips) above the table; `None`
    /// means unknown: the planner makes a guarded descent that stops on contact.
    pub z_m: Option<f64>,
    /// Quality the proposer gave it, if any (0..1).
    pub quality: Option<f64>,
    /// With `z_m` unknown: the guarded descent follows the line from this world point (the
    /// camera's optical centre) through `(x_m, y_m, 0)`, the gripper pointing down, so an
    /// object is met where the camera saw it ((x, y) is where that ray meets the table: a
    /// colour method's cell). `None`: a vertical descent at (x, y). Omitted on the wire
    /// when `None`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ray_from_m: Option<[f64; 3]>,
}

/// planner/plan request.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PlanRequest {
    pub schema: u32,
    pub header: Header,
    pub grasp: Grasp,
    /// Joint configuration the plan starts from; `None` = the configured home.
    pub start_rad: Option<[f64; DOF]>,
}
message!(PlanRequest, "PlanRequest");

/// A joint trajectory sampled uniformly in time: `points_rad[k]` is the command at
/// `k * dt_s` from the start of the step.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct JointTrajectory {
    pub dt_s: f64,
    pub points_rad: Vec<[f64; DOF]>,
}

impl JointTrajectory {
    pub fn duration_s(&self) -> f64 {
        self.dt_s * self.points_rad.len().saturating_sub(1) as f64
    }
}

/// What the gripper does in a gripper step.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum GripperAction {
    Open,
    Close,
}

/// One step of an arm plan, executed in order.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "snake_case")]
pub enum PlanStep {
    /// Follow a trajectory. `guarded`: stop at the first contact of the gripper.
    Move { label: String, trajectory: JointTrajectory, guarded: bool },
    /// Open or close the fingers with a force limit per finger.
    Gripper { action: GripperAction, force_n: f64, speed_mps: f64, duration_s: f64 },
    /// Judge the grasp here: is an object held between the fingers?
    CheckHold,
}

/// planner/plan reply: the whole attempt, ready to execute.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ArmPlan {
    pub schema: u32,
    pub header: Header,
    pub grasp: Grasp,
    /// The TCP pose at the grasp (for guarded plans: the lowest pose of the descent).
    pub grasp_pose: Pose,
    pub joint_names: Vec<String>,
    pub steps: Vec<PlanStep>,
    /// Planner wall time, ms.
    pub planning_ms: f64,
}
message!(ArmPlan, "ArmPlan");

/// Which objects a reset drops into the workspace.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "snake_case")]
pub enum ObjectSelection {
    /// `count` objects drawn (with the reset's seed) from a named catalogue set.
    FromSet { set: String, count: u32 },
    /// These catalogue objects, by name.
    Named { names: Vec<String> },
}

/// arm/reset request.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ResetRequest {
    pub schema: u32,
    pub header: Header,
    pub seed: u64,
    pub objects: ObjectSelection,
}
message!(ResetRequest, "ResetRequest");

/// arm/scene/get request: asks for the current scene.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SceneRequest {
    pub schema: u32,
    pub header: Header,
}
message!(SceneRequest, "SceneRequest");

/// A named frame's pose (a robot link).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LinkPose {
    pub name: String,
    pub pose: Pose,
}

/// arm/scene topic and the arm/reset reply: everything a renderer needs.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SceneState {
    pub schema: u32,
    pub header: Header,
    /// Seed of the reset that made this scene.
    pub seed: u64,
    /// Simulated seconds since the reset.
    pub sim_time_s: f64,
    pub objects: Vec<SceneObject>,
    pub links: Vec<LinkPose>,
    pub joints_rad: [f64; DOF],
    pub finger_gap_m: f64,
}
message!(SceneState, "SceneState");

impl SceneState {
    /// A scene of just these objects, with no robot in it (renders of single objects,
    /// hand-built test scenes).
    pub fn objects_only(seed: u64, objects: Vec<SceneObject>) -> Self {
        Self {
            schema: SCHEMA_VERSION,
            header: Header::new(0, "world"),
            seed,
            sim_time_s: 0.0,
            objects,
            links: vec![],
            joints_rad: [0.0; DOF],
            finger_gap_m: 0.0,
        }
    }
}

/// arm/joint_states topic.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct JointState {
    pub schema: u32,
    pub header: Header,
    pub sim_time_s: f64,
    pub names: Vec<String>,
    pub positions_rad: [f64; DOF],
    pub finger_gap_m: f64,
}
message!(JointState, "JointState");

/// arm/execute request.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ExecuteRequest {
    pub schema: u32,
    pub header: Header,
    pub plan: ArmPlan,
}
message!(ExecuteRequest, "ExecuteRequest");

/// Where a guarded descent stopped.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GuardedStop {
    /// TCP height when the gripper first touched something, m above the table.
    pub contact_z_m: f64,
    /// TCP height where the arm came to rest.
    pub stop_z_m: f64,
    /// What was touched ("table", an object name, "wall").
    pub touched: String,
}

/// A contact of the gripper during the attempt.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ContactEvent {
    pub sim_time_s: f64,
    pub step: String,
    /// "left_finger", "right_finger", "palm" or an arm link.
    pub part: String,
    pub other: String,
}

/// arm/execute reply and arm/outcome topic: what happened.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GraspOutcome {
    pub schema: u32,
    pub header: Header,
    /// An object was held between the fingers after the lift and the shake.
    pub held: bool,
    /// Instance id and catalogue name of the held object.
    pub object: Option<u32>,
    pub object_name: Option<String>,
    /// The held object was carried out of the workspace and removed from the scene.
    pub removed: bool,
    /// Set when the attempt is invalid rather than failed (see the arm docs).
    pub invalid: Option<String>,
    pub guarded: Option<GuardedStop>,
    /// Gripper contacts, first of each (part, other) pair, in time order.
    pub contacts: Vec<ContactEvent>,
    pub finger_gap_m: f64,
    pub sim_time_s: f64,
    pub wall_ms: f64,
    /// Object poses at the end of the attempt, same order as the scene's objects.
    pub final_poses: Vec<(u32, Pose)>,
}
message!(GraspOutcome, "GraspOutcome");

impl GraspOutcome {
    /// A success: an object held, and nothing made the attempt invalid.
    pub fn succeeded(&self) -> bool {
        self.held && self.invalid.is_none()
    }
}

/// camera/capture request.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CaptureRequest {
    pub schema: u32,
    pub header: Header,
    /// A lighting scenario of the cell config (`standard`, `dim`, `bright`, `extreme`).
    pub scenario: String,
    /// Seed of the sensor noise (and of a moving lamp); `None` = the camera's own count.
    pub seed: Option<u64>,
}
message!(CaptureRequest, "CaptureRequest");

/// Pinhole intrinsics of an image, px.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Intrinsics {
    pub width: u32,
    pub height: u32,
    pub fx: f64,
    pub fy: f64,
    pub cx: f64,
    pub cy: f64,
}

/// camera/capture reply and camera/frames topic: one RGB-D frame.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RgbdFrame {
    pub schema: u32,
    /// `frame_id` is "camera_optical": x right, y down, z forward.
    pub header: Header,
    pub intrinsics: Intrinsics,
    /// World-from-optical-frame pose of the camera.
    pub camera_pose: Pose,
    /// Colour, 8-bit sRGB, row-major, 3 bytes per pixel (R, G, B).
    #[serde(with = "serde_bytes")]
    pub rgb: Vec<u8>,
    /// Depth along the optical axis in metres, little-endian f32, row-major; 0 = no reading.
    #[serde(with = "serde_bytes")]
    pub depth_m: Vec<u8>,
    pub scenario: String,
    /// Seed the frame was rendered with, and the seed of the scene it shows.
    pub seed: u64,
    pub scene_seed: u64,
    /// Illuminance at the workspace centre, lux.
    pub lux: f64,
}
message!(RgbdFrame, "RgbdFrame");

impl RgbdFrame {
    /// Depth values as f32 (metres, 0 = no reading).
    pub fn depth_values(&self) -> Vec<f32> {
        self.depth_m.chunks_exact(4).map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]])).collect()
    }

    /// Checks that the buffers match the intrinsics.
    pub fn validate(&self) -> Result<(), FrameSizeError> {
        let (width, height) = (self.intrinsics.width, self.intrinsics.height);
        let n = width as usize * height as usize;
        for (buffer, bytes, per_pixel) in [("rgb", self.rgb.len(), 3), ("depth_m", self.depth_m.len(), 4)] {
            if bytes != per_pixel * n {
                return Err(FrameSizeError { buffer, bytes, width, height, needs: per_pixel * n });
            }
        }
        Ok(())
    }
}

/// A frame buffer whose size does not match the frame's intrinsics.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[error("{buffer} has {bytes} bytes, {width}x{height} needs {needs}")]
pub struct FrameSizeError {
    pub buffer: &'static str,
    pub bytes: usize,
    pub width: u32,
    pub height: u32,
    pub needs: usize,
}

/// Kinds of error reply; a client can branch on these without parsing text.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ErrorKind {
    /// The request does not decode, or holds NaN, or is otherwise malformed.
    BadInput,
    /// The request speaks another schema version.
    SchemaVersion,
    /// No IK solution for a pose of the plan.
    Unreachable,
    /// A plan would break a joint limit.
    JointLimit,
    /// A plan would hit the table, a wall or the robot itself.
    Collision,
    /// The grasp lies outside the workspace.
    OutsideWorkspace,
    /// The node is in a state where it cannot do this now (e.g. no scene yet).
    NotReady,
    Internal,
}

/// perception/propose request: choose one grasp in a frame.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ProposeRequest {
    pub schema: u32,
    pub header: Header,
    pub frame: RgbdFrame,
    /// "fc-gqcnn" (the depth teacher).
    pub method: String,
    /// "argmax" or "random-crop" (the paper's 0.2 m crops, threshold 0.4).
    pub policy: String,
    /// Seed of the random-crop policy.
    pub seed: u64,
    /// The random-crop policy's parameters; absent: the paper's (0.2 m, 0.4, 50 crops).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub crop: Option<CropPolicy>,
}
message!(ProposeRequest, "ProposeRequest");

/// Parameters of the random-crop policy: the best grasp inside a random `side_m` square of
/// the workspace is taken when its probability reaches `threshold`; at most `max_crops`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CropPolicy {
    pub side_m: f64,
    pub threshold: f64,
    pub max_crops: u32,
}

impl CropPolicy {
    /// The paper's random crops ([`crate::paper::CROP_SIDE_M`] and the two after it).
    pub const PAPER: CropPolicy = CropPolicy {
        side_m: crate::paper::CROP_SIDE_M,
        threshold: crate::paper::CROP_THRESHOLD,
        max_crops: crate::paper::CROP_MAX_CROPS,
    };
    /// The smallest crop side (m) and the most crops one attempt may try.
    pub const MIN_SIDE_M: f64 = 0.02;
    pub const MAX_CROPS: u32 = 1000;

    /// The one rule for crop parameters, wherever they come from (an experiment file, a
    /// request): the side from [`Self::MIN_SIDE_M`] to `max_side_m` (the workspace's
    /// shorter side: a crop must fit in it), the threshold a probability, 1 to
    /// [`Self::MAX_CROPS`] crops. The error names the field (`side_m`, `threshold`,
    /// `max_crops`) and why.
    pub fn check(&self, max_side_m: f64) -> Result<(), (&'static str, String)> {
        if !(self.side_m.is_finite() && (Self::MIN_SIDE_M..=max_side_m).contains(&self.side_m)) {
            let why = format!(
                "{} m is outside {}..={max_side_m} m (a crop fits in the workspace)",
                self.side_m,
                Self::MIN_SIDE_M
            );
            return Err(("side_m", why));
        }
        if !(self.threshold.is_finite() && (0.0..=1.0).contains(&self.threshold)) {
            return Err(("threshold", format!("{} is not a probability", self.threshold)));
        }
        if !(1..=Self::MAX_CROPS).contains(&self.max_crops) {
            return Err(("max_crops", format!("{} is outside 1..={}", self.max_crops, Self::MAX_CROPS)));
        }
        Ok(())
    }
}

/// perception/propose reply.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Proposal {
    pub schema: u32,
    pub header: Header,
    /// The chosen grasp in the world frame, or `None` when no grasp passed the policy.
    pub grasp: Option<Grasp>,
    /// Why there is no grasp (empty when there is one).
    pub reason: String,
    /// The grasp centre in the frame's pixels (x, y), its angle in the image, its depth along
    /// the optical axis, and its predicted success probability.
    pub pixel: [f64; 2],
    pub image_angle_rad: f64,
    pub depth_m: f64,
    pub quality: f64,
    /// Random crops drawn (random-crop policy).
    pub crops_tried: u32,
    pub score_map: ScoreMapMsg,
}
message!(Proposal, "Proposal");

/// Best success probability per output cell (max over angles and grasp heights), row-major;
/// cell (i, j) is the grasp centre at world (origin_x + j * cell, origin_y + i * cell).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ScoreMapMsg {
    pub rows: u32,
    pub cols: u32,
    pub origin_m: [f64; 2],
    pub cell_m: f64,
    /// Little-endian f32.
    #[serde(with = "serde_bytes")]
    pub values: Vec<u8>,
}

impl ScoreMapMsg {
    /// The cells' probabilities as f32, row-major.
    pub fn cell_values(&self) -> Vec<f32> {
        self.values.chunks_exact(4).map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]])).collect()
    }
}

/// The payload of every error reply (`reply_err`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ErrorReply {
    pub schema: u32,
    pub header: Header,
    pub kind: ErrorKind,
    pub message: String,
}
message!(ErrorReply, "ErrorReply");

impl ErrorReply {
    pub fn new(kind: ErrorKind, message: impl Into<String>) -> Self {
        Self { schema: SCHEMA_VERSION, header: Header::new(0, ""), kind, message: message.into() }
    }
}

/// `glint/<cell>/stats/<node>` request: what has the node published?
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StatsRequest {
    pub schema: u32,
    pub header: Header,
}
message!(StatsRequest, "StatsRequest");

/// `glint/<cell>/stats/<node>` reply: every key the node has published on since it
/// started, with the number of messages (a recorder checks it missed none).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PublishStats {
    pub schema: u32,
    pub header: Header,
    pub node: String,
    pub published: std::collections::BTreeMap<String, u64>,
}
message!(PublishStats, "PublishStats");

/// Severity of a [`LogLine`] (the order of `tracing`'s levels).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum LogLevel {
    Trace,
    Debug,
    Info,
    Warn,
    Error,
}

/// `glint/<cell>/log/<node>`: one log line of a node.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LogLine {
    pub schema: u32,
    pub header: Header,
    pub level: LogLevel,
    /// The emitting module (`glint_arm::node`).
    pub target: String,
    /// The message followed by its fields as `name=value`.
    pub message: String,
    pub file: String,
    pub line: u32,
}
message!(LogLine, "LogLine");

/// `glint/<cell>/trace/<node>/<queryable>`: one query a node answered, the request's and
/// the reply's bytes exactly as they crossed the bus (replay re-runs the request and
/// compares the reply).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct QueryTrace {
    pub schema: u32,
    pub header: Header,
    /// The queryable's key.
    pub key: String,
    #[serde(with = "serde_bytes")]
    pub request: Vec<u8>,
    /// The reply's bytes; empty when the node answered with an error.
    #[serde(with = "serde_bytes")]
    pub reply: Vec<u8>,
    pub error: Option<ErrorReply>,
    /// Time the node spent on it, ms.
    pub handler_ms: f64,
    /// Only in a recording (never on the bus): the request's frame is the one recorded on
    /// `camera/frames` with this sequence number, its pixel buffers left out of
    /// `request` here (each frame is stored once); reading the recording puts them back.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub frame_ref: Option<FrameRef>,
}
message!(QueryTrace, "QueryTrace");

/// A recorded request's frame, by reference: the frame's sequence number, and a checksum
/// (FNV-1a, 64 bits) of the request's bytes as they crossed the bus, which the reader
/// checks after putting the frame back.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct FrameRef {
    pub seq: u64,
    pub request_fnv: u64,
}

/// `glint/<cell>/runner/attempt`: the experiment runner finished an attempt on this cell
/// (a recorder flushes its file at each one; replay finds a trial's messages by them).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AttemptRecord {
    pub schema: u32,
    pub header: Header,
    pub experiment: String,
    pub method: String,
    pub set: String,
    pub lighting: String,
    pub trial: u32,
    pub attempt: u32,
    pub seed: u64,
    pub success: bool,
    pub reason: String,
}
message!(AttemptRecord, "AttemptRecord");
