//! The IR image the depth camera sees under its own projector (`docs/sources.md` (The depth sensor)).
//!
//! Light travels by the same optics as in the colour render, with no per-material failure
//! anywhere:
//! - **Direct light.** A surface point that the projector sees along a straight, clear
//!   line gets the pattern's value at its projector pixel, intensity * cos / r^2.
//! - **Bent light.** Projector rays that meet glass or metal are traced forward
//!   (Snell refraction at every wall, a Fresnel split into reflected and transmitted
//!   parts at every interface, total internal reflection, mirror reflection widened by
//!   roughness) until they land on a diffuse surface; each landing is stored as a photon
//!   and camera rays gather them there (a small Gaussian kernel).
//! - **Camera rays** follow the same optics to the diffuse surfaces they see (through
//!   glass, off metal). Glass and metal also send the projector's light straight to the
//!   camera by their specular lobe (GGX): where the mirror direction points at the camera
//!   the pixel saturates.
//!
//! Radiance is in 10-bit IR units before noise; the noise model is Landau et al. 2016's.

use parry3d::math::Vector;
use rayon::prelude::*;

use glint_shared::rng::Rng;

use crate::model::CameraModel;
use crate::optics::{NUDGE, reflect, rough_reflect, schlick, specular_lobe, through_glass};
use crate::pattern::DotPattern;
use crate::photons::{Photon, PhotonMap};
use crate::scene::{Hit, Optics, RenderScene, Surface};

const FAR: f32 = 10.0;
/// Optical interactions after which a path is dropped.
const MAX_BOUNCES: u32 = 6;
/// GGX roughness of a polished glass surface.
const GLASS_ALPHA: f32 = 0.01;

/// The optical constants of the IR path.
#[derive(Debug, Clone, Copy)]
pub struct IrOptics {
    /// Pixel value of a dot's peak on a white Lambertian plane 1 m from the projector,
    /// facing it (10-bit units; 0 = projector covered).
    pub power: f32,
    /// Projector sub-rays per projector pixel along each axis, for bent light.
    pub photon_sub: usize,
    /// Photon gathering kernel (Gaussian sigma), m.
    pub photon_sigma_m: f32,
    /// Paths whose weight falls below this are dropped.
    pub min_weight: f32,
    /// Camera sub-rays for a rough mirror (metal) reflection seen directly; one at each
    /// later bounce ([`IrOptics::rays_at`]).
    pub metal_rays: usize,
}

impl IrOptics {
    /// Sub-rays of a rough metal reflection `bounce` interactions after the camera: the
    /// lobe is split into `metal_rays` where the camera sees the metal, and followed by
    /// one ray after that, an estimate of the same light (each ray is the lobe's sample)
    /// whose noise lies in the paths' small later terms. Splitting at every bounce
    /// grew the rays four-fold per bounce: 197,576 of a bench frame's 217,126 IR casts
    /// below the first hit.
    pub fn rays_at(&self, bounce: u32) -> usize {
        if bounce == 0 { self.metal_rays.max(1) } else { 1 }
    }
}

/// The projector: where it is, how it maps world points to pattern pixels.
#[derive(Debug)]
pub struct Projector<'a> {
    pub pos: Vector,
    pattern: &'a DotPattern,
    /// Optical frame from world (rows), camera position.
    rot_t: [Vector; 3],
    rot: [Vector; 3],
    cam: Vector,
    baseline: f32,
    fx: f32,
    fy: f32,
    cx: f32,
    cy: f32,
}

impl<'a> Projector<'a> {
    pub fn new(model: &CameraModel, pattern: &'a DotPattern) -> Self {
        let r = model.pose.rotation.to_rotation_matrix();
        let m = r.matrix();
        let col = |j: usize| Vector::new(m[(0, j)] as f32, m[(1, j)] as f32, m[(2, j)] as f32);
        let row = |i: usize| Vector::new(m[(i, 0)] as f32, m[(i, 1)] as f32, m[(i, 2)] as f32);
        let t = model.pose.translation.vector;
        let i = &model.intrinsics;
        let p = model.projector;
        Self {
            pos: Vector::new(p.x as f32, p.y as f32, p.z as f32),
            pattern,
            rot_t: [col(0), col(1), col(2)],
            rot: [row(0), row(1), row(2)],
            cam: Vector::new(t.x as f32, t.y as f32, t.z as f32),
            baseline: (model.projector - nalgebra::Point3::from(t)).norm() as f32,
            fx: i.fx as f32,
            fy: i.fy as f32,
            cx: i.cx as f32,
            cy: i.cy as f32,
        }
    }

    /// Projector pixel of a world point, if in front of the projector.
    pub fn pixel(&self, p: Vector) -> Option<(f32, f32)> {
        let q = p - self.cam;
        let c = Vector::new(self.rot_t[0].dot(q) - self.baseline, self.rot_t[1].dot(q), self.rot_t[2].dot(q));
        (c.z > 1e-4).then(|| (self.fx * c.x / c.z + self.cx, self.fy * c.y / c.z + self.cy))
    }

    /// Pattern value lighting world point p (0 outside the field).
    fn pattern_at(&self, p: Vector) -> f32 {
        self.pixel(p).map_or(0.0, |(u, v)| self.pattern.at(u as f64, v as f64))
    }

    /// World direction of the ray through projector pixel (u, v) and its solid angle
    /// per unit pixel area.
    fn ray(&self, u: f32, v: f32) -> (Vector, f32) {
        let c = Vector::new((u - self.cx) / self.fx, (v - self.cy) / self.fy, 1.0);
        let len = c.length();
        let d = Vector::new(self.rot[0].dot(c), self.rot[1].dot(c), self.rot[2].dot(c)) / len;
        (d, 1.0 / (self.fx * self.fy * len * len * len))
    }
}

/// Near-IR reflectance of a metal at normal incidence: its reflectance rises toward the
/// red, so the reddest channel of the visible F0 stands in for 830 nm.
fn metal_f0_ir(f0: [f32; 3]) -> f32 {
    f0[0].max(f0[1]).max(f0[2])
}

/// Near-IR albedo of a diffuse surface from its visible albedo: most dyes and pigments
/// are clear in the near infrared, so surfaces are brighter and closer to each other
/// there than in the visible.
pub fn ir_albedo(visible: [f32; 3]) -> f32 {
    let lum = 0.2126 * visible[0] + 0.7152 * visible[1] + 0.0722 * visible[2];
    0.25 + 0.5 * lum.clamp(0.0, 1.0)
}

/// What a pixel whose camera ray first meets the cell's fixed parts (table, walls) or
/// the arm keeps for the next frame of the same arm pose, projector and table surface:
/// the hit ([`Fixed::key`]), the colour and IR albedos there, and whether those parts
/// shade it from the projector. The next frame takes them where its hit has the same
/// key, so it computes nothing twice and its bits are the same.
#[derive(Debug, Clone, Copy, Default)]
pub struct Fixed {
    pub at: [u32; 8],
    /// The hit's distance along the camera ray.
    pub t: f32,
    pub albedo: [f32; 3],
    pub ir_albedo: f32,
    /// The projector's direct irradiance there where the cell's fixed parts and the arm
    /// do not shade it from the projector (0 where they do, or where it faces away).
    pub direct: f32,
    /// The ambient and direct colour light there, where nothing but the cell's fixed
    /// parts and the arm could shade it ([`crate::shade::Shader::fixed_colour`]).
    pub light: Option<crate::shade::Lit>,
}

impl Fixed {
    /// A hit's point and normal (bits) and what it lies on (the surface's code, and
    /// the arm's part counted from the arm's first, which no object before it moves):
    /// never all zero, as the normal is a unit vector.
    pub fn key(scene: &RenderScene, h: &Hit) -> [u32; 8] {
        let part = h.item.and_then(|i| scene.arm_part(i)).unwrap_or(u32::MAX);
        let [a, b, c, d, e, f] =
            [h.point.x, h.point.y, h.point.z, h.normal.x, h.normal.y, h.normal.z].map(f32::to_bits);
        [a, b, c, d, e, f, part, h.surface.code() as u32]
    }

    /// The first hit this keeps, if it keeps one: the hit [`RenderScene::cast`] gave for
    /// the pixel's ray, rebuilt from its key (the arm's part counted from the arm's first
    /// item of `scene`).
    pub fn hit(&self, scene: &RenderScene) -> Option<Hit> {
        if self.at == [0; 8] {
            return None;
        }
        let v = |i: usize| {
            Vector::new(f32::from_bits(self.at[i]), f32::from_bits(self.at[i + 1]), f32::from_bits(self.at[i + 2]))
        };
        let surface = Surface::fixed_of_code(self.at[7] as u16)?;
        let item = (surface == Surface::Robot).then(|| scene.arm_item(self.at[6]));
        Some(Hit { t: self.t, point: v(0), normal: v(3), surface, item })
    }
}

/// The IR side of one render: the projector, the photon map, the optics.
#[derive(Debug)]
pub struct IrScene<'a> {
    pub projector: Projector<'a>,
    pub photons: PhotonMap<f32>,
    pub optics: IrOptics,
}

impl<'a> IrScene<'a> {
    /// Traces the projector's light through every glass and metal item of `scene`.
    pub fn new(scene: &RenderScene, model: &CameraModel, pattern: &'a DotPattern, optics: IrOptics, seed: u64) -> Self {
        let projector = Projector::new(model, pattern);
        let photons = if optics.power > 0.0 { trace_photons(scene, &projector, &optics, seed) } else { Vec::new() };
        Self { photons: PhotonMap::build(photons, optics.photon_sigma_m), projector, optics }
    }

    /// Irradiance reaching a diffuse point from the projector, direct and bent.
    fn irradiance(&self, scene: &RenderScene, p: Vector, n: Vector) -> f32 {
        let direct = self.direct(p, n, |o, q| scene.blocked(o, q));
        direct + self.photons.irradiance(p, n)
    }

    /// The projector's direct irradiance at p (normal n) unless `shaded` (from p nudged
    /// off the surface to the projector).
    fn direct(&self, p: Vector, n: Vector, shaded: impl Fn(Vector, Vector) -> bool) -> f32 {
        let to = self.projector.pos - p;
        let r2 = to.length_squared();
        let cos = n.dot(to) / r2.sqrt();
        if cos > 0.0 && !shaded(p + n * NUDGE, self.projector.pos) {
            self.projector.pattern_at(p) * cos / r2
        } else {
            0.0
        }
    }

    /// The projector's light sent straight to the viewer by a specular surface.
    fn specular(&self, scene: &RenderScene, h: &Hit, v: Vector, alpha: f32, f0: f32) -> f32 {
        let to = self.projector.pos - h.point;
        let r2 = to.length_squared();
        let l = to / r2.sqrt();
        let lobe = specular_lobe(h.normal, l, v, alpha, f0);
        if lobe <= 0.0 || scene.blocked(h.point + h.normal * NUDGE, self.projector.pos) {
            return 0.0;
        }
        self.projector.pattern_at(h.point) * h.normal.dot(l) / r2 * lobe
    }

    /// IR radiance (10-bit units before noise) seen along o + t d whose first hit is `hit`
    /// (for a first hit on the cell's fixed parts or the arm whose [`Fixed`] is known,
    /// [`Self::fixed_radiance`]).
    pub fn radiance(&self, scene: &RenderScene, d: Vector, hit: Option<&Hit>, rng: &mut Rng) -> f32 {
        if self.optics.power <= 0.0 {
            return 0.0;
        }
        self.optics.power * self.along(scene, d, hit, 0, 1.0, rng)
    }

    /// [`Self::radiance`] of a first hit on the cell's fixed parts or the arm, whose
    /// [`Fixed`] is known: no random number is drawn there.
    pub fn fixed_radiance(&self, scene: &RenderScene, hit: Option<&Hit>, fixed: &Fixed) -> f32 {
        match hit {
            Some(h) if self.optics.power > 0.0 => self.lit_fixed(scene, h, fixed),
            _ => 0.0,
        }
    }

    /// [`Self::irradiance`] with the projector's direct light that the cell's fixed parts
    /// and the arm let through kept ([`Fixed::direct`]): only the objects are tested.
    fn lit_fixed(&self, scene: &RenderScene, h: &Hit, f: &Fixed) -> f32 {
        let (p, n) = (h.point, h.normal);
        let direct =
            if f.direct > 0.0 && !scene.blocked_by_objects(p + n * NUDGE, self.projector.pos) { f.direct } else { 0.0 };
        self.optics.power * (f.ir_albedo / std::f32::consts::PI * (direct + self.photons.irradiance(p, n)))
    }

    /// What a first hit on the cell's fixed parts or the arm (a diffuse surface) keeps
    /// from one frame to the next: its IR albedo and whether those parts shade it from the
    /// projector (`at`: its [`Fixed::key`]; `colour`: its colour albedo,
    /// [`crate::shade::Shader::albedo`]).
    pub fn fixed(&self, scene: &RenderScene, h: &Hit, at: [u32; 8], colour: [f32; 3]) -> Fixed {
        Fixed {
            at,
            t: h.t,
            albedo: colour,
            ir_albedo: ir_albedo(scene.albedo(h)),
            direct: self.direct(h.point, h.normal, |o, q| scene.blocked_by_fixed(o, q)),
            light: None,
        }
    }

    fn trace(&self, scene: &RenderScene, o: Vector, d: Vector, bounce: u32, w: f32, rng: &mut Rng) -> f32 {
        let hit = scene.cast(o, d, FAR, None);
        self.along(scene, d, hit.as_ref(), bounce, w, rng)
    }

    fn along(&self, scene: &RenderScene, d: Vector, hit: Option<&Hit>, bounce: u32, w: f32, rng: &mut Rng) -> f32 {
        let Some(h) = hit else { return 0.0 };
        let optics = h.item.map(|i| &scene.items[i].optics);
        let n = h.normal;
        match optics {
            Some(Optics::Glass { ior, .. }) => {
                let f0 = ((ior - 1.0) / (ior + 1.0)).powi(2);
                let mut l = self.specular(scene, h, -d, GLASS_ALPHA, f0);
                if bounce >= MAX_BOUNCES {
                    return l;
                }
                let f = schlick(-d.dot(n), f0);
                if w * f > self.optics.min_weight {
                    l += f * self.trace(scene, h.point + n * NUDGE, reflect(d, n), bounce + 1, w * f, rng);
                }
                if let Some(i) = h.item {
                    for x in through_glass(scene, i, h.point, d, n, *ior) {
                        let (q, o, t) = (x.point, x.dir, x.share);
                        if w * (1.0 - f) * t > self.optics.min_weight {
                            l += (1.0 - f) * t * self.trace(scene, q, o, bounce + 1, w * (1.0 - f) * t, rng);
                        }
                    }
                }
                l
            }
            Some(Optics::Metal { f0, roughness }) => {
                let f0 = metal_f0_ir(*f0);
                let mut l = self.specular(scene, h, -d, roughness.max(0.005), f0);
                if bounce >= MAX_BOUNCES {
                    return l;
                }
                let k = self.optics.rays_at(bounce);
                let f = schlick(-d.dot(n), f0);
                if w * f > self.optics.min_weight {
                    let mut acc = 0.0;
                    for _ in 0..k {
                        let r = rough_reflect(d, n, *roughness, rng);
                        acc += self.trace(scene, h.point + n * NUDGE, r, bounce + 1, w * f / k as f32, rng);
                    }
                    l += f * acc / k as f32;
                }
                l
            }
            _ => {
                let rho = ir_albedo(scene.albedo(h));
                rho / std::f32::consts::PI * self.irradiance(scene, h.point, n)
            }
        }
    }
}

/// Follows one projector ray (flux `flux`) until it lands on a diffuse surface after at
/// least one glass or metal interaction; landings go to `out`.
#[allow(clippy::too_many_arguments)]
fn follow(
    scene: &RenderScene,
    o: Vector,
    d: Vector,
    flux: f32,
    bounce: u32,
    min_flux: f32,
    rng: &mut Rng,
    out: &mut Vec<Photon<f32>>,
) {
    let Some(h) = scene.cast(o, d, FAR, None) else { return };
    let n = h.normal;
    match h.item.map(|i| &scene.items[i].optics) {
        Some(Optics::Glass { ior, .. }) => {
            if bounce >= MAX_BOUNCES {
                return;
            }
            let f0 = ((ior - 1.0) / (ior + 1.0)).powi(2);
            let f = schlick(-d.dot(n), f0);
            if flux * f > min_flux {
                follow(scene, h.point + n * NUDGE, reflect(d, n), flux * f, bounce + 1, min_flux, rng, out);
            }
            if let Some(i) = h.item {
                for x in through_glass(scene, i, h.point, d, n, *ior) {
                    let (q, dir, t) = (x.point, x.dir, x.share);
                    let fl = flux * (1.0 - f) * t;
                    if fl > min_flux {
                        follow(scene, q, dir, fl, bounce + 1, min_flux, rng, out);
                    }
                }
            }
        }
        Some(Optics::Metal { f0, roughness }) => {
            if bounce >= MAX_BOUNCES {
                return;
            }
            let f = schlick(-d.dot(n), metal_f0_ir(*f0));
            let r = rough_reflect(d, n, *roughness, rng);
            if flux * f > min_flux {
                follow(scene, h.point + n * NUDGE, r, flux * f, bounce + 1, min_flux, rng, out);
            }
        }
        _ => {
            if bounce > 0 {
                out.push(Photon { p: h.point, n, flux });
            }
        }
    }
}

/// Projector rays over every projector pixel that sees a glass or metal item, `sub` x
/// `sub` per pixel, each from its own random stream (the same photons whatever the
/// thread count).
fn trace_photons(scene: &RenderScene, proj: &Projector, optics: &IrOptics, seed: u64) -> Vec<Photon<f32>> {
    let pat = proj.pattern;
    let (w, h) = (pat.width, pat.height);
    let mut want = vec![false; w * h];
    for i in scene.optical_items() {
        let it = &scene.items[i];
        let to = it.center - proj.pos;
        let dist = to.length();
        if dist <= it.radius {
            want.iter_mut().for_each(|x| *x = true);
            continue;
        }
        let Some((u, v)) = proj.pixel(it.center) else { continue };
        // Bounding sphere's image radius (conservative) in projector pixels.
        let r_px = proj.fx.max(proj.fy) * it.radius / (dist - it.radius).max(1e-3) * 1.2 + 2.0;
        let (ua, ub) = ((u - r_px).floor() as i32 - pat.u0, (u + r_px).ceil() as i32 - pat.u0);
        let (va, vb) = ((v - r_px).floor() as i32 - pat.v0, (v + r_px).ceil() as i32 - pat.v0);
        for y in va.max(0)..vb.min(h as i32) {
            for x in ua.max(0)..ub.min(w as i32) {
                let (du, dv) = ((x + pat.u0) as f32 - u, (y + pat.v0) as f32 - v);
                if du * du + dv * dv <= r_px * r_px {
                    want[y as usize * w + x as usize] = true;
                }
            }
        }
    }
    let optical: Vec<usize> = scene.optical_items().collect();
    let sub = optics.photon_sub.max(1);
    // The cut-off relative to one sub-ray's flux on the optical axis.
    let min_flux = optics.min_weight / (proj.fx * proj.fy * (sub * sub) as f32);
    (0..h)
        .into_par_iter()
        .flat_map_iter(|y| {
            let mut out = Vec::new();
            for x in 0..w {
                if !want[y * w + x] {
                    continue;
                }
                let mut rng = Rng::fork(seed ^ 0x1A_F070_F07E, (y * w + x) as u64);
                let (u, v) = ((x as i32 + pat.u0) as f32, (y as i32 + pat.v0) as f32);
                for sy in 0..sub {
                    for sx in 0..sub {
                        let uu = u - 0.5 + (sx as f32 + 0.5) / sub as f32;
                        let vv = v - 0.5 + (sy as f32 + 0.5) / sub as f32;
                        let value = pat.at(uu as f64, vv as f64);
                        if value <= 1e-4 {
                            continue;
                        }
                        let (d, omega) = proj.ray(uu, vv);
                        // A ray whose first hit cannot be glass or metal leaves no photon
                        // (and draws no random number).
                        if !optical.iter().any(|&i| scene.may_meet(i, proj.pos, d, FAR)) {
                            continue;
                        }
                        let flux = value * omega / (sub * sub) as f32;
                        follow(scene, proj.pos, d, flux, 0, min_flux, &mut rng, &mut out);
                    }
                }
            }
            out
        })
        .collect()
}

/// Sensor noise on one IR pixel (Landau et al. 2016): multiplicative speckle
/// Gamma(shape, scale), additive Gaussian read noise, 10-bit quantisation and clipping.
/// `speckle`: the speckle's Gamma(shape) ([`Gamma::new`], made once for a frame).
#[inline]
pub fn noisy(value: f32, speckle: &Gamma, gamma_scale: f64, add_mean: f64, add_sigma: f64, rng: &mut Rng) -> u16 {
    let g = speckle.draw(rng) * gamma_scale;
    let x = value as f64 * g + add_mean + add_sigma * rng.gaussian();
    // x.round().clamp(0.0, 1023.0) as u16, without the library call (NaN gives 0).
    crate::floors::round_u32_f64(x).min(1023) as u16
}

/// Gamma(shape >= 1, scale 1) by Marsaglia and Tsang: their constants d = shape - 1/3
/// and c = 1 / sqrt(9 d), worked out once for every draw of a shape (a square root and a
/// division per pixel before).
#[derive(Debug, Clone, Copy)]
pub struct Gamma {
    d: f64,
    c: f64,
}

impl Gamma {
    pub fn new(shape: f64) -> Self {
        let d = shape - 1.0 / 3.0;
        Self { d, c: 1.0 / (9.0 * d).sqrt() }
    }

    /// One draw, with Marsaglia and Tsang's squeeze: a u below 1 - 0.0331 x^4 (a lower
    /// bound of the acceptance ratio, so such a u passes the test with the logs too) is
    /// taken without the two logs, as nine in ten are; the same draws and the same value
    /// (tested against the test alone).
    #[inline]
    pub fn draw(&self, rng: &mut Rng) -> f64 {
        marsaglia_tsang::<true>(self.d, self.c, rng)
    }
}

/// Marsaglia and Tsang's rejection loop for constants d and c, with the squeeze or (for
/// the test that it changes nothing) without.
#[inline]
fn marsaglia_tsang<const SQUEEZED: bool>(d: f64, c: f64, rng: &mut Rng) -> f64 {
    loop {
        let x = rng.gaussian();
        let v = (1.0 + c * x).powi(3);
        if v <= 0.0 {
            continue;
        }
        let u = rng.unit();
        if (SQUEEZED && u < 1.0 - SQUEEZE * (x * x) * (x * x)) || u.ln() < 0.5 * x * x + d - d * v + d * v.ln() {
            return d * v;
        }
    }
}

/// Marsaglia and Tsang's squeeze constant (2000, "A simple method for generating gamma
/// variables").
const SQUEEZE: f64 = 0.0331;

#[cfg(test)]
mod tests {
    use super::*;
    use crate::optics::refract;

    #[test]
    fn rough_metal_splits_only_where_the_camera_sees_it() {
        let o = IrOptics { power: 1.0, photon_sub: 2, photon_sigma_m: 5e-4, min_weight: 0.01, metal_rays: 4 };
        assert_eq!((0..MAX_BOUNCES).map(|b| o.rays_at(b)).collect::<Vec<_>>(), [4, 1, 1, 1, 1, 1]);
        assert_eq!(IrOptics { metal_rays: 0, ..o }.rays_at(0), 1);
    }

    /// The squeeze takes no draw another value than the test with the logs alone: the
    /// same values, bit for bit, over a million draws at each of shapes from 1 (the
    /// smallest `gamma` takes) to 100 and the speckle's 4.54; and it takes 91.8% of the
    /// draws of a seed (1 - 0.0331 E[x^4] clipped at zero is 91.72% by quadrature; the
    /// 100,000 draws' binomial spread is 0.09%).
    #[test]
    fn the_gamma_squeeze_changes_no_draw() {
        assert_eq!(SQUEEZE, 0.0331);
        for (k, shape) in [1.0, 1.3, 2.0, 4.54, 10.0, 100.0].into_iter().enumerate() {
            let (mut a, mut b) = (Rng::new(k as u64), Rng::new(k as u64));
            let g = Gamma::new(shape);
            for _ in 0..1_000_000 {
                let plain = marsaglia_tsang::<false>(g.d, g.c, &mut b);
                assert_eq!(g.draw(&mut a).to_bits(), plain.to_bits(), "shape {shape}");
            }
        }
        let mut rng = Rng::new(9);
        let squeezed = (0..100_000)
            .filter(|_| {
                let x = rng.gaussian();
                rng.unit() < 1.0 - SQUEEZE * x.powi(4)
            })
            .count();
        assert_eq!(squeezed, 91_849);
    }

    #[test]
    fn gamma_speckle_has_the_published_mean_and_spread() {
        let mut rng = Rng::new(1);
        let g = Gamma::new(4.54);
        let xs: Vec<f64> = (0..20000).map(|_| g.draw(&mut rng) * 0.196).collect();
        let m = xs.iter().sum::<f64>() / xs.len() as f64;
        let sd = (xs.iter().map(|x| (x - m).powi(2)).sum::<f64>() / xs.len() as f64).sqrt();
        assert!((m - 4.54 * 0.196).abs() < 0.01, "mean {m}");
        assert!((sd - 4.54f64.sqrt() * 0.196).abs() < 0.01, "sd {sd}");
    }

    #[test]
    fn snell_and_total_internal_reflection() {
        // 30 degrees in air into n = 1.5: sin t = sin 30 / 1.5.
        let d = Vector::new(0.5, 0.0, -(0.75f32).sqrt());
        let t = refract(d, Vector::Z, 1.0 / 1.5).expect("refracts");
        assert!((t.x - 0.5 / 1.5).abs() < 1e-6);
        // From glass at 45 degrees: beyond the critical angle (41.8 deg), none.
        let d = Vector::new(0.5f32.sqrt(), 0.0, -(0.5f32).sqrt());
        assert!(refract(d, Vector::Z, 1.5).is_none());
        // Normal-incidence reflectance of n = 1.5 glass: 4%.
        assert!((schlick(1.0, (0.5f32 / 2.5).powi(2)) - 0.04).abs() < 1e-6);
    }

    #[test]
    fn the_ggx_lobe_is_sharp_for_polished_and_wide_for_brushed_metal() {
        let n = Vector::Z;
        let v = Vector::Z;
        let at = |deg: f32, alpha: f32| {
            let a = deg.to_radians();
            specular_lobe(n, Vector::new(a.sin(), 0.0, a.cos()), v, alpha, 0.9)
        };
        assert!(at(0.0, 0.02) > 100.0 * at(10.0, 0.02), "polished: a narrow lobe");
        assert!(at(10.0, 0.3) > 0.3 * at(0.0, 0.3), "brushed: a wide lobe");
    }
}
