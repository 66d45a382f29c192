//! `floor` and the fractional part without library calls: on a baseline x86-64 build (no
//! SSE4.1) `f32::floor` and `rem_euclid` call libm's `floorf` and `fmodf`, which the
//! frame's value noise (every table pixel, several octaves) and photon lookups make
//! millions of times. Both give the library's bits (tested).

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
}
