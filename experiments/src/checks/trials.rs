//! In-process attempts: the planner and arm cores driven directly (no Zenoh), for the
//! `glint check` figures and for benchmarks. The whole-cell path over Zenoh is in
//! [`crate::cell`].

use glint_arm::ArmSim;
use glint_planner::Planner;
use glint_shared::config::CellConfig;
use glint_shared::grasp_truth::truth_grasps;
use glint_shared::msg::{Grasp, GraspOutcome, ObjectSelection};
use glint_shared::rng::Rng;

/// How a scripted grasp is chosen from the true scene.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum GraspKind {
    /// Across the object's narrowest width, at a height that fits the pads.
    Truth,
    /// The truth grasp shifted along the finger-pad axis (across the closing direction)
    /// by half the object's extent along that axis plus 1 cm, so both pads miss it.
    OffsetAlongPad,
    /// A point of the empty table at least 8 cm from every object.
    EmptyTable,
    /// The truth grasp without a depth: a guarded descent.
    TruthGuarded,
}

/// Result of one scripted attempt.
#[derive(Debug, Clone)]
pub struct Trial {
    pub seed: u64,
    pub object: String,
    pub grasp: Option<Grasp>,
    /// `Err` holds the planner's refusal.
    pub outcome: Result<GraspOutcome, String>,
}

impl Trial {
    pub fn success(&self) -> bool {
        matches!(&self.outcome, Ok(o) if o.succeeded())
    }
}

/// One isolated-object attempt: reset with `object` dropped at random (seeded), pick a
/// grasp of `kind` from the true scene, plan it and execute it.
pub fn scripted_attempt(cfg: &CellConfig, planner: &Planner, object: &str, seed: u64, kind: GraspKind) -> Trial {
    let mut arm = ArmSim::new(cfg, planner.home);
    let sel = ObjectSelection::Named { names: vec![object.to_string()] };
    let fail = |grasp, e: String| Trial { seed, object: object.to_string(), grasp, outcome: Err(e) };
    let scene = match arm.reset(seed, &sel) {
        Ok(s) => s,
        Err(e) => return fail(None, format!("reset: {e}")),
    };
    let Some(obj) = scene.objects.iter().find(|o| o.in_workspace) else {
        return fail(None, "the object fell out of the workspace".into());
    };
    let max_w = planner.robot.max_grasp_width_m();
    let candidates = truth_grasps(obj, max_w, cfg.planner.min_tcp_height_m);
    if candidates.is_empty() {
        return fail(None, "no width of the object fits the gripper".into());
    }
    let start = arm.world().map(|w| w.q).unwrap_or(planner.home);
    // The first candidate the planner accepts (a wall may block the narrowest).
    let mut chosen = None;
    let mut refusal = String::new();
    for c in candidates.iter().take(crate::runner::attempt::TRUTH_CANDIDATES) {
        let mut g = c.grasp.clone();
        shape_grasp(&mut g, kind, seed, planner, &scene, cfg);
        match planner.plan(&g, Some(start)) {
            Ok(p) => {
                chosen = Some((g, p));
                break;
            }
            Err(e) => refusal = format!("plan: {e}"),
        }
        if kind == GraspKind::EmptyTable {
            break;
        }
    }
    let Some((g, plan)) = chosen else {
        return fail(None, refusal);
    };
    match arm.execute(&plan) {
        Ok(ex) => Trial { seed, object: object.to_string(), grasp: Some(g), outcome: Ok(ex.outcome) },
        Err(e) => fail(Some(g), format!("execute: {e}")),
    }
}

fn shape_grasp(
    g: &mut Grasp,
    kind: GraspKind,
    seed: u64,
    planner: &Planner,
    scene: &glint_shared::msg::SceneState,
    cfg: &CellConfig,
) {
    match kind {
        GraspKind::Truth => {}
        GraspKind::TruthGuarded => g.z_m = None,
        GraspKind::OffsetAlongPad => {
            let (s, c) = g.angle_rad.sin_cos();
            let u = [-s, c];
            let side = if seed.is_multiple_of(2) { 1.0 } else { -1.0 };
            if let Some(obj) = scene.objects.iter().find(|o| o.in_workspace)
                && let Some((lo, hi)) = extent_along(obj, u)
            {
                // From the object's middle along u, half its extent plus 1 cm.
                let here = g.x_m * u[0] + g.y_m * u[1];
                let shift = (lo + hi) / 2.0 - here + side * ((hi - lo) / 2.0 + PAD_MISS_M);
                g.x_m += u[0] * shift;
                g.y_m += u[1] * shift;
            }
        }
        GraspKind::EmptyTable => {
            let mut r = Rng::fork(seed, 99);
            let [hx, hy] = planner.cell.half_size;
            let mut found = None;
            for _ in 0..200 {
                let (x, y) = (r.uniform(-hx + 0.06, hx - 0.06), r.uniform(-hy + 0.06, hy - 0.06));
                let clear = scene.objects.iter().all(|o| {
                    let p = o.pose.position_m;
                    ((p[0] - x).powi(2) + (p[1] - y).powi(2)).sqrt() > 0.08
                });
                if clear {
                    found = Some((x, y));
                    break;
                }
            }
            let (x, y) = found.unwrap_or((0.0, hy - 0.06));
            *g = Grasp {
                x_m: x,
                y_m: y,
                angle_rad: r.uniform(0.0, std::f64::consts::PI),
                z_m: Some(cfg.planner.min_tcp_height_m),
                quality: None,
                ray_from_m: None,
            };
        }
    }
}

/// How far past the object's end (along the pad axis) a missing grasp puts its centre
/// (issue 9: half the object's extent plus 1 cm).
pub const PAD_MISS_M: f64 = 0.01;

/// The range of world-frame projections of an object onto horizontal unit direction u.
pub fn extent_along(obj: &glint_shared::scene::SceneObject, u: [f64; 2]) -> Option<(f64, f64)> {
    use glint_shared::shapes::{object_shape, to_parry};
    let (shape, local) = object_shape(&obj.spec.shape).ok()?;
    // Turn the world about z so that u becomes +x; the AABB's x range is the extent.
    let turn = nalgebra::Isometry3::rotation(nalgebra::Vector3::z() * -u[1].atan2(u[0]));
    let pose = to_parry(&(turn * obj.pose.to_isometry())) * local;
    let aabb = shape.compute_aabb(&pose);
    Some((aabb.mins.x as f64, aabb.maxs.x as f64))
}

#[cfg(test)]
mod tests {
    use super::*;
    use glint_shared::geometry::Pose;
    use glint_shared::msg::SceneState;
    use glint_shared::scene::{Category, SceneObject, Shape};

    #[test]
    fn the_bad_grasp_puts_its_centre_half_the_extent_plus_1_cm_past_the_middle() {
        let cfg = CellConfig::default();
        let planner = Planner::new(&cfg).expect("planner");
        // A 6 x 2 cm box, long along world y, at (0.02, -0.05).
        let pose = Pose { position_m: [0.02, -0.05, 0.02], orientation_xyzw: [0.0, 0.0, 0.0, 1.0] };
        let obj =
            SceneObject::plain(0, "box", Shape::Box { half_extents_m: [0.01, 0.03, 0.02] }, Category::Opaque, pose);
        let scene = SceneState::objects_only(0, vec![obj]);
        // Closing along x: the pads run along y, the object's long axis.
        for (seed, sign) in [(2u64, 1.0), (3, -1.0)] {
            let mut g =
                Grasp { x_m: 0.02, y_m: -0.05, angle_rad: 0.0, z_m: Some(0.02), quality: None, ray_from_m: None };
            shape_grasp(&mut g, GraspKind::OffsetAlongPad, seed, &planner, &scene, &cfg);
            assert!((g.x_m - 0.02).abs() < 1e-9, "no shift across the pads");
            let want = -0.05 + sign * (0.03 + 0.01);
            assert!((g.y_m - want).abs() < 1e-6, "seed {seed}: y {} want {want}", g.y_m);
        }
    }
}
