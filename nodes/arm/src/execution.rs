//! Executing a plan in the physics: validating it, following its trajectories (a guarded
//! descent stops at its first contact), closing the gripper, judging the hold; each
//! physics step's bookkeeping (contacts, ejections, joint states). [`crate::sim::ArmSim`]
//! drives it on its world.

use glint_shared::config::CellConfig;
use glint_shared::msg::{
    ArmPlan, ContactEvent, GripperAction, GuardedStop, Header, JointState, PlanStep, SCHEMA_VERSION,
};
use glint_shared::robot::{ARM_JOINTS, ARM_LINKS, DOF};

use crate::ArmError;
use crate::world::{CellWorld, Part};

/// Stop a guarded descent over this time once contact is made, s.
const GUARD_STOP_S: f64 = 0.04;
/// Joint states are recorded at this rate, Hz.
const JOINT_STATE_HZ: f64 = 30.0;
/// An object moving faster than this before the fingers close was squirted away by the
/// infinite-mass arm: the attempt is invalid, not failed (`docs/sources.md` (Physics (rapier))).
const EJECT_SPEED_MPS: f64 = 1.0;

/// Everything checked before a plan runs: steps present, every trajectory sampled at a
/// sane period, not absurdly long and finite, gripper commands in range.
pub fn validate_plan(plan: &ArmPlan) -> Result<(), ArmError> {
    if plan.steps.is_empty() {
        return Err(ArmError::BadInput("plan has no steps".into()));
    }
    for s in &plan.steps {
        match s {
            PlanStep::Move { label, trajectory, .. } => {
                if trajectory.points_rad.is_empty() {
                    return Err(ArmError::BadInput(format!("move {label:?} has no points")));
                }
                if !(trajectory.dt_s.is_finite() && trajectory.dt_s > 1e-4 && trajectory.dt_s < 1.0) {
                    return Err(ArmError::BadInput(format!("move {label:?} has sample period {} s", trajectory.dt_s)));
                }
                if trajectory.points_rad.len() > 200_000 {
                    return Err(ArmError::BadInput(format!(
                        "move {label:?} has {} points",
                        trajectory.points_rad.len()
                    )));
                }
                if trajectory.points_rad.iter().flatten().any(|v| !v.is_finite()) {
                    return Err(ArmError::BadInput(format!("move {label:?} has a non-finite joint value")));
                }
            }
            PlanStep::Gripper { force_n, speed_mps, duration_s, .. } => {
                for (n, v, hi) in
                    [("force_n", *force_n, 20.0), ("speed_mps", *speed_mps, 3.0), ("duration_s", *duration_s, 10.0)]
                {
                    if !(v.is_finite() && v > 0.0 && v <= hi) {
                        return Err(ArmError::BadInput(format!("gripper {n} = {v} must be in (0, {hi}]")));
                    }
                }
            }
            PlanStep::CheckHold => {}
        }
    }
    Ok(())
}

#[derive(Debug, Default)]
pub(crate) struct Record {
    pub(crate) held: Option<u32>,
    pub(crate) invalid: Option<String>,
    pub(crate) guarded: Option<GuardedStop>,
    pub(crate) contacts: Vec<ContactEvent>,
    seen: Vec<(Part, Part)>,
    pub(crate) joint_states: Vec<JointState>,
    next_state_t: f64,
    pub(crate) gap_at_check: f64,
    pub(crate) sim_time: f64,
    closed: bool,
}

/// One execution in progress.
pub(crate) struct Run<'a> {
    pub(crate) w: &'a mut CellWorld,
    cfg: CellConfig,
    pub(crate) rec: Record,
    t0: f64,
}

fn part_name(w: &CellWorld, p: Part) -> String {
    match p {
        Part::Table => "table".into(),
        Part::Wall => "wall".into(),
        Part::Link(i) => ARM_LINKS[i].into(),
        Part::Palm => "palm".into(),
        Part::LeftFinger => "left_finger".into(),
        Part::RightFinger => "right_finger".into(),
        Part::Object(id) => w
            .objects
            .iter()
            .find(|o| o.object.id == id)
            .map(|o| o.object.spec.name.clone())
            .unwrap_or_else(|| format!("object {id}")),
    }
}

impl<'a> Run<'a> {
    pub(crate) fn new(w: &'a mut CellWorld, cfg: CellConfig) -> Self {
        let t0 = w.time_s;
        Self { w, cfg, rec: Record::default(), t0 }
    }

    /// One physics step with bookkeeping: contacts, ejection check, joint states.
    fn tick(&mut self, label: &str) -> Vec<(Part, Part)> {
        self.w.step();
        let contacts = self.w.robot_contacts();
        for &(a, b) in &contacts {
            if !self.rec.seen.contains(&(a, b)) {
                self.rec.seen.push((a, b));
                self.rec.contacts.push(ContactEvent {
                    sim_time_s: self.w.time_s - self.t0,
                    step: label.into(),
                    part: part_name(self.w, a),
                    other: part_name(self.w, b),
                });
            }
        }
        if !self.rec.closed && self.rec.invalid.is_none() {
            let v = self.w.max_object_speed();
            if v > EJECT_SPEED_MPS {
                self.rec.invalid =
                    Some(format!("an object was knocked away at {v:.2} m/s before the fingers closed ({label})"));
            }
        }
        let t = self.w.time_s - self.t0;
        if t >= self.rec.next_state_t {
            self.rec.next_state_t += 1.0 / JOINT_STATE_HZ;
            self.rec.joint_states.push(JointState {
                schema: SCHEMA_VERSION,
                header: Header { seq: self.rec.joint_states.len() as u64, stamp_ns: 0, frame_id: "world".into() },
                sim_time_s: t,
                names: ARM_JOINTS.iter().map(|s| s.to_string()).collect(),
                positions_rad: self.w.q,
                finger_gap_m: self.w.finger_gap(),
            });
        }
        self.rec.sim_time = t;
        contacts
    }

    pub(crate) fn step(&mut self, step: &PlanStep) {
        match step {
            PlanStep::Gripper { action, force_n, speed_mps, duration_s } => {
                let closing = *action == GripperAction::Close;
                self.rec.closed |= closing;
                let travel = self.w.robot.finger_travel_m;
                let mut target = (self.w.finger_opening(0) + self.w.finger_opening(1)) / 2.0;
                let q = self.w.q;
                let n = (duration_s / self.w.dt).ceil() as usize;
                for _ in 0..n {
                    // The servo target moves at the finger speed, as a real gripper's does.
                    let d = speed_mps * self.w.dt;
                    target = if closing { (target - d).max(0.0) } else { (target + d).min(travel) };
                    self.w.command_fingers(target, *force_n);
                    self.w.command_arm(&q);
                    self.tick(if closing { "close" } else { "open" });
                }
            }
            PlanStep::CheckHold => self.check_hold(),
            PlanStep::Move { label, trajectory, guarded } => self.follow(label, trajectory, *guarded),
        }
    }

    fn follow(&mut self, label: &str, traj: &glint_shared::msg::JointTrajectory, guarded: bool) {
        let pts = &traj.points_rad;
        // Join the trajectory at the sample nearest the arm (after an early guarded stop
        // the lift retraces the descent from where the arm actually is).
        let dist = |p: &[f64; DOF]| p.iter().zip(&self.w.q).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
        let start = (0..pts.len()).min_by(|a, b| dist(&pts[*a]).total_cmp(&dist(&pts[*b]))).unwrap_or(0);
        let start = if dist(&pts[0]) < 1e-6 { 0 } else { start };
        let mut tau = start as f64 * traj.dt_s;
        let end = traj.duration_s();
        let mut rate = 1.0;
        let mut stopping = false;
        let dt = self.w.dt;
        while tau < end - 1e-12 && rate > 0.0 {
            tau = (tau + rate * dt).min(end);
            let q = sample(traj, tau);
            self.w.command_arm(&q);
            let contacts = self.tick(label);
            // A finger or the palm landing on an object before the grasp closes would be a
            // collision on a real arm; this kinematic arm would shove the object instead, so
            // the attempt is invalid (`docs/sources.md` (Physics (rapier))). A guarded descent stops there.
            if !guarded
                && !self.rec.closed
                && self.rec.invalid.is_none()
                && let Some(&(part, other)) = contacts.iter().find(|(_, o)| matches!(o, Part::Object(_)))
            {
                self.rec.invalid = Some(format!(
                    "{} hit {} during {label} before closing",
                    part_name(self.w, part),
                    part_name(self.w, other)
                ));
            }
            if guarded
                && !stopping
                && let Some(&(_, other)) = contacts.first()
            {
                stopping = true;
                let z = self.w.tcp().translation.vector.z;
                self.rec.guarded = Some(GuardedStop { contact_z_m: z, stop_z_m: z, touched: part_name(self.w, other) });
            }
            if stopping {
                rate -= dt / GUARD_STOP_S;
            }
        }
        if guarded && let Some(g) = &mut self.rec.guarded {
            g.stop_z_m = self.w.tcp().translation.vector.z;
        }
    }

    fn check_hold(&mut self) {
        self.w.sync_poses();
        let contacts = self.w.robot_contacts();
        let min_h = self.cfg.sim.hold_min_height_m;
        let touching = |id: u32, f: Part| contacts.iter().any(|&(a, b)| a == f && b == Part::Object(id));
        self.rec.gap_at_check = self.w.finger_gap();
        self.rec.held = self.w.objects.iter().filter(|o| o.handle.is_some()).find_map(|o| {
            let id = o.object.id;
            let high = o.object.pose.position_m[2] >= min_h;
            (high && touching(id, Part::LeftFinger) && touching(id, Part::RightFinger)).then_some(id)
        });
    }
}

/// Linear interpolation of a uniformly sampled trajectory at time `t`.
fn sample(traj: &glint_shared::msg::JointTrajectory, t: f64) -> [f64; DOF] {
    let p = &traj.points_rad;
    let x = (t / traj.dt_s).max(0.0);
    let k = (x.floor() as usize).min(p.len() - 1);
    if k + 1 >= p.len() {
        return p[p.len() - 1];
    }
    let f = x - k as f64;
    let mut q = [0.0; DOF];
    for j in 0..DOF {
        q[j] = p[k][j] + f * (p[k + 1][j] - p[k][j]);
    }
    q
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::sim::ArmSim;
    use glint_shared::geometry::Pose;
    use glint_shared::msg::{ErrorKind, Grasp, JointTrajectory, ObjectSelection};

    pub(crate) fn hold() -> PlanStep {
        PlanStep::CheckHold
    }

    fn moving(dt_s: f64, points_rad: Vec<[f64; DOF]>) -> PlanStep {
        PlanStep::Move { label: "approach".into(), trajectory: JointTrajectory { dt_s, points_rad }, guarded: false }
    }

    fn gripper(force_n: f64, speed_mps: f64, duration_s: f64) -> PlanStep {
        PlanStep::Gripper { action: GripperAction::Close, force_n, speed_mps, duration_s }
    }

    pub(crate) fn plan(steps: Vec<PlanStep>) -> ArmPlan {
        let grasp = Grasp { x_m: 0.0, y_m: 0.0, angle_rad: 0.0, z_m: None, quality: None, ray_from_m: None };
        ArmPlan {
            schema: SCHEMA_VERSION,
            header: Header::new(0, "world"),
            grasp,
            grasp_pose: Pose::IDENTITY,
            joint_names: ARM_JOINTS.iter().map(|s| s.to_string()).collect(),
            steps,
            planning_ms: 0.0,
        }
    }

    /// Every rule of a plan's validation, each with the value that breaks it, named in the
    /// error; a sound plan passes.
    #[test]
    fn plan_validation_names_what_is_wrong() {
        let ok = [0.1; DOF];
        assert!(validate_plan(&plan(vec![moving(0.01, vec![ok, ok]), gripper(10.0, 0.1, 1.0), hold()])).is_ok());
        let mut nan = ok;
        nan[3] = f64::NAN;
        let cases: Vec<(PlanStep, &str)> = vec![
            (moving(0.01, vec![]), "has no points"),
            (moving(0.0, vec![ok]), "sample period 0"),
            (moving(1.5, vec![ok]), "sample period 1.5"),
            (moving(f64::NAN, vec![ok]), "sample period NaN"),
            (moving(0.01, vec![ok; 200_001]), "200001 points"),
            (moving(0.01, vec![ok, nan]), "non-finite joint"),
            (gripper(0.0, 0.1, 1.0), "force_n = 0"),
            (gripper(20.5, 0.1, 1.0), "force_n = 20.5"),
            (gripper(10.0, 3.5, 1.0), "speed_mps = 3.5"),
            (gripper(10.0, 0.1, f64::INFINITY), "duration_s = inf"),
        ];
        for (step, says) in cases {
            let e = validate_plan(&plan(vec![step])).expect_err(says);
            assert!(e.to_string().contains(says), "{e} should say {says:?}");
            assert_eq!(e.kind(), ErrorKind::BadInput);
        }
        let e = validate_plan(&plan(vec![])).expect_err("empty");
        assert!(e.to_string().contains("no steps"), "{e}");
    }

    /// A guarded descent stops at its first contact, decelerating over GUARD_STOP_S, and
    /// reports where; the same trajectory unguarded goes on to its end. The descent is a
    /// straight line in joint space from the default home down through the table (found by
    /// forward kinematics: the arm crate may not use the planner's IK).
    #[test]
    fn a_guarded_descent_stops_at_its_first_contact_and_says_where() {
        let cfg = CellConfig::default();
        let robot = glint_shared::robot::Sawyer::load().expect("URDF");
        let base = glint_shared::cell::CellGeometry::new(&cfg).base;
        let home = glint_shared::robot::DEFAULT_HOME;
        let tcp_z = |q: &[f64; DOF]| (base * robot.fk(q).tcp).translation.vector.z;
        let at = |s: f64| {
            let mut q = home;
            q[1] += s;
            q
        };
        // The shoulder pitched forward lowers the hand; go on to 3 cm under the table top.
        let down = if tcp_z(&at(0.01)) < tcp_z(&home) { 1.0 } else { -1.0 };
        let mut end = 0.0;
        while tcp_z(&at(down * end)) > -0.03 {
            end += 0.001;
            assert!(end < 1.5, "no joint-1 line from home reaches the table");
        }
        let n = 400;
        let points: Vec<[f64; DOF]> = (0..=n).map(|i| at(down * end * i as f64 / n as f64)).collect();
        let dt_s = 0.01;
        // The TCP's fastest descent along the line, m/s (bounds the stopping distance).
        let speed = points.windows(2).map(|w| (tcp_z(&w[0]) - tcp_z(&w[1])) / dt_s).fold(0.0, f64::max);
        let run = |guarded: bool| {
            let mut arm = ArmSim::new(&cfg, home);
            arm.reset(5, &ObjectSelection::Named { names: vec!["opaque-004-can".into()] }).expect("reset");
            let step = PlanStep::Move {
                label: "descend".into(),
                trajectory: JointTrajectory { dt_s, points_rad: points.clone() },
                guarded,
            };
            let out = arm.execute(&plan(vec![step])).expect("executes").outcome;
            let z = arm.world().expect("world").tcp().translation.vector.z;
            (out, z)
        };
        let (out, z_stop) = run(true);
        let g = out.guarded.clone().expect("a guarded descent reports its stop");
        assert!(!g.touched.is_empty(), "it names what it touched: {g:?}");
        assert!(g.contact_z_m > 0.0 && g.contact_z_m < tcp_z(&home), "contact above the table top: {g:?}");
        assert!(g.stop_z_m <= g.contact_z_m + 1e-9, "{g:?}");
        let braking = g.contact_z_m - g.stop_z_m;
        assert!(braking <= speed * GUARD_STOP_S + 1e-3, "stopped {braking} m past contact at {speed} m/s");
        assert!((z_stop - g.stop_z_m).abs() < 1e-6, "the arm rests where it says it stopped");
        let (free, z_end) = run(false);
        assert!(free.guarded.is_none(), "an unguarded move reports no stop");
        assert!((z_end - tcp_z(&points[n])).abs() < 2e-3, "unguarded, the arm follows to the end: {z_end}");
        assert!(z_end < g.stop_z_m - 0.02, "the guarded stop is above where the line ends");
        assert_eq!(GUARD_STOP_S, 0.04);
    }
}
