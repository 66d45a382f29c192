//! Scene primitives: shapes, the arm's colliders and bodies of revolution as Foxglove
//! primitives of one entity.

use foxglove::messages as fx;
use nalgebra::Isometry3;

use glint_shared::robot::Primitive;
use glint_shared::scene::{Category, SceneObject, Shape};

use super::{fx_pose, rgba, stamp, v3};

/// Primitives of one entity, collected shape by shape.
#[derive(Debug, Default)]
pub(crate) struct Prims {
    cubes: Vec<fx::CubePrimitive>,
    cylinders: Vec<fx::CylinderPrimitive>,
    spheres: Vec<fx::SpherePrimitive>,
    triangles: Vec<fx::TriangleListPrimitive>,
}

impl Prims {
    pub(crate) fn cube(&mut self, pose: &Isometry3<f64>, size: [f64; 3], color: Option<fx::Color>) {
        self.cubes.push(fx::CubePrimitive { pose: fx_pose(pose), size: v3(size), color });
    }

    pub(crate) fn cylinder(&mut self, pose: &Isometry3<f64>, radius: f64, length: f64, color: Option<fx::Color>) {
        self.cylinders.push(fx::CylinderPrimitive {
            pose: fx_pose(pose),
            size: v3([2.0 * radius, 2.0 * radius, length]),
            bottom_scale: 1.0,
            top_scale: 1.0,
            color,
        });
    }

    pub(crate) fn mesh(
        &mut self,
        pose: &Isometry3<f64>,
        points: &[[f64; 3]],
        indices: &[[u32; 3]],
        color: Option<fx::Color>,
    ) {
        self.triangles.push(fx::TriangleListPrimitive {
            pose: fx_pose(pose),
            points: points.iter().map(|p| fx::Point3 { x: p[0], y: p[1], z: p[2] }).collect(),
            color,
            colors: Vec::new(),
            indices: indices.iter().flatten().copied().collect(),
        });
    }

    pub(crate) fn primitive(&mut self, pose: &Isometry3<f64>, p: &Primitive, color: Option<fx::Color>) {
        match p {
            Primitive::Sphere { radius } => {
                self.spheres.push(fx::SpherePrimitive { pose: fx_pose(pose), size: v3([2.0 * radius; 3]), color })
            }
            Primitive::Cylinder { radius, length } => self.cylinder(pose, *radius, *length, color),
            Primitive::Box { size } => self.cube(pose, *size, color),
        }
    }

    /// An object's shape at `pose` (its frame in the entity's frame).
    pub(crate) fn shape(&mut self, pose: &Isometry3<f64>, shape: &Shape, color: Option<fx::Color>) {
        match shape {
            Shape::Box { half_extents_m: h } => self.cube(pose, [2.0 * h[0], 2.0 * h[1], 2.0 * h[2]], color),
            Shape::Cylinder { radius_m, half_height_m } => self.cylinder(pose, *radius_m, 2.0 * half_height_m, color),
            Shape::Capsule { radius_m, half_height_m } => {
                self.cylinder(pose, *radius_m, 2.0 * half_height_m, color);
                for s in [-1.0, 1.0] {
                    let end = pose * Isometry3::translation(0.0, 0.0, s * half_height_m);
                    self.primitive(&end, &Primitive::Sphere { radius: *radius_m }, color);
                }
            }
            Shape::ConvexHull { points_m } => {
                let pts: Vec<_> = points_m
                    .iter()
                    .map(|p| parry3d::math::Vector::new(p[0] as f32, p[1] as f32, p[2] as f32))
                    .collect();
                let (v, idx) = parry3d::transformation::convex_hull(&pts);
                let v: Vec<[f64; 3]> = v.iter().map(|p| [p.x as f64, p.y as f64, p.z as f64]).collect();
                self.mesh(pose, &v, &idx, color);
            }
            Shape::Compound { parts } => {
                for (p, s) in parts {
                    self.shape(&(pose * p.to_isometry()), s, color);
                }
            }
            Shape::Revolved { profile_m, .. } => {
                let (v, idx) = revolve(profile_m, 32);
                self.mesh(pose, &v, &idx, color);
            }
        }
    }

    pub(crate) fn entity(self, cell: &str, id: String, time_ns: u64) -> fx::SceneEntity {
        fx::SceneEntity {
            timestamp: stamp(time_ns),
            frame_id: format!("{cell}/world"),
            id,
            cubes: self.cubes,
            cylinders: self.cylinders,
            spheres: self.spheres,
            triangles: self.triangles,
            ..Default::default()
        }
    }
}

/// The outer surface of a body of revolution about z, `segments` around.
fn revolve(profile: &[[f64; 2]], segments: u32) -> (Vec<[f64; 3]>, Vec<[u32; 3]>) {
    let mut v = Vec::new();
    for &[r, z] in profile {
        for k in 0..segments {
            let a = std::f64::consts::TAU * k as f64 / segments as f64;
            v.push([r * a.cos(), r * a.sin(), z]);
        }
    }
    let mut idx = Vec::new();
    for i in 0..profile.len().saturating_sub(1) as u32 {
        for k in 0..segments {
            let (a, b) = (i * segments + k, i * segments + (k + 1) % segments);
            let (c, d) = (a + segments, b + segments);
            idx.push([a, b, d]);
            idx.push([a, d, c]);
        }
    }
    (v, idx)
}

pub(crate) fn object_color(o: &SceneObject) -> Option<fx::Color> {
    let [r, g, b] = o.spec.material.color_rgb;
    let a = match o.spec.material.category {
        Category::Opaque => 1.0,
        Category::Transparent => 0.35,
        Category::Specular => 0.9,
    };
    rgba(r, g, b, a)
}
