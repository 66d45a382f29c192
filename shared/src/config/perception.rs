//! `[perception]`: the networks' weights and the fusion's grasp height.

use serde::{Deserialize, Serialize};

/// The perception node.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PerceptionConfig {
    /// Weights of the depth teacher (relative paths from the working directory).
    pub teacher_weights: String,
    /// Weights of the students (RGB-ST, RGBD-ST); a missing file leaves its methods
    /// answering that the weights are missing, the node still serves the others.
    pub rgb_st_weights: String,
    pub rgbd_st_weights: String,
    /// Fusion (`rgbd-m`, `adaptive`) grasps at the teacher's grasp height where the grasp
    /// centre has depth (true), or always with the guarded descent (false, the default), as
    /// the paper's RGBD-M (its fused grasps have no height; choosing one from both
    /// modalities is its named future work).
    pub fused_grasp_height: bool,
}

impl Default for PerceptionConfig {
    fn default() -> Self {
        Self {
            teacher_weights: "models/teacher/weights.cbor".into(),
            rgb_st_weights: "models/rgb-st/weights.cbor".into(),
            rgbd_st_weights: "models/rgbd-st/weights.cbor".into(),
            fused_grasp_height: false,
        }
    }
}
