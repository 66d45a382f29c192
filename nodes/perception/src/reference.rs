//! The references [`crate::backprop`]'s step is checked against and timed beside: burn's
//! own training step (autodiff, `AdamConfig::new()`), and seeded batches to run both on
//! (the tests here, `glint bench --training`).

use crate::PerceptionError;
use crate::backprop::Example;
use crate::net::{ANGLES, Weights};

/// Burn's own training (autodiff, `AdamConfig::new()`) from weights `w`, one step per
/// batch of square crops of `side` cells, `after(step, loss)` after each: the reference
/// [`crate::backprop::Trainer::step`] is checked against (tests) and timed beside (`glint bench --training`).
pub fn burn_steps(
    w: &Weights,
    batches: &[Vec<Example>],
    side: usize,
    lr: f64,
    mut after: impl FnMut(usize, f64),
) -> Result<Weights, PerceptionError> {
    let mut t = crate::device::BurnTrainer::cpu(w)?;
    for (i, b) in batches.iter().enumerate() {
        after(i, t.step(b, side, lr)?);
    }
    Ok(t.weights(w.input_mean, w.input_std))
}

/// A batch of `n` crops of `side` cells and `c` channels with values drawn from `seed`
/// (inputs in [-1, 1], soft targets, a fifth of the mask zero): what the tests train on and
/// `glint bench --training` times.
pub fn random_batch(n: usize, c: usize, side: usize, seed: u64) -> Vec<[Vec<f32>; 3]> {
    let mut r = glint_shared::rng::Rng::new(seed);
    let o = crate::net::out_len(side);
    (0..n)
        .map(|_| {
            let x = (0..c * side * side).map(|_| r.uniform(-1.0, 1.0) as f32).collect();
            let t = (0..ANGLES * o * o).map(|_| r.uniform(0.0, 1.0) as f32).collect();
            let m = (0..ANGLES * o * o).map(|_| if r.uniform(0.0, 1.0) < 0.2 { 0.0 } else { 1.0 }).collect();
            [x, t, m]
        })
        .collect()
}

/// The examples of a batch of [`random_batch`]'s form.
pub fn examples(b: &[[Vec<f32>; 3]]) -> Vec<Example<'_>> {
    b.iter().map(|[x, t, m]| Example { input: x, target: t, mask: m }).collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::backprop::Trainer;
    use crate::net::GraspNet;

    fn floats(w: &Weights) -> Vec<f32> {
        w.tensors.iter().flat_map(crate::infer::values).collect()
    }

    /// Three steps of this trainer and three of burn's (autodiff, `AdamConfig::new()`) from
    /// the same weights on the same batches give the same losses and the same weights, to
    /// float rounding: the gradients of every layer and the optimiser's update are burn's.
    #[test]
    fn training_steps_are_burns() {
        let device = crate::device();
        device.seed(5);
        let (side, c) = (40, 3);
        let start = Weights::from_net(&GraspNet::with_inputs(&device, c), 0.0, 1.0);
        let data: Vec<_> = (0..3).map(|step| random_batch(3, c, side, 10 + step)).collect();
        let batches: Vec<Vec<Example>> = data.iter().map(|b| examples(b)).collect();
        let mut burn_losses = Vec::new();
        let burn = burn_steps(&start, &batches, side, 1e-3, |_, l| burn_losses.push(l)).expect("burn");
        let mut trainer = Trainer::new(&start).expect("trainer");
        for (b, want) in batches.iter().zip(&burn_losses) {
            let ours = trainer.step(b, side, 1e-3).expect("step");
            assert!((ours - want).abs() < 1e-5 * want.abs().max(1.0), "loss {ours} vs burn's {want}");
        }
        let (a, b, w0) = (floats(&trainer.weights(0.0, 1.0)), floats(&burn), floats(&start));
        assert_eq!(a.len(), b.len());
        let err = a.iter().zip(&b).map(|(x, y)| (x - y).abs()).fold(0.0, f32::max);
        // The three steps moved the weights by up to about 3 x lr: far more than that.
        let moved = a.iter().zip(&w0).map(|(x, y)| (x - y).abs()).fold(0.0, f32::max);
        assert!(err < 1e-6 && moved > 1e-3, "weights differ from burn's by up to {err}, moved {moved}");
    }

    /// The same steps on one thread and on several give the same weights bit for bit.
    #[test]
    fn training_does_not_depend_on_the_thread_count() {
        let device = crate::device();
        device.seed(9);
        let w = Weights::from_net(&GraspNet::with_inputs(&device, 4), 0.0, 1.0);
        let run = |threads: usize| {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().expect("pool");
            pool.install(|| {
                let mut t = Trainer::new(&w).expect("trainer");
                for step in 0..2 {
                    let b = random_batch(5, 4, 36, 20 + step);
                    t.step(&examples(&b), 36, 1e-3).expect("step");
                }
                floats(&t.weights(0.0, 1.0))
            })
        };
        let one = run(1);
        assert!(one.iter().zip(&floats(&w)).any(|(a, b)| a != b), "the steps changed nothing");
        let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&one), bits(&run(3)));
    }

    /// A batch of the wrong size is refused with the sizes named.
    #[test]
    fn examples_of_another_size_are_refused() {
        let device = crate::device();
        let mut t = Trainer::new(&Weights::from_net(&GraspNet::with_inputs(&device, 3), 0.0, 1.0)).expect("t");
        let b = random_batch(2, 3, 36, 1);
        let e = t.step(&examples(&b), 40, 1e-3).expect_err("wrong side");
        assert!(e.to_string().contains("40 x 40 crops of 3 channels"), "{e}");
        assert!(t.step(&[], 36, 1e-3).is_err());
    }
}
