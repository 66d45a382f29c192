//! The grasp network's training step on the CPU, without burn's autodiff: the forward
//! pass of [`crate::infer`] keeping what the backward pass needs, the gradients of the soft
//! binary cross-entropy ([`crate::net::soft_bce_with_logits`]) through the six
//! convolutions, the ReLUs and the two max-pools, and burn's Adam (the same update, step
//! for step, `AdamConfig::new()`'s constants).
//!
//! Every convolution's gradients are matrix products over its output pixels in blocks
//! of [`BLOCK`] ([`crate::matmul`]): the weights' gradient is the output gradient times the
//! receptive fields, the input's is the weights' transpose times the output gradient,
//! added back onto the fields' cells. Burn's CPU backend (`flex`, with autodiff) ran a
//! student's step, about 13 GFLOP, at about 18 GFLOP/s on the 2-core machine; these
//! products run the same shapes as inference does (bench in the note).
//!
//! Crops are worked on side by side, each crop's gradients by one thread in a fixed
//! order, then summed in the batch's order: the weights after a step are the same bit for
//! bit whatever the thread count. They are not bit for bit burn's (sums in another
//! order): a step agrees with burn's to about 1e-6 (test).

use rayon::prelude::*;

use crate::PerceptionError;
use crate::infer::{BLOCK, Conv, FastNet, channels_last, pool};
use crate::matmul::{View, product};
use crate::net::{ANGLES, Weights, arch_of};

/// What trained a network, for its provenance file: this module's step from burn's
/// initialisation (until issue 21: burn's autodiff and Adam).
pub const TRAINER: &str =
    "glint-perception backprop (own gradients over gemm, burn's Adam update), burn's initialisation";

/// One training example as the data gives it (burn's layout): the input `[channels,
/// side, side]`, the soft targets and their weights `[ANGLES, o, o]`.
#[derive(Debug, Clone, Copy)]
pub struct Example<'a> {
    pub input: &'a [f32],
    pub target: &'a [f32],
    pub mask: &'a [f32],
}

/// That every example of `batch` is a `side x side` crop of `c` channels with its targets
/// and mask, or an error naming the first that is not.
pub fn check_batch(batch: &[Example], c: usize, side: usize) -> Result<(), PerceptionError> {
    let o = crate::net::out_len(side);
    match batch.iter().find(|e| {
        e.input.len() != c * side * side || e.target.len() != ANGLES * o * o || e.mask.len() != e.target.len()
    }) {
        Some(e) => Err(PerceptionError::Data(format!(
            "an example of {} inputs and {} targets where {side} x {side} crops of {c} channels have {} and {}",
            e.input.len(),
            e.target.len(),
            c * side * side,
            ANGLES * o * o
        ))),
        None if batch.is_empty() => Err(PerceptionError::Data("an empty batch".into())),
        None => Ok(()),
    }
}

/// A parameter tensor's gradient per layer: the weights (`cout x kk`, column-major as
/// [`Conv`] holds them) and the bias.
type Grads = Vec<(Vec<f32>, Vec<f32>)>;

/// Burn's Adam (`burn::optim::AdamConfig::new()`: beta 0.9 and 0.999, epsilon 1e-5, no
/// weight decay), on the network's twelve tensors in the weights file's order.
#[derive(Debug, Clone)]
struct Adam {
    time: i32,
    moments: Vec<(Vec<f32>, Vec<f32>)>,
}

const BETA_1: f32 = 0.9;
const BETA_2: f32 = 0.999;
const EPSILON: f32 = 1e-5;

impl Adam {
    /// `params -= lr * m_hat / (sqrt(v_hat) + epsilon)`, in burn's arrangement of the same
    /// arithmetic (its bias corrections folded into one factor).
    fn step(&mut self, params: &mut [&mut [f32]], grads: &[&[f32]], lr: f64) {
        self.time += 1;
        let bc2 = (1.0 - BETA_2.powi(self.time)).sqrt();
        let factor = bc2 / (1.0 - BETA_1.powi(self.time));
        let lr = lr as f32;
        if self.moments.is_empty() {
            self.moments = grads.iter().map(|g| (vec![0.0; g.len()], vec![0.0; g.len()])).collect();
        }
        for ((p, g), (m, v)) in params.iter_mut().zip(grads).zip(&mut self.moments) {
            for (((p, g), m), v) in p.iter_mut().zip(g.iter()).zip(m.iter_mut()).zip(v.iter_mut()) {
                *m = *m * BETA_1 + g * (1.0 - BETA_1);
                *v = *v * BETA_2 + g * g * (1.0 - BETA_2);
                *p -= (*m * factor / (v.sqrt() + EPSILON * bc2)) * lr;
            }
        }
    }
}

/// The network and its optimiser's state, trained one batch at a time.
#[derive(Debug, Clone)]
pub struct Trainer {
    net: FastNet,
    adam: Adam,
}

/// What a crop's forward pass keeps: every layer's output after its ReLU (and pool),
/// channels last, and their sides.
struct Tape {
    r: [Vec<f32>; 5],
    p: [Vec<f32>; 2],
    side: [usize; 5],
    pooled: [usize; 2],
    logits: Vec<f32>,
}

impl Trainer {
    /// Starts from a network's weights (a fresh one's, for training from scratch).
    pub fn new(w: &Weights) -> Result<Self, PerceptionError> {
        Ok(Self { net: FastNet::from_weights(w)?, adam: Adam { time: 0, moments: Vec::new() } })
    }

    /// The weights now, with the input normalisation to save beside them.
    pub fn weights(&self, input_mean: f32, input_std: f32) -> Weights {
        let channels = self.net.inputs();
        Weights {
            schema: 1,
            arch: arch_of(channels).unwrap_or("glint-fcgq-32x3mm-unknown").into(),
            input_mean,
            input_std,
            tensors: self.net.layers.iter().flat_map(Conv::tensors).collect(),
        }
    }

    /// One Adam step at learning rate `lr` on a batch of square crops of `side` cells:
    /// the batch's loss before the step (burn's `soft_bce_with_logits`: the masked mean).
    pub fn step(&mut self, batch: &[Example], side: usize, lr: f64) -> Result<f64, PerceptionError> {
        let (c, o) = (self.net.inputs(), crate::net::out_len(side));
        check_batch(batch, c, side)?;
        let denom = batch.iter().map(|e| e.mask.iter().sum::<f32>()).sum::<f32>().max(1e-6);
        let per: Vec<(f64, Grads)> = batch
            .par_iter()
            .map(|e| {
                let x = channels_last(e.input, c, side, side);
                let tape = self.forward(&x, side);
                let (loss, dz) = loss_grad(&tape.logits, e, o, denom);
                (loss, self.backward(&x, side, &tape, dz))
            })
            .collect();
        let mut loss = 0.0;
        let mut grads: Option<Grads> = None;
        for (l, g) in per {
            loss += l;
            match &mut grads {
                None => grads = Some(g),
                Some(sum) => {
                    for ((sw, sb), (w, b)) in sum.iter_mut().zip(g) {
                        sw.iter_mut().zip(w).for_each(|(s, v)| *s += v);
                        sb.iter_mut().zip(b).for_each(|(s, v)| *s += v);
                    }
                }
            }
        }
        let Some(grads) = grads else { return Err(PerceptionError::Data("an empty batch".into())) };
        let flat: Vec<&[f32]> = grads.iter().flat_map(|(w, b)| [&w[..], &b[..]]).collect();
        let mut params: Vec<&mut [f32]> =
            self.net.layers.iter_mut().flat_map(|l| [l.w.as_mut_slice(), &mut l.b[..]]).collect();
        self.adam.step(&mut params, &flat, lr);
        Ok(loss / denom as f64)
    }

    fn forward(&self, x: &[f32], side: usize) -> Tape {
        let l = &self.net.layers;
        let (r0, s0, _) = l[0].forward(x, side, side, 0.0, true);
        let (p0, q0, _) = pool(&r0, s0, s0, l[0].cout);
        let (r1, s1, _) = l[1].forward(&p0, q0, q0, 0.0, true);
        let (p1, q1, _) = pool(&r1, s1, s1, l[1].cout);
        let (r2, s2, _) = l[2].forward(&p1, q1, q1, 0.0, true);
        let (r3, s3, _) = l[3].forward(&r2, s2, s2, 0.0, true);
        let (r4, s4, _) = l[4].forward(&r3, s3, s3, 0.0, true);
        let (logits, _, _) = l[5].forward(&r4, s4, s4, 0.0, false);
        Tape { r: [r0, r1, r2, r3, r4], p: [p0, p1], side: [s0, s1, s2, s3, s4], pooled: [q0, q1], logits }
    }

    /// The gradients of every layer, given the loss's gradient on the logits.
    fn backward(&self, x: &[f32], side: usize, t: &Tape, dz: Vec<f32>) -> Grads {
        let l = &self.net.layers;
        let mut grads: Grads = Vec::with_capacity(6);
        // fc5, fc4, fc3 and conv3: each on the ReLU output before it.
        let mut d = dz;
        for (i, input, s) in [(5, &t.r[4], t.side[4]), (4, &t.r[3], t.side[3]), (3, &t.r[2], t.side[2])] {
            let (g, dx) = conv_grads(&l[i], input, s, &d, true);
            grads.push(g);
            d = relu_back(dx, input);
        }
        let (g, dp1) = conv_grads(&l[2], &t.p[1], t.pooled[1], &d, true);
        grads.push(g);
        let d1 = relu_back(unpool(&t.r[1], t.side[1], l[1].cout, &t.p[1], &dp1), &t.r[1]);
        let (g, dp0) = conv_grads(&l[1], &t.p[0], t.pooled[0], &d1, true);
        grads.push(g);
        let d0 = relu_back(unpool(&t.r[0], t.side[0], l[0].cout, &t.p[0], &dp0), &t.r[0]);
        let (g, _) = conv_grads(&l[0], x, side, &d0, false);
        grads.push(g);
        grads.reverse();
        grads
    }
}

/// A crop's share of the batch's loss (its masked sum; the batch divides by `denom`) and
/// the gradient on its logits (channels last): `mask (sigmoid(x) - t) / denom`.
fn loss_grad(logits: &[f32], e: &Example, o: usize, denom: f32) -> (f64, Vec<f32>) {
    let mut loss = 0.0f64;
    let mut dz = vec![0.0f32; logits.len()];
    for (q, px) in logits.chunks_exact(ANGLES).enumerate() {
        for (a, &x) in px.iter().enumerate() {
            let i = a * o * o + q;
            let (t, m) = (e.target[i], e.mask[i]);
            loss += (m * (x.max(0.0) - x * t + (1.0 + (-x.abs()).exp()).ln())) as f64;
            dz[q * ANGLES + a] = m * (1.0 / (1.0 + (-x).exp()) - t) / denom;
        }
    }
    (loss, dz)
}

/// The gradient through a ReLU, given its output `r`: kept where it was positive.
fn relu_back(mut d: Vec<f32>, r: &[f32]) -> Vec<f32> {
    for (d, r) in d.iter_mut().zip(r) {
        if *r <= 0.0 {
            *d = 0.0;
        }
    }
    d
}

/// The gradient through a 2 x 2 max-pool of a `side x side x c` map `x` whose output was
/// `y`: each output's gradient goes to the first of its four inputs that holds the
/// maximum (row by row, as the pool reads them); the odd edge it dropped gets none.
fn unpool(x: &[f32], side: usize, c: usize, y: &[f32], dy: &[f32]) -> Vec<f32> {
    let q = side / 2;
    let mut dx = vec![0.0f32; x.len()];
    for oy in 0..q {
        for ox in 0..q {
            let at = |dy: usize, dx: usize| ((2 * oy + dy) * side + 2 * ox + dx) * c;
            let four = [at(0, 0), at(0, 1), at(1, 0), at(1, 1)];
            let o = (oy * q + ox) * c;
            for ch in 0..c {
                if let Some(&a) = four.iter().find(|&&a| x[a + ch] == y[o + ch]) {
                    dx[a + ch] += dy[o + ch];
                }
            }
        }
    }
    dx
}

/// A convolution's gradients on a `side x side` input `x` (channels last) given the
/// gradient `dy` on its output: the weights' and the bias's, and the input's if asked.
fn conv_grads(l: &Conv, x: &[f32], side: usize, dy: &[f32], input: bool) -> ((Vec<f32>, Vec<f32>), Vec<f32>) {
    let (k, cin, cout) = (l.k, l.cin, l.cout);
    let kk = k * k * cin;
    let os = side + 1 - k;
    let mut dw = vec![0.0f32; cout * kk];
    let mut db = vec![0.0f32; cout];
    let mut dx = if input { vec![0.0f32; side * side * cin] } else { Vec::new() };
    let mut col = Vec::with_capacity(BLOCK * kk);
    let mut dcol = vec![0.0f32; BLOCK * kk];
    for p0 in (0..os * os).step_by(BLOCK) {
        let m = BLOCK.min(os * os - p0);
        col.clear();
        for p in p0..p0 + m {
            l.lay_out(x, side, p / os, p % os, &mut col);
        }
        let g = &dy[p0 * cout..(p0 + m) * cout];
        // dW += dY (cout x m) * fields^T (m x kk).
        product(&mut dw, View::cols(g, cout, m), View::cols(&col, kk, m).t(), true);
        for px in g.chunks_exact(cout) {
            db.iter_mut().zip(px).for_each(|(b, v)| *b += v);
        }
        if input {
            // d fields (kk x m) = W^T (kk x cout) * dY (cout x m), added back onto the cells.
            let dc = &mut dcol[..kk * m];
            product(dc, View::cols(l.w.as_slice(), cout, kk).t(), View::cols(g, cout, m), false);
            for (j, field) in dc.chunks_exact(kk).enumerate() {
                let (oy, ox) = ((p0 + j) / os, (p0 + j) % os);
                for (ky, row) in field.chunks_exact(k * cin).enumerate() {
                    let at = ((oy + ky) * side + ox) * cin;
                    dx[at..at + k * cin].iter_mut().zip(row).for_each(|(d, v)| *d += v);
                }
            }
        }
    }
    ((dw, db), dx)
}
