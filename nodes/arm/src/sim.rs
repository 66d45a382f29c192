//! The arm core: reset a scene (drop objects, let them settle) and execute a plan,
//! judging the outcome from the physics. No Zenoh, no wall clock in the results that
//! matter: the same seed gives bit-identical outcomes.

use nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion};

use glint_shared::catalogue::Catalogue;
use glint_shared::config::CellConfig;
use glint_shared::geometry::Pose;
use glint_shared::msg::{
    ArmPlan, GraspOutcome, Header, JointState, LinkPose, ObjectSelection, PlanStep, SCHEMA_VERSION, SceneState,
};
use glint_shared::rng::Rng;
use glint_shared::robot::{ARM_LINKS, DOF, Sawyer};
use glint_shared::scene::ObjectSpec;

use crate::ArmError;
use crate::execution::{Run, validate_plan};
use crate::world::CellWorld;

/// Everything one execution produced.
#[derive(Debug, Clone)]
pub struct Execution {
    pub outcome: GraspOutcome,
    pub joint_states: Vec<JointState>,
}

/// The simulated arm and its scene.
#[derive(Debug)]
pub struct ArmSim {
    cfg: CellConfig,
    catalogue: Catalogue,
    home: [f64; DOF],
    world: Option<CellWorld>,
    seed: u64,
    seq: u64,
}

fn quat(q: [f64; 4]) -> UnitQuaternion<f64> {
    UnitQuaternion::from_quaternion(Quaternion::new(q[3], q[0], q[1], q[2]))
}

impl ArmSim {
    /// `home` is the configuration the arm rests in between attempts.
    pub fn new(cfg: &CellConfig, home: [f64; DOF]) -> Self {
        Self { cfg: cfg.clone(), catalogue: Catalogue::standard(), home, world: None, seed: 0, seq: 0 }
    }

    pub fn world(&self) -> Option<&CellWorld> {
        self.world.as_ref()
    }

    fn fresh_world(&self) -> Result<CellWorld, ArmError> {
        let robot = Sawyer::load().map_err(|e| ArmError::BadInput(e.to_string()))?;
        let mut w = CellWorld::new(&self.cfg, robot, self.home);
        w.command_fingers(w.robot.finger_travel_m, self.cfg.gripper.force_n);
        Ok(w)
    }

    /// Empties the workspace and drops the selected objects into it from a box above,
    /// with random orientations, then lets them settle ("shaken and emptied").
    pub fn reset(&mut self, seed: u64, selection: &ObjectSelection) -> Result<SceneState, ArmError> {
        let specs = self.select(seed, selection)?;
        self.build(seed, &specs)
    }

    /// The objects a reset's selection names (the set and count, or the names), checked:
    /// what a reset validates before it builds anything.
    pub fn select(&self, seed: u64, selection: &ObjectSelection) -> Result<Vec<ObjectSpec>, ArmError> {
        Ok(match selection {
            ObjectSelection::FromSet { set, count } => {
                let all =
                    self.catalogue.set(set).ok_or_else(|| ArmError::Unknown { what: "set", name: set.clone() })?;
                if *count == 0 || *count as usize > all.len() {
                    return Err(ArmError::BadInput(format!(
                        "count {count} must be in 1..={} for set {set}",
                        all.len()
                    )));
                }
                let mut idx: Vec<usize> = (0..all.len()).collect();
                let mut r = Rng::fork(seed, 1);
                for i in 0..*count as usize {
                    let j = i + r.below((idx.len() - i) as u64) as usize;
                    idx.swap(i, j);
                }
                idx[..*count as usize].iter().map(|i| all[*i].clone()).collect::<Vec<_>>()
            }
            ObjectSelection::Named { names } => {
                if names.is_empty() || names.len() > 20 {
                    return Err(ArmError::BadInput(format!(
                        "{} names: between 1 and 20 objects per scene",
                        names.len()
                    )));
                }
                names
                    .iter()
                    .map(|n| {
                        self.catalogue
                            .get(n)
                            .cloned()
                            .ok_or_else(|| ArmError::Unknown { what: "object", name: n.clone() })
                    })
                    .collect::<Result<Vec<_>, _>>()?
            }
        })
    }

    fn build(&mut self, seed: u64, specs: &[ObjectSpec]) -> Result<SceneState, ArmError> {
        let mut w = self.fresh_world()?;
        let s = &self.cfg.sim;
        let mut r = Rng::fork(seed, 2);
        for (i, spec) in specs.iter().enumerate() {
            // Stagger heights so that objects do not start inside each other.
            let z = s.drop_height_m[0] + r.uniform(0.0, s.drop_height_m[1] - s.drop_height_m[0]) + 0.07 * i as f64;
            let x = r.uniform(-s.drop_box_m[0] / 2.0, s.drop_box_m[0] / 2.0);
            let y = r.uniform(-s.drop_box_m[1] / 2.0, s.drop_box_m[1] / 2.0);
            let pose = Isometry3::from_parts(Translation3::new(x, y, z), quat(r.unit_quaternion()));
            w.add_object(i as u32, spec, &pose)?;
        }
        // Settle: until everything is still for 0.25 s, or settle_max_s.
        let mut still = 0.0;
        while w.time_s < s.settle_max_s {
            w.step();
            if w.max_object_speed() < 0.005 && w.max_object_spin() < 0.05 {
                still += w.dt;
                if still > 0.25 {
                    break;
                }
            } else {
                still = 0.0;
            }
        }
        w.sync_poses();
        self.mark_outside(&mut w);
        self.world = Some(w);
        self.seed = seed;
        self.scene_state().ok_or(ArmError::NoScene)
    }

    fn mark_outside(&self, w: &mut CellWorld) {
        for i in 0..w.objects.len() {
            let p = w.objects[i].object.pose.position_m;
            if w.objects[i].handle.is_some() && (!w.cell.inside(p[0], p[1]) || p[2] < -0.02) {
                w.remove_object(i);
            }
        }
    }

    /// The current scene, or `None` before the first reset.
    pub fn scene_state(&self) -> Option<SceneState> {
        let w = self.world.as_ref()?;
        let mut links = vec![LinkPose { name: ARM_LINKS[0].into(), pose: Pose::from_isometry(&w.cell.base) }];
        for (i, name) in ARM_LINKS.iter().enumerate().skip(1) {
            links.push(LinkPose { name: (*name).into(), pose: Pose::from_isometry(&w.link_pose(i)) });
        }
        Some(SceneState {
            schema: SCHEMA_VERSION,
            header: Header::new(self.seq, "world"),
            seed: self.seed,
            sim_time_s: w.time_s,
            objects: w.objects.iter().map(|o| o.object.clone()).collect(),
            links,
            joints_rad: w.q,
            finger_gap_m: w.finger_gap(),
        })
    }

    /// Executes a plan and judges it.
    pub fn execute(&mut self, plan: &ArmPlan) -> Result<Execution, ArmError> {
        validate_plan(plan)?;
        let cfg = self.cfg.clone();
        let w = self.world.as_mut().ok_or(ArmError::NoScene)?;
        if let Some(PlanStep::Move { trajectory, .. }) = plan.steps.iter().find(|s| matches!(s, PlanStep::Move { .. }))
        {
            let first = trajectory.points_rad[0];
            let diff = first.iter().zip(&w.q).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
            if diff > 0.01 {
                return Err(ArmError::WrongStart { plan: first, arm: w.q, diff });
            }
        }
        self.seq += 1;
        let wall = std::time::Instant::now();
        let mut run = Run::new(w, cfg.clone());
        for step in &plan.steps {
            run.step(step);
        }
        let w = run.w;
        let mut rec = run.rec;
        w.sync_poses();
        let held_index = rec.held.and_then(|id| w.objects.iter().position(|o| o.object.id == id));
        let mut removed = false;
        for i in 0..w.objects.len() {
            let p = w.objects[i].object.pose.position_m;
            if w.objects[i].handle.is_some() && !w.cell.inside(p[0], p[1]) {
                w.remove_object(i);
                removed |= Some(i) == held_index;
            }
        }
        let held_name = held_index.map(|i| w.objects[i].object.spec.name.clone());
        rec.contacts.sort_by(|a, b| a.sim_time_s.total_cmp(&b.sim_time_s));
        let outcome = GraspOutcome {
            schema: SCHEMA_VERSION,
            header: Header::new(self.seq, "world"),
            held: rec.held.is_some(),
            object: rec.held,
            object_name: held_name,
            removed,
            invalid: rec.invalid,
            guarded: rec.guarded,
            contacts: rec.contacts,
            finger_gap_m: rec.gap_at_check,
            sim_time_s: rec.sim_time,
            wall_ms: wall.elapsed().as_secs_f64() * 1e3,
            final_poses: w.objects.iter().map(|o| (o.object.id, o.object.pose)).collect(),
        };
        Ok(Execution { outcome, joint_states: rec.joint_states })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::execution::tests::{hold, plan};

    fn sim() -> ArmSim {
        ArmSim::new(&CellConfig::default(), [0.0; DOF])
    }

    fn from_set(set: &str, count: u32) -> ObjectSelection {
        ObjectSelection::FromSet { set: set.into(), count }
    }

    /// A reset's selection: the same seed draws the same objects, another seed another
    /// draw, every object of a set at most once; bad sets, counts and names are refused by
    /// name before anything is built.
    #[test]
    fn reset_selection_is_seeded_and_checked() {
        let s = sim();
        let names = |seed, n| {
            s.select(seed, &from_set("test-opaque", n))
                .expect("select")
                .iter()
                .map(|o| o.name.clone())
                .collect::<Vec<_>>()
        };
        assert_eq!(names(7, 5), names(7, 5));
        assert!((8..20).any(|seed| names(seed, 5) != names(7, 5)), "the seed changes the draw");
        let all = names(3, 15);
        let mut unique = all.clone();
        unique.sort();
        unique.dedup();
        assert_eq!((all.len(), unique.len()), (15, 15), "15 distinct objects of the 15 of the set");
        for bad in [from_set("test-opaque", 0), from_set("test-opaque", 16)] {
            let e = s.select(1, &bad).expect_err("count out of range");
            assert!(e.to_string().contains("must be in 1..=15"), "{e}");
        }
        let e = s.select(1, &from_set("no-such-set", 1)).expect_err("unknown set");
        assert!(matches!(&e, ArmError::Unknown { what: "set", name } if name == "no-such-set"), "{e}");
        let named = |v: Vec<&str>| ObjectSelection::Named { names: v.into_iter().map(String::from).collect() };
        let e = s.select(1, &named(vec![])).expect_err("no names");
        assert!(e.to_string().contains("between 1 and 20"), "{e}");
        let e = s.select(1, &named(vec!["no-such-object"])).expect_err("unknown object");
        assert!(matches!(&e, ArmError::Unknown { what: "object", name } if name == "no-such-object"), "{e}");
        let first = all[0].clone();
        let got = s.select(9, &named(vec![first.as_str(), first.as_str()])).expect("named");
        assert_eq!(got.iter().map(|o| o.name.as_str()).collect::<Vec<_>>(), [first.as_str(), first.as_str()]);
        assert!(matches!(sim().execute(&plan(vec![hold()])), Err(ArmError::NoScene)), "no plan runs before a reset");
    }
}
