//! The grasp label metric: is a top-down parallel-jaw grasp (x, y, theta, z) robust, from
//! the scene's true geometry alone? Dex-Net style, adapted to flat pads:
//!
//! 1. the open fingers and the palm must not hit any object on the way down (with
//!    clearances), and the pads must stay above the table;
//! 2. closing: each pad's first contact is found with a grid of rays across the pad; both
//!    pads must touch the same object, and the width between them must exceed the closed
//!    gap (else the object slips through);
//! 3. antipodality: a surface met by a pad edge must face the pad within the friction
//!    cone (else it wedges out), and the line between the two contacts must lie inside both
//!    cones; if only the line is outside, the squeeze turns the object about the vertical
//!    toward a narrower width (a box squares up) and the contacts are found again there.
//! 4. the centre of mass must lie near the contact line (gravity turns the object about it);
//! 5. robustness: the fraction of perturbed copies of the grasp (position, depth, angle,
//!    friction) that pass 1-4.

use nalgebra::{Isometry3, Point3, Translation3, Vector3};
use parry3d::math::Vector;
use parry3d::query::{Ray, intersection_test};
use parry3d::shape::Cuboid;

use crate::geometry::top_down_rotation;
use crate::msg::Grasp;
use crate::rng::Rng;
use crate::robot::{Primitive, Sawyer};
use crate::scene::{ObjectError, SceneObject};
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

/// Robustness (the share of perturbed copies that hold) at or above which a grasp is
/// labelled good: Dex-Net's robust-metric threshold of 0.5, the one rule that labels the
/// teacher's data (`glint_perception::train::is_robust`) and that `check labels` scores.
pub const ROBUST_THRESHOLD: f64 = crate::paper::ROBUST_THRESHOLD;

impl Default for QualityParams {
    fn default() -> Self {
        Self {
            friction: 0.75,
            samples: 16,
            sigma_xy_m: 0.003,
            sigma_z_m: 0.002,
            sigma_angle_rad: 0.05,
            sigma_friction: 0.1,
            robust_threshold: ROBUST_THRESHOLD,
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
        /// Largest contact patch extent of the two pads, m.
        patch_m: f64,
        /// Horizontal offset of the centre of mass across the contact line, m.
        com_offset_m: f64,
        /// Angle of the contact line to the closing axis and the larger angle of a surface
        /// normal at an edge contact to it, rad.
        line_rad: f64,
        wedge_rad: f64,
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
    items: Vec<Item>,
}

/// One object of a [`MetricScene`].
struct Item {
    id: u32,
    shape: parry3d::shape::SharedShape,
    pose: parry3d::math::Pose,
    /// Centre of mass in the shape's frame (computed once: a hull's takes a while).
    com: Vector,
}

impl Item {
    /// The pose turned by `angle` about the vertical through the centre of mass.
    fn turned(&self, angle: f64) -> parry3d::math::Pose {
        let c = self.pose * self.com;
        let spin = to_parry(&Isometry3::rotation(Vector3::z() * angle));
        parry3d::math::Pose::from_translation(c) * spin * parry3d::math::Pose::from_translation(-c) * self.pose
    }
}

impl std::fmt::Debug for MetricScene {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("MetricScene").field("objects", &self.items.len()).finish()
    }
}

impl MetricScene {
    /// The width of object `id` along `axis` as a function of a turn about the vertical
    /// through its centre of mass (None if the object is unknown or has no support map).
    fn width_across(&self, id: u32, axis: &Vector3<f64>) -> Option<impl Fn(f64) -> f64 + '_> {
        let item = self.items.iter().find(|i| i.id == id)?;
        let map = item.shape.as_support_map()?;
        let d = Vector::new(axis.x as f32, axis.y as f32, axis.z as f32);
        Some(move |angle: f64| {
            let p = item.turned(angle);
            let far = map.support_point(&p, d);
            let near = map.support_point(&p, -d);
            (far - near).dot(d) as f64
        })
    }

    pub fn new(objects: &[SceneObject]) -> Result<Self, ObjectError> {
        let mut items = Vec::new();
        for o in objects.iter().filter(|o| o.in_workspace) {
            o.pose.validate().map_err(|e| ObjectError::new(&o.spec.name, e))?;
            let (shape, local) = object_shape(&o.spec.shape).map_err(|e| ObjectError::new(&o.spec.name, e))?;
            let com = shape.mass_properties(1.0).local_com;
            items.push(Item { id: o.id, shape, pose: to_parry(&o.pose.to_isometry()) * local, com });
        }
        Ok(Self { items })
    }
}

fn v(p: Point3<f64>) -> Vector {
    Vector::new(p.x as f32, p.y as f32, p.z as f32)
}

/// Clearance the open fingers need around an object on the way down, m: on the finger's
/// outer side and across it, and on its inner (pad) face. The arm counts a finger within
/// 1 mm of an object as a collision.
pub const FINGER_CLEARANCE_M: f64 = 0.002;
pub const PAD_CLEARANCE_M: f64 = 0.001;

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
    // clearances.
    let (c, ci, t) = (FINGER_CLEARANCE_M, PAD_CLEARANCE_M, jaw.finger_thickness);
    let (half_x, half_y, centre) = (jaw.finger_width / 2.0 + c, (t + c + ci) / 2.0, open - ci + (t + c + ci) / 2.0);
    let parts = [
        ("left finger", boxed(0.0, centre, -jaw.pad_low - c, reach, half_x, half_y)),
        ("right finger", boxed(0.0, -centre, -jaw.pad_low - c, reach, half_x, half_y)),
        ("palm", boxed(0.0, 0.0, jaw.palm_above, reach, 0.03, 0.05)),
    ];
    for (name, (cuboid, pose)) in &parts {
        for item in &scene.items {
            if intersection_test(pose, cuboid, &item.pose, item.shape.as_ref()).is_ok_and(|r| r.intersecting) {
                return Verdict::Collision(name);
            }
        }
    }
    // Closing. A contact line outside the friction cone makes the pads slide over the
    // object; for a squeeze on the table that turns the object about the vertical toward
    // a narrower width across the jaw (a box squares up against the pads) until the line
    // falls inside the cone or the width stops shrinking (Goldberg's squeeze grasp). The
    // turn is followed in steps of SQUEEZE_STEP_RAD, up to a quarter turn.
    let (verdict, slide) = close(scene, &frame, jaw, friction, None);
    let Some(object) = slide else { return verdict };
    let axis = frame.rotation * Vector3::y();
    let Some(width) = scene.width_across(object, &axis) else { return verdict };
    let step = if width(SQUEEZE_STEP_RAD) <= width(-SQUEEZE_STEP_RAD) { SQUEEZE_STEP_RAD } else { -SQUEEZE_STEP_RAD };
    let mut last = width(0.0);
    for k in 1..=(std::f64::consts::FRAC_PI_2 / SQUEEZE_STEP_RAD) as usize {
        let angle = step * k as f64;
        let w = width(angle);
        if w >= last - 1e-6 {
            break;
        }
        last = w;
        let (v, slide) = close(scene, &frame, jaw, friction, Some((object, angle)));
        if slide.is_none() {
            return v;
        }
    }
    verdict
}

/// Step of the squeeze turn followed by [`evaluate`], rad.
pub const SQUEEZE_STEP_RAD: f64 = 0.05;

/// The pads closing on the scene, with object `turn.0` (if any) turned by `turn.1` about
/// the vertical through its centre of mass. Returns the verdict and, when the contact line
/// lies outside the friction cone (the pads slide over the object), the object.
fn close(
    scene: &MetricScene,
    frame: &Isometry3<f64>,
    jaw: &Jaw,
    friction: f64,
    turn: Option<(u32, f64)>,
) -> (Verdict, Option<u32>) {
    let open = jaw.open_gap / 2.0;
    let pose = |item: &Item| match turn {
        Some((t, a)) if t == item.id => item.turned(a),
        _ => item.pose,
    };
    // Rays across each pad face toward the other pad.
    // Per side: travel to the first contact, object, point, surface normal, and whether
    // the contact is at the pad's lower or upper edge (an edge contact feels the surface
    // normal; a contact inside the pad is a face contact along the pad normal).
    type Contact = (f64, u32, Point3<f64>, Vector3<f64>, bool);
    const ROWS: usize = 5;
    // Per side: the first contact, and the extent of the patch the pad touches there
    // (hit points within 0.5 mm of the first contact's travel, on the same object).
    let side = |sign: f64| -> Option<(Contact, f64)> {
        // Each ray's first hit, with the pad row it came from.
        let mut hits: Vec<(usize, Contact)> = Vec::new();
        for k in 0..ROWS {
            let h = -jaw.pad_low + 0.002 + (jaw.pad_high + jaw.pad_low - 0.004) * k as f64 / (ROWS - 1) as f64;
            for j in -1..=1 {
                let x = j as f64 * (jaw.pad_width / 2.0 - 0.002);
                let o = frame * Point3::new(x, sign * open, -h);
                let dir = frame.rotation * Vector3::new(0.0, -sign, 0.0);
                let ray = Ray::new(v(o), Vector::new(dir.x as f32, dir.y as f32, dir.z as f32));
                let mut best: Option<Contact> = None;
                for item in &scene.items {
                    if let Some(hit) = item.shape.cast_ray_and_get_normal(&pose(item), &ray, jaw.open_gap as f32, true)
                    {
                        let t = hit.time_of_impact as f64;
                        if best.is_none_or(|b| t < b.0) {
                            let n = Vector3::new(hit.normal.x as f64, hit.normal.y as f64, hit.normal.z as f64);
                            best = Some((t, item.id, o + dir * t, n, k == 0 || k == ROWS - 1));
                        }
                    }
                }
                hits.extend(best.map(|b| (k, b)));
            }
        }
        let &(row, mut first) = hits.iter().min_by(|a, b| a.1.0.total_cmp(&b.1.0))?;
        let near = |c: &Contact| c.1 == first.1 && c.0 <= first.0 + 0.0005;
        // A surface the pad meets over more than one row (a face, or a box's vertical edge)
        // is not met by the pad's edge alone, whichever row's ray saw it first.
        if first.4 && hits.iter().any(|(k, c)| *k != row && near(c)) {
            first.4 = false;
        }
        let patch: Vec<Point3<f64>> = hits.iter().filter(|(_, c)| near(c)).map(|(_, c)| c.2).collect();
        let extent = patch.iter().flat_map(|a| patch.iter().map(move |b| (a - b).norm())).fold(0.0, f64::max);
        // The pad pushes through the middle of the patch it touches.
        first.2 = Point3::from(patch.iter().fold(Vector3::zeros(), |a, p| a + p.coords) / patch.len().max(1) as f64);
        Some((first, extent))
    };
    let (Some(((tl, idl, pl, nl, el), xl)), Some(((tr, idr, pr, nr, er), xr))) = (side(1.0), side(-1.0)) else {
        return (Verdict::NoContact, None);
    };
    if idl != idr {
        return (Verdict::TwoObjects, None);
    }
    let width = jaw.open_gap - tl - tr;
    if width < jaw.closed_gap + 0.001 {
        return (Verdict::TooThin, None);
    }
    // Each pad pushes along the closing axis: the surface normal at an edge contact must lie
    // inside the friction cone about that axis, or the surface wedges out of the grip.
    let axis = frame.rotation * Vector3::y();
    let wedge = |edge: bool, n: Vector3<f64>, toward: Vector3<f64>| {
        if edge { n.dot(&toward).clamp(-1.0, 1.0).acos() } else { 0.0 }
    };
    let cone = friction.max(0.0).atan();
    let we = wedge(el, nl, axis).max(wedge(er, nr, -axis));
    if we > cone {
        return (Verdict::OutsideCone(we - cone), None);
    }
    // Antipodality: the contact line against the closing axis.
    let line = (pl - pr).normalize();
    let angle = line.dot(&axis).abs().clamp(-1.0, 1.0).acos();
    if angle > cone {
        return (Verdict::OutsideCone(angle - cone), Some(idl));
    }
    // Two contacts hold an object against rotation about the line through them only by
    // torsional friction, which small contact patches barely give: the centre of mass must
    // lie close to that line.
    let Some(item) = scene.items.iter().find(|i| i.id == idl) else {
        return (Verdict::NoContact, None);
    };
    let c = pose(item) * item.com;
    let com = Point3::new(c.x as f64, c.y as f64, c.z as f64);
    // Gravity's torque about the contact line is m g times the horizontal offset of the
    // centre of mass across the line (a centre of mass straight below it hangs stably).
    let across = Vector3::z().cross(&line);
    let off = if across.norm() > 1e-9 { (com - pr).dot(&across.normalize()).abs() } else { 0.0 };
    if off > MAX_COM_OFFSET_M {
        return (Verdict::OffAxis(off), None);
    }
    let verdict = Verdict::Closure {
        object: idl,
        width_m: width,
        patch_m: xl.max(xr),
        com_offset_m: off,
        line_rad: angle,
        wedge_rad: we,
    };
    (verdict, None)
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

    /// The paper's (Dex-Net's) label threshold, defined once: the metric's parameters use
    /// it, and the teacher's labelling reads the same constant.
    #[test]
    fn the_label_rule_is_robustness_one_half_in_one_place() {
        assert_eq!(ROBUST_THRESHOLD, 0.5);
        assert_eq!(QualityParams::default().robust_threshold, ROBUST_THRESHOLD);
    }

    fn boxed(x: f64, y: f64, half: [f64; 3]) -> SceneObject {
        let pose = Pose { position_m: [x, y, half[2]], orientation_xyzw: [0.0, 0.0, 0.0, 1.0] };
        SceneObject::plain(4, "b", Shape::Box { half_extents_m: half }, Category::Opaque, pose)
    }

    #[test]
    fn a_scene_with_a_broken_object_names_it_and_its_fault() {
        let mut b = boxed(0.0, 0.0, [0.02, 0.015, 0.03]);
        b.pose.orientation_xyzw = [0.0; 4];
        let Err(e) = MetricScene::new(&[b]) else { panic!("a zero quaternion is refused") };
        assert_eq!(e.name, "b");
        assert!(matches!(e.fault, crate::scene::ObjectFault::Pose(crate::geometry::PoseError::Norm(_))), "{e}");
        let hull =
            SceneObject::plain(5, "empty", Shape::ConvexHull { points_m: vec![] }, Category::Opaque, Pose::default());
        let Err(e) = MetricScene::new(&[hull]) else { panic!("a hull of no points is refused") };
        assert_eq!(e.fault, crate::scene::ObjectFault::Shape(crate::scene::ShapeError::DegenerateHull), "{e}");
    }

    #[test]
    fn verdicts_of_good_and_bad_grasps() {
        let jaw = Jaw::sawyer(&Sawyer::load().expect("URDF"));
        assert!((jaw.pad_low - 0.0028).abs() < 1e-4 && (jaw.pad_high - 0.0342).abs() < 1e-4, "{jaw:?}");
        let scene = MetricScene::new(&[boxed(0.0, 0.0, [0.02, 0.015, 0.03])]).expect("scene");
        let g = |x: f64, a: f64, z: f64| Grasp {
            x_m: x,
            y_m: 0.0,
            angle_rad: a,
            z_m: Some(z),
            quality: None,
            ray_from_m: None,
        };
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

    #[test]
    fn the_squeeze_turns_a_box_met_at_an_angle_until_the_pads_square_it_up() {
        let jaw = Jaw::sawyer(&Sawyer::load().expect("URDF"));
        let scene = MetricScene::new(&[boxed(0.0, 0.0, [0.02, 0.015, 0.03])]).expect("scene");
        let angle = std::f64::consts::FRAC_PI_2 + 40f64.to_radians();
        let g = Grasp { x_m: 0.0, y_m: 0.0, angle_rad: angle, z_m: Some(0.02), quality: None, ray_from_m: None };
        // Where the pads first meet it (at friction 0.2), near the box's opposite corners:
        // a contact line outside the friction cone...
        let frame = Isometry3::from_parts(Translation3::new(0.0, 0.0, 0.02), top_down_rotation(angle));
        let (first, slide) = close(&scene, &frame, &jaw, 0.2, None);
        assert!(matches!(first, Verdict::OutsideCone(_)) && slide.is_some(), "{first:?}");
        // ...but squeezing turns it toward a narrower width until it holds.
        assert!(matches!(evaluate(&scene, &g, &jaw, 0.2), Verdict::Closure { object: 4, .. }));
    }

    #[test]
    fn open_fingers_need_clearance_on_their_pad_side_too() {
        let jaw = Jaw::sawyer(&Sawyer::load().expect("URDF"));
        let g = Grasp { x_m: 0.0, y_m: 0.0, angle_rad: 0.0, z_m: Some(0.02), quality: None, ray_from_m: None };
        let open = jaw.open_gap / 2.0;
        // A box reaching to within half a millimetre of each open pad face: a real arm's
        // fingers would brush it on the way down.
        let tight = MetricScene::new(&[boxed(0.0, 0.0, [open - 0.0005, 0.015, 0.03])]).expect("scene");
        assert!(matches!(evaluate(&tight, &g, &jaw, 0.75), Verdict::Collision("left finger" | "right finger")));
        // Three millimetres of room: it closes.
        let room = MetricScene::new(&[boxed(0.0, 0.0, [open - 0.003, 0.015, 0.03])]).expect("scene");
        assert!(matches!(evaluate(&room, &g, &jaw, 0.75), Verdict::Closure { .. }));
    }
}
