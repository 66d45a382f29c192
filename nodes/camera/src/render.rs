//! The frame renderer: one camera ray per pixel, parallel over rows, each pixel's
//! randomness from its own stream of the frame seed (so frames are byte-identical for
//! a seed, whatever the thread count). The camera ray's first hit is shared by the
//! colour ([`crate::shade`]) and the IR ([`crate::ir`]) paths; the colour camera's
//! noise and demosaicing are [`crate::rgb`].

use parry3d::math::Vector;
use rayon::prelude::*;

use glint_shared::cell::CellGeometry;
use glint_shared::config::{CameraConfig, CellConfig, LightingConfig};
use glint_shared::geometry::Pose;
use glint_shared::msg::{Header, RgbdFrame, SCHEMA_VERSION, SceneState};
use glint_shared::rng::Rng;
use glint_shared::robot::Sawyer;

use crate::CameraError;
use crate::ir::{Fixed, Gamma, IrScene, noisy};
use crate::light::Lights;
use crate::matcher::match_ir;
use crate::model::CameraModel;
use crate::scene::RenderScene;
use crate::sensor::{Sensor, StructuredLight};
use crate::shade::Shader;

/// Everything one render produced, including ground truth for metrics.
#[derive(Debug, Clone)]
pub struct Render {
    pub width: u32,
    pub height: u32,
    /// 8-bit sRGB, row-major RGB.
    pub rgb: Vec<u8>,
    /// Measured depth (m, 0 = no reading): matched from `ir`.
    pub depth: Vec<f32>,
    /// The IR image under the projector, 10-bit.
    pub ir: Vec<u16>,
    /// Why each pixel has depth or not (the matcher's first failed test).
    pub verdict: Vec<crate::matcher::Verdict>,
    /// Photons the projector's bent light left on diffuse surfaces.
    pub photons: usize,
    /// Wall-clock seconds of the stages: projector photons, the per-pixel pass (colour
    /// and IR together, they share their camera rays), IR noise and matching, and the
    /// colour side alone (the lights' photons, shading and the colour camera; part of the
    /// first two, and the colour camera runs beside the third).
    pub timings: [f64; 4],
    /// Noise-free depth of the first surface along each ray (m, 0 = nothing).
    pub truth_depth: Vec<f32>,
    /// What each pixel sees first (see [`crate::scene::Surface::code`]).
    pub mask: Vec<u16>,
    /// Linear colour before exposure noise and gamma, for photometric checks.
    pub linear: Vec<[f32; 3]>,
    pub lux: f32,
    /// Names of the objects, by mask code - 10.
    pub objects: Vec<String>,
    /// Their material categories, in the same order.
    pub categories: Vec<glint_shared::scene::Category>,
    /// Panel-visibility grid nodes taken from the previous frame of the same arm pose
    /// and panels ([`crate::shade::Carried`]) instead of traced.
    pub carried_nodes: usize,
    /// Pixels that took their first hit's albedos and fixed shadow from the previous
    /// frame ([`Fixed`]).
    pub carried_pixels: usize,
    /// Of those, the pixels that also took their light (ambient and direct, where no
    /// object could shade them: [`crate::shade::Shader::fixed_colour`]).
    pub carried_light: usize,
    /// Of those, the pixels that took their first hit itself: their ray passes no
    /// object's bounding sphere before the hit they kept ([`Fixed::hit`]).
    pub carried_hits: usize,
}

/// What one frame leaves for the next: the grids' nodes ([`crate::shade::Carried`]) and
/// each pixel's last first hit on the cell's fixed parts or the arm ([`Fixed`]; all zero
/// where it has seen none yet), with what they hold for: the arm's parts, the panels'
/// places and the projector (`key`), the table's surface, and for the pixels' light the
/// lights themselves (`shading`).
#[derive(Debug, Default)]
struct Carry {
    key: Vec<u32>,
    /// The camera's rays ([`camera_key`]): the pixels' hits hold for the same rays only.
    camera: Vec<u32>,
    table: Option<crate::table::TableSurface>,
    /// The lights' strengths, colours and places and the ambient light ([`shading`]).
    shading: Vec<u32>,
    grids: crate::shade::Carried,
    pixels: Vec<Fixed>,
}

/// One pixel's linear colour, IR radiance, true depth and mask code, and whether it took
/// its first hit's terms, its light and its first hit itself from the previous frame
/// ([`Fixed`]).
type Pixel = ([f32; 3], f32, f32, u16, [bool; 3]);

/// The bits of everything the pixels' rays depend on ([`CameraModel::ray`]): the
/// camera's pose and its focal lengths and principal point.
fn camera_key(model: &CameraModel) -> Vec<u32> {
    let (t, q, i) = (model.pose.translation.vector, model.pose.rotation, &model.intrinsics);
    [t.x, t.y, t.z, q.i, q.j, q.k, q.w, i.fx, i.fy, i.cx, i.cy]
        .iter()
        .flat_map(|v| {
            let b = v.to_bits();
            [b as u32, (b >> 32) as u32]
        })
        .collect()
}

/// The bits of everything of the lights that the light at a point depends on.
fn shading(lights: &Lights) -> Vec<u32> {
    let mut key = vec![lights.ambient_lux.to_bits()];
    key.extend(lights.ambient_rgb.map(f32::to_bits));
    for l in &lights.points {
        key.extend([l.position.x, l.position.y, l.position.z, l.size, l.intensity].map(f32::to_bits));
        key.extend(l.rgb.map(f32::to_bits));
    }
    key
}

/// The camera core.
#[derive(Debug, Clone)]
pub struct Renderer {
    pub model: CameraModel,
    pub camera: CameraConfig,
    pub lighting: LightingConfig,
    pub sensor: Sensor,
    /// A table surface for the colour image in place of the scenario's (calibration).
    pub table: Option<crate::table::TableSurface>,
    pub robot: Sawyer,
    cell: CellGeometry,
    /// What the last colour frame carried (shared by clones; a render takes it out while
    /// it runs, so renders on other threads meanwhile start from nothing).
    carry: std::sync::Arc<std::sync::Mutex<Carry>>,
}

pub use crate::rgb::linear_of;

impl Renderer {
    pub fn new(cfg: &CellConfig) -> Result<Self, CameraError> {
        let model = CameraModel::from_config(&cfg.camera)?;
        let sensor = Sensor::new(&model, StructuredLight::default());
        let robot = Sawyer::load().map_err(|e| CameraError::Robot(e.to_string()))?;
        Ok(Self {
            model,
            camera: cfg.camera.clone(),
            lighting: cfg.lighting.clone(),
            sensor,
            table: None,
            robot,
            cell: CellGeometry::new(cfg),
            carry: Default::default(),
        })
    }

    /// Drops what the last frame carried: the next frame computes everything afresh (the
    /// same bits, more work; for measuring a first frame).
    pub fn forget_carried(&self) {
        *self.carry.lock().unwrap_or_else(std::sync::PoisonError::into_inner) = Carry::default();
    }

    /// Renders `state` under lighting `scenario` with noise seed `seed`; `skip` leaves
    /// out one object (by instance id).
    pub fn render(
        &self,
        state: &SceneState,
        scenario: &str,
        seed: u64,
        skip: Option<u32>,
    ) -> Result<Render, CameraError> {
        self.render_with(state, scenario, seed, skip, true)
    }

    /// The depth side only (colour left black): the same depth, IR, truth and mask as
    /// [`Self::render`] gives for the same scene and seed, at about half the cost.
    pub fn render_depth(&self, state: &SceneState, seed: u64) -> Result<Render, CameraError> {
        self.render_with(state, "standard", seed, None, false)
    }

    fn render_with(
        &self,
        state: &SceneState,
        scenario: &str,
        seed: u64,
        skip: Option<u32>,
        colour: bool,
    ) -> Result<Render, CameraError> {
        let sc = self.lighting.scenario(scenario).map_err(|e| CameraError::Scenario(e.to_string()))?;
        let mut lights = Lights::new(&self.lighting, sc, seed);
        if let Some(t) = self.table {
            lights.table = t;
        }
        let scene = RenderScene::new(state, &self.cell, &self.robot, skip)?;
        let t0 = std::time::Instant::now();
        let ir_scene = IrScene::new(&scene, &self.model, &self.sensor.pattern, self.sensor.params.optics, seed);
        let tc = std::time::Instant::now();
        let cam = self.model.pose.translation.vector;
        // What the last frame carried holds for this one if the arm, the panels and the
        // projector are where they were (the cell's walls and table are the renderer's
        // own; the pixels' rays are checked hit by hit).
        let key = colour.then(|| {
            let mut key = scene.arm_key();
            key.extend(
                [ir_scene.projector.pos.x, ir_scene.projector.pos.y, ir_scene.projector.pos.z].map(f32::to_bits),
            );
            // The panels by their places in the list (a lamp, of no size, has no grid).
            for (k, l) in lights.points.iter().enumerate().filter(|(_, l)| l.size > 0.0) {
                key.push(k as u32);
                key.extend([l.position.x, l.position.y, l.position.z, l.size].map(f32::to_bits));
            }
            key
        });
        let (w, h) = (self.model.intrinsics.width as usize, self.model.intrinsics.height as usize);
        let camera = camera_key(&self.model);
        let (carried, mut pixels) = match &key {
            Some(key) => {
                let mut c = self.carry.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
                let same = c.key == *key;
                let pixels = std::mem::take(&mut c.pixels);
                let rays = c.camera == camera;
                let mut pixels = if same && rays && c.table == Some(lights.table) && pixels.len() == w * h {
                    pixels
                } else {
                    vec![Fixed::default(); w * h]
                };
                // The pixels' light holds for the same lights only (their strengths and
                // colours too, not just the panels' places).
                if c.shading != shading(&lights) {
                    pixels.iter_mut().for_each(|p| p.light = None);
                }
                (same.then(|| std::mem::take(&mut c.grids)), pixels)
            }
            None => (None, Vec::new()),
        };
        let shader = colour.then(|| {
            let camera = Vector::new(cam.x as f32, cam.y as f32, cam.z as f32);
            Shader::new(&scene, &lights, self.lighting.ceiling_height_m as f32, camera, carried)
        });
        let t1 = std::time::Instant::now();
        // The optical frame from the world (for the true depths), once a frame.
        let optical = self.model.pose.inverse();
        let n = w * h;
        let (mut linear, mut radiance) = (vec![[0.0f32; 3]; n], vec![0.0f32; n]);
        let (mut truth, mut mask) = (vec![0.0f32; n], vec![0u16; n]);
        // Each row writes its pixels in place and counts what they took from the last
        // frame (its first hit's terms, its light, its hit itself).
        type Out<'a> = (((&'a mut [[f32; 3]], &'a mut [f32]), &'a mut [f32]), &'a mut [u16]);
        let row = |y: usize, mut slots: Option<&mut [Fixed]>, (((lin, rad), tru), msk): Out| -> [usize; 3] {
            let mut taken = [0; 3];
            for x in 0..w {
                let slot = slots.as_deref_mut().map(|s| &mut s[x]);
                let at = (x as f64, y as f64, &optical);
                let (c, e, t, m, kept) = self.pixel(&scene, &ir_scene, shader.as_ref(), at, slot, (seed, y * w + x));
                (lin[x], rad[x], tru[x], msk[x]) = (c, e, t, m);
                for (n, k) in taken.iter_mut().zip(kept) {
                    *n += usize::from(k);
                }
            }
            taken
        };
        let outs = linear
            .par_chunks_mut(w)
            .zip(radiance.par_chunks_mut(w))
            .zip(truth.par_chunks_mut(w))
            .zip(mask.par_chunks_mut(w));
        let taken: Vec<[usize; 3]> = if colour {
            outs.zip(pixels.par_chunks_mut(w)).enumerate().map(|(y, (out, slots))| row(y, Some(slots), out)).collect()
        } else {
            outs.enumerate().map(|(y, out)| row(y, None, out)).collect()
        };
        let [carried_pixels, carried_light, carried_hits] =
            taken.iter().fold([0; 3], |a, t| [a[0] + t[0], a[1] + t[1], a[2] + t[2]]);
        let te = std::time::Instant::now();
        let carried_nodes = shader.as_ref().map_or(0, Shader::reused);
        if let (Some(s), Some(key)) = (&shader, key) {
            let grids = s.carry();
            *self.carry.lock().unwrap_or_else(std::sync::PoisonError::into_inner) =
                Carry { key, camera, table: Some(lights.table), shading: shading(&lights), grids, pixels };
        }
        let tp = std::time::Instant::now();
        // The colour camera's exposure beside the IR side's noise and matching (each
        // parallel within; the matcher's serial steps then leave no core idle).
        let since = |t: std::time::Instant| t.elapsed().as_secs_f64();
        let ((rgb, expose_s), (ir, matched, depth, ir_s)) = rayon::join(
            || {
                let t = std::time::Instant::now();
                let rgb = if colour {
                    crate::rgb::expose(&self.camera, &linear, w, h, lights.white_balance, seed)
                } else {
                    vec![0; 3 * n]
                };
                (rgb, since(t))
            },
            || {
                let t = std::time::Instant::now();
                let ir = self.ir_noise(&radiance, seed);
                let irf: Vec<f32> = ir.par_iter().map(|v| *v as f32).collect();
                let matched = match_ir(&irf, w, h, &self.sensor.reference, &self.sensor.match_params());
                let depth: Vec<f32> =
                    matched.disparity.par_iter().map(|d| self.sensor.depth(&self.model, *d)).collect();
                (ir, matched, depth, since(t))
            },
        );
        let colour_s = (t1 - tc).as_secs_f64() + (tp - te).as_secs_f64() + expose_s;
        let timings = [(tc - t0).as_secs_f64(), (tp - t1).as_secs_f64(), ir_s, colour_s];
        Ok(Render {
            width: w as u32,
            height: h as u32,
            rgb,
            depth,
            ir,
            verdict: matched.verdict,
            photons: ir_scene.photons.len(),
            timings,
            truth_depth: truth,
            mask,
            linear,
            lux: lights.centre_lux,
            objects: scene.objects.iter().map(|o| o.1.clone()).collect(),
            categories: scene.objects.iter().map(|o| o.2).collect(),
            carried_nodes,
            carried_pixels,
            carried_light,
            carried_hits,
        })
    }

    fn pixel(
        &self,
        scene: &RenderScene,
        ir: &IrScene,
        shader: Option<&Shader>,
        (u, v, optical): (f64, f64, &nalgebra::Isometry3<f64>),
        slot: Option<&mut Fixed>,
        (seed, index): (u64, usize),
    ) -> Pixel {
        let (o, d) = self.model.ray(u, v);
        let o = Vector::new(o.x as f32, o.y as f32, o.z as f32);
        let d = Vector::new(d.x as f32, d.y as f32, d.z as f32);
        // The hit this pixel's ray last met on the cell's fixed parts or the arm (the same
        // ray, the same arm) is its first hit again where no object may stand before it.
        let mut kept = [false; 3];
        let hit = match slot.as_deref().and_then(|f| f.hit(scene)) {
            Some(h) if !scene.objects_on_ray(o, d, h.t) => {
                kept[2] = true;
                Some(h)
            }
            _ => scene.cast(o, d, 10.0, None),
        };
        // A first hit on the cell's fixed parts or the arm: what the last frame kept for
        // the same hit, or kept now for the next.
        let (colour, radiance) = match (slot, shader, &hit) {
            (Some(slot), Some(s), Some(h)) if h.item.is_none_or(|i| scene.is_fixed(i)) => {
                let at = Fixed::key(scene, h);
                kept[0] = slot.at == at;
                if !kept[0] {
                    *slot = ir.fixed(scene, h, at, s.albedo(h));
                }
                let colour;
                (colour, kept[1]) = s.fixed_colour(h, slot.albedo, &mut slot.light);
                // A first hit on the fixed parts draws no random number: the pixel's
                // stream is forked only where the IR path may follow rough metal.
                (colour, ir.fixed_radiance(scene, hit.as_ref(), slot))
            }
            _ => {
                let mut ir_rng = Rng::fork(seed ^ 0x1B_0B5E, index as u64);
                (
                    shader.map_or([0.0; 3], |s| s.along(o, d, hit.as_ref())),
                    ir.radiance(scene, d, hit.as_ref(), &mut ir_rng),
                )
            }
        };
        let (truth, code) = match &hit {
            Some(h) => {
                let p = nalgebra::Point3::new(h.point.x as f64, h.point.y as f64, h.point.z as f64);
                // The depth along the optical axis.
                ((optical * p).z as f32, h.surface.code())
            }
            None => (0.0, 0),
        };
        // Colour in linear units: lux-albedo over the reference illuminance.
        let k = 1.0 / self.camera.reference_lux as f32;
        ([colour[0] * k, colour[1] * k, colour[2] * k], radiance, truth, code, kept)
    }

    /// IR sensor noise on every pixel, each from its own stream of the frame seed.
    fn ir_noise(&self, radiance: &[f32], seed: u64) -> Vec<u16> {
        let p = &self.sensor.params;
        let speckle = Gamma::new(p.speckle_shape);
        radiance
            .par_iter()
            .enumerate()
            .map(|(i, e)| {
                let mut rng = Rng::fork(seed ^ 0x1B5E_450B, i as u64);
                noisy(*e, &speckle, p.speckle_scale, p.read_mean, p.read_sigma, &mut rng)
            })
            .collect()
    }

    /// Packs a render as a wire frame.
    pub fn frame(&self, r: &Render, scenario: &str, seed: u64, scene_seed: u64, seq: u64) -> RgbdFrame {
        RgbdFrame {
            schema: SCHEMA_VERSION,
            header: Header::new(seq, "camera_optical"),
            intrinsics: self.model.intrinsics,
            camera_pose: Pose::from_isometry(&self.model.pose),
            rgb: r.rgb.clone(),
            depth_m: r.depth.iter().flat_map(|v| v.to_le_bytes()).collect(),
            scenario: scenario.to_string(),
            seed,
            scene_seed,
            lux: r.lux as f64,
        }
    }
}
