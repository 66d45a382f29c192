//! Ground-truth top-down grasps computed from an object's true shape and pose (not
//! from perception): the closing axis along the object's narrowest horizontal extent,
//! centred on it, at a height that puts the pads on the object and keeps the palm off.

use nalgebra::{Point3, Vector2};

use crate::msg::Grasp;
use crate::scene::{SceneObject, Shape};

/// Distance from the TCP up to the palm's lowest point, m (Sawyer electric gripper).
pub const TCP_TO_PALM_M: f64 = 0.067;

/// Points on the surface of a shape, in its own frame, dense enough for extents.
pub fn surface_points(s: &Shape) -> Vec<Point3<f64>> {
    let ring = |r: f64, z: f64, n: usize| -> Vec<Point3<f64>> {
        (0..n)
            .map(|k| {
                let a = std::f64::consts::TAU * k as f64 / n as f64;
                Point3::new(r * a.cos(), r * a.sin(), z)
            })
            .collect()
    };
    match s {
        Shape::Box { half_extents_m: h } => {
            let mut v = Vec::with_capacity(8);
            for sx in [-1.0, 1.0] {
                for sy in [-1.0, 1.0] {
                    for sz in [-1.0, 1.0] {
                        v.push(Point3::new(sx * h[0], sy * h[1], sz * h[2]));
                    }
                }
            }
            v
        }
        Shape::Cylinder { radius_m, half_height_m } => {
            let mut v = ring(*radius_m, -half_height_m, 32);
            v.extend(ring(*radius_m, *half_height_m, 32));
            v
        }
        Shape::Capsule { radius_m: r, half_height_m: h } => {
            let mut v = Vec::new();
            for (k, lat) in [-1.0f64, -0.7, -0.35, 0.0, 0.35, 0.7, 1.0].iter().enumerate() {
                let phi = lat * std::f64::consts::FRAC_PI_2;
                let z0 = if *lat < 0.0 {
                    -h
                } else if *lat > 0.0 {
                    *h
                } else {
                    0.0
                };
                let n = if k == 0 || k == 6 { 1 } else { 24 };
                for p in ring(r * phi.cos(), z0 + r * phi.sin(), n) {
                    v.push(p);
                }
                if *lat == 0.0 {
                    v.extend(ring(*r, -h, 24));
                    v.extend(ring(*r, *h, 24));
                }
            }
            v
        }
        Shape::ConvexHull { points_m } => points_m.iter().map(|p| Point3::new(p[0], p[1], p[2])).collect(),
        Shape::Revolved { profile_m, .. } => {
            Shape::revolved_points(profile_m, 32).into_iter().map(|p| Point3::new(p[0], p[1], p[2])).collect()
        }
        Shape::Compound { parts } => parts
            .iter()
            .flat_map(|(pose, s)| {
                let iso = pose.to_isometry();
                surface_points(s).into_iter().map(move |p| iso * p)
            })
            .collect(),
    }
}

/// The narrowest horizontal width of an object and the grasp across it.
#[derive(Debug, Clone)]
pub struct TruthGrasp {
    pub grasp: Grasp,
    /// Width across the closing axis, m.
    pub width_m: f64,
    /// Height of the object's top above the table, m.
    pub top_m: f64,
}

/// The ground-truth grasp of `obj`: the first of [`truth_grasps`].
pub fn truth_grasp(obj: &SceneObject, max_width_m: f64, min_tcp_m: f64) -> Option<TruthGrasp> {
    truth_grasps(obj, max_width_m, min_tcp_m).into_iter().next()
}

/// Every closing direction (1 degree apart) whose width fits `max_width_m`, narrowest
/// first, thinned so that kept directions are at least 15 degrees apart. A caller that
/// cannot plan the first (a wall in the way) tries the next.
pub fn truth_grasps(obj: &SceneObject, max_width_m: f64, min_tcp_m: f64) -> Vec<TruthGrasp> {
    let iso = obj.pose.to_isometry();
    let pts: Vec<Point3<f64>> = surface_points(&obj.spec.shape).into_iter().map(|p| iso * p).collect();
    let top = pts.iter().map(|p| p.z).fold(f64::NEG_INFINITY, f64::max);
    let bottom = pts.iter().map(|p| p.z).fold(f64::INFINITY, f64::min);
    let mid = 0.5 * (top + bottom);
    let z = (top - 0.03).min(mid).max(top - TCP_TO_PALM_M + 0.008).max(min_tcp_m);
    let mut all = Vec::with_capacity(180);
    for k in 0..180 {
        let theta = std::f64::consts::PI * k as f64 / 180.0;
        let (s, c) = theta.sin_cos();
        let (mut lo, mut hi, mut plo, mut phi) = (f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY);
        for p in &pts {
            let a = p.x * c + p.y * s;
            let b = -p.x * s + p.y * c;
            lo = lo.min(a);
            hi = hi.max(a);
            plo = plo.min(b);
            phi = phi.max(b);
        }
        let width = hi - lo;
        if width <= max_width_m {
            let (ca, cb) = ((lo + hi) / 2.0, (plo + phi) / 2.0);
            let center = Vector2::new(ca * c - cb * s, ca * s + cb * c);
            all.push(TruthGrasp {
                grasp: Grasp {
                    x_m: center.x,
                    y_m: center.y,
                    angle_rad: theta,
                    z_m: Some(z),
                    quality: None,
                    ray_from_m: None,
                },
                width_m: width,
                top_m: top,
            });
        }
    }
    all.sort_by(|a, b| a.width_m.total_cmp(&b.width_m));
    let mut kept: Vec<TruthGrasp> = Vec::new();
    for g in all {
        let far = kept.iter().all(|k| {
            let d = crate::geometry::wrap_angle(2.0 * (k.grasp.angle_rad - g.grasp.angle_rad)).abs() / 2.0;
            d >= 15f64.to_radians()
        });
        if far {
            kept.push(g);
        }
    }
    kept
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::Pose;
    use crate::scene::Category;

    fn obj(shape: Shape, pose: Pose) -> SceneObject {
        SceneObject::plain(0, "t", shape, Category::Opaque, pose)
    }

    #[test]
    fn box_is_grasped_across_its_narrow_side() {
        let iso = nalgebra::Isometry3::new(nalgebra::Vector3::new(0.05, -0.02, 0.03), nalgebra::Vector3::z() * 0.4);
        let o = obj(Shape::Box { half_extents_m: [0.04, 0.015, 0.03] }, Pose::from_isometry(&iso));
        let t = truth_grasp(&o, 0.055, 0.006).expect("fits");
        assert!((t.width_m - 0.03).abs() < 1e-3, "{}", t.width_m);
        // Closing axis along the box's local y, which is rotated by 0.4 rad.
        let d = crate::geometry::wrap_angle(2.0 * (t.grasp.angle_rad - (0.4 + std::f64::consts::FRAC_PI_2))) / 2.0;
        assert!(d.abs() < 0.02, "{}", t.grasp.angle_rad);
        assert!((t.grasp.x_m - 0.05).abs() < 1e-3 && (t.grasp.y_m + 0.02).abs() < 1e-3);
        assert!((t.top_m - 0.06).abs() < 1e-9);
    }

    #[test]
    fn too_wide_gives_none() {
        let o = obj(Shape::Box { half_extents_m: [0.05, 0.05, 0.02] }, Pose::IDENTITY);
        assert!(truth_grasp(&o, 0.055, 0.006).is_none());
    }
}
