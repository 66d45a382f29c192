//! The per-pixel search for the best and second-best correlation peak as the disparity
//! sweeps its band, eight pixels at a time on SIMD lanes.

/// One row of the per-pixel peak search as d sweeps the band (see [`track_peaks`]).
pub(super) struct Tracks<'a> {
    /// The scores at d - 1 and d - 2.
    pub(super) prev1: &'a mut [f32],
    pub(super) prev2: &'a mut [f32],
    /// The best peak: its score, its disparity index and its two neighbours' scores.
    pub(super) best_v: &'a mut [f32],
    pub(super) best_i: &'a mut [f32],
    pub(super) best_a: &'a mut [f32],
    pub(super) best_c: &'a mut [f32],
    /// The second-best peak's score.
    pub(super) second: &'a mut [f32],
}

/// Takes one disparity's scores `sc` into the peak search: the score at d - 1 (index
/// `prev_index`, exact in f32) is a peak where it beats both neighbours; the best peak
/// moves to it where it beats the best, and the second best keeps the larger of the
/// two it leaves. Eight pixels at a time with lane selects (no branches), the rest one
/// by one with the same rule.
pub(super) fn track_peaks(sc: &[f32], t: Tracks, prev_index: f32) {
    use wide::f32x8;
    let n = sc.len();
    let lanes = n - n % 8;
    let load = |s: &[f32], i: usize| f32x8::from(&s[i..i + 8]);
    let store = |s: &mut [f32], i: usize, v: f32x8| s[i..i + 8].copy_from_slice(&v.to_array());
    let idx = f32x8::splat(prev_index);
    for i in (0..lanes).step_by(8) {
        let (c, s1, s2, bv) = (load(sc, i), load(t.prev1, i), load(t.prev2, i), load(t.best_v, i));
        let peak = s1.simd_gt(s2) & s1.simd_ge(c);
        let top = peak & s1.simd_gt(bv);
        let beaten = top.select(bv, s1);
        let sd = load(t.second, i);
        store(t.second, i, peak.select(sd.max(beaten), sd));
        store(t.best_i, i, top.select(idx, load(t.best_i, i)));
        store(t.best_a, i, top.select(s2, load(t.best_a, i)));
        store(t.best_c, i, top.select(c, load(t.best_c, i)));
        store(t.best_v, i, top.select(s1, bv));
        store(t.prev2, i, s1);
        store(t.prev1, i, c);
    }
    #[allow(clippy::needless_range_loop)] // seven parallel arrays, one index
    for i in lanes..n {
        let (c, s1, s2) = (sc[i], t.prev1[i], t.prev2[i]);
        if s1 > s2 && s1 >= c {
            if s1 > t.best_v[i] {
                t.second[i] = t.second[i].max(t.best_v[i]);
                (t.best_v[i], t.best_i[i], t.best_a[i], t.best_c[i]) = (s1, prev_index, s2, c);
            } else {
                t.second[i] = t.second[i].max(s1);
            }
        }
        t.prev2[i] = s1;
        t.prev1[i] = c;
    }
}
