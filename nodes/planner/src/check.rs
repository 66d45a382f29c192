//! IK coverage of the workspace: the figures `glint check kinematics` prints.

use std::time::Instant;

use glint_shared::robot::DOF;

use crate::ik::{self, IkOptions};
use crate::plan::Planner;

/// Result of one IK grid sweep.
#[derive(Debug, Clone)]
pub struct IkCoverage {
    pub positions: usize,
    pub angles: usize,
    pub heights: Vec<f64>,
    pub attempts: usize,
    pub solved: usize,
    pub worst_position_err_m: f64,
    pub worst_angle_err_rad: f64,
    pub median_us: f64,
    /// First few failures: (x, y, z, angle).
    pub failures: Vec<[f64; 4]>,
}

impl IkCoverage {
    pub fn rate(&self) -> f64 {
        self.solved as f64 / self.attempts.max(1) as f64
    }
}

/// Solves IK over an `nx` x `ny` grid covering the workspace (1 cm inside the walls),
/// `angles` closing-axis angles over a full turn, at each of `heights` (TCP above the
/// table). Every solve starts from the home configuration, as a first plan would.
pub fn ik_coverage(p: &Planner, nx: usize, ny: usize, angles: usize, heights: &[f64]) -> IkCoverage {
    let [hx, hy] = p.cell.half_size;
    let inset = 0.01;
    let opts = IkOptions {
        position_tol_m: p.cfg.ik_position_tol_m,
        angle_tol_rad: p.cfg.ik_angle_tol_rad,
        ..Default::default()
    };
    let mut times = Vec::new();
    let mut out = IkCoverage {
        positions: nx * ny,
        angles,
        heights: heights.to_vec(),
        attempts: 0,
        solved: 0,
        worst_position_err_m: 0.0,
        worst_angle_err_rad: 0.0,
        median_us: 0.0,
        failures: Vec::new(),
    };
    let lerp = |lo: f64, hi: f64, i: usize, n: usize| {
        if n == 1 { 0.0 } else { lo + (hi - lo) * i as f64 / (n - 1) as f64 }
    };
    for &z in heights {
        for i in 0..nx {
            for j in 0..ny {
                let x = lerp(-hx + inset, hx - inset, i, nx);
                let y = lerp(-hy + inset, hy - inset, j, ny);
                for a in 0..angles {
                    let theta = std::f64::consts::TAU * a as f64 / angles as f64;
                    let target = p.cell.base.inverse()
                        * nalgebra::Isometry3::from_parts(
                            nalgebra::Translation3::new(x, y, z),
                            glint_shared::geometry::top_down_rotation(theta),
                        );
                    out.attempts += 1;
                    let t0 = Instant::now();
                    let r = ik::solve(&p.robot, &target, &p.home, &opts);
                    times.push(t0.elapsed().as_secs_f64() * 1e6);
                    match r {
                        Ok(sol) if within(p, &sol.q) => {
                            let (pe, ae) = ik::pose_error(&p.robot, &sol.q, &target);
                            if pe <= opts.position_tol_m && ae <= opts.angle_tol_rad {
                                out.solved += 1;
                                out.worst_position_err_m = out.worst_position_err_m.max(pe);
                                out.worst_angle_err_rad = out.worst_angle_err_rad.max(ae);
                            } else if out.failures.len() < 10 {
                                out.failures.push([x, y, z, theta]);
                            }
                        }
                        _ => {
                            if out.failures.len() < 10 {
                                out.failures.push([x, y, z, theta]);
                            }
                        }
                    }
                }
            }
        }
    }
    times.sort_by(f64::total_cmp);
    out.median_us = times.get(times.len() / 2).copied().unwrap_or(0.0);
    out
}

fn within(p: &Planner, q: &[f64; DOF]) -> bool {
    p.robot.check_limits(q, 0.0).is_ok()
}
