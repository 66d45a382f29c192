//! The one boundary between nalgebra (f64, kinematics) and rapier's glam (f32).

use nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion};
use rapier3d::math::{Pose as RPose, Rotation, Vector};
use rapier3d::prelude::{ColliderBuilder, SharedShape};

use glint_shared::geometry::Pose;
use glint_shared::robot::Primitive;
use glint_shared::scene::Shape;

pub fn to_rapier(iso: &Isometry3<f64>) -> RPose {
    let t = iso.translation.vector;
    let q = iso.rotation.quaternion();
    RPose::from_parts(
        Vector::new(t.x as f32, t.y as f32, t.z as f32),
        Rotation::from_xyzw(q.i as f32, q.j as f32, q.k as f32, q.w as f32).normalize(),
    )
}

pub fn from_rapier(p: &RPose) -> Isometry3<f64> {
    let t = p.translation;
    let r = p.rotation;
    Isometry3::from_parts(
        Translation3::new(t.x as f64, t.y as f64, t.z as f64),
        UnitQuaternion::from_quaternion(Quaternion::new(
            r.w as f64, r.x as f64, r.y as f64, r.z as f64,
        )),
    )
}

pub fn pose_of(p: &RPose) -> Pose {
    Pose::from_isometry(&from_rapier(p))
}

/// rapier's cylinders run along their local y; Glint's (and URDF's) along z.
fn z_to_y() -> RPose {
    RPose::from_rotation(Rotation::from_rotation_x(std::f32::consts::FRAC_PI_2))
}

/// A robot collision primitive as a collider placed at `origin` on its body.
pub fn primitive_collider(origin: &Isometry3<f64>, p: &Primitive) -> ColliderBuilder {
    let o = to_rapier(origin);
    match p {
        Primitive::Sphere { radius } => ColliderBuilder::ball(*radius as f32).position(o),
        Primitive::Cylinder { radius, length } => {
            ColliderBuilder::cylinder((*length / 2.0) as f32, *radius as f32).position(o * z_to_y())
        }
        Primitive::Box { size } => ColliderBuilder::cuboid(
            (size[0] / 2.0) as f32,
            (size[1] / 2.0) as f32,
            (size[2] / 2.0) as f32,
        )
        .position(o),
    }
}

fn shared_shape(s: &Shape) -> Result<SharedShape, String> {
    Ok(match s {
        Shape::Box { half_extents_m: h } => {
            SharedShape::cuboid(h[0] as f32, h[1] as f32, h[2] as f32)
        }
        Shape::Cylinder {
            radius_m,
            half_height_m,
        } => SharedShape::compound(vec![(
            z_to_y(),
            SharedShape::cylinder(*half_height_m as f32, *radius_m as f32),
        )]),
        Shape::Capsule {
            radius_m,
            half_height_m,
        } => SharedShape::capsule_z(*half_height_m as f32, *radius_m as f32),
        Shape::ConvexHull { points_m } => {
            let pts: Vec<Vector> = points_m
                .iter()
                .map(|p| Vector::new(p[0] as f32, p[1] as f32, p[2] as f32))
                .collect();
            SharedShape::convex_hull(&pts).ok_or_else(|| "degenerate convex hull".to_string())?
        }
        Shape::Compound { parts } => {
            let mut v = Vec::with_capacity(parts.len());
            for (pose, part) in parts {
                v.push((to_rapier(&pose.to_isometry()), shared_shape(part)?));
            }
            SharedShape::compound(v)
        }
    })
}

/// An object's shape as a collider builder (no mass or material yet).
pub fn object_collider(s: &Shape) -> Result<ColliderBuilder, String> {
    Ok(match s {
        Shape::Cylinder {
            radius_m,
            half_height_m,
        } => ColliderBuilder::cylinder(*half_height_m as f32, *radius_m as f32).position(z_to_y()),
        other => ColliderBuilder::new(shared_shape(other)?),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip_is_f32_exact_enough() {
        let iso = Isometry3::new(
            nalgebra::Vector3::new(0.1, -0.2, 0.3),
            nalgebra::Vector3::new(0.2, -0.1, 0.4),
        );
        let back = from_rapier(&to_rapier(&iso));
        assert!((back.translation.vector - iso.translation.vector).norm() < 1e-6);
        assert!(back.rotation.angle_to(&iso.rotation) < 1e-6);
    }
}
