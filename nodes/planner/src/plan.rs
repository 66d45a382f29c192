//! Grasp -> arm plan: top-down gripper poses, IK along each segment, time
//! parameterisation, and checks against joint limits, the table and the walls.

use nalgebra::{Isometry3, Translation3, Vector3};
use thiserror::Error;

use glint_shared::cell::CellGeometry;
use glint_shared::config::{CellConfig, GripperConfig, PlannerConfig};
use glint_shared::geometry::{Pose, top_down_rotation};
use glint_shared::msg::{ArmPlan, ErrorKind, Grasp, GripperAction, Header, JointTrajectory, PlanStep, SCHEMA_VERSION};
use glint_shared::robot::{ARM_JOINTS, DOF, NEUTRAL, Sawyer};

use crate::collision::{Hit, SphereModel};
use crate::ik::{self, IkOptions};
use crate::trajectory::{self, Limits};

/// Why a grasp could not be planned.
#[derive(Debug, Clone, Error, PartialEq)]
#[non_exhaustive]
pub enum PlanError {
    #[error("bad input: {0}")]
    BadInput(String),
    #[error("grasp at ({x:.3}, {y:.3}) m lies outside the workspace (|x| <= {hx:.3}, |y| <= {hy:.3})")]
    OutsideWorkspace { x: f64, y: f64, hx: f64, hy: f64 },
    #[error("{what} is unreachable: best IK error {position_err_m:.4} m, {angle_err_rad:.4} rad")]
    Unreachable { what: String, position_err_m: f64, angle_err_rad: f64 },
    #[error("{what}: {detail}")]
    JointLimit { what: String, detail: String },
    #[error("{what}: {part} would hit the {obstacle} ({depth_mm:.1} mm inside the safety margin)")]
    Collision { what: String, part: String, obstacle: String, depth_mm: f64 },
}

impl PlanError {
    pub fn kind(&self) -> ErrorKind {
        match self {
            PlanError::BadInput(_) => ErrorKind::BadInput,
            PlanError::OutsideWorkspace { .. } => ErrorKind::OutsideWorkspace,
            PlanError::Unreachable { .. } => ErrorKind::Unreachable,
            PlanError::JointLimit { .. } => ErrorKind::JointLimit,
            PlanError::Collision { .. } => ErrorKind::Collision,
        }
    }
}

/// Cartesian waypoint spacing of straight-line moves, m.
const LINE_STEP_M: f64 = 0.005;
/// Grasps may not ask for a TCP higher than this above the table, m.
const MAX_GRASP_Z_M: f64 = 0.3;

/// The planner core: no Zenoh, no clock.
#[derive(Debug, Clone)]
pub struct Planner {
    pub robot: Sawyer,
    pub cell: CellGeometry,
    pub cfg: PlannerConfig,
    pub gripper: GripperConfig,
    spheres: SphereModel,
    ik: IkOptions,
    limits: Limits,
    /// Home configuration (computed from `robot.home_tcp_m`).
    pub home: [f64; DOF],
}

impl Planner {
    pub fn new(cfg: &CellConfig) -> Result<Self, PlanError> {
        let robot = Sawyer::load().map_err(|e| PlanError::BadInput(e.to_string()))?;
        let cell = CellGeometry::new(cfg);
        let p = cfg.planner.clone();
        let mut velocity = [0.0; DOF];
        for (v, l) in velocity.iter_mut().zip(&robot.limits) {
            *v = l.velocity * p.velocity_scale;
        }
        let limits = Limits { velocity, acceleration: p.acceleration_rad_s2, max_segments_per_s: None };
        let ik =
            IkOptions { position_tol_m: p.ik_position_tol_m, angle_tol_rad: p.ik_angle_tol_rad, ..Default::default() };
        let spheres = SphereModel::new(&robot);
        let mut planner =
            Self { robot, cell, cfg: p, gripper: cfg.gripper.clone(), spheres, ik, limits, home: NEUTRAL };
        let h = cfg.robot.home_tcp_m;
        let home_pose = planner.tcp_target(h[0], h[1], h[2], std::f64::consts::FRAC_PI_2);
        planner.home = planner.solve("home pose", &home_pose, &NEUTRAL)?;
        Ok(planner)
    }

    /// Top-down TCP pose at world (x, y, z) with closing axis angle `theta`, in the base frame.
    fn tcp_target(&self, x: f64, y: f64, z: f64, theta: f64) -> Isometry3<f64> {
        let world = Isometry3::from_parts(Translation3::new(x, y, z), top_down_rotation(theta));
        self.cell.base.inverse() * world
    }

    fn solve(&self, what: &str, target: &Isometry3<f64>, seed: &[f64; DOF]) -> Result<[f64; DOF], PlanError> {
        ik::solve(&self.robot, target, seed, &self.ik).map(|s| s.q).map_err(|f| PlanError::Unreachable {
            what: what.to_string(),
            position_err_m: f.position_err_m,
            angle_err_rad: f.angle_err_rad,
        })
    }

    /// IK along a straight vertical or horizontal line, chained from `seed`.
    fn line(
        &self,
        what: &str,
        from: [f64; 3],
        to: [f64; 3],
        theta: f64,
        seed: &[f64; DOF],
    ) -> Result<Vec<[f64; DOF]>, PlanError> {
        let d = Vector3::from(to) - Vector3::from(from);
        let n = ((d.norm() / LINE_STEP_M).ceil() as usize).max(1);
        let mut q = *seed;
        let mut out = Vec::with_capacity(n + 1);
        for i in 0..=n {
            let p = Vector3::from(from) + d * (i as f64 / n as f64);
            q = self.solve(what, &self.tcp_target(p.x, p.y, p.z, theta), &q)?;
            out.push(q);
        }
        Ok(out)
    }

    fn check_path(&self, what: &str, traj: &JointTrajectory) -> Result<(), PlanError> {
        for q in &traj.points_rad {
            self.robot
                .check_limits(q, 1e-9)
                .map_err(|e| PlanError::JointLimit { what: what.into(), detail: e.to_string() })?;
            self.spheres.check(&self.robot, &self.cell, q, self.cfg.collision_margin_m).map_err(
                |Hit { part, obstacle, depth_m }| PlanError::Collision {
                    what: what.into(),
                    part: part.into(),
                    obstacle: obstacle.into(),
                    depth_mm: depth_m * 1e3,
                },
            )?;
        }
        Ok(())
    }

    fn move_step(
        &self,
        label: &str,
        waypoints: &[[f64; DOF]],
        cartesian: bool,
        guarded: bool,
    ) -> Result<PlanStep, PlanError> {
        let mut lim = self.limits;
        if cartesian {
            lim.max_segments_per_s = Some(self.cfg.linear_speed_mps / LINE_STEP_M);
        }
        let trajectory = trajectory::parameterise(waypoints, &lim, self.cfg.trajectory_dt_s);
        self.check_path(label, &trajectory)?;
        Ok(PlanStep::Move { label: label.into(), trajectory, guarded })
    }

    /// Everything checked before planning: a finite grasp below the ceiling, inside the
    /// workspace, from a start configuration within the joint limits.
    pub fn validate_request(&self, req: &glint_shared::msg::PlanRequest) -> Result<(), PlanError> {
        self.validate(&req.grasp, &req.start_rad.unwrap_or(self.home))
    }

    fn validate(&self, g: &Grasp, start: &[f64; DOF]) -> Result<(), PlanError> {
        for (name, v) in [("x_m", g.x_m), ("y_m", g.y_m), ("angle_rad", g.angle_rad)] {
            if !v.is_finite() {
                return Err(PlanError::BadInput(format!("grasp {name} is {v}")));
            }
        }
        if let Some(c) = g.ray_from_m {
            if c.iter().any(|v| !v.is_finite()) {
                return Err(PlanError::BadInput(format!("grasp ray_from_m is {c:?}")));
            }
            if c[2] <= self.cfg.approach_height_m + self.cfg.lift_height_m {
                return Err(PlanError::BadInput(format!(
                    "grasp ray_from_m is {:.3} m up: a descent along a camera ray needs the camera above the approach ({:.3} m)",
                    c[2],
                    self.cfg.approach_height_m + self.cfg.lift_height_m
                )));
            }
        }
        if let Some(z) = g.z_m {
            if !z.is_finite() {
                return Err(PlanError::BadInput(format!("grasp z_m is {z}")));
            }
            if z > MAX_GRASP_Z_M {
                return Err(PlanError::BadInput(format!(
                    "grasp z_m = {z:.3} m is above the {MAX_GRASP_Z_M} m ceiling"
                )));
            }
        }
        let [hx, hy] = self.cell.half_size;
        if !self.cell.inside(g.x_m, g.y_m) {
            return Err(PlanError::OutsideWorkspace { x: g.x_m, y: g.y_m, hx, hy });
        }
        self.robot.check_limits(start, 1e-6).map_err(|e| PlanError::BadInput(format!("start configuration: {e}")))
    }

    /// Plans one whole attempt from `start` (or home).
    pub fn plan(&self, g: &Grasp, start: Option<[f64; DOF]>) -> Result<ArmPlan, PlanError> {
        let start = start.unwrap_or(self.home);
        self.validate(g, &start)?;
        let guarded = g.z_m.is_none();
        let bottom = match g.z_m {
            Some(z) => z.max(self.cfg.min_tcp_height_m),
            None => self.cfg.guarded_floor_m,
        };
        let pre_z = if guarded { self.cfg.approach_height_m } else { bottom + self.cfg.approach_height_m };
        let top_z = pre_z + self.cfg.lift_height_m - if guarded { 0.0 } else { self.cfg.approach_height_m };
        // A parallel jaw is symmetric: try the angle and its flip, nearest first.
        let pi = std::f64::consts::PI;
        let mut candidates = Vec::new();
        let mut last_err = None;
        for theta in [g.angle_rad, g.angle_rad + pi] {
            let [px, py, _] = along(g, pre_z);
            let target = self.tcp_target(px, py, pre_z, theta);
            match self.solve("pre-grasp", &target, &start) {
                Ok(q) => {
                    let d: f64 = q.iter().zip(&start).map(|(a, b)| (a - b).powi(2)).sum();
                    candidates.push((d, theta, q));
                }
                Err(e) => last_err = Some(e),
            }
        }
        candidates.sort_by(|a, b| a.0.total_cmp(&b.0));
        for (_, theta, pre_q) in candidates {
            match self.plan_with(g, start, theta, pre_q, bottom, pre_z, top_z, guarded) {
                Ok(p) => return Ok(p),
                Err(e) => last_err = Some(e),
            }
        }
        Err(last_err.unwrap_or_else(|| PlanError::BadInput("no orientation candidate".into())))
    }

    #[allow(clippy::too_many_arguments)]
    fn plan_with(
        &self,
        g: &Grasp,
        start: [f64; DOF],
        theta: f64,
        pre_q: [f64; DOF],
        bottom: f64,
        pre_z: f64,
        top_z: f64,
        guarded: bool,
    ) -> Result<ArmPlan, PlanError> {
        let t0 = std::time::Instant::now();
        let [x, y, _] = along(g, pre_z);
        let descent = self.line("descent", [x, y, pre_z], along(g, bottom), theta, &pre_q)?;
        let grasp_q = *descent.last().unwrap_or(&pre_q);
        // The lift retraces the descent (so it can be joined wherever a guarded descent
        // stopped), then goes on up.
        let mut lift: Vec<_> = descent.iter().rev().copied().collect();
        if top_z > pre_z + 1e-6 {
            lift.extend(self.line("lift", [x, y, pre_z], [x, y, top_z], theta, &pre_q)?.into_iter().skip(1));
        }
        let top_q = *lift.last().unwrap_or(&pre_q);
        let gap_time = self.robot.finger_travel_m / self.gripper.speed_mps;
        let approach = self.move_step("approach", &[start, pre_q], false, false)?;
        let descend = self.move_step("descend", &descent, true, guarded)?;
        let lift = self.move_step("lift", &lift, true, false)?;
        let carry = self.move_step("carry", &[top_q, self.home], false, false)?;
        // Near the edge of the reach a full shake can exceed the joint limits: halve the
        // amplitude until it fits (at most twice).
        let mut shake = Err(PlanError::BadInput("no shake".into()));
        for k in 0..3 {
            shake = self.shake(x, y, top_z, theta, &top_q, 0.5f64.powi(k));
            if shake.is_ok() {
                break;
            }
        }
        let steps = vec![
            PlanStep::Gripper {
                action: GripperAction::Open,
                force_n: self.gripper.force_n,
                speed_mps: self.gripper.speed_mps,
                duration_s: gap_time + 0.05,
            },
            approach,
            descend,
            PlanStep::Gripper {
                action: GripperAction::Close,
                force_n: self.gripper.force_n,
                speed_mps: self.gripper.speed_mps,
                duration_s: gap_time + 0.3,
            },
            lift,
            shake?,
            PlanStep::CheckHold,
            carry,
            PlanStep::Gripper {
                action: GripperAction::Open,
                force_n: self.gripper.force_n,
                speed_mps: self.gripper.speed_mps,
                duration_s: gap_time + 0.2,
            },
        ];
        let grasp_pose = Pose::from_isometry(&(self.cell.base * self.robot.fk(&grasp_q).tcp));
        Ok(ArmPlan {
            schema: SCHEMA_VERSION,
            header: Header::new(0, "world"),
            grasp: g.clone(),
            grasp_pose,
            joint_names: ARM_JOINTS.iter().map(|s| s.to_string()).collect(),
            steps,
            planning_ms: t0.elapsed().as_secs_f64() * 1e3,
        })
    }

    /// Shake along the closing axis: a sinusoid sampled at the trajectory period, IK at
    /// each sample, then checked against the limits like every other move.
    fn shake(&self, x: f64, y: f64, z: f64, theta: f64, seed: &[f64; DOF], scale: f64) -> Result<PlanStep, PlanError> {
        let c = &self.cfg;
        let dt = c.trajectory_dt_s;
        let dur = c.shake_cycles as f64 / c.shake_frequency_hz;
        let n = (dur / dt).ceil() as usize;
        let (s, co) = theta.sin_cos();
        let mut q = *seed;
        let mut points = Vec::with_capacity(n + 1);
        for k in 0..=n {
            let t = (k as f64 * dt).min(dur);
            // Smooth start and end: the amplitude ramps with sin^2 over the first and last cycle.
            let ramp = (std::f64::consts::PI * t / dur).sin().powi(2);
            let a = scale * c.shake_amplitude_m * ramp * (std::f64::consts::TAU * c.shake_frequency_hz * t).sin();
            q = self.solve("shake", &self.tcp_target(x + a * co, y + a * s, z, theta), &q)?;
            points.push(q);
        }
        let trajectory = JointTrajectory { dt_s: dt, points_rad: points };
        self.check_path("shake", &trajectory)?;
        let (vu, au) = trajectory::limit_usage(&trajectory, &self.limits.velocity, &self.limits.acceleration);
        if vu > 1.0 || au > 1.0 {
            return Err(PlanError::JointLimit {
                what: "shake".into(),
                detail: format!(
                    "uses {:.0}% of a velocity and {:.0}% of an acceleration limit",
                    vu * 100.0,
                    au * 100.0
                ),
            });
        }
        Ok(PlanStep::Move { label: "shake".into(), trajectory, guarded: false })
    }
}

/// The TCP's position at height `z` on the grasp's descent: above (x, y), or on the line
/// from `ray_from_m` through (x, y, 0) when a guarded descent follows a camera ray.
pub fn along(g: &Grasp, z: f64) -> [f64; 3] {
    match (g.z_m, g.ray_from_m) {
        (None, Some(c)) => {
            let s = z / c[2];
            [g.x_m + s * (c[0] - g.x_m), g.y_m + s * (c[1] - g.y_m), z]
        }
        _ => [g.x_m, g.y_m, z],
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn planner() -> Planner {
        Planner::new(&CellConfig::default()).expect("default cell plans")
    }

    fn grasp(x: f64, y: f64, a: f64, z: Option<f64>) -> Grasp {
        Grasp { x_m: x, y_m: y, angle_rad: a, z_m: z, quality: None, ray_from_m: None }
    }

    #[test]
    fn plans_a_central_grasp_within_limits() {
        let p = planner();
        let plan = p.plan(&grasp(0.0, 0.0, 0.3, Some(0.02)), None).expect("plans");
        assert_eq!(plan.steps.len(), 9);
        let tcp = plan.grasp_pose.position_m;
        assert!((tcp[0]).abs() < 1e-3 && tcp[1].abs() < 1e-3 && (tcp[2] - 0.02).abs() < 1e-3, "{tcp:?}");
        for s in &plan.steps {
            if let PlanStep::Move { label, trajectory, .. } = s {
                let (vu, au) = trajectory::limit_usage(trajectory, &p.limits.velocity, &p.limits.acceleration);
                assert!(vu <= 1.0 + 1e-6, "{label}: velocity at {vu}");
                assert!(au <= 1.1, "{label}: acceleration at {au}");
            }
        }
    }

    #[test]
    fn the_default_home_is_the_ik_of_the_default_home_tcp() {
        let home = planner().home;
        let d = home.iter().zip(&glint_shared::robot::DEFAULT_HOME).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
        assert!(d < 1e-6, "home {home:?} is {d} rad from DEFAULT_HOME");
    }

    #[test]
    fn typed_errors_name_the_cause() {
        let p = planner();
        let e = p.plan(&grasp(0.5, 0.0, 0.0, Some(0.02)), None).unwrap_err();
        assert_eq!(e.kind(), ErrorKind::OutsideWorkspace, "{e}");
        let e = p.plan(&grasp(f64::NAN, 0.0, 0.0, None), None).unwrap_err();
        assert_eq!(e.kind(), ErrorKind::BadInput, "{e}");
        let e = p.plan(&grasp(0.0, 0.0, 0.0, Some(1.0)), None).unwrap_err();
        assert_eq!(e.kind(), ErrorKind::BadInput, "{e}");
        // Close to the +x wall with the fingers opening toward it.
        let e = p.plan(&grasp(0.175, 0.0, 0.0, Some(0.02)), None).unwrap_err();
        assert_eq!(e.kind(), ErrorKind::Collision, "{e}");
        let mut bad = p.home;
        bad[1] = 10.0;
        let e = p.plan(&grasp(0.0, 0.0, 0.0, Some(0.02)), Some(bad)).unwrap_err();
        assert_eq!(e.kind(), ErrorKind::BadInput, "{e}");
    }

    #[test]
    fn guarded_plan_descends_to_the_floor() {
        let p = planner();
        let plan = p.plan(&grasp(0.05, 0.1, 1.0, None), None).expect("plans");
        let guarded = plan.steps.iter().any(|s| matches!(s, PlanStep::Move { guarded: true, .. }));
        assert!(guarded);
        assert!((plan.grasp_pose.position_m[2] - p.cfg.guarded_floor_m).abs() < 1e-3);
    }

    #[test]
    fn a_descent_along_a_camera_ray_stays_on_the_ray() {
        let p = planner();
        // A camera 0.7 m above the table's centre; the ray through table point (0.08, 0.2),
        // the fingers closing along y (clear of the walls).
        let cam = [0.0, 0.0, 0.7];
        let g = Grasp { ray_from_m: Some(cam), ..grasp(0.08, 0.2, 1.5, None) };
        let plan = p.plan(&g, None).expect("plans");
        let tcp = plan.grasp_pose.position_m;
        let z = p.cfg.guarded_floor_m;
        let on_ray = [0.08 * (1.0 - z / 0.7), 0.2 * (1.0 - z / 0.7), z];
        for k in 0..3 {
            assert!((tcp[k] - on_ray[k]).abs() < 1e-3, "{tcp:?} vs {on_ray:?}");
        }
        // At the approach height the TCP is further in, toward the camera's nadir.
        let top = along(&g, p.cfg.approach_height_m);
        assert!(top[0] < 0.08 && top[1] < 0.2 && (top[0] / top[1] - 0.4).abs() < 1e-9, "{top:?}");
        // With a known height the ray is ignored; a camera below the approach is refused.
        assert_eq!(along(&Grasp { z_m: Some(0.02), ..g.clone() }, 0.1), [0.08, 0.2, 0.1]);
        let low = Grasp { ray_from_m: Some([0.0, 0.0, 0.1]), ..g.clone() };
        assert_eq!(p.plan(&low, None).expect_err("refused").kind(), ErrorKind::BadInput);
        let nan = Grasp { ray_from_m: Some([f64::NAN, 0.0, 0.7]), ..g };
        assert_eq!(p.plan(&nan, None).expect_err("refused").kind(), ErrorKind::BadInput);
    }
}
