//! Time parameterisation: a piecewise-linear joint path becomes a trajectory sampled
//! at a fixed period, following a trapezoidal (or triangular) speed profile along the
//! path that respects every joint's velocity and acceleration limit.

use glint_shared::msg::JointTrajectory;
use glint_shared::robot::DOF;

/// Limits for one parameterisation.
#[derive(Debug, Clone, Copy)]
pub struct Limits {
    pub velocity: [f64; DOF],
    pub acceleration: [f64; DOF],
    /// Optional cap on path speed in waypoint segments per second (Cartesian speed).
    pub max_segments_per_s: Option<f64>,
}

/// Parameterises the path through `waypoints` (at least one) and samples it every `dt`.
pub fn parameterise(waypoints: &[[f64; DOF]], limits: &Limits, dt: f64) -> JointTrajectory {
    let segs = waypoints.len().saturating_sub(1);
    if segs == 0 {
        return JointTrajectory { dt_s: dt, points_rad: waypoints.to_vec() };
    }
    // Path parameter s in [0, segs]; dq/ds on segment k is w[k+1] - w[k].
    let mut sdot_max = f64::INFINITY;
    let mut sddot_max = f64::INFINITY;
    for w in waypoints.windows(2) {
        for (j, (a, b)) in w[0].iter().zip(&w[1]).enumerate() {
            let d = (b - a).abs();
            if d > 1e-12 {
                sdot_max = sdot_max.min(limits.velocity[j] / d);
                sddot_max = sddot_max.min(limits.acceleration[j] / d);
            }
        }
    }
    if let Some(v) = limits.max_segments_per_s {
        sdot_max = sdot_max.min(v);
    }
    if !sdot_max.is_finite() {
        // Every waypoint is the same configuration.
        return JointTrajectory { dt_s: dt, points_rad: vec![waypoints[0]] };
    }
    let total = segs as f64;
    // Trapezoid, or triangle when the path is too short to reach full speed.
    let t_acc_full = sdot_max / sddot_max;
    let (t_acc, v_peak) = if sddot_max * t_acc_full * t_acc_full > total {
        let t = (total / sddot_max).sqrt();
        (t, sddot_max * t)
    } else {
        (t_acc_full, sdot_max)
    };
    let s_acc = 0.5 * sddot_max * t_acc * t_acc;
    let t_cruise = (total - 2.0 * s_acc).max(0.0) / v_peak;
    let t_total = 2.0 * t_acc + t_cruise;
    let n = (t_total / dt).ceil().max(1.0) as usize;
    let s_at = |t: f64| -> f64 {
        if t <= t_acc {
            0.5 * sddot_max * t * t
        } else if t <= t_acc + t_cruise {
            s_acc + v_peak * (t - t_acc)
        } else {
            let td = (t_total - t).max(0.0);
            total - 0.5 * sddot_max * td * td
        }
    };
    let mut points = Vec::with_capacity(n + 1);
    for k in 0..=n {
        let t = (k as f64 * dt).min(t_total);
        points.push(interpolate(waypoints, s_at(t).clamp(0.0, total)));
    }
    JointTrajectory { dt_s: dt, points_rad: points }
}

/// Joint configuration at path parameter `s` (segment index + fraction).
pub fn interpolate(waypoints: &[[f64; DOF]], s: f64) -> [f64; DOF] {
    let last = waypoints.len() - 1;
    let k = (s.floor() as usize).min(last.saturating_sub(1));
    let f = (s - k as f64).clamp(0.0, 1.0);
    if last == 0 {
        return waypoints[0];
    }
    let mut q = [0.0; DOF];
    for j in 0..DOF {
        q[j] = waypoints[k][j] + f * (waypoints[k + 1][j] - waypoints[k][j]);
    }
    q
}

/// Largest finite-difference joint velocity and acceleration of a sampled trajectory,
/// each as a fraction of its limit (so 1.0 = at the limit).
pub fn limit_usage(traj: &JointTrajectory, velocity: &[f64; DOF], acceleration: &[f64; DOF]) -> (f64, f64) {
    let p = &traj.points_rad;
    let dt = traj.dt_s;
    let (mut vu, mut au) = (0.0f64, 0.0f64);
    for k in 1..p.len() {
        for j in 0..DOF {
            vu = vu.max(((p[k][j] - p[k - 1][j]) / dt).abs() / velocity[j]);
            if k + 1 < p.len() {
                let a = (p[k + 1][j] - 2.0 * p[k][j] + p[k - 1][j]) / (dt * dt);
                au = au.max(a.abs() / acceleration[j]);
            }
        }
    }
    (vu, au)
}

#[cfg(test)]
mod tests {
    use super::*;

    const LIM: Limits = Limits { velocity: [1.0; DOF], acceleration: [2.0; DOF], max_segments_per_s: None };

    #[test]
    fn long_move_reaches_the_limits_but_not_beyond() {
        let a = [0.0; DOF];
        let mut b = [0.0; DOF];
        b[0] = 2.0;
        b[3] = -1.0;
        let t = parameterise(&[a, b], &LIM, 1.0 / 240.0);
        assert_eq!(t.points_rad[0], a);
        assert_eq!(*t.points_rad.last().expect("points"), b);
        let (vu, au) = limit_usage(&t, &LIM.velocity, &LIM.acceleration);
        assert!(vu <= 1.0 + 1e-9 && vu > 0.95, "velocity usage {vu}");
        assert!(au <= 1.05, "acceleration usage {au}");
        // Trapezoid: 2/1 + 1/2 = 2.5 s.
        assert!((t.duration_s() - 2.5).abs() < 0.01, "{}", t.duration_s());
    }

    #[test]
    fn short_move_is_a_triangle() {
        let a = [0.0; DOF];
        let mut b = [0.0; DOF];
        b[2] = 0.1;
        let t = parameterise(&[a, b], &LIM, 1.0 / 240.0);
        // Triangle: t = 2 sqrt(0.1/2).
        assert!((t.duration_s() - 2.0 * 0.05f64.sqrt()).abs() < 0.01, "{}", t.duration_s());
        let (vu, au) = limit_usage(&t, &LIM.velocity, &LIM.acceleration);
        assert!(vu < 1.0 && au <= 1.05, "{vu} {au}");
    }

    #[test]
    fn single_point_is_kept() {
        let t = parameterise(&[[0.5; DOF]], &LIM, 0.01);
        assert_eq!(t.points_rad.len(), 1);
        let t = parameterise(&[[0.5; DOF], [0.5; DOF]], &LIM, 0.01);
        assert_eq!(t.points_rad, vec![[0.5; DOF]]);
    }
}
