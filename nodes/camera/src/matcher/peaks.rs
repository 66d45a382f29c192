//! The per-pixel search for the best and second-best correlation peak as the disparity
//! sweeps its band, eight pixels at a time on SIMD lanes.

/// One row of the per-pixel peak search as d sweeps the band (see [`track_peaks`]).
pub(super) struct Tracks<'a> {
    /// The best peak: its score, its disparity index and its two neighbours' scores.
    pub(super) best_v: &'a mut [f32],
    pub(super) best_i: &'a mut [f32],
    pub(super) best_a: &'a mut [f32],
    pub(super) best_c: &'a mut [f32],
    /// The second-best peak's score.
    pub(super) second: &'a mut [f32],
}

/// Takes one disparity's scores into the peak search: `scores` are the row's scores at
/// d, d - 1 and d - 2; the score at d - 1 (index `prev_index`, exact in f32) is a peak
/// where it beats both neighbours; the best peak moves to it where it beats the best,
/// and the second best keeps the larger of the two it leaves. Eight pixels at a time
/// with lane selects (no branches but two that skip stores that would write back what
/// was read: no lane a peak, no lane a new best), the rest one by one with the same rule.
pub(super) fn track_peaks(scores: [&[f32]; 3], t: Tracks, prev_index: f32) {
    use wide::f32x8;
    let [sc, prev1, prev2] = scores;
    let n = sc.len();
    assert!(prev1.len() == n && prev2.len() == n && t.best_v.len() == n, "rows of one length");
    let lanes = n - n % 8;
    let load = |s: &[f32], i: usize| f32x8::from(&s[i..i + 8]);
    let store = |s: &mut [f32], i: usize, v: f32x8| s[i..i + 8].copy_from_slice(&v.to_array());
    let idx = f32x8::splat(prev_index);
    for i in (0..lanes).step_by(8) {
        let (c, s1, s2) = (load(sc, i), load(prev1, i), load(prev2, i));
        let peak = s1.simd_gt(s2) & s1.simd_ge(c);
        if !peak.any() {
            continue;
        }
        // A peak no higher than the second best changes nothing (the second best is never
        // above the best, so it is not a new best, and the larger of the two is the second
        // best): eight such lanes skip the stores.
        let sd = load(t.second, i);
        if !(peak & s1.simd_gt(sd)).any() {
            continue;
        }
        let bv = load(t.best_v, i);
        let top = peak & s1.simd_gt(bv);
        let beaten = top.select(bv, s1);
        store(t.second, i, peak.select(sd.max(beaten), sd));
        if top.any() {
            store(t.best_i, i, top.select(idx, load(t.best_i, i)));
            store(t.best_a, i, top.select(s2, load(t.best_a, i)));
            store(t.best_c, i, top.select(c, load(t.best_c, i)));
            store(t.best_v, i, top.select(s1, bv));
        }
    }
    for i in lanes..n {
        let (c, s1, s2) = (sc[i], prev1[i], prev2[i]);
        if s1 > s2 && s1 >= c {
            if s1 > t.best_v[i] {
                t.second[i] = t.second[i].max(t.best_v[i]);
                (t.best_v[i], t.best_i[i], t.best_a[i], t.best_c[i]) = (s1, prev_index, s2, c);
            } else {
                t.second[i] = t.second[i].max(s1);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The lanes (with their skips: no peak, no peak above the second best) keep what the
    /// one-by-one rule keeps, at every pixel: the best peak's score, index and
    /// neighbours and the second best, bit for bit, over sweeps of scores on an
    /// eighth-step grid (ties and plateaus) with unscored stretches (-inf).
    #[test]
    fn the_lanes_track_the_peaks_the_one_by_one_rule_tracks() {
        let mut r = glint_shared::rng::Rng::new(17);
        let n = 37;
        let sweeps = 80;
        let scores: Vec<Vec<f32>> = (0..sweeps)
            .map(|_| {
                (0..n)
                    .map(|_| if r.below(9) == 0 { f32::NEG_INFINITY } else { (r.below(17) as f32 - 8.0) / 8.0 })
                    .collect()
            })
            .collect();
        let fresh = || vec![f32::NEG_INFINITY; n];
        let (mut bv, mut bi, mut ba, mut bc, mut sd) = (fresh(), vec![0f32; n], fresh(), fresh(), fresh());
        let (mut rv, mut ri, mut ra, mut rc, mut rs) = (fresh(), vec![0f32; n], fresh(), fresh(), fresh());
        for d in 2..sweeps {
            let [c, s1, s2] = [&scores[d], &scores[d - 1], &scores[d - 2]];
            let tracks = Tracks { best_v: &mut bv, best_i: &mut bi, best_a: &mut ba, best_c: &mut bc, second: &mut sd };
            track_peaks([c, s1, s2], tracks, d as f32 - 1.0);
            for i in 0..n {
                if s1[i] > s2[i] && s1[i] >= c[i] {
                    if s1[i] > rv[i] {
                        rs[i] = rs[i].max(rv[i]);
                        (rv[i], ri[i], ra[i], rc[i]) = (s1[i], d as f32 - 1.0, s2[i], c[i]);
                    } else {
                        rs[i] = rs[i].max(s1[i]);
                    }
                }
            }
        }
        let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        for (name, a, b) in
            [("best", &bv, &rv), ("index", &bi, &ri), ("left", &ba, &ra), ("right", &bc, &rc), ("second", &sd, &rs)]
        {
            assert_eq!(bits(a), bits(b), "{name}");
        }
        assert!(sd.iter().filter(|v| v.is_finite()).count() > n / 2, "most pixels must have a second peak");
    }
}
