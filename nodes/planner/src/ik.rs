//! Inverse kinematics for the Sawyer TCP: damped least squares on the geometric
//! Jacobian, joint limits by clamping, a null-space pull toward the seed so that the
//! solution stays close to the current configuration, and deterministic restarts.

use nalgebra::{Isometry3, Matrix6, SMatrix, Vector6};

use glint_shared::rng::Rng;
use glint_shared::robot::{DOF, Sawyer};

/// IK settings.
#[derive(Debug, Clone, Copy)]
pub struct IkOptions {
    /// Accept when the position error is below this, m.
    pub position_tol_m: f64,
    /// Accept when the orientation error is below this, rad.
    pub angle_tol_rad: f64,
    pub max_iterations: usize,
    /// Extra starts (perturbed seeds) tried when the seed itself fails.
    pub restarts: usize,
}

impl Default for IkOptions {
    fn default() -> Self {
        Self { position_tol_m: 1e-3, angle_tol_rad: 1e-2, max_iterations: 150, restarts: 12 }
    }
}

/// A converged solution.
#[derive(Debug, Clone, Copy)]
pub struct IkSolution {
    pub q: [f64; DOF],
    pub position_err_m: f64,
    pub angle_err_rad: f64,
    pub iterations: usize,
}

/// IK could not reach the target within tolerance and limits.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IkFailure {
    /// Smallest errors seen over all starts.
    pub position_err_m: f64,
    pub angle_err_rad: f64,
}

/// Pose error (position, orientation) of `q` against `target`, both in the base frame.
pub fn pose_error(robot: &Sawyer, q: &[f64; DOF], target: &Isometry3<f64>) -> (f64, f64) {
    let tcp = robot.fk(q).tcp;
    let dp = (target.translation.vector - tcp.translation.vector).norm();
    let da = target.rotation.angle_to(&tcp.rotation);
    (dp, da)
}

/// Solves IK for the TCP pose `target` (robot base frame), starting at `seed`.
pub fn solve(
    robot: &Sawyer,
    target: &Isometry3<f64>,
    seed: &[f64; DOF],
    opts: &IkOptions,
) -> Result<IkSolution, IkFailure> {
    let mut best = IkFailure { position_err_m: f64::INFINITY, angle_err_rad: f64::INFINITY };
    let mut rng = Rng::new(0x1C0FFEE);
    for attempt in 0..=opts.restarts {
        let mut start = *seed;
        if attempt > 0 {
            // Perturb the seed more with each restart, inside the limits.
            let spread = 0.3 * attempt as f64;
            for (i, v) in start.iter_mut().enumerate() {
                let l = robot.limits[i];
                *v = (*v + rng.uniform(-spread, spread)).clamp(l.lower, l.upper);
            }
        }
        match descend(robot, target, &start, seed, opts) {
            Ok(sol) => return Ok(sol),
            Err(f) => {
                if f.position_err_m + 0.1 * f.angle_err_rad < best.position_err_m + 0.1 * best.angle_err_rad {
                    best = f;
                }
            }
        }
    }
    Err(best)
}

fn descend(
    robot: &Sawyer,
    target: &Isometry3<f64>,
    start: &[f64; DOF],
    rest: &[f64; DOF],
    opts: &IkOptions,
) -> Result<IkSolution, IkFailure> {
    let mut q = *start;
    let (mut pe, mut ae) = (f64::INFINITY, f64::INFINITY);
    // Converge well inside the tolerance so that the accepted error has margin.
    let (pt, at) = (opts.position_tol_m * 0.05, opts.angle_tol_rad * 0.05);
    for it in 0..opts.max_iterations {
        let (tcp, axes) = robot.fk_with_axes(&q);
        let ep = target.translation.vector - tcp.translation.vector;
        let er = (target.rotation * tcp.rotation.inverse()).scaled_axis();
        pe = ep.norm();
        ae = er.norm();
        if pe < pt && ae < at {
            return Ok(IkSolution { q, position_err_m: pe, angle_err_rad: ae, iterations: it });
        }
        let mut j = SMatrix::<f64, 6, DOF>::zeros();
        for (i, (axis, origin)) in axes.iter().enumerate() {
            let lin = axis.cross(&(tcp.translation.vector - origin));
            j.fixed_view_mut::<3, 1>(0, i).copy_from(&lin);
            j.fixed_view_mut::<3, 1>(3, i).copy_from(axis);
        }
        let e = Vector6::new(ep.x, ep.y, ep.z, er.x, er.y, er.z);
        // Damping grows with the error, so that far from the goal steps stay safe and
        // near it convergence is quadratic (Levenberg-Marquardt style).
        let lambda2 = 1e-6 + 0.01 * e.norm_squared();
        let jjt: Matrix6<f64> = j * j.transpose() + Matrix6::identity() * lambda2;
        let Some(chol) = jjt.cholesky() else { break };
        let y = chol.solve(&e);
        let mut dq = j.transpose() * y;
        // Null-space pull toward the rest configuration keeps the elbow where it was.
        let pinv_j = j.transpose() * chol.solve(&j);
        let null = SMatrix::<f64, DOF, DOF>::identity() - pinv_j;
        let pull = SMatrix::<f64, DOF, 1>::from_iterator((0..DOF).map(|i| 0.1 * (rest[i] - q[i])));
        dq += null * pull;
        let n = dq.norm();
        if n > 0.4 {
            dq *= 0.4 / n;
        }
        for i in 0..DOF {
            let l = robot.limits[i];
            q[i] = (q[i] + dq[i]).clamp(l.lower, l.upper);
        }
    }
    let (pe2, ae2) = pose_error(robot, &q, target);
    if pe2 <= opts.position_tol_m && ae2 <= opts.angle_tol_rad {
        return Ok(IkSolution { q, position_err_m: pe2, angle_err_rad: ae2, iterations: opts.max_iterations });
    }
    Err(IkFailure { position_err_m: pe.min(pe2), angle_err_rad: ae.min(ae2) })
}

#[cfg(test)]
mod tests {
    use super::*;
    use glint_shared::robot::NEUTRAL;

    #[test]
    fn recovers_the_pose_of_a_known_configuration() {
        let s = Sawyer::load().expect("URDF");
        let q0 = [0.3, -0.8, 0.1, 1.6, -0.2, 0.9, 2.0];
        let target = s.fk(&q0).tcp;
        let sol = solve(&s, &target, &NEUTRAL, &IkOptions::default()).expect("reachable");
        let (pe, ae) = pose_error(&s, &sol.q, &target);
        assert!(pe < 1e-3 && ae < 1e-2, "{pe} {ae}");
        s.check_limits(&sol.q, 0.0).expect("within limits");
    }

    #[test]
    fn unreachable_target_fails_with_its_error() {
        let s = Sawyer::load().expect("URDF");
        let far = Isometry3::translation(2.5, 0.0, 0.3);
        let opts = IkOptions { restarts: 2, ..Default::default() };
        let f = solve(&s, &far, &NEUTRAL, &opts).unwrap_err();
        assert!(f.position_err_m > 1.0, "{f:?}");
    }
}
