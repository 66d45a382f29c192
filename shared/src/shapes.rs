//! Collision and ray-cast shapes of the scene and the robot (parry3d, f32), and the one
//! boundary between nalgebra (f64, kinematics) and parry/rapier's glam (f32).

use nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion};
use parry3d::math::{Pose as PPose, Rotation, Vector};
use parry3d::shape::SharedShape;

use crate::geometry::Pose;
use crate::robot::Primitive;
use crate::scene::Shape;

pub fn to_parry(iso: &Isometry3<f64>) -> PPose {
    let t = iso.translation.vector;
    let q = iso.rotation.quaternion();
    PPose::from_parts(
        Vector::new(t.x as f32, t.y as f32, t.z as f32),
        Rotation::from_xyzw(q.i as f32, q.j as f32, q.k as f32, q.w as f32).normalize(),
    )
}

pub fn from_parry(p: &PPose) -> Isometry3<f64> {
    let (t, r) = (p.translation, p.rotation);
    Isometry3::from_parts(
        Translation3::new(t.x as f64, t.y as f64, t.z as f64),
        UnitQuaternion::from_quaternion(Quaternion::new(r.w as f64, r.x as f64, r.y as f64, r.z as f64)),
    )
}

pub fn pose_from_parry(p: &PPose) -> Pose {
    Pose::from_isometry(&from_parry(p))
}

/// parry's cylinders run along their local y; Glint's (and URDF's) along z.
pub fn z_to_y() -> PPose {
    PPose::from_rotation(Rotation::from_rotation_x(std::f32::consts::FRAC_PI_2))
}

/// A robot collision primitive: the shape and its pose on the link.
pub fn primitive_shape(origin: &Isometry3<f64>, p: &Primitive) -> (SharedShape, PPose) {
    let o = to_parry(origin);
    match p {
        Primitive::Sphere { radius } => (SharedShape::ball(*radius as f32), o),
        Primitive::Cylinder { radius, length } => {
            (SharedShape::cylinder((*length / 2.0) as f32, *radius as f32), o * z_to_y())
        }
        Primitive::Box { size } => {
            (SharedShape::cuboid((size[0] / 2.0) as f32, (size[1] / 2.0) as f32, (size[2] / 2.0) as f32), o)
        }
    }
}

/// An object's shape and the shape's pose in the object frame.
pub fn object_shape(s: &Shape) -> Result<(SharedShape, PPose), String> {
    Ok(match s {
        Shape::Box { half_extents_m: h } => {
            (SharedShape::cuboid(h[0] as f32, h[1] as f32, h[2] as f32), PPose::IDENTITY)
        }
        Shape::Cylinder { radius_m, half_height_m } => {
            (SharedShape::cylinder(*half_height_m as f32, *radius_m as f32), z_to_y())
        }
        Shape::Capsule { radius_m, half_height_m } => {
            (SharedShape::capsule_z(*half_height_m as f32, *radius_m as f32), PPose::IDENTITY)
        }
        Shape::ConvexHull { points_m } => {
            let pts: Vec<Vector> =
                points_m.iter().map(|p| Vector::new(p[0] as f32, p[1] as f32, p[2] as f32)).collect();
            (SharedShape::convex_hull(&pts).ok_or_else(|| "degenerate convex hull".to_string())?, PPose::IDENTITY)
        }
        Shape::Revolved { profile_m, wall_m, .. } => {
            Shape::validate_revolved(profile_m, *wall_m)?;
            let pts: Vec<Vector> = Shape::revolved_points(profile_m, crate::scene::REVOLVED_HULL_SEGMENTS)
                .iter()
                .map(|p| Vector::new(p[0] as f32, p[1] as f32, p[2] as f32))
                .collect();
            (SharedShape::convex_hull(&pts).ok_or_else(|| "degenerate revolved profile".to_string())?, PPose::IDENTITY)
        }
        Shape::Compound { parts } => {
            let mut v = Vec::with_capacity(parts.len());
            for (pose, part) in parts {
                let (shape, local) = object_shape(part)?;
                v.push((to_parry(&pose.to_isometry()) * local, shape));
            }
            (SharedShape::compound(v), PPose::IDENTITY)
        }
    })
}

/// The shape a camera renders: the exact surfaces of a revolved body (a closed triangle
/// mesh: outer wall, and for a hollow body the inner wall, floor and rim), otherwise the
/// collision shape.
pub fn render_shape(s: &Shape) -> Result<(SharedShape, PPose), String> {
    let Shape::Revolved { profile_m, wall_m, open_top } = s else { return object_shape(s) };
    Shape::validate_revolved(profile_m, *wall_m)?;
    let n = crate::scene::REVOLVED_SEGMENTS;
    let mut verts: Vec<Vector> = Vec::new();
    let mut tris: Vec<[u32; 3]> = Vec::new();
    // One ring of n vertices per profile point.
    let ring = |verts: &mut Vec<Vector>, r: f64, z: f64| -> u32 {
        let first = verts.len() as u32;
        for k in 0..n {
            let a = std::f64::consts::TAU * k as f64 / n as f64;
            verts.push(Vector::new((r * a.cos()) as f32, (r * a.sin()) as f32, z as f32));
        }
        first
    };
    let band = |tris: &mut Vec<[u32; 3]>, a: u32, b: u32| {
        for k in 0..n as u32 {
            let k1 = (k + 1) % n as u32;
            tris.push([a + k, a + k1, b + k1]);
            tris.push([a + k, b + k1, b + k]);
        }
    };
    let disc = |verts: &mut Vec<Vector>, tris: &mut Vec<[u32; 3]>, ring0: u32, z: f64| {
        let c = verts.len() as u32;
        verts.push(Vector::new(0.0, 0.0, z as f32));
        for k in 0..n as u32 {
            tris.push([c, ring0 + k, ring0 + (k + 1) % n as u32]);
        }
    };
    let outer: Vec<u32> = profile_m.iter().map(|p| ring(&mut verts, p[0].max(1e-5), p[1])).collect();
    for w in outer.windows(2) {
        band(&mut tris, w[0], w[1]);
    }
    let (bottom, top) = (profile_m[0], profile_m[profile_m.len() - 1]);
    disc(&mut verts, &mut tris, outer[0], bottom[1]);
    if *wall_m > 0.0 {
        // The inner wall: the outer profile moved in by the wall, above the floor.
        let floor = bottom[1] + 2.0 * wall_m;
        let inner_pts: Vec<[f64; 2]> = std::iter::once([profile_at(profile_m, floor) - wall_m, floor])
            .chain(profile_m.iter().filter(|p| p[1] > floor + 1e-6).map(|p| [p[0] - wall_m, p[1]]))
            .collect();
        let inner: Vec<u32> = inner_pts.iter().map(|p| ring(&mut verts, p[0].max(1e-5), p[1])).collect();
        for w in inner.windows(2) {
            band(&mut tris, w[0], w[1]);
        }
        disc(&mut verts, &mut tris, inner[0], floor);
        let (ot, it) = (outer[outer.len() - 1], inner[inner.len() - 1]);
        if *open_top {
            band(&mut tris, ot, it); // the rim
        } else {
            disc(&mut verts, &mut tris, ot, top[1]);
            let lid = top[1] - wall_m;
            let r = ring(&mut verts, (top[0] - wall_m).max(1e-5), lid);
            band(&mut tris, it, r);
            disc(&mut verts, &mut tris, r, lid);
        }
    } else if top[0] > 1e-9 {
        disc(&mut verts, &mut tris, outer[outer.len() - 1], top[1]);
    }
    let mesh = SharedShape::trimesh(verts, tris).map_err(|e| format!("revolved mesh: {e}"))?;
    Ok((mesh, PPose::IDENTITY))
}

/// The outer radius of a profile at height z (linear between points).
fn profile_at(profile: &[[f64; 2]], z: f64) -> f64 {
    for w in profile.windows(2) {
        if z >= w[0][1] && z <= w[1][1] {
            let t = (z - w[0][1]) / (w[1][1] - w[0][1]);
            return w[0][0] + t * (w[1][0] - w[0][0]);
        }
    }
    profile.last().map_or(0.0, |p| p[0])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip_is_f32_exact_enough() {
        let iso = Isometry3::new(nalgebra::Vector3::new(0.1, -0.2, 0.3), nalgebra::Vector3::new(0.2, -0.1, 0.4));
        let back = from_parry(&to_parry(&iso));
        assert!((back.translation.vector - iso.translation.vector).norm() < 1e-6);
        assert!(back.rotation.angle_to(&iso.rotation) < 1e-6);
    }

    #[test]
    fn a_hollow_open_glass_is_seen_through_its_two_walls_and_floor() {
        use parry3d::query::Ray;
        let s = Shape::Revolved { profile_m: vec![[0.03, -0.05], [0.035, 0.05]], wall_m: 0.002, open_top: true };
        let (mesh, pose) = render_shape(&s).expect("mesh");
        // Straight down the axis: the open top lets the ray reach the floor (2 walls up).
        let down = Ray::new(Vector::new(0.0, 0.0, 0.2), Vector::new(0.0, 0.0, -1.0));
        let t = mesh.cast_ray(&pose, &down, 1.0, true).expect("floor");
        assert!((0.2 - t - (-0.05 + 0.004)).abs() < 1e-4, "hits the inner floor at {}", 0.2 - t);
        // Sideways at mid height: outer wall, then the inner wall 2 mm on.
        let side = Ray::new(Vector::new(-0.2, 0.0, 0.0), Vector::X);
        let t0 = mesh.cast_ray(&pose, &side, 1.0, true).expect("outer wall");
        let inside = Ray::new(Vector::new(-0.2 + t0 + 1e-4, 0.0, 0.0), Vector::X);
        let t1 = mesh.cast_ray(&pose, &inside, 1.0, false).expect("inner wall");
        assert!((t1 + 1e-4 - 0.002).abs() < 2e-4, "wall {} m", t1 + 1e-4);
        // It collides as the hull of its outer profile.
        let (hull, _) = object_shape(&s).expect("hull");
        let aabb = hull.compute_aabb(&PPose::IDENTITY);
        assert!((aabb.maxs.z - 0.05).abs() < 1e-6 && (aabb.maxs.x - 0.035).abs() < 1e-4);
        assert!(object_shape(&Shape::Revolved { profile_m: vec![[0.01, 0.0]], wall_m: 0.0, open_top: false }).is_err());
    }

    #[test]
    fn cylinder_axis_is_along_object_z() {
        let (shape, local) = object_shape(&Shape::Cylinder { radius_m: 0.02, half_height_m: 0.05 }).expect("shape");
        let aabb = shape.compute_aabb(&local);
        assert!((aabb.maxs.z - 0.05).abs() < 1e-6 && (aabb.maxs.x - 0.02).abs() < 1e-6);
    }
}
