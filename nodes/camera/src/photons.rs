//! Photon maps: light that glass or metal bent onto diffuse surfaces, stored where it
//! landed and gathered by a Gaussian kernel. The IR path stores the projector's light
//! (one channel), the colour path the lamps' light (three channels).

use std::collections::HashMap;

use parry3d::math::Vector;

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

/// A cheap, fixed hash for grid cells (multiply and fold): the map's order never
/// matters, only its speed.
#[derive(Debug, Default, Clone, Copy)]
struct CellHasher(u64);

impl std::hash::Hasher for CellHasher {
    fn finish(&self) -> u64 {
        self.0
    }
    fn write(&mut self, bytes: &[u8]) {
        for b in bytes {
            self.0 = (self.0.rotate_left(8) ^ *b as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15);
        }
    }
    fn write_i32(&mut self, v: i32) {
        self.0 = (self.0.rotate_left(21) ^ v as u32 as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15);
    }
}

type CellMap = HashMap<(i32, i32, i32), (u32, u32), std::hash::BuildHasherDefault<CellHasher>>;

/// Photons in a hash grid of cells of 6 sigma: the 3 sigma kernel around a point lies
/// in the 2 x 2 x 2 cells nearest to it.
#[derive(Debug, Default)]
pub struct PhotonMap<F> {
    photons: Vec<Photon<F>>,
    cells: CellMap,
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

    pub fn build(mut photons: Vec<Photon<F>>, sigma: f32) -> Self {
        let cell_m = 6.0 * sigma;
        let key =
            |p: Vector| ((p.x / cell_m).floor() as i32, (p.y / cell_m).floor() as i32, (p.z / cell_m).floor() as i32);
        // A stable sort keeps each cell's photons in emission order: sums are the same
        // on every run.
        photons.sort_by_key(|ph| key(ph.p));
        let mut cells = CellMap::default();
        let mut start = 0;
        while start < photons.len() {
            let k = key(photons[start].p);
            let mut end = start + 1;
            while end < photons.len() && key(photons[end].p) == k {
                end += 1;
            }
            cells.insert(k, (start as u32, end as u32));
            start = end;
        }
        let reach = Vector::splat(3.0 * sigma);
        let lo = photons.iter().fold(Vector::splat(f32::INFINITY), |a, ph| a.min(ph.p)) - reach;
        let hi = photons.iter().fold(Vector::splat(f32::NEG_INFINITY), |a, ph| a.max(ph.p)) + reach;
        Self { photons, cells, cell_m, sigma, lo, hi }
    }

    /// Irradiance at p (normal n) from the stored photons, in units of their flux per m^2.
    pub fn irradiance(&self, p: Vector, n: Vector) -> F {
        let mut e = F::default();
        if self.photons.is_empty() || p.cmplt(self.lo).any() || p.cmpgt(self.hi).any() {
            return e;
        }
        // The cells whose corner is nearest to p: the kernel's reach (3 sigma, half a
        // cell) lies within them.
        let corner = |v: f32| (v / self.cell_m + 0.5).floor() as i32 - 1;
        let (kx, ky, kz) = (corner(p.x), corner(p.y), corner(p.z));
        let inv2s2 = 1.0 / (2.0 * self.sigma * self.sigma);
        let norm = inv2s2 / std::f32::consts::PI;
        let cut = (3.0 * self.sigma).powi(2);
        for dx in 0..=1 {
            for dy in 0..=1 {
                for dz in 0..=1 {
                    let Some(&(a, b)) = self.cells.get(&(kx + dx, ky + dy, kz + dz)) else { continue };
                    for ph in &self.photons[a as usize..b as usize] {
                        let r2 = (ph.p - p).length_squared();
                        if r2 < cut && ph.n.dot(n) > 0.5 {
                            e.add_kernel(ph.flux, norm, (-r2 * inv2s2).exp());
                        }
                    }
                }
            }
        }
        e
    }
}
