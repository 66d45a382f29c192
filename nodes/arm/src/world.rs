//! The rapier world of one cell: table, walls, the Sawyer's links as kinematic bodies
//! that follow the joint command, force-limited dynamic fingers on prismatic motor
//! joints, and the objects. Settings follow `docs/sources.md` (Physics (rapier)): stiff contacts,
//! contact recycling off, force-based motors.

use nalgebra::{Isometry3, Translation3};
use rapier3d::prelude::*;

use glint_shared::cell::CellGeometry;
use glint_shared::config::CellConfig;
use glint_shared::robot::{ArmFk, DOF, Sawyer};
use glint_shared::scene::{ObjectError, ObjectSpec, SceneObject};

use crate::convert::{from_rapier, object_collider, pose_of, primitive_collider, to_rapier};

/// What a collider belongs to (stored in its `user_data`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Part {
    Table,
    Wall,
    Link(usize),
    Palm,
    LeftFinger,
    RightFinger,
    Object(u32),
}

impl Part {
    fn code(self) -> u128 {
        match self {
            Part::Table => 1 << 32,
            Part::Wall => 2 << 32,
            Part::Link(i) => (3 << 32) | i as u128,
            Part::Palm => 4 << 32,
            Part::LeftFinger => 5 << 32,
            Part::RightFinger => 6 << 32,
            Part::Object(id) => (7 << 32) | id as u128,
        }
    }

    pub fn decode(code: u128) -> Option<Part> {
        let idx = (code & 0xFFFF_FFFF) as u32;
        Some(match code >> 32 {
            1 => Part::Table,
            2 => Part::Wall,
            3 => Part::Link(idx as usize),
            4 => Part::Palm,
            5 => Part::LeftFinger,
            6 => Part::RightFinger,
            7 => Part::Object(idx),
            _ => return None,
        })
    }

    /// Any part of the robot: links, palm or fingers.
    pub fn is_robot(self) -> bool {
        matches!(self, Part::Link(_) | Part::Palm | Part::LeftFinger | Part::RightFinger)
    }
}

/// Finger servo stiffness (N/m) and damping (N s/m): 1 mm of lag already exceeds the
/// 20 N effort limit, so the force limit is what the object feels.
const FINGER_STIFFNESS: f32 = 2.0e4;
const FINGER_DAMPING: f32 = 60.0;

/// Angular and linear damping of objects, 1/s (air and contact losses; rolling resistance
/// proper is `CellWorld::resist_rolling`). The linear term slows a free fall by less than
/// 1% over the drop heights used.
pub const OBJECT_ANGULAR_DAMPING: f32 = 2.0;
pub const OBJECT_LINEAR_DAMPING: f32 = 1.0;

/// One object in the world.
#[derive(Debug, Clone)]
pub struct Body {
    pub object: SceneObject,
    pub handle: Option<RigidBodyHandle>,
}

/// The physics of one cell.
pub struct CellWorld {
    pub world: PhysicsWorld,
    pub robot: Sawyer,
    pub cell: CellGeometry,
    /// Kinematic bodies of the links right_l0 .. right_hand (index 1..=8 of ARM_LINKS).
    links: Vec<RigidBodyHandle>,
    fingers: [RigidBodyHandle; 2],
    finger_joints: [ImpulseJointHandle; 2],
    pub finger_colliders: [Vec<ColliderHandle>; 2],
    pub objects: Vec<Body>,
    pub q: [f64; DOF],
    pub time_s: f64,
    pub dt: f64,
    /// Rolling resistance coefficient (`sim.rolling_resistance`).
    rolling_resistance: f64,
}

impl std::fmt::Debug for CellWorld {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("CellWorld").field("time_s", &self.time_s).field("objects", &self.objects.len()).finish()
    }
}

fn with_part(b: ColliderBuilder, p: Part) -> ColliderBuilder {
    b.user_data(p.code())
}

impl CellWorld {
    pub fn new(cfg: &CellConfig, robot: Sawyer, q: [f64; DOF]) -> Self {
        let mut world = PhysicsWorld { gravity: Vector::new(0.0, 0.0, -9.81), ..Default::default() };
        let s = &cfg.sim;
        let ip = &mut world.integration_parameters;
        ip.dt = s.dt_s as f32;
        ip.num_solver_iterations = s.solver_iterations as usize;
        ip.contact_softness = SpringCoefficients::new(s.contact_hz as f32, s.contact_damping as f32);
        ip.contact_recycling = false;
        ip.num_internal_pgs_iterations = s.pgs_iterations as usize;
        ip.friction_model = FrictionModel::Simplified;
        let cell = CellGeometry::new(cfg);
        // Robot colliders never interact with each other (the planner keeps the arm
        // clear of itself); they do touch the table, walls and objects.
        let robot_group = InteractionGroups::new(Group::GROUP_1, Group::ALL ^ Group::GROUP_1, InteractionTestMode::And);
        let fixed = |b: &glint_shared::cell::Aabb, p: Part, mu: f64| {
            with_part(ColliderBuilder::cuboid(b.half.x as f32, b.half.y as f32, b.half.z as f32), p)
                .translation(Vector::new(b.center.x as f32, b.center.y as f32, b.center.z as f32))
                .friction(mu as f32)
        };
        world.insert_collider(fixed(&cell.table, Part::Table, cfg.workspace.table_friction), None);
        for w in &cell.walls {
            world.insert_collider(fixed(w, Part::Wall, 0.3), None);
        }
        let fk = robot.fk(&q);
        let mut links = Vec::with_capacity(8);
        for li in 1..=8 {
            let pose = to_rapier(&(cell.base * fk.links[li]));
            let h = world.insert_body(RigidBodyBuilder::kinematic_position_based().pose(pose).can_sleep(false));
            let part = if li == 8 { Part::Palm } else { Part::Link(li) };
            let mut cols: Vec<_> = robot.link_colliders[li].clone();
            if li == 8 {
                cols.extend(robot.gripper_body.iter().cloned());
            }
            for c in &cols {
                world.insert_collider(
                    with_part(primitive_collider(&c.origin, &c.primitive), part)
                        .collision_groups(robot_group)
                        .friction(0.5),
                    Some(h),
                );
            }
            links.push(h);
        }
        let hand = links[7];
        let hand_pose = cell.base * fk.links[8];
        let mut fingers = Vec::new();
        let mut joints = Vec::new();
        let mut finger_colliders: [Vec<ColliderHandle>; 2] = [Vec::new(), Vec::new()];
        let travel = robot.finger_travel_m;
        for (k, (part, sign)) in [(Part::LeftFinger, 1.0), (Part::RightFinger, -1.0)].into_iter().enumerate() {
            let at = hand_pose * robot.hand_to_finger * Translation3::new(0.0, sign * travel, 0.0);
            let h = world.insert_body(RigidBodyBuilder::dynamic().pose(to_rapier(&at)).can_sleep(false));
            for c in &robot.finger {
                let mut o = c.origin;
                o.translation.vector.y *= sign;
                let col = with_part(primitive_collider(&o, &c.primitive), part)
                    .collision_groups(robot_group)
                    .friction(cfg.gripper.pad_friction as f32)
                    .friction_combine_rule(CoefficientCombineRule::Average)
                    .mass(0.025);
                finger_colliders[k].push(world.insert_collider(col, Some(h)));
            }
            let a = robot.hand_to_finger.translation.vector;
            let joint = PrismaticJointBuilder::new(Vector::new(0.0, sign as f32, 0.0))
                .local_anchor1(Vector::new(a.x as f32, a.y as f32, a.z as f32))
                .local_anchor2(Vector::ZERO)
                .limits([0.0, travel as f32])
                .motor_model(MotorModel::ForceBased)
                .motor_position(travel as f32, FINGER_STIFFNESS, FINGER_DAMPING)
                .motor_max_force(cfg.gripper.force_n as f32)
                .contacts_enabled(false);
            joints.push(world.insert_impulse_joint(hand, h, joint));
            fingers.push(h);
        }
        Self {
            world,
            robot,
            cell,
            links,
            fingers: [fingers[0], fingers[1]],
            finger_joints: [joints[0], joints[1]],
            finger_colliders,
            objects: Vec::new(),
            q,
            time_s: 0.0,
            dt: s.dt_s,
            rolling_resistance: s.rolling_resistance,
        }
    }

    /// Adds an object as a dynamic body.
    pub fn add_object(&mut self, id: u32, spec: &ObjectSpec, pose: &Isometry3<f64>) -> Result<(), ObjectError> {
        let body = RigidBodyBuilder::dynamic()
            .pose(to_rapier(pose))
            .ccd_enabled(true)
            .angular_damping(OBJECT_ANGULAR_DAMPING)
            .linear_damping(OBJECT_LINEAR_DAMPING);
        let h = self.world.insert_body(body);
        let col = object_collider(&spec.shape)
            .map_err(|e| ObjectError::new(&spec.name, e))?
            .user_data(Part::Object(id).code())
            .mass(spec.mass_kg as f32)
            .friction(spec.material.friction as f32)
            .friction_combine_rule(CoefficientCombineRule::Average);
        self.world.insert_collider(col, Some(h));
        self.objects.push(Body {
            object: SceneObject {
                id,
                spec: spec.clone(),
                pose: glint_shared::geometry::Pose::from_isometry(pose),
                in_workspace: true,
            },
            handle: Some(h),
        });
        Ok(())
    }

    /// Removes an object from the physics (it has left the workspace).
    pub fn remove_object(&mut self, index: usize) {
        if let Some(h) = self.objects[index].handle.take() {
            self.world.remove_body_with_colliders(h, true);
        }
        self.objects[index].object.in_workspace = false;
    }

    /// Commands the arm to `q` for the next step (kinematic links move there).
    pub fn command_arm(&mut self, q: &[f64; DOF]) {
        self.q = *q;
        let fk: ArmFk = self.robot.fk(q);
        for (i, h) in self.links.iter().enumerate() {
            let pose = to_rapier(&(self.cell.base * fk.links[i + 1]));
            if let Some(b) = self.world.bodies.get_mut(*h) {
                b.set_next_kinematic_position(pose);
            }
        }
    }

    /// Moves the arm to `q` at once (resets only: no physics in between).
    pub fn teleport_arm(&mut self, q: &[f64; DOF]) {
        self.q = *q;
        let fk = self.robot.fk(q);
        for (i, h) in self.links.iter().enumerate() {
            let pose = to_rapier(&(self.cell.base * fk.links[i + 1]));
            if let Some(b) = self.world.bodies.get_mut(*h) {
                b.set_position(pose, true);
            }
        }
        let hand = self.cell.base * fk.links[8];
        for (k, sign) in [(0usize, 1.0), (1, -1.0)] {
            let gap = self.finger_opening(k);
            let at = hand * self.robot.hand_to_finger * Translation3::new(0.0, sign * gap, 0.0);
            if let Some(b) = self.world.bodies.get_mut(self.fingers[k]) {
                b.set_position(to_rapier(&at), true);
                b.set_linvel(Vector::ZERO, true);
                b.set_angvel(Vector::ZERO, true);
            }
        }
    }

    /// Drives both fingers toward `opening_m` (per finger, 0 = closed) with a stiff
    /// position servo whose force saturates at `force_n`. Callers move the target at the
    /// finger speed, so the fingers travel at that speed and, once blocked by an object,
    /// squeeze it with the force limit. (A pure velocity motor converges to only a
    /// fraction of its force limit within rapier's solver iterations.)
    pub fn command_fingers(&mut self, opening_m: f64, force_n: f64) {
        for j in self.finger_joints {
            if let Some(joint) = self.world.impulse_joints.get_mut(j, true) {
                joint.data.set_motor_position(JointAxis::LinX, opening_m as f32, FINGER_STIFFNESS, FINGER_DAMPING);
                joint.data.set_motor_max_force(JointAxis::LinX, force_n as f32);
            }
        }
    }

    /// Opening of one finger from closed, m, measured from the bodies.
    pub fn finger_opening(&self, k: usize) -> f64 {
        let hand = self.link_pose(8);
        let origin = hand * self.robot.hand_to_finger;
        let Some(b) = self.world.bodies.get(self.fingers[k]) else {
            return 0.0;
        };
        let local = origin.inverse() * from_rapier(b.position());
        local.translation.vector.y.abs()
    }

    /// Gap between the pad faces, m.
    pub fn finger_gap(&self) -> f64 {
        self.robot.closed_gap_m + self.finger_opening(0) + self.finger_opening(1)
    }

    /// World pose of link `i` of ARM_LINKS (1..=8) as simulated.
    pub fn link_pose(&self, i: usize) -> Isometry3<f64> {
        self.world.bodies.get(self.links[i - 1]).map(|b| from_rapier(b.position())).unwrap_or_else(Isometry3::identity)
    }

    /// World pose of the TCP as commanded.
    pub fn tcp(&self) -> Isometry3<f64> {
        self.cell.base * self.robot.fk(&self.q).tcp
    }

    pub fn step(&mut self) {
        self.resist_rolling();
        self.world.step();
        self.time_s += self.dt;
    }

    /// Rolling resistance, which rapier lacks: an object resting on the table or on another
    /// object feels a torque against its rotation of at most `c m g h` (h: height of its
    /// centre of mass above the table, the rolling radius of a round object lying on it).
    /// Taken about the contact point (inertia about it ~ 1.5 m h^2, a solid cylinder's),
    /// that caps the change of angular speed per step at `c g dt / (1.5 h)`: slow creep stops
    /// at once, a real roll slows down over a few centimetres.
    fn resist_rolling(&mut self) {
        let c = self.rolling_resistance;
        if c <= 0.0 {
            return;
        }
        let mut resting = vec![false; self.objects.len()];
        let index = |p: Option<Part>| match p {
            Some(Part::Object(id)) => self.objects.iter().position(|o| o.object.id == id),
            _ => None,
        };
        for pair in self.world.narrow_phase.contact_pairs() {
            if !pair.has_any_active_contact() {
                continue;
            }
            let (a, b) = (self.part(pair.collider1), self.part(pair.collider2));
            let support = |p: Option<Part>| matches!(p, Some(Part::Table | Part::Object(_)));
            for (x, y) in [(a, b), (b, a)] {
                if let Some(i) = index(x)
                    && support(y)
                {
                    resting[i] = true;
                }
            }
        }
        let top = self.cell.table.center.z + self.cell.table.half.z;
        for (o, rest) in self.objects.iter().zip(resting) {
            let Some(b) = o.handle.and_then(|h| self.world.bodies.get_mut(h)) else { continue };
            if !rest || b.is_sleeping() {
                continue;
            }
            let h = (b.center_of_mass().z as f64 - top).max(0.005);
            let cap = (c * 9.81 * self.dt / (1.5 * h)) as f32;
            let w = b.angvel();
            let speed = w.length();
            let removed = if speed <= cap { w } else { w * (cap / speed) };
            // Take the matching rolling velocity off the centre of mass too, so that the
            // contact point's velocity is unchanged (friction would otherwise hand the
            // spin straight back from the linear motion).
            let lin = b.linvel() - removed.cross(Vector::new(0.0, 0.0, h as f32));
            b.set_angvel(w - removed, false);
            b.set_linvel(lin, false);
        }
    }

    /// Refreshes each object's pose from the physics.
    pub fn sync_poses(&mut self) {
        for o in &mut self.objects {
            if let Some(b) = o.handle.and_then(|h| self.world.bodies.get(h)) {
                o.object.pose = pose_of(b.position());
            }
        }
    }

    /// Largest of `f` over the bodies of the objects still in the world.
    fn max_over_objects(&self, f: impl Fn(&RigidBody) -> f32) -> f64 {
        self.objects
            .iter()
            .filter_map(|o| o.handle.and_then(|h| self.world.bodies.get(h)))
            .map(|b| f(b) as f64)
            .fold(0.0, f64::max)
    }

    /// Largest linear speed of any object, m/s.
    pub fn max_object_speed(&self) -> f64 {
        self.max_over_objects(|b| b.linvel().length())
    }

    /// Largest angular speed of any object, rad/s.
    pub fn max_object_spin(&self) -> f64 {
        self.max_over_objects(|b| b.angvel().length())
    }

    /// Every active contact between a robot part and something else, as (robot, other).
    /// (Links against the table or walls make no contacts: both are kinematic or fixed.)
    /// Whether two colliders are within `tol` metres of each other at their current poses.
    fn within(&self, h1: ColliderHandle, h2: ColliderHandle, tol: f32) -> bool {
        let (Some(c1), Some(c2)) = (self.world.colliders.get(h1), self.world.colliders.get(h2)) else {
            return false;
        };
        match rapier3d::parry::query::distance(c1.position(), c1.shape(), c2.position(), c2.shape()) {
            Ok(d) => d.distance <= tol,
            // Pairs parry cannot measure exactly keep the narrow phase's verdict.
            Err(_) => true,
        }
    }

    /// What collider `h` belongs to.
    fn part(&self, h: ColliderHandle) -> Option<Part> {
        self.world.colliders.get(h).and_then(|c| Part::decode(c.user_data))
    }

    pub fn robot_contacts(&self) -> Vec<(Part, Part)> {
        let mut out = Vec::new();
        for pair in self.world.narrow_phase.contact_pairs() {
            // Speculative contacts (within the prediction distance) do not count: the
            // surfaces must be within 1 mm.
            if !pair.has_any_active_contact() || pair.find_deepest_contact().is_none_or(|(_, c)| c.dist > 1e-3) {
                continue;
            }
            let (Some(a), Some(b)) = (self.part(pair.collider1), self.part(pair.collider2)) else {
                continue;
            };
            // The narrow phase updates cached manifold points approximately while shapes slide
            // past each other, and can then report a penetration between shapes that are
            // millimetres apart. The decision is taken on the exact distance at the current poses.
            if !self.within(pair.collider1, pair.collider2, 1e-3) {
                continue;
            }
            match (a.is_robot(), b.is_robot()) {
                (true, false) => out.push((a, b)),
                (false, true) => out.push((b, a)),
                _ => {}
            }
        }
        out.sort();
        out.dedup();
        out
    }
}
