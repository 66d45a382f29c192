//! The cell's fixed geometry in the world frame, derived from the config: where the
//! robot stands, the table, and the four walls. Used by the planner's checks and by
//! the simulator, so both see the same cell.

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};

use crate::config::CellConfig;

/// An axis-aligned box in the world frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Aabb {
    pub center: Vector3<f64>,
    pub half: Vector3<f64>,
}

impl Aabb {
    /// Distance from a point to the box (0 inside).
    pub fn distance(&self, p: &Vector3<f64>) -> f64 {
        let d = (p - self.center).abs() - self.half;
        d.map(|v| v.max(0.0)).norm()
    }
}

/// Half-extent of the table top beyond the walls, m.
pub const TABLE_MARGIN_M: f64 = 0.4;
/// Thickness of the table slab, m.
pub const TABLE_THICKNESS_M: f64 = 0.05;

#[derive(Debug, Clone)]
pub struct CellGeometry {
    /// right_arm_base_link in the world frame.
    pub base: Isometry3<f64>,
    /// The table slab; its top face is z = 0.
    pub table: Aabb,
    /// Walls: -x (robot side), +x, -y, +y.
    pub walls: [Aabb; 4],
    /// Inner half sizes of the workspace.
    pub half_size: [f64; 2],
}

impl CellGeometry {
    pub fn new(cfg: &CellConfig) -> Self {
        let r = &cfg.robot;
        let base = Isometry3::from_parts(
            Translation3::new(r.base_xyz_m[0], r.base_xyz_m[1], r.base_xyz_m[2]),
            UnitQuaternion::from_axis_angle(&Vector3::z_axis(), r.base_yaw_rad),
        );
        let w = &cfg.workspace;
        let (hx, hy) = (w.size_m[0] / 2.0, w.size_m[1] / 2.0);
        let (t, h) = (w.wall_thickness_m, w.wall_height_m);
        let wall = |cx: f64, cy: f64, ex: f64, ey: f64| Aabb {
            center: Vector3::new(cx, cy, h / 2.0),
            half: Vector3::new(ex, ey, h / 2.0),
        };
        let walls = [
            wall(-hx - t / 2.0, 0.0, t / 2.0, hy + t),
            wall(hx + t / 2.0, 0.0, t / 2.0, hy + t),
            wall(0.0, -hy - t / 2.0, hx + t, t / 2.0),
            wall(0.0, hy + t / 2.0, hx + t, t / 2.0),
        ];
        let table = Aabb {
            center: Vector3::new(0.0, 0.0, -TABLE_THICKNESS_M / 2.0),
            half: Vector3::new(hx + TABLE_MARGIN_M, hy + TABLE_MARGIN_M, TABLE_THICKNESS_M / 2.0),
        };
        Self { base, table, walls, half_size: [hx, hy] }
    }

    /// Is the world point (x, y) inside the walls?
    pub fn inside(&self, x: f64, y: f64) -> bool {
        x.abs() < self.half_size[0] && y.abs() < self.half_size[1]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn walls_enclose_the_workspace() {
        let g = CellGeometry::new(&CellConfig::default());
        assert!(g.inside(0.0, 0.0) && !g.inside(0.2, 0.0));
        for w in &g.walls {
            assert!(w.distance(&Vector3::zeros()) > 0.18);
        }
        assert!((g.walls[1].distance(&Vector3::new(0.19, 0.0, 0.02))).abs() < 1e-12);
        assert!((g.table.center.z + g.table.half.z).abs() < 1e-12, "table top at z = 0");
    }
}
