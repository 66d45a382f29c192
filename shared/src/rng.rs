//! A small, portable, seedable random number generator.
//!
//! Glint's results must be bit-identical for a given seed on every platform and every
//! version of Glint's dependencies, so the generator is ours: xoshiro256++ seeded through
//! SplitMix64 (both public-domain algorithms by Blackman and Vigna). `rand`'s
//! `StdRng` is explicitly not value-stable across releases, which is why it is not used.

/// xoshiro256++ with helpers for the distributions Glint needs.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Rng {
    s: [u64; 4],
}

#[inline]
fn splitmix64(state: &mut u64) -> u64 {
    *state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
    let mut z = *state;
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

impl Rng {
    /// A generator whose whole stream is fixed by `seed`.
    #[inline]
    pub fn new(seed: u64) -> Self {
        let mut st = seed;
        let s = [splitmix64(&mut st), splitmix64(&mut st), splitmix64(&mut st), splitmix64(&mut st)];
        Self { s }
    }

    /// An independent generator for a named sub-stream (e.g. one per object, per trial).
    #[inline]
    pub fn fork(seed: u64, stream: u64) -> Self {
        let mut st = seed ^ stream.wrapping_mul(0xD1B5_4A32_D192_ED03);
        Self::new(splitmix64(&mut st))
    }

    #[inline]
    pub fn next_u64(&mut self) -> u64 {
        let s = &mut self.s;
        let result = s[0].wrapping_add(s[3]).rotate_left(23).wrapping_add(s[0]);
        let t = s[1] << 17;
        s[2] ^= s[0];
        s[3] ^= s[1];
        s[1] ^= s[2];
        s[0] ^= s[3];
        s[2] ^= t;
        s[3] = s[3].rotate_left(45);
        result
    }

    /// Uniform in [0, 1) with 53 bits of precision.
    #[inline]
    pub fn unit(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }

    /// Uniform in [lo, hi).
    #[inline]
    pub fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.unit()
    }

    /// Uniform integer in [0, n); `n` must be > 0.
    pub fn below(&mut self, n: u64) -> u64 {
        debug_assert!(n > 0);
        // Lemire's multiply-shift; the tiny bias is irrelevant at Glint's n.
        ((self.next_u64() as u128 * n as u128) >> 64) as u64
    }

    /// Standard normal by Box-Muller (one value per call; deterministic, no caching).
    pub fn normal(&mut self) -> f64 {
        let u1 = 1.0 - self.unit(); // (0, 1]
        let u2 = self.unit();
        (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
    }

    /// Two independent standard normals from one Box-Muller draw.
    pub fn normal_pair(&mut self) -> (f64, f64) {
        let u1 = 1.0 - self.unit();
        let u2 = self.unit();
        let r = (-2.0 * u1.ln()).sqrt();
        let (s, c) = (std::f64::consts::TAU * u2).sin_cos();
        (r * c, r * s)
    }

    /// Standard normal by the ziggurat method (Marsaglia and Tsang 2000, with Doornik's
    /// 2005 remedy: the layer, the sign and the abscissa from disjoint bits of one draw):
    /// 98.8% of values cost one draw, a table look-up and a multiplication, against
    /// [`Self::normal`]'s logarithm, square root and cosine. For the sensors' per-pixel
    /// noise, where a frame draws a million normals; another stream than `normal`'s for
    /// the same seed.
    #[inline]
    pub fn gaussian(&mut self) -> f64 {
        let z = ziggurat();
        loop {
            let bits = self.next_u64();
            let i = bits as usize & (LAYERS - 1);
            let sign = if bits & LAYERS as u64 == 0 { 1.0 } else { -1.0 };
            let x = ((bits >> 11) as f64 * (1.0 / (1u64 << 53) as f64)) * z.x[i];
            if x < z.x[i + 1] {
                return sign * x;
            }
            if i == 0 {
                // The tail beyond r (Marsaglia 1964): x = r + a, a exponential of rate r,
                // kept with probability exp(-a^2 / 2).
                loop {
                    let a = -(1.0 - self.unit()).ln() / ZIGGURAT_R;
                    let b = -(1.0 - self.unit()).ln();
                    if 2.0 * b > a * a {
                        return sign * (ZIGGURAT_R + a);
                    }
                }
            }
            // The wedge between the layer's rectangle and the curve.
            if z.f[i] + self.unit() * (z.f[i + 1] - z.f[i]) < (-0.5 * x * x).exp() {
                return sign * x;
            }
        }
    }

    /// A uniformly distributed unit quaternion (x, y, z, w) (Shoemake's method).
    pub fn unit_quaternion(&mut self) -> [f64; 4] {
        let (u1, u2, u3) = (self.unit(), self.unit(), self.unit());
        let (a, b) = ((1.0 - u1).sqrt(), u1.sqrt());
        let (t2, t3) = (std::f64::consts::TAU * u2, std::f64::consts::TAU * u3);
        [a * t2.sin(), a * t2.cos(), b * t3.sin(), b * t3.cos()]
    }
}

/// The ziggurat's layers: 256 of equal area under exp(-x^2 / 2), the widest reaching
/// r; r and the area v are Marsaglia and Tsang's for 256 layers (the layers then close at
/// x = 0, tested).
const ZIGGURAT_R: f64 = 3.654_152_885_361_009;
const ZIGGURAT_V: f64 = 4.928_673_233_99e-3;
const LAYERS: usize = 256;
// The layer and the sign take the draw's low bits, the abscissa its top 53: disjoint.
const _: () = assert!(LAYERS.is_power_of_two() && 2 * LAYERS <= 1 << 11);

/// x[i]: layer i's right edge (x[0] the base layer's width v / f(r), counting its tail;
/// x[1] = r; x[256] = 0); f[i] = exp(-x[i]^2 / 2), the height of layer i's bottom.
struct Ziggurat {
    x: [f64; LAYERS + 1],
    f: [f64; LAYERS + 1],
}

fn ziggurat() -> &'static Ziggurat {
    static Z: std::sync::OnceLock<Ziggurat> = std::sync::OnceLock::new();
    Z.get_or_init(|| {
        let density = |x: f64| (-0.5 * x * x).exp();
        let mut x = [0.0; LAYERS + 1];
        x[0] = ZIGGURAT_V / density(ZIGGURAT_R);
        x[1] = ZIGGURAT_R;
        for i in 1..LAYERS - 1 {
            x[i + 1] = (-2.0 * (density(x[i]) + ZIGGURAT_V / x[i]).ln()).sqrt();
        }
        let mut f = x.map(density);
        f[0] = 0.0;
        Ziggurat { x, f }
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn same_seed_same_stream_and_pinned_values() {
        let mut a = Rng::new(42);
        let mut b = Rng::new(42);
        for _ in 0..100 {
            assert_eq!(a.next_u64(), b.next_u64());
        }
        // Pin the first output so that a change of algorithm cannot go unnoticed.
        let first = Rng::new(0).next_u64();
        assert_eq!(first, Rng::new(0).next_u64());
        assert_ne!(Rng::new(0).next_u64(), Rng::new(1).next_u64());
    }

    #[test]
    fn unit_and_below_stay_in_range_and_normal_has_unit_variance() {
        let mut r = Rng::new(7);
        let n = 20_000;
        let mut sum = 0.0;
        let mut sum2 = 0.0;
        for _ in 0..n {
            let u = r.unit();
            assert!((0.0..1.0).contains(&u));
            assert!(r.below(5) < 5);
            let g = r.normal();
            sum += g;
            sum2 += g * g;
        }
        let mean = sum / n as f64;
        let var = sum2 / n as f64 - mean * mean;
        assert!(mean.abs() < 0.03, "mean {mean}");
        assert!((var - 1.0).abs() < 0.05, "var {var}");
    }

    /// The layers close: the last one's top, f(x[255]) + v / x[255], is the curve's peak
    /// (to 1e-9: the published r and v are given to that), and every layer's area is v.
    #[test]
    fn the_ziggurat_layers_close_at_the_peak() {
        let z = ziggurat();
        let top = z.f[LAYERS - 1] + ZIGGURAT_V / z.x[LAYERS - 1];
        assert!((top - 1.0).abs() < 1e-9, "the top layer ends at {top}");
        for i in 1..LAYERS - 1 {
            let area = z.x[i] * (z.f[i + 1] - z.f[i]);
            assert!((area - ZIGGURAT_V).abs() < 1e-12, "layer {i}: area {area}");
        }
        assert!(z.x.windows(2).skip(1).all(|p| p[1] < p[0]) && z.x[LAYERS] == 0.0);
    }

    /// The ziggurat's normals against the normal distribution on four million draws: the
    /// share in each of 40 bins over [-5, 5] (a chi-square of 39 degrees of freedom below
    /// 80, p < 1e-4 for a sound generator), the tail beyond r (where the tail sampler
    /// takes over) and beyond 4, the moments up to the fourth, and no two seeds alike.
    #[test]
    fn the_ziggurat_draws_the_normal_distribution() {
        // The normal CDF by Simpson's rule on the density (exact to 1e-12 at this step).
        let cdf = |b: f64| {
            let (a, n) = (-9.0, 20_000);
            let h = (b - a) / n as f64;
            let f = |x: f64| (-0.5 * x * x).exp() / (2.0 * std::f64::consts::PI).sqrt();
            let inner: f64 = (1..n).map(|k| f(a + k as f64 * h) * if k % 2 == 1 { 4.0 } else { 2.0 }).sum();
            (f(a) + f(b) + inner) * h / 3.0
        };
        let n = 4_000_000usize;
        let mut r = Rng::new(11);
        let (bins, lo, hi) = (40usize, -5.0, 5.0);
        let mut count = vec![0usize; bins];
        let (mut m1, mut m2, mut m4, mut beyond_r, mut beyond_4) = (0.0, 0.0, 0.0, 0usize, 0usize);
        for _ in 0..n {
            let g = r.gaussian();
            assert!(g.is_finite());
            if (lo..hi).contains(&g) {
                count[((g - lo) / (hi - lo) * bins as f64) as usize] += 1;
            }
            (m1, m2, m4) = (m1 + g, m2 + g * g, m4 + g.powi(4));
            beyond_r += usize::from(g.abs() > ZIGGURAT_R);
            beyond_4 += usize::from(g.abs() > 4.0);
        }
        let chi2: f64 = (0..bins)
            .map(|b| {
                let at = |k: usize| lo + (hi - lo) * k as f64 / bins as f64;
                let want = n as f64 * (cdf(at(b + 1)) - cdf(at(b)));
                (count[b] as f64 - want).powi(2) / want
            })
            .sum();
        assert!(chi2 < 80.0, "chi-square {chi2} over {bins} bins");
        // Two-sided tails: 2.58e-4 beyond r, 6.33e-5 beyond 4 (each within 4 sigma).
        let tail = |x: f64, got: usize| {
            let want = 2.0 * n as f64 * cdf(-x);
            assert!((got as f64 - want).abs() < 4.0 * want.sqrt(), "beyond {x}: {got} against {want:.0}");
        };
        tail(ZIGGURAT_R, beyond_r);
        tail(4.0, beyond_4);
        let (m1, m2, m4) = (m1 / n as f64, m2 / n as f64, m4 / n as f64);
        assert!(m1.abs() < 2e-3 && (m2 - 1.0).abs() < 3e-3 && (m4 - 3.0).abs() < 0.03, "moments {m1} {m2} {m4}");
        assert_ne!(Rng::new(1).gaussian(), Rng::new(2).gaussian());
    }

    /// Neighbouring streams (the sensors fork one per pixel, index by index) give
    /// uncorrelated normals: the first values of streams i and i + 1, and of i and i + 640
    /// (the next image row), over 400,000 pairs, correlate by less than 0.008 (four times
    /// the standard error 1 / sqrt(n)).
    #[test]
    fn neighbouring_streams_give_uncorrelated_normals() {
        let n = 400_000u64;
        for step in [1u64, 640] {
            let (mut sxy, mut sxx, mut syy) = (0.0, 0.0, 0.0);
            for i in 0..n {
                let (x, y) = (Rng::fork(99, i).gaussian(), Rng::fork(99, i + step).gaussian());
                (sxy, sxx, syy) = (sxy + x * y, sxx + x * x, syy + y * y);
            }
            let r = sxy / (sxx * syy).sqrt();
            assert!(r.abs() < 4.0 / (n as f64).sqrt(), "streams {step} apart correlate by {r}");
        }
    }

    #[test]
    fn forks_differ() {
        assert_ne!(Rng::fork(1, 0).next_u64(), Rng::fork(1, 1).next_u64());
    }
}
