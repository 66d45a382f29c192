//! Glint perception: the depth teacher (an FC-GQCNN-style network in burn), the metric
//! height map every frame is resampled to, the grasp policies, and the `propose` node.

pub mod backprop;
pub mod colour;
pub mod dataset;
pub mod device;
pub mod heightmap;
pub mod infer;
pub mod matmul;
pub mod net;
pub mod node;
pub mod pairs;
pub mod policy;
pub mod propose;
pub mod reference;
pub mod seen;
pub mod student;
pub mod train;

pub use heightmap::{Grid, HeightMap};
pub use propose::{Choice, METHODS, Method, Perception, Policy};

/// What perception can fail on.
#[derive(Debug, thiserror::Error)]
pub enum PerceptionError {
    #[error("bad frame: {0}")]
    BadFrame(String),
    #[error("unknown method {0:?} (known: {known})", known = glint_shared::method::Method::NAMES.join(", "))]
    UnknownMethod(String),
    #[error("unknown policy {0:?} (known: {known})", known = glint_shared::method::PolicyName::NAMES.join(", "))]
    UnknownPolicy(String),
    #[error("policy: {0}")]
    BadPolicy(String),
    #[error("weights: {0}")]
    Weights(String),
    #[error("data: {0}")]
    Data(String),
    #[error("training device: {0}")]
    Device(String),
}

/// The burn device perception runs on: the pure-Rust `flex` CPU backend (`docs/sources.md` (burn on this machine):
/// 13x faster than `ndarray` in training here, comparable in inference).
pub fn device() -> burn::tensor::Device {
    burn::tensor::Device::flex()
}
