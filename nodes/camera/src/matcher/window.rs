//! Window statistics of an image: box sums of x and x^2 by running sums, and the mean,
//! standard deviation and NCC factors they give.

/// Window sums of x and x^2 (side k) at every pixel of a w x h image; pixels whose
/// window leaves the image get none (NaN).
pub(super) fn box_stats(img: &[f32], w: usize, h: usize, k: usize) -> (Vec<f32>, Vec<f32>) {
    let r = k / 2;
    let mut sx = vec![f32::NAN; w * h];
    let mut sxx = vec![f32::NAN; w * h];
    // Horizontal running sums, then vertical.
    let mut hs = vec![0f64; w * h];
    let mut hss = vec![0f64; w * h];
    for y in 0..h {
        let row = &img[y * w..(y + 1) * w];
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
                hs[y * w + x - r] = a;
                hss[y * w + x - r] = b;
            }
        }
    }
    for x in r..w.saturating_sub(r) {
        let (mut a, mut b) = (0f64, 0f64);
        for y in 0..h {
            a += hs[y * w + x];
            b += hss[y * w + x];
            if y >= k {
                a -= hs[(y - k) * w + x];
                b -= hss[(y - k) * w + x];
            }
            if y + 1 >= k {
                sx[(y - r) * w + x] = a as f32;
                sxx[(y - r) * w + x] = b as f32;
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
    st.iter().map(|(m, sd)| if m.is_nan() || *sd <= 1e-6 { (0.0, 0.0) } else { (*m, 1.0 / (n.sqrt() * sd)) }).unzip()
}
