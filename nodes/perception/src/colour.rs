//! The colour image on the workspace grid: the students see colour in the same metric
//! cells as the teacher's height map. The table plane (z = 0) is known, so each cell's
//! centre on it is projected into the image with the frame's own intrinsics and pose and
//! the colour is read there (bilinear); cells the camera does not see read mid-grey.
//! An object's top is seen slightly off its footprint (parallax from the camera 0.7 m up);
//! the same holds in training and in use, so the network learns it.

use nalgebra::{Isometry3, Point3};

use glint_shared::msg::{Intrinsics, RgbdFrame};

use crate::PerceptionError;
use crate::heightmap::Grid;

/// Colour in [0, 1] (sRGB values / 255) per grid cell, channel-major: `c[ch * n + i]`.
#[derive(Debug, Clone)]
pub struct ColourMap {
    pub grid: Grid,
    pub c: Vec<f32>,
}

/// What a cell outside the image reads.
pub const UNSEEN: f32 = 0.5;

impl ColourMap {
    /// The colour of `frame` on `grid` (the frame's own camera pose).
    pub fn from_frame(frame: &RgbdFrame, grid: &Grid) -> Result<Self, PerceptionError> {
        let (w, h) = (frame.intrinsics.width as usize, frame.intrinsics.height as usize);
        if frame.rgb.len() != 3 * w * h {
            return Err(PerceptionError::BadFrame(format!(
                "colour has {} bytes, {w}x{h} needs {} (an RGB method needs the colour image)",
                frame.rgb.len(),
                3 * w * h
            )));
        }
        frame.camera_pose.validate().map_err(|e| PerceptionError::BadFrame(format!("camera pose: {e}")))?;
        Ok(Self::from_rgb(&frame.rgb, &frame.intrinsics, &frame.camera_pose.to_isometry(), grid))
    }

    /// As [`from_frame`](Self::from_frame), from raw 8-bit RGB of the right size.
    pub fn from_rgb(rgb: &[u8], k: &Intrinsics, world_from_camera: &Isometry3<f64>, grid: &Grid) -> Self {
        let (w, h) = (k.width as usize, k.height as usize);
        let n = grid.rows * grid.cols;
        let mut c = vec![UNSEEN; 3 * n];
        let cam = world_from_camera.inverse();
        for r in 0..grid.rows {
            for col in 0..grid.cols {
                let (x, y) = grid.corner(r, col);
                let p = cam * Point3::new(x + grid.res / 2.0, y + grid.res / 2.0, 0.0);
                if p.z <= 1e-6 {
                    continue;
                }
                let (u, v) = (k.fx * p.x / p.z + k.cx, k.fy * p.y / p.z + k.cy);
                if !(u >= 0.0 && v >= 0.0 && u <= (w - 1) as f64 && v <= (h - 1) as f64) {
                    continue;
                }
                let (u0, v0) = ((u as usize).min(w.saturating_sub(2)), (v as usize).min(h.saturating_sub(2)));
                let (fu, fv) = ((u - u0 as f64) as f32, (v - v0 as f64) as f32);
                let i = r * grid.cols + col;
                for ch in 0..3 {
                    let at = |uu: usize, vv: usize| rgb[(vv * w + uu) * 3 + ch] as f32 / 255.0;
                    let top = at(u0, v0) * (1.0 - fu) + at(u0 + 1, v0) * fu;
                    let bottom = at(u0, v0 + 1) * (1.0 - fu) + at(u0 + 1, v0 + 1) * fu;
                    c[ch * n + i] = top * (1.0 - fv) + bottom * fv;
                }
            }
        }
        Self { grid: *grid, c }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Translation3, UnitQuaternion, Vector3};

    #[test]
    fn a_table_point_lands_in_its_own_cell_and_unseen_cells_are_grey() {
        // A camera 0.7 m above the table looking straight down, image x along world x.
        let k = Intrinsics { width: 64, height: 48, fx: 60.0, fy: 60.0, cx: 31.5, cy: 23.5 };
        let pose = Isometry3::from_parts(
            Translation3::new(0.0, 0.0, 0.7),
            UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI),
        );
        // One bright pixel; everything else black.
        let mut rgb = vec![0u8; 64 * 48 * 3];
        let (u, v) = (40usize, 20usize);
        rgb[(v * 64 + u) * 3] = 255;
        let grid = Grid { x0: -1.0, y0: -1.0, res: 0.01, cols: 200, rows: 200 };
        let m = ColourMap::from_rgb(&rgb, &k, &pose, &grid);
        // The pixel's ray meets the table at (x, y) = (u - cx, -(v - cy)) * 0.7 / f.
        let (x, y) = ((u as f64 - k.cx) * 0.7 / k.fx, -(v as f64 - k.cy) * 0.7 / k.fy);
        let (r, c) = (((y + 1.0) / 0.01).floor() as usize, ((x + 1.0) / 0.01).floor() as usize);
        let n = grid.rows * grid.cols;
        let red_at = |r: usize, c: usize| m.c[r * grid.cols + c];
        // Red and nothing else: unseen cells are grey, the rest of the image black.
        let redness = |i: usize| m.c[i] - m.c[n + i];
        let best = (0..n).max_by(|a, b| redness(*a).total_cmp(&redness(*b))).expect("cells");
        let (br, bc) = (best / grid.cols, best % grid.cols);
        assert!(br.abs_diff(r) <= 1 && bc.abs_diff(c) <= 1, "brightest cell ({br}, {bc}), the pixel's ({r}, {c})");
        assert!(red_at(br, bc) > 0.2 && m.c[n + best] == 0.0 && m.c[2 * n + best] == 0.0, "red only");
        // The grid's far corner is outside the camera's view: grey.
        assert_eq!(m.c[0], UNSEEN);
    }
}
