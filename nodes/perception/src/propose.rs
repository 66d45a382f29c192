//! From a frame to one grasp: height map, dense scores, policy, decoding.

use nalgebra::Point3;

use glint_shared::config::CellConfig;
use glint_shared::msg::{Grasp, Header, Proposal, RgbdFrame, SCHEMA_VERSION, ScoreMapMsg};
use glint_shared::rng::Rng;

use crate::PerceptionError;
use crate::heightmap::{Grid, HeightMap};
use crate::net::{ANGLES, CROP, Weights};
use crate::policy::{ScoreMap, Teacher, bin_angle, depth_bins};

/// How one grasp is chosen from the dense scores.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Policy {
    /// The best-scoring grasp over the whole workspace.
    Argmax,
    /// The paper's policy: the best grasp inside a random `side_m` square crop of the
    /// workspace, accepted when it reaches `threshold`; otherwise another crop, at most
    /// `max_crops` times.
    RandomCrop { side_m: f64, threshold: f32, max_crops: u32, seed: u64 },
}

impl Policy {
    pub fn parse(name: &str, seed: u64) -> Result<Self, PerceptionError> {
        match name {
            "argmax" => Ok(Self::Argmax),
            "random-crop" => Ok(Self::RandomCrop { side_m: 0.2, threshold: 0.4, max_crops: 50, seed }),
            other => Err(PerceptionError::UnknownPolicy(other.into())),
        }
    }
}

/// What perception answers: the `perception/propose` reply itself (its header is filled
/// by whoever sends it).
pub type Choice = Proposal;

/// Perception for one cell: the teacher, the grid and the cell's limits.
#[derive(Debug)]
pub struct Perception {
    pub teacher: Teacher,
    pub grid: Grid,
    /// Lowest TCP height a grasp may ask for, m.
    pub min_tcp_m: f32,
    /// Grasp centres must lie this far inside the workspace walls and on something at least
    /// `min_object_m` above the table (FC-GQCNN masks its output with the object mask).
    pub half_size: [f64; 2],
    pub min_object_m: f32,
    /// Refine the chosen grasp between the dense map's cells (see [`Perception::refine`]).
    pub refine: bool,
    /// Inner half sizes of the walls, and how far the open fingers' outer faces reach from
    /// the grasp centre along the closing axis plus the planner's margin: grasps whose
    /// fingers would meet a wall are not proposed (the planner would refuse them).
    pub walls: [f64; 2],
    pub finger_reach_m: f64,
    pub wall_margin_m: f64,
}

impl Perception {
    pub fn new(cfg: &CellConfig, weights: &Weights) -> Result<Self, PerceptionError> {
        let [hx, hy] = glint_shared::cell::CellGeometry::new(cfg).half_size;
        let robot = glint_shared::robot::Sawyer::load().map_err(|e| PerceptionError::Weights(format!("robot: {e}")))?;
        let jaw = glint_shared::grasp_quality::Jaw::sawyer(&robot);
        Ok(Self {
            teacher: Teacher::from_weights(weights, crate::device())?,
            grid: Grid::centred(hx, hy, CROP / 2),
            min_tcp_m: cfg.planner.min_tcp_height_m as f32,
            half_size: [hx - 0.01, hy - 0.01],
            min_object_m: 0.004,
            refine: true,
            walls: [hx, hy],
            finger_reach_m: jaw.open_gap / 2.0 + jaw.finger_thickness,
            wall_margin_m: cfg.planner.collision_margin_m + jaw.finger_width / 2.0 + 0.002,
        })
    }

    /// Whether the open fingers of a grasp at (x, y) with angle bin `k` stay clear of the walls.
    pub fn fits(&self, x: f64, y: f64, k: usize) -> bool {
        let a = bin_angle(k);
        let (dx, dy) = (self.finger_reach_m * a.cos().abs(), self.finger_reach_m * a.sin().abs());
        x.abs() + dx <= self.walls[0] - self.wall_margin_m && y.abs() + dy <= self.walls[1] - self.wall_margin_m
    }

    /// Chooses a grasp in `frame` with `method` and `policy`.
    pub fn propose(&self, frame: &RgbdFrame, method: &str, policy: Policy) -> Result<Choice, PerceptionError> {
        if method != "fc-gqcnn" {
            return Err(PerceptionError::UnknownMethod(method.into()));
        }
        let hm = HeightMap::from_frame(frame, &self.grid, None)?;
        let pose = frame.camera_pose.to_isometry();
        Ok(self.choose(&hm, policy, |x, y, z| {
            let p = pose.inverse() * Point3::new(x, y, z);
            let k = &frame.intrinsics;
            ([k.fx * p.x / p.z + k.cx, k.fy * p.y / p.z + k.cy], p.z)
        }))
    }

    /// Refines a chosen grasp below the dense map's 4-cell (12 mm) stride and its grasp-height
    /// bins: the network scores every centre within 2 cells (6 mm) of it, at the chosen height
    /// and half a bin above and below, as single crops; the best of those (all angles) wins,
    /// the original included. Centres must stay on an object and inside the height map.
    pub fn refine(
        &self,
        hm: &HeightMap,
        objects: &[bool],
        (p0, r0, c0, k0, z0): (f32, usize, usize, usize, f32),
        step: f32,
    ) -> (f32, usize, usize, usize, f32) {
        let g = hm.grid;
        let half = CROP / 2;
        let mut cands = Vec::new();
        for dr in -2i64..=2 {
            for dc in -2i64..=2 {
                let (r, c) = (r0 as i64 + dr, c0 as i64 + dc);
                if r < half as i64
                    || c < half as i64
                    || r + half as i64 > g.rows as i64
                    || c + half as i64 > g.cols as i64
                {
                    continue;
                }
                let (r, c) = (r as usize, c as usize);
                if !on_object(objects, &g, r, c) {
                    continue;
                }
                for dz in [-0.5f32, 0.0, 0.5] {
                    let z = (z0 + dz * step).max(self.min_tcp_m);
                    cands.push((r, c, z));
                }
            }
        }
        if cands.is_empty() {
            return (p0, r0, c0, k0, z0);
        }
        let mut x = Vec::with_capacity(cands.len() * CROP * CROP);
        for &(r, c, z) in &cands {
            for rr in r - half..r + half {
                x.extend(
                    hm.h[rr * g.cols + c - half..rr * g.cols + c + half].iter().map(|&h| self.teacher.normalise(z, h)),
                );
            }
        }
        let p = self.teacher.score_crops(x, cands.len());
        let mut out = (p0, r0, c0, k0, z0);
        for (i, &(r, c, z)) in cands.iter().enumerate() {
            let (x, y) = g.corner(r, c);
            for k in (0..ANGLES).filter(|&k| self.fits(x, y, k)) {
                let q = p[i * ANGLES + k];
                if q > out.0 {
                    out = (q, r, c, k, z);
                }
            }
        }
        out
    }

    /// Scores `hm` and applies the policy; `project` maps a world point to (pixel, depth).
    pub fn choose(&self, hm: &HeightMap, policy: Policy, project: impl Fn(f64, f64, f64) -> ([f64; 2], f64)) -> Choice {
        let zs = depth_bins(hm, self.min_tcp_m);
        let s = self.teacher.score(hm, &zs);
        let g = hm.grid;
        // Cells a grasp may be centred on: inside the workspace, on an object.
        let objects = object_mask(hm, self.min_object_m);
        let allowed: Vec<bool> = (0..s.oh * s.ow)
            .map(|idx| {
                let (r, c) = ScoreMap::corner(idx / s.ow, idx % s.ow);
                let (x, y) = g.corner(r, c);
                x.abs() <= self.half_size[0] && y.abs() <= self.half_size[1] && on_object(&objects, &g, r, c)
            })
            .collect();
        // Best (probability, bin, angle) per cell.
        let mut best = vec![(f32::NEG_INFINITY, 0usize, 0usize); s.oh * s.ow];
        let fit: Vec<bool> = (0..s.oh * s.ow * ANGLES)
            .map(|i| {
                let (idx, k) = (i / ANGLES, i % ANGLES);
                let (r, c) = ScoreMap::corner(idx / s.ow, idx % s.ow);
                let (x, y) = g.corner(r, c);
                self.fits(x, y, k)
            })
            .collect();
        for b in 0..zs.len() {
            for k in 0..ANGLES {
                for (idx, slot) in best.iter_mut().enumerate() {
                    if !fit[idx * ANGLES + k] {
                        continue;
                    }
                    let p = s.get(b, k, idx / s.ow, idx % s.ow);
                    if p > slot.0 {
                        *slot = (p, b, k);
                    }
                }
            }
        }
        let score_map = ScoreMapMsg {
            rows: s.oh as u32,
            cols: s.ow as u32,
            origin_m: [g.corner(CROP / 2, CROP / 2).0, g.corner(CROP / 2, CROP / 2).1],
            cell_m: g.res * crate::net::STRIDE as f64,
            values: best
                .iter()
                .zip(&allowed)
                .flat_map(|(b, ok)| if *ok && b.0.is_finite() { b.0 } else { 0.0 }.to_le_bytes())
                .collect(),
        };
        let pick = |cells: &mut dyn Iterator<Item = usize>| {
            cells
                .filter(|&i| allowed[i] && best[i].0.is_finite())
                .max_by(|&a, &b| best[a].0.total_cmp(&best[b].0).then(b.cmp(&a)))
        };
        let (chosen, crops, reason) = match policy {
            Policy::Argmax => {
                let c = pick(&mut (0..best.len()));
                (c, 0, if c.is_none() { "no object in the workspace".to_string() } else { String::new() })
            }
            Policy::RandomCrop { side_m, threshold, max_crops, seed } => {
                let mut r = Rng::new(seed);
                let half = side_m / 2.0;
                let mut out = (None, max_crops, format!("no grasp reached {threshold} in {max_crops} random crops"));
                for t in 1..=max_crops {
                    let cx = r.uniform(-self.half_size[0] + half, self.half_size[0] - half);
                    let cy = r.uniform(-self.half_size[1] + half, self.half_size[1] - half);
                    let inside = |i: usize| {
                        let (rr, cc) = ScoreMap::corner(i / s.ow, i % s.ow);
                        let (x, y) = g.corner(rr, cc);
                        (x - cx).abs() <= half && (y - cy).abs() <= half
                    };
                    if let Some(c) = pick(&mut (0..best.len()).filter(|&i| inside(i)))
                        && best[c].0 >= threshold
                    {
                        out = (Some(c), t, String::new());
                        break;
                    }
                }
                out
            }
        };
        let Some(c) = chosen else {
            return Choice {
                schema: SCHEMA_VERSION,
                header: Header::new(0, "world"),
                grasp: None,
                reason,
                pixel: [f64::NAN; 2],
                image_angle_rad: f64::NAN,
                depth_m: f64::NAN,
                quality: 0.0,
                crops_tried: crops,
                score_map,
            };
        };
        let (p, b, k) = best[c];
        let (r, col) = ScoreMap::corner(c / s.ow, c % s.ow);
        let step = if zs.len() > 1 { zs[1] - zs[0] } else { 0.01 };
        let (p, r, col, k, z) =
            if self.refine { self.refine(hm, &objects, (p, r, col, k, zs[b]), step) } else { (p, r, col, k, zs[b]) };
        let (x, y) = g.corner(r, col);
        let angle = bin_angle(k);
        let z = z as f64;
        let (pixel, depth) = project(x, y, z);
        let (p2, _) = project(x + 0.01 * angle.cos(), y + 0.01 * angle.sin(), z);
        Choice {
            schema: SCHEMA_VERSION,
            header: Header::new(0, "world"),
            grasp: Some(Grasp { x_m: x, y_m: y, angle_rad: angle, z_m: Some(z), quality: Some(p as f64) }),
            reason,
            pixel,
            image_angle_rad: (p2[1] - pixel[1]).atan2(p2[0] - pixel[0]),
            depth_m: depth,
            quality: p as f64,
            crops_tried: crops,
            score_map,
        }
    }
}

/// Whether any of the four cells around corner (r, c) is an object cell.
fn on_object(objects: &[bool], g: &Grid, r: usize, c: usize) -> bool {
    (r.saturating_sub(1)..(r + 1).min(g.rows))
        .any(|rr| (c.saturating_sub(1)..(c + 1).min(g.cols)).any(|cc| objects[rr * g.cols + cc]))
}

/// Cells of objects on the table: higher than `min_h` above it, in a connected region that
/// does not reach the edge of the height map. Regions that reach the edge are walls, the
/// robot or whatever surrounds the workspace (FC-GQCNN masks its output with an object
/// mask in the same way; it takes one from a depth threshold).
pub fn object_mask(hm: &HeightMap, min_h: f32) -> Vec<bool> {
    let (rows, cols) = (hm.grid.rows, hm.grid.cols);
    let high: Vec<bool> = hm.h.iter().map(|&h| h >= min_h).collect();
    let mut outside = vec![false; high.len()];
    let mut stack: Vec<usize> = (0..high.len())
        .filter(|&i| {
            let (r, c) = (i / cols, i % cols);
            high[i] && (r == 0 || c == 0 || r + 1 == rows || c + 1 == cols)
        })
        .collect();
    while let Some(i) = stack.pop() {
        if outside[i] {
            continue;
        }
        outside[i] = true;
        stack.extend(crate::heightmap::neighbours4(i, rows, cols).filter(|&j| high[j] && !outside[j]));
    }
    high.iter().zip(&outside).map(|(h, o)| *h && !*o).collect()
}
