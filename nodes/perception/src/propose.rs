//! From a frame to one grasp: height map, dense scores, policy, decoding.

use nalgebra::Point3;

use glint_shared::config::CellConfig;
pub use glint_shared::method::Method;
use glint_shared::method::PolicyName;
use glint_shared::msg::{CropPolicy, Grasp, Header, Proposal, RgbdFrame, SCHEMA_VERSION, ScoreMapMsg};
use glint_shared::rng::Rng;

use crate::PerceptionError;
use crate::colour::ColourMap;
use crate::heightmap::{Grid, HeightMap};
use crate::net::{ANGLES, CROP, Weights};
use crate::policy::{ScoreMap, Student, Teacher, bin_angle, depth_bins};
use crate::seen::{RayCells, Rays};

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
    /// The policy named in a request, with the random-crop parameters it carries (absent:
    /// the paper's, [`CropPolicy::PAPER`]).
    /// `max_side_m`: the workspace's shorter side ([`CropPolicy::check`]).
    pub fn parse(name: &str, seed: u64, crop: Option<&CropPolicy>, max_side_m: f64) -> Result<Self, PerceptionError> {
        let kind: PolicyName = name.parse().map_err(|_| PerceptionError::UnknownPolicy(name.into()))?;
        match kind {
            PolicyName::Argmax if crop.is_some() => {
                Err(PerceptionError::BadPolicy("crop parameters were sent with the argmax policy".into()))
            }
            PolicyName::Argmax => Ok(Self::Argmax),
            PolicyName::RandomCrop => {
                let c = crop.unwrap_or(&CropPolicy::PAPER);
                c.check(max_side_m)
                    .map_err(|(field, why)| PerceptionError::BadPolicy(format!("crop {field} {why}")))?;
                Ok(Self::RandomCrop { side_m: c.side_m, threshold: c.threshold as f32, max_crops: c.max_crops, seed })
            }
        }
    }
}

/// The grasp methods' names ([`Method::NAMES`]).
pub const METHODS: [&str; 5] = Method::NAMES;

/// A method named in a request.
pub fn parse_method(name: &str) -> Result<Method, PerceptionError> {
    name.parse().map_err(|_| PerceptionError::UnknownMethod(name.into()))
}

/// Half side of the square of cells around a grasp centre whose depth validity weighs the
/// modalities in `adaptive` (4 cells: a 27 mm square, the closed jaw's footprint).
pub const VALIDITY_HALF: usize = 4;

/// One method's dense scores: per angle bin k and output cell (i, j), at `(k oh + i) ow + j`,
/// a probability and the grasp height it holds (`None`: the guarded descent).
#[derive(Debug, Clone)]
pub struct Dense {
    pub oh: usize,
    pub ow: usize,
    pub p: Vec<f32>,
    pub z: Vec<Option<f32>>,
    /// `Some` when the cells are camera rays (every method that reads colour,
    /// [`crate::seen`]): a cell's grasp is the seen point's with a grasp height, or else a
    /// guarded descent along the cell's ray. `None`: footprint cells (the teacher).
    pub rays: Option<RayCells>,
}

/// What perception answers: the `perception/propose` reply itself (its header is filled
/// by whoever sends it).
pub type Choice = Proposal;

/// Perception for one cell: the teacher, the grid and the cell's limits.
#[derive(Debug)]
pub struct Perception {
    pub teacher: Teacher,
    /// The students, when their weights were given ([`Perception::with_students`]).
    pub rgb_st: Option<Student>,
    pub rgbd_st: Option<Student>,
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
    /// Fused grasps take the teacher's height where the grasp centre has depth
    /// (`perception.fused_grasp_height`).
    pub fused_height: bool,
    /// The largest random crop a request may ask for (the workspace's shorter side).
    pub max_crop_side_m: f64,
}

impl Perception {
    pub fn new(cfg: &CellConfig, weights: &Weights) -> Result<Self, PerceptionError> {
        let [hx, hy] = glint_shared::cell::CellGeometry::new(cfg).half_size;
        let robot = glint_shared::robot::Sawyer::load().map_err(|e| PerceptionError::Weights(format!("robot: {e}")))?;
        let jaw = glint_shared::grasp_quality::Jaw::sawyer(&robot);
        Ok(Self {
            teacher: Teacher::from_weights(weights, crate::device())?,
            rgb_st: None,
            rgbd_st: None,
            grid: Grid::centred(hx, hy, CROP / 2),
            min_tcp_m: cfg.planner.min_tcp_height_m as f32,
            half_size: [hx - 0.01, hy - 0.01],
            min_object_m: 0.004,
            refine: true,
            walls: [hx, hy],
            finger_reach_m: jaw.open_gap / 2.0 + jaw.finger_thickness,
            wall_margin_m: cfg.planner.collision_margin_m + jaw.finger_width / 2.0 + 0.002,
            fused_height: cfg.perception.fused_grasp_height,
            max_crop_side_m: cfg.workspace.max_crop_side_m(),
        })
    }

    /// Whether the open fingers of a grasp at (x, y) with angle bin `k` stay clear of the walls.
    pub fn fits(&self, x: f64, y: f64, k: usize) -> bool {
        let a = bin_angle(k);
        let (dx, dy) = (self.finger_reach_m * a.cos().abs(), self.finger_reach_m * a.sin().abs());
        x.abs() + dx <= self.walls[0] - self.wall_margin_m && y.abs() + dy <= self.walls[1] - self.wall_margin_m
    }

    /// Adds the students (either may be left out: their methods then answer that the
    /// weights are missing).
    pub fn with_students(mut self, rgb: Option<&Weights>, rgbd: Option<&Weights>) -> Result<Self, PerceptionError> {
        let load = |w: Option<&Weights>, want: usize| -> Result<Option<Student>, PerceptionError> {
            let Some(w) = w else { return Ok(None) };
            let s = Student::from_weights(w, crate::device())?;
            if s.channels != want {
                return Err(PerceptionError::Weights(format!(
                    "{:?} has {} input channels, {want} wanted",
                    w.arch, s.channels
                )));
            }
            Ok(Some(s))
        };
        self.rgb_st = load(rgb, 3)?;
        self.rgbd_st = load(rgbd, 4)?;
        Ok(self)
    }

    fn student(&self, m: Method) -> Result<&Student, PerceptionError> {
        let (s, name) = match m {
            Method::RgbdSt => (&self.rgbd_st, "rgbd-st"),
            _ => (&self.rgb_st, "rgb-st"),
        };
        s.as_ref().ok_or_else(|| {
            PerceptionError::Weights(format!("no {name} weights loaded (make them with `glint train {name}`)"))
        })
    }

    /// The teacher's dense scores, max over grasp heights, with the height of the best.
    fn teacher_dense(&self, hm: &HeightMap) -> (Dense, Vec<f32>) {
        self.teacher_dense_at(hm, None)
    }

    /// [`Perception::teacher_dense`] on the cells `keep` marks only (the others `-inf`).
    fn teacher_dense_at(&self, hm: &HeightMap, keep: Option<&[bool]>) -> (Dense, Vec<f32>) {
        let zs = depth_bins(hm, self.min_tcp_m);
        let s = self.teacher.score_at(hm, &zs, keep);
        let n = ANGLES * s.oh * s.ow;
        let mut p = vec![f32::NEG_INFINITY; n];
        let mut z = vec![None; n];
        for (b, zb) in zs.iter().enumerate() {
            for (q, (pp, zz)) in p.iter_mut().zip(z.iter_mut()).enumerate() {
                let v = s.p[b * n + q];
                if v > *pp {
                    *pp = v;
                    *zz = Some(*zb);
                }
            }
        }
        (Dense { oh: s.oh, ow: s.ow, p, z, rays: None }, zs)
    }

    /// Share of cells with a depth return in the square of `VALIDITY_HALF` around corner (r, c).
    fn validity(hm: &HeightMap, r: usize, c: usize) -> f32 {
        let g = hm.grid;
        let (r0, r1) = (r.saturating_sub(VALIDITY_HALF), (r + VALIDITY_HALF).min(g.rows));
        let (c0, c1) = (c.saturating_sub(VALIDITY_HALF), (c + VALIDITY_HALF).min(g.cols));
        let n = ((r1 - r0) * (c1 - c0)).max(1);
        let ok = (r0..r1).map(|rr| (c0..c1).filter(|cc| hm.valid[rr * g.cols + cc]).count()).sum::<usize>();
        ok as f32 / n as f32
    }

    /// One method's dense scores over the frame's height map `hm` (every angle and output
    /// cell, with the grasp height each holds): what the policies choose from and what the
    /// heatmaps show.
    pub fn dense_of(&self, frame: &RgbdFrame, hm: &HeightMap, m: Method) -> Result<Dense, PerceptionError> {
        if m == Method::FcGqcnn {
            return Ok(self.teacher_dense(hm).0);
        }
        self.dense_with(frame, hm, &ColourMap::from_frame(frame, &self.grid)?, m)
    }

    /// [`Perception::dense_of`] for a method that reads colour, given the frame's colour map.
    fn dense_with(
        &self,
        frame: &RgbdFrame,
        hm: &HeightMap,
        colour: &ColourMap,
        m: Method,
    ) -> Result<Dense, PerceptionError> {
        let student = self.student(m)?;
        // The student's colour, its height input, its labels and the fusion's teacher map
        // all on the camera's rays through each cell (no parallax). The network and the
        // output cells' rays run side by side (RGB-ST's network needs no ray: the rays'
        // own set-up, the map's median, goes beside it too).
        let pose = frame.camera_pose.to_isometry();
        let (oh, ow) = (crate::net::out_len(self.grid.rows), crate::net::out_len(self.grid.cols));
        let (sp, cells) = if student.channels == 4 {
            let rays = Rays::new(hm, &pose);
            let seen = rays.seen_heights();
            rayon::join(|| student.score(colour, Some(&seen)), || rays.output_cells(oh, ow))
        } else {
            rayon::join(|| student.score(colour, None), || Rays::new(hm, &pose).output_cells(oh, ow))
        };
        let sp = sp?;
        Ok(match m {
            Method::FcGqcnn | Method::RgbSt | Method::RgbdSt => {
                Dense { oh, ow, z: vec![None; sp.len()], p: sp, rays: Some(cells) }
            }
            _ => {
                let (t, _) = self.teacher_dense(hm);
                let tp = cells.resample(&t.p, ANGLES);
                let n = oh * ow;
                let mut d = Dense { oh, ow, p: vec![0.0; sp.len()], z: vec![None; sp.len()], rays: None };
                for idx in 0..n {
                    // The footprint cell the ray sees: its depth validity and grasp height.
                    let near = cells.nearest(idx);
                    let (r, c) = ScoreMap::corner(near / ow, near % ow);
                    let w = if m == Method::RgbdM { 0.5 } else { Self::validity(hm, r, c) };
                    // A grasp height only where the grasp centre itself has depth.
                    let centre = (r.saturating_sub(1)..r + 1)
                        .all(|rr| (c.saturating_sub(1)..c + 1).all(|cc| hm.valid[rr * hm.grid.cols + cc]));
                    for k in 0..ANGLES {
                        let q = k * n + idx;
                        d.p[q] = w * tp[q] + (1.0 - w) * sp[q];
                        d.z[q] = if centre && self.fused_height { t.z[k * n + near] } else { None };
                    }
                }
                d.rays = Some(cells);
                d
            }
        })
    }

    /// Chooses a grasp in `frame` with `method` and `policy`.
    pub fn propose(&self, frame: &RgbdFrame, method: &str, policy: Policy) -> Result<Choice, PerceptionError> {
        let m = parse_method(method)?;
        if m == Method::RgbSt {
            return self.propose_rgb(frame, policy);
        }
        // The height map, and for the methods that read colour the colour map beside it.
        let (hm, colour) = rayon::join(
            || HeightMap::from_frame(frame, &self.grid, None),
            || (m != Method::FcGqcnn).then(|| ColourMap::from_frame(frame, &self.grid)).transpose(),
        );
        let (hm, colour) = (hm?, colour?);
        let project = Self::projection(frame);
        if m == Method::FcGqcnn {
            return Ok(self.choose(&hm, policy, project));
        }
        let dense = match &colour {
            Some(colour) => self.dense_with(frame, &hm, colour, m)?,
            None => self.dense_of(frame, &hm, m)?,
        };
        Ok(self.choose_dense(&hm, &dense, None, policy, project))
    }

    /// RGB-ST, whose network reads colour alone: the colour map first, then the network
    /// beside the height map and the output cells' rays (the height map only places the
    /// grasp), so the height map is off the critical path. The same grasp and map as the
    /// other methods' order would give (`tests/tests/inference.rs`).
    fn propose_rgb(&self, frame: &RgbdFrame, policy: Policy) -> Result<Choice, PerceptionError> {
        // A frame refused as the other methods refuse it: its buffers first (the height
        // map's first check), then the colour map's and the height map's own.
        frame.validate().map_err(|e| PerceptionError::BadFrame(e.to_string()))?;
        let colour = ColourMap::from_frame(frame, &self.grid)?;
        let student = self.student(Method::RgbSt)?;
        let pose = frame.camera_pose.to_isometry();
        let (oh, ow) = (crate::net::out_len(self.grid.rows), crate::net::out_len(self.grid.cols));
        let (sp, placed) = rayon::join(
            || student.score(&colour, None),
            || -> Result<_, PerceptionError> {
                let hm = HeightMap::from_frame(frame, &self.grid, None)?;
                let cells = Rays::new(&hm, &pose).output_cells(oh, ow);
                Ok((hm, cells))
            },
        );
        let (sp, (hm, cells)) = (sp?, placed?);
        let dense = Dense { oh, ow, z: vec![None; sp.len()], p: sp, rays: Some(cells) };
        Ok(self.choose_dense(&hm, &dense, None, policy, Self::projection(frame)))
    }

    /// A world point's pixel and depth in `frame`'s camera.
    pub fn projection(frame: &RgbdFrame) -> impl Fn(f64, f64, f64) -> ([f64; 2], f64) + '_ {
        let pose = frame.camera_pose.to_isometry();
        move |x: f64, y: f64, z: f64| {
            let p = pose.inverse() * Point3::new(x, y, z);
            let k = &frame.intrinsics;
            ([k.fx * p.x / p.z + k.cx, k.fy * p.y / p.z + k.cy], p.z)
        }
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

    /// FC-GQCNN: the teacher's scores over `hm`, grasp centres on the depth's object mask,
    /// the choice refined between cells; `project` maps a world point to (pixel, depth).
    pub fn choose(&self, hm: &HeightMap, policy: Policy, project: impl Fn(f64, f64, f64) -> ([f64; 2], f64)) -> Choice {
        let objects = object_mask(hm, self.min_object_m);
        // Only the cells a grasp may be centred on are scored: the policy and the published
        // map read no other (the same choice and map as scoring every cell).
        let (oh, ow) = (crate::net::out_len(hm.grid.rows), crate::net::out_len(hm.grid.cols));
        let keep = self.allowed_cells(&hm.grid, oh, ow, Some(&objects));
        let (dense, zs) = self.teacher_dense_at(hm, Some(&keep));
        let step = if zs.len() > 1 { zs[1] - zs[0] } else { 0.01 };
        self.choose_dense(hm, &dense, Some((&objects, step)), policy, project)
    }

    /// The output cells a grasp may be centred on: inside the workspace, and on an object
    /// of `objects` (the depth's object mask) when given.
    fn allowed_cells(&self, g: &Grid, oh: usize, ow: usize, objects: Option<&[bool]>) -> Vec<bool> {
        (0..oh * ow)
            .map(|idx| {
                let (r, c) = ScoreMap::corner(idx / ow, idx % ow);
                let (x, y) = g.corner(r, c);
                x.abs() <= self.half_size[0]
                    && y.abs() <= self.half_size[1]
                    && objects.is_none_or(|objects| on_object(objects, g, r, c))
            })
            .collect()
    }

    /// Applies the policy to one method's dense scores. With `depth_mask` (the depth
    /// method's object mask and its grasp-height step), grasp centres must lie on an object
    /// and the choice is refined by the teacher; without it, any cell of the workspace may
    /// hold a grasp (methods that read colour find objects by their own scores).
    pub fn choose_dense(
        &self,
        hm: &HeightMap,
        s: &Dense,
        depth_mask: Option<(&[bool], f32)>,
        policy: Policy,
        project: impl Fn(f64, f64, f64) -> ([f64; 2], f64),
    ) -> Choice {
        let g = hm.grid;
        let cells = s.oh * s.ow;
        let allowed = self.allowed_cells(&g, s.oh, s.ow, depth_mask.map(|(objects, _)| objects));
        // Best (probability, angle) per cell over the angles whose fingers fit.
        let mut best = vec![(f32::NEG_INFINITY, 0usize); cells];
        for (idx, slot) in best.iter_mut().enumerate() {
            let (r, c) = ScoreMap::corner(idx / s.ow, idx % s.ow);
            let (x, y) = g.corner(r, c);
            for k in (0..ANGLES).filter(|&k| self.fits(x, y, k)) {
                let p = s.p[k * cells + idx];
                if p > slot.0 {
                    *slot = (p, k);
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
        let (p, k) = best[c];
        let z = s.z[k * cells + c];
        let (r, col) = ScoreMap::corner(c / s.ow, c % s.ow);
        let (p, r, col, k, z) = match (depth_mask, z) {
            (Some((objects, step)), Some(z)) if self.refine => {
                let (p, r, col, k, z) = self.refine(hm, objects, (p, r, col, k, z), step);
                (p, r, col, k, Some(z))
            }
            _ => (p, r, col, k, z),
        };
        let (x, y) = g.corner(r, col);
        let angle = bin_angle(k);
        // On camera rays: with a grasp height the grasp is the seen point's, without one a
        // guarded descent along the ray (it meets the object where the camera saw it).
        // On footprints without a grasp height the pixel is taken at the top of the cell.
        let (x, y, ray, zp) = match &s.rays {
            Some(rc) => {
                let seen = rc.seen[c];
                match z {
                    Some(z) => (seen[0], seen[1], None, z as f64),
                    None => (x, y, Some(rc.camera), seen[2]),
                }
            }
            None => (x, y, None, z.unwrap_or_else(|| hm.at(r.min(g.rows - 1), col.min(g.cols - 1)).max(0.0)) as f64),
        };
        let (px, py) = match (&s.rays, ray) {
            (Some(rc), Some(_)) => (rc.seen[c][0], rc.seen[c][1]),
            _ => (x, y),
        };
        let (pixel, depth) = project(px, py, zp);
        let (p2, _) = project(px + 0.01 * angle.cos(), py + 0.01 * angle.sin(), zp);
        Choice {
            schema: SCHEMA_VERSION,
            header: Header::new(0, "world"),
            grasp: Some(Grasp {
                x_m: x,
                y_m: y,
                angle_rad: angle,
                z_m: z.map(|z| z as f64),
                quality: Some(p as f64),
                ray_from_m: ray,
            }),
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
