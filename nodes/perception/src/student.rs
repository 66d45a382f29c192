//! Training of the students (RGB-ST, RGBD-ST) on the teacher's labels of paired images:
//! the teacher's architecture with its first layer widened to 3 or 4 channels, randomly
//! initialised (burn's initialisation), soft binary cross-entropy against the labels, Adam
//! (the steps by [`crate::backprop`]).

use burn::tensor::activation::sigmoid;
use burn::tensor::{Device, Tensor, TensorData};
use serde::{Deserialize, Serialize};

use glint_shared::rng::Rng;

use crate::PerceptionError;
use crate::backprop::Example;
use crate::device::{Stepper, TrainDevice};
use crate::net::{GraspNet, Weights, masked_bce_sum};
use crate::pairs::{Augment, PairImage, PairSet, crop, object_cells};
use crate::policy::HEIGHT_STD;
use crate::train::Metrics;

/// A label at or above this counts as a good grasp for precision and AP (the teacher's
/// own decision threshold).
pub const GOOD: f32 = 0.5;

#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct StudentConfig {
    /// 3 (RGB-ST) or 4 (RGBD-ST).
    pub channels: usize,
    pub seed: u64,
    pub epochs: usize,
    /// Augmented crops drawn per epoch.
    pub crops_per_epoch: usize,
    pub batch: usize,
    pub learning_rate: f64,
    /// Crop side, cells (96 cells = 29 cm, 17 x 17 output cells).
    pub side: usize,
    /// Validation crops per validation image (fixed by the seed, the same every epoch).
    pub val_crops_per_image: usize,
    /// Training stops when the validation AP against the teacher's labels (what the
    /// policy uses: the ranking of cells) has not improved for this many epochs (or after
    /// `epochs`); the best epoch's weights are kept. The validation loss is dominated by
    /// the 99.7% of near-zero labels and stopped training while the AP still rose.
    pub patience: usize,
    /// Where the steps run (`--device`; absent in a provenance file of before: the CPU).
    #[serde(default)]
    pub device: TrainDevice,
}

impl StudentConfig {
    pub fn new(channels: usize) -> Self {
        Self {
            channels,
            seed: 7,
            epochs: 30,
            crops_per_epoch: 4096,
            batch: 64,
            learning_rate: 1e-5,
            side: 96,
            val_crops_per_image: 8,
            patience: 3,
            device: TrainDevice::Cpu,
        }
    }
}

/// Progress after each batch.
#[derive(Debug)]
pub struct StudentProgress {
    pub epoch: usize,
    pub step: usize,
    pub steps: usize,
    pub loss: f64,
    /// At the end of an epoch: its validation figures.
    pub validation: Option<Metrics>,
}

/// A batch of crops as flat values: inputs, targets and masks.
fn values(crops: &[crate::pairs::Crop]) -> [Vec<f32>; 3] {
    let flat = |f: fn(&crate::pairs::Crop) -> &[f32]| crops.iter().flat_map(|c| f(c).iter().copied()).collect();
    [flat(|c| &c.input), flat(|c| &c.target), flat(|c| &c.mask)]
}

/// The validation crops: for each validation image, crops at seeded positions and
/// rotations (no colour jitter), the same for every epoch and every student.
pub fn validation_plan(set: &PairSet, per_image: usize, seed: u64) -> Vec<(usize, Augment)> {
    let mut rng = Rng::fork(seed, 0x7A1);
    let mut out = Vec::new();
    for (i, im) in set.val.iter().enumerate() {
        let near = object_cells(im, &set.grid, set.half_size);
        for _ in 0..per_image {
            let a = Augment::draw(&mut rng, set.half_size, &near);
            out.push((i, Augment { brightness: 1.0, contrast: 1.0, hue_rad: 0.0, gains: [1.0; 3], ..a }));
        }
    }
    out
}

/// Loss and agreement with the teacher's labels on the validation crops.
pub fn evaluate(
    net: &GraspNet,
    set: &PairSet,
    plan: &[(usize, Augment)],
    cfg: &StudentConfig,
    device: &Device,
) -> Metrics {
    let mut scored = Vec::new();
    let (mut loss, mut weight) = (0.0f64, 0.0f64);
    for chunk in plan.chunks(32) {
        let crops: Vec<_> =
            chunk.iter().map(|(i, a)| crop(&set.val[*i], &set.grid, a, cfg.side, cfg.channels)).collect();
        let [x, t, m] = values(&crops);
        let x = Tensor::from_data(TensorData::new(x, [crops.len(), cfg.channels, cfg.side, cfg.side]), device);
        let logits = net.forward(x);
        let z: Vec<f32> = logits.clone().into_data().try_to_vec::<f32>().unwrap_or_default();
        loss += masked_bce_sum(&z, &t, &m);
        weight += m.iter().map(|&v| f64::from(v)).sum::<f64>();
        let p: Vec<f32> = sigmoid(logits).into_data().try_to_vec::<f32>().unwrap_or_default();
        for (pp, (t, m)) in p.iter().zip(t.iter().zip(&m)) {
            if *m > 0.0 {
                scored.push((*pp, *t >= GOOD));
            }
        }
    }
    // The teacher's decision threshold, GOOD, is the one `Metrics::of` calls a grasp good at.
    Metrics::of(&mut scored, loss / weight.max(1.0))
}

/// The epoch with the highest validation AP (the first of equals).
pub fn best_epoch(history: &[Metrics]) -> Option<usize> {
    history
        .iter()
        .enumerate()
        .fold(None, |best: Option<(usize, f64)>, (i, m)| match best {
            Some((_, ap)) if m.average_precision <= ap => best,
            _ => Some((i, m.average_precision)),
        })
        .map(|b| b.0)
}

/// Whether training stops after the last epoch of `history`: `patience` epochs without a
/// new best validation AP.
pub fn should_stop(history: &[Metrics], patience: usize) -> bool {
    best_epoch(history).is_some_and(|b| history.len() > b + patience)
}

/// Trains a student; returns the weights of the epoch with the highest validation AP
/// and the validation metrics after each epoch.
pub fn train_student(
    set: &PairSet,
    cfg: &StudentConfig,
    mut progress: impl FnMut(&StudentProgress),
) -> Result<(Weights, Vec<Metrics>), PerceptionError> {
    if !matches!(cfg.channels, 3 | 4) {
        return Err(PerceptionError::Data(format!("a student has 3 or 4 input channels, not {}", cfg.channels)));
    }
    if set.train.is_empty() || set.val.is_empty() {
        return Err(PerceptionError::Data(format!(
            "{} training and {} validation images: both must be non-empty",
            set.train.len(),
            set.val.len()
        )));
    }
    if cfg.side < 32 || cfg.batch == 0 {
        return Err(PerceptionError::Data(format!("crop side {} (>= 32) and batch {} (>= 1)", cfg.side, cfg.batch)));
    }
    let plain = crate::device();
    plain.seed(cfg.seed);
    let device = crate::device().autodiff();
    device.seed(cfg.seed);
    // Burn's initialisation (the same first weights as before), then the device's step.
    let mut trainer =
        Stepper::new(cfg.device, &Weights::from_net(&GraspNet::with_inputs(&device, cfg.channels), 0.0, HEIGHT_STD))?;
    tracing::info!(device = %cfg.device, on = %trainer.runs_on(), channels = cfg.channels, "training a student");
    let mut rng = Rng::fork(cfg.seed, 13);
    let plan = validation_plan(set, cfg.val_crops_per_image, cfg.seed);
    let steps = cfg.crops_per_epoch.div_ceil(cfg.batch);
    let near: Vec<Vec<[f64; 2]>> = set.train.iter().map(|im| object_cells(im, &set.grid, set.half_size)).collect();
    let mut history: Vec<Metrics> = Vec::new();
    let mut best: Option<Weights> = None;
    for epoch in 0..cfg.epochs {
        let mut running = 0.0;
        for step in 0..steps {
            let draws: Vec<(&PairImage, Augment)> = (0..cfg.batch)
                .map(|_| {
                    let i = rng.below(set.train.len() as u64) as usize;
                    (&set.train[i], Augment::draw(&mut rng, set.half_size, &near[i]))
                })
                .collect();
            let crops: Vec<_> = draws.iter().map(|(im, a)| crop(im, &set.grid, a, cfg.side, cfg.channels)).collect();
            let examples: Vec<Example> =
                crops.iter().map(|c| Example { input: &c.input, target: &c.target, mask: &c.mask }).collect();
            let l = trainer.step(&examples, cfg.side, cfg.learning_rate)?;
            running = if step == 0 { l } else { 0.95 * running + 0.05 * l };
            progress(&StudentProgress { epoch, step: step + 1, steps, loss: running, validation: None });
        }
        let w = trainer.weights(0.0, HEIGHT_STD);
        let m = evaluate(&w.to_net(&plain)?, set, &plan, cfg, &plain);
        progress(&StudentProgress { epoch, step: steps, steps, loss: running, validation: Some(m.clone()) });
        history.push(m);
        if best_epoch(&history) == Some(epoch) {
            best = Some(w);
        }
        if should_stop(&history, cfg.patience) {
            break;
        }
    }
    let w = best.ok_or_else(|| PerceptionError::Data("no epoch was trained".into()))?;
    Ok((w, history))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::heightmap::Grid;
    use crate::net::{ANGLES, out_len};

    fn tiny_set() -> PairSet {
        let grid = Grid { x0: -0.1, y0: -0.1, res: 0.003, cols: 66, rows: 66 };
        let n = grid.rows * grid.cols;
        let nl = ANGLES * out_len(grid.rows) * out_len(grid.cols);
        let image = |seed: u64| {
            let mut rng = Rng::new(seed);
            PairImage {
                seed,
                objects: 1,
                lux: 300.0,
                validity: 1.0,
                colour: (0..3 * n).map(|_| rng.below(256) as u8).collect(),
                height_dmm: (0..n).map(|i| if i % 7 == 0 { 300 } else { 0 }).collect(),
                labels: (0..nl).map(|_| rng.below(256) as u8).collect(),
            }
        };
        PairSet { grid, half_size: [0.05, 0.05], train: vec![image(1), image(2)], val: vec![image(3)] }
    }

    #[test]
    fn the_papers_training_settings_are_the_defaults() {
        let c = StudentConfig::new(3);
        // Adam 1e-5, batch 64 (protocols.md, Method); the teacher's decision threshold.
        assert_eq!((c.learning_rate, c.batch, GOOD), (1e-5, 64, 0.5));
        // Until the validation AP stops improving: three epochs without a new best.
        assert_eq!(c.patience, 3);
        assert_eq!(crate::pairs::ROTATIONS, 32);
    }

    #[test]
    fn training_stops_on_the_validation_ap_not_the_loss() {
        let m = |ap: f64, loss: f64| Metrics { average_precision: ap, loss, ..Metrics::default() };
        // The loss bottoms out at epoch 1 while the AP still rises until epoch 4 (the
        // shipped students' history had this shape: AP 0.431 at 17, 0.440 at 19).
        let h: Vec<Metrics> =
            [(0.30, 0.10), (0.35, 0.08), (0.38, 0.09), (0.40, 0.09), (0.42, 0.10), (0.41, 0.11), (0.41, 0.12)]
                .iter()
                .map(|(a, l)| m(*a, *l))
                .collect();
        assert_eq!(best_epoch(&h), Some(4));
        assert!(!should_stop(&h[..4], 3), "the AP is still rising");
        assert!(!should_stop(&h[..7], 3), "two epochs after the best");
        let mut more = h.clone();
        more.push(m(0.40, 0.12));
        assert!(should_stop(&more, 3), "three epochs after the best");
        // Equal AP is no improvement.
        let flat = vec![m(0.3, 0.1); 4];
        assert_eq!(best_epoch(&flat), Some(0));
        assert!(should_stop(&flat, 3));
        assert!(!should_stop(&flat[..3], 3));
    }

    #[test]
    fn the_same_seed_gives_byte_identical_weights_and_another_seed_others() {
        let set = tiny_set();
        let cfg = StudentConfig {
            side: 40,
            batch: 4,
            crops_per_epoch: 8,
            epochs: 1,
            val_crops_per_image: 2,
            ..StudentConfig::new(4)
        };
        let bytes = |cfg: &StudentConfig| -> Vec<u8> {
            let (w, h) = train_student(&set, cfg, |_| {}).expect("trains");
            assert_eq!(h.len(), 1);
            w.tensors.iter().flat_map(|t| t.values.clone()).collect()
        };
        let a = bytes(&cfg);
        assert_eq!(a, bytes(&cfg));
        assert_ne!(a, bytes(&StudentConfig { seed: 8, ..cfg.clone() }));
        // Channels other than 3 or 4 are refused by name.
        let e = train_student(&set, &StudentConfig { channels: 2, ..cfg }, |_| {}).unwrap_err();
        assert!(e.to_string().contains("3 or 4"), "{e}");
    }
}
