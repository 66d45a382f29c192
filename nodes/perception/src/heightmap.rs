//! Any RGB-D frame resampled to a top-down height map at the network's metric resolution.
//!
//! The teacher works on heights above the table on a fixed metric grid (3 mm per cell), not
//! on camera pixels: a frame is unprojected with its own intrinsics and pose, so cameras with
//! other intrinsics, heights or tilts give the network the same input (FC-GQCNN's users found
//! its pixel-based model tied to one camera, `docs/sources.md` (FC-GQCNN)).

use nalgebra::{Isometry3, Point3, Vector3};
use rayon::prelude::*;

use glint_shared::msg::{Intrinsics, RgbdFrame};

use crate::PerceptionError;

/// Metres per height-map cell.
pub const CELL_M: f64 = 0.003;

/// A metric grid on the table plane: cell (r, c) spans x in [x0 + c·res, x0 + (c+1)·res) and
/// y in [y0 + r·res, ...). Angles are measured from +x toward +y, in the world and on the grid.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Grid {
    pub x0: f64,
    pub y0: f64,
    pub res: f64,
    pub cols: usize,
    pub rows: usize,
}

impl Grid {
    /// A grid over `[-hx, hx] x [-hy, hy]` plus `margin` cells on every side.
    pub fn centred(hx: f64, hy: f64, margin: usize) -> Self {
        let cols = (2.0 * hx / CELL_M).ceil() as usize + 2 * margin;
        let rows = (2.0 * hy / CELL_M).ceil() as usize + 2 * margin;
        Self { x0: -(cols as f64) * CELL_M / 2.0, y0: -(rows as f64) * CELL_M / 2.0, res: CELL_M, cols, rows }
    }

    /// World position of the corner shared by cells (r-1, c-1) and (r, c).
    pub fn corner(&self, r: usize, c: usize) -> (f64, f64) {
        (self.x0 + c as f64 * self.res, self.y0 + r as f64 * self.res)
    }

    /// The nearest cell corner to a world position.
    pub fn nearest_corner(&self, x: f64, y: f64) -> (i64, i64) {
        (((y - self.y0) / self.res).round() as i64, ((x - self.x0) / self.res).round() as i64)
    }
}

/// Heights above the table, metres, row-major on `grid`.
#[derive(Debug, Clone)]
pub struct HeightMap {
    pub grid: Grid,
    pub h: Vec<f32>,
    /// Cells that got a depth return (the rest were filled from their neighbours).
    pub valid: Vec<bool>,
}

/// Image rows a task of the height map's projection takes at least (each task keeps a
/// map of its own: 480 rows make at most 15 of them).
const ROWS_PER_BAND: usize = 32;

impl HeightMap {
    pub fn at(&self, r: usize, c: usize) -> f32 {
        self.h[r * self.grid.cols + c]
    }

    /// Builds the height map of `frame` on `grid`; `world_from_camera` overrides the frame's
    /// own camera pose (e.g. a pose estimated from the table plane).
    pub fn from_frame(
        frame: &RgbdFrame,
        grid: &Grid,
        world_from_camera: Option<Isometry3<f64>>,
    ) -> Result<Self, PerceptionError> {
        frame.validate().map_err(|e| PerceptionError::BadFrame(e.to_string()))?;
        let depth = frame.depth_values();
        let pose = match world_from_camera {
            Some(p) => p,
            None => {
                frame.camera_pose.validate().map_err(|e| PerceptionError::BadFrame(format!("camera pose: {e}")))?;
                frame.camera_pose.to_isometry()
            }
        };
        Self::from_depth(&depth, &frame.intrinsics, &pose, grid)
    }

    /// Everything [`from_frame`](Self::from_frame) checks before it projects: buffer sizes,
    /// the camera pose, the intrinsics and every depth value.
    pub fn check_frame(frame: &RgbdFrame) -> Result<(), PerceptionError> {
        frame.validate().map_err(|e| PerceptionError::BadFrame(e.to_string()))?;
        frame.camera_pose.validate().map_err(|e| PerceptionError::BadFrame(format!("camera pose: {e}")))?;
        check_depth(&frame.depth_values(), &frame.intrinsics)
    }

    /// As [`from_frame`](Self::from_frame), from raw depth (metres, 0 = no reading).
    pub fn from_depth(
        depth: &[f32],
        k: &Intrinsics,
        pose: &Isometry3<f64>,
        grid: &Grid,
    ) -> Result<Self, PerceptionError> {
        let (w, hgt) = (k.width as usize, k.height as usize);
        check_depth(depth, k)?;
        let n = grid.rows * grid.cols;
        // The top surface: the highest return in each cell, each band of image rows into a
        // map of its own, then the bands' maps merged (a maximum: the same in any order, so
        // the same map whatever the thread count).
        let mut h = (0..hgt)
            .into_par_iter()
            .with_min_len(ROWS_PER_BAND)
            .fold(
                || vec![f32::NEG_INFINITY; n],
                |mut h, v| {
                    for u in 0..w {
                        let d = depth[v * w + u] as f64;
                        if d <= 0.0 {
                            continue;
                        }
                        let p = pose * Point3::new((u as f64 - k.cx) * d / k.fx, (v as f64 - k.cy) * d / k.fy, d);
                        // Compared and cast as floor's would be (`Rays::height`).
                        let c = (p.x - grid.x0) / grid.res;
                        let r = (p.y - grid.y0) / grid.res;
                        if c < 0.0 || r < 0.0 || c >= grid.cols as f64 || r >= grid.rows as f64 {
                            continue;
                        }
                        let i = r as usize * grid.cols + c as usize;
                        h[i] = h[i].max(p.z as f32);
                    }
                    h
                },
            )
            .reduce(
                || vec![f32::NEG_INFINITY; n],
                |mut a, b| {
                    a.iter_mut().zip(b).for_each(|(x, y)| *x = x.max(y));
                    a
                },
            );
        if !h.iter().any(|x| x.is_finite()) {
            return Err(PerceptionError::BadFrame(
                "no valid depth over the workspace (every pixel reads 0 or lies outside the grid)".into(),
            ));
        }
        let mut valid: Vec<bool> = h.iter().map(|x| x.is_finite()).collect();
        fill_holes(&mut h, grid.rows, grid.cols);
        // A cell without a return of its own is valid when the pixel that sees it has
        // depth: a camera coarser than the grid leaves cells between its pixels empty.
        let cam = pose.inverse();
        for (i, ok) in valid.iter_mut().enumerate().filter(|(_, ok)| !**ok) {
            let (x, y) = grid.corner(i / grid.cols, i % grid.cols);
            let p = cam * Point3::new(x + grid.res / 2.0, y + grid.res / 2.0, h[i] as f64);
            if p.z <= 1e-6 {
                continue;
            }
            let (u, v) = ((k.fx * p.x / p.z + k.cx).round(), (k.fy * p.y / p.z + k.cy).round());
            if u >= 0.0 && v >= 0.0 && (u as usize) < w && (v as usize) < hgt {
                *ok = depth[v as usize * w + u as usize] > 0.0;
            }
        }
        Ok(Self { grid: *grid, h, valid })
    }
}

/// The 4-neighbourhood of cell `i` on a `rows x cols` grid.
pub fn neighbours4(i: usize, rows: usize, cols: usize) -> impl Iterator<Item = usize> {
    let (r, c) = (i / cols, i % cols);
    [(r > 0).then(|| i - cols), (r + 1 < rows).then(|| i + cols), (c > 0).then(|| i - 1), (c + 1 < cols).then(|| i + 1)]
        .into_iter()
        .flatten()
}

/// Fills cells without a reading from their filled neighbours (mean of the 4-neighbourhood,
/// grown ring by ring); what is left after 64 rings reads as table (0).
fn fill_holes(h: &mut [f32], rows: usize, cols: usize) {
    // The holes left, in index order: each pass fills those with a neighbour that has a
    // height (from the heights before the pass), and only the rest are looked at again.
    let mut holes: Vec<usize> = (0..h.len()).filter(|&i| !h[i].is_finite()).collect();
    for _ in 0..64 {
        if holes.is_empty() {
            return;
        }
        let mut updates = Vec::new();
        for &i in &holes {
            let (mut s, mut k) = (0.0f32, 0);
            for j in neighbours4(i, rows, cols) {
                if h[j].is_finite() {
                    s += h[j];
                    k += 1;
                }
            }
            if k > 0 {
                updates.push((i, s / k as f32));
            }
        }
        if updates.is_empty() {
            break;
        }
        for &(i, v) in &updates {
            h[i] = v;
        }
        holes.retain(|&i| !h[i].is_finite());
    }
    for x in h.iter_mut().filter(|x| !x.is_finite()) {
        *x = 0.0;
    }
}

/// Depth of the intrinsics' size, a pinhole camera, every value finite and >= 0.
fn check_depth(depth: &[f32], k: &Intrinsics) -> Result<(), PerceptionError> {
    let (w, hgt) = (k.width as usize, k.height as usize);
    if depth.len() != w * hgt {
        return Err(PerceptionError::BadFrame(format!(
            "depth has {} values, {}x{} needs {}",
            depth.len(),
            w,
            hgt,
            w * hgt
        )));
    }
    if !(k.fx > 0.0 && k.fy > 0.0 && k.fx.is_finite() && k.fy.is_finite() && k.cx.is_finite() && k.cy.is_finite()) {
        return Err(PerceptionError::BadFrame(format!(
            "intrinsics fx {} fy {} cx {} cy {} are not a camera",
            k.fx, k.fy, k.cx, k.cy
        )));
    }
    if let Some(i) = depth.iter().position(|d| !d.is_finite() || *d < 0.0) {
        let bad = depth.iter().filter(|d| !d.is_finite() || **d < 0.0).count();
        return Err(PerceptionError::BadFrame(format!(
            "depth has {bad} non-finite or negative values (first at pixel x {} y {}: {}); use 0 for no reading",
            i % w,
            i / w,
            depth[i]
        )));
    }
    Ok(())
}

/// A camera pose estimated from the table: the dominant plane of the depth image (iterated
/// least squares on the points within 1.5 cm of the current plane, starting from the median
/// depth) becomes z = 0, with world x along image x. For frames that come without a pose
/// (e.g. recorded data from an overhead camera).
pub fn pose_from_table(depth: &[f32], k: &Intrinsics) -> Result<Isometry3<f64>, PerceptionError> {
    let (w, hgt) = (k.width as usize, k.height as usize);
    if depth.len() != w * hgt {
        return Err(PerceptionError::BadFrame(format!(
            "depth has {} values, {w}x{hgt} needs {}",
            depth.len(),
            w * hgt
        )));
    }
    let pts: Vec<Vector3<f64>> = (0..hgt)
        .step_by(4)
        .flat_map(|v| (0..w).step_by(4).map(move |u| (u, v)))
        .filter_map(|(u, v)| {
            let d = depth[v * w + u] as f64;
            (d.is_finite() && d > 0.0)
                .then(|| Vector3::new((u as f64 - k.cx) * d / k.fx, (v as f64 - k.cy) * d / k.fy, d))
        })
        .collect();
    if pts.len() < 100 {
        return Err(PerceptionError::BadFrame("too few depth readings to find the table plane".into()));
    }
    let mut zs: Vec<f64> = pts.iter().map(|p| p.z).collect();
    zs.sort_by(f64::total_cmp);
    // Plane n·p = d with n toward the camera (n.z < 0 in the optical frame).
    let mut n = Vector3::new(0.0, 0.0, -1.0);
    let mut d = -zs[zs.len() / 2];
    for _ in 0..4 {
        let inl: Vec<&Vector3<f64>> = pts.iter().filter(|p| (n.dot(p) - d).abs() < 0.015).collect();
        if inl.len() < 50 {
            break;
        }
        let c = inl.iter().fold(Vector3::zeros(), |a, p| a + **p) / inl.len() as f64;
        let mut cov = nalgebra::Matrix3::zeros();
        for p in &inl {
            let q = **p - c;
            cov += q * q.transpose();
        }
        let eig = cov.symmetric_eigen();
        let i = eig.eigenvalues.imin();
        let mut m = eig.eigenvectors.column(i).into_owned();
        if m.z > 0.0 {
            m = -m;
        }
        n = m.normalize();
        d = n.dot(&c);
    }
    // World axes in the optical frame: z = n (up, toward the camera), x along image y
    // (down the image) and y along image x, as the cell's own camera is mounted: the
    // workspace's long axis (world y) lies along the image's long side.
    let z = n;
    let x = (Vector3::y() - z * z.y).normalize();
    let y = z.cross(&x);
    let rot = nalgebra::Rotation3::from_matrix_unchecked(nalgebra::Matrix3::from_columns(&[x, y, z]));
    // The point of the plane on the optical axis is the world origin.
    let t = Vector3::new(0.0, 0.0, d / n.z);
    let camera_from_world = Isometry3::from_parts(t.into(), nalgebra::UnitQuaternion::from_rotation_matrix(&rot));
    Ok(camera_from_world.inverse())
}
