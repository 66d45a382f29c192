//! Training of the teacher on its data set ([`crate::dataset`]): burn's initialisation,
//! the steps by [`crate::backprop`].

use burn::tensor::{Device, Tensor, TensorData};
use serde::{Deserialize, Serialize};

use glint_shared::rng::Rng;

use crate::PerceptionError;
use crate::backprop::Example;
use crate::dataset::{Dataset, is_robust};
use crate::device::{Stepper, TrainDevice};
use crate::net::{ANGLES, CROP, GraspNet, Weights, masked_bce_sum};

#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct TrainConfig {
    pub seed: u64,
    pub epochs: usize,
    pub batch: usize,
    pub learning_rate: f64,
    /// Positives are drawn this many times as often as negatives (class balance).
    pub positive_weight: f32,
    /// Where the steps run (`--device`; absent in a provenance file of before: the CPU).
    #[serde(default)]
    pub device: TrainDevice,
}

impl Default for TrainConfig {
    fn default() -> Self {
        Self { seed: 7, epochs: 6, batch: 64, learning_rate: 1e-3, positive_weight: 1.0, device: TrainDevice::Cpu }
    }
}

/// Validation figures against the labels.
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
pub struct Metrics {
    pub samples: usize,
    pub positives: usize,
    pub precision: f64,
    pub recall: f64,
    pub accuracy: f64,
    pub average_precision: f64,
    pub loss: f64,
}

/// Average precision of scores against binary labels (area under the precision-recall
/// curve, precision taken at each positive in descending score order).
pub fn average_precision(scored: &mut [(f32, bool)]) -> f64 {
    scored.sort_by(|a, b| b.0.total_cmp(&a.0));
    let npos = scored.iter().filter(|s| s.1).count();
    if npos == 0 {
        return 0.0;
    }
    let (mut tp, mut sum) = (0usize, 0.0);
    for (i, s) in scored.iter().enumerate() {
        if s.1 {
            tp += 1;
            sum += tp as f64 / (i + 1) as f64;
        }
    }
    sum / npos as f64
}

/// Input mean and standard deviation over (a sample of) the training crops.
fn input_stats(ds: &Dataset, idx: &[usize]) -> (f32, f32) {
    let (mut s, mut s2, mut n) = (0.0f64, 0.0f64, 0.0f64);
    for &i in idx.iter().step_by((idx.len() / 2000).max(1)) {
        let smp = &ds.samples[i];
        for h in ds.crop(smp) {
            let v = (smp.z_m - h) as f64;
            s += v;
            s2 += v * v;
            n += 1.0;
        }
    }
    let mean = s / n.max(1.0);
    let sd = (s2 / n.max(1.0) - mean * mean).max(1e-12).sqrt();
    (mean as f32, sd as f32)
}

/// A batch's inputs (`[n, 1, CROP, CROP]`, normalised), targets and mask (`[n, ANGLES]`:
/// each sample's own angle bin only).
fn batch_values(ds: &Dataset, ids: &[usize], mean: f32, sd: f32) -> [Vec<f32>; 3] {
    let n = ids.len();
    let mut x = Vec::with_capacity(n * CROP * CROP);
    let mut t = vec![0.0f32; n * ANGLES];
    let mut m = vec![0.0f32; n * ANGLES];
    for (j, &i) in ids.iter().enumerate() {
        let s = &ds.samples[i];
        x.extend(ds.crop(s).map(|h| (s.z_m - h - mean) / sd));
        let k = j * ANGLES + s.angle as usize;
        t[k] = if is_robust(s.quality) { 1.0 } else { 0.0 };
        m[k] = 1.0;
    }
    [x, t, m]
}

/// Evaluates `net` (on a plain, non-autodiff device) on samples `idx`.
pub fn evaluate(net: &GraspNet, ds: &Dataset, idx: &[usize], mean: f32, sd: f32, device: &Device) -> Metrics {
    let mut scored = Vec::with_capacity(idx.len());
    let mut loss = 0.0;
    for chunk in idx.chunks(256) {
        let [x, t, m] = batch_values(ds, chunk, mean, sd);
        let x = Tensor::from_data(TensorData::new(x, [chunk.len(), 1, CROP, CROP]), device);
        let logits = net.forward(x).reshape([chunk.len(), ANGLES]);
        let z: Vec<f32> = logits.clone().into_data().try_to_vec::<f32>().unwrap_or_default();
        loss += masked_bce_sum(&z, &t, &m);
        let p: Vec<f32> = burn::tensor::activation::sigmoid(logits).into_data().try_to_vec::<f32>().unwrap_or_default();
        for (j, &i) in chunk.iter().enumerate() {
            let s = &ds.samples[i];
            scored.push((p[j * ANGLES + s.angle as usize], is_robust(s.quality)));
        }
    }
    let n = scored.len();
    Metrics::of(&mut scored, loss / n.max(1) as f64)
}

impl Metrics {
    /// Figures of (score, label) pairs, a score >= 0.5 calling a grasp good, and the mean loss.
    pub fn of(scored: &mut [(f32, bool)], loss: f64) -> Self {
        let tp = scored.iter().filter(|s| s.0 >= 0.5 && s.1).count();
        let fp = scored.iter().filter(|s| s.0 >= 0.5 && !s.1).count();
        let fneg = scored.iter().filter(|s| s.0 < 0.5 && s.1).count();
        let n = scored.len();
        let positives = tp + fneg;
        Self {
            samples: n,
            positives,
            precision: tp as f64 / (tp + fp).max(1) as f64,
            recall: tp as f64 / positives.max(1) as f64,
            accuracy: (n - fp - fneg) as f64 / n.max(1) as f64,
            average_precision: average_precision(scored),
            loss,
        }
    }
}

/// Progress of training, reported after every batch.
#[derive(Debug)]
pub struct Progress {
    pub epoch: usize,
    pub step: usize,
    pub loss: f64,
}

/// Trains the teacher; returns the weights and the held-out metrics after each epoch.
pub fn train(
    ds: &Dataset,
    cfg: &TrainConfig,
    mut progress: impl FnMut(&Progress),
) -> Result<(Weights, Vec<Metrics>), PerceptionError> {
    let (train_idx, val_idx) = ds.split();
    if train_idx.is_empty() || val_idx.is_empty() {
        return Err(PerceptionError::Data(format!(
            "{} training and {} held-out samples: both must be non-empty",
            train_idx.len(),
            val_idx.len()
        )));
    }
    let (mean, sd) = input_stats(ds, &train_idx);
    let plain = crate::device();
    plain.seed(cfg.seed);
    let device = crate::device().autodiff();
    device.seed(cfg.seed);
    // Burn's initialisation (the same first weights as before), then the device's step.
    let mut trainer = Stepper::new(cfg.device, &Weights::from_net(&GraspNet::new(&device), mean, sd))?;
    tracing::info!(device = %cfg.device, on = %trainer.runs_on(), "training the teacher");
    let mut rng = Rng::fork(cfg.seed, 11);
    let mut history = Vec::new();
    for epoch in 0..cfg.epochs {
        let mut order = train_idx.clone();
        for i in (1..order.len()).rev() {
            order.swap(i, rng.below(i as u64 + 1) as usize);
        }
        let mut running = 0.0;
        for (step, ids) in order.chunks_exact(cfg.batch).enumerate() {
            let [x, t, m] = batch_values(ds, ids, mean, sd);
            let examples: Vec<Example> = (0..ids.len())
                .map(|j| Example {
                    input: &x[j * CROP * CROP..(j + 1) * CROP * CROP],
                    target: &t[j * ANGLES..(j + 1) * ANGLES],
                    mask: &m[j * ANGLES..(j + 1) * ANGLES],
                })
                .collect();
            let l = trainer.step(&examples, CROP, cfg.learning_rate)?;
            running = if step == 0 { l } else { 0.98 * running + 0.02 * l };
            progress(&Progress { epoch, step: step + 1, loss: running });
        }
        let eval_net = trainer.weights(mean, sd).to_net(&plain)?;
        history.push(evaluate(&eval_net, ds, &val_idx, mean, sd, &plain));
    }
    Ok((trainer.weights(mean, sd), history))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_grasp_is_labelled_good_at_robustness_one_half_and_metrics_call_scores_from_one_half() {
        // Dex-Net's rule: robust quality > 0.5 is a good grasp (the boundary counts as good).
        assert!(is_robust(0.5) && is_robust(0.9));
        assert!(!is_robust(0.49) && !is_robust(0.2) && !is_robust(0.0));
        // A score of 0.5 calls a grasp good; 0.45 does not.
        let mut scored = vec![(0.5, true), (0.45, true), (0.6, false), (0.1, false)];
        let m = Metrics::of(&mut scored, 0.0);
        assert_eq!(m.positives, 2);
        assert!((m.precision - 0.5).abs() < 1e-12 && (m.recall - 0.5).abs() < 1e-12, "{m:?}");
    }
}
