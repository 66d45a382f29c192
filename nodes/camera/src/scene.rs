//! What the camera sees: the scene state turned into ray-castable surfaces with
//! materials. The table and the walls are analytic; objects and robot links are parry
//! shapes behind bounding-sphere tests.

use parry3d::math::{Pose, Vector};
use parry3d::query::Ray;
use parry3d::shape::{ShapeType, SharedShape};

use glint_shared::cell::CellGeometry;
use glint_shared::geometry::PoseError;
use glint_shared::msg::SceneState;
use glint_shared::robot::{ARM_LINKS, Sawyer};
use glint_shared::scene::{Category, ObjectError, Pattern, Shape, ShapeError};
use glint_shared::shapes::{object_shape, primitive_shape, to_parry};

use crate::convex::Convex;
use crate::revolved::Revolved;

mod fixed;
mod lanes;
mod slab;
mod texture;

use lanes::SphereLanes;
pub(crate) use slab::{Slab, slab_hit};
use slab::{inside, reaches, segment_box, separated};
pub use texture::table_texture;
pub(crate) use texture::value_noise;

/// Optical behaviour of a surface.
#[derive(Debug, Clone)]
pub enum Optics {
    /// Lambertian with a printed pattern (object frame coordinates).
    Diffuse { albedo: [f32; 3], pattern: Pattern },
    /// Glass or clear plastic.
    Glass { ior: f32, tint: [f32; 3] },
    /// Metal: reflectance at normal incidence and roughness.
    Metal { f0: [f32; 3], roughness: f32 },
}

/// Which kind of thing a surface belongs to (for masks and metrics).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Surface {
    Table,
    Wall,
    Robot,
    /// Index into [`RenderScene::objects`].
    Object(usize),
}

impl Surface {
    /// Mask code: 0 table (or nothing), 1 wall, 2 robot, 10 + i object i.
    pub fn code(self) -> u16 {
        match self {
            Surface::Table => 0,
            Surface::Wall => 1,
            Surface::Robot => 2,
            Surface::Object(i) => 10 + i as u16,
        }
    }

    /// The surface of a code of the cell's fixed parts or the arm ([`Self::code`] 0, 1
    /// or 2; None for an object's).
    pub fn fixed_of_code(code: u16) -> Option<Surface> {
        match code {
            0 => Some(Surface::Table),
            1 => Some(Surface::Wall),
            2 => Some(Surface::Robot),
            _ => None,
        }
    }
}

/// What a ray is cast against.
#[derive(Debug, Clone)]
pub enum Geom {
    /// A parry shape (boxes, cylinders, hulls, robot parts).
    Shape(SharedShape),
    /// An exact surface of revolution (household containers and pieces).
    Revolved(Revolved),
    /// A cylinder or convex hull cast in closed form (parry would iterate GJK).
    Convex(Convex),
}

impl Geom {
    /// First crossing along o + t d, t in (EPS, max_t]: distance and a unit normal of
    /// either orientation.
    fn cast(&self, pose: &Pose, o: Vector, d: Vector, max_t: f32, solid: bool) -> Option<(f32, Vector)> {
        match self {
            Geom::Shape(s) => s
                .cast_ray_and_get_normal(pose, &Ray::new(o, d), max_t, solid)
                .filter(|h| h.time_of_impact > EPS || !solid)
                .map(|h| (h.time_of_impact, h.normal)),
            Geom::Revolved(r) => r.cast(pose, o, d, if solid { EPS } else { 1e-7 }, max_t),
            Geom::Convex(c) => c.cast(pose, o, d, max_t, solid, EPS),
        }
    }

    /// A parry shape, in closed form where there is one.
    fn of_shape(s: SharedShape) -> Self {
        Convex::from_shape(&s).map_or(Geom::Shape(s), Geom::Convex)
    }

    /// Whether anything lies along o + t d, t in (EPS, max_t].
    fn hits(&self, pose: &Pose, o: Vector, d: Vector, max_t: f32) -> bool {
        match self {
            Geom::Shape(s) => s.cast_ray(pose, &Ray::new(o, d), max_t, true).is_some_and(|toi| toi > EPS),
            Geom::Revolved(r) => r.hits(pose, o, d, EPS, max_t),
            Geom::Convex(c) => c.cast(pose, o, d, max_t, true, EPS).is_some(),
        }
    }
}

/// One ray-castable item.
#[derive(Debug, Clone)]
pub struct Item {
    pub geom: Geom,
    /// World from shape.
    pub pose: Pose,
    /// World from object frame (patterns are printed in it).
    pub frame: Pose,
    pub center: Vector,
    pub radius: f32,
    pub optics: Optics,
    pub surface: Surface,
    /// Convex: a ray that leaves a point of its surface outward cannot meet it again.
    pub convex: bool,
}

/// What may stand between a point and an area light ([`RenderScene::area_blockers`]).
#[derive(Debug, Clone, Default)]
pub struct Blockers {
    /// Whether a wall may.
    pub walls: bool,
    /// The items that may (inline up to 16: no allocation per shading point in a
    /// typical scene; 32-bit indices keep it small, as it is returned by value for every
    /// shading point and grid node).
    pub items: smallvec::SmallVec<[u32; 16]>,
}

/// A ray hit.
#[derive(Debug, Clone, Copy)]
pub struct Hit {
    pub t: f32,
    pub point: Vector,
    /// Unit normal facing the incoming ray.
    pub normal: Vector,
    pub surface: Surface,
    /// Index into `items` (None for the table and walls).
    pub item: Option<usize>,
}

#[derive(Debug, Clone)]
pub struct RenderScene {
    pub items: Vec<Item>,
    /// Object indices of `items` (object i is `items[objects[i]]`), with names.
    pub objects: Vec<(usize, String, Category)>,
    walls: Vec<Slab>,
    /// Table top half extents (z = 0).
    table_half: [f32; 2],
    pub table_albedo: [f32; 3],
    pub wall_albedo: [f32; 3],
    /// Items from this index on are robot parts, grouped by link: a ray that misses a
    /// group's sphere skips the whole link.
    robot_from: usize,
    robot_groups: Vec<(usize, usize, Vector, f32)>,
    /// The objects' bounding spheres and the arm's link groups', on SIMD lanes.
    object_lanes: SphereLanes,
    group_lanes: SphereLanes,
}

const EPS: f32 = 1e-4;

fn sphere_hit(c: Vector, r: f32, o: Vector, d: Vector, max_t: f32) -> bool {
    let oc = c - o;
    let tc = oc.dot(d);
    let d2 = oc.length_squared() - tc * tc;
    d2 <= r * r && tc + r >= 0.0 && tc - r <= max_t
}

/// What makes a published scene state unrenderable.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SceneError {
    #[error(transparent)]
    Object(#[from] ObjectError),
    #[error("link {name}: {fault}")]
    Link { name: String, fault: PoseError },
}

impl RenderScene {
    /// Builds the scene a camera sees from a published scene state. `skip` leaves out
    /// the object with that instance id (for with/without comparisons).
    pub fn new(state: &SceneState, cell: &CellGeometry, robot: &Sawyer, skip: Option<u32>) -> Result<Self, SceneError> {
        let mut items = Vec::new();
        let mut objects = Vec::new();
        for o in state.objects.iter().filter(|o| o.in_workspace && Some(o.id) != skip) {
            o.pose.validate().map_err(|e| ObjectError::new(&o.spec.name, e))?;
            let named = |e: ShapeError| ObjectError::new(&o.spec.name, e);
            let (geom, local) = match &o.spec.shape {
                Shape::Revolved { profile_m, wall_m, open_top } => {
                    (Geom::Revolved(Revolved::new(profile_m, *wall_m, *open_top).map_err(named)?), Pose::IDENTITY)
                }
                other => {
                    let (shape, local) = object_shape(other).map_err(named)?;
                    (Geom::of_shape(shape), local)
                }
            };
            let frame = to_parry(&o.pose.to_isometry());
            let m = &o.spec.material;
            let c = |v: [f64; 3]| [v[0] as f32, v[1] as f32, v[2] as f32];
            let optics = match m.category {
                Category::Opaque => Optics::Diffuse { albedo: c(m.color_rgb), pattern: m.pattern.clone() },
                Category::Transparent => Optics::Glass { ior: m.ior as f32, tint: c(m.color_rgb) },
                Category::Specular => Optics::Metal { f0: c(m.color_rgb), roughness: m.roughness as f32 },
            };
            objects.push((items.len(), o.spec.name.clone(), m.category));
            let surface = Surface::Object(objects.len() - 1);
            items.push(item(geom, frame * local, frame, optics, surface));
        }
        let robot_from = items.len();
        let mut robot_groups = Vec::new();
        // The robot, as far as the scene state tells its pose (links and hand).
        let robot_optics = Optics::Diffuse { albedo: [0.45, 0.06, 0.05], pattern: Pattern::Plain };
        for (li, cols) in robot.link_colliders.iter().enumerate() {
            let Some(lp) = state.links.iter().find(|l| l.name == ARM_LINKS[li]) else { continue };
            lp.pose.validate().map_err(|fault| SceneError::Link { name: lp.name.clone(), fault })?;
            let link = lp.pose.to_isometry();
            let mut all: Vec<_> = cols.iter().map(|c| (link * c.origin, c.primitive.clone())).collect();
            if li == 8 {
                all.extend(robot.gripper_body.iter().map(|c| (link * c.origin, c.primitive.clone())));
                let open = ((state.finger_gap_m - robot.closed_gap_m) / 2.0).clamp(0.0, robot.finger_travel_m);
                for sign in [1.0, -1.0] {
                    let slide = nalgebra::Translation3::new(0.0, sign * open, 0.0);
                    for c in &robot.finger {
                        let mut o = c.origin;
                        o.translation.vector.y *= sign;
                        all.push((link * robot.hand_to_finger * slide * o, c.primitive.clone()));
                    }
                }
            }
            let first = items.len();
            for (iso, prim) in all {
                let (shape, pose) = primitive_shape(&iso, &prim);
                let gray = Optics::Diffuse { albedo: [0.2, 0.2, 0.22], pattern: Pattern::Plain };
                let optics = if li >= 7 { gray } else { robot_optics.clone() };
                items.push(item(Geom::of_shape(shape), pose, pose, optics, Surface::Robot));
            }
            if items.len() > first {
                let (c, r) = group_sphere(&items[first..]);
                robot_groups.push((first, items.len(), c, r));
            }
        }
        let walls = cell
            .walls
            .iter()
            .map(|w| {
                let lo = w.center - w.half;
                let hi = w.center + w.half;
                Slab {
                    lo: Vector::new(lo.x as f32, lo.y as f32, lo.z as f32),
                    hi: Vector::new(hi.x as f32, hi.y as f32, hi.z as f32),
                }
            })
            .collect();
        let spheres: Vec<(Vector, f32)> = items[..robot_from].iter().map(|it| (it.center, it.radius)).collect();
        let groups: Vec<(Vector, f32)> = robot_groups.iter().map(|&(_, _, c, r)| (c, r)).collect();
        Ok(Self {
            object_lanes: SphereLanes::new(&spheres),
            group_lanes: SphereLanes::new(&groups),
            items,
            objects,
            walls,
            table_half: [cell.table.half.x as f32, cell.table.half.y as f32],
            table_albedo: [0.56, 0.52, 0.46],
            wall_albedo: [0.62, 0.63, 0.65],
            robot_from,
            robot_groups,
        })
    }

    /// First hit along o + t d, t in (0, max_t]; `skip` ignores one item.
    pub fn cast(&self, o: Vector, d: Vector, max_t: f32, skip: Option<usize>) -> Option<Hit> {
        let mut best: Option<Hit> = None;
        let mut max_t = max_t;
        // Table top.
        if d.z < -1e-6 && o.z > 0.0 {
            let t = -o.z / d.z;
            let p = o + d * t;
            if t <= max_t && p.x.abs() <= self.table_half[0] && p.y.abs() <= self.table_half[1] {
                max_t = t;
                best = Some(Hit { t, point: p, normal: Vector::Z, surface: Surface::Table, item: None });
            }
        }
        for w in &self.walls {
            // max_t shrinks as walls are met: the segment's box is taken at each.
            if !reaches(w, segment_box(o, d, max_t)) {
                continue;
            }
            if let Some((t, n)) = slab_hit(w, o, d, max_t) {
                max_t = t;
                best = Some(Hit { t, point: o + d * t, normal: n, surface: Surface::Wall, item: None });
            }
        }
        self.any_candidate(o, d, max_t, |i| {
            let it = &self.items[i];
            if Some(i) == skip || !sphere_hit(it.center, it.radius, o, d, max_t) {
                return false;
            }
            if let Some((t, normal)) = it.geom.cast(&it.pose, o, d, max_t, true) {
                max_t = t;
                let n = if normal.dot(d) > 0.0 { -normal } else { normal };
                best = Some(Hit { t: max_t, point: o + d * max_t, normal: n, surface: it.surface, item: Some(i) });
            }
            false
        });
        best
    }

    /// Calls `f` on the indices of the items a ray (up to `max_t`) may hit, in order,
    /// until it returns true (then true): the objects whose bounding sphere it meets,
    /// and the parts of the robot links whose group sphere its line passes through
    /// (spheres on SIMD lanes, [`SphereLanes`]: this runs for every ray of the frame).
    fn any_candidate(&self, o: Vector, d: Vector, max_t: f32, mut f: impl FnMut(usize) -> bool) -> bool {
        self.object_lanes.any(o, d, max_t, &mut f) || self.any_arm_candidate(o, d, f)
    }

    /// [`Self::any_candidate`] over the arm's parts alone.
    fn any_arm_candidate(&self, o: Vector, d: Vector, mut f: impl FnMut(usize) -> bool) -> bool {
        self.group_lanes.any(o, d, f32::INFINITY, |g| {
            let (a, b, ..) = self.robot_groups[g];
            (a..b).any(&mut f)
        })
    }

    /// Where a ray that starts inside item `i` leaves it: distance and outward normal.
    pub fn exit(&self, i: usize, o: Vector, d: Vector) -> Option<(f32, Vector)> {
        let it = &self.items[i];
        let (t, normal) = it.geom.cast(&it.pose, o, d, 1.0, false)?;
        let n = if normal.dot(d) < 0.0 { -normal } else { normal };
        Some((t, n))
    }

    /// What might stand between p and some point of a horizontal square light of half
    /// side `half` centred at q: None when nothing can (every segment from p to the
    /// square is clear), else whether a wall may and the items whose bounding sphere
    /// meets the cone from p to the square. The cone is widened around the axis p -> q by
    /// the square's half diagonal, in proportion to the distance. `own`: the item p lies
    /// on, left out when it is convex (p is nudged off its surface, and only light from
    /// in front of it counts).
    pub fn area_blockers(&self, p: Vector, q: Vector, half: f32, own: Option<usize>) -> Option<Blockers> {
        let (d, len, spread) = cone(p, q, half)?;
        let sphere = |c: Vector, r: f32| in_cone(p, d, len, spread, c, r);
        let wall = self.walls.iter().filter(|w| !separated(w, p, q, half)).any(|w| {
            let top = if d.z > 1e-6 { ((w.hi.z - p.z) / d.z).clamp(0.0, len) } else { len };
            let grow = Vector::new(spread * top, spread * top, 0.0);
            let s = Slab { lo: w.lo - grow, hi: w.hi + grow };
            inside(&s, p) || slab_hit(&s, p, d, len).is_some()
        });
        // Objects; the robot's parts only where their link's sphere is in the cone.
        let skip = own.filter(|&i| self.items[i].convex);
        let mut items: smallvec::SmallVec<[u32; 16]> = smallvec::SmallVec::new();
        self.object_lanes.any_in_cone(p, d, len, spread, |i| {
            if Some(i) != skip {
                items.push(i as u32);
            }
            false
        });
        self.group_lanes.any_in_cone(p, d, len, spread, |g| {
            let (a, b, ..) = self.robot_groups[g];
            let near = |i: &usize| Some(*i) != skip && sphere(self.items[*i].center, self.items[*i].radius);
            items.extend((a..b).filter(near).map(|i| i as u32));
            false
        });
        (wall || !items.is_empty()).then_some(Blockers { walls: wall, items })
    }

    /// [`Self::blocked`] for a segment inside the cone `b` came from
    /// ([`Self::area_blockers`]): the table, the walls if they may, and its items only.
    pub fn blocked_among(&self, b: &Blockers, p: Vector, q: Vector) -> bool {
        let Some((d, len)) = self.blocked_frame(p, q) else { return false };
        self.blocked_among_along(b, p, d, len)
    }

    /// [`Self::blocked_among`] for the segment p + t d, t in (0, len], its direction
    /// and length already known (a segment shorter than the frame's epsilon is clear,
    /// as there).
    pub fn blocked_among_along(&self, b: &Blockers, p: Vector, d: Vector, len: f32) -> bool {
        len >= EPS
            && (self.blocked_table(p, d, len)
                || (b.walls && self.blocked_walls(p, d, len))
                || b.items.iter().any(|&i| self.item_blocks(i as usize, p, d, len)))
    }

    /// Whether item `i` stands on the segment p + t d, t in (EPS, len].
    fn item_blocks(&self, i: usize, p: Vector, d: Vector, len: f32) -> bool {
        let it = &self.items[i];
        sphere_hit(it.center, it.radius, p, d, len) && it.geom.hits(&it.pose, p, d, len)
    }

    /// The unit direction and length of p -> q (None when they meet).
    fn blocked_frame(&self, p: Vector, q: Vector) -> Option<(Vector, f32)> {
        let d = q - p;
        let len = d.length();
        (len >= EPS).then(|| (d / len, len))
    }

    /// Whether the table top stands on the segment p + t d, t in (0, len).
    fn blocked_table(&self, p: Vector, d: Vector, len: f32) -> bool {
        if d.z < 0.0 && p.z > 0.0 && -p.z / d.z < len {
            let h = p + d * (-p.z / d.z);
            return h.x.abs() <= self.table_half[0] && h.y.abs() <= self.table_half[1];
        }
        false
    }

    /// Whether a wall stands on the segment p + t d, t in (0, len). A wall the
    /// segment's bounding box does not reach cannot (six comparisons before the slab
    /// test's divisions; the shadow rays of a frame pass most walls this way).
    fn blocked_walls(&self, p: Vector, d: Vector, len: f32) -> bool {
        let bounds = segment_box(p, d, len);
        self.walls.iter().any(|w| reaches(w, bounds) && slab_hit(w, p, d, len).is_some())
    }

    /// Whether the straight segment p -> q meets any surface at all (glass included):
    /// light that crosses glass is bent, so it does not arrive along the straight line.
    pub fn blocked(&self, p: Vector, q: Vector) -> bool {
        let Some((d, len)) = self.blocked_frame(p, q) else { return false };
        self.fixed_blocks(p, d, len) || self.objects_block(p, d, len)
    }

    /// The walls as boxes: their low and high corners.
    pub fn wall_boxes(&self) -> impl Iterator<Item = (Vector, Vector)> + '_ {
        self.walls.iter().map(|w| (w.lo, w.hi))
    }

    /// Items that are glass or metal (they bend or mirror the projector's light).
    /// Whether the ray o + t d, t up to `max_t`, can have item `i` as its first hit:
    /// false only where [`Self::cast`] with that reach or less cannot return it (the
    /// item's sphere is out of reach, or its own cast finds nothing; revolved bodies and
    /// closed-form convex bodies are cast exactly so, and a shorter reach finds no more;
    /// any other shape is not ruled out). One body's cast in place of the scene's, for
    /// rays aimed at one item's bounding disc, most of which miss it.
    pub fn may_meet(&self, i: usize, o: Vector, d: Vector, max_t: f32) -> bool {
        let it = &self.items[i];
        sphere_hit(it.center, it.radius, o, d, max_t)
            && match it.geom {
                Geom::Shape(_) => true,
                _ => it.geom.hits(&it.pose, o, d, max_t),
            }
    }

    pub fn optical_items(&self) -> impl Iterator<Item = usize> + '_ {
        self.items.iter().enumerate().filter(|(_, it)| !matches!(it.optics, Optics::Diffuse { .. })).map(|(i, _)| i)
    }

    /// Albedo of a diffuse surface at a world point.
    pub fn albedo(&self, h: &Hit) -> [f32; 3] {
        match h.surface {
            Surface::Table => {
                let n = table_texture(h.point.x, h.point.y);
                self.table_albedo.map(|a| a * n)
            }
            Surface::Wall => self.wall_albedo,
            _ => match h.item.map(|i| &self.items[i]) {
                Some(Item { optics: Optics::Diffuse { albedo, pattern }, frame, .. }) => {
                    let l = frame.inverse_transform_point(h.point);
                    let second = |c: &[f64; 3]| [c[0] as f32, c[1] as f32, c[2] as f32];
                    match pattern {
                        Pattern::Plain => *albedo,
                        Pattern::Stripes { period_m, color_rgb } => {
                            if ((l.z / *period_m as f32).floor() as i64).rem_euclid(2) == 0 {
                                *albedo
                            } else {
                                second(color_rgb)
                            }
                        }
                        Pattern::Checker { period_m, color_rgb } => {
                            let p = *period_m as f32;
                            let s = (l.x / p).floor() as i64 + (l.y / p).floor() as i64 + (l.z / p).floor() as i64;
                            if s.rem_euclid(2) == 0 { *albedo } else { second(color_rgb) }
                        }
                    }
                }
                _ => [0.5; 3],
            },
        }
    }
}

/// The cone from p toward the square light of half side `half` at q: its axis, length
/// and the spread of its half width per metre (the square's half diagonal over the
/// distance); None when p is at the light.
fn cone(p: Vector, q: Vector, half: f32) -> Option<(Vector, f32, f32)> {
    let axis = q - p;
    let len = axis.length();
    (len >= EPS).then(|| (axis / len, len, half * std::f32::consts::SQRT_2 / len))
}

/// Whether the sphere (c, r) meets the cone from p along d of length `len` and `spread`
/// ([`cone`]).
fn in_cone(p: Vector, d: Vector, len: f32, spread: f32, c: Vector, r: f32) -> bool {
    let oc = c - p;
    let tc = oc.dot(d);
    if tc < -r || tc - r > len {
        return false;
    }
    let reach = r + spread * (tc + r).clamp(0.0, len);
    oc.length_squared() - tc * tc <= reach * reach
}

/// A sphere around every item of a group.
fn group_sphere(items: &[Item]) -> (Vector, f32) {
    if items.is_empty() {
        return (Vector::ZERO, 0.0);
    }
    let c = items.iter().fold(Vector::ZERO, |a, it| a + it.center) / items.len() as f32;
    let r = items.iter().map(|it| (it.center - c).length() + it.radius).fold(0.0, f32::max);
    (c, r)
}

fn item(geom: Geom, pose: Pose, frame: Pose, optics: Optics, surface: Surface) -> Item {
    let (center, radius) = match &geom {
        Geom::Shape(s) => {
            let bs = s.compute_bounding_sphere(&pose);
            (bs.center(), bs.radius())
        }
        Geom::Revolved(r) => {
            let (c, r) = r.bounding_sphere();
            (pose.transform_point(c), r)
        }
        Geom::Convex(c) => {
            let (c, r) = c.bounding_sphere();
            (pose.transform_point(c), r)
        }
    };
    let convex = match &geom {
        Geom::Shape(s) => matches!(s.shape_type(), ShapeType::Ball | ShapeType::Cuboid | ShapeType::Capsule),
        Geom::Revolved(r) => r.is_convex(),
        Geom::Convex(_) => true,
    };
    Item { geom, pose, frame, center, radius: radius + 1e-4, optics, surface, convex }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glint_shared::config::CellConfig;

    /// On the bench scene, rays from above through each glass and metal item's bounding
    /// sphere (as the lights' and the projector's photon rays are aimed): wherever
    /// `may_meet` rules an item out, the scene's cast does not return it first, at full
    /// reach or shorter; and it rules most of those rays out, or it saves nothing.
    #[test]
    fn an_item_ruled_out_is_never_the_first_hit() {
        let robot = Sawyer::load().expect("URDF");
        let state = glint_shared::bench::clutter_10(&robot);
        let scene = RenderScene::new(&state, &CellGeometry::new(&CellConfig::default()), &robot, None).expect("scene");
        let mut r = glint_shared::rng::Rng::new(5);
        let (mut out, mut hit, mut rays) = (0, 0, 0);
        for i in scene.optical_items().collect::<Vec<_>>() {
            let it = &scene.items[i];
            assert!(!matches!(it.geom, Geom::Shape(_)), "item {i}: a parry shape is never ruled out");
            for _ in 0..3000 {
                let o = Vector::new(r.uniform(-0.8, 0.8) as f32, r.uniform(-0.8, 0.8) as f32, 2.3);
                let at = it.center
                    + Vector::new(
                        r.uniform(-1.0, 1.0) as f32,
                        r.uniform(-1.0, 1.0) as f32,
                        r.uniform(-1.0, 1.0) as f32,
                    ) * it.radius;
                let d = (at - o).normalize();
                let max_t = if r.unit() < 0.5 { 10.0 } else { r.uniform(1.5, 3.0) as f32 };
                rays += 1;
                let first = scene.cast(o, d, max_t, None).and_then(|h| h.item);
                hit += usize::from(first == Some(i));
                if !scene.may_meet(i, o, d, max_t) {
                    out += 1;
                    assert_ne!(first, Some(i), "item {i} ruled out but hit first by {o:?} {d:?} to {max_t}");
                }
            }
        }
        assert!(hit > rays / 20, "only {hit} of {rays} rays met their item first");
        assert!(out > rays / 3, "only {out} of {rays} rays ruled out");
    }
}
