//! Colour: diffuse surfaces lit by every light with soft, noise-free shadows and the
//! light that glass and metal bend onto them ([`crate::caustics`]); glass as a smooth
//! dielectric (the reflected and the refracted ray at every interface, Fresnel-weighted,
//! total internal reflection, Beer-Lambert tint), metal as a mirror widened by its
//! roughness (fixed lobe directions, no random numbers anywhere in the colour path);
//! rays that leave the cell see the room ([`crate::room`]) with its lights, so
//! the lights' highlights on glass and metal are their mirrored images. A path ends when
//! its weight falls below [`MIN_WEIGHT`]. Values are linear, in lux-albedo units.
//!
//! Shadows of the overhead panels: a conservative cone test tells whether anything can
//! stand between a point and a panel; where it can, the panel's visibility is measured
//! on a fixed [`crate::caustics::PANEL_GRID`]-square grid of its area (the same grid for every
//! pixel, so penumbrae are smooth steps, not sampling noise). Glass blocks the straight
//! line: the light it lets through arrives bent, as caustic photons.

use std::sync::OnceLock;

use parry3d::math::Vector;

use crate::caustics::{Caustics, PANEL_GRID, beer, panel_points};
use crate::light::Lights;
use crate::optics::{NUDGE, dielectric_f0, reflect, schlick, through_glass};
use crate::room::Room;
use crate::scene::{Blockers, Hit, Optics, RenderScene, Surface};

/// A path whose weight (the product of its Fresnel and transmission factors) falls below
/// this ends: a panel seen at this weight adds at most a few 8-bit steps.
pub const MIN_WEIGHT: f32 = 0.003;
/// A guard against pathological loops only; the weight ends paths long before.
const MAX_DEPTH: u32 = 32;
const FAR: f32 = 10.0;
/// Above this roughness metal seen directly is blurred by four fixed lobe directions.
const POLISHED: f32 = 0.03;

/// Spacing of the table's panel-visibility grid, m: the table top is by far the most
/// shaded surface, and a panel's visibility there varies over centimetres (an object's
/// penumbra under a 0.6 m panel 2.3 m up is about 0.26 of its height wide), so it is
/// measured on this grid and read bilinearly.
pub const TABLE_SHADOW_M: f32 = 0.004;

/// The visibility of each panel from the table top, on a grid whose nodes are traced
/// when a shading point first needs them (of the 1.2 m square, the camera sees about a
/// third directly; a node's value depends on nothing but the scene, so the image is the
/// same whichever thread traces it first).
#[derive(Debug, Default)]
struct TableShadow {
    x0: f32,
    y0: f32,
    cols: usize,
    rows: usize,
    /// Per panel (index into the lights), row-major visibility in [0, 1].
    vis: Vec<Option<Vec<OnceLock<f32>>>>,
}

/// The colour side of one render.
#[derive(Debug)]
pub struct Shader<'a> {
    pub scene: &'a RenderScene,
    pub lights: &'a Lights,
    pub room: Room,
    pub caustics: Caustics,
    shadow: TableShadow,
}

fn add(a: [f32; 3], b: [f32; 3], s: f32) -> [f32; 3] {
    [a[0] + b[0] * s, a[1] + b[1] * s, a[2] + b[2] * s]
}

fn mul(a: [f32; 3], b: [f32; 3]) -> [f32; 3] {
    [a[0] * b[0], a[1] * b[1], a[2] * b[2]]
}

impl<'a> Shader<'a> {
    /// Traces the lights through the scene's glass and metal and builds the room.
    pub fn new(scene: &'a RenderScene, lights: &'a Lights, ceiling_m: f32, camera: Vector) -> Self {
        let mut me = Self {
            scene,
            lights,
            room: Room::new(lights, ceiling_m, camera),
            caustics: Caustics::new(scene, lights),
            shadow: TableShadow::default(),
        };
        me.shadow = me.table_shadow();
        me
    }

    /// The grid of each panel's visibility over the table top (the part the camera can
    /// see through the workspace and its surroundings: 1.2 x 1.2 m around the centre),
    /// nothing traced yet.
    fn table_shadow(&self) -> TableShadow {
        let half = 0.6f32;
        let n = (2.0 * half / TABLE_SHADOW_M).ceil() as usize + 1;
        let vis = self
            .lights
            .points
            .iter()
            .map(|l| (l.size > 0.0).then(|| (0..n * n).map(|_| OnceLock::new()).collect()))
            .collect();
        TableShadow { x0: -half, y0: -half, cols: n, rows: n, vis }
    }

    /// Panel `k`'s visibility from the table grid's node (r, c).
    fn table_node(&self, k: usize, r: usize, c: usize) -> f32 {
        let (t, l) = (&self.shadow, &self.lights.points[k]);
        let p = Vector::new(t.x0 + c as f32 * TABLE_SHADOW_M, t.y0 + r as f32 * TABLE_SHADOW_M, 0.0);
        let origin = p + Vector::Z * NUDGE;
        match self.scene.area_blockers(origin, l.position, l.size / 2.0, None) {
            Some(b) => self.panel_visibility(&b, origin, Vector::Z, l.position, l.size, PANEL_GRID),
            None => 1.0,
        }
    }

    /// Panel `k`'s visibility from table point (x, y), when the grid covers it.
    fn table_visibility(&self, k: usize, x: f32, y: f32) -> Option<f32> {
        let t = &self.shadow;
        let v = t.vis.get(k)?.as_ref()?;
        let (gx, gy) = ((x - t.x0) / TABLE_SHADOW_M, (y - t.y0) / TABLE_SHADOW_M);
        if gx < 0.0 || gy < 0.0 || gx >= (t.cols - 1) as f32 || gy >= (t.rows - 1) as f32 {
            return None;
        }
        let (c, r) = (gx as usize, gy as usize);
        let (fx, fy) = (gx - c as f32, gy - r as f32);
        let at = |r: usize, c: usize| *v[r * t.cols + c].get_or_init(|| self.table_node(k, r, c));
        Some(
            (at(r, c) * (1.0 - fx) + at(r, c + 1) * fx) * (1.0 - fy)
                + (at(r + 1, c) * (1.0 - fx) + at(r + 1, c + 1) * fx) * fy,
        )
    }

    /// Colour seen along o + t d whose first hit is `hit`.
    pub fn along(&self, o: Vector, d: Vector, hit: Option<&Hit>) -> [f32; 3] {
        match hit {
            Some(h) => self.shade(h, d, 1.0, 0),
            None => self.room.radiance(o, d),
        }
    }

    fn trace(&self, o: Vector, d: Vector, w: f32, depth: u32) -> [f32; 3] {
        if depth > MAX_DEPTH {
            return [0.0; 3];
        }
        match self.scene.cast(o, d, FAR, None) {
            Some(h) => self.shade(&h, d, w, depth),
            None => self.room.radiance(o, d),
        }
    }

    fn shade(&self, h: &Hit, d: Vector, w: f32, depth: u32) -> [f32; 3] {
        match h.item.map(|i| &self.scene.items[i].optics) {
            Some(Optics::Glass { ior, tint }) => self.glass(h, d, *ior, *tint, w, depth),
            Some(Optics::Metal { f0, roughness }) => self.metal(h, d, *f0, *roughness, w, depth),
            _ => mul(self.albedo(h), self.irradiance_at(h.point, h.normal, depth, h.item)),
        }
    }

    /// Albedo of a diffuse hit: the capture's table surface, or the scene's own.
    pub fn albedo(&self, h: &Hit) -> [f32; 3] {
        match h.surface {
            Surface::Table => self.lights.table.albedo(h.point.x, h.point.y),
            _ => self.scene.albedo(h),
        }
    }

    /// Illuminance at p (normal n), per channel: ambient, every light with its shadow,
    /// and the light glass and metal bend there.
    pub fn irradiance(&self, p: Vector, n: Vector) -> [f32; 3] {
        self.irradiance_at(p, n, 0, None)
    }

    /// As [`Self::irradiance`] for a point seen after `depth` interactions: points seen
    /// through glass or in a mirror measure the panels on a 2 x 2 grid instead of the full
    /// one (their image is bent and blurred anyway; a glass pixel reaches ten or more).
    /// `own`: the item p lies on (None: the table or a wall).
    fn irradiance_at(&self, p: Vector, n: Vector, depth: u32, own: Option<usize>) -> [f32; 3] {
        let amb = self.lights.ambient_lux * (0.75 + 0.25 * n.z.max(-1.0));
        let mut e = self.lights.ambient_rgb.map(|c| c * amb);
        let origin = p + n * NUDGE;
        let on_table = p.z.abs() < 1e-4 && n.z > 0.999;
        for (k, l) in self.lights.points.iter().enumerate() {
            let to = l.position - p;
            let d2 = to.length_squared();
            let cos = n.dot(to) / d2.sqrt();
            if cos <= 0.0 {
                continue;
            }
            let direct = l.intensity * cos / d2;
            let seen = if l.size == 0.0 {
                if self.scene.blocked(origin, l.position) { 0.0 } else { 1.0 }
            } else if let Some(v) = on_table.then(|| self.table_visibility(k, p.x, p.y)).flatten() {
                v
            } else if let Some(b) = self.scene.area_blockers(origin, l.position, l.size / 2.0, own) {
                let grid = if depth == 0 { PANEL_GRID } else { 2 };
                self.panel_visibility(&b, origin, n, l.position, l.size, grid)
            } else {
                1.0
            };
            e = add(e, l.rgb, direct * seen);
        }
        let c = self.caustics.irradiance(p, n);
        add(e, c, 1.0)
    }

    /// The share of a panel's light that reaches `origin`, each grid point weighted by
    /// its own cos / r^2; `b`: what may block it ([`RenderScene::area_blockers`]).
    fn panel_visibility(&self, b: &Blockers, origin: Vector, n: Vector, centre: Vector, size: f32, grid: usize) -> f32 {
        let (mut seen, mut all) = (0.0f32, 0.0f32);
        for q in panel_points(centre, size, grid) {
            let to = q - origin;
            let d2 = to.length_squared();
            let w = (n.dot(to) / d2.sqrt()).max(0.0) / d2;
            all += w;
            if w > 0.0 && !self.scene.blocked_among(b, origin, q) {
                seen += w;
            }
        }
        if all > 0.0 { seen / all } else { 0.0 }
    }

    fn glass(&self, h: &Hit, d: Vector, ior: f32, tint: [f32; 3], w: f32, depth: u32) -> [f32; 3] {
        let n = h.normal;
        let f = schlick(-d.dot(n), dielectric_f0(ior));
        let mut c = [0.0f32; 3];
        if w * f > MIN_WEIGHT {
            c = add(c, self.trace(h.point + n * NUDGE, reflect(d, n), w * f, depth + 1), f);
        }
        let Some(i) = h.item else { return c };
        for x in through_glass(self.scene, i, h.point, d, n, ior) {
            let s = (1.0 - f) * x.share;
            if w * s <= MIN_WEIGHT {
                continue;
            }
            let seen = self.trace(x.point, x.dir, w * s, depth + 1);
            c = add(c, [0, 1, 2].map(|k| seen[k] * beer(tint[k], x.path_m)), s);
        }
        c
    }

    fn metal(&self, h: &Hit, d: Vector, f0: [f32; 3], rough: f32, w: f32, depth: u32) -> [f32; 3] {
        let n = h.normal;
        let cos = -d.dot(n);
        let f = [0, 1, 2].map(|k| schlick(cos, f0[k]));
        let fw = f[0].max(f[1]).max(f[2]);
        if w * fw <= MIN_WEIGHT {
            return [0.0; 3];
        }
        let mirror = reflect(d, n);
        // Brushed metal seen directly: the lobe by four fixed microfacet normals at
        // (+-1, +-1) roughness (the 4-point rule of a 2-D Gaussian), the same for every
        // pixel, so the metal carries no sampling noise; deeper bounces take the mirror
        // (several rays there would multiply: a polished bowl reflects itself with
        // weight 0.9 per bounce).
        let dirs: Vec<Vector> = if rough > POLISHED && depth == 0 {
            let a = if n.x.abs() < 0.9 { Vector::X } else { Vector::Y };
            let t1 = n.cross(a).normalize();
            let t2 = n.cross(t1);
            [(1.0, 1.0), (1.0, -1.0), (-1.0, 1.0), (-1.0, -1.0)]
                .iter()
                .map(|(a, b)| {
                    let m = (n + t1 * (rough * a) + t2 * (rough * b)).normalize();
                    let r = reflect(d, m);
                    if r.dot(n) > 0.0 { r } else { mirror }
                })
                .collect()
        } else {
            vec![mirror]
        };
        let k = dirs.len() as f32;
        let mut acc = [0.0f32; 3];
        for r in dirs {
            acc = add(acc, self.trace(h.point + n * NUDGE, r, w * fw, depth + 1), 1.0 / k);
        }
        mul(acc, f)
    }
}
