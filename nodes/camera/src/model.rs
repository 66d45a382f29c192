//! The pinhole camera and its IR projector. Optical frame: x right, y down, z forward.

use nalgebra::{Isometry3, Matrix3, Point3, Rotation3, UnitQuaternion, Vector3};

use glint_shared::config::CameraConfig;
use glint_shared::msg::Intrinsics;

use crate::CameraError;

#[derive(Debug, Clone)]
pub struct CameraModel {
    pub intrinsics: Intrinsics,
    /// World from optical frame.
    pub pose: Isometry3<f64>,
    /// IR projector position, world frame.
    pub projector: Point3<f64>,
    pub min_range_m: f64,
    pub max_range_m: f64,
}

impl CameraModel {
    /// Builds the camera, refusing intrinsics or poses that cannot image the table.
    pub fn from_config(c: &CameraConfig) -> Result<Self, CameraError> {
        let intr =
            Intrinsics { width: c.width_px, height: c.height_px, fx: c.fx_px, fy: c.fy_px, cx: c.cx_px, cy: c.cy_px };
        check_intrinsics(&intr)?;
        let pos = Vector3::from(c.position_m);
        if !(pos.iter().all(|v| v.is_finite())) || pos.z <= 0.0 {
            return Err(CameraError::Pose(format!(
                "camera at {:?} is at or below the table top (z = 0)",
                c.position_m
            )));
        }
        let z = Vector3::from(c.look_at_m) - pos;
        let up = Vector3::from(c.image_up);
        if z.norm() < 1e-9 || up.norm() < 1e-9 || z.normalize().cross(&up.normalize()).norm() < 1e-3 {
            return Err(CameraError::Pose(
                "look_at must differ from the position and not be parallel to image_up".into(),
            ));
        }
        let z = z.normalize();
        // Image y points down, i.e. away from `up`.
        let y = (-(up - z * up.dot(&z))).normalize();
        let x = y.cross(&z);
        let rot =
            UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(Matrix3::from_columns(&[x, y, z])));
        let pose = Isometry3::from_parts(pos.into(), rot);
        let projector = pose * Point3::new(c.projector_baseline_m, 0.0, 0.0);
        Ok(Self { intrinsics: intr, pose, projector, min_range_m: c.min_range_m, max_range_m: c.max_range_m })
    }

    /// World-space ray through pixel (u, v) (pixel centres at integers): origin, unit dir.
    pub fn ray(&self, u: f64, v: f64) -> (Point3<f64>, Vector3<f64>) {
        let i = &self.intrinsics;
        let d = Vector3::new((u - i.cx) / i.fx, (v - i.cy) / i.fy, 1.0).normalize();
        (Point3::from(self.pose.translation.vector), self.pose.rotation * d)
    }

    /// Pixel coordinates and depth of a world point, if in front of the camera.
    pub fn project(&self, p: &Point3<f64>) -> Option<(f64, f64, f64)> {
        let c = self.pose.inverse() * p;
        if c.z <= 1e-6 {
            return None;
        }
        let i = &self.intrinsics;
        Some((i.fx * c.x / c.z + i.cx, i.fy * c.y / c.z + i.cy, c.z))
    }
}

/// Intrinsics must be positive, finite and of a sane size.
pub fn check_intrinsics(i: &Intrinsics) -> Result<(), CameraError> {
    if i.width == 0 || i.height == 0 || i.width > 4096 || i.height > 4096 {
        return Err(CameraError::Intrinsics(format!(
            "image size {} x {} must be between 1 and 4096",
            i.width, i.height
        )));
    }
    for (n, v) in [("fx", i.fx), ("fy", i.fy)] {
        if !(v.is_finite() && v > 0.0) {
            return Err(CameraError::Intrinsics(format!("{n} = {v} must be a positive number of pixels")));
        }
    }
    if !(i.cx.is_finite() && i.cy.is_finite()) {
        return Err(CameraError::Intrinsics("principal point is not finite".into()));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_camera_looks_down_with_the_robot_at_the_top_of_the_image() {
        let m = CameraModel::from_config(&CameraConfig::default()).expect("camera");
        let (_, d) = m.ray(m.intrinsics.cx, m.intrinsics.cy);
        assert!((d - Vector3::new(0.0, 0.0, -1.0)).norm() < 1e-9);
        // A point toward the robot (-x) projects above the centre.
        let (_, v, z) = m.project(&Point3::new(-0.1, 0.0, 0.0)).expect("in front");
        assert!(v < m.intrinsics.cy && (z - 0.7).abs() < 1e-9);
        // Round trip pixel -> ray -> table point -> pixel.
        let (o, d) = m.ray(100.0, 50.0);
        let t = -o.z / d.z;
        let (u, v, _) = m.project(&(o + d * t)).expect("in front");
        assert!((u - 100.0).abs() < 1e-9 && (v - 50.0).abs() < 1e-9);
        // The 75 mm projector sits along image x.
        assert!(((m.projector - o).norm() - 0.075).abs() < 1e-12);
    }

    #[test]
    fn bad_intrinsics_and_poses_are_named() {
        let mut c = CameraConfig { fx_px: 0.0, ..Default::default() };
        assert!(CameraModel::from_config(&c).unwrap_err().to_string().contains("fx"));
        c = CameraConfig { fy_px: -5.0, ..Default::default() };
        assert!(CameraModel::from_config(&c).unwrap_err().to_string().contains("fy"));
        c = CameraConfig { position_m: [0.0, 0.0, -0.2], ..Default::default() };
        assert!(CameraModel::from_config(&c).unwrap_err().to_string().contains("below the table"));
        c = CameraConfig { width_px: 0, ..Default::default() };
        assert!(CameraModel::from_config(&c).is_err());
    }
}
