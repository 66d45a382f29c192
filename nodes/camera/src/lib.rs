//! `glint-camera`: the simulated overhead RGB-D camera.
//!
//! - [`model`]: the pinhole camera and its IR projector;
//! - [`scene`]: the scene state as ray-castable surfaces with optics;
//! - [`light`]: lighting scenarios as calibrated point lights;
//! - [`shade`]: colour (diffuse with soft shadows, glass, metal);
//! - [`room`]: the lab around the cell that reflections and refractions see;
//! - [`table`]: procedural work surfaces (wood, laminate, fabric, board);
//! - [`caustics`]: the lights' light bent by glass and metal onto the table;
//! - [`optics`]: reflection, refraction, Fresnel, the walk through a glass body;
//! - [`photons`]: photon maps (IR and colour);
//! - [`floors`]: `floor` and the fractional part without libm calls, the library's bits;
//! - [`rgb`]: the colour camera (lens blur, Bayer noise, demosaicing, white balance);
//! - [`sensor`]: the structured-light depth sensor and its constants;
//! - [`pattern`]: the projector's dot pattern;
//! - [`ir`]: the IR image under the projector (glass, metal, photons, noise);
//! - [`matcher`]: block matching, disparity and depth as the sensor computes them;
//! - [`render`]: the per-pixel renderer, exposure and noise;
//! - [`output`]: PNG and JSON files people can open;
//! - [`node`]: the Zenoh adapter (`camera/capture`).

pub mod caustics;
pub mod convex;
pub mod floors;
pub mod ir;
pub mod light;
pub mod matcher;
pub mod model;
pub mod node;
pub mod optics;
pub mod output;
pub mod pattern;
pub mod photons;
pub mod render;
pub mod revolved;
pub mod rgb;
pub mod room;
pub mod scene;
pub mod sensor;
pub mod shade;
pub mod table;

pub use render::{Render, Renderer};

/// Why a frame could not be made.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum CameraError {
    #[error("bad intrinsics: {0}")]
    Intrinsics(String),
    #[error("bad camera pose: {0}")]
    Pose(String),
    #[error("unknown lighting scenario: {0}")]
    Scenario(String),
    #[error("bad scene: {0}")]
    Scene(#[from] scene::SceneError),
    #[error("bad frame: {0}")]
    Frame(#[from] glint_shared::msg::FrameSizeError),
    #[error("the robot's model: {0}")]
    Robot(String),
    #[error("cannot write {path}: {reason}")]
    Write { path: String, reason: String },
}
