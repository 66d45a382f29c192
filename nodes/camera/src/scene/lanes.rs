//! Bounding-sphere tests eight at a time (issue 21): a ray's line against the spheres of
//! a run of items on SIMD lanes, by the very operations of [`super::sphere_hit`] in the
//! same order (IEEE arithmetic lane by lane, no fused steps), so a lane passes exactly
//! where the scalar test would. Casts read the set lanes in order and test each again
//! with their shrinking reach: a sphere out of reach at the first reach is out at any
//! shorter one, so the same items are cast in the same order as a loop over all of them.

use parry3d::math::Vector;
use wide::f32x8;

/// Runs of at most this many spheres are tested one by one.
const FEW: usize = 2;

/// The spheres (centre, radius) of a run of items, eight to a group of lanes; the lanes
/// past the last sphere hold NaN, which passes no comparison.
#[derive(Debug, Clone, Default)]
pub(super) struct SphereLanes {
    /// The spheres themselves: a run this short is tested one by one (the scalar test
    /// costs less than a group of lanes for one or two spheres: an isolated attempt's
    /// one object).
    few: Option<Vec<(Vector, f32)>>,
    x: Vec<f32x8>,
    y: Vec<f32x8>,
    z: Vec<f32x8>,
    r: Vec<f32x8>,
}

impl SphereLanes {
    pub(super) fn new(spheres: &[(Vector, f32)]) -> Self {
        let mut me = Self::default();
        if spheres.len() <= FEW {
            me.few = Some(spheres.to_vec());
            return me;
        }
        for chunk in spheres.chunks(8) {
            let lane = |f: &dyn Fn(&(Vector, f32)) -> f32| {
                let mut a = [f32::NAN; 8];
                for (v, s) in a.iter_mut().zip(chunk) {
                    *v = f(s);
                }
                f32x8::from(a)
            };
            me.x.push(lane(&|s| s.0.x));
            me.y.push(lane(&|s| s.0.y));
            me.z.push(lane(&|s| s.0.z));
            me.r.push(lane(&|s| s.1));
        }
        me
    }

    /// Calls `f` on the index (counted from the run's first) of each sphere the line
    /// o + t d, t up to `max_t`, may meet ([`super::sphere_hit`]), in order, until it
    /// returns true (then true).
    pub(super) fn any(&self, o: Vector, d: Vector, max_t: f32, mut f: impl FnMut(usize) -> bool) -> bool {
        if let Some(few) = &self.few {
            return (0..few.len()).any(|i| super::sphere_hit(few[i].0, few[i].1, o, d, max_t) && f(i));
        }
        let (ox, oy, oz) = (f32x8::splat(o.x), f32x8::splat(o.y), f32x8::splat(o.z));
        let (dx, dy, dz) = (f32x8::splat(d.x), f32x8::splat(d.y), f32x8::splat(d.z));
        let (zero, reach) = (f32x8::splat(0.0), f32x8::splat(max_t));
        self.each(f, |g| {
            let (cx, cy, cz) = (self.x[g] - ox, self.y[g] - oy, self.z[g] - oz);
            let r = self.r[g];
            let tc = cx * dx + cy * dy + cz * dz;
            let d2 = (cx * cx + cy * cy + cz * cz) - tc * tc;
            d2.simd_le(r * r) & (tc + r).simd_ge(zero) & (tc - r).simd_le(reach)
        })
    }

    /// As [`Self::any`] for the spheres that meet the cone from p along d of length
    /// `len` and `spread` ([`super::in_cone`], whose early exits are written here as the
    /// conditions to pass: false on NaN as its last comparison is then; past them
    /// tc + r >= 0, so its clamp is the minimum with `len`).
    pub(super) fn any_in_cone(
        &self,
        p: Vector,
        d: Vector,
        len: f32,
        spread: f32,
        mut f: impl FnMut(usize) -> bool,
    ) -> bool {
        if let Some(few) = &self.few {
            return (0..few.len()).any(|i| super::in_cone(p, d, len, spread, few[i].0, few[i].1) && f(i));
        }
        let (px, py, pz) = (f32x8::splat(p.x), f32x8::splat(p.y), f32x8::splat(p.z));
        let (dx, dy, dz) = (f32x8::splat(d.x), f32x8::splat(d.y), f32x8::splat(d.z));
        let (len, spread) = (f32x8::splat(len), f32x8::splat(spread));
        self.each(f, |g| {
            let (cx, cy, cz) = (self.x[g] - px, self.y[g] - py, self.z[g] - pz);
            let r = self.r[g];
            let tc = cx * dx + cy * dy + cz * dz;
            let reach = r + spread * (tc + r).min(len);
            let d2 = (cx * cx + cy * cy + cz * cz) - tc * tc;
            tc.simd_ge(-r) & (tc - r).simd_le(len) & d2.simd_le(reach * reach)
        })
    }

    /// Calls `f` on the index of each set lane of `pass` (a lane group's mask) over the
    /// groups in order, until it returns true.
    fn each(&self, mut f: impl FnMut(usize) -> bool, pass: impl Fn(usize) -> f32x8) -> bool {
        for g in 0..self.x.len() {
            let mut bits = pass(g).to_bitmask();
            while bits != 0 {
                if f(8 * g + bits.trailing_zeros() as usize) {
                    return true;
                }
                bits &= bits - 1;
            }
        }
        false
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glint_shared::rng::Rng;

    /// `n` spheres over the workspace, of radii from 5 mm to 30 cm.
    fn random_spheres(u: &mut impl FnMut(f64, f64) -> f32, n: usize) -> Vec<(Vector, f32)> {
        (0..n).map(|_| (Vector::new(u(-0.5, 0.5), u(-0.5, 0.5), u(0.0, 0.6)), u(0.005, 0.3))).collect()
    }

    /// The indices a lane test hands its callback, in order (a callback that never
    /// returns true cannot end the test with true).
    fn handed(test: impl FnOnce(&mut dyn FnMut(usize) -> bool) -> bool) -> Vec<usize> {
        let mut got = Vec::new();
        assert!(!test(&mut |i| {
            got.push(i);
            false
        }));
        got
    }

    /// On random rays and spheres (many grazing, reaches of every size), the lanes pass
    /// exactly the spheres the scalar test passes, in index order, for runs that fill
    /// their last group and runs that do not.
    #[test]
    fn the_lanes_pass_exactly_the_spheres_the_scalar_test_passes() {
        let mut rng = Rng::new(21);
        let mut u = |a: f64, b: f64| rng.uniform(a, b) as f32;
        let (mut passed, mut checked) = (0usize, 0usize);
        for n in [1usize, 2, 3, 7, 8, 9, 16, 23] {
            let spheres = random_spheres(&mut u, n);
            let lanes = SphereLanes::new(&spheres);
            for _ in 0..4000 {
                let o = Vector::new(u(-1.0, 1.0), u(-1.0, 1.0), u(0.0, 1.5));
                // Aim near a sphere's rim half the time: the grazing cases.
                let (c, r) = spheres[(u(0.0, n as f64) as usize).min(n - 1)];
                let aim =
                    c + Vector::new(u(-1.0, 1.0), u(-1.0, 1.0), u(-1.0, 1.0)).normalize_or_zero() * r * u(0.9, 1.1);
                let d = (aim - o).normalize_or(Vector::Z);
                let max_t = if u(0.0, 1.0) < 0.5 { f32::INFINITY } else { u(0.0, 2.0) };
                let want: Vec<usize> =
                    (0..n).filter(|&i| super::super::sphere_hit(spheres[i].0, spheres[i].1, o, d, max_t)).collect();
                let got = handed(|f| lanes.any(o, d, max_t, f));
                assert_eq!(got, want, "{n} spheres, ray {o:?} {d:?} to {max_t}");
                passed += got.len();
                checked += n;
            }
        }
        assert!(
            passed > checked / 10 && passed < checked * 9 / 10,
            "{passed} of {checked} passed: too few of both kinds"
        );
        // The first true ends it.
        let lanes = SphereLanes::new(&[(Vector::ZERO, 1.0), (Vector::ZERO, 1.0)]);
        let mut seen = 0;
        assert!(lanes.any(Vector::new(0.0, 0.0, -5.0), Vector::Z, 10.0, |_| {
            seen += 1;
            true
        }));
        assert_eq!(seen, 1);
    }

    /// The same for the cone test, with cones from points toward panels of every size
    /// and distance, grazing spheres included.
    #[test]
    fn the_lanes_pass_exactly_the_spheres_the_scalar_cone_test_passes() {
        let mut rng = Rng::new(22);
        let mut u = |a: f64, b: f64| rng.uniform(a, b) as f32;
        let (mut passed, mut checked) = (0usize, 0usize);
        for n in [1usize, 2, 3, 8, 13, 24] {
            let spheres = random_spheres(&mut u, n);
            let lanes = SphereLanes::new(&spheres);
            for _ in 0..4000 {
                let p = Vector::new(u(-0.6, 0.6), u(-0.6, 0.6), u(0.0, 0.3));
                let q = Vector::new(u(-1.0, 1.0), u(-1.0, 1.0), u(0.4, 2.5));
                let Some((d, len, spread)) = super::super::cone(p, q, u(0.0, 0.4)) else { continue };
                let want: Vec<usize> =
                    (0..n).filter(|&i| super::super::in_cone(p, d, len, spread, spheres[i].0, spheres[i].1)).collect();
                let got = handed(|f| lanes.any_in_cone(p, d, len, spread, f));
                assert_eq!(got, want, "{n} spheres, cone from {p:?} to {q:?}");
                passed += got.len();
                checked += n;
            }
        }
        assert!(
            passed > checked / 10 && passed < checked * 9 / 10,
            "{passed} of {checked} passed: too few of both kinds"
        );
    }
}
