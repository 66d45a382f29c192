//! The cells the camera sees: colour, labels and heights of the students on one set of rays.
//!
//! A colour student reads the colour of each grid cell where that cell's camera ray meets
//! the table ([`crate::colour`]): with colour only, the table plane is the one surface known.
//! An object's top is seen along that ray, not above its own footprint: a top 4 cm up and
//! 25 cm from the camera's nadir is seen 1.5 cm further out, by a shift that depends on
//! where the object lies, which a fully convolutional network trained with random rotations
//! cannot learn. So everything a student sees and learns is put on the same rays (issue 19,
//! item 4): a cell's label is the teacher's label of the point its ray first meets on the
//! height map (the teacher labels grasps above footprints), RGBD-ST's height input is that
//! point's height, a fusion reads the teacher's map at that point, and a colour grasp at a
//! cell is executed by a guarded descent along the cell's ray
//! ([`glint_shared::msg::Grasp::ray_from_m`]): the gripper meets the object where the camera
//! saw it, whatever its height.
//!
//! The alternative, moving the colour onto the footprints, needs the object's height, which
//! a colour-only method does not have; moving the labels needs it only when the labels are
//! made (from the depth of opaque training scenes, which is sound there).

use nalgebra::{Isometry3, Point3, Vector3};
use rayon::prelude::*;

use crate::heightmap::HeightMap;
use crate::net::{CROP, STRIDE};
use crate::policy::ScoreMap;

/// Bisection steps that refine where a ray meets the height map (the march steps half a
/// cell; 6 halvings leave under 0.03 mm).
const REFINE: usize = 6;

/// Camera rays over a height map: where the ray through each table point first meets it.
#[derive(Debug, Clone)]
pub struct Rays<'a> {
    pub hm: &'a HeightMap,
    /// The camera's optical centre, world m.
    pub camera: [f64; 3],
    /// The heights the rays meet: the map's 3 x 3 median, so that a lone false reading
    /// (an in-front cell at a silhouette) does not stop a ray a centimetre early.
    h: Vec<f32>,
    top: f64,
}

impl<'a> Rays<'a> {
    /// Rays from the optical centre of `world_from_camera` over `hm`.
    pub fn new(hm: &'a HeightMap, world_from_camera: &Isometry3<f64>) -> Self {
        let c = world_from_camera.translation.vector;
        let h = median3(hm);
        let top = h.iter().copied().filter(|h| h.is_finite()).fold(0.0f32, f32::max) as f64;
        Self { hm, camera: [c.x, c.y, c.z], h, top }
    }

    /// Height of the map at a world point (nearest cell; 0, the table, outside the grid).
    fn height(&self, x: f64, y: f64) -> f64 {
        let g = &self.hm.grid;
        // floor(t) < 0 exactly when t < 0, floor(t) >= n when t >= n, and for t >= 0 the
        // cast truncates as floor would (without a call to libm's floor per sample).
        let (c, r) = ((x - g.x0) / g.res, (y - g.y0) / g.res);
        if c < 0.0 || r < 0.0 || c >= g.cols as f64 || r >= g.rows as f64 {
            return 0.0;
        }
        let h = self.h[r as usize * g.cols + c as usize] as f64;
        if h.is_finite() { h } else { 0.0 }
    }

    /// The first point of the height map on the camera ray through table point (x, y, 0):
    /// what the camera sees at that cell of the colour map. The table point itself when
    /// nothing stands on the ray (or the camera is not above the map's top).
    pub fn seen(&self, x: f64, y: f64) -> [f64; 3] {
        let t0 = Vector3::new(x, y, 0.0);
        let d = Vector3::from(self.camera) - t0;
        if d.z <= self.top + 1e-3 {
            return [x, y, 0.0];
        }
        let at = |t: f64| t0 + d * t;
        let below = |t: f64| {
            let p = at(t);
            p.z <= self.height(p.x, p.y)
        };
        // March down from just above the map's top in steps of at most half a cell
        // (horizontally and vertically), then bisect the step that crossed the surface.
        let res = self.hm.grid.res;
        let dt = 0.5 * res / d.xy().norm().max(d.z);
        let mut hi = ((self.top + 1e-3) / d.z).min(1.0);
        loop {
            let lo = (hi - dt).max(0.0);
            if lo <= 0.0 && self.height(x, y) <= 0.0 {
                return [x, y, 0.0];
            }
            if below(lo) {
                let (mut a, mut b) = (lo, hi);
                for _ in 0..REFINE {
                    let m = 0.5 * (a + b);
                    if below(m) { a = m } else { b = m }
                }
                let p = at(b);
                return [p.x, p.y, p.z];
            }
            if lo <= 0.0 {
                return [x, y, self.height(x, y).max(0.0)];
            }
            hi = lo;
        }
    }

    /// The table point of the camera ray through world point `p` (where the colour of `p`
    /// is read on the colour map).
    pub fn table_point(&self, p: [f64; 3]) -> [f64; 2] {
        let c = Point3::from(self.camera);
        let d = Point3::from(p) - c;
        if d.z >= -1e-9 {
            return [p[0], p[1]];
        }
        let s = -c.z / d.z;
        [c.x + s * d.x, c.y + s * d.y]
    }

    /// The seen height of every grid cell (at its centre): RGBD-ST's depth input on the
    /// colour map's cells.
    pub fn seen_heights(&self) -> HeightMap {
        let g = self.hm.grid;
        let h = (0..g.rows * g.cols)
            .into_par_iter()
            .map(|i| {
                let (x, y) = g.corner(i / g.cols, i % g.cols);
                self.seen(x + g.res / 2.0, y + g.res / 2.0)[2] as f32
            })
            .collect();
        HeightMap { grid: g, h, valid: self.hm.valid.clone() }
    }

    /// Per output cell of the networks' maps (`oh` x `ow`), the point its grasp centre's ray
    /// sees.
    pub fn output_cells(&self, oh: usize, ow: usize) -> RayCells {
        let g = self.hm.grid;
        let seen = (0..oh * ow)
            .into_par_iter()
            .map(|q| {
                let (r, c) = ScoreMap::corner(q / ow, q % ow);
                let (x, y) = g.corner(r, c);
                self.seen(x, y)
            })
            .collect();
        RayCells { camera: self.camera, oh, ow, seen, grid: g }
    }
}

/// The 3 x 3 median of a height map (edges: the cells that exist).
fn median3(hm: &HeightMap) -> Vec<f32> {
    let g = hm.grid;
    let at = |rr: usize, cc: usize| {
        let v = hm.h[rr * g.cols + cc];
        if v.is_finite() { v } else { 0.0 }
    };
    let mut out = vec![0.0; g.rows * g.cols];
    out.par_chunks_mut(g.cols).enumerate().for_each(|(r, row)| {
        let mut w = Vec::with_capacity(9);
        for (c, o) in row.iter_mut().enumerate() {
            if r > 0 && c > 0 && r + 1 < g.rows && c + 1 < g.cols {
                let mut v = [0.0f32; 9];
                for (k, x) in v.iter_mut().enumerate() {
                    *x = at(r + k / 3 - 1, c + k % 3 - 1);
                }
                *o = median9(v);
                continue;
            }
            w.clear();
            for rr in r.saturating_sub(1)..(r + 2).min(g.rows) {
                for cc in c.saturating_sub(1)..(c + 2).min(g.cols) {
                    w.push(at(rr, cc));
                }
            }
            w.sort_by(f32::total_cmp);
            *o = w[w.len() / 2];
        }
    });
    out
}

/// The median of nine values in `f32::total_cmp`'s order (what sorting them and taking the
/// fifth gives, bit for bit), by a network of 19 compare-exchanges.
fn median9(mut p: [f32; 9]) -> f32 {
    fn sort2(p: &mut [f32; 9], a: usize, b: usize) {
        if p[a].total_cmp(&p[b]).is_gt() {
            p.swap(a, b);
        }
    }
    let max = |a: f32, b: f32| if a.total_cmp(&b).is_gt() { a } else { b };
    let min = |a: f32, b: f32| if a.total_cmp(&b).is_gt() { b } else { a };
    for (a, b) in [(1, 2), (4, 5), (7, 8), (0, 1), (3, 4), (6, 7), (1, 2), (4, 5), (7, 8)] {
        sort2(&mut p, a, b);
    }
    p[3] = max(p[0], p[3]);
    p[5] = min(p[5], p[8]);
    sort2(&mut p, 4, 7);
    p[6] = max(p[3], p[6]);
    p[4] = max(p[1], p[4]);
    p[2] = min(p[2], p[5]);
    p[4] = min(p[4], p[7]);
    sort2(&mut p, 4, 2);
    p[4] = max(p[6], p[4]);
    min(p[4], p[2])
}

/// The output cells of a network map as camera rays: what each cell's ray sees.
#[derive(Debug, Clone)]
pub struct RayCells {
    pub camera: [f64; 3],
    pub oh: usize,
    pub ow: usize,
    /// Per output cell (row-major), the seen point, world m.
    pub seen: Vec<[f64; 3]>,
    grid: crate::heightmap::Grid,
}

impl RayCells {
    /// Output-cell coordinates (fractional row, column) of the seen point of cell `q`.
    pub fn at(&self, q: usize) -> [f64; 2] {
        let g = &self.grid;
        let p = self.seen[q];
        let half = (CROP / 2) as f64;
        let s = STRIDE as f64;
        [((p[1] - g.y0) / g.res - half) / s, ((p[0] - g.x0) / g.res - half) / s]
    }

    /// The output cell nearest the seen point of cell `q`.
    pub fn nearest(&self, q: usize) -> usize {
        let [i, j] = self.at(q);
        let i = (i.round().max(0.0) as usize).min(self.oh - 1);
        let j = (j.round().max(0.0) as usize).min(self.ow - 1);
        i * self.ow + j
    }

    /// A field of `planes` output maps (`[plane][oh][ow]`, footprint cells) read on the
    /// rays: each cell takes the field at its seen point (bilinear, clamped at the edges).
    pub fn resample(&self, field: &[f32], planes: usize) -> Vec<f32> {
        let n = self.oh * self.ow;
        let mut out = vec![0.0; planes * n];
        for q in 0..n {
            let [i, j] = self.at(q);
            let i = i.clamp(0.0, (self.oh - 1) as f64);
            let j = j.clamp(0.0, (self.ow - 1) as f64);
            let (i0, j0) = (
                // A float's cast to usize is its floor's (negatives and NaN: 0).
                (i as usize).min(self.oh.saturating_sub(2)),
                (j as usize).min(self.ow.saturating_sub(2)),
            );
            let (i1, j1) = ((i0 + 1).min(self.oh - 1), (j0 + 1).min(self.ow - 1));
            let (fi, fj) = ((i - i0 as f64) as f32, (j - j0 as f64) as f32);
            for k in 0..planes {
                let f = |a: usize, b: usize| field[k * n + a * self.ow + b];
                let top = f(i0, j0) * (1.0 - fj) + f(i0, j1) * fj;
                let bottom = f(i1, j0) * (1.0 - fj) + f(i1, j1) * fj;
                out[k * n + q] = top * (1.0 - fi) + bottom * fi;
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {

    #[test]
    fn the_median_of_nine_is_the_sorted_fifth_bit_for_bit() {
        let mut r = glint_shared::rng::Rng::new(11);
        let pool = [0.0f32, -0.0, 0.01, 0.01, 0.2, -0.3, 0.05];
        for _ in 0..20_000 {
            let v: [f32; 9] = std::array::from_fn(|_| {
                if r.below(3) == 0 { pool[r.below(pool.len() as u64) as usize] } else { r.uniform(-0.1, 0.3) as f32 }
            });
            let mut s = v.to_vec();
            s.sort_by(f32::total_cmp);
            assert_eq!(median9(v).to_bits(), s[4].to_bits(), "{v:?}");
        }
    }

    use super::*;
    use crate::heightmap::Grid;
    use nalgebra::{Translation3, UnitQuaternion};

    fn pose(h: f64) -> Isometry3<f64> {
        Isometry3::from_parts(
            Translation3::new(0.0, 0.0, h),
            UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI),
        )
    }

    /// A 0.6 x 0.6 m grid with a 5 cm square block `height` tall centred at (cx, cy).
    fn block(cx: f64, cy: f64, height: f32) -> HeightMap {
        let grid = Grid::centred(0.3, 0.3, 0);
        let mut h = vec![0.0f32; grid.rows * grid.cols];
        for r in 0..grid.rows {
            for c in 0..grid.cols {
                let (x, y) = grid.corner(r, c);
                let (x, y) = (x + grid.res / 2.0, y + grid.res / 2.0);
                if (x - cx).abs() < 0.025 && (y - cy).abs() < 0.025 {
                    h[r * grid.cols + c] = height;
                }
            }
        }
        HeightMap { grid, valid: vec![true; h.len()], h }
    }

    #[test]
    fn a_tall_top_off_centre_is_seen_further_out_by_the_parallax() {
        // An 8 cm block 25 cm off the nadir of a camera 0.7 m up: its top centre's ray
        // meets the table at 0.25 * 0.7 / 0.62 = 0.282 m.
        let hm = block(0.25, 0.0, 0.08);
        let rays = Rays::new(&hm, &pose(0.7));
        let t = rays.table_point([0.25, 0.0, 0.08]);
        assert!((t[0] - 0.25 * 0.7 / 0.62).abs() < 1e-9 && t[1].abs() < 1e-12, "{t:?}");
        let p = rays.seen(t[0], t[1]);
        assert!((p[0] - 0.25).abs() < 0.002 && p[1].abs() < 1e-9 && (p[2] - 0.08).abs() < 1e-4, "{p:?}");
        // Bare table sees itself; just outside the block's footprint the ray meets the top,
        // and just inside its shadow the wall that faces the nadir (x = 0.225, at
        // z = 0.7 (1 - 0.225 / 0.24) = 0.044 m).
        assert_eq!(rays.seen(-0.2, 0.1), [-0.2, 0.1, 0.0]);
        let top = rays.seen(0.30, 0.0);
        assert!((top[0] - 0.30 * (1.0 - 0.08 / 0.7)).abs() < 1e-3 && (top[2] - 0.08).abs() < 1e-4, "{top:?}");
        let wall = rays.seen(0.24, 0.0);
        assert!((wall[0] - 0.225).abs() < 0.0025 && (wall[2] - 0.044).abs() < 0.004, "{wall:?}");
    }

    #[test]
    fn a_field_is_read_at_the_seen_point() {
        let hm = block(0.2, 0.1, 0.06);
        let rays = Rays::new(&hm, &pose(0.7));
        let (oh, ow) = (crate::net::out_len(hm.grid.rows), crate::net::out_len(hm.grid.cols));
        let cells = rays.output_cells(oh, ow);
        // A field that is the footprint's x coordinate: read on the rays it is the seen x.
        let field: Vec<f32> = (0..oh * ow)
            .map(|q| {
                let (r, c) = ScoreMap::corner(q / ow, q % ow);
                hm.grid.corner(r, c).0 as f32
            })
            .collect();
        let read = cells.resample(&field, 1);
        for (q, v) in read.iter().enumerate() {
            let [i, j] = cells.at(q);
            if (0.0..=(oh - 1) as f64).contains(&i) && (0.0..=(ow - 1) as f64).contains(&j) {
                assert!((*v as f64 - cells.seen[q][0]).abs() < 1e-4, "cell {q}: {v} vs {:?}", cells.seen[q]);
            }
        }
        // Somewhere the rays moved a cell: the block's top is read off its footprint.
        assert!((0..oh * ow).any(|q| cells.nearest(q) != q));
    }
}
