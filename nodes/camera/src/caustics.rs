//! Light that glass and metal bend onto the table, for the colour image: rays from each
//! light are aimed over a grid across every glass or metal item, followed through the
//! glass (refraction at every wall, Fresnel split, total internal reflection, Beer-Lambert
//! tint) and off the metal, and stored where they land on a diffuse surface. A glass's
//! shadow is then what arrives there, bright where the glass focuses the light, dark
//! where it sends it away, instead of a straight-line filter.
//!
//! Everything is on fixed grids: no random numbers, the same map for a scene whatever
//! the thread count.

use parry3d::math::Vector;
use rayon::prelude::*;

use crate::light::Lights;
use crate::optics::{NUDGE, dielectric_f0, reflect, schlick, through_glass};
use crate::photons::{Photon, PhotonMap};
use crate::scene::{Optics, RenderScene};

/// Grid spacing of the rays across an item (m, at the item) and the gathering kernel
/// (Gaussian sigma, m): the panels' light is spread over many source points and blurred
/// by their size anyway; the lamp is a point and makes sharp caustics.
pub const PANEL_SPACING_M: f32 = 0.0015;
pub const PANEL_SIGMA_M: f32 = 0.004;
pub const LAMP_SPACING_M: f32 = 0.001;
pub const LAMP_SIGMA_M: f32 = 0.0015;
/// Source points across a panel, per side (shared with the shadow rays of
/// [`crate::shade`]).
pub const PANEL_GRID: usize = 4;
/// Paths whose share of the light falls below this are dropped.
const MIN_SHARE: f32 = 0.003;
const MAX_BOUNCES: u32 = 8;

/// A panel's source points: the centres of an `n` x `n` split of its square.
pub fn panel_points(centre: Vector, size: f32, n: usize) -> impl Iterator<Item = Vector> {
    (0..n * n).map(move |k| {
        let (i, j) = ((k % n) as f32, (k / n) as f32);
        let f = |a: f32| ((a + 0.5) / n as f32 - 0.5) * size;
        centre + Vector::new(f(i), f(j), 0.0)
    })
}

/// Photons that landed on the table top, binned on a grid and blurred by the kernel once
/// (a lookup is then one bilinear read instead of a sum over hundreds of photons).
#[derive(Debug, Default)]
struct TableImage {
    x0: f32,
    y0: f32,
    res: f32,
    cols: usize,
    rows: usize,
    /// Irradiance per channel, row-major.
    e: Vec<[f32; 3]>,
}

impl TableImage {
    fn new(photons: &[Photon<[f32; 3]>], sigma: f32) -> Self {
        Self::build(photons, sigma, Blur::Runs)
    }

    /// The image of `photons` blurred by a Gaussian of `sigma`, the way `how` says (the
    /// same image every way).
    fn build(photons: &[Photon<[f32; 3]>], sigma: f32, how: Blur) -> Self {
        if photons.is_empty() {
            return Self::default();
        }
        let res = sigma / 2.0;
        let reach = 3.0 * sigma;
        let (mut lo, mut hi) = ([f32::MAX; 2], [f32::MIN; 2]);
        for ph in photons {
            lo = [lo[0].min(ph.p.x), lo[1].min(ph.p.y)];
            hi = [hi[0].max(ph.p.x), hi[1].max(ph.p.y)];
        }
        let (x0, y0) = (lo[0] - reach, lo[1] - reach);
        let cols = ((hi[0] - lo[0] + 2.0 * reach) / res).ceil() as usize + 2;
        let rows = ((hi[1] - lo[1] + 2.0 * reach) / res).ceil() as usize + 2;
        let mut e = vec![[0.0f32; 3]; cols * rows];
        // Bilinear binning: flux per bin area, in emission order (the same sums on every
        // run).
        let area = res * res;
        for ph in photons {
            let (gx, gy) = ((ph.p.x - x0) / res - 0.5, (ph.p.y - y0) / res - 0.5);
            let (cx, cy) = (gx.floor().max(0.0) as usize, gy.floor().max(0.0) as usize);
            let (fx, fy) = (gx - cx as f32, gy - cy as f32);
            for (dx, dy, wgt) in
                [(0, 0, (1.0 - fx) * (1.0 - fy)), (1, 0, fx * (1.0 - fy)), (0, 1, (1.0 - fx) * fy), (1, 1, fx * fy)]
            {
                let (c, r) = ((cx + dx).min(cols - 1), (cy + dy).min(rows - 1));
                for (v, f) in e[r * cols + c].iter_mut().zip(ph.flux) {
                    *v += f * wgt / area;
                }
            }
        }
        let s = sigma / res;
        let taps = (3.0 * s).ceil() as isize;
        let kernel: Vec<f32> = (-taps..=taps).map(|i| (-(i * i) as f32 / (2.0 * s * s)).exp()).collect();
        let sum: f32 = kernel.iter().sum();
        let kernel: Vec<f32> = kernel.iter().map(|v| v / sum).collect();
        let e = blur(&blur(&e, cols, rows, &kernel, true, how), cols, rows, &kernel, false, how);
        Self { x0, y0, res, cols, rows, e }
    }

    fn at(&self, x: f32, y: f32) -> [f32; 3] {
        if self.e.is_empty() {
            return [0.0; 3];
        }
        let (gx, gy) = ((x - self.x0) / self.res - 0.5, (y - self.y0) / self.res - 0.5);
        if gx < 0.0 || gy < 0.0 || gx >= (self.cols - 1) as f32 || gy >= (self.rows - 1) as f32 {
            return [0.0; 3];
        }
        let (c, r) = (gx as usize, gy as usize);
        let (fx, fy) = (gx - c as f32, gy - r as f32);
        let v = |r: usize, c: usize| self.e[r * self.cols + c];
        let (a, b, cc, d) = (v(r, c), v(r, c + 1), v(r + 1, c), v(r + 1, c + 1));
        [0, 1, 2].map(|k| (a[k] * (1.0 - fx) + b[k] * fx) * (1.0 - fy) + (cc[k] * (1.0 - fx) + d[k] * fx) * fy)
    }
}

/// How a table image is blurred (the same image every way).
#[derive(Debug, Clone, Copy)]
enum Blur {
    /// A tap at a time over each row's runs of cells near light.
    Runs,
    /// Cell by cell, every tap tested against the grid's edges, and with `skip` the cells
    /// far from any light left zero: the definitions the runs are held to.
    #[cfg(test)]
    Cells { skip: bool },
}

/// One pass of the separable blur of a `cols` x `rows` image, along x or along y.
fn blur(src: &[[f32; 3]], cols: usize, rows: usize, kernel: &[f32], along_x: bool, how: Blur) -> Vec<[f32; 3]> {
    let taps = (kernel.len() / 2) as isize;
    // Photons cover a small part of the grid (a lamp's reflections spread over the
    // table; the grid spans them all): a tile whose neighbourhood holds no light is
    // left zero, what summing its zeros would give.
    let reach_tiles = (taps as usize).div_ceil(TILE);
    let (tile_rows, tile_cols) = (rows.div_ceil(TILE), cols.div_ceil(TILE));
    let lit: Vec<bool> = (0..tile_rows * tile_cols)
        .into_par_iter()
        .map(|t| {
            let (tr, tc) = (t / tile_cols, t % tile_cols);
            (tr * TILE..((tr + 1) * TILE).min(rows)).any(|r| {
                src[r * cols + tc * TILE..r * cols + ((tc + 1) * TILE).min(cols)].iter().any(|v| *v != [0.0; 3])
            })
        })
        .collect();
    let near_light = |tr: usize, tc: usize| {
        let (lo, hi) = if along_x { (tc, tile_cols) } else { (tr, tile_rows) };
        (lo.saturating_sub(reach_tiles)..(lo + reach_tiles + 1).min(hi))
            .any(|k| if along_x { lit[tr * tile_cols + k] } else { lit[k * tile_cols + tc] })
    };
    let mut out = vec![[0.0f32; 3]; cols * rows];
    out.par_chunks_mut(cols).enumerate().for_each(|(r, row)| {
        match how {
            Blur::Runs => {}
            #[cfg(test)]
            Blur::Cells { skip } => {
                for (c, o) in row.iter_mut().enumerate() {
                    if skip && !near_light(r / TILE, c / TILE) {
                        continue;
                    }
                    for (j, kv) in kernel.iter().enumerate() {
                        let off = j as isize - taps;
                        let (cc, rr) =
                            if along_x { (c as isize + off, r as isize) } else { (c as isize, r as isize + off) };
                        if cc < 0 || rr < 0 || cc >= cols as isize || rr >= rows as isize {
                            continue;
                        }
                        for (ok, v) in o.iter_mut().zip(src[rr as usize * cols + cc as usize]) {
                            *ok += kv * v;
                        }
                    }
                }
                return;
            }
        }
        // The runs of columns near light, each blurred a tap at a time over the
        // run's cells that tap reaches: every cell adds the same products in the
        // same order (taps in order, those off the grid left out), on lanes.
        let mut tc = 0;
        while tc < tile_cols {
            if !near_light(r / TILE, tc) {
                tc += 1;
                continue;
            }
            let start = tc;
            while tc < tile_cols && near_light(r / TILE, tc) {
                tc += 1;
            }
            let (c0, c1) = (start * TILE, (tc * TILE).min(cols));
            let out = row.as_flattened_mut();
            for (j, &kv) in kernel.iter().enumerate() {
                let off = j as isize - taps;
                let (lo, hi, from) = if along_x {
                    // Cells c whose tap c + off lies on the row.
                    let lo = (c0 as isize).max(-off).min(c1 as isize) as usize;
                    let hi = (c1 as isize).min(cols as isize - off).max(lo as isize) as usize;
                    (lo, hi, (r * cols) as isize + off)
                } else {
                    let rr = r as isize + off;
                    if rr < 0 || rr >= rows as isize {
                        continue;
                    }
                    (c0, c1, rr * cols as isize)
                };
                let src = &src.as_flattened()[3 * (from + lo as isize) as usize..3 * (from + hi as isize) as usize];
                for (o, v) in out[3 * lo..3 * hi].iter_mut().zip(src) {
                    *o += kv * v;
                }
            }
        }
    });
    out
}

/// Side of the tiles a table image's blur skips where no light is near (cells).
const TILE: usize = 32;

/// Where a photon counts as on the table top (m above it) and facing up.
const ON_TABLE_M: f32 = 1e-3;

/// The colour photons of one scene: soft (panels) and sharp (lamp), those on the table
/// top as blurred images, the others (on objects) in photon maps.
#[derive(Debug, Default)]
pub struct Caustics {
    soft_table: TableImage,
    sharp_table: TableImage,
    pub soft: PhotonMap<[f32; 3]>,
    pub sharp: PhotonMap<[f32; 3]>,
    count: usize,
}

impl Caustics {
    pub fn new(scene: &RenderScene, lights: &Lights) -> Self {
        let items: Vec<usize> = scene.optical_items().collect();
        let mut soft = Vec::new();
        let mut sharp = Vec::new();
        for l in &lights.points {
            let sources: Vec<Vector> =
                if l.size > 0.0 { panel_points(l.position, l.size, PANEL_GRID).collect() } else { vec![l.position] };
            let spacing = if l.size > 0.0 { PANEL_SPACING_M } else { LAMP_SPACING_M };
            let out = if l.size > 0.0 { &mut soft } else { &mut sharp };
            for &i in &items {
                out.extend(aim(scene, i, l.position, &sources, spacing, l.intensity, l.rgb));
            }
        }
        let count = soft.len() + sharp.len();
        let on_table = |ph: &Photon<[f32; 3]>| ph.p.z.abs() < ON_TABLE_M && ph.n.z > 0.5;
        let (st, so): (Vec<_>, Vec<_>) = soft.into_iter().partition(on_table);
        let (ht, ho): (Vec<_>, Vec<_>) = sharp.into_iter().partition(on_table);
        Self {
            soft_table: TableImage::new(&st, PANEL_SIGMA_M),
            sharp_table: TableImage::new(&ht, LAMP_SIGMA_M),
            soft: PhotonMap::build(so, PANEL_SIGMA_M),
            sharp: PhotonMap::build(ho, LAMP_SIGMA_M),
            count,
        }
    }

    /// Irradiance at p (normal n) from the light bent by glass and metal, lux.
    pub fn irradiance(&self, p: Vector, n: Vector) -> [f32; 3] {
        // No photon at all (no glass or metal in the light): the sums below are +0.
        if self.count == 0 {
            return [0.0; 3];
        }
        let mut e = [0.0f32; 3];
        if p.z.abs() < ON_TABLE_M && n.z > 0.5 {
            let (a, b) = (self.soft_table.at(p.x, p.y), self.sharp_table.at(p.x, p.y));
            e = [a[0] + b[0], a[1] + b[1], a[2] + b[2]];
        }
        let (a, b) = (self.soft.irradiance(p, n), self.sharp.irradiance(p, n));
        [e[0] + a[0] + b[0], e[1] + a[1] + b[1], e[2] + a[2] + b[2]]
    }

    /// Photons traced (all surfaces).
    pub fn len(&self) -> usize {
        self.count
    }

    pub fn is_empty(&self) -> bool {
        self.count == 0
    }
}

/// Rays from `sources` (cycled over the grid, so each block of the grid holds every
/// source once) over a grid of `spacing` across item `i`'s bounding disc as seen from
/// `centre`; only rays whose first hit is item `i` count (another item's light is its
/// own grid's).
fn aim(
    scene: &RenderScene,
    i: usize,
    centre: Vector,
    sources: &[Vector],
    spacing: f32,
    intensity: f32,
    rgb: [f32; 3],
) -> Vec<Photon<[f32; 3]>> {
    let it = &scene.items[i];
    let axis = it.center - centre;
    let dist = axis.length();
    if dist <= it.radius {
        return Vec::new();
    }
    let axis = axis / dist;
    let e1 = axis.cross(if axis.x.abs() < 0.9 { Vector::X } else { Vector::Y }).normalize();
    let e2 = axis.cross(e1);
    let n = (it.radius / spacing).ceil() as i32;
    let side = PANEL_GRID as i32;
    (-n..=n)
        .into_par_iter()
        .flat_map_iter(|a| {
            let mut out = Vec::new();
            for b in -n..=n {
                let (x, y) = (a as f32 * spacing, b as f32 * spacing);
                if x * x + y * y > it.radius * it.radius {
                    continue;
                }
                let target = it.center + e1 * x + e2 * y;
                let k = if sources.len() == 1 {
                    0
                } else {
                    (a.rem_euclid(side) + side * b.rem_euclid(side)) as usize % sources.len()
                };
                let src = sources[k];
                let to = target - src;
                let r2 = to.length_squared();
                let d = to / r2.sqrt();
                // Each ray stands for the light through one grid cell: I x solid angle.
                let flux = intensity * spacing * spacing / r2;
                // A ray that cannot meet item i cannot have it as its first hit.
                if !scene.may_meet(i, src, d, 10.0) {
                    continue;
                }
                let Some(h) = scene.cast(src, d, 10.0, None) else { continue };
                if h.item != Some(i) {
                    continue;
                }
                land(scene, &h, d, rgb.map(|c| c * flux), 0, flux * MIN_SHARE, &mut out);
            }
            out
        })
        .collect()
}

/// Follows one ray of light until it lands on a diffuse surface after at least one glass
/// or metal interaction; landings go to `out`.
fn follow(
    scene: &RenderScene,
    o: Vector,
    d: Vector,
    flux: [f32; 3],
    bounce: u32,
    min_flux: f32,
    out: &mut Vec<Photon<[f32; 3]>>,
) {
    if let Some(h) = scene.cast(o, d, 10.0, None) {
        land(scene, &h, d, flux, bounce, min_flux, out);
    }
}

/// What a ray of light arriving along `d` does at its hit `h` (see [`follow`]).
fn land(
    scene: &RenderScene,
    h: &crate::scene::Hit,
    d: Vector,
    flux: [f32; 3],
    bounce: u32,
    min_flux: f32,
    out: &mut Vec<Photon<[f32; 3]>>,
) {
    let n = h.normal;
    let big = |f: [f32; 3]| f[0].max(f[1]).max(f[2]) > min_flux;
    match h.item.map(|i| &scene.items[i].optics) {
        Some(Optics::Glass { ior, tint }) if bounce < MAX_BOUNCES => {
            let f = schlick(-d.dot(n), dielectric_f0(*ior));
            let r = flux.map(|c| c * f);
            if big(r) {
                follow(scene, h.point + n * NUDGE, reflect(d, n), r, bounce + 1, min_flux, out);
            }
            let Some(i) = h.item else { return };
            for x in through_glass(scene, i, h.point, d, n, *ior) {
                let s = (1.0 - f) * x.share;
                let t = [0, 1, 2].map(|k| flux[k] * s * beer(tint[k], x.path_m));
                if big(t) {
                    follow(scene, x.point, x.dir, t, bounce + 1, min_flux, out);
                }
            }
        }
        Some(Optics::Metal { f0, .. }) if bounce < MAX_BOUNCES => {
            let cos = -d.dot(n);
            let r = [0, 1, 2].map(|k| flux[k] * schlick(cos, f0[k]));
            if big(r) {
                follow(scene, h.point + n * NUDGE, reflect(d, n), r, bounce + 1, min_flux, out);
            }
        }
        Some(Optics::Glass { .. } | Optics::Metal { .. }) => {}
        _ => {
            if bounce > 0 {
                out.push(Photon { p: h.point, n, flux });
            }
        }
    }
}

/// Beer-Lambert transmission over `path_m` of a glass whose colour after 2 cm is `tint`.
pub fn beer(tint: f32, path_m: f32) -> f32 {
    tint.max(1e-3).powf(path_m / 0.02)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Skipping the dark tiles, and blurring the runs of cells near light a tap at a
    /// time, give the image bit for bit (photons in a few far-apart clusters and one at a
    /// tile's corner, so most tiles are dark and some are lit only through a neighbour;
    /// the outermost photons lie a kernel's reach from the grid's edges, so the taps off
    /// the grid are left out there), for the lamp's kernel and the panels'.
    #[test]
    fn dark_tiles_skipped_and_the_runs_blurred_on_lanes_give_the_same_image() {
        for sigma in [LAMP_SIGMA_M, PANEL_SIGMA_M] {
            let res = sigma / 2.0;
            let mut photons = Vec::new();
            for (k, (x, y)) in [(-0.4f32, -0.3f32), (0.35, 0.1), (0.0, 0.42), (0.0, 0.0)].into_iter().enumerate() {
                for j in 0..20 {
                    let p = Vector::new(x + j as f32 * 0.0007, y - (j % 5) as f32 * 0.0009, 0.0);
                    photons.push(Photon { p, n: Vector::Z, flux: [1.0 + k as f32, 0.5, 0.25 * j as f32] });
                }
            }
            photons.push(Photon { p: Vector::new(0.2 + TILE as f32 * res, -0.2, 0.0), n: Vector::Z, flux: [3.0; 3] });
            let [fast, skipped, full] = [Blur::Runs, Blur::Cells { skip: true }, Blur::Cells { skip: false }]
                .map(|how| TableImage::build(&photons, sigma, how));
            assert!(
                fast.cols * fast.rows > 100 * TILE * TILE,
                "{} x {} cells: too few tiles to skip",
                fast.cols,
                fast.rows
            );
            let bits = |im: &TableImage| im.e.iter().flatten().map(|v| v.to_bits()).collect::<Vec<_>>();
            assert!(bits(&fast) == bits(&full) && bits(&skipped) == bits(&full), "the images differ (sigma {sigma})");
            assert!(fast.e.iter().filter(|v| v[0] > 0.0).count() > 1000, "no light in the image");
        }
    }
}
