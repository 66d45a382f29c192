//! The projector's fixed pseudo-random dot pattern (`docs/sources.md` (The depth sensor)).
//!
//! The projector shares the camera's intrinsics and orientation and sits `baseline` along
//! image x, so its image rows are the camera's rows (rectified): a surface point at depth
//! z seen at camera column u is lit from projector column u - f b / z on the same row.
//! The pattern is stored as a projector image whose values are already integrated over
//! one pixel (a Gaussian dot convolved with the pixel box), so that the camera pixel that
//! sees a fronto-parallel surface reads exactly the reference value. It is tabulated at
//! 1/4 px and read bilinearly; the reference image of the matcher is its integer grid.

use glint_shared::rng::Rng;

/// Seed of the pattern: the same dots on every machine and in every cell.
pub const PATTERN_SEED: u64 = 0x1D07_5EED;

/// Sub-samples per projector pixel in the table.
const SUB: usize = 4;

/// The dot pattern in projector pixel coordinates.
#[derive(Debug, Clone)]
pub struct DotPattern {
    /// Projector columns covered: u in [u0, u0 + width), rows v in [v0, v0 + height).
    pub u0: i32,
    pub v0: i32,
    pub width: usize,
    pub height: usize,
    /// Pixel-integrated pattern at 1/SUB px, row-major ((height * SUB) x (width * SUB)).
    fine: Vec<f32>,
    /// Number of dots.
    pub dots: usize,
}

/// Integral of a unit-area Gaussian (sigma `s`) over [x - 1/2, x + 1/2].
fn box_gauss(x: f64, s: f64) -> f64 {
    let k = 1.0 / (s * std::f64::consts::SQRT_2);
    0.5 * (erf((x + 0.5) * k) - erf((x - 0.5) * k))
}

/// Abramowitz-Stegun 7.1.26 (|error| < 1.5e-7), enough for a light pattern.
fn erf(x: f64) -> f64 {
    let s = x.signum();
    let x = x.abs();
    let t = 1.0 / (1.0 + 0.327_591_1 * x);
    let y = 1.0
        - (((((1.061_405_429 * t - 1.453_152_027) * t) + 1.421_413_741) * t - 0.284_496_736) * t + 0.254_829_592)
            * t
            * (-x * x).exp();
    s * y
}

impl DotPattern {
    /// One dot per `cell_px` x `cell_px` cell of the projector image, at a seeded random
    /// position inside it (a jittered grid: dense, without clumps, like the designed
    /// patterns of real projectors), each a Gaussian of `sigma_px` whose pixel-integrated
    /// peak is 1 when centred on a pixel.
    pub fn new(u0: i32, v0: i32, width: usize, height: usize, cell_px: f64, sigma_px: f64) -> Self {
        let mut rng = Rng::new(PATTERN_SEED);
        let (fw, fh) = (width * SUB, height * SUB);
        let mut fine = vec![0f32; fw * fh];
        let peak = box_gauss(0.0, sigma_px).powi(2);
        let reach = (3.0 * sigma_px + 1.0).ceil();
        let (nx, ny) = ((width as f64 / cell_px).ceil() as usize, (height as f64 / cell_px).ceil() as usize);
        let mut dots = 0;
        for cy in 0..ny {
            for cx in 0..nx {
                // Dot centre in pattern-local pixel units (pixel centres at integers).
                let x = (cx as f64 + rng.unit()) * cell_px - 0.5;
                let y = (cy as f64 + rng.unit()) * cell_px - 0.5;
                dots += 1;
                let (xa, xb) =
                    (((x - reach) * SUB as f64).floor().max(0.0) as usize, ((x + reach) * SUB as f64).ceil());
                let (ya, yb) =
                    (((y - reach) * SUB as f64).floor().max(0.0) as usize, ((y + reach) * SUB as f64).ceil());
                let (xb, yb) = ((xb.max(0.0) as usize).min(fw), (yb.max(0.0) as usize).min(fh));
                // The dot's profile across its columns, once (the same values the sum
                // would find at every row).
                let gxs: Vec<f64> = (xa..xb).map(|fx| box_gauss(fx as f64 / SUB as f64 - x, sigma_px)).collect();
                for fy in ya..yb {
                    let gy = box_gauss(fy as f64 / SUB as f64 - y, sigma_px);
                    for (v, gx) in fine[fy * fw + xa..fy * fw + xb].iter_mut().zip(&gxs) {
                        *v += (gx * gy / peak) as f32;
                    }
                }
            }
        }
        Self { u0, v0, width, height, fine, dots }
    }

    /// The pattern at projector pixel (u, v) (bilinear between 1/4 px samples; 0 outside
    /// the projector's field).
    pub fn at(&self, u: f64, v: f64) -> f32 {
        let x = (u - self.u0 as f64) * SUB as f64;
        let y = (v - self.v0 as f64) * SUB as f64;
        let (fw, fh) = (self.width * SUB, self.height * SUB);
        if !(x >= 0.0 && y >= 0.0 && x < (fw - 1) as f64 && y < (fh - 1) as f64) {
            return 0.0;
        }
        let (ix, iy) = (x as usize, y as usize);
        let (ax, ay) = ((x - ix as f64) as f32, (y - iy as f64) as f32);
        let i = iy * fw + ix;
        let top = self.fine[i] * (1.0 - ax) + self.fine[i + 1] * ax;
        let bot = self.fine[i + fw] * (1.0 - ax) + self.fine[i + fw + 1] * ax;
        top * (1.0 - ay) + bot * ay
    }

    /// The value at integer projector pixel (u, v): the matcher's reference image.
    pub fn reference(&self, u: i32, v: i32) -> f32 {
        let (x, y) = (u - self.u0, v - self.v0);
        if x < 0 || y < 0 || x as usize >= self.width || y as usize >= self.height {
            return 0.0;
        }
        self.fine[(y as usize * SUB) * self.width * SUB + x as usize * SUB]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_pattern_is_fixed_and_has_the_chosen_density() {
        let a = DotPattern::new(-10, 0, 200, 100, 3.0, 0.6);
        let b = DotPattern::new(-10, 0, 200, 100, 3.0, 0.6);
        assert_eq!(a.fine, b.fine, "seeded: the same dots every time");
        let n = (200.0f64 / 3.0).ceil() * (100.0f64 / 3.0).ceil();
        assert_eq!(a.dots, n as usize);
        // A pixel-integrated unit Gaussian sums to 1 per dot over the pixel grid.
        let total: f64 =
            (-10..190).flat_map(|u| (0..100).map(move |v| (u, v))).map(|(u, v)| a.reference(u, v) as f64).sum();
        let per_dot = total / a.dots as f64 / (1.0 / box_gauss(0.0, 0.6).powi(2));
        assert!((per_dot - 1.0).abs() < 0.05, "energy per dot {per_dot}");
        // Bilinear reads agree with the grid at integer positions.
        assert!((a.at(5.0, 7.0) - a.reference(5, 7)).abs() < 1e-6);
        assert_eq!(a.at(-20.0, 5.0), 0.0, "dark outside the projector's field");
    }

    /// The pattern with each dot's column profile taken once is the pattern summed term
    /// by term as first written, bit for bit (the dots' rng draws and sums in one order).
    #[test]
    fn the_column_profiles_once_give_the_term_by_term_pattern() {
        let (width, height, cell_px, sigma_px) = (61, 37, 3.0, 0.9);
        let a = DotPattern::new(-10, 0, width, height, cell_px, sigma_px);
        let (fw, fh) = (width * SUB, height * SUB);
        let mut fine = vec![0f32; fw * fh];
        let peak = box_gauss(0.0, sigma_px).powi(2);
        let reach = (3.0 * sigma_px + 1.0).ceil();
        let mut rng = Rng::new(PATTERN_SEED);
        for cy in 0..(height as f64 / cell_px).ceil() as usize {
            for cx in 0..(width as f64 / cell_px).ceil() as usize {
                let x = (cx as f64 + rng.unit()) * cell_px - 0.5;
                let y = (cy as f64 + rng.unit()) * cell_px - 0.5;
                let lo = |c: f64| ((c - reach) * SUB as f64).floor().max(0.0) as usize;
                let hi = |c: f64, n: usize| ((((c + reach) * SUB as f64).ceil()).max(0.0) as usize).min(n);
                for fy in lo(y)..hi(y, fh) {
                    for fx in lo(x)..hi(x, fw) {
                        let gy = box_gauss(fy as f64 / SUB as f64 - y, sigma_px);
                        let gx = box_gauss(fx as f64 / SUB as f64 - x, sigma_px);
                        fine[fy * fw + fx] += (gx * gy / peak) as f32;
                    }
                }
            }
        }
        let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        assert!(bits(&a.fine) == bits(&fine), "the patterns differ");
    }
}
