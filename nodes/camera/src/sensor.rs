//! The depth sensor: an Xtion-like structured-light model (reference/sensor.md §2, §5).
//!
//! - Opaque surfaces: invalid where the projector (75 mm along image x) cannot see the
//!   point or the incidence is grazing; otherwise axial noise
//!   sigma = 1.2 mm + 1.9 mm (z - 0.4 m)^2 and disparity quantised to 1/8 px.
//! - Transparent surfaces: mostly the depth of what lies behind (ClearGrasp type II) or
//!   holes (type I: glints, grazing angles), sometimes the true surface.
//! - Specular surfaces: holes where the pattern is mirrored into the camera (saturation)
//!   or away from it (too little return), and interreflection errors.

use parry3d::math::Vector;

use glint_shared::rng::Rng;

use crate::model::CameraModel;
use crate::scene::{Hit, Optics, RenderScene};

/// Tunable failure rates (reference/sensor.md: no published numbers fix them).
#[derive(Debug, Clone, Copy)]
pub struct DepthModel {
    /// Transparent: probability of reading the true surface / the background.
    pub glass_surface: f64,
    pub glass_background: f64,
    /// Glints: the projector's mirror direction within this of the camera ray, rad.
    pub glint_rad: f32,
    /// Opaque and transparent grazing limits (cosine of the incidence angle).
    pub grazing_cos_opaque: f32,
    pub grazing_cos_glass: f32,
    /// Metal: diffuse IR return = base + slope * roughness, times speckle in [0.4, 1.6]
    /// (polished metal, roughness below ~0.05, sends almost no pattern back);
    /// below `metal_threshold` the pixel is a hole.
    pub metal_return_base: f32,
    pub metal_return_slope: f32,
    pub metal_threshold: f32,
    /// Metal: probability of an interreflection error on a valid pixel.
    pub metal_interreflection: f64,
    /// Disparity quantisation step, px.
    pub disparity_step_px: f64,
}

impl Default for DepthModel {
    fn default() -> Self {
        Self {
            glass_surface: 0.1,
            glass_background: 0.55,
            glint_rad: 5f32.to_radians(),
            grazing_cos_opaque: 75f32.to_radians().cos(),
            grazing_cos_glass: 70f32.to_radians().cos(),
            metal_return_base: 0.1,
            metal_return_slope: 1.0,
            metal_threshold: 0.2,
            metal_interreflection: 0.15,
            disparity_step_px: 0.125,
        }
    }
}

fn v(p: nalgebra::Point3<f64>) -> Vector {
    Vector::new(p.x as f32, p.y as f32, p.z as f32)
}

impl DepthModel {
    /// Axial noise and disparity quantisation of a true depth z (m).
    pub fn noisy(&self, cam: &CameraModel, z: f64, rng: &mut Rng) -> f64 {
        let sigma = 1.2e-3 + 1.9e-3 * (z - 0.4).powi(2);
        let zn = z + sigma * rng.normal();
        let fb = cam.intrinsics.fx * (cam.projector - nalgebra::Point3::from(cam.pose.translation.vector)).norm();
        if fb <= 0.0 || zn <= 0.0 {
            return zn.max(0.0);
        }
        let d = fb / zn;
        let dq = (d / self.disparity_step_px).round() * self.disparity_step_px;
        if dq <= 0.0 { 0.0 } else { fb / dq }
    }

    fn in_range(cam: &CameraModel, z: f64) -> f64 {
        if z < cam.min_range_m || z > cam.max_range_m { 0.0 } else { z }
    }

    /// Can the projector light this point (glass lets the IR through)?
    fn projector_sees(&self, scene: &RenderScene, cam: &CameraModel, p: Vector, n: Vector) -> bool {
        let t = scene.transmission_ir(p + n * 2e-4, v(cam.projector));
        t > 0.0
    }

    /// Depth of an opaque surface point, or 0.
    fn opaque(&self, scene: &RenderScene, cam: &CameraModel, h: &Hit, d: Vector, rng: &mut Rng) -> f64 {
        if -d.dot(h.normal) < self.grazing_cos_opaque || !self.projector_sees(scene, cam, h.point, h.normal) {
            return 0.0;
        }
        let z = cam.depth_of(&nalgebra::Point3::new(h.point.x as f64, h.point.y as f64, h.point.z as f64));
        Self::in_range(cam, self.noisy(cam, z, rng))
    }

    /// Measured depth for the camera ray (o, d) whose first hit is `hit`.
    pub fn measure(
        &self,
        scene: &RenderScene,
        cam: &CameraModel,
        o: Vector,
        d: Vector,
        hit: Option<&Hit>,
        rng: &mut Rng,
    ) -> f64 {
        let Some(h) = hit else { return 0.0 };
        let optics = h.item.map(|i| &scene.items[i].optics);
        let cam_pos = v(nalgebra::Point3::from(cam.pose.translation.vector));
        let to_cam = (cam_pos - h.point).normalize();
        let to_proj = (v(cam.projector) - h.point).normalize();
        let mirror = (-to_proj) - h.normal * (2.0 * (-to_proj).dot(h.normal));
        let mirror_angle = mirror.dot(to_cam).clamp(-1.0, 1.0).acos();
        match optics {
            Some(Optics::Glass { .. }) => {
                if mirror_angle < self.glint_rad || -d.dot(h.normal) < self.grazing_cos_glass {
                    return 0.0;
                }
                let u = rng.unit();
                if u < self.glass_surface {
                    let z = cam.depth_of(&nalgebra::Point3::new(h.point.x as f64, h.point.y as f64, h.point.z as f64));
                    return Self::in_range(cam, self.noisy(cam, z, rng));
                }
                if u >= self.glass_surface + self.glass_background {
                    return 0.0;
                }
                // Background depth: the pattern passes through; read what lies behind.
                let mut skip = h.item;
                let mut start = o;
                for _ in 0..4 {
                    match scene.cast(start, d, 10.0, skip) {
                        Some(b) if matches!(b.item.map(|i| &scene.items[i].optics), Some(Optics::Glass { .. })) => {
                            skip = b.item;
                            start = b.point;
                        }
                        Some(b) => return self.opaque(scene, cam, &b, d, rng),
                        None => return 0.0,
                    }
                }
                0.0
            }
            Some(Optics::Metal { roughness, .. }) => {
                let sigma = 0.03 + 0.6 * roughness;
                let spec = (-(mirror_angle * mirror_angle) / (2.0 * sigma * sigma)).exp();
                if spec > 0.6 {
                    return 0.0;
                }
                let speckle = 0.4 + 1.2 * rng.unit() as f32;
                let ret = (self.metal_return_base + self.metal_return_slope * roughness) * speckle + spec;
                if ret < self.metal_threshold || !self.projector_sees(scene, cam, h.point, h.normal) {
                    return 0.0;
                }
                let z = cam.depth_of(&nalgebra::Point3::new(h.point.x as f64, h.point.y as f64, h.point.z as f64));
                if rng.unit() < self.metal_interreflection {
                    // The pattern seen via the mirror: a depth between the surface and
                    // the reflected point.
                    let r = d - h.normal * (2.0 * d.dot(h.normal));
                    if let Some(b) = scene.cast(h.point + h.normal * 2e-4, r, 2.0, h.item) {
                        return Self::in_range(cam, self.noisy(cam, z + rng.unit() * 0.5 * b.t as f64, rng));
                    }
                }
                Self::in_range(cam, self.noisy(cam, z, rng))
            }
            _ => self.opaque(scene, cam, h, d, rng),
        }
    }
}
