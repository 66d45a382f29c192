//! Collision and ray-cast shapes of the scene and the robot (parry3d, f32), and the one
//! boundary between nalgebra (f64, kinematics) and parry/rapier's glam (f32).

use nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion};
use parry3d::math::{Pose as PPose, Rotation, Vector};
use parry3d::shape::SharedShape;

use crate::geometry::Pose;
use crate::robot::Primitive;
use crate::scene::{Shape, ShapeError};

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
pub fn object_shape(s: &Shape) -> Result<(SharedShape, PPose), ShapeError> {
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
            (SharedShape::convex_hull(&pts).ok_or(ShapeError::DegenerateHull)?, PPose::IDENTITY)
        }
        Shape::Revolved { profile_m, wall_m, .. } => {
            Shape::validate_revolved(profile_m, *wall_m)?;
            let pts: Vec<Vector> = Shape::revolved_points(profile_m, crate::scene::REVOLVED_HULL_SEGMENTS)
                .iter()
                .map(|p| Vector::new(p[0] as f32, p[1] as f32, p[2] as f32))
                .collect();
            (SharedShape::convex_hull(&pts).ok_or(ShapeError::DegenerateRevolved)?, PPose::IDENTITY)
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

/// The closed outline of a revolved body's section in the (r, z) half plane, as
/// segments ((r0, z0), (r1, z1)): revolved about the z axis, each is a cone frustum, a
/// cylinder or a flat annulus, and together they are the body's whole surface. A hollow
/// body (wall > 0) has an outer wall, a floor twice the wall thick and an inner wall the
/// wall's thickness inside the outer one; its top is a rim (open) or a lid one wall thick
/// (closed). A solid body is its outer profile closed by flat ends.
pub fn revolved_outline(profile: &[[f64; 2]], wall: f64, open_top: bool) -> Result<Vec<[[f64; 2]; 2]>, ShapeError> {
    Shape::validate_revolved(profile, wall)?;
    let mut out = Vec::new();
    let (bottom, top) = (profile[0], profile[profile.len() - 1]);
    out.push([[0.0, bottom[1]], bottom]);
    out.extend(profile.windows(2).map(|w| [w[0], w[1]]));
    if wall <= 0.0 {
        if top[0] > 1e-9 {
            out.push([top, [0.0, top[1]]]);
        }
        return Ok(out);
    }
    let floor = bottom[1] + 2.0 * wall;
    let ceiling = if open_top { top[1] } else { top[1] - wall };
    let inner: Vec<[f64; 2]> = std::iter::once(floor)
        .chain(profile.iter().map(|p| p[1]).filter(|z| *z > floor + 1e-9 && *z < ceiling - 1e-9))
        .chain(std::iter::once(ceiling))
        .map(|z| [profile_at(profile, z) - wall, z])
        .collect();
    out.push([[0.0, floor], inner[0]]);
    out.extend(inner.windows(2).map(|w| [w[0], w[1]]));
    let lid = inner[inner.len() - 1];
    if open_top {
        out.push([top, lid]);
    } else {
        out.push([top, [0.0, top[1]]]);
        out.push([lid, [0.0, lid[1]]]);
    }
    Ok(out)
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
    fn a_revolved_outline_is_closed_with_the_walls_floor_rim_and_lid_where_they_belong() {
        let profile = vec![[0.03, -0.05], [0.032, 0.0], [0.035, 0.05]];
        // Every point off the axis ends exactly two segments: the section is closed.
        let closed = |o: &[[[f64; 2]; 2]]| {
            let pts: Vec<[f64; 2]> = o.iter().flatten().copied().filter(|p| p[0] > 0.0).collect();
            pts.iter().all(|p| pts.iter().filter(|q| (q[0] - p[0]).abs() + (q[1] - p[1]).abs() < 1e-12).count() == 2)
        };
        let open = revolved_outline(&profile, 0.002, true).expect("open");
        assert!(closed(&open));
        // Floor twice the wall above the bottom, inner wall the wall inside the outer one.
        let near = |a: [f64; 2], b: [f64; 2]| (a[0] - b[0]).abs() + (a[1] - b[1]).abs() < 1e-12;
        assert!(open.iter().any(|s| near(s[0], [0.0, -0.046]) && near(s[1], [0.03 + 0.004 * 0.04 - 0.002, -0.046])));
        assert!(open.iter().any(|s| s[0] == [0.035, 0.05] && s[1] == [0.033, 0.05]), "the rim");
        let shut = revolved_outline(&profile, 0.002, false).expect("closed");
        assert!(closed(&shut));
        assert!(shut.iter().any(|s| s[1] == [0.0, 0.05]), "outer lid");
        assert!(shut.iter().any(|s| near(s[1], [0.0, 0.048])), "the lid's underside one wall down");
        let solid = revolved_outline(&profile, 0.0, false).expect("solid");
        assert!(closed(&solid) && solid.len() == 4);
        assert!(revolved_outline(&[[0.01, 0.0]], 0.0, false).is_err());
        assert!(revolved_outline(&profile, 0.033, true).is_err(), "walls thicker than the body");
        // It collides as the hull of its outer profile.
        let s = Shape::Revolved { profile_m: profile, wall_m: 0.002, open_top: true };
        let (hull, _) = object_shape(&s).expect("hull");
        let aabb = hull.compute_aabb(&PPose::IDENTITY);
        assert!((aabb.maxs.z - 0.05).abs() < 1e-6 && (aabb.maxs.x - 0.035).abs() < 1e-4);
    }

    #[test]
    fn cylinder_axis_is_along_object_z() {
        let (shape, local) = object_shape(&Shape::Cylinder { radius_m: 0.02, half_height_m: 0.05 }).expect("shape");
        let aabb = shape.compute_aabb(&local);
        assert!((aabb.maxs.z - 0.05).abs() < 1e-6 && (aabb.maxs.x - 0.02).abs() < 1e-6);
    }
}
