//! `floor` and the fractional part without library calls: on a baseline x86-64 build (no
//! SSE4.1) `f32::floor` and `rem_euclid` call libm's `floorf` and `fmodf`, which the
//! frame's value noise (every table pixel, several octaves) and photon lookups make
//! millions of times; `round` likewise calls `roundf` and `round`, which quantising every
//! IR pixel and every colour sample makes. All give the library's bits (tested).

/// `x.floor() as i32`, bit for bit, without the library call that `floor` is on a
/// baseline x86-64 build (no SSE4.1): truncation, one down for negative non-integers.
/// The conversions saturate alike, and NaN gives 0 either way.
#[inline]
pub fn floor_i32(x: f32) -> i32 {
    let t = x as i32;
    if (t as f32) > x { t.saturating_sub(1) } else { t }
}

/// `x.rem_euclid(1.0)`, bit for bit, without the library's `fmod`: below 2^23 in size
/// (where every f32 of the result's range is exact) x - floor(x) rounds the same exact
/// value once (a zero takes x's sign, as `fmod`'s does); beyond it, the library's.
#[inline]
pub fn fract_euclid(x: f32) -> f32 {
    if x.abs() < 8_388_608.0 {
        let r = x - floor_i32(x) as f32;
        if r == 0.0 { 0.0f32.copysign(x) } else { r }
    } else {
        x.rem_euclid(1.0)
    }
}

/// `x.round() as u32`, bit for bit, without the library's `roundf`: truncation (which
/// saturates, NaN and negatives to 0, as the cast of the rounded value does), one up
/// where the dropped fraction is a half or more (below 2^23 it is exact, x - trunc(x)
/// being an f32; beyond, x is an integer and the fraction 0, or past u32's range).
#[inline]
pub fn round_u32(x: f32) -> u32 {
    let t = x as u32;
    if x - t as f32 >= 0.5 { t.saturating_add(1) } else { t }
}

/// `x.round()`, bit for bit: [`round_u32`] where x is positive and below 2^31 (there the
/// rounded value is an integer an f32 holds exactly), the library's `roundf` elsewhere
/// (zeros, negatives, NaN, the rest: rare where it is called).
#[inline]
pub fn round_f32(x: f32) -> f32 {
    if x > 0.0 && x < 2_147_483_648.0 { round_u32(x) as f32 } else { x.round() }
}

/// [`round_u32`] of an f64: `x.round() as u32`, bit for bit, without the library's
/// `round` (the same argument below 2^52).
#[inline]
pub fn round_u32_f64(x: f64) -> u32 {
    let t = x as u32;
    if x - t as f64 >= 0.5 { t.saturating_add(1) } else { t }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The library-free floor and fractional part are the library's, bit for bit: at
    /// the edges (integers, halves, signed zeros, the smallest magnitudes, 2^23 and
    /// 2^31 either side, infinities, NaN) and on two million random bit patterns.
    #[test]
    fn floor_and_fractional_part_are_the_librarys_bit_for_bit() {
        let mut xs: Vec<f32> = vec![
            0.0,
            -0.0,
            0.5,
            -0.5,
            1.0,
            -1.0,
            f32::MIN_POSITIVE,
            -f32::MIN_POSITIVE,
            1e-45,
            -1e-45,
            -1e-8,
            8_388_607.5,
            -8_388_607.5,
            8_388_608.0,
            -8_388_609.0,
            2_147_483_520.0,
            -2_147_483_648.0,
            -2_147_483_904.0,
            3e9,
            -3e9,
            f32::MAX,
            f32::MIN,
            f32::INFINITY,
            f32::NEG_INFINITY,
            f32::NAN,
        ];
        let mut r = glint_shared::rng::Rng::new(11);
        xs.extend((0..2_000_000).map(|_| f32::from_bits(r.next_u64() as u32)));
        xs.extend((0..200_000).map(|_| r.uniform(-5000.0, 5000.0) as f32));
        for x in xs {
            assert_eq!(floor_i32(x), x.floor() as i32, "floor of {x:e}");
            let (a, b) = (fract_euclid(x), x.rem_euclid(1.0));
            assert!(a.to_bits() == b.to_bits() || (a.is_nan() && b.is_nan()), "{x:e}: {a:e} against {b:e}");
        }
    }

    /// The library-free roundings are the library's rounding cast to u32, bit for bit:
    /// at the edges (halves and the floats either side of them, 0.5 less half an ulp,
    /// signed zeros, negatives, 2^23 and 2^52, u32's end, infinities, NaN) and on two
    /// million random bit patterns of each width and values over the quantisers' ranges.
    #[test]
    fn rounding_is_the_librarys_bit_for_bit() {
        let mut xs: Vec<f64> = vec![
            0.0,
            -0.0,
            0.5,
            -0.5,
            1.5,
            2.5,
            0.49999999999999994,
            0.4999999701976776,
            1022.5,
            1023.5,
            4094.5,
            -0.7,
            8_388_607.5,
            8_388_608.5,
            4_503_599_627_370_495.5,
            4_294_967_295.0,
            4_294_967_295.4,
            4_294_967_295.5,
            4_294_967_296.0,
            1e300,
            f64::MIN_POSITIVE,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NAN,
        ];
        for k in 0..4096 {
            let h = k as f64 + 0.5;
            xs.extend([h, h.next_up(), h.next_down(), (h as f32).next_up() as f64, (h as f32).next_down() as f64]);
        }
        let mut r = glint_shared::rng::Rng::new(12);
        xs.extend((0..2_000_000).map(|_| f64::from_bits(r.next_u64())));
        xs.extend((0..2_000_000).map(|_| f32::from_bits(r.next_u64() as u32) as f64));
        xs.extend((0..500_000).map(|_| r.uniform(-10.0, 5000.0)));
        for x in xs {
            assert_eq!(round_u32_f64(x), x.round() as u32, "round of {x:e}");
            let y = x as f32;
            assert_eq!(round_u32(y), y.round() as u32, "round of {y:e} (f32)");
            assert_eq!(round_f32(y).to_bits(), y.round().to_bits(), "round of {y:e} (as f32)");
        }
    }
}
