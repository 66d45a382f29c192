//! Paired RGB-D images for supervision transfer (the paper §III): colour and depth of
//! opaque training scenes, kept only where the teacher can trust the depth, labelled by
//! the teacher, and the augmented crops the students learn from.
//!
//! Labels are the teacher's success probability, max over grasp heights, for every output
//! cell and angle bin of an image's workspace grid, computed once per image. Augmentation
//! happens when a crop is drawn: 32 rotations about the crop's centre (11.25 degrees
//! apart, exactly one angle bin), a mirror, a crop position and colour jitter. The labels
//! of a rotated crop are the image's labels read at the rotated grasp centres (bilinear
//! between output cells) with the angle bins shifted, not the teacher run again on the
//! rotated depth: rotating by whole bins makes the angle part exact, and one teacher pass
//! per image instead of 32 keeps labelling inside the time budget (eight grasp heights
//! per pass).

use std::path::Path;

use serde::{Deserialize, Serialize};

use glint_shared::rng::Rng;

use glint_shared::msg::RgbdFrame;

use crate::PerceptionError;
use crate::colour::{ColourMap, UNSEEN};
use crate::heightmap::{Grid, HeightMap};
use crate::net::{ANGLES, CROP, STRIDE, out_len};
use crate::policy::{DEPTH_BINS, ScoreMap, Teacher, colour_in, depth_bins, height_in};
use crate::seen::Rays;

/// Rotations of the augmentation (the paper: 32), 360 / 32 = 11.25 degrees: half an
/// angle bin's period, so each step shifts the bins by exactly one.
pub const ROTATIONS: u32 = 32;
/// A cell counts as part of an object when it stands this far above the table, m.
pub const OBJECT_M: f32 = 0.004;
/// One paired image on the workspace grid.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct PairImage {
    /// Reset and capture seed, objects on the table, illuminance at the centre.
    pub seed: u64,
    pub objects: u32,
    pub lux: f32,
    /// Depth validity over the object regions (the D -> D' filter's figure).
    pub validity: f32,
    /// Colour, channel-major, in 1/255.
    #[serde(with = "serde_bytes")]
    pub colour: Vec<u8>,
    /// The height the camera sees on each cell's ray (the seen point's height over the
    /// teacher's height map, [`crate::seen`]), 0.1 mm, row-major.
    pub height_dmm: Vec<i16>,
    /// The teacher's max-over-height probability on the camera's rays, 1/255,
    /// `[ANGLES, oh, ow]`.
    #[serde(with = "serde_bytes")]
    pub labels: Vec<u8>,
}

impl PairImage {
    /// Labels one opaque scene's frame: its colour on the grid, the heights the camera sees
    /// on each cell's ray, and the teacher's max-over-heights probability read along the same
    /// rays (no parallax between the colour and its labels). `hm` is the frame's height map
    /// on the set's grid, `validity` its [`object_validity`].
    pub fn label(
        frame: &RgbdFrame,
        hm: &HeightMap,
        teacher: &Teacher,
        min_tcp_m: f32,
        seed: u64,
        objects: u32,
        validity: f32,
    ) -> Result<Self, PerceptionError> {
        let colour = ColourMap::from_frame(frame, &hm.grid)?;
        let map = teacher.score(hm, &depth_bins(hm, min_tcp_m));
        let rays = Rays::new(hm, &frame.camera_pose.to_isometry());
        let seen = rays.seen_heights();
        Ok(Self {
            seed,
            objects,
            lux: frame.lux as f32,
            validity,
            colour: colour.c.iter().map(|v| (v * 255.0).round() as u8).collect(),
            height_dmm: seen.h.iter().map(|h| (h * 1e4).round().clamp(-32768.0, 32767.0) as i16).collect(),
            labels: labels_on_rays(&map, DEPTH_BINS, &rays.output_cells(map.oh, map.ow)),
        })
    }
}

/// A paired data set: training and validation images on one grid.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct PairSet {
    pub grid: Grid,
    /// Workspace half sizes, m (crops are centred inside).
    pub half_size: [f64; 2],
    pub train: Vec<PairImage>,
    pub val: Vec<PairImage>,
}

impl PairSet {
    pub fn save(&self, path: &Path) -> Result<(), PerceptionError> {
        let mut buf = Vec::new();
        ciborium::into_writer(self, &mut buf).map_err(|e| PerceptionError::Data(e.to_string()))?;
        std::fs::write(path, buf).map_err(|e| PerceptionError::Data(format!("{}: {e}", path.display())))
    }

    pub fn load(path: &Path) -> Result<Self, PerceptionError> {
        let bytes = std::fs::read(path).map_err(|e| PerceptionError::Data(format!("{}: {e}", path.display())))?;
        let s: Self =
            ciborium::from_reader(&bytes[..]).map_err(|e| PerceptionError::Data(format!("{}: {e}", path.display())))?;
        let n = s.grid.rows * s.grid.cols;
        let nl = ANGLES * out_len(s.grid.rows) * out_len(s.grid.cols);
        for (i, im) in s.train.iter().chain(&s.val).enumerate() {
            if im.colour.len() != 3 * n || im.height_dmm.len() != n || im.labels.len() != nl {
                return Err(PerceptionError::Data(format!(
                    "{}: image {i} has {} colour, {} height and {} label values; the grid needs {}, {n} and {nl}",
                    path.display(),
                    im.colour.len(),
                    im.height_dmm.len(),
                    im.labels.len(),
                    3 * n
                )));
            }
        }
        Ok(s)
    }
}

/// Depth validity over the object regions of a frame: the share of grid cells inside the
/// workspace that are on or around an object (standing above the table, or without any
/// depth return, which on a table scene means an object the sensor lost or its shadow)
/// that do have a return. Opaque scenes score high; glass and mirror-like metal leave
/// whole regions without returns. `returns` and `height` are per cell (raw, before any
/// hole filling).
pub fn object_validity(returns: &[bool], height: &[f32], grid: &Grid, half_size: [f64; 2]) -> f32 {
    let (mut region, mut valid) = (0usize, 0usize);
    for r in 0..grid.rows {
        for c in 0..grid.cols {
            let (x, y) = grid.corner(r, c);
            let (x, y) = (x + grid.res / 2.0, y + grid.res / 2.0);
            if x.abs() > half_size[0] || y.abs() > half_size[1] {
                continue;
            }
            let i = r * grid.cols + c;
            if !returns[i] || height[i] > OBJECT_M {
                region += 1;
                valid += returns[i] as usize;
            }
        }
    }
    if region == 0 { 1.0 } else { valid as f32 / region as f32 }
}

/// World centres of an image's object cells (standing above the table) inside the
/// workspace.
pub fn object_cells(im: &PairImage, grid: &Grid, half_size: [f64; 2]) -> Vec<[f64; 2]> {
    let mut out = Vec::new();
    for r in 0..grid.rows {
        for c in 0..grid.cols {
            let (x, y) = grid.corner(r, c);
            let (x, y) = (x + grid.res / 2.0, y + grid.res / 2.0);
            if x.abs() <= half_size[0]
                && y.abs() <= half_size[1]
                && im.height_dmm[r * grid.cols + c] as f32 * 1e-4 > OBJECT_M
            {
                out.push([x, y]);
            }
        }
    }
    out
}

/// The teacher's success probability, max over grasp heights, `[ANGLES, oh, ow]`.
pub fn best_over_heights(map: &ScoreMap, depth_bins: usize) -> Vec<f32> {
    let per = ANGLES * map.oh * map.ow;
    (0..per).map(|i| (0..depth_bins).map(|b| map.p[b * per + i]).fold(0.0f32, f32::max)).collect()
}

/// Probabilities quantised to 1/255.
fn quantise(p: &[f32]) -> Vec<u8> {
    p.iter().map(|p| (p.clamp(0.0, 1.0) * 255.0).round() as u8).collect()
}

/// The teacher's labels on the camera's rays (what the students learn): each output cell
/// takes the label of the point its ray sees ([`crate::seen`]).
pub fn labels_on_rays(map: &ScoreMap, depth_bins: usize, cells: &crate::seen::RayCells) -> Vec<u8> {
    quantise(&cells.resample(&best_over_heights(map, depth_bins), ANGLES))
}

/// How one crop is drawn from an image.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Augment {
    /// Rotation in steps of 360 / ROTATIONS degrees, and a mirror (crop y flipped) first.
    pub rotation: u32,
    pub mirror: bool,
    /// Crop centre, world m.
    pub centre: [f64; 2],
    /// Colour jitter (the paper's hue, brightness and contrast): brightness gain,
    /// contrast about mid-grey, a hue rotation about the grey axis (rad), per-channel
    /// gains (a white-balance shift).
    pub brightness: f32,
    pub contrast: f32,
    pub hue_rad: f32,
    pub gains: [f32; 3],
}

/// The ranges of the colour jitter: brightness and contrast x [1 - a, 1 + a], hue
/// +-18 degrees (TransCG's +-0.05 of the hue circle, `docs/sources.md` (The colour camera and augmentation)), channel gains
/// x [1 - a, 1 + a].
pub const BRIGHTNESS_JITTER: f64 = 0.3;
pub const CONTRAST_JITTER: f64 = 0.3;
pub const HUE_JITTER_RAD: f64 = std::f64::consts::PI / 10.0;
pub const GAIN_JITTER: f64 = 0.1;

/// Rotates an RGB colour by `angle` about the grey axis (a hue shift that keeps grey).
pub fn rotate_hue(c: [f32; 3], angle: f32) -> [f32; 3] {
    if angle == 0.0 {
        return c;
    }
    let (s, co) = angle.sin_cos();
    let k = (1.0 - co) / 3.0;
    let r3 = s / 3f32.sqrt();
    let (a, b, d) = (co + k, k - r3, k + r3);
    [a * c[0] + b * c[1] + d * c[2], d * c[0] + a * c[1] + b * c[2], b * c[0] + d * c[1] + a * c[2]]
}

impl Augment {
    /// No rotation, mirror or jitter, centred at `centre`.
    pub fn plain(centre: [f64; 2]) -> Self {
        Self { rotation: 0, mirror: false, centre, brightness: 1.0, contrast: 1.0, hue_rad: 0.0, gains: [1.0; 3] }
    }

    /// A random draw: centred within 2 cm of a random cell of `near` (the image's object
    /// cells) three times in four, anywhere on the workspace otherwise (most of a table
    /// scene is bare table, where the teacher finds nothing to grasp).
    pub fn draw(rng: &mut Rng, half_size: [f64; 2], near: &[[f64; 2]]) -> Self {
        let anywhere = [rng.uniform(-half_size[0], half_size[0]), rng.uniform(-half_size[1], half_size[1])];
        let centre = if !near.is_empty() && rng.below(4) < 3 {
            let c = near[rng.below(near.len() as u64) as usize];
            [c[0] + rng.uniform(-0.02, 0.02), c[1] + rng.uniform(-0.02, 0.02)]
        } else {
            anywhere
        };
        Self {
            rotation: rng.below(ROTATIONS as u64) as u32,
            mirror: rng.below(2) == 1,
            centre,
            brightness: rng.uniform(1.0 - BRIGHTNESS_JITTER, 1.0 + BRIGHTNESS_JITTER) as f32,
            contrast: rng.uniform(1.0 - CONTRAST_JITTER, 1.0 + CONTRAST_JITTER) as f32,
            hue_rad: rng.uniform(-HUE_JITTER_RAD, HUE_JITTER_RAD) as f32,
            gains: [0; 3].map(|_| rng.uniform(1.0 - GAIN_JITTER, 1.0 + GAIN_JITTER) as f32),
        }
    }

    /// World position of crop-local offset (dx, dy) (x along crop columns, y along rows).
    fn world(&self, dx: f64, dy: f64) -> [f64; 2] {
        let dy = if self.mirror { -dy } else { dy };
        let a = self.rotation as f64 * std::f64::consts::TAU / ROTATIONS as f64;
        let (s, c) = a.sin_cos();
        [self.centre[0] + c * dx - s * dy, self.centre[1] + s * dx + c * dy]
    }

    /// The image's angle bin for the crop's bin `k`.
    pub fn bin(&self, k: usize) -> usize {
        let k = if self.mirror { ANGLES - 1 - k } else { k };
        (k + self.rotation as usize) % ANGLES
    }
}

/// A crop ready for a network: input `[channels, side, side]`, soft targets and a mask
/// `[ANGLES, o, o]` with o = out_len(side).
#[derive(Debug, Clone)]
pub struct Crop {
    pub input: Vec<f32>,
    pub target: Vec<f32>,
    pub mask: Vec<f32>,
}

/// Bilinear read of a row-major cell field at fractional cell coordinates (cell centres at
/// integers); `None` outside.
fn bilinear(f: impl Fn(usize) -> f32, rows: usize, cols: usize, r: f64, c: f64) -> Option<f32> {
    if !(r >= 0.0 && c >= 0.0 && r <= (rows - 1) as f64 && c <= (cols - 1) as f64) {
        return None;
    }
    let (r0, c0) = ((r.floor() as usize).min(rows.saturating_sub(2)), (c.floor() as usize).min(cols.saturating_sub(2)));
    let (fr, fc) = ((r - r0 as f64) as f32, (c - c0 as f64) as f32);
    let at = |rr: usize, cc: usize| f(rr * cols + cc);
    let top = at(r0, c0) * (1.0 - fc) + at(r0, c0 + 1) * fc;
    let bottom = at(r0 + 1, c0) * (1.0 - fc) + at(r0 + 1, c0 + 1) * fc;
    Some(top * (1.0 - fr) + bottom * fr)
}

/// Draws crop `a` of side `side` cells from `im` for a network of `channels` inputs
/// (3: colour; 4: colour and height).
pub fn crop(im: &PairImage, grid: &Grid, a: &Augment, side: usize, channels: usize) -> Crop {
    let n = grid.rows * grid.cols;
    let res = grid.res;
    let half = side as f64 / 2.0;
    let mut input = vec![0f32; channels * side * side];
    for r in 0..side {
        for c in 0..side {
            let [x, y] = a.world((c as f64 + 0.5 - half) * res, (r as f64 + 0.5 - half) * res);
            // Cell coordinates with centres at integers.
            let (gr, gc) = ((y - grid.y0) / res - 0.5, (x - grid.x0) / res - 0.5);
            let o = r * side + c;
            let rgb = [0, 1, 2].map(|ch| {
                let v =
                    bilinear(|i| im.colour[ch * n + i] as f32 / 255.0, grid.rows, grid.cols, gr, gc).unwrap_or(UNSEEN);
                ((v - 0.5) * a.contrast + 0.5) * a.brightness
            });
            let rgb = rotate_hue(rgb, a.hue_rad);
            for ch in 0..3 {
                input[ch * side * side + o] = colour_in((rgb[ch] * a.gains[ch]).clamp(0.0, 1.0));
            }
            if channels == 4 {
                let h = bilinear(|i| im.height_dmm[i] as f32 * 1e-4, grid.rows, grid.cols, gr, gc).unwrap_or(0.0);
                input[3 * side * side + o] = height_in(h);
            }
        }
    }
    let o = out_len(side);
    let (oh, ow) = (out_len(grid.rows), out_len(grid.cols));
    let mut target = vec![0f32; ANGLES * o * o];
    let mut mask = vec![0f32; ANGLES * o * o];
    for i in 0..o {
        for j in 0..o {
            // The grasp centre of output cell (i, j) is crop corner (STRIDE i + CROP/2, ...).
            let (cr, cc) = ((STRIDE * i + CROP / 2) as f64, (STRIDE * j + CROP / 2) as f64);
            let [x, y] = a.world((cc - half) * res, (cr - half) * res);
            // The image's output cell coordinates of that point.
            let (li, lj) = (
                ((y - grid.y0) / res - (CROP / 2) as f64) / STRIDE as f64,
                ((x - grid.x0) / res - (CROP / 2) as f64) / STRIDE as f64,
            );
            for k in 0..ANGLES {
                let kb = a.bin(k);
                let field = |q: usize| im.labels[kb * oh * ow + q] as f32 / 255.0;
                if let Some(p) = bilinear(field, oh, ow, li, lj) {
                    let q = (k * o + i) * o + j;
                    target[q] = p;
                    mask[q] = 1.0;
                }
            }
        }
    }
    Crop { input, target, mask }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn image(grid: &Grid) -> PairImage {
        let n = grid.rows * grid.cols;
        let (oh, ow) = (out_len(grid.rows), out_len(grid.cols));
        // Colour: red rises along x; labels: one good grasp at output cell (3, 5), bin 2.
        let mut colour = vec![0u8; 3 * n];
        for r in 0..grid.rows {
            for c in 0..grid.cols {
                colour[r * grid.cols + c] = (255 * c / grid.cols) as u8;
            }
        }
        let mut labels = vec![0u8; ANGLES * oh * ow];
        labels[(2 * oh + 3) * ow + 5] = 255;
        PairImage { seed: 1, objects: 1, lux: 500.0, validity: 1.0, colour, height_dmm: vec![0; n], labels }
    }

    #[test]
    fn object_cells_and_input_scales_are_the_documented_ones() {
        // An object stands 4 mm above the table (as perception's object mask); colour
        // (c - 0.5) / 0.25, height h / 5 cm.
        assert_eq!(OBJECT_M, 0.004);
        use crate::policy::{COLOUR_MEAN, COLOUR_STD, HEIGHT_STD};
        assert_eq!((COLOUR_MEAN, COLOUR_STD, HEIGHT_STD), (0.5, 0.25, 0.05));
        assert_eq!((colour_in(1.0), height_in(0.1)), (2.0, 2.0));
    }

    #[test]
    fn rotations_shift_the_angle_bins_by_one_per_step_and_mirrors_reverse_them() {
        assert_eq!(ROTATIONS, 32);
        let a = Augment { rotation: 3, ..Augment::plain([0.0, 0.0]) };
        assert_eq!(a.bin(2), 5);
        assert_eq!(Augment { mirror: true, ..Augment::plain([0.0, 0.0]) }.bin(2), ANGLES - 3);
        // 32 steps are a whole turn; 16 a half turn, which a grasp does not notice.
        assert_eq!(Augment { rotation: 16, ..Augment::plain([0.0, 0.0]) }.bin(7), 7);
    }

    #[test]
    fn a_plain_crop_reads_the_image_and_a_rotated_one_finds_the_grasp_where_it_moved() {
        let grid = Grid { x0: -0.3, y0: -0.3, res: 0.003, cols: 200, rows: 200 };
        let im = image(&grid);
        let side = 96;
        let o = out_len(side);
        // The labelled grasp's world position.
        let (gr, gc) = ((STRIDE * 3 + CROP / 2) as f64, (STRIDE * 5 + CROP / 2) as f64);
        let g = [grid.x0 + gc * grid.res, grid.y0 + gr * grid.res];
        // A crop centred so that the grasp sits on one of its output cells.
        let (ci, cj) = (4usize, 6usize);
        let half = side as f64 / 2.0;
        let off = |v: usize| ((STRIDE * v + CROP / 2) as f64 - half) * grid.res;
        for rotation in [0u32, 8, 5] {
            let a = Augment { rotation, ..Augment::plain([0.0, 0.0]) };
            // Place the centre so that output cell (ci, cj) lands on the grasp.
            let w = a.world(off(cj), off(ci));
            let a = Augment { centre: [g[0] - w[0], g[1] - w[1]], ..a };
            let c = crop(&im, &grid, &a, side, 3);
            let best = (0..c.target.len()).max_by(|x, y| c.target[*x].total_cmp(&c.target[*y])).expect("cells");
            let (k, i, j) = (best / (o * o), best / o % o, best % o);
            assert_eq!((i, j), (ci, cj), "rotation {rotation}");
            assert_eq!(a.bin(k), 2, "rotation {rotation}: crop bin {k}");
            assert!(c.target[best] > 0.99 && c.mask[best] == 1.0);
        }
        // Colour jitter leaves the geometry alone and changes only colour values.
        let a = Augment::plain([0.0, 0.0]);
        let plain = crop(&im, &grid, &a, side, 4);
        let bright = crop(&im, &grid, &Augment { brightness: 1.2, ..a }, side, 4);
        assert_eq!(plain.target, bright.target);
        assert_eq!(plain.input[3 * side * side..], bright.input[3 * side * side..], "height untouched");
        assert!(plain.input[..side * side] != bright.input[..side * side]);
    }

    #[test]
    fn the_colour_jitter_keeps_to_the_papers_ranges() {
        let mut rng = Rng::new(5);
        let (mut hue, mut bright) = ((0f32, 0f32), (2f32, 0f32));
        for _ in 0..2000 {
            let a = Augment::draw(&mut rng, [0.1, 0.1], &[]);
            assert!((0.7..=1.3).contains(&a.brightness) && (0.7..=1.3).contains(&a.contrast), "{a:?}");
            assert!(a.hue_rad.abs() <= 18f32.to_radians() + 1e-6, "{a:?}");
            assert!(a.gains.iter().all(|g| (0.9..=1.1).contains(g)), "{a:?}");
            hue = (hue.0.min(a.hue_rad), hue.1.max(a.hue_rad));
            bright = (bright.0.min(a.brightness), bright.1.max(a.brightness));
        }
        assert!(hue.0 < -0.29 && hue.1 > 0.29 && bright.0 < 0.72 && bright.1 > 1.28, "{hue:?} {bright:?}");
        // A hue rotation keeps grey grey and moves red toward green by its angle.
        let g = rotate_hue([0.4; 3], 0.3);
        assert!(g.iter().all(|v| (v - 0.4).abs() < 1e-6), "{g:?}");
        let r = rotate_hue([1.0, 0.0, 0.0], 120f32.to_radians());
        assert!(r[1] > 0.99 && r[0].abs() < 1e-5 && r[2].abs() < 1e-5, "a third of the circle: red to green {r:?}");
    }

    #[test]
    fn validity_counts_returns_over_object_regions_only() {
        let grid = Grid { x0: -0.03, y0: -0.03, res: 0.003, cols: 20, rows: 20 };
        let n = 400;
        let mut returns = vec![true; n];
        let mut height = vec![0f32; n];
        // An object of 16 cells, a quarter of them without returns.
        for r in 8..12 {
            for c in 8..12 {
                height[r * 20 + c] = 0.05;
            }
        }
        for c in 8..12 {
            returns[8 * 20 + c] = false;
        }
        let v = object_validity(&returns, &height, &grid, [0.03, 0.03]);
        assert!((v - 0.75).abs() < 1e-6, "{v}");
        // The table alone, all returns: nothing to doubt.
        assert_eq!(object_validity(&vec![true; n], &vec![0.0; n], &grid, [0.03, 0.03]), 1.0);
    }
}
