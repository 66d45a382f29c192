//! Matrix products on strided views, through the `gemm` crate (already built for burn's
//! CPU backend): the network's inference ([`crate::infer`]) and training
//! ([`crate::backprop`]) run every convolution as products of these shapes (16 to 64
//! output channels, a few hundred inputs each), where `gemm` reads a strided operand in
//! place and `matrixmultiply` (nalgebra's) first packed it into panels: 37% of RGB-ST's
//! proposal under `perf`; the teacher's network ran in about 0.6 the time.
//!
//! This is the crate's one use of `unsafe`: `gemm` takes raw pointers and strides. Every
//! view's extent is checked against its slice before the call.

/// A read-only matrix over a slice: element (i, j) at `i * rs + j * cs`.
#[derive(Debug, Clone, Copy)]
pub struct View<'a> {
    pub data: &'a [f32],
    pub rows: usize,
    pub cols: usize,
    pub rs: usize,
    pub cs: usize,
}

impl<'a> View<'a> {
    /// `rows x cols`, column-major (columns contiguous).
    pub fn cols(data: &'a [f32], rows: usize, cols: usize) -> Self {
        Self { data, rows, cols, rs: 1, cs: rows }
    }

    /// The transpose: the same slice read the other way.
    pub fn t(self) -> Self {
        Self { data: self.data, rows: self.cols, cols: self.rows, rs: self.cs, cs: self.rs }
    }

    /// Whether every element lies inside the slice.
    fn fits(&self) -> bool {
        self.rows == 0 || self.cols == 0 || (self.rows - 1) * self.rs + (self.cols - 1) * self.cs < self.data.len()
    }
}

/// `dst = lhs * rhs` (or `dst += lhs * rhs` with `accumulate`), `dst` column-major
/// `lhs.rows x rhs.cols`. One thread: callers spread the work in fixed blocks, so every
/// sum runs in the same order whatever the thread count.
///
/// Panics when the shapes do not chain or a view reaches past its slice (a bug of the
/// caller, never input from outside: shapes come from the network's own layers).
pub fn product(dst: &mut [f32], lhs: View, rhs: View, accumulate: bool) {
    let (m, k, n) = (lhs.rows, lhs.cols, rhs.cols);
    assert!(rhs.rows == k && dst.len() == m * n, "a product of mismatched shapes");
    assert!(lhs.fits() && rhs.fits(), "a matrix view reaching past its slice");
    if m == 0 || n == 0 {
        return;
    }
    if k == 0 {
        if !accumulate {
            dst.fill(0.0);
        }
        return;
    }
    let s = |x: usize| x as isize;
    // SAFETY: `gemm` reads lhs(i, p) at `lhs.data + i * rs + p * cs` for i < m, p < k, and
    // rhs likewise: the largest offsets are inside their slices (`fits`, asserted above);
    // it writes (and with `accumulate` reads) dst(i, j) at `i + j * m` for i < m, j < n,
    // inside `dst`'s `m * n` values (asserted). `dst` is borrowed mutably, so it overlaps
    // neither operand. Parallelism::None: no thread outlives the call.
    #[allow(unsafe_code)]
    unsafe {
        gemm::gemm(
            m,
            n,
            k,
            dst.as_mut_ptr(),
            s(m),
            1,
            accumulate,
            lhs.data.as_ptr(),
            s(lhs.cs),
            s(lhs.rs),
            rhs.data.as_ptr(),
            s(rhs.cs),
            s(rhs.rs),
            if accumulate { 1.0 } else { 0.0 },
            1.0,
            false,
            false,
            false,
            gemm::Parallelism::None,
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn naive(lhs: View, rhs: View) -> Vec<f32> {
        let mut out = vec![0.0f32; lhs.rows * rhs.cols];
        for j in 0..rhs.cols {
            for i in 0..lhs.rows {
                out[i + j * lhs.rows] = (0..lhs.cols)
                    .map(|p| lhs.data[i * lhs.rs + p * lhs.cs] as f64 * rhs.data[p * rhs.rs + j * rhs.cs] as f64)
                    .sum::<f64>() as f32;
            }
        }
        out
    }

    /// Column-major, transposed and overlapping strided operands (a convolution's rows of
    /// receptive fields read in place) all give the naive product; `accumulate` adds.
    #[test]
    fn products_of_strided_views_are_the_naive_ones() {
        let mut r = glint_shared::rng::Rng::new(3);
        let a: Vec<f32> = (0..40 * 70).map(|_| r.uniform(-1.0, 1.0) as f32).collect();
        let b: Vec<f32> = (0..70 * 33).map(|_| r.uniform(-1.0, 1.0) as f32).collect();
        let (lhs, rhs) = (View::cols(&a, 40, 70), View::cols(&b, 70, 33));
        let cases = [
            (lhs, rhs),
            (View::cols(&b, 33, 70), View::cols(&a, 70, 40)),
            (View::cols(&a, 70, 40).t(), rhs),
            // Overlapping columns: column j starts 3 values after column j - 1.
            (lhs, View { data: &b, rows: 70, cols: 30, rs: 1, cs: 3 }),
        ];
        for (l, rr) in cases {
            let mut got = vec![f32::NAN; l.rows * rr.cols];
            product(&mut got, l, rr, false);
            let want = naive(l, rr);
            let err = got.iter().zip(&want).map(|(x, y)| (x - y).abs()).fold(0.0, f32::max);
            assert!(err < 1e-4, "largest error {err}");
            let mut twice = got.clone();
            product(&mut twice, l, rr, true);
            assert!(twice.iter().zip(&got).all(|(t, g)| (t - 2.0 * g).abs() < 1e-4));
        }
    }

    #[test]
    #[should_panic(expected = "past its slice")]
    fn a_view_past_its_slice_is_refused() {
        let a = vec![0.0f32; 10];
        let mut out = vec![0.0f32; 4];
        product(&mut out, View::cols(&a, 2, 5), View { data: &a, rows: 5, cols: 2, rs: 1, cs: 6 }, false);
    }
}
