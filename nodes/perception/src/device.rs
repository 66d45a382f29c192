//! Where a network trains: on the CPU by [`crate::backprop`]'s step (the default, bit for
//! bit the same whatever the thread count), or on a GPU by burn's own step (autodiff and
//! `AdamConfig::new()`) on its wgpu backend (Vulkan, Metal or DirectX 12), built with the
//! `wgpu` feature.
//!
//! Both start from the same weights and take the same batches in the same order; they
//! differ by float rounding only (sums in another order: after three steps the weights
//! agree to about 3e-8, tests here and in [`crate::reference`]). A GPU's step is the same from run to run only as far as its
//! backend's reductions are; the CPU's is the one to reproduce a shipped model with.

use std::str::FromStr;

use crate::PerceptionError;
use crate::backprop::{Example, Trainer};
use crate::net::{ANGLES, GraspNet, Weights};

/// A training device, as `--device` names it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum TrainDevice {
    /// This crate's step on the CPU's cores.
    #[default]
    Cpu,
    /// Burn's step on the wgpu backend's best adapter (a discrete GPU first;
    /// `CUBECL_WGPU_DEFAULT_DEVICE` overrides, e.g. `Cpu` for a software Vulkan).
    Wgpu,
}

impl TrainDevice {
    pub const NAMES: [&'static str; 2] = ["cpu", "wgpu"];

    pub fn name(self) -> &'static str {
        match self {
            Self::Cpu => "cpu",
            Self::Wgpu => "wgpu",
        }
    }

    /// What trains on this device, for a model's provenance file.
    pub fn trainer(self) -> &'static str {
        match self {
            Self::Cpu => crate::backprop::TRAINER,
            Self::Wgpu => "burn autodiff and AdamConfig::new() on burn's wgpu backend, burn's initialisation",
        }
    }
}

impl FromStr for TrainDevice {
    type Err = PerceptionError;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "cpu" => Ok(Self::Cpu),
            "wgpu" => Ok(Self::Wgpu),
            _ => Err(PerceptionError::Device(format!("{s:?} is not one of {}", Self::NAMES.join(", ")))),
        }
    }
}

impl std::fmt::Display for TrainDevice {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

#[cfg(not(feature = "wgpu"))]
fn wgpu_device() -> Result<(burn::tensor::Device, String), PerceptionError> {
    Err(PerceptionError::Device(
        "this build has no wgpu backend: build glint with `--features wgpu` to train on a GPU".into(),
    ))
}

/// The wgpu backend's device and what it names itself, opened here so that a machine
/// without an adapter is an error saying so rather than the backend's panic at the first
/// tensor.
#[cfg(feature = "wgpu")]
fn wgpu_device() -> Result<(burn::tensor::Device, String), PerceptionError> {
    use burn::tensor::{DeviceKind, Tensor};
    let device = burn::tensor::Device::wgpu(DeviceKind::DefaultDevice);
    let probe = device.clone();
    let opened = std::panic::catch_unwind(move || {
        let sum = Tensor::<1>::from_floats([1.0, 2.0], &probe).sum().into_scalar::<f32>();
        (sum, probe.identity().map_or_else(|| "an unnamed wgpu adapter".into(), |i| i.name))
    });
    match opened {
        Ok((3.0, name)) => Ok((device, name)),
        Ok((s, _)) => Err(PerceptionError::Device(format!("the wgpu adapter summed 1 + 2 to {s}"))),
        Err(_) => Err(PerceptionError::Device(
            "no wgpu adapter could be opened (no GPU driver, or no Vulkan/Metal/DirectX 12 on this machine)".into(),
        )),
    }
}

/// A network and its optimiser on a device, trained one batch at a time.
pub enum Stepper {
    /// [`crate::backprop`]'s step on the CPU.
    Own(Box<Trainer>),
    /// Burn's step (autodiff, `AdamConfig::new()`) on a burn device.
    Burn(Box<BurnTrainer>),
}

impl Stepper {
    /// Starts from `w` on `device`.
    pub fn new(device: TrainDevice, w: &Weights) -> Result<Self, PerceptionError> {
        Ok(match device {
            TrainDevice::Cpu => Self::Own(Box::new(Trainer::new(w)?)),
            TrainDevice::Wgpu => {
                let (d, name) = wgpu_device()?;
                Self::Burn(Box::new(BurnTrainer { adapter: name, ..BurnTrainer::new(d.autodiff(), w)? }))
            }
        })
    }

    /// What runs the steps, for the log: the CPU's threads, or the adapter as it names
    /// itself.
    pub fn runs_on(&self) -> String {
        match self {
            Self::Own(_) => format!("cpu, {} threads", rayon::current_num_threads()),
            Self::Burn(t) => t.adapter.clone(),
        }
    }

    /// One Adam step at `lr` on a batch of square crops of `side` cells: the batch's loss
    /// before the step.
    pub fn step(&mut self, batch: &[Example], side: usize, lr: f64) -> Result<f64, PerceptionError> {
        match self {
            Self::Own(t) => t.step(batch, side, lr),
            Self::Burn(t) => t.step(batch, side, lr),
        }
    }

    /// The weights now, with the input normalisation to save beside them.
    pub fn weights(&self, input_mean: f32, input_std: f32) -> Weights {
        match self {
            Self::Own(t) => t.weights(input_mean, input_std),
            Self::Burn(t) => t.weights(input_mean, input_std),
        }
    }
}

impl std::fmt::Debug for Stepper {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Own(_) => f.write_str("Stepper::Own"),
            Self::Burn(t) => write!(f, "Stepper::Burn({t:?})"),
        }
    }
}

/// Burn's own training step on a burn device (with autodiff).
pub struct BurnTrainer {
    device: burn::tensor::Device,
    /// The device as it names itself.
    adapter: String,
    /// Always present between steps (a step moves it through the optimiser).
    net: Option<GraspNet>,
    optim: burn::optim::ModuleOptimizer,
}

impl std::fmt::Debug for BurnTrainer {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("BurnTrainer").field("adapter", &self.adapter).finish_non_exhaustive()
    }
}

impl BurnTrainer {
    /// Starts from `w` on `device` (an autodiff device).
    pub fn new(device: burn::tensor::Device, w: &Weights) -> Result<Self, PerceptionError> {
        let net = w.to_net(&device)?;
        let adapter = format!("{device:?}");
        Ok(Self { device, adapter, net: Some(net), optim: burn::optim::AdamConfig::new().init() })
    }

    /// Burn's CPU backend (`flex`), the reference [`Trainer::step`] is checked against.
    pub fn cpu(w: &Weights) -> Result<Self, PerceptionError> {
        Self::new(crate::device().autodiff(), w)
    }

    /// One step, as [`Stepper::step`].
    pub fn step(&mut self, batch: &[Example], side: usize, lr: f64) -> Result<f64, PerceptionError> {
        use burn::optim::GradientsParams;
        use burn::tensor::{Tensor, TensorData};
        let Some(net) = self.net.take() else {
            return Err(PerceptionError::Device("a failed step lost the network".into()));
        };
        let (c, o, n) = (net.inputs(), crate::net::out_len(side), batch.len());
        if let Err(e) = crate::backprop::check_batch(batch, c, side) {
            self.net = Some(net);
            return Err(e);
        }
        let cat = |f: for<'e> fn(&'e Example<'e>) -> &'e [f32]| -> Vec<f32> {
            batch.iter().flat_map(|e| f(e).iter().copied()).collect()
        };
        let tensor = |v: Vec<f32>, s: [usize; 4]| Tensor::<4>::from_data(TensorData::new(v, s), &self.device);
        let loss = crate::net::soft_bce_with_logits(
            net.forward(tensor(cat(|e| e.input), [n, c, side, side])),
            tensor(cat(|e| e.target), [n, ANGLES, o, o]),
            tensor(cat(|e| e.mask), [n, ANGLES, o, o]),
        );
        let l = loss.clone().into_scalar::<f32>() as f64;
        let grads = GradientsParams::from_grads(loss.backward(), &net);
        self.net = Some(self.optim.step(lr, net, grads));
        Ok(l)
    }

    /// The weights now.
    pub fn weights(&self, input_mean: f32, input_std: f32) -> Weights {
        let net = self.net.as_ref().expect("a step puts the network back");
        Weights::from_net(net, input_mean, input_std)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_device_is_named_as_the_option_takes_it_and_an_unknown_one_is_refused_by_name() {
        for d in [TrainDevice::Cpu, TrainDevice::Wgpu] {
            assert_eq!(d.name().parse::<TrainDevice>().expect("parses"), d);
        }
        assert_eq!(TrainDevice::default(), TrainDevice::Cpu);
        let e = "cuda9".parse::<TrainDevice>().unwrap_err().to_string();
        assert!(e.contains("\"cuda9\"") && e.contains("cpu, wgpu"), "{e}");
    }

    #[cfg(not(feature = "wgpu"))]
    #[test]
    fn without_the_wgpu_feature_a_gpu_is_an_error_naming_the_feature() {
        let w = Weights::from_net(&GraspNet::new(&crate::device()), 0.0, 1.0);
        let e = Stepper::new(TrainDevice::Wgpu, &w).expect_err("refused").to_string();
        assert!(e.contains("--features wgpu"), "{e}");
    }

    /// Built with the wgpu backend (`.ci/run` runs this on Mesa's software Vulkan,
    /// lavapipe, where no GPU is present): three of burn's steps on the adapter from the
    /// same weights and batches as three of the CPU's agree with them to float rounding,
    /// and a bad batch is refused with its sizes named, the network kept.
    #[cfg(feature = "wgpu")]
    #[test]
    fn steps_on_a_wgpu_adapter_are_the_cpus_to_float_rounding() {
        use crate::reference::{examples, random_batch};
        let floats = |w: &Weights| w.tensors.iter().flat_map(crate::infer::values).collect::<Vec<f32>>();
        let device = crate::device();
        device.seed(5);
        let (side, c) = (40, 3);
        let start = Weights::from_net(&GraspNet::with_inputs(&device, c), 0.0, 1.0);
        let mut gpu = Stepper::new(TrainDevice::Wgpu, &start).expect("a wgpu adapter");
        println!("training on {}", gpu.runs_on());
        let mut cpu = Stepper::new(TrainDevice::Cpu, &start).expect("cpu");
        for step in 0..3 {
            let b = random_batch(3, c, side, 10 + step);
            let (g, l) =
                (gpu.step(&examples(&b), side, 1e-3).expect("gpu"), cpu.step(&examples(&b), side, 1e-3).expect("cpu"));
            assert!((g - l).abs() < 1e-5 * l.abs().max(1.0), "loss {g} on wgpu, {l} on the cpu");
        }
        let (a, b, w0) = (floats(&gpu.weights(0.0, 1.0)), floats(&cpu.weights(0.0, 1.0)), floats(&start));
        assert_eq!(a.len(), b.len());
        let err = a.iter().zip(&b).map(|(x, y)| (x - y).abs()).fold(0.0, f32::max);
        let moved = a.iter().zip(&w0).map(|(x, y)| (x - y).abs()).fold(0.0, f32::max);
        println!("three steps: the weights differ from the cpu's by up to {err:e}, moved by up to {moved:e}");
        assert!(err < 1e-5 && moved > 1e-3, "weights differ by up to {err}, moved {moved}");
        let bad = random_batch(2, c, 36, 1);
        let e = gpu.step(&examples(&bad), side, 1e-3).expect_err("wrong side").to_string();
        assert!(e.contains("40 x 40 crops of 3 channels"), "{e}");
        assert_eq!(floats(&gpu.weights(0.0, 1.0)), a, "a refused batch changed the network");
    }
}
