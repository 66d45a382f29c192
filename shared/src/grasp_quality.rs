//! The grasp label metric: is a top-down parallel-jaw grasp (x, y, theta, z) robust, from
//! the scene's true geometry alone? Dex-Net style, adapted to flat pads:
//!
//! 1. the open fingers and the palm must not hit any object on the way down, and the pads
//!    must stay above the table;
//! 2. closing: each pad's first contact is found with a grid of rays across the pad; both
//!    pads must touch the same object, and the width between them must exceed the closed
//!    gap (else the object slips through);
//! 3. antipodality: the line between the two contacts must lie inside both friction cones
//!    (half-angle atan(mu) about the closing axis), or the object twists out;
//! 4. robustness: the fraction of perturbed copies of the grasp (position, depth, angle,
//!    friction) that pass 1-3.

use nalgebra::{Isometry3, Point3, Translation3, Vector3};
use parry3d::math::Vector;
use parry3d::query::{Ray, intersection_test};
use parry3d::shape::Cuboid;

use crate::geometry::top_down_rotation;
use crate::msg::Grasp;
use crate::rng::Rng;
use crate::robot::{Primitive, Sawyer};
use crate::scene::SceneObject;
use crate::shapes::{object_shape, to_parry};

/// The gripper as the metric sees it, in the TCP frame (y = closing axis, z toward the hand).
#[derive(Debug, Clone, Copy)]
pub struct Jaw {
    /// Gap between the pad faces when open / closed, m.
    pub open_gap: f64,
    pub closed_gap: f64,
    /// Pad size across the closing axis (x) and its span along the approach: from
    /// `pad_low` below the TCP up to `pad_high` above it, m.
    pub pad_width: f64,
    pub pad_low: f64,
    pub pad_high: f64,
    /// Finger thickness outside the pad face and its widest size across the closing axis, m.
    pub finger_thickness: f64,
    pub finger_width: f64,
    /// Height of the palm's lowest point above the TCP, m.
    pub palm_above: f64,
}

impl Jaw {
    pub fn sawyer(r: &Sawyer) -> Self {
        let pad = r
            .finger
            .iter()
            .filter_map(|c| match c.primitive {
                Primitive::Box { size } => Some((c.origin.translation.vector, size)),
                _ => None,
            })
            .min_by(|a, b| a.0.y.total_cmp(&b.0.y));
        let tcp = r.hand_to_tcp.translation.vector.z;
        let base = r.hand_to_finger.translation.vector.z;
        let (low, high, width) = match pad {
            Some((c, s)) => (tcp - (base + c.z + s[2] / 2.0), base + c.z - s[2] / 2.0 - tcp, s[0]),
            None => (0.0028, -0.034, 0.016),
        };
        // The finger's outer extent over all its boxes (the finger bar reaches further out
        // than the pad), measured from the pad face.
        let boxes = || {
            r.finger.iter().filter_map(|c| match c.primitive {
                Primitive::Box { size } => Some((c.origin.translation.vector, size)),
                _ => None,
            })
        };
        let inner = boxes().map(|(c, s)| c.y - s[1] / 2.0).fold(f64::INFINITY, f64::min);
        let outer = boxes().map(|(c, s)| c.y + s[1] / 2.0).fold(f64::NEG_INFINITY, f64::max);
        let wide = boxes().map(|(_, s)| s[0]).fold(width, f64::max);
        let thickness = if outer > inner { outer - inner } else { 0.014 };
        Self {
            open_gap: r.open_gap_m(),
            closed_gap: r.closed_gap_m,
            pad_width: width,
            finger_width: wide,
            pad_low: -low,
            pad_high: -high,
            finger_thickness: thickness,
            palm_above: crate::grasp_truth::TCP_TO_PALM_M,
        }
    }
}

/// Settings of the metric.
#[derive(Debug, Clone, Copy)]
pub struct QualityParams {
    /// Friction coefficient between pad and object (the simulator averages 1.0 and 0.5).
    pub friction: f64,
    /// Perturbed copies evaluated for robustness.
    pub samples: usize,
    pub sigma_xy_m: f64,
    pub sigma_z_m: f64,
    pub sigma_angle_rad: f64,
    pub sigma_friction: f64,
    /// A grasp is labelled robust when at least this fraction of copies pass.
    pub robust_threshold: f64,
}

impl Default for QualityParams {
    fn default() -> Self {
        Self {
            friction: 0.75,
            samples: 16,
            sigma_xy_m: 0.003,
            sigma_z_m: 0.002,
            sigma_angle_rad: 0.05,
            sigma_friction: 0.1,
            robust_threshold: 0.5,
        }
    }
}

/// What the nominal grasp does.
#[derive(Debug, Clone, PartialEq)]
pub enum Verdict {
    /// Force closure on object `object` across `width_m`.
    Closure {
        object: u32,
        width_m: f64,
    },
    Collision(&'static str),
    /// One pad touches nothing.
    NoContact,
    /// The pads touch different objects.
    TwoObjects,
    /// Thinner than the closed gap.
    TooThin,
    /// The contact line leaves a friction cone by this angle, rad.
    OutsideCone(f64),
    /// The object's centre of mass lies this far to the side of the contact line: gravity
    /// and the shake turn it about the two contacts.
    OffAxis(f64),
}

/// Largest horizontal offset of the centre of mass across the line through the two
/// contacts, m.
pub const MAX_COM_OFFSET_M: f64 = 0.012;

/// The scene prepared for the metric: each object's shape and pose.
pub struct MetricScene {
    items: Vec<(u32, parry3d::shape::SharedShape, parry3d::math::Pose)>,
}

impl std::fmt::Debug for MetricScene {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("MetricScene").field("objects", &self.items.len()).finish()
    }
}

impl MetricScene {
    pub fn new(objects: &[SceneObject]) -> Result<Self, String> {
        let mut items = Vec::new();
        for o in objects.iter().filter(|o| o.in_workspace) {
            o.pose.validate()?;
            let (shape, local) = object_shape(&o.spec.shape)?;
            items.push((o.id, shape, to_parry(&o.pose.to_isometry()) * local));
        }
        Ok(Self { items })
    }
}

fn v(p: Point3<f64>) -> Vector {
    Vector::new(p.x as f32, p.y as f32, p.z as f32)
}

/// Clearance the open fingers need around an object on the way down, m.
pub const FINGER_CLEARANCE_M: f64 = 0.002;

/// The nominal verdict of one grasp (`z_m` must be set).
pub fn evaluate(scene: &MetricScene, g: &Grasp, jaw: &Jaw, friction: f64) -> Verdict {
    let z = g.z_m.unwrap_or(0.0);
    if z - jaw.pad_low < 0.001 {
        return Verdict::Collision("table");
    }
    let frame = Isometry3::from_parts(Translation3::new(g.x_m, g.y_m, z), top_down_rotation(g.angle_rad));
    // In the TCP frame z points down (toward the table); heights above the TCP are -z.
    let boxed = |cx: f64, cy: f64, zlo: f64, zhi: f64, hx: f64, hy: f64| {
        let c = frame * Point3::new(cx, cy, -(zlo + zhi) / 2.0);
        let pose = to_parry(&Isometry3::from_parts(c.coords.into(), frame.rotation));
        (Cuboid::new(Vector::new(hx as f32, hy as f32, ((zhi - zlo) / 2.0) as f32)), pose)
    };
    let open = jaw.open_gap / 2.0;
    let reach = 0.15; // the fingers sweep from this far above the TCP
    // The swept finger: from the pad face outward over the whole finger, widened by the
    // clearance on its outer side and across; the pad face itself stays where it is.
    let (c, t) = (FINGER_CLEARANCE_M, jaw.finger_thickness);
    let (half_x, half_y, centre) = (jaw.finger_width / 2.0 + c, (t + c) / 2.0, open + (t + c) / 2.0);
    let parts = [
        ("left finger", boxed(0.0, centre, -jaw.pad_low - c, reach, half_x, half_y)),
        ("right finger", boxed(0.0, -centre, -jaw.pad_low - c, reach, half_x, half_y)),
        ("palm", boxed(0.0, 0.0, jaw.palm_above, reach, 0.03, 0.05)),
    ];
    for (name, (cuboid, pose)) in &parts {
        for (_, shape, spose) in &scene.items {
            if intersection_test(pose, cuboid, spose, shape.as_ref()).is_ok_and(|r| r.intersecting) {
                return Verdict::Collision(name);
            }
        }
    }
    // Closing: rays across each pad face toward the other pad.
    // Per side: travel to the first contact, object, point, surface normal, and whether
    // the contact is at the pad's lower or upper edge (an edge contact feels the surface
    // normal; a contact inside the pad is a face contact along the pad normal).
    type Contact = (f64, u32, Point3<f64>, Vector3<f64>, bool);
    let side = |sign: f64| -> Option<Contact> {
        let mut best: Option<Contact> = None;
        for k in 0..4 {
            let h = -jaw.pad_low + 0.002 + (jaw.pad_high + jaw.pad_low - 0.004) * k as f64 / 3.0;
            for j in -1..=1 {
                let x = j as f64 * (jaw.pad_width / 2.0 - 0.002);
                let o = frame * Point3::new(x, sign * open, -h);
                let dir = frame.rotation * Vector3::new(0.0, -sign, 0.0);
                let ray = Ray::new(v(o), Vector::new(dir.x as f32, dir.y as f32, dir.z as f32));
                for (id, shape, spose) in &scene.items {
                    if let Some(hit) = shape.cast_ray_and_get_normal(spose, &ray, jaw.open_gap as f32, true) {
                        let t = hit.time_of_impact as f64;
                        if best.is_none_or(|b| t < b.0) {
                            let n = Vector3::new(hit.normal.x as f64, hit.normal.y as f64, hit.normal.z as f64);
                            best = Some((t, *id, o + dir * t, n, k == 0 || k == 3));
                        }
                    }
                }
            }
        }
        best
    };
    let (Some((tl, idl, pl, nl, el)), Some((tr, idr, pr, nr, er))) = (side(1.0), side(-1.0)) else {
        return Verdict::NoContact;
    };
    if idl != idr {
        return Verdict::TwoObjects;
    }
    let width = jaw.open_gap - tl - tr;
    if width < jaw.closed_gap + 0.001 {
        return Verdict::TooThin;
    }
    // Antipodality: the contact line against the closing axis.
    let axis = frame.rotation * Vector3::y();
    let line = (pl - pr).normalize();
    let angle = line.dot(&axis).abs().clamp(-1.0, 1.0).acos();
    let cone = friction.max(0.0).atan();
    // Each pad pushes along the closing axis: the surface normal at its contact must lie
    // inside the friction cone about that axis, or the surface wedges out of the grip.
    let wedge = |edge: bool, n: Vector3<f64>, toward: Vector3<f64>| {
        if edge { n.dot(&toward).clamp(-1.0, 1.0).acos() } else { 0.0 }
    };
    let worst = angle.max(wedge(el, nl, axis)).max(wedge(er, nr, -axis));
    if worst > cone {
        return Verdict::OutsideCone(worst - cone);
    }
    // Two contacts hold an object against rotation about the line through them only by
    // torsional friction, which small contact patches barely give: the centre of mass must
    // lie close to that line.
    if let Some((_, shape, spose)) = scene.items.iter().find(|(id, _, _)| *id == idl) {
        let c = *spose * shape.mass_properties(1.0).local_com;
        let com = Point3::new(c.x as f64, c.y as f64, c.z as f64);
        // Gravity's torque about the contact line is m g times the horizontal offset of the
        // centre of mass across the line (a centre of mass straight below it hangs stably).
        let across = Vector3::z().cross(&line);
        let off = if across.norm() > 1e-9 { (com - pr).dot(&across.normalize()).abs() } else { 0.0 };
        if off > MAX_COM_OFFSET_M {
            return Verdict::OffAxis(off);
        }
    }
    Verdict::Closure { object: idl, width_m: width }
}

/// Robust quality in [0, 1]: the share of perturbed copies in force closure.
pub fn robust_quality(scene: &MetricScene, g: &Grasp, jaw: &Jaw, p: &QualityParams, seed: u64) -> f64 {
    let mut r = Rng::new(seed);
    let mut ok = 0;
    for k in 0..p.samples {
        let mut q = g.clone();
        if k > 0 {
            q.x_m += p.sigma_xy_m * r.normal();
            q.y_m += p.sigma_xy_m * r.normal();
            q.angle_rad += p.sigma_angle_rad * r.normal();
            q.z_m = q.z_m.map(|z| z + p.sigma_z_m * r.normal());
        }
        let mu = if k > 0 { (p.friction + p.sigma_friction * r.normal()).max(0.05) } else { p.friction };
        if matches!(evaluate(scene, &q, jaw, mu), Verdict::Closure { .. }) {
            ok += 1;
        }
    }
    ok as f64 / p.samples.max(1) as f64
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::Pose;
    use crate::scene::{Category, Shape};

    fn boxed(x: f64, y: f64, half: [f64; 3]) -> SceneObject {
        let pose = Pose { position_m: [x, y, half[2]], orientation_xyzw: [0.0, 0.0, 0.0, 1.0] };
        SceneObject::plain(4, "b", Shape::Box { half_extents_m: half }, Category::Opaque, pose)
    }

    #[test]
    fn verdicts_of_good_and_bad_grasps() {
        let jaw = Jaw::sawyer(&Sawyer::load().expect("URDF"));
        assert!((jaw.pad_low - 0.0028).abs() < 1e-4 && (jaw.pad_high - 0.0342).abs() < 1e-4, "{jaw:?}");
        let scene = MetricScene::new(&[boxed(0.0, 0.0, [0.02, 0.015, 0.03])]).expect("scene");
        let g = |x: f64, a: f64, z: f64| Grasp { x_m: x, y_m: 0.0, angle_rad: a, z_m: Some(z), quality: None };
        // Across the 30 mm side: closure.
        let half_pi = std::f64::consts::FRAC_PI_2;
        assert!(matches!(evaluate(&scene, &g(0.0, half_pi, 0.02), &jaw, 0.75), Verdict::Closure { object: 4, .. }));
        // Across the 40 mm side (fits the 57 mm gap) also closes.
        assert!(matches!(evaluate(&scene, &g(0.0, 0.0, 0.02), &jaw, 0.75), Verdict::Closure { .. }));
        // On the empty table: no contact.
        assert_eq!(evaluate(&scene, &g(0.12, 0.0, 0.02), &jaw, 0.75), Verdict::NoContact);
        // Too low: the table.
        assert_eq!(evaluate(&scene, &g(0.0, half_pi, 0.001), &jaw, 0.75), Verdict::Collision("table"));
        // A box wider than the open gap: the fingers land on it.
        let wide = MetricScene::new(&[boxed(0.0, 0.0, [0.04, 0.04, 0.03])]).expect("scene");
        assert!(matches!(evaluate(&wide, &g(0.0, 0.0, 0.02), &jaw, 0.75), Verdict::Collision(_)));
        let p = QualityParams::default();
        assert!(robust_quality(&scene, &g(0.0, half_pi, 0.02), &jaw, &p, 1) > 0.9);
        assert!(robust_quality(&scene, &g(0.12, 0.0, 0.02), &jaw, &p, 1) < 0.1);
    }
}
