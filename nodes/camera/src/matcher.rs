//! Depth from the IR image, as a PrimeSense-class chip computes it (`docs/sources.md` (The depth sensor)
//! §7): each pixel's window of the IR image is correlated (zero-mean normalised cross
//! correlation) with the reference pattern along the epipolar line (the image row),
//! the best integer disparity is refined by a parabola and quantised to 1/8 px, and
//! z = f b / d. A pixel has no depth (0) when its window holds too little pattern,
//! when its centre is unlit (the projector's shadow), when the best match is weak or
//! not unique, or when it belongs to a small island of consistent disparity.

use rayon::prelude::*;

use crate::pattern::DotPattern;

mod islands;
mod peaks;
mod window;

use islands::remove_islands;
use peaks::{Tracks, track_peaks};
use window::{box_stats, mean_sd, split};

/// The matcher's constants (calibrated on opaque scenes only, see `sensor.rs`).
#[derive(Debug, Clone, Copy)]
pub struct MatchParams {
    /// Correlation window side, px (odd).
    pub window: usize,
    /// Side of the window's centre that must itself be lit, px (odd).
    pub centre: usize,
    /// Shiftable windows: a pixel's score at a disparity is the best over the windows
    /// whose centre lies within this many px of it (each axis), so a pixel beside a
    /// depth edge is matched by a window wholly on its own surface (0 = centred only).
    pub shift: usize,
    /// Disparity search band, px.
    pub d_min: i32,
    pub d_max: i32,
    /// Least standard deviation of the window (and of its centre), 10-bit units.
    pub min_contrast: f32,
    /// Least peak correlation.
    pub min_ncc: f32,
    /// A second peak (2 px or more from the best) above this share of the best rejects.
    pub uniqueness: f32,
    /// Connected regions of consistent disparity smaller than this are removed, px.
    pub min_island_px: usize,
    /// Disparity quantisation, px.
    pub step_px: f32,
}

/// Why a pixel has no depth (the first test it failed, in the order the matcher applies
/// them), or `Matched` where it has depth.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Verdict {
    Matched,
    /// The image border: no whole window, or no correlation peak at all.
    Border,
    /// The best peak lies on the edge of the search band (the surface may lie beyond it).
    BandEdge,
    /// The window's contrast is below the floor (no pattern: shadow, dark or flat).
    Contrast,
    /// The window's 5 x 5 centre lacks contrast (the pattern is only at its rim).
    CentreContrast,
    /// The peak correlation is below the floor.
    Weak,
    /// A second peak comes too close to the best one.
    Ambiguous,
    /// Matched, but in a valid region too small to keep.
    Island,
}

impl Verdict {
    pub const ALL: [Verdict; 8] = [
        Verdict::Matched,
        Verdict::Border,
        Verdict::BandEdge,
        Verdict::Contrast,
        Verdict::CentreContrast,
        Verdict::Weak,
        Verdict::Ambiguous,
        Verdict::Island,
    ];
}

/// What the matcher found at each pixel.
#[derive(Debug, Clone)]
pub struct Matched {
    /// Disparity, px (0 = no depth).
    pub disparity: Vec<f32>,
    /// Peak correlation (0 where not computed).
    pub score: Vec<f32>,
    /// Why each pixel has depth or not.
    pub verdict: Vec<Verdict>,
}

/// The reference pattern as the matcher reads it, over the columns the search can reach
/// on the camera's rows: n times each window's mean and 1 / (sqrt(n) sigma) (0 where it
/// has no contrast). It never changes for a sensor, so it is made once.
#[derive(Debug, Clone)]
pub struct Reference {
    /// Projector column of the first stored column, and the stored width.
    u0: i32,
    width: usize,
    height: usize,
    img: Vec<f32>,
    n_mean: Vec<f32>,
    inv_sd: Vec<f32>,
}

impl Reference {
    /// The reference of `pattern` for a w x h image and the search of `p`.
    pub fn new(pattern: &DotPattern, w: usize, h: usize, p: &MatchParams) -> Self {
        let k = p.window;
        let r = (k / 2) as i32;
        let n = (k * k) as f32;
        let u0 = -(p.d_max + r + 2);
        let width = (w as i32 - p.d_min + r + 2 - u0) as usize;
        let img: Vec<f32> = (0..h)
            .flat_map(|y| (0..width).map(move |x| (x, y)))
            .map(|(x, y)| pattern.reference(x as i32 + u0, y as i32))
            .collect();
        let (sr, srr) = box_stats(&img, width, h, k);
        let stat: Vec<(f32, f32)> = sr.iter().zip(&srr).map(|(a, b)| mean_sd(*a, *b, n)).collect();
        let (mean, inv_sd) = split(&stat, n);
        Self { u0, width, height: h, img, n_mean: mean.iter().map(|m| m * n).collect(), inv_sd }
    }
}

/// Matches a w x h IR image against the reference (made for that size and `p`).
pub fn match_ir(ir: &[f32], w: usize, h: usize, reference: &Reference, p: &MatchParams) -> Matched {
    let k = p.window;
    let r = (k / 2) as i32;
    let n = (k * k) as f32;
    assert!(
        reference.height == h && reference.width == (w as i32 - p.d_min + r + 2 - reference.u0) as usize,
        "the reference was made for another image size or search band"
    );
    let ((si, sii), (ci, cii)) = rayon::join(|| box_stats(ir, w, h, k), || box_stats(ir, w, h, p.centre));
    let (ru0, rw) = (reference.u0, reference.width);
    let (refimg, nmu_r, inv_r) = (&reference.img, &reference.n_mean, &reference.inv_sd);
    let istat: Vec<(f32, f32)> = si.par_iter().zip(&sii).map(|(a, b)| mean_sd(*a, *b, n)).collect();
    let nd = (p.d_max - p.d_min + 1) as usize;
    let (mu_i, inv_i) = split(&istat, n);
    const BAND: usize = 40;
    let bands: Vec<(Vec<f32>, Vec<f32>, Vec<Verdict>)> = (0..h.div_ceil(BAND))
        .into_par_iter()
        .map(|b| {
            let (y0, y1) = (b * BAND, ((b + 1) * BAND).min(h));
            let rows = y1 - y0;
            // Scores are needed `shift` rows beyond the band, window sums r rows more.
            let s = p.shift;
            let (e0, e1) = (y0 as i32 - s as i32, y1 as i32 + s as i32);
            let ne = (e1 - e0) as usize;
            let ra = e0 - r;
            // The window sums of I(x) R(x - d) at one score row: down the window's rows
            // (`vsum`, slid one row at a time), then along the row ([`window_scores`]),
            // so every inner loop runs on SIMD lanes.
            let mut vsum = vec![0f32; w];
            // The scores at d, d - 1 and d - 2 in turn (index d mod 3), and with
            // shiftable windows the rows the peak search takes from them likewise: the
            // search reads the last two where they were written.
            let fresh = |n: usize| [0; 3].map(|_| vec![f32::NEG_INFINITY; n]);
            let mut scores = fresh(ne * w);
            let mut feds = fresh(if s > 0 { rows * w } else { 0 });
            let mut wide = vec![f32::NEG_INFINITY; if s > 0 { ne * w } else { 0 }];
            // Per pixel, as d sweeps the band: the best peak (value, index, its
            // neighbours) and the second-best peak.
            let mut best_v = vec![f32::NEG_INFINITY; rows * w];
            let mut best_i = vec![0f32; rows * w];
            let mut best_a = vec![0f32; rows * w];
            let mut best_c = vec![0f32; rows * w];
            let mut second = vec![f32::NEG_INFINITY; rows * w];
            let (xa, xb) = (r as usize, w - r as usize);
            let inner = xb - xa;
            // Row yy of the image and of the reference at `off` (None off the image).
            let rows_at = |yy: i32, off: usize| {
                (yy >= 0 && yy < h as i32).then(|| {
                    let yy = yy as usize;
                    (&ir[yy * w..(yy + 1) * w], &refimg[yy * rw + off..yy * rw + off + w])
                })
            };
            for (di, d) in (p.d_min..=p.d_max + 1).enumerate() {
                let (now, last, before) = (di % 3, (di + 2) % 3, (di + 1) % 3);
                let score = &mut scores[now];
                let beyond = d > p.d_max;
                let off = (-d.min(p.d_max) - ru0) as usize;
                if !beyond {
                    vsum.fill(0.0);
                    for yy in ra..ra + k as i32 {
                        if let Some((a, b)) = rows_at(yy, off) {
                            for ((v, x), y) in vsum.iter_mut().zip(a).zip(b) {
                                *v += x * y;
                            }
                        }
                    }
                }
                // Every window's score at this disparity, on the band's rows and `shift`
                // rows either side (-inf where no whole window fits or beyond the band).
                for e in 0..ne {
                    let yy = e0 + e as i32;
                    let out = &mut score[e * w..(e + 1) * w];
                    if beyond || yy < r || yy >= h as i32 - r {
                        out.fill(f32::NEG_INFINITY);
                    } else {
                        let y = yy as usize;
                        let (mi, ii) = (&mu_i[y * w..(y + 1) * w], &inv_i[y * w..(y + 1) * w]);
                        let (nm, ir_) =
                            (&nmu_r[y * rw + off..y * rw + off + w], &inv_r[y * rw + off..y * rw + off + w]);
                        window_scores(
                            &vsum[..inner + k - 1],
                            k,
                            [&nm[xa..xb], &mi[xa..xb], &ii[xa..xb], &ir_[xa..xb]],
                            &mut out[xa..xb],
                        );
                    }
                    // Slide the window down a row: row ra + e leaves, ra + e + k enters.
                    if !beyond && e + 1 < ne {
                        let (top, bottom) = (ra + e as i32, ra + (e + k) as i32);
                        match (rows_at(top, off), rows_at(bottom, off)) {
                            (Some((a0, b0)), Some((a1, b1))) => {
                                let old = a0.iter().zip(b0);
                                for ((v, (x0, y0)), (x1, y1)) in vsum.iter_mut().zip(old).zip(a1.iter().zip(b1)) {
                                    *v += x1 * y1 - x0 * y0;
                                }
                            }
                            (Some((a0, b0)), None) => {
                                for ((v, x0), y0) in vsum.iter_mut().zip(a0).zip(b0) {
                                    *v -= x0 * y0;
                                }
                            }
                            (None, Some((a1, b1))) => {
                                for ((v, x1), y1) in vsum.iter_mut().zip(a1).zip(b1) {
                                    *v += x1 * y1;
                                }
                            }
                            (None, None) => {}
                        }
                    }
                }
                // Shiftable windows: the best score within `shift` px along x, then y.
                if s > 0 {
                    wide.copy_from_slice(score);
                    for e in 0..ne {
                        let (src, dst) = (&score[e * w..(e + 1) * w], &mut wide[e * w..(e + 1) * w]);
                        for o in 1..=s {
                            for (d_, v) in dst[..w - o].iter_mut().zip(&src[o..]) {
                                *d_ = d_.max(*v);
                            }
                            for (d_, v) in dst[o..].iter_mut().zip(&src[..w - o]) {
                                *d_ = d_.max(*v);
                            }
                        }
                    }
                }
                let valid = |y: usize| (y as i32) >= r && (y as i32) < h as i32 - r;
                if s > 0 {
                    // Band row j is score row j + s; its shifts are rows j .. j + 2s.
                    for j in (0..rows).filter(|j| valid(y0 + j)) {
                        let srow = &mut feds[now][j * w..(j + 1) * w];
                        srow.copy_from_slice(&wide[(j + s) * w..(j + s + 1) * w]);
                        for e in (j..=j + 2 * s).filter(|e| *e != j + s) {
                            for (d_, v) in srow.iter_mut().zip(&wide[e * w..(e + 1) * w]) {
                                *d_ = d_.max(*v);
                            }
                        }
                    }
                }
                let fed = if s > 0 { &feds } else { &scores };
                for j in (0..rows).filter(|j| valid(y0 + j)) {
                    let at = j * w + xa..j * w + xb;
                    track_peaks(
                        [&fed[now][at.clone()], &fed[last][at.clone()], &fed[before][at.clone()]],
                        Tracks {
                            best_v: &mut best_v[at.clone()],
                            best_i: &mut best_i[at.clone()],
                            best_a: &mut best_a[at.clone()],
                            best_c: &mut best_c[at.clone()],
                            second: &mut second[at],
                        },
                        (di as f32) - 1.0,
                    );
                }
            }
            // Decide every pixel of the band.
            let mut disp = vec![0f32; rows * w];
            let mut best_s = vec![0f32; rows * w];
            let mut verdict = vec![Verdict::Border; rows * w];
            for y in y0..y1 {
                for x in 0..w {
                    let i = y * w + x;
                    let li = i - y0 * w;
                    let (s1, bi, a, c) = (best_v[li], best_i[li], best_a[li], best_c[li]);
                    if !s1.is_finite() {
                        continue;
                    }
                    best_s[li] = s1;
                    let b = bi as usize;
                    let sd_i = istat[i].1;
                    let (_, sd_c) = mean_sd(ci[i], cii[i], (p.centre * p.centre) as f32);
                    // A peak on the edge of the band is not a peak; nor a weak, unlit or
                    // ambiguous one.
                    let v = if b == 0 || b + 1 >= nd || !a.is_finite() || !c.is_finite() {
                        Verdict::BandEdge
                    } else if sd_i < p.min_contrast {
                        Verdict::Contrast
                    } else if sd_c.is_nan() || sd_c < p.min_contrast {
                        Verdict::CentreContrast
                    } else if s1 < p.min_ncc {
                        Verdict::Weak
                    } else if second[li] > p.uniqueness * s1 {
                        Verdict::Ambiguous
                    } else {
                        Verdict::Matched
                    };
                    verdict[li] = v;
                    if v != Verdict::Matched {
                        continue;
                    }
                    let den = a - 2.0 * s1 + c;
                    let delta = if den < 0.0 { (0.5 * (a - c) / den).clamp(-0.5, 0.5) } else { 0.0 };
                    let dv = (p.d_min + b as i32) as f32 + delta;
                    disp[li] = crate::floors::round_f32(dv / p.step_px) * p.step_px;
                }
            }
            (disp, best_s, verdict)
        })
        .collect();
    let mut disparity = Vec::with_capacity(w * h);
    let mut score = Vec::with_capacity(w * h);
    let mut verdict = Vec::with_capacity(w * h);
    for (d, s, v) in bands {
        disparity.extend(d);
        score.extend(s);
        verdict.extend(v);
    }
    remove_islands(&mut disparity, w, h, p.min_island_px);
    for (v, d) in verdict.iter_mut().zip(&disparity) {
        if *v == Verdict::Matched && *d <= 0.0 {
            *v = Verdict::Island;
        }
    }
    Matched { disparity, score, verdict }
}

/// One row's scores at one disparity: out[i] = (c - nmu_R mu_I) inv_I inv_R with c the
/// window sum vsum[i] + vsum[i + 1] + ... + vsum[i + k - 1], added in that order (as k
/// shifted passes over the row add them), eight outputs at a time on SIMD lanes kept in
/// registers through the k adds and the factors, the rest one by one in the same order:
/// the same bits. `terms`: nmu_R, mu_I, inv_I and inv_R of the outputs' columns.
fn window_scores(vsum: &[f32], k: usize, terms: [&[f32]; 4], out: &mut [f32]) {
    use wide::f32x8;
    let n = out.len();
    let [nm, mi, ii, ir] = terms;
    assert!(vsum.len() + 1 >= n + k && [nm, mi, ii, ir].iter().all(|t| t.len() == n), "rows of one length");
    let load = |s: &[f32], i: usize| f32x8::from(&s[i..i + 8]);
    let lanes = n - n % 8;
    for i in (0..lanes).step_by(8) {
        let mut c = load(vsum, i);
        for j in 1..k {
            c += load(vsum, i + j);
        }
        let v = (c - load(nm, i) * load(mi, i)) * load(ii, i) * load(ir, i);
        out[i..i + 8].copy_from_slice(&v.to_array());
    }
    for i in lanes..n {
        let mut c = vsum[i];
        for v in &vsum[i + 1..i + k] {
            c += v;
        }
        out[i] = (c - nm[i] * mi[i]) * ii[i] * ir[i];
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The fused window scores are the k shifted passes' bit for bit (the passes as they
    /// were first written), on random rows of every length modulo the lanes and windows
    /// of 1 to 11.
    #[test]
    fn the_fused_window_scores_are_the_shifted_passes_bit_for_bit() {
        let mut r = glint_shared::rng::Rng::new(5);
        let mut u = |a: f64, b: f64| r.uniform(a, b) as f32;
        for k in [1usize, 3, 5, 9, 11] {
            for n in [1usize, 7, 8, 9, 16, 17, 631] {
                let vsum: Vec<f32> = (0..n + k - 1).map(|_| u(-4e5, 4e5)).collect();
                let t: Vec<Vec<f32>> = (0..4).map(|_| (0..n).map(|_| u(-300.0, 300.0)).collect()).collect();
                let mut hbox = vsum[..n].to_vec();
                for j in 1..k {
                    for (o, v) in hbox.iter_mut().zip(&vsum[j..j + n]) {
                        *o += v;
                    }
                }
                let want: Vec<u32> =
                    (0..n).map(|i| ((hbox[i] - t[0][i] * t[1][i]) * t[2][i] * t[3][i]).to_bits()).collect();
                let mut out = vec![0f32; n];
                window_scores(&vsum, k, [&t[0], &t[1], &t[2], &t[3]], &mut out);
                assert_eq!(out.iter().map(|v| v.to_bits()).collect::<Vec<_>>(), want, "window {k}, {n} outputs");
            }
        }
    }

    fn params() -> MatchParams {
        MatchParams {
            window: 9,
            centre: 5,
            shift: 0,
            d_min: 40,
            d_max: 70,
            min_contrast: 5.0,
            min_ncc: 0.5,
            uniqueness: 0.95,
            min_island_px: 20,
            step_px: 0.125,
        }
    }

    #[test]
    fn a_shifted_pattern_is_matched_at_its_shift_to_an_eighth_of_a_pixel() {
        let (w, h) = (160, 60);
        let pat = DotPattern::new(-100, -10, 300, 90, 3.0, 0.6);
        for shift in [50.0f64, 55.375, 61.625] {
            let ir: Vec<f32> = (0..h)
                .flat_map(|y| (0..w).map(move |x| (x, y)))
                .map(|(x, y)| 400.0 * pat.at(x as f64 - shift, y as f64))
                .collect();
            let m = match_ir(&ir, w, h, &Reference::new(&pat, w, h, &params()), &params());
            let inner: Vec<f32> =
                (10..h - 10).flat_map(|y| (10..w - 10).map(move |x| y * w + x)).map(|i| m.disparity[i]).collect();
            let valid = inner.iter().filter(|d| **d > 0.0).count();
            assert!(valid as f64 > 0.98 * inner.len() as f64, "shift {shift}: {valid} of {}", inner.len());
            let mut errs: Vec<f64> = inner.iter().filter(|d| **d > 0.0).map(|d| (*d as f64 - shift).abs()).collect();
            errs.sort_by(f64::total_cmp);
            assert!(errs[errs.len() / 2] <= 0.125, "shift {shift}: median error {}", errs[errs.len() / 2]);
            assert!(inner.iter().all(|d| (d * 8.0).fract() == 0.0), "disparities are whole eighths");
        }
    }

    #[test]
    fn a_dark_image_or_a_flat_one_has_no_depth() {
        let (w, h) = (120, 40);
        let pat = DotPattern::new(-100, -10, 260, 70, 3.0, 0.6);
        for ir in [vec![0.0f32; w * h], vec![300.0f32; w * h]] {
            let m = match_ir(&ir, w, h, &Reference::new(&pat, w, h, &params()), &params());
            assert!(m.disparity.iter().all(|d| *d == 0.0));
            // Each pixel says why: the border, or no contrast in its window.
            let (x, y) = (w / 2, h / 2);
            assert_eq!(m.verdict[0], Verdict::Border);
            assert!(
                matches!(m.verdict[y * w + x], Verdict::Contrast | Verdict::BandEdge),
                "{:?}",
                m.verdict[y * w + x]
            );
        }
    }

    /// A 160 x 60 IR image: the left half at disparity 50, the right half at 58.
    fn depth_step() -> (usize, usize, DotPattern, Vec<f32>) {
        let (w, h) = (160, 60);
        let pat = DotPattern::new(-100, -10, 300, 90, 3.0, 0.6);
        let ir: Vec<f32> = (0..h)
            .flat_map(|y| (0..w).map(move |x| (x, y)))
            .map(|(x, y)| 400.0 * pat.at(x as f64 - if x < 80 { 50.0 } else { 58.0 }, y as f64))
            .collect();
        (w, h, pat, ir)
    }

    #[test]
    fn a_depth_step_gives_every_pixel_a_verdict_and_no_depth_in_between() {
        // Windows straddling the step correlate with either depth over part of it only.
        let (w, h, pat, ir) = depth_step();
        let m = match_ir(&ir, w, h, &Reference::new(&pat, w, h, &params()), &params());
        let row = 30 * w;
        assert_eq!(m.verdict[row + 40], Verdict::Matched);
        assert_eq!(m.verdict[row + 120], Verdict::Matched);
        // The pixels right at the step fail a test, and say which one; never Matched with
        // a disparity between the two.
        for x in 79..=80 {
            let (v, d) = (m.verdict[row + x], m.disparity[row + x]);
            assert!(v != Verdict::Matched || (d - 50.0).abs() < 0.5 || (d - 58.0).abs() < 0.5, "x {x}: {v:?} {d}");
        }
        assert!(m.verdict.iter().zip(&m.disparity).all(|(v, d)| (*v == Verdict::Matched) == (*d > 0.0)));
    }

    #[test]
    fn shiftable_windows_match_the_pixels_beside_a_depth_step_on_their_own_side() {
        // The same step as above: centred windows lose the pixels whose window straddles
        // it; windows shifted up to 4 px keep them, each at its own side's disparity.
        let (w, h, pat, ir) = depth_step();
        let near_step = |shift: usize| {
            let p = MatchParams { shift, min_ncc: 0.8, ..params() };
            let m = match_ir(&ir, w, h, &Reference::new(&pat, w, h, &p), &p);
            let mut right = 0;
            for y in 10..h - 10 {
                for x in 74..86 {
                    let d = m.disparity[y * w + x];
                    let own = if x < 80 { 50.0 } else { 58.0 };
                    if d > 0.0 {
                        assert!((d - own).abs() <= 0.5, "shift {shift}: ({x}, {y}) at {d}, its side is {own}");
                        right += 1;
                    }
                }
            }
            right as f64 / (12 * (h - 20)) as f64
        };
        let (centred, shifted) = (near_step(0), near_step(4));
        // At the step itself a pixel's two sides score alike (ambiguous): about one
        // column in twelve.
        assert!(centred < 0.7 && shifted > 0.85, "centred {centred}, shifted {shifted}");
    }

    #[test]
    fn small_islands_are_removed_and_large_regions_kept() {
        let (w, h) = (20, 20);
        let mut d = vec![0f32; w * h];
        for y in 0..3 {
            for x in 0..3 {
                d[y * w + x] = 50.0;
            }
        }
        for y in 10..20 {
            for x in 10..20 {
                d[y * w + x] = 60.0;
            }
        }
        remove_islands(&mut d, w, h, 20);
        assert_eq!(d[0], 0.0, "a 9-pixel island goes");
        assert_eq!(d[15 * w + 15], 60.0, "a 100-pixel region stays");
    }
}
