//! The colour camera: the lens and its optical low-pass filter blur the image, a Bayer
//! (RGGB) mosaic samples one channel per pixel with shot noise (Poisson, as a Gaussian of
//! variance = signal) and read noise, bilinear demosaicing fills the other two, then
//! white balance, exposure gain and the sRGB curve. The constants (`camera.full_well_e`,
//! `read_noise_e`, `lens_blur_px`) are set on the flat board of the real PrimeSense colour
//! frames (`glint check colour` prints both side by side).

use rayon::prelude::*;

use glint_shared::config::{CameraConfig, Exposure};
use glint_shared::rng::Rng;

/// sRGB transfer function.
fn srgb(x: f32) -> f32 {
    if x <= 0.003_130_8 { 12.92 * x } else { 1.055 * x.powf(1.0 / 2.4) - 0.055 }
}

/// Inverse sRGB transfer function (8-bit value to linear).
pub fn linear_of(code: u8) -> f32 {
    let c = code as f32 / 255.0;
    if c <= 0.040_45 { c / 12.92 } else { ((c + 0.055) / 1.055).powf(2.4) }
}

/// Which channel the RGGB mosaic samples at (x, y).
pub fn bayer(x: usize, y: usize) -> usize {
    match (x & 1, y & 1) {
        (0, 0) => 0,
        (1, 1) => 2,
        _ => 1,
    }
}

/// The normalised taps of a Gaussian of `sigma` px (radius ceil(3 sigma)).
fn gaussian_taps(sigma: f32) -> Vec<f32> {
    let r = (3.0 * sigma).ceil() as isize;
    let k: Vec<f32> = (-r..=r).map(|i| (-(i * i) as f32 / (2.0 * sigma * sigma)).exp()).collect();
    let sum: f32 = k.iter().sum();
    k.iter().map(|v| v / sum).collect()
}

/// The lens-blurred image as the mosaic samples it: at each pixel its own channel
/// ([`bayer`]) of the separable Gaussian blur of the clipped linear image (edges
/// clamped), each sum the taps' products added in tap order from zero: what
/// [`blur_reference`] gives on that channel's plane there, bit for bit (a test holds them together). Only
/// what the mosaic reads is summed: the horizontal pass of every row once for each row
/// parity, its columns alternating between the two channels that parity samples (red and
/// green on even rows, green and blue on odd), and the vertical pass once per pixel, for
/// its own channel: two planes' horizontal sums and one plane's vertical sums, where the
/// three blurred planes took three of each.
fn blurred_mosaic(linear: &[[f32; 3]], w: usize, h: usize, sigma: f32) -> Vec<f32> {
    let n = w * h;
    if sigma <= 0.0 {
        return (0..n).map(|i| linear[i][bayer(i % w, i / w)].max(0.0)).collect();
    }
    let k = gaussian_taps(sigma);
    let r = k.len() / 2;
    let clamp = |i: isize, n: usize| i.clamp(0, n as isize - 1) as usize;
    let across: Vec<Vec<f32>> = (0..2)
        .into_par_iter()
        .map(|parity| {
            let mut a = vec![0.0f32; n];
            a.par_chunks_mut(w).enumerate().for_each(|(y, row)| {
                let src = &linear[y * w..(y + 1) * w];
                for (x, o) in row.iter_mut().enumerate() {
                    let c = bayer(x, parity);
                    let mut acc = 0.0;
                    if x >= r && x + r < w {
                        for (kv, v) in k.iter().zip(&src[x - r..=x + r]) {
                            acc += kv * v[c].max(0.0);
                        }
                    } else {
                        for (j, kv) in k.iter().enumerate() {
                            acc += kv * src[clamp(x as isize + j as isize - r as isize, w)][c].max(0.0);
                        }
                    }
                    *o = acc;
                }
            });
            a
        })
        .collect();
    let mut out = vec![0.0f32; n];
    out.par_chunks_mut(w).enumerate().for_each(|(y, row)| {
        let a = &across[y & 1];
        for (j, kv) in k.iter().enumerate() {
            let yy = clamp(y as isize + j as isize - r as isize, h);
            for (o, v) in row.iter_mut().zip(&a[yy * w..(yy + 1) * w]) {
                *o += kv * v;
            }
        }
    });
    out
}

/// A separable Gaussian blur of one channel plane (edges clamped), pixel by pixel, every
/// tap clamped, each sum the taps' products added in tap order from zero: the definition
/// [`blurred_mosaic`] is held to.
#[cfg(test)]
fn blur_reference(plane: &[f32], w: usize, h: usize, sigma: f32) -> Vec<f32> {
    if sigma <= 0.0 {
        return plane.to_vec();
    }
    let k = gaussian_taps(sigma);
    let r = (k.len() / 2) as isize;
    let pass = |src: &[f32], along_x: bool| -> Vec<f32> {
        let mut out = vec![0.0f32; w * h];
        for y in 0..h {
            for x in 0..w {
                let mut acc = 0.0;
                for (j, kv) in k.iter().enumerate() {
                    let off = j as isize - r;
                    let (xx, yy) = if along_x {
                        ((x as isize + off).clamp(0, w as isize - 1) as usize, y)
                    } else {
                        (x, (y as isize + off).clamp(0, h as isize - 1) as usize)
                    };
                    acc += kv * src[yy * w + xx];
                }
                out[y * w + x] = acc;
            }
        }
        out
    };
    pass(&pass(plane, true), false)
}

/// Exposes a linear image (w x h, lux-albedo over the reference illuminance) into 8-bit
/// sRGB, with the capture's white balance and noise seed.
pub fn expose(
    cam: &CameraConfig,
    linear: &[[f32; 3]],
    w: usize,
    h: usize,
    white_balance: [f32; 3],
    seed: u64,
) -> Vec<u8> {
    let n = w * h;
    let gain = match cam.exposure {
        Exposure::Fixed => 1.0,
        Exposure::Auto => {
            let mean = linear
                .iter()
                .map(|c| {
                    0.2126 * c[0] * white_balance[0]
                        + 0.7152 * c[1] * white_balance[1]
                        + 0.0722 * c[2] * white_balance[2]
                })
                .sum::<f32>()
                / n.max(1) as f32;
            // Hold the mean near 18% grey, within a 16x gain range.
            (0.18 / mean.max(1e-6)).clamp(1.0 / 16.0, 16.0)
        }
    };
    let well = cam.full_well_e as f32;
    let read = cam.read_noise_e as f32;
    // The mosaic: each pixel's own channel, blurred by the lens, with its noise.
    let mut raw = blurred_mosaic(linear, w, h, cam.lens_blur_px as f32);
    raw.par_chunks_mut(w).enumerate().for_each(|(y, row)| {
        for (x, v) in row.iter_mut().enumerate() {
            let i = y * w + x;
            let mut rng = Rng::fork(seed ^ 0x5EED_C010, i as u64);
            let e = *v * well;
            *v = (e + (e + read * read).sqrt() * rng.gaussian() as f32) / well;
        }
    });
    // sRGB encoding through a table: 4096 linear steps are finer than 8-bit output.
    let lut: Vec<u8> = (0..4096).map(|i| (srgb(i as f32 / 4095.0) * 255.0).round() as u8).collect();
    // Each channel value's white balance, along a row's interleaved channels.
    let balance: Vec<f32> = (0..3 * w).map(|j| white_balance[j % 3]).collect();
    let mut out = vec![0u8; 3 * n];
    out.par_chunks_mut(3 * w).enumerate().for_each_init(
        || vec![[0.0f32; 3]; w],
        |px, (y, row)| {
            demosaic_row(&raw, w, h, y, px);
            encode_row(px.as_flattened(), &balance, gain, &lut, row);
        },
    );
    out
}

/// One channel value's code: `lut[round(clamp(v wb gain, 0, 1) 4095)]` (NaN gives
/// `lut[0]`).
fn encode(v: f32, wb: f32, gain: f32, lut: &[u8]) -> u8 {
    let g = (v * wb * gain).clamp(0.0, 1.0);
    lut[crate::floors::round_u32(g * 4095.0) as usize]
}

/// [`encode`] along a row's channel values `v` (white balances `wb`), eight at a time
/// on SIMD lanes: the same two products, the clamp's two comparisons in its order (NaN
/// passes both), the truncation and the half test of [`crate::floors::round_u32`] (NaN
/// taken as 0, as its cast takes it); the table read and the rest one by one. The same
/// codes (a test on random, negative, saturated, NaN and half-way values).
fn encode_row(v: &[f32], wb: &[f32], gain: f32, lut: &[u8], out: &mut [u8]) {
    use wide::f32x8;
    let n = v.len();
    assert!(wb.len() == n && out.len() == n, "rows of one length");
    let lanes = n - n % 8;
    let (zero, one, steps, half, gain8) =
        (f32x8::ZERO, f32x8::ONE, f32x8::splat(4095.0), f32x8::splat(0.5), f32x8::splat(gain));
    for i in (0..lanes).step_by(8) {
        let g = f32x8::from(&v[i..i + 8]) * f32x8::from(&wb[i..i + 8]) * gain8;
        let g = g.simd_lt(zero).select(zero, g);
        let g = g.simd_gt(one).select(one, g);
        let x = g * steps;
        let x = x.is_nan().select(zero, x);
        let t = x.trunc_int();
        let up = (x - t.round_float()).simd_ge(half).to_bitmask();
        for (k, (o, t)) in out[i..i + 8].iter_mut().zip(t.to_array()).enumerate() {
            *o = lut[t as usize + ((up >> k) & 1) as usize];
        }
    }
    for i in lanes..n {
        out[i] = encode(v[i], wb[i], gain, lut);
    }
}

/// Row y's three channels at every pixel, as [`demosaic`] gives them: the first and
/// last rows and columns by [`demosaic_fast`], the interior by its Bayer site's rule on
/// the same samples added in the same order (so the same bits), with no test per
/// channel.
fn demosaic_row(raw: &[f32], w: usize, h: usize, y: usize, out: &mut [[f32; 3]]) {
    let all = |x: usize| [0, 1, 2].map(|k| demosaic_fast(raw, w, h, x, y, k));
    if y == 0 || y + 1 >= h || w < 3 {
        for (x, o) in out.iter_mut().enumerate() {
            *o = all(x);
        }
        return;
    }
    let (above, here, below) = (&raw[(y - 1) * w..y * w], &raw[y * w..(y + 1) * w], &raw[(y + 1) * w..(y + 2) * w]);
    out[0] = all(0);
    out[w - 1] = all(w - 1);
    for x in 1..w - 1 {
        let (up, down, left, right) = (above[x], below[x], here[x - 1], here[x + 1]);
        let own = here[x];
        // Green at a red or blue site (its four edge neighbours), red at blue and blue at
        // red (the four corners), red or blue at a green site (the pair on its row or on
        // its column).
        let edge = || (((0.0 + up) + left) + right + down) / 4.0;
        let corners = || (((0.0 + above[x - 1]) + above[x + 1]) + below[x - 1] + below[x + 1]) / 4.0;
        let (row, column) = (((0.0 + left) + right) / 2.0, ((0.0 + up) + down) / 2.0);
        out[x] = match (x & 1, y & 1) {
            (0, 0) => [own, edge(), corners()],
            (1, 1) => [corners(), edge(), own],
            (1, 0) => [row, own, column],
            _ => [column, own, row],
        };
    }
}

/// [`demosaic`] with the interior's neighbours named: the same samples added in the
/// same order (rows top to bottom, each left to right), so the same bits.
fn demosaic_fast(raw: &[f32], w: usize, h: usize, x: usize, y: usize, k: usize) -> f32 {
    let own = bayer(x, y);
    if own == k {
        return raw[y * w + x];
    }
    if x == 0 || y == 0 || x + 1 >= w || y + 1 >= h {
        return demosaic(raw, w, h, x, y, k);
    }
    let i = y * w + x;
    let (up, down, left, right) = (raw[i - w], raw[i + w], raw[i - 1], raw[i + 1]);
    match (own, k) {
        // Green at a red or blue site: its four edge neighbours.
        (_, 1) => (((0.0 + up) + left) + right + down) / 4.0,
        // Red at blue, blue at red: the four corners.
        (2, 0) | (0, 2) => (((0.0 + raw[i - w - 1]) + raw[i - w + 1]) + raw[i + w - 1] + raw[i + w + 1]) / 4.0,
        // Red or blue at a green site: the pair on its row or on its column.
        _ if bayer(x + 1, y) == k => ((0.0 + left) + right) / 2.0,
        _ => ((0.0 + up) + down) / 2.0,
    }
}

/// Bilinear demosaicing: channel k at (x, y), from the mosaic's samples of k around it.
fn demosaic(raw: &[f32], w: usize, h: usize, x: usize, y: usize, k: usize) -> f32 {
    if bayer(x, y) == k {
        return raw[y * w + x];
    }
    let (mut s, mut c) = (0.0f32, 0u32);
    for dy in -1isize..=1 {
        for dx in -1isize..=1 {
            let (xx, yy) = (x as isize + dx, y as isize + dy);
            if (dx, dy) == (0, 0) || xx < 0 || yy < 0 || xx >= w as isize || yy >= h as isize {
                continue;
            }
            let (xx, yy) = (xx as usize, yy as usize);
            // Green: the four edge neighbours; red and blue: the nearest samples.
            let edge = dx == 0 || dy == 0;
            if bayer(xx, yy) == k && (k != 1 || edge) {
                s += raw[yy * w + xx];
                c += 1;
            }
        }
    }
    if c == 0 { raw[y * w + x] } else { s / c as f32 }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_flat_grey_comes_out_grey_with_shot_noise_that_grows_with_the_signal() {
        let cam = CameraConfig { lens_blur_px: 0.0, ..CameraConfig::default() };
        let (w, h) = (64, 64);
        let spread = |v: f32| {
            let img = expose(&cam, &vec![[v; 3]; w * h], w, h, [1.0; 3], 7);
            let g: Vec<f32> = img.chunks(3).map(|p| linear_of(p[1])).collect();
            let m = g.iter().sum::<f32>() / g.len() as f32;
            (m, (g.iter().map(|x| (x - m).powi(2)).sum::<f32>() / g.len() as f32).sqrt())
        };
        let (m_lo, s_lo) = spread(0.05);
        let (m_hi, s_hi) = spread(0.5);
        assert!((m_lo - 0.05).abs() < 0.005 && (m_hi - 0.5).abs() < 0.01, "{m_lo} {m_hi}");
        // Poisson: the std grows as the square root of the signal (x 3.2 for x 10).
        let ratio = s_hi / s_lo;
        assert!((2.2..4.0).contains(&ratio), "std {s_lo} -> {s_hi}");
    }

    /// The mosaic's blur and the demosaicing give their definitions' bits, on random
    /// values with odd and even sizes (every border and Bayer site) and three blurs.
    #[test]
    fn the_mosaics_blur_and_the_demosaicing_are_their_definitions_bit_for_bit() {
        let mut r = Rng::new(9);
        for (w, h) in [(17, 12), (32, 9), (2, 2), (3, 3), (1, 4)] {
            let plane: Vec<f32> = (0..w * h).map(|_| r.unit() as f32).collect();
            let mut rows = vec![[0.0f32; 3]; w];
            for y in 0..h {
                demosaic_row(&plane, w, h, y, &mut rows);
                for (x, row) in rows.iter().enumerate() {
                    for (k, v) in row.iter().enumerate() {
                        let (a, b) = (demosaic_fast(&plane, w, h, x, y, k), demosaic(&plane, w, h, x, y, k));
                        assert_eq!(a.to_bits(), b.to_bits(), "channel {k} at ({x}, {y}) of {w}x{h}");
                        assert_eq!(v.to_bits(), b.to_bits(), "row pass: channel {k} at ({x}, {y}) of {w}x{h}");
                    }
                }
            }
            // The mosaic's blurred samples: each pixel's own channel of the blurred
            // planes, bit for bit, with negative light clipped first.
            let img: Vec<[f32; 3]> = (0..w * h).map(|_| [0; 3].map(|_| r.uniform(-0.1, 1.0) as f32)).collect();
            for sigma in [0.0, 0.3, 1.4] {
                let planes: Vec<Vec<f32>> = (0..3)
                    .map(|k| blur_reference(&img.iter().map(|c| c[k].max(0.0)).collect::<Vec<_>>(), w, h, sigma))
                    .collect();
                let m = blurred_mosaic(&img, w, h, sigma);
                for (i, v) in m.iter().enumerate() {
                    let want = planes[bayer(i % w, i / w)][i];
                    assert_eq!(v.to_bits(), want.to_bits(), "mosaic at {i} of {w}x{h}, sigma {sigma}");
                }
            }
        }
    }

    /// The row's codes on lanes are the scalar rule's, value for value: random values
    /// around and beyond [0, 1], negative zero, NaN, and values whose steps land on and
    /// beside a half, on rows of every length modulo the lanes.
    #[test]
    fn the_row_encoding_on_lanes_is_the_scalar_rule() {
        let lut: Vec<u8> = (0..4096).map(|i| (i % 251) as u8).collect();
        let mut r = Rng::new(12);
        for n in [0usize, 1, 7, 8, 9, 24, 1921] {
            let v: Vec<f32> = (0..n)
                .map(|i| match i % 7 {
                    0 => f32::NAN,
                    1 => -0.0,
                    2 => ((r.below(4095) as f32) + 0.5) / 4095.0,
                    3 => r.uniform(-0.5, 2.0) as f32,
                    _ => r.unit() as f32,
                })
                .collect();
            let wb: Vec<f32> = (0..n).map(|i| [1.0, 0.93, 1.41][i % 3]).collect();
            for gain in [1.0f32, 0.37, 3.0] {
                let mut out = vec![0u8; n];
                encode_row(&v, &wb, gain, &lut, &mut out);
                for i in 0..n {
                    assert_eq!(out[i], encode(v[i], wb[i], gain, &lut), "value {} at {i} of {n}, gain {gain}", v[i]);
                }
            }
        }
    }

    #[test]
    fn the_same_seed_gives_the_same_bytes_and_blur_spreads_an_edge() {
        let cam = CameraConfig { lens_blur_px: 1.0, ..CameraConfig::default() };
        let (w, h) = (32, 8);
        let img: Vec<[f32; 3]> = (0..w * h).map(|i| if i % w < 16 { [0.05; 3] } else { [0.6; 3] }).collect();
        let a = expose(&cam, &img, w, h, [1.0; 3], 3);
        assert_eq!(a, expose(&cam, &img, w, h, [1.0; 3], 3));
        assert_ne!(a, expose(&cam, &img, w, h, [1.0; 3], 4));
        let sharp = expose(&CameraConfig { lens_blur_px: 0.0, ..cam.clone() }, &img, w, h, [1.0; 3], 3);
        let mid = |im: &[u8]| (0..h).map(|y| im[3 * (y * w + 15) + 1] as f32).sum::<f32>() / h as f32;
        assert!(mid(&a) > mid(&sharp) + 5.0, "the blurred edge is brighter on its dark side");
    }
}
