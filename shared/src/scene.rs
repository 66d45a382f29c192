//! The scene: objects with shapes, materials and poses. Shared by the arm (which
//! simulates it), the camera (which renders it) and the label metric.

use serde::{Deserialize, Serialize};

use crate::geometry::{Pose, PoseError};

/// What makes a shape unusable.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum ShapeError {
    #[error("a revolved profile needs at least two points")]
    ProfileTooShort,
    #[error("a revolved profile must be finite with radii >= 0")]
    ProfileNotFinite,
    #[error("a revolved profile's z must increase from bottom to top")]
    ProfileNotRising,
    #[error("wall thickness {0} must be >= 0")]
    Wall(f64),
    #[error("walls of {0} m do not fit inside the profile")]
    WallTooThick(f64),
    #[error("degenerate convex hull")]
    DegenerateHull,
    #[error("degenerate revolved profile")]
    DegenerateRevolved,
}

/// What is wrong with one object of a scene: its pose or its shape.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum ObjectFault {
    #[error(transparent)]
    Pose(#[from] PoseError),
    #[error(transparent)]
    Shape(#[from] ShapeError),
}

/// An object of a scene that cannot be modelled, by name.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("object {name}: {fault}")]
pub struct ObjectError {
    pub name: String,
    pub fault: ObjectFault,
}

impl ObjectError {
    pub fn new(name: &str, fault: impl Into<ObjectFault>) -> Self {
        Self { name: name.into(), fault: fault.into() }
    }
}

/// Collision and render shape of an object, in the object's frame (origin at its
/// centre of mass for primitives).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "snake_case")]
pub enum Shape {
    Box {
        half_extents_m: [f64; 3],
    },
    /// Axis along the object's z.
    Cylinder {
        radius_m: f64,
        half_height_m: f64,
    },
    /// Axis along the object's z.
    Capsule {
        radius_m: f64,
        half_height_m: f64,
    },
    ConvexHull {
        points_m: Vec<[f64; 3]>,
    },
    /// Rigid union of parts, each with its pose in the object frame.
    Compound {
        parts: Vec<(Pose, Shape)>,
    },
    /// A body of revolution about the object's z (glasses, cups, bottles, jars, cans,
    /// bowls): the outer profile as (radius, z) from the bottom (r may start at 0) to the
    /// top, z increasing. `wall_m` > 0 makes it hollow with walls that thick (the floor
    /// twice as thick); `open_top` leaves the top open (a rim) instead of a lid one wall
    /// thick. Rendered as the exact surface of revolution of its section's outline
    /// (`shapes::revolved_outline`); it collides as the convex hull of its outer profile.
    Revolved {
        profile_m: Vec<[f64; 2]>,
        wall_m: f64,
        open_top: bool,
    },
}

/// Segments around the axis of a revolved shape's collision hull (the camera renders the
/// exact surface of revolution, see `shapes::revolved_outline`).
pub const REVOLVED_HULL_SEGMENTS: usize = 24;

impl Shape {
    /// Points of the outer surface of a revolved profile on `n` meridians.
    pub fn revolved_points(profile: &[[f64; 2]], n: usize) -> Vec<[f64; 3]> {
        let mut v = Vec::with_capacity(profile.len() * n);
        for [r, z] in profile {
            if *r <= 1e-9 {
                v.push([0.0, 0.0, *z]);
                continue;
            }
            for k in 0..n {
                let a = std::f64::consts::TAU * k as f64 / n as f64;
                v.push([r * a.cos(), r * a.sin(), *z]);
            }
        }
        v
    }

    /// Checks a revolved profile: at least two points, finite, r >= 0, z increasing,
    /// walls thinner than every radius that is not the axis.
    pub fn validate_revolved(profile: &[[f64; 2]], wall_m: f64) -> Result<(), ShapeError> {
        if profile.len() < 2 {
            return Err(ShapeError::ProfileTooShort);
        }
        if profile.iter().flatten().any(|v| !v.is_finite()) || profile.iter().any(|p| p[0] < 0.0) {
            return Err(ShapeError::ProfileNotFinite);
        }
        if profile.windows(2).any(|w| w[1][1] <= w[0][1]) {
            return Err(ShapeError::ProfileNotRising);
        }
        if !(wall_m.is_finite() && wall_m >= 0.0) {
            return Err(ShapeError::Wall(wall_m));
        }
        if wall_m > 0.0 && profile.iter().skip(1).any(|p| p[0] <= wall_m) {
            return Err(ShapeError::WallTooThick(wall_m));
        }
        Ok(())
    }
}

impl Shape {
    /// Axis-aligned half extents of the shape in its own frame.
    pub fn half_extents(&self) -> [f64; 3] {
        match self {
            Shape::Box { half_extents_m } => *half_extents_m,
            Shape::Cylinder { radius_m, half_height_m } => [*radius_m, *radius_m, *half_height_m],
            Shape::Capsule { radius_m, half_height_m } => [*radius_m, *radius_m, half_height_m + radius_m],
            Shape::ConvexHull { points_m } => {
                let mut e = [0.0f64; 3];
                for p in points_m {
                    for (ek, pk) in e.iter_mut().zip(p) {
                        *ek = ek.max(pk.abs());
                    }
                }
                e
            }
            Shape::Revolved { profile_m, .. } => {
                let r = profile_m.iter().map(|p| p[0]).fold(0.0, f64::max);
                let z = profile_m.iter().map(|p| p[1].abs()).fold(0.0, f64::max);
                [r, r, z]
            }
            Shape::Compound { parts } => {
                let mut e = [0.0f64; 3];
                for (pose, s) in parts {
                    let h = s.half_extents();
                    let r = (h[0] * h[0] + h[1] * h[1] + h[2] * h[2]).sqrt();
                    for (ek, pk) in e.iter_mut().zip(pose.position_m) {
                        *ek = ek.max(pk.abs() + r);
                    }
                }
                e
            }
        }
    }

    /// Volume, m^3 (compound parts are assumed not to overlap).
    pub fn volume(&self) -> f64 {
        match self {
            Shape::Box { half_extents_m: h } => 8.0 * h[0] * h[1] * h[2],
            Shape::Cylinder { radius_m, half_height_m } => {
                std::f64::consts::PI * radius_m * radius_m * 2.0 * half_height_m
            }
            Shape::Capsule { radius_m: r, half_height_m: h } => {
                std::f64::consts::PI * r * r * (2.0 * h + 4.0 / 3.0 * r)
            }
            Shape::ConvexHull { points_m } => hull_volume_estimate(points_m),
            Shape::Compound { parts } => parts.iter().map(|(_, s)| s.volume()).sum(),
            Shape::Revolved { profile_m, wall_m, .. } => revolved_volume(profile_m, *wall_m),
        }
    }
}

/// Volume of material of a revolved profile (frusta between profile points; a hollow
/// body loses its interior: radii less the wall, above a floor of twice the wall).
fn revolved_volume(profile: &[[f64; 2]], wall: f64) -> f64 {
    let frusta = |inset: f64, floor: f64| -> f64 {
        profile
            .windows(2)
            .map(|w| {
                let (z0, z1) = (w[0][1].max(floor), w[1][1].max(floor));
                let (a, b) = ((w[0][0] - inset).max(0.0), (w[1][0] - inset).max(0.0));
                std::f64::consts::PI / 3.0 * (z1 - z0) * (a * a + a * b + b * b)
            })
            .sum()
    };
    let outer = frusta(0.0, f64::NEG_INFINITY);
    if wall > 0.0 { outer - frusta(wall, profile[0][1] + 2.0 * wall) } else { outer }
}

/// Volume of the bounding box scaled by 0.6: good enough for a mass from a density.
fn hull_volume_estimate(points: &[[f64; 3]]) -> f64 {
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    for p in points {
        for k in 0..3 {
            lo[k] = lo[k].min(p[k]);
            hi[k] = hi[k].max(p[k]);
        }
    }
    0.6 * (hi[0] - lo[0]) * (hi[1] - lo[1]) * (hi[2] - lo[2])
}

/// What the object is made of, as far as sensing goes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Category {
    Opaque,
    Transparent,
    Specular,
}

impl Category {
    pub fn as_str(self) -> &'static str {
        match self {
            Category::Opaque => "opaque",
            Category::Transparent => "transparent",
            Category::Specular => "specular",
        }
    }
}

/// Optical and contact properties of an object's surface.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Material {
    pub category: Category,
    /// Linear RGB: diffuse albedo (opaque), tint (transparent) or reflectance (metal).
    pub color_rgb: [f64; 3],
    /// Index of refraction (transparent materials).
    pub ior: f64,
    /// Microfacet roughness, 0 = mirror.
    pub roughness: f64,
    /// Coulomb friction coefficient.
    pub friction: f64,
    /// Printed pattern on opaque objects.
    #[serde(default)]
    pub pattern: Pattern,
}

/// A procedural surface pattern (object frame), mixing `color_rgb` with a second colour.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(tag = "type", rename_all = "snake_case")]
pub enum Pattern {
    #[default]
    Plain,
    /// Stripes across the object's z axis.
    Stripes {
        period_m: f64,
        color_rgb: [f64; 3],
    },
    Checker {
        period_m: f64,
        color_rgb: [f64; 3],
    },
}

/// A catalogue object: what it is, before it is placed.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ObjectSpec {
    /// Unique catalogue name, e.g. `opaque-test-03-cylinder`.
    pub name: String,
    /// Shape family, e.g. `box`, `cylinder`, `hull`.
    pub family: String,
    pub shape: Shape,
    pub material: Material,
    pub mass_kg: f64,
}

/// An object placed in the scene.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SceneObject {
    /// Instance id, unique within a scene.
    pub id: u32,
    pub spec: ObjectSpec,
    pub pose: Pose,
    /// False once the object has been carried out of (or fell out of) the workspace.
    pub in_workspace: bool,
}

impl SceneObject {
    /// A plain grey 100 g object of `category` at `pose` (tests, tools, hand-built scenes).
    pub fn plain(id: u32, name: &str, shape: Shape, category: Category, pose: Pose) -> Self {
        Self {
            id,
            spec: ObjectSpec {
                name: name.into(),
                family: "plain".into(),
                shape,
                material: Material {
                    category,
                    color_rgb: [0.5; 3],
                    ior: 1.5,
                    roughness: 0.5,
                    friction: 0.5,
                    pattern: Pattern::Plain,
                },
                mass_kg: 0.1,
            },
            pose,
            in_workspace: true,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_bad_revolved_profile_says_which_rule_it_breaks() {
        let good = [[0.03, 0.0], [0.03, 0.1]];
        assert_eq!(Shape::validate_revolved(&good, 0.002), Ok(()));
        assert_eq!(Shape::validate_revolved(&good[..1], 0.0), Err(ShapeError::ProfileTooShort));
        assert_eq!(Shape::validate_revolved(&[[0.03, 0.0], [f64::NAN, 0.1]], 0.0), Err(ShapeError::ProfileNotFinite));
        assert_eq!(Shape::validate_revolved(&[[-0.01, 0.0], [0.03, 0.1]], 0.0), Err(ShapeError::ProfileNotFinite));
        assert_eq!(Shape::validate_revolved(&[[0.03, 0.1], [0.03, 0.0]], 0.0), Err(ShapeError::ProfileNotRising));
        assert_eq!(Shape::validate_revolved(&good, -0.001), Err(ShapeError::Wall(-0.001)));
        assert_eq!(Shape::validate_revolved(&good, 0.03), Err(ShapeError::WallTooThick(0.03)));
        // The object's error names the object and keeps the fault.
        let e = ObjectError::new("jar", ShapeError::WallTooThick(0.03));
        assert_eq!(e.fault, ObjectFault::Shape(ShapeError::WallTooThick(0.03)));
        assert_eq!(e.to_string(), "object jar: walls of 0.03 m do not fit inside the profile");
    }
}
