//! The Sawyer model: the URDF written by this project (`shared/assets/sawyer.urdf`),
//! parsed with urdf-rs into a serial chain on nalgebra, with forward kinematics and the
//! collision primitives of each link.
//!
//! Why our own chain rather than the `k` crate: `k` 0.32 pins nalgebra 0.30 and
//! urdf-rs 0.9, which would put two copies of each in the build; a seven-joint serial
//! chain is ~150 lines on the nalgebra the rest of Glint uses.

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};

/// Problems with the robot model.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ModelError {
    #[error("URDF does not parse: {0}")]
    Urdf(String),
    #[error("URDF lacks {0}")]
    Missing(String),
    #[error("URDF chain: {0}")]
    Chain(String),
    #[error("unsupported in the URDF: {0}")]
    Unsupported(String),
    #[error("joint {joint} is not finite")]
    NotFinite { joint: &'static str },
    #[error("joint {joint} = {value:.4} rad is outside its limits [{lower:.4}, {upper:.4}]")]
    OutOfLimits { joint: &'static str, value: f64, lower: f64, upper: f64 },
}

/// The Sawyer URDF shipped with Glint.
pub const SAWYER_URDF: &str = include_str!("../assets/sawyer.urdf");

/// Number of arm joints.
pub const DOF: usize = 7;

/// Names of the arm joints, base to flange.
pub const ARM_JOINTS: [&str; DOF] =
    ["right_j0", "right_j1", "right_j2", "right_j3", "right_j4", "right_j5", "right_j6"];

/// Links whose poses the arm node publishes and simulates, in chain order: the base,
/// the seven moving links and the flange.
pub const ARM_LINKS: [&str; 9] = [
    "right_arm_base_link",
    "right_l0",
    "right_l1",
    "right_l2",
    "right_l3",
    "right_l4",
    "right_l5",
    "right_l6",
    "right_hand",
];

/// Named configurations from Rethink's named_poses.yaml.
pub const NEUTRAL: [f64; DOF] = [0.0, -1.18, 0.0, 2.18, 0.0, 0.57, 3.3161];
pub const SHIPPING: [f64; DOF] = [0.0, -1.57, 0.0, 2.79, 0.0, -2.79, 3.3161];
/// The default cell's home configuration: the planner's IK of the default
/// `robot.home_tcp_m` (the planner computes it for any cell; its test pins this value), for
/// code that may not import the planner (the arm's and the camera's tests and benches).
pub const DEFAULT_HOME: [f64; DOF] =
    [0.14563685, -1.00657068, 0.53741057, 1.44183735, -0.29622449, 1.21655574, 2.46293645];

/// One collision primitive attached to a link, in the link frame.
#[derive(Debug, Clone, PartialEq)]
pub enum Primitive {
    Sphere {
        radius: f64,
    },
    /// Axis along the primitive's local z.
    Cylinder {
        radius: f64,
        length: f64,
    },
    Box {
        size: [f64; 3],
    },
}

#[derive(Debug, Clone)]
pub struct Collider {
    pub origin: Isometry3<f64>,
    pub primitive: Primitive,
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointLimit {
    pub lower: f64,
    pub upper: f64,
    pub velocity: f64,
    pub effort: f64,
}

/// The seven-joint arm with its tool: everything IK, planning and simulation need.
#[derive(Debug, Clone)]
pub struct Sawyer {
    /// Fixed transform of each arm joint relative to its parent link, base to j6.
    origins: [Isometry3<f64>; DOF],
    /// Joint axis of each arm joint in its child frame.
    axes: [Vector3<f64>; DOF],
    pub limits: [JointLimit; DOF],
    /// right_l6 -> right_hand.
    flange: Isometry3<f64>,
    /// right_hand -> right_gripper_tip (the TCP).
    pub hand_to_tcp: Isometry3<f64>,
    /// Collision primitives of [`ARM_LINKS`], same order.
    pub link_colliders: Vec<Vec<Collider>>,
    /// Gripper parts fixed to right_hand (connector plate, body), in the right_hand frame.
    pub gripper_body: Vec<Collider>,
    /// Colliders of the left finger in its own frame (the right finger is mirrored in y).
    pub finger: Vec<Collider>,
    /// right_hand -> finger joint origin (fingers slide along right_hand y).
    pub hand_to_finger: Isometry3<f64>,
    /// Travel of one finger, m (0 = closed).
    pub finger_travel_m: f64,
    /// Gap between the inner pad faces when closed, m.
    pub closed_gap_m: f64,
}

/// Axis direction and origin of each joint, in the base frame.
pub type JointAxes = [(Vector3<f64>, Vector3<f64>); DOF];

/// Poses of every link of [`ARM_LINKS`] (in the robot base frame) plus the TCP.
#[derive(Debug, Clone)]
pub struct ArmFk {
    pub links: [Isometry3<f64>; 9],
    pub tcp: Isometry3<f64>,
}

fn iso(p: &urdf_rs::Pose) -> Isometry3<f64> {
    let [x, y, z] = *p.xyz;
    let [r, pi, yw] = *p.rpy;
    Isometry3::from_parts(Translation3::new(x, y, z), UnitQuaternion::from_euler_angles(r, pi, yw))
}

fn primitive(g: &urdf_rs::Geometry) -> Result<Primitive, ModelError> {
    Ok(match g {
        urdf_rs::Geometry::Sphere { radius } => Primitive::Sphere { radius: *radius },
        urdf_rs::Geometry::Cylinder { radius, length } => Primitive::Cylinder { radius: *radius, length: *length },
        urdf_rs::Geometry::Box { size } => Primitive::Box { size: **size },
        other => {
            return Err(ModelError::Unsupported(format!("collision geometry {other:?}")));
        }
    })
}

impl Sawyer {
    /// Parses the shipped URDF.
    pub fn load() -> Result<Self, ModelError> {
        Self::from_urdf(SAWYER_URDF)
    }

    pub fn from_urdf(text: &str) -> Result<Self, ModelError> {
        let robot = urdf_rs::read_from_string(text).map_err(|e| ModelError::Urdf(e.to_string()))?;
        let joint = |name: &str| {
            robot.joints.iter().find(|j| j.name == name).ok_or_else(|| ModelError::Missing(format!("joint {name}")))
        };
        let colliders = |link: &str| -> Result<Vec<Collider>, ModelError> {
            let l = robot
                .links
                .iter()
                .find(|l| l.name == link)
                .ok_or_else(|| ModelError::Missing(format!("link {link}")))?;
            l.collision
                .iter()
                .map(|c| Ok(Collider { origin: iso(&c.origin), primitive: primitive(&c.geometry)? }))
                .collect()
        };
        let mut origins = [Isometry3::identity(); DOF];
        let mut axes = [Vector3::z(); DOF];
        let mut limits = [JointLimit { lower: 0.0, upper: 0.0, velocity: 0.0, effort: 0.0 }; DOF];
        let mut parent = "right_arm_base_link".to_string();
        for (i, name) in ARM_JOINTS.iter().enumerate() {
            let j = joint(name)?;
            if j.parent.link != parent {
                return Err(ModelError::Chain(format!(
                    "{name} hangs off {} but the chain expects {parent}",
                    j.parent.link
                )));
            }
            if !matches!(j.joint_type, urdf_rs::JointType::Revolute) {
                return Err(ModelError::Chain(format!("{name} is not revolute")));
            }
            origins[i] = iso(&j.origin);
            axes[i] = Vector3::from(*j.axis.xyz).normalize();
            limits[i] = JointLimit {
                lower: j.limit.lower,
                upper: j.limit.upper,
                velocity: j.limit.velocity,
                effort: j.limit.effort,
            };
            parent = j.child.link.clone();
        }
        let flange = iso(&joint("right_hand")?.origin);
        let gb = iso(&joint("right_gripper_base_joint")?.origin);
        let egb = gb * iso(&joint("right_electric_gripper_base_joint")?.origin);
        let hand_to_tcp = egb * iso(&joint("right_gripper_tip_joint")?.origin);
        let lf = joint("right_gripper_l_finger_joint")?;
        let hand_to_finger = egb * iso(&lf.origin);
        let mut gripper_body: Vec<Collider> =
            colliders("right_gripper_base")?.into_iter().map(|c| Collider { origin: gb * c.origin, ..c }).collect();
        gripper_body.extend(
            colliders("right_electric_gripper_base")?.into_iter().map(|c| Collider { origin: egb * c.origin, ..c }),
        );
        let finger = colliders("right_gripper_l_finger")?;
        // Inner face of the pad (the collider nearest the centre line) when closed.
        let closed_half_gap = finger
            .iter()
            .filter_map(|c| match c.primitive {
                Primitive::Box { size } => Some(c.origin.translation.vector.y - size[1] / 2.0),
                _ => None,
            })
            .fold(f64::INFINITY, f64::min);
        let link_colliders = ARM_LINKS.iter().map(|l| colliders(l)).collect::<Result<Vec<_>, _>>()?;
        Ok(Self {
            origins,
            axes,
            limits,
            flange,
            hand_to_tcp,
            link_colliders,
            gripper_body,
            finger,
            hand_to_finger,
            finger_travel_m: lf.limit.upper - lf.limit.lower,
            closed_gap_m: 2.0 * closed_half_gap,
        })
    }

    /// Gap between the pads when fully open, m.
    pub fn open_gap_m(&self) -> f64 {
        self.closed_gap_m + 2.0 * self.finger_travel_m
    }

    /// The widest object width a truth grasp is placed across: the open gap less
    /// [`Self::GRASP_CLEARANCE_M`], so the pads clear the object while they descend.
    pub fn max_grasp_width_m(&self) -> f64 {
        self.open_gap_m() - Self::GRASP_CLEARANCE_M
    }

    /// Clearance between an object and the open pads, m (2 mm each side).
    pub const GRASP_CLEARANCE_M: f64 = 0.004;

    /// Forward kinematics in the robot base frame.
    pub fn fk(&self, q: &[f64; DOF]) -> ArmFk {
        let mut links = [Isometry3::identity(); 9];
        let mut t = Isometry3::identity();
        for i in 0..DOF {
            let rot = UnitQuaternion::from_scaled_axis(self.axes[i] * q[i]);
            t = t * self.origins[i] * rot;
            links[i + 1] = t;
        }
        let hand = t * self.flange;
        links[8] = hand;
        ArmFk { links, tcp: hand * self.hand_to_tcp }
    }

    /// TCP pose, and each joint's world axis and origin (for the geometric Jacobian).
    pub fn fk_with_axes(&self, q: &[f64; DOF]) -> (Isometry3<f64>, JointAxes) {
        let mut t = Isometry3::identity();
        let mut ax = [(Vector3::zeros(), Vector3::zeros()); DOF];
        for i in 0..DOF {
            t *= self.origins[i];
            ax[i] = (t.rotation * self.axes[i], t.translation.vector);
            t *= UnitQuaternion::from_scaled_axis(self.axes[i] * q[i]);
        }
        (t * self.flange * self.hand_to_tcp, ax)
    }

    /// Checks a configuration: finite and within limits (with `tol` rad slack).
    pub fn check_limits(&self, q: &[f64; DOF], tol: f64) -> Result<(), ModelError> {
        for (i, (v, l)) in q.iter().zip(&self.limits).enumerate() {
            if !v.is_finite() {
                return Err(ModelError::NotFinite { joint: ARM_JOINTS[i] });
            }
            if *v < l.lower - tol || *v > l.upper + tol {
                return Err(ModelError::OutOfLimits {
                    joint: ARM_JOINTS[i],
                    value: *v,
                    lower: l.lower,
                    upper: l.upper,
                });
            }
        }
        Ok(())
    }
}

/// One forward-kinematics reference value from `docs/sources.md` (Sawyer).
#[derive(Debug, Clone, Copy)]
pub struct FkVector {
    pub name: &'static str,
    pub q: [f64; DOF],
    /// Index into [`ArmFk::links`] (7 = right_l6, 8 = right_hand), or 9 for the TCP.
    pub frame: usize,
    pub position: [f64; 3],
    /// (x, y, z, w), where the data sheet gives one.
    pub orientation: Option<[f64; 4]>,
}

const Z: [f64; DOF] = [0.0; DOF];

/// Every test vector of sawyer.md §5: zero, neutral and shipping (l6, flange, TCP), the
/// joint origins at zero, and the three extra configurations.
pub const FK_VECTORS: [FkVector; 18] = [
    FkVector { name: "zero right_l6", q: Z, frame: 7, position: [0.991, 0.1603, 0.317], orientation: None },
    FkVector {
        name: "zero right_hand",
        q: Z,
        frame: 8,
        position: [1.0155, 0.1603, 0.317],
        orientation: Some([-0.541677, 0.454522, -0.541673, 0.454519]),
    },
    FkVector { name: "zero tcp", q: Z, frame: 9, position: [1.15112, 0.1603, 0.317], orientation: None },
    FkVector {
        name: "neutral right_l6",
        q: NEUTRAL,
        frame: 7,
        position: [0.449578, 0.1603, 0.240254],
        orientation: None,
    },
    FkVector {
        name: "neutral right_hand",
        q: NEUTRAL,
        frame: 8,
        position: [0.449598, 0.1603, 0.215754],
        orientation: Some([0.707099, 0.707115, 0.000279, 0.000279]),
    },
    FkVector { name: "neutral tcp", q: NEUTRAL, frame: 9, position: [0.449705, 0.1603, 0.080134], orientation: None },
    FkVector {
        name: "shipping right_l6",
        q: SHIPPING,
        frame: 7,
        position: [0.218864, 0.1603, 0.45136],
        orientation: None,
    },
    FkVector {
        name: "shipping right_hand",
        q: SHIPPING,
        frame: 8,
        position: [0.218884, 0.1603, 0.47586],
        orientation: Some([0.000284, 0.000284, 0.707099, 0.707115]),
    },
    FkVector { name: "shipping tcp", q: SHIPPING, frame: 9, position: [0.218993, 0.1603, 0.61148], orientation: None },
    FkVector { name: "zero j1 origin", q: Z, frame: 2, position: [0.081, 0.05, 0.317], orientation: None },
    FkVector { name: "zero j2 origin", q: Z, frame: 3, position: [0.221, 0.1925, 0.317], orientation: None },
    FkVector { name: "zero j3 origin", q: Z, frame: 4, position: [0.481, 0.1505, 0.317], orientation: None },
    FkVector { name: "zero j4 origin", q: Z, frame: 5, position: [0.606, 0.024, 0.317], orientation: None },
    FkVector { name: "zero j5 origin", q: Z, frame: 6, position: [0.881, 0.055, 0.317], orientation: None },
    FkVector { name: "zero j6 origin", q: Z, frame: 7, position: [0.991, 0.1603, 0.317], orientation: None },
    FkVector {
        name: "extra 1 right_hand",
        q: [0.5, -0.5, 0.5, 1.0, -0.5, 0.5, 1.0],
        frame: 8,
        position: [0.54301, 0.71033, 0.17374],
        orientation: Some([-0.71457, 0.61713, 0.02470, 0.32853]),
    },
    FkVector {
        name: "extra 2 right_hand",
        q: [-1.0, 0.3, -0.7, 1.2, 0.9, -1.1, 2.0],
        frame: 8,
        position: [0.24781, -0.71517, -0.05712],
        orientation: Some([0.48963, 0.47659, -0.59255, 0.42662]),
    },
    FkVector {
        name: "extra 3 right_hand",
        q: [0.2, -1.0, 0.0, 1.5, 0.0, 1.0, 0.0],
        frame: 8,
        position: [0.61271, 0.28776, 0.32766],
        orientation: Some([-0.82587, 0.56275, -0.02470, 0.02534]),
    },
];

impl FkVector {
    /// Position (m) and orientation (rad, 0 when the sheet gives none) errors of `robot`.
    pub fn errors(&self, robot: &Sawyer) -> (f64, f64) {
        let fk = robot.fk(&self.q);
        let got = if self.frame == 9 { fk.tcp } else { fk.links[self.frame] };
        let dp = (got.translation.vector - Vector3::from(self.position)).norm();
        let da = self.orientation.map_or(0.0, |[x, y, z, w]| {
            got.rotation.angle_to(&UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(w, x, y, z)))
        });
        (dp, da)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fk_reproduces_sawyer_md_section_5() {
        let s = Sawyer::load().expect("shipped URDF parses");
        for v in &FK_VECTORS {
            let (dp, da) = v.errors(&s);
            assert!(dp < 1e-4, "{}: position off by {dp} m", v.name);
            assert!(da < 1e-3, "{}: orientation off by {da} rad", v.name);
        }
    }

    #[test]
    fn gripper_geometry_matches_sawyer_md() {
        let s = Sawyer::load().expect("URDF");
        assert!((s.hand_to_tcp.translation.vector.z - 0.13562).abs() < 1e-9);
        assert!((s.closed_gap_m - 0.0155).abs() < 1e-9, "{}", s.closed_gap_m);
        assert!((s.open_gap_m() - 0.057166).abs() < 1e-5, "{}", s.open_gap_m());
        assert_eq!(s.link_colliders.len(), ARM_LINKS.len());
    }

    #[test]
    fn fk_with_axes_agrees_with_fk() {
        let s = Sawyer::load().expect("URDF");
        let q = [0.3, -0.7, 0.2, 1.1, -0.4, 0.9, 1.5];
        let (tcp, _) = s.fk_with_axes(&q);
        let fk = s.fk(&q);
        assert!((tcp.translation.vector - fk.tcp.translation.vector).norm() < 1e-12);
    }

    #[test]
    fn limits_are_checked() {
        let s = Sawyer::load().expect("URDF");
        assert!(s.check_limits(&NEUTRAL, 0.0).is_ok());
        let mut q = NEUTRAL;
        q[3] = 3.5;
        assert!(matches!(s.check_limits(&q, 0.0), Err(ModelError::OutOfLimits { joint: "right_j3", .. })));
        q[3] = f64::NAN;
        assert!(matches!(s.check_limits(&q, 0.0), Err(ModelError::NotFinite { .. })));
    }
}
