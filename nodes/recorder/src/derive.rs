//! Channels Foxglove can display, derived from the cell's own messages: images, camera
//! calibration, the scene (table, walls, objects, the Sawyer's links and gripper) as a
//! `foxglove.SceneUpdate`, frame transforms, the planned grasp drawn as a gripper, joint
//! states (JSON with a JSON Schema), log lines (`foxglove.Log`), the chosen method's score
//! map (an image and a `foxglove.Grid` on the table) and each attempt's outcome (JSON).
//! Frame ids are prefixed with the cell (`cell0/world`) so that several cells share one
//! file. The recorder writes these beside the raw messages; `glint view` serves the same
//! ones live ([`Deriver::sample`] is the one entry of both).

mod outcomes;
mod prims;

use std::borrow::Cow;

use foxglove::Encode;
use foxglove::messages as fx;
use nalgebra::{Isometry3, Vector3};

use glint_shared::codec::decode;
use glint_shared::config::CellConfig;
use glint_shared::geometry::Pose;
use glint_shared::msg::{ArmPlan, AttemptRecord, JointState, LogLevel, LogLine, Proposal, RgbdFrame, SceneState};
use glint_shared::robot::{ARM_LINKS, Collider, Sawyer};

use crate::topics::{Kind, classify};
pub use outcomes::inferno;
use prims::{Prims, object_color};

/// One derived message: its channel, schema and encoded bytes.
#[derive(Debug, Clone)]
pub struct Derived {
    pub topic: String,
    pub schema_name: String,
    pub schema_encoding: String,
    pub schema_data: Cow<'static, [u8]>,
    pub message_encoding: String,
    pub data: Vec<u8>,
    /// Which latest message of the topic a viewer that subscribes late is sent at once:
    /// one per latch of a topic (`tf` carries the camera's transform and the links' in
    /// separate messages), empty for the only one.
    pub latch: &'static str,
}

fn encoded<T: Encode>(topic: String, msg: &T) -> Option<Derived> {
    let schema = T::get_schema()?;
    let mut data = Vec::with_capacity(msg.encoded_len().unwrap_or(256));
    msg.encode(&mut data).ok()?;
    Some(Derived {
        topic,
        schema_name: schema.name,
        schema_encoding: schema.encoding,
        schema_data: schema.data,
        message_encoding: T::get_message_encoding(),
        data,
        latch: "",
    })
}

/// A JSON message with its JSON Schema (none when `value` does not serialise).
fn json(topic: String, schema_name: &str, schema: &'static str, value: &serde_json::Value) -> Vec<Derived> {
    let Ok(data) = serde_json::to_vec(value) else { return Vec::new() };
    vec![Derived {
        topic,
        schema_name: schema_name.into(),
        schema_encoding: "jsonschema".into(),
        schema_data: Cow::Borrowed(schema.as_bytes()),
        message_encoding: "json".into(),
        data,
        latch: "",
    }]
}

pub(crate) fn stamp(ns: u64) -> Option<fx::Timestamp> {
    Some(fx::Timestamp::new((ns / 1_000_000_000) as u32, (ns % 1_000_000_000) as u32))
}

pub(crate) fn v3(v: [f64; 3]) -> Option<fx::Vector3> {
    Some(fx::Vector3 { x: v[0], y: v[1], z: v[2] })
}

pub(crate) fn fx_pose(iso: &Isometry3<f64>) -> Option<fx::Pose> {
    let p = Pose::from_isometry(iso);
    let [x, y, z, w] = p.orientation_xyzw;
    Some(fx::Pose { position: v3(p.position_m), orientation: Some(fx::Quaternion { x, y, z, w }) })
}

pub(crate) fn rgba(r: f64, g: f64, b: f64, a: f64) -> Option<fx::Color> {
    Some(fx::Color { r, g, b, a })
}

/// Derives the displayable channels of one cell's messages.
#[derive(Debug, Clone)]
pub struct Deriver {
    cfg: CellConfig,
    sawyer: Option<Sawyer>,
    png_colour: bool,
}

impl Deriver {
    pub fn new(cfg: &CellConfig) -> Self {
        // Without the model the links are left out of the scene, nothing else.
        let sawyer = Sawyer::load().ok();
        Self { cfg: cfg.clone(), sawyer, png_colour: false }
    }

    /// Colour images as lossless PNG (`foxglove.CompressedImage`) instead of raw `rgb8`:
    /// a recording's choice (its size), not a live view's (the encoding's time).
    pub fn with_png_colour(self, png_colour: bool) -> Self {
        Self { png_colour, ..self }
    }

    /// The displayable messages of one sample of `key` received at `time_ns`: none for a
    /// key that is not a Glint topic, one that carries nothing to display, or a payload
    /// that does not decode (the recorder still writes it raw).
    pub fn sample(&self, key: &str, payload: &[u8], time_ns: u64) -> Vec<Derived> {
        let Some(topic) = classify(key) else { return Vec::new() };
        let (cell, t) = (topic.cell, time_ns);
        match topic.kind {
            Kind::Frame => decode::<RgbdFrame>(payload).map(|m| self.frame(cell, &m, t)),
            Kind::Scene => decode::<SceneState>(payload).map(|m| self.scene(cell, &m, t)),
            Kind::Plan => decode::<ArmPlan>(payload).map(|m| self.plan(cell, &m, t)),
            Kind::JointState => decode::<JointState>(payload).map(|m| self.joints(cell, &m, t)),
            Kind::Log => decode::<LogLine>(payload).map(|m| self.log(cell, topic.detail, &m, t)),
            Kind::Proposal => decode::<Proposal>(payload).map(|m| self.score_map(cell, &m.score_map, t)),
            Kind::Attempt => decode::<AttemptRecord>(payload).map(|m| self.attempt(cell, &m, t)),
            Kind::Outcome | Kind::Trace => Ok(Vec::new()),
        }
        .unwrap_or_default()
    }

    /// Colour and depth images, the calibration and the camera's transform.
    pub fn frame(&self, cell: &str, f: &RgbdFrame, time_ns: u64) -> Vec<Derived> {
        let i = &f.intrinsics;
        let camera = format!("{cell}/camera");
        let image = |encoding: &str, step: u32, data: &[u8]| fx::RawImage {
            timestamp: stamp(time_ns),
            frame_id: camera.clone(),
            width: i.width,
            height: i.height,
            encoding: encoding.into(),
            step,
            data: data.to_vec().into(),
        };
        let calibration = fx::CameraCalibration {
            timestamp: stamp(time_ns),
            frame_id: camera.clone(),
            width: i.width,
            height: i.height,
            distortion_model: "plumb_bob".into(),
            d: vec![0.0; 5],
            k: vec![i.fx, 0.0, i.cx, 0.0, i.fy, i.cy, 0.0, 0.0, 1.0],
            r: vec![1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0],
            p: vec![i.fx, 0.0, i.cx, 0.0, 0.0, i.fy, i.cy, 0.0, 0.0, 0.0, 1.0, 0.0],
        };
        let tf =
            fx::FrameTransforms { transforms: vec![transform(cell, "camera", &f.camera_pose.to_isometry(), time_ns)] };
        let colour = format!("/{cell}/camera/color");
        let colour = match self.png_colour.then(|| png(i.width, i.height, &f.rgb)).flatten() {
            Some(data) => encoded(
                colour,
                &fx::CompressedImage {
                    timestamp: stamp(time_ns),
                    frame_id: camera.clone(),
                    data: data.into(),
                    format: "png".into(),
                },
            ),
            None => encoded(colour, &image("rgb8", 3 * i.width, &f.rgb)),
        };
        [
            colour,
            encoded(format!("/{cell}/camera/depth"), &image("32FC1", 4 * i.width, &f.depth_m)),
            encoded(format!("/{cell}/camera/calibration"), &calibration),
            encoded(format!("/{cell}/tf"), &tf).map(|d| Derived { latch: "camera", ..d }),
        ]
        .into_iter()
        .flatten()
        .collect()
    }

    /// The scene (table, walls, objects, links and gripper) and the links' transforms.
    pub fn scene(&self, cell: &str, s: &SceneState, time_ns: u64) -> Vec<Derived> {
        let w = &self.cfg.workspace;
        let mut fixed = Prims::default();
        let table = rgba(0.55, 0.45, 0.35, 1.0);
        fixed.cube(&Isometry3::translation(0.0, 0.0, -0.01), [1.6, 1.6, 0.02], table);
        let wall = rgba(0.75, 0.75, 0.78, 1.0);
        let (hx, hy, t, h) = (w.size_m[0] / 2.0, w.size_m[1] / 2.0, w.wall_thickness_m, w.wall_height_m);
        for sx in [-1.0, 1.0] {
            fixed.cube(&Isometry3::translation(sx * (hx + t / 2.0), 0.0, h / 2.0), [t, 2.0 * (hy + t), h], wall);
            fixed.cube(&Isometry3::translation(0.0, sx * (hy + t / 2.0), h / 2.0), [2.0 * hx, t, h], wall);
        }
        let mut entities = vec![fixed.entity(cell, "workspace".into(), time_ns)];
        for o in &s.objects {
            let mut p = Prims::default();
            p.shape(&o.pose.to_isometry(), &o.spec.shape, object_color(o));
            entities.push(p.entity(cell, format!("object/{}", o.id), time_ns));
        }
        let mut transforms = Vec::new();
        if let Some(sawyer) = &self.sawyer {
            let mut robot = Prims::default();
            let grey = rgba(0.8, 0.1, 0.1, 1.0);
            let parts = |colliders: &[Collider], at: &Isometry3<f64>, robot: &mut Prims, color: Option<fx::Color>| {
                for c in colliders {
                    robot.primitive(&(at * c.origin), &c.primitive, color);
                }
            };
            for link in &s.links {
                let at = link.pose.to_isometry();
                transforms.push(transform(cell, &link.name, &at, time_ns));
                let Some(i) = ARM_LINKS.iter().position(|n| *n == link.name) else { continue };
                if let Some(c) = sawyer.link_colliders.get(i) {
                    parts(c, &at, &mut robot, grey);
                }
                if link.name == "right_hand" {
                    let dark = rgba(0.2, 0.2, 0.2, 1.0);
                    parts(&sawyer.gripper_body, &at, &mut robot, dark);
                    let open = ((s.finger_gap_m - sawyer.closed_gap_m) / 2.0).max(0.0);
                    for side in [1.0, -1.0] {
                        let finger = at * sawyer.hand_to_finger * Isometry3::translation(0.0, side * open, 0.0);
                        for c in &sawyer.finger {
                            let mut o = c.origin;
                            o.translation.vector.y *= side;
                            robot.primitive(&(finger * o), &c.primitive, dark);
                        }
                    }
                }
            }
            entities.push(robot.entity(cell, "sawyer".into(), time_ns));
        }
        let mut out: Vec<Derived> =
            encoded(format!("/{cell}/scene"), &fx::SceneUpdate { deletions: vec![], entities }).into_iter().collect();
        if !transforms.is_empty() {
            let tf = encoded(format!("/{cell}/tf"), &fx::FrameTransforms { transforms });
            out.extend(tf.map(|d| Derived { latch: "links", ..d }));
        }
        out
    }

    /// The planned grasp drawn as an open parallel-jaw gripper at the grasp pose (TCP
    /// frame: z along the approach, fingers along y), with an arrow along the approach.
    pub fn plan(&self, cell: &str, p: &ArmPlan, time_ns: u64) -> Vec<Derived> {
        let tcp = p.grasp_pose.to_isometry();
        let open = self.sawyer.as_ref().map_or(0.08, |s| s.open_gap_m());
        let mut g = Prims::default();
        let green = rgba(0.1, 0.85, 0.2, 0.8);
        for side in [1.0, -1.0] {
            g.cube(
                &(tcp * Isometry3::translation(0.0, side * (open / 2.0 + 0.005), -0.02)),
                [0.012, 0.01, 0.045],
                green,
            );
        }
        g.cube(&(tcp * Isometry3::translation(0.0, 0.0, -0.0475)), [0.02, open + 0.02, 0.01], green);
        let mut e = g.entity(cell, "grasp".into(), time_ns);
        // An arrow (along its own x) down the approach, ending at the TCP.
        let arrow = tcp
            * Isometry3::translation(0.0, 0.0, -0.1)
            * nalgebra::UnitQuaternion::from_axis_angle(&Vector3::y_axis(), -std::f64::consts::FRAC_PI_2);
        e.arrows.push(fx::ArrowPrimitive {
            pose: fx_pose(&arrow),
            shaft_length: 0.08,
            shaft_diameter: 0.004,
            head_length: 0.02,
            head_diameter: 0.01,
            color: green,
        });
        encoded(format!("/{cell}/grasp"), &fx::SceneUpdate { deletions: vec![], entities: vec![e] })
            .into_iter()
            .collect()
    }

    /// Joint states as JSON (`glint.JointState`, with its JSON Schema).
    pub fn joints(&self, cell: &str, j: &JointState, time_ns: u64) -> Vec<Derived> {
        let value = serde_json::json!({
            "timestamp": { "sec": time_ns / 1_000_000_000, "nsec": time_ns % 1_000_000_000 },
            "sim_time_s": j.sim_time_s,
            "name": j.names,
            "position": j.positions_rad,
            "finger_gap_m": j.finger_gap_m,
        });
        json(format!("/{cell}/joint_states"), "glint.JointState", JOINT_STATE_SCHEMA, &value)
    }

    /// A node's log line as `foxglove.Log`.
    pub fn log(&self, cell: &str, node: &str, l: &LogLine, time_ns: u64) -> Vec<Derived> {
        let level = match l.level {
            LogLevel::Trace | LogLevel::Debug => fx::log::Level::Debug,
            LogLevel::Info => fx::log::Level::Info,
            LogLevel::Warn => fx::log::Level::Warning,
            LogLevel::Error => fx::log::Level::Error,
        };
        let msg = fx::Log {
            timestamp: stamp(time_ns),
            level: level as i32,
            message: l.message.clone(),
            name: format!("{cell}/{node}"),
            file: l.file.clone(),
            line: l.line,
        };
        encoded(format!("/{cell}/log"), &msg).into_iter().collect()
    }
}

/// `rgb` (8-bit, `width` x `height`) as PNG; `None` when the buffer does not match.
fn png(width: u32, height: u32, rgb: &[u8]) -> Option<Vec<u8>> {
    use image::ImageEncoder;
    let mut out = Vec::with_capacity(rgb.len() / 2);
    let enc = image::codecs::png::PngEncoder::new_with_quality(
        &mut out,
        image::codecs::png::CompressionType::Fast,
        image::codecs::png::FilterType::Adaptive,
    );
    enc.write_image(rgb, width, height, image::ExtendedColorType::Rgb8).ok()?;
    Some(out)
}

fn transform(cell: &str, child: &str, iso: &Isometry3<f64>, time_ns: u64) -> fx::FrameTransform {
    let p = Pose::from_isometry(iso);
    let [x, y, z, w] = p.orientation_xyzw;
    fx::FrameTransform {
        timestamp: stamp(time_ns),
        parent_frame_id: format!("{cell}/world"),
        child_frame_id: format!("{cell}/{child}"),
        translation: v3(p.position_m),
        rotation: Some(fx::Quaternion { x, y, z, w }),
    }
}

const JOINT_STATE_SCHEMA: &str = r#"{
  "title": "glint.JointState",
  "type": "object",
  "properties": {
    "timestamp": { "type": "object", "properties": { "sec": { "type": "integer" }, "nsec": { "type": "integer" } } },
    "sim_time_s": { "type": "number" },
    "name": { "type": "array", "items": { "type": "string" } },
    "position": { "type": "array", "items": { "type": "number" } },
    "finger_gap_m": { "type": "number" }
  }
}"#;
