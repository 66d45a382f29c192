//! Poses and frames. Glint's world frame: origin at the centre of the workspace on the
//! table top, z up, x pointing away from the robot, y to the robot's left. SI units.

use nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};

/// What makes a pose unusable.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum PoseError {
    #[error("pose position is not finite: {0:?}")]
    Position([f64; 3]),
    #[error("pose orientation is not finite: {0:?}")]
    Orientation([f64; 4]),
    #[error("pose quaternion norm {0} is far from 1")]
    Norm(f64),
}

/// A rigid transform as it travels on the wire: position in metres and a unit
/// quaternion in (x, y, z, w) order.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Pose {
    pub position_m: [f64; 3],
    pub orientation_xyzw: [f64; 4],
}

impl Default for Pose {
    fn default() -> Self {
        Self::IDENTITY
    }
}

impl Pose {
    pub const IDENTITY: Pose = Pose { position_m: [0.0; 3], orientation_xyzw: [0.0, 0.0, 0.0, 1.0] };

    pub fn from_isometry(iso: &Isometry3<f64>) -> Self {
        let t = iso.translation.vector;
        let q = iso.rotation.quaternion();
        Self { position_m: [t.x, t.y, t.z], orientation_xyzw: [q.i, q.j, q.k, q.w] }
    }

    /// Converts to an isometry; the quaternion is normalised. Call [`Pose::validate`]
    /// first on anything from outside the process.
    pub fn to_isometry(&self) -> Isometry3<f64> {
        let [x, y, z] = self.position_m;
        let [qx, qy, qz, qw] = self.orientation_xyzw;
        Isometry3::from_parts(
            Translation3::new(x, y, z),
            UnitQuaternion::from_quaternion(Quaternion::new(qw, qx, qy, qz)),
        )
    }

    /// Checks that every number is finite and the quaternion is not degenerate.
    pub fn validate(&self) -> Result<(), PoseError> {
        if self.position_m.iter().any(|v| !v.is_finite()) {
            return Err(PoseError::Position(self.position_m));
        }
        if self.orientation_xyzw.iter().any(|v| !v.is_finite()) {
            return Err(PoseError::Orientation(self.orientation_xyzw));
        }
        let n: f64 = self.orientation_xyzw.iter().map(|v| v * v).sum::<f64>().sqrt();
        if !(0.5..=1.5).contains(&n) {
            return Err(PoseError::Norm(n));
        }
        Ok(())
    }

    pub fn translation(&self) -> Vector3<f64> {
        Vector3::from(self.position_m)
    }
}

/// Wraps an angle to (-pi, pi].
pub fn wrap_angle(a: f64) -> f64 {
    let t = std::f64::consts::TAU;
    let mut r = a.rem_euclid(t);
    if r > std::f64::consts::PI {
        r -= t;
    }
    r
}

/// Orientation of a top-down gripper whose finger-closing axis makes angle `theta`
/// (about world z) with world x: gripper z points down, gripper y is the closing axis.
pub fn top_down_rotation(theta: f64) -> UnitQuaternion<f64> {
    let (s, c) = theta.sin_cos();
    let y = Vector3::new(c, s, 0.0);
    let z = Vector3::new(0.0, 0.0, -1.0);
    let x = y.cross(&z);
    let m = nalgebra::Matrix3::from_columns(&[x, y, z]);
    UnitQuaternion::from_rotation_matrix(&nalgebra::Rotation3::from_matrix_unchecked(m))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pose_round_trips_through_isometry() {
        let iso = Isometry3::new(Vector3::new(0.1, -0.2, 0.3), Vector3::new(0.3, 0.2, -0.1));
        let back = Pose::from_isometry(&iso).to_isometry();
        assert!((back.translation.vector - iso.translation.vector).norm() < 1e-12);
        assert!(back.rotation.angle_to(&iso.rotation) < 1e-12);
    }

    #[test]
    fn validate_rejects_nan_and_zero_quaternion() {
        let mut p = Pose::IDENTITY;
        assert!(p.validate().is_ok());
        p.position_m[1] = f64::NAN;
        assert!(matches!(p.validate(), Err(PoseError::Position(_))));
        assert!(p.validate().unwrap_err().to_string().contains("position"));
        let q = Pose { orientation_xyzw: [0.0; 4], ..Pose::IDENTITY };
        assert!(matches!(q.validate(), Err(PoseError::Norm(_))));
        assert!(q.validate().unwrap_err().to_string().contains("norm"));
    }

    #[test]
    fn top_down_axes() {
        let r = top_down_rotation(0.3);
        let z = r * Vector3::z();
        let y = r * Vector3::y();
        assert!((z - Vector3::new(0.0, 0.0, -1.0)).norm() < 1e-12);
        assert!((y - Vector3::new(0.3f64.cos(), 0.3f64.sin(), 0.0)).norm() < 1e-12);
    }

    #[test]
    fn wrap() {
        assert!((wrap_angle(3.0 * std::f64::consts::PI) - std::f64::consts::PI).abs() < 1e-12);
        assert!((wrap_angle(-0.5) + 0.5).abs() < 1e-12);
    }
}
