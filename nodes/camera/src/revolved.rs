//! Exact ray casts against a surface of revolution: a revolved body's section outline
//! (`glint_shared::shapes::revolved_outline`) turned about its z axis is a set of cone
//! frusta, cylinders and flat annuli, each met by solving one quadratic (or a plane).
//! Smooth around the axis (no facets bending the light) and several times cheaper than
//! a triangle mesh's tree walk. Solved in f64 in the body's own frame, from the ray's
//! closest approach to the axis, so thin walls keep their millimetres.

use parry3d::math::{Pose, Vector};
use wide::f64x4;

use glint_shared::scene::ShapeError;
use glint_shared::shapes::revolved_outline;

/// One revolved outline segment, ready for casting.
#[derive(Debug, Clone, Copy)]
enum Piece {
    /// z in [z0, z1] (z0 < z1), r(z) = r0 + k (z - z0); `kk` is k * k.
    Cone { z0: f64, z1: f64, r0: f64, k: f64, kk: f64 },
    /// The plane z, radii in [r_in, r_out].
    Annulus { z: f64, r_in2: f64, r_out2: f64 },
}

/// Where a piece lies: its z range and the square of its largest radius (a ray that
/// never comes that close to the axis, or never reaches that height, cannot meet it).
#[derive(Debug, Clone, Copy)]
struct Reach {
    z0: f64,
    z1: f64,
    r2: f64,
}

impl Piece {
    fn reach(&self) -> Reach {
        match *self {
            Piece::Cone { z0, z1, r0, k, .. } => {
                let r = r0.max(r0 + k * (z1 - z0));
                Reach { z0, z1, r2: r * r }
            }
            Piece::Annulus { z, r_out2, .. } => Reach { z0: z, z1: z, r2: r_out2 },
        }
    }
}

/// The [`Reach`]es of four pieces on SIMD lanes (the cull's comparisons four at a time;
/// lanes past the last piece are masked off by index).
#[derive(Debug, Clone, Copy)]
struct ReachLanes {
    z0: f64x4,
    z1: f64x4,
    r2: f64x4,
}

/// A crossing in a body's frame: the distance along the ray and the normal, not
/// normalised.
type Crossing = Option<(f64, [f64; 3])>;

/// A surface of revolution about its local z axis.
#[derive(Debug, Clone)]
pub struct Revolved {
    pieces: Vec<Piece>,
    /// Each piece's [`Reach`], in the same order, four to a group of lanes.
    reach: Vec<ReachLanes>,
    r_max: f64,
    /// The square of the bounding cylinder's radius with its margin (r_max^2 (1 + 1e-9)
    /// + 1e-12), and the height margin (1e-9 + 1e-9 (z_hi - z_lo)): each cast's bounds.
    r_lim2: f64,
    margin: f64,
    /// Closed with a convex section: a ray leaving its outer surface outward cannot meet
    /// it again.
    convex: bool,
    /// No point of the outline on the axis: every hit's normal has a length (a cone's
    /// points lie at a radius above zero), so a hit found is a hit [`Self::cast`] returns.
    off_axis: bool,
    z_lo: f64,
    z_hi: f64,
}

impl Revolved {
    pub fn new(profile: &[[f64; 2]], wall: f64, open_top: bool) -> Result<Self, ShapeError> {
        let outline = revolved_outline(profile, wall, open_top)?;
        let mut pieces = Vec::with_capacity(outline.len());
        let mut off_axis = true;
        for [a, b] in outline {
            if (a[1] - b[1]).abs() < 1e-12 {
                let (lo, hi) = (a[0].min(b[0]), a[0].max(b[0]));
                if hi > lo {
                    pieces.push(Piece::Annulus { z: a[1], r_in2: lo * lo, r_out2: hi * hi });
                }
            } else {
                let (p, q) = if a[1] < b[1] { (a, b) } else { (b, a) };
                off_axis &= p[0] > 0.0 && q[0] > 0.0;
                let k = (q[0] - p[0]) / (q[1] - p[1]);
                pieces.push(Piece::Cone { z0: p[1], z1: q[1], r0: p[0], k, kk: k * k });
            }
        }
        let r_max = profile.iter().map(|p| p[0]).fold(0.0, f64::max);
        // The section's outer polygon, counter-clockwise in (r, z): along the bottom, up
        // the profile, back along the top and down the axis; convex when it never turns
        // clockwise.
        let (lo, hi) = (profile[0][1], profile[profile.len() - 1][1]);
        let mut ring = vec![[0.0, lo]];
        ring.extend_from_slice(profile);
        ring.push([0.0, hi]);
        let turn =
            |a: [f64; 2], b: [f64; 2], c: [f64; 2]| (b[0] - a[0]) * (c[1] - b[1]) - (b[1] - a[1]) * (c[0] - b[0]);
        let n = ring.len();
        let convex = !open_top && (0..n).all(|i| turn(ring[i], ring[(i + 1) % n], ring[(i + 2) % n]) >= -1e-12);
        let reach = pieces
            .chunks(4)
            .map(|c| {
                let lane = |f: fn(&Reach) -> f64| {
                    let mut a = [0.0; 4];
                    for (v, p) in a.iter_mut().zip(c) {
                        *v = f(&p.reach());
                    }
                    f64x4::from(a)
                };
                ReachLanes { z0: lane(|r| r.z0), z1: lane(|r| r.z1), r2: lane(|r| r.r2) }
            })
            .collect();
        let (r_lim2, margin) = (r_max * r_max * (1.0 + 1e-9) + 1e-12, 1e-9 + 1e-9 * (hi - lo));
        Ok(Self { pieces, reach, r_max, r_lim2, margin, convex, off_axis, z_lo: lo, z_hi: hi })
    }

    /// Whether a ray leaving the outer surface outward cannot meet the body again.
    pub fn is_convex(&self) -> bool {
        self.convex
    }

    /// Centre and radius of a sphere around the body (local frame).
    pub fn bounding_sphere(&self) -> (Vector, f32) {
        let h = (self.z_hi - self.z_lo) / 2.0;
        let c = Vector::new(0.0, 0.0, ((self.z_hi + self.z_lo) / 2.0) as f32);
        (c, (self.r_max * self.r_max + h * h).sqrt() as f32)
    }

    /// First crossing of the surface along o + t d (world frame, d unit) with
    /// t in (t_min, max_t]: distance and a unit normal (either orientation).
    pub fn cast(&self, pose: &Pose, o: Vector, d: Vector, t_min: f32, max_t: f32) -> Option<(f32, Vector)> {
        self.cast_culled(pose, o, d, t_min, max_t, true)
    }

    /// Whether [`Self::cast`] finds a crossing: for a body off the axis, the first one
    /// the pieces give is enough (every crossing found there is one `cast` would return
    /// a normal for); the same answer either way.
    pub fn hits(&self, pose: &Pose, o: Vector, d: Vector, t_min: f32, max_t: f32) -> bool {
        if self.off_axis {
            self.crossing::<true>(pose, o, d, (t_min, max_t), true).is_some()
        } else {
            self.cast(pose, o, d, t_min, max_t).is_some()
        }
    }

    /// [`Self::cast`], passing over the pieces out of the ray's reach or not (`cull`):
    /// the same answer either way, bit for bit.
    fn cast_culled(
        &self,
        pose: &Pose,
        o: Vector,
        d: Vector,
        t_min: f32,
        max_t: f32,
        cull: bool,
    ) -> Option<(f32, Vector)> {
        let (t, n) = self.crossing::<false>(pose, o, d, (t_min, max_t), cull)?;
        let len = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
        if len <= 0.0 {
            return None;
        }
        let ln = Vector::new((n[0] / len) as f32, (n[1] / len) as f32, (n[2] / len) as f32);
        Some((t as f32, pose.rotation * ln))
    }

    /// The nearest crossing (`ANY`: the first the pieces give) with t in `reach`, (t_min,
    /// max_t].
    fn crossing<const ANY: bool>(&self, pose: &Pose, o: Vector, d: Vector, reach: (f32, f32), cull: bool) -> Crossing {
        let (t_min, max_t) = reach;
        let lo = pose.inverse_transform_point(o);
        let ld = pose.rotation.inverse() * d;
        let (o, d) = ([lo.x as f64, lo.y as f64, lo.z as f64], [ld.x as f64, ld.y as f64, ld.z as f64]);
        // Restart from the ray's closest approach to the axis: small numbers in the
        // quadratics, whatever the camera distance.
        let a_xy = d[0] * d[0] + d[1] * d[1];
        let s = if a_xy > 1e-12 { -(o[0] * d[0] + o[1] * d[1]) / a_xy } else { 0.0 };
        let p = [o[0] + s * d[0], o[1] + s * d[1], o[2] + s * d[2]];
        // Bounding cylinder: the ray must pass within r_max of the axis.
        let c2 = p[0] * p[0] + p[1] * p[1];
        if c2 > self.r_lim2 {
            return None;
        }
        let (t_lo, t_hi) = (t_min as f64 - s, max_t as f64 - s);
        // Bounding slab: the part of (t_lo, t_hi] inside the cylinder must reach the
        // body's height range (a ray over the top or under the floor is out at once).
        let half = if a_xy > 1e-12 { ((self.r_lim2 - c2).max(0.0) / a_xy).sqrt() } else { f64::INFINITY };
        let (a, b) = (t_lo.max(-half), t_hi.min(half));
        if a > b {
            return None;
        }
        let (za, zb) = (p[2] + a * d[2], p[2] + b * d[2]);
        let margin = self.margin;
        if za.max(zb) < self.z_lo - margin || za.min(zb) > self.z_hi + margin {
            return None;
        }
        let mut best = t_hi;
        let mut normal = None;
        // Pieces the ray cannot reach are passed over: those wholly nearer the axis than
        // the ray ever comes, and those above or below the heights it crosses inside the
        // bounding cylinder (with margins far beyond the roots' rounding); the tests on
        // lanes, four pieces at a time, the pieces left visited in order.
        let (z_min, z_max) = (za.min(zb) - margin, za.max(zb) + margin);
        let c2_floor = c2 * (1.0 - 1e-9) - 1e-12;
        // Meets one piece; true when the search is over (ANY and a crossing found).
        let mut visit = |piece: &Piece| -> bool {
            match *piece {
                Piece::Annulus { z, r_in2, r_out2 } => {
                    if d[2].abs() < 1e-12 {
                        return false;
                    }
                    let t = (z - p[2]) / d[2];
                    if t > t_lo && t < best {
                        let (x, y) = (p[0] + t * d[0], p[1] + t * d[1]);
                        let r2 = x * x + y * y;
                        if r2 >= r_in2 && r2 <= r_out2 {
                            best = t;
                            normal = Some([0.0, 0.0, 1.0]);
                            if ANY {
                                return true;
                            }
                        }
                    }
                }
                Piece::Cone { z0, z1, r0, k, kk } => {
                    // x^2 + y^2 = (q + k dz t)^2 with q = r0 + k (pz - z0).
                    let q = r0 + k * (p[2] - z0);
                    let a = a_xy - kk * d[2] * d[2];
                    let b = 2.0 * (p[0] * d[0] + p[1] * d[1] - k * d[2] * q);
                    let c = c2 - q * q;
                    for t in roots(a, b, c) {
                        if !(t > t_lo && t < best) {
                            continue;
                        }
                        let z = p[2] + t * d[2];
                        if z < z0 || z > z1 || q + k * d[2] * t < 0.0 {
                            continue;
                        }
                        best = t;
                        let (x, y) = (p[0] + t * d[0], p[1] + t * d[1]);
                        normal = Some([x, y, -(r0 + k * (z - z0)) * k]);
                    }
                    if ANY && normal.is_some() {
                        return true;
                    }
                }
            }
            false
        };
        if cull {
            let (c2_floor, z_min, z_max) = (f64x4::splat(c2_floor), f64x4::splat(z_min), f64x4::splat(z_max));
            'groups: for (g, l) in self.reach.iter().enumerate() {
                let out = l.r2.simd_lt(c2_floor) | l.z1.simd_lt(z_min) | l.z0.simd_gt(z_max);
                let mut bits = !out.to_bitmask() & ((1u32 << (self.pieces.len() - 4 * g).min(4)) - 1);
                while bits != 0 {
                    if visit(&self.pieces[4 * g + bits.trailing_zeros() as usize]) {
                        break 'groups;
                    }
                    bits &= bits - 1;
                }
            }
        } else {
            for piece in &self.pieces {
                if visit(piece) {
                    break;
                }
            }
        }
        normal.map(|n| (best + s, n))
    }
}

/// Real roots of a t^2 + b t + c = 0 (a linear equation when a is about 0).
fn roots(a: f64, b: f64, c: f64) -> impl Iterator<Item = f64> {
    let mut r = [f64::NAN; 2];
    if a.abs() < 1e-14 {
        if b.abs() > 1e-14 {
            r[0] = -c / b;
        }
    } else {
        let disc = b * b - 4.0 * a * c;
        if disc >= 0.0 {
            // The numerically stable pair.
            let q = -0.5 * (b + b.signum() * disc.sqrt());
            r = [q / a, if q != 0.0 { c / q } else { -b / (2.0 * a) }];
        }
    }
    r.into_iter().filter(|t| t.is_finite())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn glass() -> Revolved {
        Revolved::new(&[[0.03, -0.05], [0.035, 0.05]], 0.002, true).expect("glass")
    }

    fn jar() -> Revolved {
        Revolved::new(&[[0.019, -0.03], [0.022, -0.027], [0.022, 0.018], [0.018, 0.03]], 0.004, false).expect("jar")
    }

    /// 20000 rays (origin, unit direction) from all around a body posed at `pose`, aimed
    /// at points in and beside it.
    fn rays_at(pose: &Pose, seed: u64) -> Vec<(Vector, Vector)> {
        let mut r = glint_shared::rng::Rng::new(seed);
        let mut u = |a: f64| r.uniform(-a, a) as f32;
        (0..20000)
            .map(|_| {
                let o = Vector::new(u(0.4), u(0.4), u(0.4));
                let aim = pose.transform_point(Vector::new(u(0.05), u(0.05), u(0.06)));
                (o, (aim - o).normalize())
            })
            .collect()
    }

    /// The convex flag: closed bodies of convex section are, an open glass and a waisted
    /// body are not; and it means what shading relies on: from points of the outer surface
    /// of a convex body no outward ray meets it again, while the waisted one re-meets some.
    #[test]
    fn convex_bodies_are_never_met_again_by_an_outward_ray() {
        let can =
            Revolved::new(&[[0.018, -0.04], [0.02, -0.038], [0.02, 0.038], [0.018, 0.04]], 0.0, false).expect("can");
        let jar = jar();
        let waist = Revolved::new(&[[0.03, -0.04], [0.015, 0.0], [0.03, 0.04]], 0.0, false).expect("waist");
        assert!(can.is_convex() && jar.is_convex());
        assert!(!glass().is_convex() && !waist.is_convex());
        let mut r = glint_shared::rng::Rng::new(5);
        let unit = |r: &mut glint_shared::rng::Rng| {
            let v = Vector::new(r.uniform(-1.0, 1.0) as f32, r.uniform(-1.0, 1.0) as f32, r.uniform(-1.0, 1.0) as f32);
            v.normalize()
        };
        for (body, convex) in [(&can, true), (&jar, true), (&waist, false)] {
            let mut again = 0;
            for _ in 0..3000 {
                let o = unit(&mut r) * 0.3;
                let aim = Vector::new(0.0, 0.0, r.uniform(-0.035, 0.035) as f32);
                let Some((t, n)) = body.cast(&Pose::IDENTITY, o, (aim - o).normalize(), 1e-4, 1.0) else { continue };
                let d0 = (aim - o).normalize();
                let n = if n.dot(d0) > 0.0 { -n } else { n };
                let p = o + d0 * t + n * 1e-4;
                let d = unit(&mut r);
                let d = if d.dot(n) < 0.0 { -d } else { d };
                again += usize::from(body.cast(&Pose::IDENTITY, p, d, 1e-4, 1.0).is_some());
            }
            if convex {
                assert_eq!(again, 0, "an outward ray met a convex body again");
            } else {
                assert!(again > 10, "the waisted body was never met again ({again})");
            }
        }
    }

    /// Passing over the pieces a ray cannot reach never changes a cast: rays from all
    /// around, aimed at and beside a glass, a jar and a waisted body, give the same hit
    /// (distance and normal, bit for bit) with and without it, and some rays of each meet
    /// the body and some miss.
    #[test]
    fn culling_the_pieces_out_of_reach_never_changes_a_cast() {
        let jar = jar();
        let waist = Revolved::new(&[[0.03, -0.04], [0.015, 0.0], [0.03, 0.04]], 0.0, false).expect("waist");
        let pose = Pose::from_parts(Vector::new(0.1, -0.05, 0.04), parry3d::math::Rotation::from_rotation_x(0.3));
        for body in [&glass(), &jar, &waist] {
            let (mut hits, mut misses) = (0, 0);
            for (o, d) in rays_at(&pose, 8) {
                let (a, b) =
                    (body.cast_culled(&pose, o, d, 1e-4, 1.0, true), body.cast_culled(&pose, o, d, 1e-4, 1.0, false));
                assert_eq!(
                    a.map(|(t, n)| (t.to_bits(), n.to_array().map(f32::to_bits))),
                    b.map(|(t, n)| (t.to_bits(), n.to_array().map(f32::to_bits)))
                );
                if a.is_some() { hits += 1 } else { misses += 1 }
            }
            assert!(hits > 1000 && misses > 1000, "{hits} hits, {misses} misses");
        }
    }

    /// `hits` (a shadow ray's question) answers as `cast` does on rays from all around,
    /// aimed at and beside the bodies: those off the axis stop at the first crossing
    /// found, a spindle (its tips on the axis) takes the nearest; some rays of each meet
    /// the body, some rays of each body cross it more than once.
    #[test]
    fn a_hit_test_answers_as_the_nearest_crossing_does() {
        let jar = jar();
        let spindle = Revolved::new(&[[0.0, -0.04], [0.03, 0.0], [0.0, 0.04]], 0.0, false).expect("spindle");
        assert!(glass().off_axis && jar.off_axis && !spindle.off_axis);
        let pose = Pose::from_parts(Vector::new(-0.05, 0.1, 0.03), parry3d::math::Rotation::from_rotation_y(0.7));
        let mut r = glint_shared::rng::Rng::new(14);
        for body in [&glass(), &jar, &spindle] {
            let (mut hits, mut twice) = (0, 0);
            for (o, d) in rays_at(&pose, 13) {
                let reach = r.uniform(0.05, 0.55) as f32;
                let near = body.cast(&pose, o, d, 1e-4, reach);
                assert_eq!(body.hits(&pose, o, d, 1e-4, reach), near.is_some());
                if let Some((t, _)) = near {
                    hits += 1;
                    twice += usize::from(body.hits(&pose, o + d * (t + 1e-4), d, 1e-5, reach));
                }
            }
            assert!(hits > 1000 && twice > 100, "{hits} hits, {twice} crossed again");
        }
    }

    #[test]
    fn an_open_glass_is_seen_through_its_two_walls_and_its_floor() {
        let g = glass();
        let pose = Pose::IDENTITY;
        // Straight down the axis: the open top lets the ray reach the inner floor.
        let (t, n) = g.cast(&pose, Vector::new(0.0, 0.0, 0.2), -Vector::Z, 1e-4, 1.0).expect("floor");
        assert!((0.2 - t - (-0.05 + 0.004)).abs() < 1e-6, "floor at {}", 0.2 - t);
        assert!(n.z.abs() > 0.999);
        // Sideways at z = 0: outer wall at r(0) = 0.0325, inner wall 2 mm further in.
        let o = Vector::new(-0.2, 0.0, 0.0);
        let (t0, n0) = g.cast(&pose, o, Vector::X, 1e-4, 1.0).expect("outer");
        assert!((t0 - (0.2 - 0.0325)).abs() < 1e-6, "outer wall at {t0}");
        // The normal of a cone tilts by its slope (0.005 over 0.1).
        assert!((n0.z.abs() - (0.05f32).atan().sin()).abs() < 1e-4 && n0.x.abs() > 0.99);
        let (t1, _) = g.cast(&pose, o + Vector::X * (t0 + 1e-4), Vector::X, 1e-5, 1.0).expect("inner");
        assert!((t1 + 1e-4 - 0.002).abs() < 1e-6, "wall {} m", t1 + 1e-4);
        // Then across the cavity to the far inner wall, and out.
        let far = o + Vector::X * (t0 + 1e-4 + t1 + 1e-4);
        let (t2, _) = g.cast(&pose, far, Vector::X, 1e-5, 1.0).expect("far inner");
        assert!((t2 + 1e-4 - 2.0 * 0.0305).abs() < 1e-5, "cavity {} m", t2 + 1e-4);
        // A ray past the rim misses; max_t is respected.
        assert!(g.cast(&pose, Vector::new(-0.2, 0.0, 0.06), Vector::X, 1e-4, 1.0).is_none());
        assert!(g.cast(&pose, o, Vector::X, 1e-4, 0.1).is_none());
    }

    #[test]
    fn a_posed_body_is_cast_in_its_own_frame() {
        let g = glass();
        // Lying on its side: local z along world x, centred at (0.1, 0, 0.035).
        let pose = Pose::from_parts(
            Vector::new(0.1, 0.0, 0.035),
            parry3d::math::Rotation::from_rotation_y(std::f32::consts::FRAC_PI_2),
        );
        let (t, n) = g.cast(&pose, Vector::new(0.1, 0.0, 0.7), -Vector::Z, 1e-4, 1.0).expect("hit");
        // The top of the lying glass at its middle: 0.035 + r(0) = 0.0675.
        assert!((0.7 - t - 0.0675).abs() < 1e-5, "top at {}", 0.7 - t);
        assert!(n.z.abs() > 0.99);
        let (c, r) = g.bounding_sphere();
        assert!(c.z.abs() < 1e-9 && (r as f64 - (0.035f64.powi(2) + 0.05f64.powi(2)).sqrt()).abs() < 1e-6);
    }

    #[test]
    fn a_closed_jar_has_a_lid_and_a_solid_piece_has_flat_ends() {
        let jar = Revolved::new(&[[0.03, 0.0], [0.03, 0.1]], 0.003, false).expect("jar");
        let (t, _) = jar.cast(&Pose::IDENTITY, Vector::new(0.0, 0.0, 0.3), -Vector::Z, 1e-4, 1.0).expect("lid");
        assert!((0.3 - t - 0.1).abs() < 1e-6);
        let (t, _) = jar.cast(&Pose::IDENTITY, Vector::new(0.0, 0.0, 0.099), -Vector::Z, 1e-5, 1.0).expect("cavity");
        assert!((0.099 - t - 0.097).abs() < 1e-6, "lid underside at {}", 0.099 - t);
        let bar = Revolved::new(&[[0.02, 0.0], [0.02, 0.1]], 0.0, false).expect("bar");
        let (t, _) = bar.cast(&Pose::IDENTITY, Vector::new(0.01, 0.0, 0.3), -Vector::Z, 1e-4, 1.0).expect("top");
        assert!((0.3 - t - 0.1).abs() < 1e-6);
    }
}
