//! The depth sensor: PrimeSense-class structured light, simulated as the sensor computes
//! it (`docs/sources.md` (The depth sensor)). A projector 75 mm along image x casts a fixed dot
//! pattern ([`crate::pattern`]); its light is traced through glass and off metal onto
//! diffuse surfaces and the IR image the camera sees is rendered with sensor noise
//! ([`crate::ir`]); depth comes only from matching that image against the reference
//! pattern ([`crate::matcher`]). No per-material failure probability exists: holes,
//! see-through depth on glass and wrong depth by interreflection come out of the
//! matching.
//!
//! # Where the constants come from
//! Published figures, then opaque scenes only (`glint check sensor` prints the figures;
//! glass and metal are predictions, never tuned toward):
//! - window 9 x 9 and 1/8 px disparity: the PrimeSense chip (§7, Landau et al. 2016);
//! - IR noise: Landau et al.'s measured speckle Gamma(4.54, 0.196) and read noise
//!   N(-0.126, 10.4) in 10-bit units;
//! - dots: one per 3 x 3 px cell (~0.11 dots/px, Kinect v1's ~34,000 dots over
//!   640 x 480); their blur (Gaussian sigma 0.9 px) is set so that the table's depth
//!   noise at 0.7 m is Nguyen et al.'s 1.37 mm (§2): sigma 0.6 px gives 0.87 mm,
//!   0.8 px 1.18 mm, 0.9 px 1.39 mm;
//! - projector power: a dot's peak on the table reads about 400 of 1023, so that read
//!   noise is small against it and metal glints saturate;
//! - contrast floor 30 (three times the read noise's sigma: a window of noise alone
//!   never passes); the centre test (a 5 x 5 centre with that contrast) is what leaves
//!   the projector-shadow bands beside objects empty, as real sensors do, instead of
//!   filling them from the lit neighbours;
//! - correlation floor 0.5: the lowest that still leaves the projector-shadow band
//!   beside an opaque object about as wide as its geometric shadow (f b (1/z_top -
//!   1/z_table), 4-8 px for our objects) instead of filling it with the lit side's
//!   depth: 0.3 leaves 1.3-1.7 px of a band, 0.4 3.6 px, 0.5 5.3 px; a uniqueness ratio
//!   of 0.9 (a second peak that close is ambiguous) barely matters on opaque scenes;
//! - centred windows only (`shift` 0), set by the projector-shadow bands: shiftable
//!   windows (the best of the windows within `shift` px, a standard stereo remedy for
//!   depth edges) match the edge ring of small objects (opaque within 1 cm 0.750 at 0,
//!   0.866 at 2, 0.832 at 4) but fill the shadow bands that real sensors leave empty
//!   (3.4 px on the far side at 0, 1.0 px at 2, 0.9 px at 4) and, as a prediction, read
//!   the table through glass on far more pixels than real sensors do (behind the
//!   surface 0.31 at 0, 0.53 at 2, 0.71 at 4, against about a quarter);
//! - bent light is sampled by 2 x 2 projector sub-rays per projector pixel: a sampling
//!   constant, set by convergence (3 x 3 changes no `glint check sensor` figure by more
//!   than 0.002 and costs twice as much).

use crate::ir::IrOptics;
use crate::matcher::{MatchParams, Reference};
use crate::model::CameraModel;
use crate::pattern::DotPattern;

/// Every constant of the structured-light sensor.
#[derive(Debug, Clone, Copy)]
pub struct StructuredLight {
    /// One dot per cell of this side, projector px.
    pub dot_cell_px: f64,
    /// Dot blur, projector px.
    pub dot_sigma_px: f64,
    pub optics: IrOptics,
    /// IR speckle Gamma(shape, scale) and additive read noise N(mean, sigma), 10-bit.
    pub speckle_shape: f64,
    pub speckle_scale: f64,
    pub read_mean: f64,
    pub read_sigma: f64,
    /// Depth band the chip searches, m (the table at 0.7 m and objects up to 25 cm).
    pub search_near_m: f64,
    pub search_far_m: f64,
    pub window: usize,
    pub centre: usize,
    /// Shiftable windows, px (see [`MatchParams::shift`]).
    pub shift: usize,
    pub min_contrast: f32,
    pub min_ncc: f32,
    pub uniqueness: f32,
    pub min_island_px: usize,
    pub step_px: f32,
}

impl Default for StructuredLight {
    fn default() -> Self {
        Self {
            dot_cell_px: 3.0,
            dot_sigma_px: 0.9,
            optics: IrOptics { power: 1300.0, photon_sub: 2, photon_sigma_m: 5e-4, min_weight: 0.01, metal_rays: 4 },
            speckle_shape: 4.54,
            speckle_scale: 0.196,
            read_mean: -0.126,
            read_sigma: 10.4,
            search_near_m: 0.45,
            search_far_m: 0.95,
            window: 9,
            centre: 5,
            shift: 0,
            min_contrast: 30.0,
            min_ncc: 0.5,
            uniqueness: 0.9,
            min_island_px: 20,
            step_px: 0.125,
        }
    }
}

/// The sensor of one camera: its constants, its pattern and the matcher's reference.
/// After changing `params`, make it again with [`Sensor::new`].
#[derive(Debug, Clone)]
pub struct Sensor {
    pub params: StructuredLight,
    pub pattern: DotPattern,
    pub reference: Reference,
    /// f b, px m.
    pub fb: f64,
}

impl Sensor {
    pub fn new(model: &CameraModel, params: StructuredLight) -> Self {
        let fb = model.intrinsics.fx * (model.projector - nalgebra::Point3::from(model.pose.translation.vector)).norm();
        let d_max = (fb / params.search_near_m).ceil() as i32 + 2;
        let (w, h) = (model.intrinsics.width as i32, model.intrinsics.height as i32);
        let margin = 16;
        let u0 = -(d_max + margin);
        let pattern = DotPattern::new(
            u0,
            -margin,
            (w + margin - u0) as usize,
            (h + 2 * margin) as usize,
            params.dot_cell_px,
            params.dot_sigma_px,
        );
        let (w, h) = (model.intrinsics.width as usize, model.intrinsics.height as usize);
        let reference = Reference::new(&pattern, w, h, &match_params(&params, fb));
        Self { params, pattern, reference, fb }
    }

    pub fn match_params(&self) -> MatchParams {
        match_params(&self.params, self.fb)
    }

    /// Depth (m, 0 = none) from a matched disparity, within the camera's range.
    pub fn depth(&self, cam: &CameraModel, disparity: f32) -> f32 {
        if disparity <= 0.0 {
            return 0.0;
        }
        let z = self.fb / disparity as f64;
        if z < cam.min_range_m || z > cam.max_range_m { 0.0 } else { z as f32 }
    }
}

/// The matcher's settings for sensor constants `p` and f b.
fn match_params(p: &StructuredLight, fb: f64) -> MatchParams {
    MatchParams {
        window: p.window,
        centre: p.centre,
        shift: p.shift,
        d_min: (fb / p.search_far_m).floor() as i32,
        d_max: (fb / p.search_near_m).ceil() as i32,
        min_contrast: p.min_contrast,
        min_ncc: p.min_ncc,
        uniqueness: p.uniqueness,
        min_island_px: p.min_island_px,
        step_px: p.step_px,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_published_sensor_constants_are_the_ones_in_use() {
        let p = StructuredLight::default();
        // PrimeSense chip: 9 x 9 window, 1/8 px disparity (sensor.md §2, §7).
        assert_eq!((p.window, p.step_px), (9, 0.125));
        // Landau et al. 2016's IR noise, 10-bit units.
        assert_eq!((p.speckle_shape, p.speckle_scale, p.read_mean, p.read_sigma), (4.54, 0.196, -0.126, 10.4));
        // Calibrated on opaque data (see the module doc).
        assert_eq!(
            (p.dot_cell_px, p.dot_sigma_px, p.min_ncc, p.uniqueness, p.min_contrast, p.centre, p.shift),
            (3.0, 0.9, 0.5, 0.9, 30.0, 5, 0)
        );
        // Sampling of bent light, converged (see the module doc).
        assert_eq!((p.optics.photon_sub, p.optics.metal_rays, p.optics.photon_sigma_m), (2, 4, 5e-4));
        let m = CameraModel::from_config(&glint_shared::config::CameraConfig::default()).expect("camera");
        let s = Sensor::new(&m, p);
        assert!((s.fb - 577.3 * 0.075).abs() < 1e-9, "f b from the 75 mm baseline");
        // The search band covers the table (0.7 m) and objects up to 25 cm.
        let mp = s.match_params();
        assert!(mp.d_min as f64 <= s.fb / 0.7 && mp.d_max as f64 >= s.fb / 0.45);
    }
}
