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

mod carry;

use carry::TILE;
pub use carry::{Carried, Lit};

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

/// Spacing of the same grid on the walls' inner and top faces, m. A fifth of the image
/// is wall (the bin's walls and their tops around the workspace), and each wall point
/// measured the panels on the full 4 x 4 grid, since the robot's links stand in their
/// cones: 1.5 us a pixel, more than twice a table pixel. The walls stand 0.8 m or more
/// beyond the objects toward the lights' side, so their penumbrae are broad and this
/// spacing (about three of the camera's pixels there) loses nothing a pixel shows.
pub const WALL_SHADOW_M: f32 = 0.005;

/// A grid node, traced when first read: a panel's visibility and whether nothing but the
/// cell's fixed parts and the arm could shade it.
type Node = OnceLock<(f32, bool)>;

/// The visibility of each panel from one axis-aligned plane rectangle (the table top, a
/// wall's inner or top face), on a grid whose nodes are traced when a shading point
/// first needs them (of the table's 1.2 m square the camera sees about a third
/// directly; a node's value depends on nothing but the scene, so the image is the same
/// whichever thread traces it first).
#[derive(Debug)]
struct PlaneShadow {
    /// The axis the plane is normal to, its coordinate on it and the outward normal's
    /// sign there.
    axis: usize,
    at: f32,
    sign: f32,
    /// The in-plane axes, the grid's first node on them, its spacing on each and size:
    /// the nodes span the rectangle exactly, so none lies off it (beyond a wall's top or
    /// inside the next wall at a corner, where the light differs from the face's).
    u: usize,
    v: usize,
    u0: f32,
    v0: f32,
    step_u: f32,
    step_v: f32,
    cols: usize,
    rows: usize,
    /// Per panel (index into the lights), row-major visibility in [0, 1], and whether
    /// only the cell's fixed parts and the arm could shade the node ([`Carried`]).
    vis: Vec<Option<Vec<Node>>>,
    /// Per panel, the nodes' values a previous frame of the same fixed parts left
    /// (NaN: none), if any.
    prior: Vec<Option<Vec<f32>>>,
    /// Per panel, per tile of [`TILE`] x [`TILE`] cells (row-major, `tile_cols` a row):
    /// whether no object stands in the cone of any of the tile's nodes this frame
    /// ([`Shader::tile_clear`]).
    clear: Vec<Option<Vec<OnceLock<bool>>>>,
    tile_cols: usize,
    /// Its place in [`Shader`]'s list of grids.
    id: u16,
}

impl PlaneShadow {
    /// A grid over [lo, hi] on the in-plane axes (u, v) of the plane `axis` = `at`.
    #[allow(clippy::too_many_arguments)]
    fn new(lights: &Lights, axis: usize, at: f32, sign: f32, lo: [f32; 2], hi: [f32; 2], step: f32) -> Self {
        let (u, v) = match axis {
            0 => (1, 2),
            1 => (0, 2),
            _ => (0, 1),
        };
        let count = |a: f32, b: f32| ((b - a) / step).ceil().max(1.0) as usize + 1;
        let (cols, rows) = (count(lo[0], hi[0]), count(lo[1], hi[1]));
        let (step_u, step_v) = ((hi[0] - lo[0]) / (cols - 1) as f32, (hi[1] - lo[1]) / (rows - 1) as f32);
        fn lazy<T>(lights: &Lights, n: usize) -> Vec<Option<Vec<OnceLock<T>>>> {
            lights.points.iter().map(|l| (l.size > 0.0).then(|| (0..n).map(|_| OnceLock::new()).collect())).collect()
        }
        let (tile_cols, tile_rows) = ((cols - 1).div_ceil(TILE), (rows - 1).div_ceil(TILE));
        let (vis, clear) = (lazy(lights, cols * rows), lazy(lights, tile_cols * tile_rows));
        Self {
            axis,
            at,
            sign,
            u,
            v,
            u0: lo[0],
            v0: lo[1],
            step_u,
            step_v,
            cols,
            rows,
            vis,
            prior: Vec::new(),
            clear,
            tile_cols,
            id: 0,
        }
    }

    /// The cell (row, column) holding point p, and p's place in it along each (row and
    /// column fractions), as its visibility is read.
    fn cell(&self, p: Vector) -> ((usize, usize), (f32, f32)) {
        let (gx, gy) = ((p[self.u] - self.u0) / self.step_u, (p[self.v] - self.v0) / self.step_v);
        let (c, r) = ((gx as usize).min(self.cols - 2), (gy as usize).min(self.rows - 2));
        ((r, c), (gy - r as f32, gx - c as f32))
    }

    /// The outward normal.
    fn normal(&self) -> Vector {
        let mut n = Vector::ZERO;
        n[self.axis] = self.sign;
        n
    }

    /// Whether the shading point p (normal n) lies on this rectangle.
    fn holds(&self, p: Vector, n: Vector) -> bool {
        (p[self.axis] - self.at).abs() < 1e-4
            && n[self.axis] * self.sign > 0.999
            && p[self.u] >= self.u0
            && p[self.v] >= self.v0
            && p[self.u] <= self.u0 + (self.cols - 1) as f32 * self.step_u
            && p[self.v] <= self.v0 + (self.rows - 1) as f32 * self.step_v
    }

    /// The world point of node (r, c).
    fn node(&self, r: usize, c: usize) -> Vector {
        let mut p = Vector::ZERO;
        p[self.axis] = self.at;
        p[self.u] = self.u0 + c as f32 * self.step_u;
        p[self.v] = self.v0 + r as f32 * self.step_v;
        p
    }
}

/// The light at a point ([`Shader::lit`]): ambient and every light with its shadow (no
/// caustics), whether no object stood among any light's blockers (then the same light falls
/// there in any frame of the same lights and arm pose where that holds), the plane grid its
/// panels' visibility was read from, and the lights it faces (bit k: light k, for the
/// first 32).
struct Light<'a> {
    e: [f32; 3],
    fixed: bool,
    plane: Option<&'a PlaneShadow>,
    facing: u32,
}

/// The colour side of one render.
#[derive(Debug)]
pub struct Shader<'a> {
    pub scene: &'a RenderScene,
    pub lights: &'a Lights,
    pub room: Room,
    pub caustics: Caustics,
    /// The table top first, then the walls' inner and top faces.
    shadows: Vec<PlaneShadow>,
    /// The table surface's grain direction ([`crate::table::TableSurface::turn`]).
    table_turn: (f32, f32),
    /// Grid nodes whose value came from the previous frame.
    reused: std::sync::atomic::AtomicUsize,
}

fn add(a: [f32; 3], b: [f32; 3], s: f32) -> [f32; 3] {
    [a[0] + b[0] * s, a[1] + b[1] * s, a[2] + b[2] * s]
}

fn mul(a: [f32; 3], b: [f32; 3]) -> [f32; 3] {
    [a[0] * b[0], a[1] * b[1], a[2] * b[2]]
}

impl<'a> Shader<'a> {
    /// Traces the lights through the scene's glass and metal and builds the room.
    /// `carried`: what a previous frame of the same fixed parts, arm pose and panels left
    /// ([`Self::carry`]), if any.
    pub fn new(
        scene: &'a RenderScene,
        lights: &'a Lights,
        ceiling_m: f32,
        camera: Vector,
        carried: Option<Carried>,
    ) -> Self {
        let mut me = Self {
            scene,
            lights,
            room: Room::new(lights, ceiling_m, camera),
            caustics: Caustics::new(scene, lights),
            shadows: Vec::new(),
            table_turn: lights.table.turn(),
            reused: Default::default(),
        };
        me.shadows = me.plane_shadows();
        for (i, g) in me.shadows.iter_mut().enumerate() {
            g.id = i as u16;
        }
        if let Some(c) = carried.filter(|c| c.len() == me.shadows.len()) {
            for (g, mut prior) in me.shadows.iter_mut().zip(c) {
                // A panel's nodes are taken where the grid is the same (a light of no
                // size, the lamp, has none).
                prior.resize(g.vis.len(), None);
                for (v, p) in g.vis.iter().zip(prior.iter_mut()) {
                    if v.as_ref().map(Vec::len) != p.as_ref().map(Vec::len) {
                        *p = None;
                    }
                }
                g.prior = prior;
            }
        }
        me
    }

    /// The grids of each panel's visibility, nothing traced yet: over the table top
    /// (the part the camera can see through the workspace and its surroundings: 1.2 x
    /// 1.2 m around the centre) and over each wall's inner face (the one toward the
    /// workspace centre) and its top.
    fn plane_shadows(&self) -> Vec<PlaneShadow> {
        let l = self.lights;
        let mut v = vec![PlaneShadow::new(l, 2, 0.0, 1.0, [-0.6, -0.6], [0.6, 0.6], TABLE_SHADOW_M)];
        let walls: Vec<(Vector, Vector)> = self.scene.wall_boxes().collect();
        for (i, &(lo, hi)) in walls.iter().enumerate() {
            // The long horizontal axis is the wall's length; the other is its thickness.
            let (k, along) = if hi.x - lo.x < hi.y - lo.y { (0, 1) } else { (1, 0) };
            let (at, sign) = if hi[k] <= 0.0 { (hi[k], 1.0) } else { (lo[k], -1.0) };
            // The inner face stops where another wall stands on it (the corners): a grid
            // node inside that wall would see no panel and darken its neighbours.
            let (mut a, mut b) = (lo[along], hi[along]);
            for (j, &(olo, ohi)) in walls.iter().enumerate() {
                if j != i && olo[k] <= at && ohi[k] >= at {
                    if olo[along] <= a && ohi[along] > a {
                        a = ohi[along];
                    }
                    if ohi[along] >= b && olo[along] < b {
                        b = olo[along];
                    }
                }
            }
            v.push(PlaneShadow::new(l, k, at, sign, [a, lo.z], [b, hi.z], WALL_SHADOW_M));
            v.push(PlaneShadow::new(l, 2, hi.z, 1.0, [lo.x, lo.y], [hi.x, hi.y], WALL_SHADOW_M));
        }
        v
    }

    /// Panel `k`'s visibility from node (r, c) of plane grid `g`, and whether only the
    /// cell's fixed parts and the arm could shade it (then a previous frame's value for
    /// the node, where there is one, is taken: the same blockers, the same answer).
    fn plane_node(&self, g: &PlaneShadow, k: usize, r: usize, c: usize) -> (f32, bool) {
        let l = &self.lights.points[k];
        let n = g.normal();
        let origin = g.node(r, c) + n * NUDGE;
        let half = l.size / 2.0;
        // A node the last frame found shaded by nothing but fixed parts, with no object in
        // its cone now, has those same blockers again.
        let prior = g.prior.get(k).and_then(Option::as_ref).map(|p| p[r * g.cols + c]);
        if let Some(v) = prior.filter(|v| !v.is_nan() && !self.scene.objects_in_cone(origin, l.position, half)) {
            self.reused.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
            return (v, true);
        }
        let Some(b) = self.scene.area_blockers(origin, l.position, half, None) else { return (1.0, true) };
        let fixed = b.items.iter().all(|&i| self.scene.is_fixed(i as usize));
        (self.panel_visibility(&b, origin, n, l.position, l.size, PANEL_GRID), fixed)
    }

    /// The plane grid that holds point p (normal n), if any: `own` is the item p lies
    /// on (the grids are on the table and the walls, which are no item).
    fn plane_of(&self, p: Vector, n: Vector, own: Option<usize>) -> Option<&PlaneShadow> {
        own.is_none().then(|| self.shadows.iter().find(|g| g.holds(p, n))).flatten()
    }

    /// Panel `k`'s visibility from point p of plane grid `g`, and whether no object
    /// stood in the cone of any of the four nodes it is read from.
    fn plane_visibility(&self, g: &PlaneShadow, k: usize, p: Vector) -> Option<(f32, bool)> {
        let v = g.vis.get(k)?.as_ref()?;
        let ((r, c), (fy, fx)) = g.cell(p);
        let at = |r: usize, c: usize| *v[r * g.cols + c].get_or_init(|| self.plane_node(g, k, r, c));
        let [a, b, e, f] = [at(r, c), at(r, c + 1), at(r + 1, c), at(r + 1, c + 1)];
        Some((
            (a.0 * (1.0 - fx) + b.0 * fx) * (1.0 - fy) + (e.0 * (1.0 - fx) + f.0 * fx) * fy,
            a.1 && b.1 && e.1 && f.1,
        ))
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
            Surface::Table => self.lights.table.albedo_turned(self.table_turn, h.point.x, h.point.y),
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
        let c = self.caustics.irradiance(p, n);
        add(self.lit(p, n, depth, own).e, c, 1.0)
    }

    /// [`Self::irradiance_at`] less the caustics ([`Light`]).
    fn lit(&self, p: Vector, n: Vector, depth: u32, own: Option<usize>) -> Light<'_> {
        let (mut fixed, mut facing) = (true, 0u32);
        let amb = self.lights.ambient_lux * (0.75 + 0.25 * n.z.max(-1.0));
        let mut e = self.lights.ambient_rgb.map(|c| c * amb);
        let origin = p + n * NUDGE;
        let plane = self.plane_of(p, n, own);
        for (k, l) in self.lights.points.iter().enumerate() {
            let to = l.position - p;
            let d2 = to.length_squared();
            let cos = n.dot(to) / d2.sqrt();
            if cos <= 0.0 {
                continue;
            }
            if k < 32 {
                facing |= 1 << k;
            }
            let direct = l.intensity * cos / d2;
            let seen = if l.size == 0.0 {
                fixed &= !self.scene.objects_near(origin, l.position);
                if self.scene.blocked(origin, l.position) { 0.0 } else { 1.0 }
            } else if let Some((v, f)) = plane.and_then(|g| self.plane_visibility(g, k, p)) {
                fixed &= f;
                v
            } else if let Some(b) = self.scene.area_blockers(origin, l.position, l.size / 2.0, own) {
                fixed &= b.items.iter().all(|&i| self.scene.is_fixed(i as usize));
                let grid = if depth == 0 { PANEL_GRID } else { 2 };
                self.panel_visibility(&b, origin, n, l.position, l.size, grid)
            } else {
                1.0
            };
            e = add(e, l.rgb, direct * seen);
        }
        Light { e, fixed, plane, facing }
    }

    /// The share of a panel's light that reaches `origin`, each grid point weighted by
    /// its own cos / r^2; `b`: what may block it ([`RenderScene::area_blockers`]).
    fn panel_visibility(&self, b: &Blockers, origin: Vector, n: Vector, centre: Vector, size: f32, grid: usize) -> f32 {
        let (mut seen, mut all) = (0.0f32, 0.0f32);
        for q in panel_points(centre, size, grid) {
            let to = q - origin;
            let d2 = to.length_squared();
            let len = d2.sqrt();
            let w = (n.dot(to) / len).max(0.0) / d2;
            all += w;
            // The segment's direction and length as `blocked_among` would find them.
            if w > 0.0 && !self.scene.blocked_among_along(b, origin, to / len, len) {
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
        let dirs: arrayvec::ArrayVec<Vector, 4> = if rough > POLISHED && depth == 0 {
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
            std::iter::once(mirror).collect()
        };
        let k = dirs.len() as f32;
        let mut acc = [0.0f32; 3];
        for r in dirs {
            acc = add(acc, self.trace(h.point + n * NUDGE, r, w * fw, depth + 1), 1.0 / k);
        }
        mul(acc, f)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glint_shared::cell::CellGeometry;
    use glint_shared::config::CellConfig;
    use glint_shared::robot::Sawyer;

    /// The walls' visibility grids read what the exact measurement gives, on the bench
    /// scene (the arm's links stand in the walls' cones): at random points of every
    /// wall's inner face and top, the visibility of each panel in front of the face from
    /// the grid within a sixteenth of the exact one at 95% of the points, within 0.1 at
    /// 99%, and more than 0.25 off at no more than 0.5% (measured: 0.020, 0.052, 2 of
    /// 1440); and some points are shadowed, so the comparison means something.
    #[test]
    fn the_walls_grids_read_what_the_exact_measurement_gives() {
        let cfg = CellConfig::default();
        let robot = Sawyer::load().expect("URDF");
        let state = glint_shared::bench::clutter_10(&robot);
        let scene = RenderScene::new(&state, &CellGeometry::new(&cfg), &robot, None).expect("scene");
        let sc = cfg.lighting.scenario("standard").expect("standard");
        let lights = Lights::new(&cfg.lighting, sc, 1);
        let shader =
            Shader::new(&scene, &lights, cfg.lighting.ceiling_height_m as f32, Vector::new(0.0, 0.0, 0.8), None);
        let mut r = glint_shared::rng::Rng::new(4);
        let (mut errs, mut shadowed) = (Vec::new(), 0);
        for g in &shader.shadows[1..] {
            let n = g.normal();
            for _ in 0..60 {
                let mut p = g.node(0, 0);
                p[g.u] = g.u0 + r.uniform(0.0, ((g.cols - 1) as f32 * g.step_u) as f64) as f32;
                p[g.v] = g.v0 + r.uniform(0.0, ((g.rows - 1) as f32 * g.step_v) as f64) as f32;
                // The panels in front of the face (shading skips the others).
                let lit = |l: &&crate::light::PointLight| l.size > 0.0 && n.dot(l.position - p) > 0.0;
                for (k, l) in lights.points.iter().enumerate().filter(|(_, l)| lit(l)) {
                    let holds = shader.plane_of(p, n, None).expect("a grid holds its own points");
                    let (grid, _) = shader.plane_visibility(holds, k, p).expect("the panel has a grid");
                    let origin = p + n * NUDGE;
                    let exact = match scene.area_blockers(origin, l.position, l.size / 2.0, None) {
                        Some(b) => shader.panel_visibility(&b, origin, n, l.position, l.size, PANEL_GRID),
                        None => 1.0,
                    };
                    errs.push((grid - exact).abs());
                    shadowed += usize::from(exact < 0.9);
                }
            }
        }
        errs.sort_by(f32::total_cmp);
        let at = |q: usize| errs[errs.len() * q / 100];
        // The exact measurement itself moves in sixteenths (one of the 16 points of a
        // panel's grid blocked or not), so the grid is held to that; the few points far
        // off lie within millimetres of a corner, where the next wall casts a shadow
        // sharper than the grid's spacing.
        assert!(at(95) <= 1.0 / 16.0, "95th percentile difference {}", at(95));
        assert!(at(99) <= 0.1, "99th percentile difference {}", at(99));
        let far = errs.iter().filter(|e| **e > 0.25).count();
        assert!(far * 200 <= errs.len(), "{far} of {} differ by more than 0.25", errs.len());
        assert!(shadowed >= 10, "only {shadowed} shadowed samples of {}", errs.len());
    }
}
