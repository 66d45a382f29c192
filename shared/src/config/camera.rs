//! `[camera]`: the overhead RGB-D camera.

use serde::{Deserialize, Serialize};

/// The overhead RGB-D camera (an ASUS Xtion Pro Live by default).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct CameraConfig {
    pub width_px: u32,
    pub height_px: u32,
    /// Focal lengths and principal point, px. The defaults follow from 58 x 45 degrees.
    pub fx_px: f64,
    pub fy_px: f64,
    pub cx_px: f64,
    pub cy_px: f64,
    /// Optical centre in the world frame, m.
    pub position_m: [f64; 3],
    /// The point the optical axis goes through.
    pub look_at_m: [f64; 3],
    /// World direction that appears toward the top of the image.
    pub image_up: [f64; 3],
    /// IR projector offset along the image x axis, m (PrimeSense: 75 mm).
    pub projector_baseline_m: f64,
    /// Depth outside this range reads 0, m.
    pub min_range_m: f64,
    pub max_range_m: f64,
    /// "fixed" (brightness follows the light) or "auto" (mean brightness held constant).
    pub exposure: Exposure,
    /// Fixed exposure: illuminance at which a white (0.8) surface reads 0.8 linear, lux.
    pub reference_lux: f64,
    /// Electrons at code 1.0 (sets the shot noise; 700 matches the red channel's noise on
    /// the real PrimeSense frames' board, docs/camera.md).
    pub full_well_e: f64,
    /// Read noise, electrons.
    pub read_noise_e: f64,
    /// Blur of the lens and the optical low-pass filter before the Bayer mosaic
    /// (Gaussian sigma, px); demosaicing adds its own.
    pub lens_blur_px: f64,
}

/// Exposure mode of the colour camera.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Exposure {
    Fixed,
    Auto,
}

impl Default for CameraConfig {
    fn default() -> Self {
        // 640 x 480 with 58 x 45 degrees: fx = 320 / tan 29 deg, fy = 240 / tan 22.5 deg.
        Self {
            width_px: 640,
            height_px: 480,
            fx_px: 577.3,
            fy_px: 579.4,
            cx_px: 319.5,
            cy_px: 239.5,
            position_m: [0.0, 0.0, 0.7],
            look_at_m: [0.0, 0.0, 0.0],
            image_up: [-1.0, 0.0, 0.0],
            projector_baseline_m: 0.075,
            min_range_m: 0.4,
            max_range_m: 3.5,
            exposure: Exposure::Fixed,
            reference_lux: 500.0,
            full_well_e: 700.0,
            read_noise_e: 5.0,
            lens_blur_px: 0.3,
        }
    }
}

/// The work-surface families the colour camera renders (`glint_camera::table::Family`).
pub const TABLE_SURFACES: [&str; 5] = ["oak", "walnut", "laminate", "fabric", "board"];
