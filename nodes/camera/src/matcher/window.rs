//! Window statistics of an image: box sums of x and x^2 by running sums, and the mean,
//! standard deviation and NCC factors they give.

/// Window sums of x and x^2 (side k) at every pixel of a w x h image; pixels whose
/// window leaves the image get none (NaN). Running sums in f64, along each row, then down
/// each column: the columns' sums advance a row at a time over every column together
/// (the same additions in the same order as one column at a time, in cache order).
pub(super) fn box_stats(img: &[f32], w: usize, h: usize, k: usize) -> (Vec<f32>, Vec<f32>) {
    use rayon::prelude::*;
    let r = k / 2;
    let mut sx = vec![f32::NAN; w * h];
    let mut sxx = vec![f32::NAN; w * h];
    if w == 0 || h == 0 {
        return (sx, sxx);
    }
    // Horizontal running sums (each row on its own), then vertical.
    let mut hs = vec![0f64; w * h];
    let mut hss = vec![0f64; w * h];
    hs.par_chunks_mut(w).zip(hss.par_chunks_mut(w)).zip(img.par_chunks(w)).for_each(|((hs, hss), row)| {
        let (mut a, mut b) = (0f64, 0f64);
        for x in 0..w {
            let v = row[x] as f64;
            a += v;
            b += v * v;
            if x >= k {
                let o = row[x - k] as f64;
                a -= o;
                b -= o * o;
            }
            if x + 1 >= k {
                hs[x - r] = a;
                hss[x - r] = b;
            }
        }
    });
    let cols = r..w.saturating_sub(r);
    let (mut a, mut b) = (vec![0f64; w], vec![0f64; w]);
    for y in 0..h {
        let (row, row2) = (&hs[y * w..(y + 1) * w], &hss[y * w..(y + 1) * w]);
        for x in cols.clone() {
            a[x] += row[x];
            b[x] += row2[x];
        }
        if y >= k {
            let (old, old2) = (&hs[(y - k) * w..(y - k + 1) * w], &hss[(y - k) * w..(y - k + 1) * w]);
            for x in cols.clone() {
                a[x] -= old[x];
                b[x] -= old2[x];
            }
        }
        if y + 1 >= k {
            let at = (y - r) * w;
            for x in cols.clone() {
                sx[at + x] = a[x] as f32;
                sxx[at + x] = b[x] as f32;
            }
        }
    }
    (sx, sxx)
}

/// Mean and standard deviation from window sums over n pixels.
pub(super) fn mean_sd(s: f32, ss: f32, n: f32) -> (f32, f32) {
    let m = s / n;
    (m, (ss / n - m * m).max(0.0).sqrt())
}

/// Per window: its mean and 1 / (sqrt(n) sigma) (0, 0 where it has no contrast or leaves
/// the image), so that NCC = (sum - n mu_I mu_R) inv_I inv_R costs two multiplications.
pub(super) fn split(st: &[(f32, f32)], n: f32) -> (Vec<f32>, Vec<f32>) {
    use rayon::prelude::*;
    st.par_iter()
        .map(|(m, sd)| if m.is_nan() || *sd <= 1e-6 { (0.0, 0.0) } else { (*m, 1.0 / (n.sqrt() * sd)) })
        .unzip()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The sums a column at a time, as they were first written: what the row-ordered
    /// pass must give bit for bit.
    fn box_stats_by_columns(img: &[f32], w: usize, h: usize, k: usize) -> (Vec<f32>, Vec<f32>) {
        let r = k / 2;
        let (mut sx, mut sxx) = (vec![f32::NAN; w * h], vec![f32::NAN; w * h]);
        let (mut hs, mut hss) = (vec![0f64; w * h], vec![0f64; w * h]);
        for y in 0..h {
            let (mut a, mut b) = (0f64, 0f64);
            for x in 0..w {
                let v = img[y * w + x] as f64;
                (a, b) = (a + v, b + v * v);
                if x >= k {
                    let o = img[y * w + x - k] as f64;
                    (a, b) = (a - o, b - o * o);
                }
                if x + 1 >= k {
                    (hs[y * w + x - r], hss[y * w + x - r]) = (a, b);
                }
            }
        }
        for x in r..w.saturating_sub(r) {
            let (mut a, mut b) = (0f64, 0f64);
            for y in 0..h {
                (a, b) = (a + hs[y * w + x], b + hss[y * w + x]);
                if y >= k {
                    (a, b) = (a - hs[(y - k) * w + x], b - hss[(y - k) * w + x]);
                }
                if y + 1 >= k {
                    (sx[(y - r) * w + x], sxx[(y - r) * w + x]) = (a as f32, b as f32);
                }
            }
        }
        (sx, sxx)
    }

    #[test]
    fn the_row_ordered_box_sums_are_the_column_ordered_ones_bit_for_bit() {
        let mut r = glint_shared::rng::Rng::new(2);
        let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        for (w, h, k) in [(40, 30, 9), (23, 17, 5), (9, 9, 9), (4, 6, 5)] {
            let img: Vec<f32> = (0..w * h).map(|_| (r.unit() * 1023.0) as f32).collect();
            let (a, b) = (box_stats(&img, w, h, k), box_stats_by_columns(&img, w, h, k));
            assert_eq!(bits(&a.0), bits(&b.0), "sums of x, {w}x{h} window {k}");
            assert_eq!(bits(&a.1), bits(&b.1), "sums of x^2, {w}x{h} window {k}");
        }
    }
}
