//! Exact ray casts against the convex shapes parry casts by GJK (its cylinders and
//! convex hulls): the line's entry into and exit from the body in closed form, one
//! quadratic for a cylinder, one division per face for a hull. A profile of the frame
//! put about a third of its time in parry's GJK iterations on the robot's cylinders and
//! the fruit-like hulls; these give the same first crossing (to float rounding) at a
//! fraction of the cost.

use parry3d::math::{Pose, Vector};
use parry3d::shape::{SharedShape, TypedShape};

/// A convex body in its own frame.
#[derive(Debug, Clone)]
pub enum Convex {
    /// parry's cylinder: axis along local y, |y| <= half_height, x^2 + z^2 <= radius^2.
    Cylinder { half_height: f32, radius: f32 },
    /// The intersection of the half-spaces n . x <= d (unit outward n), and a sphere
    /// around the points.
    Hull { planes: Vec<(Vector, f32)>, center: Vector, radius: f32 },
}

/// Where the ray's line enters and leaves a body (t_in <= t_out), with outward normals.
#[derive(Debug, Clone, Copy)]
struct Span {
    t_in: f32,
    n_in: Vector,
    t_out: f32,
    n_out: Vector,
}

impl Convex {
    /// The closed-form version of a parry shape, where there is one.
    pub fn from_shape(s: &SharedShape) -> Option<Self> {
        match s.as_typed_shape() {
            TypedShape::Cylinder(c) => Some(Convex::Cylinder { half_height: c.half_height, radius: c.radius }),
            TypedShape::ConvexPolyhedron(p) => {
                let (pts, adj) = (p.points(), p.vertices_adj_to_face());
                let planes = p
                    .faces()
                    .iter()
                    .map(|f| (f.normal, f.normal.dot(pts[adj[f.first_vertex_or_edge as usize] as usize])))
                    .collect();
                let bs = p.local_bounding_sphere();
                Some(Convex::Hull { planes, center: bs.center(), radius: bs.radius() })
            }
            _ => None,
        }
    }

    /// The crossing parry's `cast_ray_and_get_normal(pose, ray, max_t, solid)` reports:
    /// solid, the entry (an origin inside gives nothing: its time would be 0); not solid,
    /// the entry or, from inside, the exit. Distance and outward unit normal.
    pub fn cast(&self, pose: &Pose, o: Vector, d: Vector, max_t: f32, solid: bool, eps: f32) -> Option<(f32, Vector)> {
        let lo = pose.inverse_transform_point(o);
        let ld = pose.rotation.inverse() * d;
        let s = self.span(lo, ld)?;
        let (t, n) = if s.t_in > 0.0 {
            (s.t_in, s.n_in)
        } else if solid || s.t_out < 0.0 {
            return None;
        } else {
            (s.t_out, s.n_out)
        };
        (t <= max_t && (t > eps || !solid)).then(|| (t, pose.rotation * n))
    }

    /// Centre and radius of a sphere around the body (local frame).
    pub fn bounding_sphere(&self) -> (Vector, f32) {
        match self {
            Convex::Cylinder { half_height, radius } => (Vector::ZERO, half_height.hypot(*radius)),
            Convex::Hull { center, radius, .. } => (*center, *radius),
        }
    }

    /// The distance of a local point from the body's surface, negative inside (exact
    /// outside a cylinder's rim edge only; tests).
    #[cfg(test)]
    fn signed_distance(&self, p: Vector) -> f32 {
        match self {
            Convex::Cylinder { half_height, radius } => {
                let (dy, dr) = (p.y.abs() - half_height, p.x.hypot(p.z) - radius);
                if dy > 0.0 || dr > 0.0 { dy.max(0.0).hypot(dr.max(0.0)) } else { dy.max(dr) }
            }
            Convex::Hull { planes, .. } => planes.iter().map(|(n, d)| n.dot(p) - d).fold(f32::NEG_INFINITY, f32::max),
        }
    }

    fn span(&self, o: Vector, d: Vector) -> Option<Span> {
        match self {
            Convex::Cylinder { half_height, radius } => cylinder_span(*half_height, *radius, o, d),
            Convex::Hull { planes, .. } => hull_span(planes, o, d),
        }
    }
}

fn cylinder_span(hh: f32, r: f32, o: Vector, d: Vector) -> Option<Span> {
    let mut s = Span { t_in: f32::NEG_INFINITY, n_in: Vector::ZERO, t_out: f32::INFINITY, n_out: Vector::ZERO };
    // The caps' slab.
    if d.y.abs() < 1e-12 {
        if o.y.abs() > hh {
            return None;
        }
    } else {
        let (a, b) = ((-hh - o.y) / d.y, (hh - o.y) / d.y);
        let (near, far) = if d.y > 0.0 { ((a, -Vector::Y), (b, Vector::Y)) } else { ((b, Vector::Y), (a, -Vector::Y)) };
        (s.t_in, s.n_in, s.t_out, s.n_out) = (near.0, near.1, far.0, far.1);
    }
    // The side, solved from the ray's closest approach to the axis (small numbers).
    let a = d.x * d.x + d.z * d.z;
    if a < 1e-12 {
        if o.x * o.x + o.z * o.z > r * r {
            return None;
        }
    } else {
        let m = -(o.x * d.x + o.z * d.z) / a;
        let (px, pz) = (o.x + m * d.x, o.z + m * d.z);
        let c = px * px + pz * pz - r * r;
        if c > 0.0 {
            return None;
        }
        let h = (-c / a).sqrt();
        let side = |t: f32| {
            let (x, z) = (o.x + t * d.x, o.z + t * d.z);
            Vector::new(x, 0.0, z).normalize_or_zero()
        };
        if m - h > s.t_in {
            (s.t_in, s.n_in) = (m - h, side(m - h));
        }
        if m + h < s.t_out {
            (s.t_out, s.n_out) = (m + h, side(m + h));
        }
    }
    (s.t_in <= s.t_out).then_some(s)
}

fn hull_span(planes: &[(Vector, f32)], o: Vector, d: Vector) -> Option<Span> {
    let mut s = Span { t_in: f32::NEG_INFINITY, n_in: Vector::ZERO, t_out: f32::INFINITY, n_out: Vector::ZERO };
    for &(n, off) in planes {
        let (den, dist) = (n.dot(d), off - n.dot(o));
        if den.abs() < 1e-12 {
            if dist < 0.0 {
                return None;
            }
        } else {
            let t = dist / den;
            if den < 0.0 {
                if t > s.t_in {
                    (s.t_in, s.n_in) = (t, n);
                }
            } else if t < s.t_out {
                (s.t_out, s.n_out) = (t, n);
            }
        }
        if s.t_in > s.t_out {
            return None;
        }
    }
    Some(s)
}

#[cfg(test)]
mod tests {
    use super::*;
    use glint_shared::rng::Rng;
    use parry3d::query::Ray;

    /// The closed form's crossing lies on the surface with nothing of the body before it
    /// (from outside) or all of it before it (from inside), its normal points out, a miss
    /// meets nothing along the ray; and parry's GJK cast agrees on hit or miss and, to its
    /// tolerance, on the distance (it stops up to a few millimetres short on grazing rays:
    /// the closed form is the exact one). Random rays at random poses, solid and not.
    #[test]
    fn closed_form_is_exact_and_agrees_with_parry() {
        let mut r = Rng::new(3);
        let hull: Vec<Vector> = (0..24)
            .map(|_| {
                Vector::new(r.uniform(-0.02, 0.02) as f32, r.uniform(-0.02, 0.02) as f32, r.uniform(-0.03, 0.03) as f32)
            })
            .collect();
        let shapes = [SharedShape::cylinder(0.05, 0.03), SharedShape::convex_hull(&hull).expect("hull")];
        // Every face plane touches the hull's points and has them all behind it.
        let Some(Convex::Hull { planes, .. }) = Convex::from_shape(&shapes[1]) else { panic!("a hull") };
        let pts = shapes[1].as_convex_polyhedron().expect("hull").points();
        for (n, d) in &planes {
            let top = pts.iter().map(|p| n.dot(*p) - d).fold(f32::NEG_INFINITY, f32::max);
            assert!(top.abs() < 1e-6, "a face plane {top} from the hull");
        }
        let (mut hits, mut misses, mut disagree, mut close, mut normals_apart) = (0, 0, 0, 0, 0);
        let (mut graze, mut cylinder_hits) = (0.0f32, 0);
        for shape in &shapes {
            let convex = Convex::from_shape(shape).expect("closed form");
            for _ in 0..3000 {
                let q = r.unit_quaternion();
                let rot = parry3d::math::Rotation::from_xyzw(q[0] as f32, q[1] as f32, q[2] as f32, q[3] as f32);
                let c = Vector::new(0.1, -0.2, 0.05);
                let near = r.below(4) == 0;
                let pose = Pose::from_parts(c, rot.normalize());
                let mut v =
                    |s: f64| Vector::new(r.uniform(-s, s) as f32, r.uniform(-s, s) as f32, r.uniform(-s, s) as f32);
                // Origins from inside the body to 30 cm away, aimed near it.
                let o = c + if near { v(0.015) } else { v(0.3) };
                let d = (c + v(0.06) - o).normalize();
                let at = |t: f32| convex.signed_distance(pose.inverse_transform_point(o + d * t));
                let inside = at(0.0) < 0.0;
                for solid in [true, false] {
                    let got = convex.cast(&pose, o, d, 1.0, solid, 1e-4);
                    match got {
                        Some((t, n)) => {
                            assert!(at(t).abs() < 2e-6, "the crossing is {} off the surface", at(t));
                            let before = (1..16).map(|k| at(t * k as f32 / 16.0));
                            if inside {
                                assert!(before.into_iter().all(|s| s < 1e-6), "left the body before {t}");
                            } else {
                                assert!(before.into_iter().all(|s| s > -1e-6), "entered the body before {t}");
                            }
                            let out = convex.signed_distance(pose.inverse_transform_point(o + d * t + n * 1e-4));
                            assert!(out > 0.0, "the normal {n:?} points in");
                            // A hull's normal is that of a face the point lies on.
                            if let Convex::Hull { planes, .. } = &convex {
                                let (ln, p) = (pose.rotation.inverse() * n, pose.inverse_transform_point(o + d * t));
                                let on =
                                    planes.iter().any(|(m, off)| m.dot(ln) > 0.9999 && (m.dot(p) - off).abs() < 2e-6);
                                assert!(on, "the normal {ln:?} is no face's at {p:?}");
                            }
                        }
                        None if !(solid && inside) => {
                            assert!((0..=256).all(|k| at(k as f32 / 256.0) > -1e-6), "a miss that meets the body")
                        }
                        None => {}
                    }
                    let want = shape
                        .cast_ray_and_get_normal(&pose, &Ray::new(o, d), 1.0, solid)
                        .filter(|h| h.time_of_impact > 1e-4 || !solid);
                    match (want, got) {
                        (Some(w), Some((t, n))) => {
                            hits += 1;
                            close += usize::from((w.time_of_impact - t).abs() <= 1e-4);
                            // Either orientation (parry's exit normal points in); GJK's
                            // normal is blended near edges and rims, so on cylinders
                            // away from grazes only.
                            if matches!(convex, Convex::Cylinder { .. }) && (w.time_of_impact - t).abs() <= 1e-4 {
                                cylinder_hits += 1;
                                normals_apart += usize::from(w.normal.dot(n).abs() < 0.99);
                            }
                        }
                        (None, None) => misses += 1,
                        // Grazing rays may fall either side of GJK's tolerance.
                        (Some(w), None) if !(solid && inside) => {
                            // parry counts a ray that passes within its tolerance: the
                            // ray stays outside around parry's crossing, a graze.
                            disagree += 1;
                            let around = (-100..=100).map(|k| at(w.time_of_impact + k as f32 * 5e-5));
                            let closest = around.fold(f32::INFINITY, f32::min);
                            assert!(closest > -1e-6, "parry's hit {w:?} is {closest} inside the body");
                            graze = graze.max(closest);
                        }
                        _ => disagree += 1,
                    }
                }
            }
        }
        assert!(hits > 2000 && misses > 2000, "hits {hits}, misses {misses}");
        eprintln!("{hits} hits, {misses} misses, {disagree} disagree, {close} close, parry's widest graze {graze} m");
        assert!(disagree * 25 <= hits + misses, "hit or miss disagree on {disagree} of {}", hits + misses);
        assert!(close * 10 >= hits * 7, "within 0.1 mm of parry's on {close} of {hits} hits");
        assert!(
            normals_apart * 50 <= cylinder_hits,
            "normals apart on {normals_apart} of {cylinder_hits} cylinder hits"
        );
    }
}
