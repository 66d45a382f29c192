//! Colliders from the shared shapes (the nalgebra <-> glam boundary is in
//! `glint_shared::shapes`).

use nalgebra::Isometry3;
use rapier3d::prelude::ColliderBuilder;

use glint_shared::robot::Primitive;
use glint_shared::scene::{Shape, ShapeError};
use glint_shared::shapes::{object_shape, primitive_shape};

pub use glint_shared::shapes::{from_parry as from_rapier, pose_from_parry as pose_of, to_parry as to_rapier};

/// A robot collision primitive as a collider placed at `origin` on its body.
pub fn primitive_collider(origin: &Isometry3<f64>, p: &Primitive) -> ColliderBuilder {
    let (shape, pose) = primitive_shape(origin, p);
    if let Primitive::Box { size } = p {
        let r = ROBOT_BOX_ROUNDING_M;
        let h = |s: f64| ((s / 2.0 - r).max(r)) as f32;
        return ColliderBuilder::round_cuboid(h(size[0]), h(size[1]), h(size[2]), r as f32).position(pose);
    }
    ColliderBuilder::new(shape).position(pose)
}

/// Robot boxes are rounded by this radius (same outer size).
const ROBOT_BOX_ROUNDING_M: f64 = 0.0005;

/// An object's shape as a collider builder (no mass or material yet).
pub fn object_collider(s: &Shape) -> Result<ColliderBuilder, ShapeError> {
    let (shape, pose) = object_shape(s)?;
    Ok(ColliderBuilder::new(shape).position(pose))
}
