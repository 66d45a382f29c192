//! The cell's body: `[workspace]`, `[robot]`, `[gripper]`, `[planner]`, `[sim]`.

use serde::{Deserialize, Serialize};

/// The table and the aluminium walls around the workspace (world frame: origin at the
/// workspace centre on the table top, x away from the robot).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct WorkspaceConfig {
    /// Inner size of the walled workspace along world x and y, m.
    pub size_m: [f64; 2],
    pub wall_height_m: f64,
    pub wall_thickness_m: f64,
    pub table_friction: f64,
}

impl WorkspaceConfig {
    /// The largest random crop that fits in the workspace: its shorter side.
    pub fn max_crop_side_m(&self) -> f64 {
        self.size_m[0].min(self.size_m[1])
    }
}

impl Default for WorkspaceConfig {
    fn default() -> Self {
        Self { size_m: [0.38, 0.65], wall_height_m: 0.05, wall_thickness_m: 0.02, table_friction: 0.5 }
    }
}

impl WorkspaceConfig {
    /// Is (x, y) inside the walls, at least `margin` from them?
    pub fn contains(&self, x: f64, y: f64, margin: f64) -> bool {
        x.abs() <= self.size_m[0] / 2.0 - margin && y.abs() <= self.size_m[1] / 2.0 - margin
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RobotConfig {
    /// Position of right_arm_base_link in the world frame, m.
    pub base_xyz_m: [f64; 3],
    /// Yaw of right_arm_base_link about world z, rad.
    pub base_yaw_rad: f64,
    /// TCP position of the home pose (gripper pointing down), world frame. Held objects
    /// are released here, so it lies outside the workspace and out of the camera's view.
    pub home_tcp_m: [f64; 3],
}

impl Default for RobotConfig {
    fn default() -> Self {
        Self { base_xyz_m: [-0.65, 0.0, 0.10], base_yaw_rad: 0.0, home_tcp_m: [-0.1, 0.45, 0.30] }
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct GripperConfig {
    /// Grip force limit per finger, N (the electric gripper's effort limit is 20 N).
    pub force_n: f64,
    /// Finger speed while closing or opening, m/s per finger.
    pub speed_mps: f64,
    /// Friction of the finger pads.
    pub pad_friction: f64,
}

impl Default for GripperConfig {
    fn default() -> Self {
        Self { force_n: 10.0, speed_mps: 0.08, pad_friction: 1.0 }
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PlannerConfig {
    /// Pre-grasp: TCP this far above the grasp point, m.
    pub approach_height_m: f64,
    /// Lift after closing, m.
    pub lift_height_m: f64,
    /// Fraction of the URDF joint velocity limits that trajectories may use.
    pub velocity_scale: f64,
    /// Joint acceleration limits, rad/s^2 (not in the URDF; conservative values).
    pub acceleration_rad_s2: [f64; 7],
    /// Cartesian speed of descents and lifts, m/s.
    pub linear_speed_mps: f64,
    /// Lowest TCP height a grasp may ask for, m above the table.
    pub min_tcp_height_m: f64,
    /// A guarded descent is planned down to this TCP height and stops on contact.
    pub guarded_floor_m: f64,
    /// Sample period of planned trajectories, s.
    pub trajectory_dt_s: f64,
    /// Shake after the lift: amplitude along the closing axis (m), frequency (Hz), cycles.
    pub shake_amplitude_m: f64,
    pub shake_frequency_hz: f64,
    pub shake_cycles: u32,
    /// IK acceptance: position (m) and orientation (rad) error.
    pub ik_position_tol_m: f64,
    pub ik_angle_tol_rad: f64,
    /// Clearance that arm links must keep from the table and the walls, m.
    pub collision_margin_m: f64,
}

impl Default for PlannerConfig {
    fn default() -> Self {
        Self {
            approach_height_m: 0.15,
            lift_height_m: 0.2,
            velocity_scale: 0.6,
            acceleration_rad_s2: [6.0, 5.0, 8.0, 8.0, 12.0, 12.0, 15.0],
            linear_speed_mps: 0.1,
            min_tcp_height_m: 0.006,
            guarded_floor_m: 0.002,
            trajectory_dt_s: 1.0 / 120.0,
            shake_amplitude_m: 0.008,
            shake_frequency_hz: 1.5,
            shake_cycles: 2,
            ik_position_tol_m: 0.001,
            ik_angle_tol_rad: 0.01,
            collision_margin_m: 0.005,
        }
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SimConfig {
    /// Physics step, s.
    pub dt_s: f64,
    /// Solver iterations per step (8: with 4, friction at point contacts creeps).
    pub solver_iterations: u32,
    /// Inner PGS iterations per solver iteration. Two are needed for the finger servo
    /// and friction to converge (measured: 1 lets heavier objects slip out).
    pub pgs_iterations: u32,
    /// Contact spring frequency (Hz) and damping ratio (see `docs/sources.md` (Physics (rapier))).
    pub contact_hz: f64,
    pub contact_damping: f64,
    /// Objects are dropped from a box this size (x, y) centred over the workspace...
    pub drop_box_m: [f64; 2],
    /// ...at heights between these, m above the table.
    pub drop_height_m: [f64; 2],
    /// Longest settling time after a drop, s.
    pub settle_max_s: f64,
    /// An object counts as held if it is at least this far above the table at the check.
    pub hold_min_height_m: f64,
    /// Coefficient of rolling resistance (resisting torque = coefficient x weight x height
    /// of the centre of mass above the table) for objects resting on the table or on each
    /// other. rapier models none: without it, round objects that look still creep by
    /// millimetres once woken and a nudged cylinder rolls across the table.
    pub rolling_resistance: f64,
}

impl Default for SimConfig {
    fn default() -> Self {
        Self {
            dt_s: 1.0 / 240.0,
            solver_iterations: 8,
            pgs_iterations: 2,
            contact_hz: 120.0,
            contact_damping: 2.0,
            drop_box_m: [0.2, 0.3],
            drop_height_m: [0.06, 0.2],
            settle_max_s: 8.0,
            hold_min_height_m: 0.1,
            rolling_resistance: 0.02,
        }
    }
}
