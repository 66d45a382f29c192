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
    fn cylinder_axis_is_along_object_z() {
        let (shape, local) = object_shape(&Shape::Cylinder { radius_m: 0.02, half_height_m: 0.05 }).expect("shape");
        let aabb = shape.compute_aabb(&local);
        assert!((aabb.maxs.z - 0.05).abs() < 1e-6 && (aabb.maxs.x - 0.02).abs() < 1e-6);
    }
}
