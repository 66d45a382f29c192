//! The teacher's data set: how its grasps are drawn and labelled, and how it lies on disk.
//!
//! A scene's grasps are drawn on the height map's grid ([`SampleKind`]) and labelled by the
//! robust grasp metric of `glint_shared::grasp_quality` ([`label_scene`]); good is a
//! robustness of at least [`ROBUST`].
//!
//! A data folder holds (docs/teacher-data.md):
//! - `manifest.json`: how it was made (config, seeds, scenes, counts), the grid, the split;
//! - `heightmaps.bin`: one height map per scene, i16 little-endian in 0.1 mm, row-major;
//! - `samples.bin`: 20-byte records `u32 scene, u16 row, u16 col, u8 angle bin, u8 depth bin,
//!   u16 reserved, f32 grasp height m, f32 robustness` (little-endian), the grasp centred on
//!   height-map corner (row, col).

use std::path::Path;

use serde::{Deserialize, Serialize};

use glint_shared::grasp_quality::{Jaw, MetricScene, QualityParams, robust_quality};
use glint_shared::grasp_truth::truth_grasps;
use glint_shared::msg::Grasp;
use glint_shared::rng::Rng;
use glint_shared::scene::SceneObject;

use crate::PerceptionError;
use crate::heightmap::{Grid, HeightMap};
use crate::net::{ANGLES, CROP};
use crate::policy::{angle_bin, bin_angle, depth_bins};

/// Robustness at or above which a grasp is labelled good: the label rule's one threshold
/// ([`glint_shared::grasp_quality::ROBUST_THRESHOLD`]).
pub const ROBUST: f32 = glint_shared::grasp_quality::ROBUST_THRESHOLD as f32;

/// The teacher's label of a grasp: good when its robustness reaches [`ROBUST`].
pub fn is_robust(quality: f32) -> bool {
    quality >= ROBUST
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Sample {
    pub scene: u32,
    pub row: u16,
    pub col: u16,
    pub angle: u8,
    pub depth_bin: u8,
    pub z_m: f32,
    pub quality: f32,
}

/// A scene of the data set.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct SceneInfo {
    pub seed: u64,
    pub objects: Vec<String>,
    pub heldout: bool,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Manifest {
    pub schema: u32,
    pub made_by: String,
    pub seed: u64,
    pub object_set: String,
    pub scenario: String,
    pub grid: [f64; 3],
    pub rows: usize,
    pub cols: usize,
    pub scenes: Vec<SceneInfo>,
    pub samples: usize,
    pub positives: usize,
    pub label_metric: String,
    pub seconds: f64,
}

/// A loaded data set.
#[derive(Debug)]
pub struct Dataset {
    pub manifest: Manifest,
    pub maps: Vec<Vec<f32>>,
    pub samples: Vec<Sample>,
}

fn io(path: &Path, e: impl std::fmt::Display) -> PerceptionError {
    PerceptionError::Data(format!("{}: {e}", path.display()))
}

fn encode_sample(s: &Sample) -> [u8; 20] {
    let mut b = [0u8; 20];
    b[0..4].copy_from_slice(&s.scene.to_le_bytes());
    b[4..6].copy_from_slice(&s.row.to_le_bytes());
    b[6..8].copy_from_slice(&s.col.to_le_bytes());
    b[8] = s.angle;
    b[9] = s.depth_bin;
    b[12..16].copy_from_slice(&s.z_m.to_le_bytes());
    b[16..20].copy_from_slice(&s.quality.to_le_bytes());
    b
}

fn decode_sample(b: &[u8]) -> Sample {
    let u32_at = |i: usize| u32::from_le_bytes([b[i], b[i + 1], b[i + 2], b[i + 3]]);
    Sample {
        scene: u32_at(0),
        row: u16::from_le_bytes([b[4], b[5]]),
        col: u16::from_le_bytes([b[6], b[7]]),
        angle: b[8],
        depth_bin: b[9],
        z_m: f32::from_bits(u32_at(12)),
        quality: f32::from_bits(u32_at(16)),
    }
}

/// Bytes per sample record.
pub const SAMPLE_BYTES: usize = 20;

impl Dataset {
    pub fn grid(&self) -> Grid {
        let [x0, y0, res] = self.manifest.grid;
        Grid { x0, y0, res, rows: self.manifest.rows, cols: self.manifest.cols }
    }

    pub fn save(&self, dir: &Path) -> Result<(), PerceptionError> {
        std::fs::create_dir_all(dir).map_err(|e| io(dir, e))?;
        let mut maps = Vec::with_capacity(self.maps.len() * self.manifest.rows * self.manifest.cols * 2);
        for m in &self.maps {
            for h in m {
                maps.extend(((h * 1e4).round().clamp(-32768.0, 32767.0) as i16).to_le_bytes());
            }
        }
        let p = dir.join("heightmaps.bin");
        std::fs::write(&p, maps).map_err(|e| io(&p, e))?;
        let samples: Vec<u8> = self.samples.iter().flat_map(encode_sample).collect();
        let p = dir.join("samples.bin");
        std::fs::write(&p, samples).map_err(|e| io(&p, e))?;
        let p = dir.join("manifest.json");
        let json = serde_json::to_string_pretty(&self.manifest).map_err(|e| io(&p, e))?;
        std::fs::write(&p, json).map_err(|e| io(&p, e))
    }

    pub fn load(dir: &Path) -> Result<Self, PerceptionError> {
        let p = dir.join("manifest.json");
        let text = std::fs::read_to_string(&p).map_err(|e| io(&p, e))?;
        let manifest: Manifest = serde_json::from_str(&text).map_err(|e| io(&p, e))?;
        let n = manifest.rows * manifest.cols;
        let p = dir.join("heightmaps.bin");
        let raw = std::fs::read(&p).map_err(|e| io(&p, e))?;
        if raw.len() != 2 * n * manifest.scenes.len() {
            return Err(io(&p, format!("{} bytes, the manifest needs {}", raw.len(), 2 * n * manifest.scenes.len())));
        }
        let maps = raw
            .chunks_exact(2 * n)
            .map(|m| m.chunks_exact(2).map(|c| i16::from_le_bytes([c[0], c[1]]) as f32 * 1e-4).collect())
            .collect();
        let p = dir.join("samples.bin");
        let raw = std::fs::read(&p).map_err(|e| io(&p, e))?;
        if raw.len() != SAMPLE_BYTES * manifest.samples {
            return Err(io(&p, format!("{} bytes, the manifest needs {}", raw.len(), SAMPLE_BYTES * manifest.samples)));
        }
        let samples: Vec<Sample> = raw.chunks_exact(SAMPLE_BYTES).map(decode_sample).collect();
        let (rows, cols, scenes) = (manifest.rows, manifest.cols, manifest.scenes.len());
        if let Some(s) = samples.iter().find(|s| {
            s.scene as usize >= scenes
                || (s.row as usize) < CROP / 2
                || (s.col as usize) < CROP / 2
                || s.row as usize + CROP / 2 > rows
                || s.col as usize + CROP / 2 > cols
                || s.angle as usize >= ANGLES
        }) {
            return Err(io(&p, format!("sample {s:?} lies outside its scene or the grid")));
        }
        Ok(Self { manifest, maps, samples })
    }

    /// The 32 x 32 heights around a sample's grasp centre, row-major.
    pub fn crop(&self, s: &Sample) -> impl Iterator<Item = f32> + '_ {
        let cols = self.manifest.cols;
        let m = &self.maps[s.scene as usize];
        let (r0, c0) = (s.row as usize - CROP / 2, s.col as usize - CROP / 2);
        (0..CROP).flat_map(move |r| m[(r0 + r) * cols + c0..(r0 + r) * cols + c0 + CROP].iter().copied())
    }

    pub fn split(&self) -> (Vec<usize>, Vec<usize>) {
        let held: Vec<bool> = self.manifest.scenes.iter().map(|s| s.heldout).collect();
        (0..self.samples.len()).partition(|&i| !held[self.samples[i].scene as usize])
    }
}

/// Where a scene's k-th labelled grasp is drawn.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SampleKind {
    /// A ground-truth grasp of an object, perturbed (mostly positives).
    Truth,
    /// Anywhere within [`NEAR_M`] of an object (its rims, the table beside it, shadow holes).
    Near,
    /// Anywhere in the workspace: bare table far from every object and the sensor's holes
    /// there, which the teacher otherwise never saw (issue 19: it scored bare table at a
    /// median 0.11 and in-front readings at up to 0.58, where its labels say nothing).
    Anywhere,
}

/// One grasp in `ANYWHERE_EVERY` is drawn anywhere in the workspace.
pub const ANYWHERE_EVERY: usize = 4;
/// A near grasp's centre lies within this of its object's origin, on each axis (m).
pub const NEAR_M: f64 = 0.05;
/// The perturbation of a ground-truth grasp: centre (m) and angle (rad), one sigma each.
pub const TRUTH_JITTER_M: f64 = 0.006;
pub const TRUTH_JITTER_RAD: f64 = 0.15;

impl SampleKind {
    /// Even grasps are perturbed ground truth, the rest near an object, except every
    /// `ANYWHERE_EVERY`-th, which lies anywhere.
    pub fn of(k: usize) -> Self {
        if k % ANYWHERE_EVERY == ANYWHERE_EVERY - 1 {
            Self::Anywhere
        } else if k.is_multiple_of(2) {
            Self::Truth
        } else {
            Self::Near
        }
    }
}

/// What labelling a scene needs besides the scene: the grid, the gripper and the metric.
#[derive(Debug, Clone)]
pub struct Labeller {
    pub grid: Grid,
    pub jaw: Jaw,
    pub params: QualityParams,
    /// The gripper's widest grasp (the truth grasps' bound), m.
    pub max_width_m: f64,
    /// The lowest grasp height the planner allows, m.
    pub min_tcp_m: f64,
    /// The workspace's half extent on x and y, m.
    pub half_size: [f64; 2],
}

impl Labeller {
    /// Up to `per_scene` labelled grasps of scene number `scene` (seeded `seed`) on its
    /// height map `hm`, drawn by [`SampleKind::of`] about the objects in the workspace, each
    /// centred on a grid corner with a whole crop around it, at an angle bin and a depth bin,
    /// and labelled with its robust quality. `r` draws the grasps (the caller's stream).
    pub fn label_scene(
        &self,
        hm: &HeightMap,
        objects: &[SceneObject],
        scene: u32,
        seed: u64,
        per_scene: usize,
        r: &mut Rng,
    ) -> Result<Vec<Sample>, PerceptionError> {
        let grid = &self.grid;
        let metric = MetricScene::new(objects).map_err(|e| PerceptionError::Data(format!("scene {seed}: {e}")))?;
        let zs = depth_bins(hm, self.min_tcp_m as f32);
        let objs: Vec<_> = objects.iter().filter(|o| o.in_workspace).collect();
        let [hx, hy] = self.half_size;
        let mut samples = Vec::with_capacity(per_scene);
        for k in 0..per_scene {
            if objs.is_empty() {
                break;
            }
            let o = objs[r.below(objs.len() as u64) as usize];
            let truth = truth_grasps(o, self.max_width_m, self.min_tcp_m);
            let kind = SampleKind::of(k);
            let (x, y, angle, zb) = if kind == SampleKind::Truth && !truth.is_empty() {
                let t = &truth[r.below(truth.len() as u64) as usize].grasp;
                let tz = t.z_m.unwrap_or(self.min_tcp_m) as f32;
                let near = (0..zs.len()).min_by(|&i, &j| (zs[i] - tz).abs().total_cmp(&(zs[j] - tz).abs()));
                let zb = if r.below(2) == 0 { near.unwrap_or(0) } else { r.below(zs.len() as u64) as usize };
                (
                    t.x_m + TRUTH_JITTER_M * r.normal(),
                    t.y_m + TRUTH_JITTER_M * r.normal(),
                    t.angle_rad + TRUTH_JITTER_RAD * r.normal(),
                    zb,
                )
            } else if kind == SampleKind::Anywhere {
                (
                    r.uniform(-hx, hx),
                    r.uniform(-hy, hy),
                    r.uniform(0.0, std::f64::consts::PI),
                    r.below(zs.len() as u64) as usize,
                )
            } else {
                let p = o.pose.position_m;
                (
                    p[0] + r.uniform(-NEAR_M, NEAR_M),
                    p[1] + r.uniform(-NEAR_M, NEAR_M),
                    r.uniform(0.0, std::f64::consts::PI),
                    r.below(zs.len() as u64) as usize,
                )
            };
            let (row, col) = grid.nearest_corner(x, y);
            let half = (CROP / 2) as i64;
            if row < half || col < half || row + half > grid.rows as i64 || col + half > grid.cols as i64 {
                continue;
            }
            let bin = angle_bin(angle);
            let (gx, gy) = grid.corner(row as usize, col as usize);
            let g = Grasp {
                x_m: gx,
                y_m: gy,
                angle_rad: bin_angle(bin),
                z_m: Some(zs[zb] as f64),
                quality: None,
                ray_from_m: None,
            };
            let q = robust_quality(&metric, &g, &self.jaw, &self.params, seed * 131 + k as u64) as f32;
            samples.push(Sample {
                scene,
                row: row as u16,
                col: col as u16,
                angle: bin as u8,
                depth_bin: zb as u8,
                z_m: zs[zb],
                quality: q,
            });
        }
        Ok(samples)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glint_shared::geometry::Pose;
    use glint_shared::robot::Sawyer;
    use glint_shared::scene::{Category, Shape};

    #[test]
    fn one_grasp_in_four_lies_anywhere_half_are_perturbed_truth() {
        let kinds: Vec<_> = (0..8).map(SampleKind::of).collect();
        use SampleKind::*;
        assert_eq!(kinds, [Truth, Near, Truth, Anywhere, Truth, Near, Truth, Anywhere]);
    }

    /// A 4 x 3 x 6 cm box at `(x, y)` and its exact height map.
    fn boxed(x: f64, y: f64, grid: &Grid) -> (SceneObject, HeightMap) {
        let half = [0.02, 0.015, 0.03];
        let pose = Pose { position_m: [x, y, half[2]], orientation_xyzw: [0.0, 0.0, 0.0, 1.0] };
        let obj = SceneObject::plain(3, "box", Shape::Box { half_extents_m: half }, Category::Opaque, pose);
        let h = (0..grid.rows * grid.cols)
            .map(|i| {
                let (cx, cy) = grid.corner(i / grid.cols, i % grid.cols);
                let (cx, cy) = (cx + grid.res / 2.0, cy + grid.res / 2.0);
                if (cx - x).abs() < half[0] && (cy - y).abs() < half[1] { 2.0 * half[2] as f32 } else { 0.0 }
            })
            .collect();
        (obj, HeightMap { grid: *grid, h, valid: vec![true; grid.rows * grid.cols] })
    }

    fn labeller(grid: Grid) -> Labeller {
        let robot = Sawyer::load().expect("the Sawyer's model");
        Labeller {
            grid,
            jaw: Jaw::sawyer(&robot),
            params: QualityParams::default(),
            max_width_m: robot.max_grasp_width_m(),
            min_tcp_m: 0.005,
            half_size: [0.19, 0.14],
        }
    }

    #[test]
    fn a_scene_is_labelled_on_whole_crops_by_the_robust_metric_and_by_its_seed_alone() {
        let grid = Grid::centred(0.19, 0.14, CROP / 2);
        let l = labeller(grid);
        let (obj, hm) = boxed(0.03, -0.02, &grid);
        let label = |seed| l.label_scene(&hm, std::slice::from_ref(&obj), 7, seed, 64, &mut Rng::fork(seed, 3));
        let s = label(11).expect("labels");
        assert!(!s.is_empty() && s.len() <= 64, "{}", s.len());
        assert_eq!(s, label(11).expect("labels"), "the same seed, the same labels");
        assert_ne!(s, label(12).expect("labels"), "another seed, other grasps");
        let zs = depth_bins(&hm, l.min_tcp_m as f32);
        for x in &s {
            let (r, c, half) = (x.row as usize, x.col as usize, CROP / 2);
            assert!(r >= half && c >= half && r + half <= grid.rows && c + half <= grid.cols, "{x:?}");
            assert!(x.scene == 7 && (x.angle as usize) < ANGLES && x.z_m == zs[x.depth_bin as usize], "{x:?}");
            assert!((0.0..=1.0).contains(&x.quality), "{x:?}");
        }
        // The box is graspable across both sides: perturbed truth makes positives, and the
        // grasps drawn anywhere (most on bare table) make negatives.
        let good = s.iter().filter(|x| is_robust(x.quality)).count();
        assert!(good >= 8 && good <= s.len() - 8, "{good} good of {}", s.len());
        // No object in the workspace: nothing to label.
        let outside = SceneObject { in_workspace: false, ..obj.clone() };
        assert!(l.label_scene(&hm, &[outside], 7, 11, 64, &mut Rng::fork(11, 3)).expect("labels").is_empty());
    }
}
