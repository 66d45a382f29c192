//! Dense grasp scores over a height map, and the policies that pick one grasp.

use burn::tensor::activation::sigmoid;
use burn::tensor::{Device, Tensor, TensorData};

use crate::PerceptionError;
use crate::heightmap::HeightMap;
use crate::infer::{FastNet, channels_last};
use crate::net::{ANGLES, CROP, GraspNet, STRIDE, Weights, out_len};

/// Grasp-height bins per proposal (FC-GQCNN used 16 depth bins; heights above the table
/// here, see [`depth_bins`]).
pub const DEPTH_BINS: usize = 8;

/// Grasp heights (TCP above the table) for a height map: `DEPTH_BINS` equal bins between the
/// lowest allowed TCP height and the highest point of the map (FC-GQCNN: between the lowest
/// object depth and the deepest pixel), at bin centres.
pub fn depth_bins(hm: &HeightMap, min_tcp_m: f32) -> Vec<f32> {
    let top = hm.h.iter().copied().fold(0.0f32, f32::max).clamp(min_tcp_m + 0.02, 0.25);
    let step = (top - min_tcp_m) / DEPTH_BINS as f32;
    (0..DEPTH_BINS).map(|i| min_tcp_m + (i as f32 + 0.5) * step).collect()
}

/// Angle of bin `k`, rad in [0, pi).
pub fn bin_angle(k: usize) -> f64 {
    (k as f64 + 0.5) * std::f64::consts::PI / ANGLES as f64
}

/// Angle bin of an angle (any value; grasps are symmetric under a half turn).
pub fn angle_bin(a: f64) -> usize {
    let a = a.rem_euclid(std::f64::consts::PI);
    ((a / std::f64::consts::PI * ANGLES as f64).floor() as usize).min(ANGLES - 1)
}

/// The network ready to run: burn's for crops, the inference pass ([`FastNet`]) for maps.
#[derive(Debug)]
pub struct Teacher {
    pub net: GraspNet,
    pub fast: FastNet,
    pub mean: f32,
    pub std: f32,
    pub device: Device,
}

/// Success probabilities over a height map: `p[((b * ANGLES + k) * oh + i) * ow + j]` for depth
/// bin b, angle bin k, output cell (i, j), whose grasp centre is corner (STRIDE i + CROP/2,
/// STRIDE j + CROP/2) of the height map.
#[derive(Debug, Clone)]
pub struct ScoreMap {
    pub oh: usize,
    pub ow: usize,
    pub p: Vec<f32>,
}

impl ScoreMap {
    pub fn get(&self, b: usize, k: usize, i: usize, j: usize) -> f32 {
        self.p[((b * ANGLES + k) * self.oh + i) * self.ow + j]
    }

    /// Height-map corner (row, col) of output cell (i, j).
    pub fn corner(i: usize, j: usize) -> (usize, usize) {
        (STRIDE * i + CROP / 2, STRIDE * j + CROP / 2)
    }
}

impl Teacher {
    pub fn from_weights(w: &Weights, device: Device) -> Result<Self, PerceptionError> {
        Ok(Self {
            net: w.to_net(&device)?,
            fast: FastNet::from_weights(w)?,
            mean: w.input_mean,
            std: w.input_std,
            device,
        })
    }

    /// Normalised network input for grasp height `z` from heights `h`.
    pub fn normalise(&self, z: f32, h: f32) -> f32 {
        (z - h - self.mean) / self.std
    }

    /// Scores every output cell, angle and depth bin of `hm` ([`FastNet::teacher_maps`]:
    /// the first layer once for all heights, the heights in parallel).
    pub fn score(&self, hm: &HeightMap, zs: &[f32]) -> ScoreMap {
        self.score_at(hm, zs, None)
    }

    /// [`Teacher::score`] on the output cells `keep` marks only, when given (the others
    /// `-inf`; [`FastNet::teacher_maps_at`]).
    pub fn score_at(&self, hm: &HeightMap, zs: &[f32], keep: Option<&[bool]>) -> ScoreMap {
        let g = hm.grid;
        let (oh, ow) = (out_len(g.rows), out_len(g.cols));
        let base: Vec<f32> = hm.h.iter().map(|&h| -h / self.std).collect();
        let offsets: Vec<f32> = zs.iter().map(|&z| (z - self.mean) / self.std).collect();
        ScoreMap { oh, ow, p: self.fast.teacher_maps_at(&base, g.rows, g.cols, &offsets, keep) }
    }

    /// [`Teacher::score`] through burn, one pass per grasp height on a thread of its own (the
    /// path before the inference pass; kept to compare the two).
    pub fn score_burn(&self, hm: &HeightMap, zs: &[f32]) -> ScoreMap {
        let g = hm.grid;
        let (oh, ow) = (out_len(g.rows), out_len(g.cols));
        let run = |z: f32| -> Vec<f32> {
            let x: Vec<f32> = hm.h.iter().map(|&h| self.normalise(z, h)).collect();
            let input = Tensor::<4>::from_data(TensorData::new(x, [1, 1, g.rows, g.cols]), &self.device);
            sigmoid(self.net.forward(input)).into_data().try_to_vec::<f32>().unwrap_or_default()
        };
        let p: Vec<f32> = std::thread::scope(|s| {
            let hs: Vec<_> = zs.iter().map(|&z| s.spawn(move || run(z))).collect();
            hs.into_iter().flat_map(|h| h.join().unwrap_or_else(|e| std::panic::resume_unwind(e))).collect()
        });
        ScoreMap { oh, ow, p }
    }

    /// Scores a batch of crops (already normalised, `[n, 1, CROP, CROP]` row-major): `[n, ANGLES]`.
    pub fn score_crops(&self, crops: Vec<f32>, n: usize) -> Vec<f32> {
        self.fast.crop_probabilities(&crops, n)
    }
}

/// Colour normalisation of the students' input: (c - 0.5) / 0.25, c in [0, 1].
pub const COLOUR_MEAN: f32 = 0.5;
pub const COLOUR_STD: f32 = 0.25;
/// Height normalisation of RGBD-ST's depth channel: h / 0.05 m.
pub const HEIGHT_STD: f32 = 0.05;

/// A student's colour input from a colour value in [0, 1].
pub fn colour_in(v: f32) -> f32 {
    (v - COLOUR_MEAN) / COLOUR_STD
}

/// RGBD-ST's depth input from a height above the table, m.
pub fn height_in(h: f32) -> f32 {
    h / HEIGHT_STD
}

/// A student network ready to run: RGB-ST (colour on the grid) or RGBD-ST (colour and
/// the height map).
#[derive(Debug)]
pub struct Student {
    pub net: GraspNet,
    pub fast: FastNet,
    pub channels: usize,
    pub device: Device,
}

impl Student {
    pub fn from_weights(w: &Weights, device: Device) -> Result<Self, PerceptionError> {
        let channels = w.channels()?;
        if channels == 1 {
            return Err(PerceptionError::Weights(format!("{:?} is the depth teacher, not a student", w.arch)));
        }
        Ok(Self { net: w.to_net(&device)?, fast: FastNet::from_weights(w)?, channels, device })
    }

    /// The network's input: colour (and RGBD-ST's heights) channel-major on the grid.
    fn input(&self, colour: &crate::colour::ColourMap, hm: Option<&HeightMap>) -> Result<Vec<f32>, PerceptionError> {
        let mut x: Vec<f32> = colour.c.iter().map(|v| colour_in(*v)).collect();
        if self.channels == 4 {
            let hm = hm.ok_or_else(|| PerceptionError::BadFrame("RGBD-ST needs the depth image".into()))?;
            x.extend(hm.h.iter().map(|h| height_in(*h)));
        }
        Ok(x)
    }

    /// Success probabilities `[ANGLES, oh, ow]` over the grid of `colour` (RGBD-ST also
    /// reads `hm`, on the same grid), by the inference pass ([`FastNet`]).
    pub fn score(
        &self,
        colour: &crate::colour::ColourMap,
        hm: Option<&HeightMap>,
    ) -> Result<Vec<f32>, PerceptionError> {
        let g = colour.grid;
        let x = self.input(colour, hm)?;
        Ok(self.fast.probabilities(&channels_last(&x, self.channels, g.rows, g.cols), g.rows, g.cols))
    }

    /// [`Student::score`] through burn (the path before the inference pass; kept to compare).
    pub fn score_burn(
        &self,
        colour: &crate::colour::ColourMap,
        hm: Option<&HeightMap>,
    ) -> Result<Vec<f32>, PerceptionError> {
        let g = colour.grid;
        let input = Tensor::<4>::from_data(
            TensorData::new(self.input(colour, hm)?, [1, self.channels, g.rows, g.cols]),
            &self.device,
        );
        Ok(sigmoid(self.net.forward(input)).into_data().try_to_vec::<f32>().unwrap_or_default())
    }
}
