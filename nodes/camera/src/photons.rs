//! Photon maps: light that glass or metal bent onto diffuse surfaces, stored where it
//! landed and gathered by a Gaussian kernel. The IR path stores the projector's light
//! (one channel), the colour path the lamps' light (three channels).

use parry3d::math::Vector;
use rayon::prelude::*;

/// What a photon carries: one channel or three.
pub trait Flux: Copy + Default + Send + Sync {
    /// `self += flux * norm * g`, in that order (the IR path's sums stay bit for bit).
    fn add_kernel(&mut self, flux: Self, norm: f32, g: f32);
}

impl Flux for f32 {
    fn add_kernel(&mut self, flux: f32, norm: f32, g: f32) {
        *self += flux * norm * g;
    }
}

impl Flux for [f32; 3] {
    fn add_kernel(&mut self, flux: [f32; 3], norm: f32, g: f32) {
        for k in 0..3 {
            self[k] += flux[k] * norm * g;
        }
    }
}

/// A ray's landing on a diffuse surface after glass or metal.
#[derive(Debug, Clone, Copy)]
pub struct Photon<F> {
    pub p: Vector,
    pub n: Vector,
    pub flux: F,
}

/// Photons in a grid of cells of 6 sigma: the 3 sigma kernel around a point lies in the
/// 2 x 2 x 2 cells nearest to it. The grid is dense in x and y over the photons' bounds
/// (a lookup is an index, not a hash; its size is bounded by the floor plan, some 10^5
/// columns at most), and each column's photons are sorted by their z cell, where a
/// lookup finds its two cells by bisection.
#[derive(Debug, Default)]
pub struct PhotonMap<F> {
    /// Sorted by cell (x, y, z), each cell's photons in emission order.
    photons: Vec<Photon<F>>,
    /// Each photon's z cell.
    zcell: Vec<i32>,
    /// Per (x, y) column, row-major from `origin`, the range of `photons` in it.
    columns: Vec<(u32, u32)>,
    /// The first column's integer coordinates and the grid's size in columns.
    origin: [i32; 2],
    dims: [usize; 2],
    cell_m: f32,
    sigma: f32,
    /// Bounds of all photons, widened by the kernel's reach.
    lo: Vector,
    hi: Vector,
}

impl<F: Flux> PhotonMap<F> {
    pub fn len(&self) -> usize {
        self.photons.len()
    }

    pub fn is_empty(&self) -> bool {
        self.photons.is_empty()
    }

    pub fn build(photons: Vec<Photon<F>>, sigma: f32) -> Self {
        let cell_m = 6.0 * sigma;
        let (photons, keys) = by_cell(photons, cell_m);
        let (mut origin, mut top) = ([i32::MAX; 2], [i32::MIN; 2]);
        for k in &keys {
            origin = [origin[0].min(k.0), origin[1].min(k.1)];
            top = [top[0].max(k.0), top[1].max(k.1)];
        }
        let dims = if photons.is_empty() { [0; 2] } else { [0, 1].map(|i| (top[i] - origin[i] + 1) as usize) };
        let mut columns = vec![(0u32, 0u32); dims[0] * dims[1]];
        let mut start = 0;
        while start < keys.len() {
            let (x, y, _) = keys[start];
            let mut end = start + 1;
            while end < keys.len() && (keys[end].0, keys[end].1) == (x, y) {
                end += 1;
            }
            columns[(x - origin[0]) as usize * dims[1] + (y - origin[1]) as usize] = (start as u32, end as u32);
            start = end;
        }
        let reach = Vector::splat(3.0 * sigma);
        let lo = photons.iter().fold(Vector::splat(f32::INFINITY), |a, ph| a.min(ph.p)) - reach;
        let hi = photons.iter().fold(Vector::splat(f32::NEG_INFINITY), |a, ph| a.max(ph.p)) + reach;
        let zcell = keys.iter().map(|k| k.2).collect();
        Self { photons, zcell, columns, origin, dims, cell_m, sigma, lo, hi }
    }

    /// The photons of cells (x, y, z) and (x, y, z + 1), in that order.
    fn pair(&self, x: i32, y: i32, z: i32) -> &[Photon<F>] {
        let at = |a: i32, i: usize| usize::try_from(a - self.origin[i]).ok().filter(|v| *v < self.dims[i]);
        let (Some(x), Some(y)) = (at(x, 0), at(y, 1)) else { return &[] };
        let (a, b) = self.columns[x * self.dims[1] + y];
        let zs = &self.zcell[a as usize..b as usize];
        let (from, to) = (zs.partition_point(|c| *c < z), zs.partition_point(|c| *c <= z + 1));
        &self.photons[a as usize + from..a as usize + to]
    }

    /// Irradiance at p (normal n) from the stored photons, in units of their flux per m^2.
    pub fn irradiance(&self, p: Vector, n: Vector) -> F {
        let mut e = F::default();
        if self.photons.is_empty() || p.cmplt(self.lo).any() || p.cmpgt(self.hi).any() {
            return e;
        }
        // The cells whose corner is nearest to p: the kernel's reach (3 sigma, half a
        // cell) lies within them.
        let corner = |v: f32| crate::floors::floor_i32(v / self.cell_m + 0.5) - 1;
        let (kx, ky, kz) = (corner(p.x), corner(p.y), corner(p.z));
        let inv2s2 = 1.0 / (2.0 * self.sigma * self.sigma);
        let norm = inv2s2 / std::f32::consts::PI;
        let cut = (3.0 * self.sigma).powi(2);
        for dx in 0..=1 {
            for dy in 0..=1 {
                for ph in self.pair(kx + dx, ky + dy, kz) {
                    let r2 = (ph.p - p).length_squared();
                    if r2 < cut && ph.n.dot(n) > 0.5 {
                        e.add_kernel(ph.flux, norm, (-r2 * inv2s2).exp());
                    }
                }
            }
        }
        e
    }
}

/// A photon map's grid cell (x, y, z).
type Cell = (i32, i32, i32);

/// A photon's grid cell for cells of side `cell_m`.
fn cell_of(p: Vector, cell_m: f32) -> Cell {
    ((p.x / cell_m).floor() as i32, (p.y / cell_m).floor() as i32, (p.z / cell_m).floor() as i32)
}

/// The photons ordered by cell, each cell's in emission order (so sums are the same on
/// every run), with their cells: a stable sort by cell. Each cell is computed once and
/// the (cell, emission index) pairs, all distinct, sorted on the threads, which gives
/// that one order whatever their count (a comparison sort computing the cells on every
/// comparison took 4% of a frame's instructions, on one thread, between parallel stages).
fn by_cell<F: Flux>(photons: Vec<Photon<F>>, cell_m: f32) -> (Vec<Photon<F>>, Vec<Cell>) {
    let mut order: Vec<(Cell, u32)> =
        photons.iter().enumerate().map(|(i, ph)| (cell_of(ph.p, cell_m), i as u32)).collect();
    order.par_sort_unstable();
    let sorted = order.iter().map(|&(_, i)| photons[i as usize]).collect();
    (sorted, order.into_iter().map(|(k, _)| k).collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The order is the stable sort by cell that computed each comparison's cells (the
    /// code it replaced), with many photons sharing cells, whatever the thread count.
    #[test]
    fn photons_are_ordered_by_cell_as_the_stable_sort_orders_them() {
        let mut r = glint_shared::rng::Rng::new(11);
        let photons: Vec<Photon<f32>> = (0..20000)
            .map(|i| {
                let p = Vector::new(
                    r.uniform(-0.05, 0.05) as f32,
                    r.uniform(-0.03, 0.03) as f32,
                    r.uniform(0.0, 0.01) as f32,
                );
                Photon { p, n: Vector::Z, flux: i as f32 }
            })
            .collect();
        let cell_m = 6.0 * 5e-4;
        let mut want = photons.clone();
        want.sort_by_key(|ph| cell_of(ph.p, cell_m));
        let flux = |v: &[Photon<f32>]| v.iter().map(|ph| ph.flux).collect::<Vec<_>>();
        for threads in [1, 2, 3] {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().expect("pool");
            let (got, cells) = pool.install(|| by_cell(photons.clone(), cell_m));
            assert_eq!(flux(&got), flux(&want), "{threads} threads");
            assert!(got.iter().zip(&cells).all(|(ph, c)| cell_of(ph.p, cell_m) == *c));
        }
        let shared = want.windows(2).filter(|w| cell_of(w[0].p, cell_m) == cell_of(w[1].p, cell_m)).count();
        assert!(shared > 10000, "only {shared} neighbours share a cell: the order within cells is barely tested");
    }

    /// The grid gathers exactly the photons a sum over all of them finds within the
    /// kernel's reach: at points among the photons, at their edges and far outside.
    #[test]
    fn the_grid_gathers_what_a_sum_over_every_photon_gathers() {
        let mut r = glint_shared::rng::Rng::new(3);
        let sigma = 0.004;
        let photons: Vec<Photon<f32>> = (0..3000)
            .map(|_| {
                let p =
                    Vector::new(r.uniform(-0.2, 0.3) as f32, r.uniform(-0.1, 0.1) as f32, r.uniform(0.0, 0.05) as f32);
                let n = if r.unit() < 0.8 { Vector::Z } else { Vector::X };
                Photon { p, n, flux: r.uniform(0.1, 1.0) as f32 }
            })
            .collect();
        let map = PhotonMap::build(photons.clone(), sigma);
        let (inv2s2, cut) = (1.0 / (2.0 * sigma * sigma), (3.0 * sigma).powi(2));
        let mut lit = 0;
        for _ in 0..2000 {
            let p = Vector::new(
                r.uniform(-0.25, 0.35) as f32,
                r.uniform(-0.15, 0.15) as f32,
                r.uniform(-0.02, 0.07) as f32,
            );
            let direct: f64 = photons
                .iter()
                .filter(|ph| (ph.p - p).length_squared() < cut && ph.n.dot(Vector::Z) > 0.5)
                .map(|ph| {
                    (ph.flux * inv2s2 / std::f32::consts::PI * (-(ph.p - p).length_squared() * inv2s2).exp()) as f64
                })
                .sum();
            let got = map.irradiance(p, Vector::Z) as f64;
            assert!((got - direct).abs() <= 1e-4 * direct.max(1.0), "at {p:?}: {got} against {direct}");
            lit += usize::from(direct > 0.0);
        }
        assert!(lit > 200, "only {lit} points had photons near");
    }
}
