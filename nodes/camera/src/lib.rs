//! `glint-camera`: the simulated overhead RGB-D camera.
//!
//! - [`model`]: the pinhole camera and its IR projector;
//! - [`scene`]: the scene state as ray-castable surfaces with optics;
//! - [`light`]: lighting scenarios as calibrated point lights;
//! - [`shade`]: colour (diffuse with shadows, glass, metal);
//! - [`sensor`]: the structured-light depth sensor and its constants;
//! - [`pattern`]: the projector's dot pattern;
//! - [`ir`]: the IR image under the projector (glass, metal, photons, noise);
//! - [`matcher`]: block matching, disparity and depth as the sensor computes them;
//! - [`render`]: the per-pixel renderer, exposure and noise;
//! - [`output`]: PNG and JSON files people can open;
//! - [`node`]: the Zenoh adapter (`camera/capture`).

pub mod ir;
pub mod light;
pub mod matcher;
pub mod model;
pub mod node;
pub mod output;
pub mod pattern;
pub mod render;
pub mod revolved;
pub mod scene;
pub mod sensor;
pub mod shade;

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
    Scene(String),
    #[error("cannot write {path}: {reason}")]
    Write { path: String, reason: String },
}
