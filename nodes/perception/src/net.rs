//! The depth grasp network: FC-GQCNN's design at Glint's scale.
//!
//! Input: a 32 x 32 crop of the height map at 3 mm per cell (9.6 cm, the open jaw and both
//! fingers), as `(grasp height - cell height - mean) / std`, which is FC-GQCNN's
//! "depth minus candidate grasp depth" for a top-down camera. Trunk: conv 5x5x16, max-pool 2,
//! conv 3x3x32, max-pool 2, conv 3x3x32; the fully connected layers are convolutions
//! (4x4x32 -> 64, 1x1 64 -> 64, 1x1 64 -> 16), so on a whole height map the network gives a
//! dense map at stride 4 cells (12 mm), 16 angle bins per cell (logits of success).
//! About 52 k parameters and 1.2 M multiply-adds per crop, sized by the CPU budget
//! (README: "The teacher network").

use burn::module::{Module, ModuleMapper, ModuleVisitor, Param};
use burn::nn::conv::{Conv2d, Conv2dConfig};
use burn::nn::pool::{MaxPool2d, MaxPool2dConfig};
use burn::tensor::activation::relu;
use burn::tensor::{Device, Tensor, TensorData};
use serde::{Deserialize, Serialize};

use crate::PerceptionError;

/// Crop side (receptive field), cells.
pub const CROP: usize = 32;
/// Output stride, cells.
pub const STRIDE: usize = 4;
/// Angle bins over [0, pi).
pub const ANGLES: usize = 16;

#[derive(Module, Debug)]
pub struct GraspNet {
    conv1: Conv2d,
    conv2: Conv2d,
    conv3: Conv2d,
    fc3: Conv2d,
    fc4: Conv2d,
    fc5: Conv2d,
    pool: MaxPool2d,
}

impl GraspNet {
    /// The depth teacher (one input channel).
    pub fn new(device: &Device) -> Self {
        Self::with_inputs(device, 1)
    }

    /// The same network on `channels` input channels (3: RGB-ST, 4: RGBD-ST): only the
    /// first layer widens, as in the paper's students.
    pub fn with_inputs(device: &Device, channels: usize) -> Self {
        let c = |i: usize, o: usize, k: usize| Conv2dConfig::new([i, o], [k, k]).init(device);
        Self {
            conv1: c(channels, 16, 5),
            conv2: c(16, 32, 3),
            conv3: c(32, 32, 3),
            fc3: c(32, 64, 4),
            fc4: c(64, 64, 1),
            fc5: c(64, ANGLES, 1),
            pool: MaxPool2dConfig::new([2, 2]).with_strides([2, 2]).init(),
        }
    }

    /// Input channels of the first layer.
    pub fn inputs(&self) -> usize {
        self.conv1.weight.val().dims()[1]
    }

    /// `[n, c, h, w]` normalised input -> `[n, 16, (h - 32) / 4 + 1, ...]` logits.
    pub fn forward(&self, x: Tensor<4>) -> Tensor<4> {
        let x = self.pool.forward(relu(self.conv1.forward(x)));
        let x = self.pool.forward(relu(self.conv2.forward(x)));
        let x = relu(self.conv3.forward(x));
        let x = relu(self.fc3.forward(x));
        let x = relu(self.fc4.forward(x));
        self.fc5.forward(x)
    }
}

/// Output cells along a side of `n` input cells.
pub fn out_len(n: usize) -> usize {
    if n < CROP { 0 } else { (((n - 4) / 2 - 2) / 2 - 2) - 3 }
}

/// Weights and input normalisation, as saved to disk (CBOR).
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Weights {
    pub schema: u32,
    pub arch: String,
    pub input_mean: f32,
    pub input_std: f32,
    /// Float parameters in module order: shape and little-endian f32 values.
    pub tensors: Vec<NamedTensor>,
}

/// One parameter tensor: its shape and little-endian f32 values.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct NamedTensor {
    pub shape: Vec<usize>,
    #[serde(with = "serde_bytes")]
    pub values: Vec<u8>,
}

/// The teacher's architecture (depth only).
pub const ARCH: &str = "glint-fcgq-32x3mm-v1";
/// RGB-ST's (3 channels: colour on the workspace grid).
pub const ARCH_RGB: &str = "glint-fcgq-32x3mm-rgb-v1";
/// RGBD-ST's (4 channels: colour and the height map).
pub const ARCH_RGBD: &str = "glint-fcgq-32x3mm-rgbd-v1";

/// The architecture name of a network with `channels` inputs.
pub fn arch_of(channels: usize) -> Option<&'static str> {
    match channels {
        1 => Some(ARCH),
        3 => Some(ARCH_RGB),
        4 => Some(ARCH_RGBD),
        _ => None,
    }
}

struct Collect(Vec<NamedTensor>);
impl ModuleVisitor for Collect {
    fn visit_float<const D: usize>(&mut self, param: &Param<Tensor<D>>) {
        let t = param.val();
        let shape = t.dims().to_vec();
        let v: Vec<f32> = t.into_data().try_to_vec::<f32>().unwrap_or_default();
        self.0.push(NamedTensor { shape, values: v.iter().flat_map(|x| x.to_le_bytes()).collect() });
    }
}

struct Assign {
    tensors: std::vec::IntoIter<NamedTensor>,
    error: Option<String>,
}
impl ModuleMapper for Assign {
    fn map_float<const D: usize>(&mut self, param: Param<Tensor<D>>) -> Param<Tensor<D>> {
        let Some(NamedTensor { shape, values: bytes }) = self.tensors.next() else {
            self.error.get_or_insert("weights file has fewer tensors than the network".into());
            return param;
        };
        let want = param.val().dims().to_vec();
        if shape != want || bytes.len() != 4 * want.iter().product::<usize>() {
            self.error.get_or_insert(format!("weights tensor of shape {shape:?} where the network has {want:?}"));
            return param;
        }
        let v: Vec<f32> = bytes.chunks_exact(4).map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]])).collect();
        param.map(|t| {
            let dims: [usize; D] = t.dims();
            // A parameter of an autodiff network stays one gradients are taken of.
            let tracked = t.is_require_grad();
            Tensor::from_data(TensorData::new(v, dims), &t.device()).set_require_grad(tracked)
        })
    }
}

impl Weights {
    pub fn from_net(net: &GraspNet, input_mean: f32, input_std: f32) -> Self {
        let mut c = Collect(Vec::new());
        net.visit(&mut c);
        let arch = arch_of(net.inputs()).unwrap_or("glint-fcgq-32x3mm-unknown");
        Self { schema: 1, arch: arch.into(), input_mean, input_std, tensors: c.0 }
    }

    /// Input channels of the architecture named in the file.
    pub fn channels(&self) -> Result<usize, PerceptionError> {
        (1..=4).find(|c| arch_of(*c) == Some(self.arch.as_str())).ok_or_else(|| {
            PerceptionError::Weights(format!(
                "architecture {:?}, this build runs {ARCH:?}, {ARCH_RGB:?} and {ARCH_RGBD:?}",
                self.arch
            ))
        })
    }

    pub fn to_net(&self, device: &Device) -> Result<GraspNet, PerceptionError> {
        let channels = self.channels()?;
        let n = self.tensors.len();
        let mut a = Assign { tensors: self.tensors.clone().into_iter(), error: None };
        let net = GraspNet::with_inputs(device, channels).map(&mut a);
        if let Some(e) = a.error {
            return Err(PerceptionError::Weights(e));
        }
        if a.tensors.next().is_some() {
            return Err(PerceptionError::Weights(format!("weights file has {n} tensors, more than the network")));
        }
        Ok(net)
    }

    pub fn save(&self, path: &std::path::Path) -> Result<(), PerceptionError> {
        let mut buf = Vec::new();
        ciborium::into_writer(self, &mut buf).map_err(|e| PerceptionError::Weights(e.to_string()))?;
        std::fs::write(path, buf).map_err(|e| PerceptionError::Weights(format!("{}: {e}", path.display())))
    }

    pub fn load(path: &std::path::Path) -> Result<Self, PerceptionError> {
        let bytes = std::fs::read(path).map_err(|e| PerceptionError::Weights(format!("{}: {e}", path.display())))?;
        ciborium::from_reader(&bytes[..]).map_err(|e| PerceptionError::Weights(format!("{}: {e}", path.display())))
    }
}

/// [`soft_bce_with_logits`]'s weighted sum (not yet divided by the mask's sum) on plain
/// values, in f64 and in order: the held-out and validation losses, which must be the same
/// bits at every run (burn's f32 sum was not).
pub fn masked_bce_sum(logits: &[f32], target: &[f32], mask: &[f32]) -> f64 {
    logits
        .iter()
        .zip(target)
        .zip(mask)
        .map(|((&x, &t), &m)| {
            let (x, t, m) = (f64::from(x), f64::from(t), f64::from(m));
            m * (x.max(0.0) - x * t + (-x.abs()).exp().ln_1p())
        })
        .sum()
}

/// Binary cross-entropy with soft targets on logits, numerically stable:
/// `max(x, 0) - x t + ln(1 + e^-|x|)`, weighted by `mask` and averaged over the mask's sum.
pub fn soft_bce_with_logits<const D: usize>(logits: Tensor<D>, target: Tensor<D>, mask: Tensor<D>) -> Tensor<1> {
    let per = logits.clone().clamp_min(0.0) - logits.clone() * target + (logits.abs().neg().exp() + 1.0).log();
    let denom = mask.clone().sum().clamp_min(1e-6);
    (per * mask).sum() / denom
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::device;

    #[test]
    fn the_plain_masked_loss_is_burns_masked_mean_times_the_masks_sum() {
        let mut rng = glint_shared::rng::Rng::new(3);
        let n = 4 * ANGLES;
        let logits: Vec<f32> = (0..n).map(|_| rng.uniform(-3.0, 3.0) as f32).collect();
        let target: Vec<f32> = (0..n).map(|_| rng.uniform(0.0, 1.0) as f32).collect();
        let mask: Vec<f32> = (0..n).map(|i| if i % 3 == 0 { 0.0 } else { 1.0 }).collect();
        let d = device();
        let t = |v: &[f32]| Tensor::<2>::from_data(TensorData::new(v.to_vec(), [4, ANGLES]), &d);
        let burn = soft_bce_with_logits(t(&logits), t(&target), t(&mask)).into_scalar::<f32>() as f64;
        let msum: f64 = mask.iter().map(|&m| f64::from(m)).sum();
        let plain = masked_bce_sum(&logits, &target, &mask);
        assert!((plain / msum - burn).abs() < 1e-6 * burn, "plain {} burn {burn}", plain / msum);
        // A masked-out element adds nothing, whatever its logit.
        let mut far = logits.clone();
        far[0] = 1e3;
        assert_eq!(masked_bce_sum(&far, &target, &mask), plain);
    }
}
