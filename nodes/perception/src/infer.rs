//! The grasp network's forward pass for inference on the CPU, without burn.
//!
//! Training runs in burn (autodiff, the optimiser); a proposal only needs the forward pass,
//! and for this network's layer shapes burn's CPU backend reached about 6 GMAC/s on the
//! 2-core machine (the teacher's 8 heights, about 0.87 G multiply-adds, in 133 ms). Here every convolution is one matrix product per block
//! of output pixels: the block's receptive fields laid out as rows (`im2col`, channels last)
//! times the layer's weights, through the `gemm` crate's SIMD kernels ([`crate::matmul`]), with the
//! bias and ReLU applied in place and 2 x 2 max-pooling on the channels-last maps.
//!
//! Blocks are [`BLOCK`] output pixels whatever the thread count, and each output value is
//! one block's product, so the result is the same bit for bit on 1 thread or many. It is
//! not bit for bit burn's (sums in another order): the two agree to about 1e-5 on logits
//! (tests), on the shipped networks too (`tests/tests/inference.rs`).

use nalgebra::DMatrix;
use rayon::prelude::*;

use crate::PerceptionError;
use crate::matmul::{View, product};
use crate::net::{ANGLES, CROP, NamedTensor, Weights};

/// Output pixels per work unit (fixed: results do not depend on the thread count).
pub const BLOCK: usize = 256;

/// One convolution (valid, stride 1): weights as a `cout x (k k cin)` matrix whose columns
/// run over (ky, kx, ci), and the bias.
#[derive(Debug, Clone)]
pub(crate) struct Conv {
    pub(crate) cin: usize,
    pub(crate) cout: usize,
    pub(crate) k: usize,
    pub(crate) w: DMatrix<f32>,
    pub(crate) b: Vec<f32>,
}

pub(crate) fn values(t: &NamedTensor) -> Vec<f32> {
    t.values.chunks_exact(4).map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]])).collect()
}

impl Conv {
    fn new(weight: &NamedTensor, bias: &NamedTensor) -> Result<Self, PerceptionError> {
        let bad = |what: String| PerceptionError::Weights(what);
        let [cout, cin, kh, kw] = weight.shape[..] else {
            return Err(bad(format!("a convolution's weights of shape {:?}", weight.shape)));
        };
        if kh != kw || bias.shape != [cout] || weight.values.len() != 4 * cout * cin * kh * kw {
            return Err(bad(format!("a convolution of shape {:?} with a bias of {:?}", weight.shape, bias.shape)));
        }
        let (k, v) = (kh, values(weight));
        let w = DMatrix::from_fn(cout, k * k * cin, |co, col| {
            let (ky, rest) = (col / (k * cin), col % (k * cin));
            let (kx, ci) = (rest / cin, rest % cin);
            v[((co * cin + ci) * k + ky) * k + kx]
        });
        Ok(Self { cin, cout, k, w, b: values(bias) })
    }

    /// The layer as the weights file holds it (the inverse of [`Conv::new`]): the weights
    /// `[cout, cin, k, k]` and the bias.
    pub(crate) fn tensors(&self) -> [NamedTensor; 2] {
        let (k, cin) = (self.k, self.cin);
        let mut v = vec![0.0f32; self.cout * cin * k * k];
        for co in 0..self.cout {
            for col in 0..k * k * cin {
                let (ky, rest) = (col / (k * cin), col % (k * cin));
                let (kx, ci) = (rest / cin, rest % cin);
                v[((co * cin + ci) * k + ky) * k + kx] = self.w[(co, col)];
            }
        }
        let bytes = |v: &[f32]| v.iter().flat_map(|x| x.to_le_bytes()).collect();
        [
            NamedTensor { shape: vec![self.cout, cin, k, k], values: bytes(&v) },
            NamedTensor { shape: vec![self.cout], values: bytes(&self.b) },
        ]
    }

    /// `x`: `h x w x cin`, channels last -> `(h - k + 1) x (w - k + 1) x cout`, plus `shift`
    /// times the weights' sum per output channel (the same input offset on every pixel, see
    /// [`FastNet::teacher_maps`]), then ReLU if asked.
    pub(crate) fn forward(&self, x: &[f32], h: usize, w: usize, shift: f32, relu: bool) -> (Vec<f32>, usize, usize) {
        let k = self.k;
        let (oh, ow) = (h + 1 - k, w + 1 - k);
        let y = self.apply(oh * ow, shift, relu, |p0, n, col| {
            for p in p0..p0 + n {
                self.lay_out(x, w, p / ow, p % ow, col);
            }
        });
        (y, oh, ow)
    }

    /// Appends the receptive field of output pixel (oy, ox) of a `w`-wide channels-last map
    /// to `col`, in the weights' (ky, kx, ci) order.
    pub(crate) fn lay_out(&self, x: &[f32], w: usize, oy: usize, ox: usize, col: &mut Vec<f32>) {
        let (k, cin) = (self.k, self.cin);
        for ky in 0..k {
            let at = ((oy + ky) * w + ox) * cin;
            col.extend_from_slice(&x[at..at + k * cin]);
        }
    }

    /// The layer on `n` inputs that each fill its whole kernel (rows of `k k cin`, in the
    /// (ky, kx, ci) order of a channels-last map): `n x cout`.
    fn dense(&self, x: &[f32], n: usize, relu: bool) -> Vec<f32> {
        let kk = self.k * self.k * self.cin;
        self.apply(n, 0.0, relu, |p0, m, col| col.extend_from_slice(&x[p0 * kk..(p0 + m) * kk]))
    }

    /// `n` outputs, [`BLOCK`] at a time: `fill(p0, m, col)` lays out the inputs of outputs
    /// `p0..p0 + m` as rows of `col`, one matrix product makes them.
    fn apply(&self, n: usize, shift: f32, relu: bool, fill: impl Fn(usize, usize, &mut Vec<f32>) + Sync) -> Vec<f32> {
        let (cout, kk) = (self.cout, self.k * self.k * self.cin);
        let bias: Vec<f32> = if shift == 0.0 {
            self.b.clone()
        } else {
            self.b.iter().zip(self.w.row_iter()).map(|(b, r)| b + shift * r.sum()).collect()
        };
        let mut y = vec![0.0f32; n * cout];
        y.par_chunks_mut(BLOCK * cout).enumerate().for_each(|(blk, out)| {
            let m = out.len() / cout;
            let mut col = Vec::with_capacity(m * kk);
            fill(blk * BLOCK, m, &mut col);
            product(out, View::cols(self.w.as_slice(), cout, kk), View::cols(&col, kk, m), false);
            for px in out.chunks_exact_mut(cout) {
                for (v, b) in px.iter_mut().zip(&bias) {
                    *v += b;
                    if relu {
                        *v = v.max(0.0);
                    }
                }
            }
        });
        y
    }
}

/// 2 x 2 max-pooling, stride 2 (odd edges dropped), channels last.
pub(crate) fn pool(x: &[f32], h: usize, w: usize, c: usize) -> (Vec<f32>, usize, usize) {
    let (oh, ow) = (h / 2, w / 2);
    let mut y = Vec::with_capacity(oh * ow * c);
    for oy in 0..oh {
        for ox in 0..ow {
            let at = |dy: usize, dx: usize| ((2 * oy + dy) * w + 2 * ox + dx) * c;
            let (a, b, d, e) = (at(0, 0), at(0, 1), at(1, 0), at(1, 1));
            y.extend((0..c).map(|i| x[a + i].max(x[b + i]).max(x[d + i]).max(x[e + i])));
        }
    }
    (y, oh, ow)
}

/// The network's layers for inference ([`crate::net::GraspNet`]'s, in its order).
#[derive(Debug, Clone)]
pub struct FastNet {
    pub(crate) layers: [Conv; 6],
}

impl FastNet {
    /// The network of a weights file (conv1, conv2, conv3, fc3, fc4, fc5: weight and bias each).
    pub fn from_weights(w: &Weights) -> Result<Self, PerceptionError> {
        let t = &w.tensors;
        if t.len() != 12 {
            return Err(PerceptionError::Weights(format!("weights file has {} tensors, the network 12", t.len())));
        }
        let layer = |i: usize| Conv::new(&t[2 * i], &t[2 * i + 1]);
        let layers = [layer(0)?, layer(1)?, layer(2)?, layer(3)?, layer(4)?, layer(5)?];
        if let Some(w) = layers.windows(2).find(|w| w[1].cin != w[0].cout) {
            return Err(PerceptionError::Weights(format!(
                "a layer of {} inputs after one of {} outputs",
                w[1].cin, w[0].cout
            )));
        }
        // The trunk's kernels: 32 x 32 cells in, one output cell out (`crate::net::out_len`).
        let kernels: Vec<usize> = layers.iter().map(|l| l.k).collect();
        if kernels != [5, 3, 3, 4, 1, 1] {
            return Err(PerceptionError::Weights(format!("kernels {kernels:?}, the network's are [5, 3, 3, 4, 1, 1]")));
        }
        if layers[5].cout != ANGLES {
            return Err(PerceptionError::Weights(format!("{} outputs, not {ANGLES} angle bins", layers[5].cout)));
        }
        Ok(Self { layers })
    }

    /// Input channels.
    pub fn inputs(&self) -> usize {
        self.layers[0].cin
    }

    /// The layers after the first (its output given, ReLU applied): logits channels last.
    fn rest(&self, x: &[f32], h: usize, w: usize) -> (Vec<f32>, usize, usize) {
        let l = &self.layers;
        let (x, h, w) = self.trunk(x, h, w);
        let (x, h, w) = l[3].forward(&x, h, w, 0.0, true);
        let (x, h, w) = l[4].forward(&x, h, w, 0.0, true);
        l[5].forward(&x, h, w, 0.0, false)
    }

    /// Pool, conv2, pool, conv3 on the first layer's output.
    fn trunk(&self, x: &[f32], h: usize, w: usize) -> (Vec<f32>, usize, usize) {
        let l = &self.layers;
        let (x, h, w) = pool(x, h, w, l[0].cout);
        let (x, h, w) = l[1].forward(&x, h, w, 0.0, true);
        let (x, h, w) = pool(&x, h, w, l[1].cout);
        l[2].forward(&x, h, w, 0.0, true)
    }

    /// Success probabilities `[n, ANGLES]` of `n` crops of [`CROP`] x [`CROP`] cells,
    /// channels last, one after another: the trunk per crop, then the fully connected layers
    /// on all crops in one product each (a crop's conv3 map is exactly fc3's kernel).
    pub fn crop_probabilities(&self, crops: &[f32], n: usize) -> Vec<f32> {
        let l = &self.layers;
        let per = CROP * CROP * self.inputs();
        let feats: Vec<Vec<f32>> = (0..n)
            .into_par_iter()
            .map(|i| {
                let (y, h, w) = l[0].forward(&crops[i * per..(i + 1) * per], CROP, CROP, 0.0, true);
                self.trunk(&y, h, w).0
            })
            .collect();
        let x = l[3].dense(&feats.concat(), n, true);
        let x = l[4].dense(&x, n, true);
        l[5].dense(&x, n, false).iter().map(|v| 1.0 / (1.0 + (-v).exp())).collect()
    }

    /// Success probabilities `[ANGLES, oh, ow]` of a `h x w` input given channels last.
    pub fn probabilities(&self, x: &[f32], h: usize, w: usize) -> Vec<f32> {
        let (y, h1, w1) = self.layers[0].forward(x, h, w, 0.0, true);
        let (logits, oh, ow) = self.rest(&y, h1, w1);
        planes(&logits, oh, ow)
    }

    /// The teacher's maps for several input offsets at once: the input of offset `a` is
    /// `base + a` on every cell (the teacher's `(z - h - mean) / std` is `-h / std` plus
    /// `(z - mean) / std`), so the first layer runs once on `base` and each offset adds
    /// `a` times the sum of its weights to each channel's bias. One channel only.
    /// Returns `[offsets][ANGLES, oh, ow]` probabilities, the offsets in parallel.
    pub fn teacher_maps(&self, base: &[f32], h: usize, w: usize, offsets: &[f32]) -> Vec<f32> {
        self.teacher_maps_at(base, h, w, offsets, None)
    }

    /// [`FastNet::teacher_maps`] on the output cells `keep` marks (`oh * ow` flags) only, the
    /// others `-inf`: the fully connected layers, about half the work, run on the kept
    /// cells alone (FC-GQCNN masks its output with the object mask too). A kept cell's
    /// probability is the whole map's bit for bit: each output is its own column of the
    /// same products, whichever block it falls in (test).
    pub fn teacher_maps_at(
        &self,
        base: &[f32],
        h: usize,
        w: usize,
        offsets: &[f32],
        keep: Option<&[bool]>,
    ) -> Vec<f32> {
        let l0 = &self.layers[0];
        let (y0, h1, w1) = l0.forward(base, h, w, 0.0, false);
        let sums: Vec<f32> = l0.w.row_iter().map(|r| r.sum()).collect();
        let maps: Vec<Vec<f32>> = offsets
            .par_iter()
            .map(|&a| {
                let mut y = y0.clone();
                for px in y.chunks_exact_mut(l0.cout) {
                    for (v, s) in px.iter_mut().zip(&sums) {
                        *v = (*v + a * s).max(0.0);
                    }
                }
                match keep {
                    None => {
                        let (logits, oh, ow) = self.rest(&y, h1, w1);
                        planes(&logits, oh, ow)
                    }
                    Some(keep) => self.rest_at(&y, h1, w1, keep),
                }
            })
            .collect();
        maps.concat()
    }

    /// [`FastNet::rest`] on the kept output cells only: `[ANGLES, oh, ow]` probabilities,
    /// `-inf` elsewhere.
    fn rest_at(&self, x: &[f32], h: usize, w: usize, keep: &[bool]) -> Vec<f32> {
        let l = &self.layers;
        let (x, h3, w3) = self.trunk(x, h, w);
        let (oh, ow) = (h3 + 1 - l[3].k, w3 + 1 - l[3].k);
        let kept: Vec<usize> = (0..oh * ow).filter(|&q| keep.get(q).copied().unwrap_or(false)).collect();
        let y = l[3].apply(kept.len(), 0.0, true, |p0, m, col| {
            for &q in &kept[p0..p0 + m] {
                l[3].lay_out(&x, w3, q / ow, q % ow, col);
            }
        });
        let y = l[4].dense(&y, kept.len(), true);
        let logits = l[5].dense(&y, kept.len(), false);
        let mut p = vec![f32::NEG_INFINITY; ANGLES * oh * ow];
        for (px, &q) in logits.chunks_exact(ANGLES).zip(&kept) {
            for (kb, v) in px.iter().enumerate() {
                p[kb * oh * ow + q] = 1.0 / (1.0 + (-v).exp());
            }
        }
        p
    }
}

/// Channels-last logits -> `[ANGLES, oh, ow]` probabilities.
fn planes(logits: &[f32], oh: usize, ow: usize) -> Vec<f32> {
    let mut p = vec![0.0f32; ANGLES * oh * ow];
    for (i, px) in logits.chunks_exact(ANGLES).enumerate() {
        for (k, v) in px.iter().enumerate() {
            p[k * oh * ow + i] = 1.0 / (1.0 + (-v).exp());
        }
    }
    p
}

/// Channel-major `[c, h, w]` -> channels last `[h, w, c]`.
pub fn channels_last(x: &[f32], c: usize, h: usize, w: usize) -> Vec<f32> {
    let n = h * w;
    (0..n * c).map(|i| x[(i % c) * n + i / c]).collect()
}

#[cfg(test)]
mod tests {
    use burn::tensor::activation::sigmoid;
    use burn::tensor::{Tensor, TensorData};
    use glint_shared::rng::Rng;

    use super::*;
    use crate::net::GraspNet;

    fn input(n: usize, seed: u64) -> Vec<f32> {
        let mut r = Rng::new(seed);
        (0..n).map(|_| r.normal() as f32).collect()
    }

    fn burn_probabilities(net: &GraspNet, x: &[f32], c: usize, h: usize, w: usize) -> Vec<f32> {
        let device = crate::device();
        let t = Tensor::<4>::from_data(TensorData::new(x.to_vec(), [1, c, h, w]), &device);
        sigmoid(net.forward(t)).into_data().try_to_vec::<f32>().expect("values")
    }

    /// A seeded network of `c` input channels and its inference pass.
    fn seeded(seed: u64, c: usize) -> (GraspNet, FastNet) {
        let device = crate::device();
        device.seed(seed);
        let net = GraspNet::with_inputs(&device, c);
        let fast = FastNet::from_weights(&Weights::from_net(&net, 0.0, 1.0)).expect("weights");
        (net, fast)
    }

    fn max_diff(a: &[f32], b: &[f32]) -> f32 {
        assert_eq!(a.len(), b.len());
        a.iter().zip(b).map(|(x, y)| (x - y).abs()).fold(0.0, f32::max)
    }

    #[test]
    fn the_inference_pass_is_the_networks_forward_pass() {
        let device = crate::device();
        device.seed(7);
        // Odd sizes: the pools drop an edge, and the maps span several blocks.
        let (h, w) = (77, 61);
        for c in [1, 3, 4] {
            let net = GraspNet::with_inputs(&device, c);
            let fast = FastNet::from_weights(&Weights::from_net(&net, 0.0, 1.0)).expect("weights");
            assert_eq!(fast.inputs(), c);
            let x = input(c * h * w, c as u64);
            let p = fast.probabilities(&channels_last(&x, c, h, w), h, w);
            let d = max_diff(&p, &burn_probabilities(&net, &x, c, h, w));
            assert!(d < 1e-5, "{c} channels: probabilities differ by {d}");
        }
    }

    #[test]
    fn the_teachers_heights_share_the_first_layer_and_agree_with_one_pass_each() {
        let (net, fast) = seeded(8, 1);
        let (h, w) = (64, 48);
        let base = input(h * w, 9);
        let offsets = [-0.7f32, 0.0, 1.3];
        let maps = fast.teacher_maps(&base, h, w, &offsets);
        let per = maps.len() / offsets.len();
        for (i, a) in offsets.iter().enumerate() {
            let x: Vec<f32> = base.iter().map(|v| v + a).collect();
            let d = max_diff(&maps[i * per..(i + 1) * per], &burn_probabilities(&net, &x, 1, h, w));
            assert!(d < 1e-5, "offset {a}: probabilities differ by {d}");
        }
    }

    #[test]
    fn the_kept_cells_of_a_masked_map_are_the_whole_maps_bit_for_bit() {
        let (_, fast) = seeded(12, 1);
        let (h, w) = (120, 88);
        let (oh, ow) = (crate::net::out_len(h), crate::net::out_len(w));
        let base = input(h * w, 13);
        let offsets = [-0.4f32, 0.9];
        let whole = fast.teacher_maps(&base, h, w, &offsets);
        // A ragged mask: blocks of the kept cells do not line up with the whole map's.
        let keep: Vec<bool> = (0..oh * ow).map(|q| (q * 7 + q / 5) % 3 == 0).collect();
        let masked = fast.teacher_maps_at(&base, h, w, &offsets, Some(&keep));
        assert_eq!(masked.len(), whole.len());
        for (i, (m, v)) in masked.iter().zip(&whole).enumerate() {
            if keep[i % (oh * ow)] {
                assert_eq!(m.to_bits(), v.to_bits(), "kept cell {i}");
            } else {
                assert_eq!(*m, f32::NEG_INFINITY, "cell {i}");
            }
        }
    }

    #[test]
    fn the_result_does_not_depend_on_the_thread_count() {
        let (_, fast) = seeded(9, 3);
        let (h, w) = (90, 70);
        let x = channels_last(&input(3 * h * w, 3), 3, h, w);
        let on = |threads: usize| {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().expect("pool");
            pool.install(|| fast.probabilities(&x, h, w))
        };
        let one = on(1);
        for threads in [2, 3, 5] {
            assert!(one.iter().zip(on(threads)).all(|(a, b)| a.to_bits() == b.to_bits()), "{threads} threads");
        }
    }

    #[test]
    fn crops_are_scored_as_the_network_scores_them() {
        let (net, fast) = seeded(10, 1);
        let n = 9;
        let x = input(n * CROP * CROP, 11);
        let p = fast.crop_probabilities(&x, n);
        let t = Tensor::<4>::from_data(TensorData::new(x.clone(), [n, 1, CROP, CROP]), &crate::device());
        let d = max_diff(&p, &sigmoid(net.forward(t)).into_data().try_to_vec::<f32>().expect("values"));
        assert!(d < 1e-5, "crop probabilities differ by {d}");
    }

    #[test]
    fn weights_of_another_shape_are_refused() {
        let device = crate::device();
        let good = Weights::from_net(&GraspNet::new(&device), 0.0, 1.0);
        let mut w = good.clone();
        w.tensors.pop();
        assert!(FastNet::from_weights(&w).is_err(), "a tensor short");
        // conv2's weights and bias from a 3-channel network: 16 -> 32 still, but conv1 now
        // has 3 inputs; then a chain that does not fit (conv3 given conv2's weights).
        let rgb = Weights::from_net(&GraspNet::with_inputs(&device, 3), 0.0, 1.0);
        let mut w = good.clone();
        w.tensors[0] = rgb.tensors[0].clone();
        assert_eq!(FastNet::from_weights(&w).expect("a 3-channel first layer").inputs(), 3);
        let mut w = good.clone();
        w.tensors[4] = good.tensors[2].clone();
        w.tensors[5] = good.tensors[3].clone();
        let e = FastNet::from_weights(&w).expect_err("conv3 with 16 inputs after 32 outputs");
        assert!(e.to_string().contains("16 inputs after one of 32 outputs"), "{e}");
    }
}
