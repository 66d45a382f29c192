//! Channels Foxglove can display, derived from the cell's own messages: images, camera
//! calibration, the scene (table, walls, objects, the Sawyer's links and gripper) as a
//! `foxglove.SceneUpdate`, frame transforms, the planned grasp drawn as a gripper, joint
//! states (JSON with a JSON Schema) and log lines (`foxglove.Log`). Frame ids are
//! prefixed with the cell (`cell0/world`) so that several cells share one file.

use std::borrow::Cow;

use foxglove::Encode;
use foxglove::messages as fx;
use nalgebra::{Isometry3, Vector3};

use glint_shared::config::CellConfig;
use glint_shared::geometry::Pose;
use glint_shared::msg::{ArmPlan, JointState, LogLevel, LogLine, RgbdFrame, SceneState};
use glint_shared::robot::{ARM_LINKS, Collider, Primitive, Sawyer};
use glint_shared::scene::{Category, SceneObject, Shape};

/// One derived message: its channel, schema and encoded bytes.
#[derive(Debug, Clone)]
pub struct Derived {
    pub topic: String,
    pub schema_name: String,
    pub schema_encoding: String,
    pub schema_data: Cow<'static, [u8]>,
    pub message_encoding: String,
    pub data: Vec<u8>,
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
    })
}

fn stamp(ns: u64) -> Option<fx::Timestamp> {
    Some(fx::Timestamp::new((ns / 1_000_000_000) as u32, (ns % 1_000_000_000) as u32))
}

fn v3(v: [f64; 3]) -> Option<fx::Vector3> {
    Some(fx::Vector3 { x: v[0], y: v[1], z: v[2] })
}

fn fx_pose(iso: &Isometry3<f64>) -> Option<fx::Pose> {
    let p = Pose::from_isometry(iso);
    let [x, y, z, w] = p.orientation_xyzw;
    Some(fx::Pose { position: v3(p.position_m), orientation: Some(fx::Quaternion { x, y, z, w }) })
}

fn rgba(r: f64, g: f64, b: f64, a: f64) -> Option<fx::Color> {
    Some(fx::Color { r, g, b, a })
}

/// Primitives of one entity, collected shape by shape.
#[derive(Debug, Default)]
struct Prims {
    cubes: Vec<fx::CubePrimitive>,
    cylinders: Vec<fx::CylinderPrimitive>,
    spheres: Vec<fx::SpherePrimitive>,
    triangles: Vec<fx::TriangleListPrimitive>,
}

impl Prims {
    fn cube(&mut self, pose: &Isometry3<f64>, size: [f64; 3], color: Option<fx::Color>) {
        self.cubes.push(fx::CubePrimitive { pose: fx_pose(pose), size: v3(size), color });
    }

    fn cylinder(&mut self, pose: &Isometry3<f64>, radius: f64, length: f64, color: Option<fx::Color>) {
        self.cylinders.push(fx::CylinderPrimitive {
            pose: fx_pose(pose),
            size: v3([2.0 * radius, 2.0 * radius, length]),
            bottom_scale: 1.0,
            top_scale: 1.0,
            color,
        });
    }

    fn mesh(&mut self, pose: &Isometry3<f64>, points: &[[f64; 3]], indices: &[[u32; 3]], color: Option<fx::Color>) {
        self.triangles.push(fx::TriangleListPrimitive {
            pose: fx_pose(pose),
            points: points.iter().map(|p| fx::Point3 { x: p[0], y: p[1], z: p[2] }).collect(),
            color,
            colors: Vec::new(),
            indices: indices.iter().flatten().copied().collect(),
        });
    }

    fn primitive(&mut self, pose: &Isometry3<f64>, p: &Primitive, color: Option<fx::Color>) {
        match p {
            Primitive::Sphere { radius } => {
                self.spheres.push(fx::SpherePrimitive { pose: fx_pose(pose), size: v3([2.0 * radius; 3]), color })
            }
            Primitive::Cylinder { radius, length } => self.cylinder(pose, *radius, *length, color),
            Primitive::Box { size } => self.cube(pose, *size, color),
        }
    }

    /// An object's shape at `pose` (its frame in the entity's frame).
    fn shape(&mut self, pose: &Isometry3<f64>, shape: &Shape, color: Option<fx::Color>) {
        match shape {
            Shape::Box { half_extents_m: h } => self.cube(pose, [2.0 * h[0], 2.0 * h[1], 2.0 * h[2]], color),
            Shape::Cylinder { radius_m, half_height_m } => self.cylinder(pose, *radius_m, 2.0 * half_height_m, color),
            Shape::Capsule { radius_m, half_height_m } => {
                self.cylinder(pose, *radius_m, 2.0 * half_height_m, color);
                for s in [-1.0, 1.0] {
                    let end = pose * Isometry3::translation(0.0, 0.0, s * half_height_m);
                    self.primitive(&end, &Primitive::Sphere { radius: *radius_m }, color);
                }
            }
            Shape::ConvexHull { points_m } => {
                let pts: Vec<_> = points_m
                    .iter()
                    .map(|p| parry3d::math::Vector::new(p[0] as f32, p[1] as f32, p[2] as f32))
                    .collect();
                let (v, idx) = parry3d::transformation::convex_hull(&pts);
                let v: Vec<[f64; 3]> = v.iter().map(|p| [p.x as f64, p.y as f64, p.z as f64]).collect();
                self.mesh(pose, &v, &idx, color);
            }
            Shape::Compound { parts } => {
                for (p, s) in parts {
                    self.shape(&(pose * p.to_isometry()), s, color);
                }
            }
            Shape::Revolved { profile_m, .. } => {
                let (v, idx) = revolve(profile_m, 32);
                self.mesh(pose, &v, &idx, color);
            }
        }
    }

    fn entity(self, cell: &str, id: String, time_ns: u64) -> fx::SceneEntity {
        fx::SceneEntity {
            timestamp: stamp(time_ns),
            frame_id: format!("{cell}/world"),
            id,
            cubes: self.cubes,
            cylinders: self.cylinders,
            spheres: self.spheres,
            triangles: self.triangles,
            ..Default::default()
        }
    }
}

/// The outer surface of a body of revolution about z, `segments` around.
fn revolve(profile: &[[f64; 2]], segments: u32) -> (Vec<[f64; 3]>, Vec<[u32; 3]>) {
    let mut v = Vec::new();
    for &[r, z] in profile {
        for k in 0..segments {
            let a = std::f64::consts::TAU * k as f64 / segments as f64;
            v.push([r * a.cos(), r * a.sin(), z]);
        }
    }
    let mut idx = Vec::new();
    for i in 0..profile.len().saturating_sub(1) as u32 {
        for k in 0..segments {
            let (a, b) = (i * segments + k, i * segments + (k + 1) % segments);
            let (c, d) = (a + segments, b + segments);
            idx.push([a, b, d]);
            idx.push([a, d, c]);
        }
    }
    (v, idx)
}

fn object_color(o: &SceneObject) -> Option<fx::Color> {
    let [r, g, b] = o.spec.material.color_rgb;
    let a = match o.spec.material.category {
        Category::Opaque => 1.0,
        Category::Transparent => 0.35,
        Category::Specular => 0.9,
    };
    rgba(r, g, b, a)
}

/// Derives the displayable channels of one cell's messages.
#[derive(Debug, Clone)]
pub struct Deriver {
    cfg: CellConfig,
    sawyer: Option<Sawyer>,
}

impl Deriver {
    pub fn new(cfg: &CellConfig) -> Self {
        // Without the model the links are left out of the scene, nothing else.
        let sawyer = Sawyer::load().ok();
        Self { cfg: cfg.clone(), sawyer }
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
        [
            encoded(format!("/{cell}/camera/color"), &image("rgb8", 3 * i.width, &f.rgb)),
            encoded(format!("/{cell}/camera/depth"), &image("32FC1", 4 * i.width, &f.depth_m)),
            encoded(format!("/{cell}/camera/calibration"), &calibration),
            encoded(format!("/{cell}/tf"), &tf),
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
            out.extend(encoded(format!("/{cell}/tf"), &fx::FrameTransforms { transforms }));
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
        let Ok(data) = serde_json::to_vec(&value) else { return Vec::new() };
        vec![Derived {
            topic: format!("/{cell}/joint_states"),
            schema_name: "glint.JointState".into(),
            schema_encoding: "jsonschema".into(),
            schema_data: Cow::Borrowed(JOINT_STATE_SCHEMA.as_bytes()),
            message_encoding: "json".into(),
            data,
        }]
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
