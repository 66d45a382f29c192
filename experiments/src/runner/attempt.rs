//! The one attempt engine: the steps of a grasp attempt (reset, capture, propose, shadow
//! check, plan, execute, scene) in one place, over Zenoh only, each step under its own
//! time limit. Everything that makes an attempt (the runner's workers for experiment
//! files, `glint run`, `glint experiment eval isolated`, `glint cell grasp`) comes through [`attempt`].
//!
//! The result is typed: an [`Attempt`] with its [`Outcome`] (held, not held, invalid, no
//! grasp, not planned, not executed), or an [`Incident`] naming the step that got no
//! answer (not an outcome: the runner retries the attempt), or an error when the cell
//! refused a request the engine built itself (it cannot run this experiment).

use std::time::{Duration, Instant};

use glint_shared::BusError;
use glint_shared::config::LightingConfig;
use glint_shared::grasp_truth::truth_grasps;
use glint_shared::msg::{CropPolicy, ErrorKind, Grasp, GraspOutcome, ObjectSelection, SceneState};
use glint_shared::robot::Sawyer;

use super::shadow::shadow_grasp;
use super::spec::Timeouts;
use crate::cell::client::CellClient;
use crate::names::TRUTH;

/// Truth grasps of the target tried, narrowest width first, until the planner accepts one
/// (a wall or the arm's reach may rule out the first).
pub const TRUTH_CANDIDATES: usize = 8;

/// Where an attempt's grasp comes from.
#[derive(Debug, Clone, PartialEq)]
pub enum GraspSource {
    /// A perception method on a frame captured for the attempt.
    Method { method: String, policy: String, crop: Option<CropPolicy> },
    /// The scene's ground truth: the first object in the workspace, across its narrowest
    /// width that fits the open gripper (the first of [`TRUTH_CANDIDATES`] the planner
    /// accepts). No frame is captured.
    Truth,
    /// A grasp given by the caller.
    Fixed(Grasp),
}

impl GraspSource {
    /// A method's name as experiment files give it (`truth` or a perception method).
    pub fn named(name: &str, policy: &str, crop: Option<CropPolicy>) -> Self {
        if name == TRUTH { Self::Truth } else { Self::Method { method: name.into(), policy: policy.into(), crop } }
    }
}

/// The scene an attempt starts from.
#[derive(Debug, Clone, PartialEq)]
pub enum SceneSource {
    /// Reset the cell with this selection (the attempt's seed drops the objects).
    Reset(ObjectSelection),
    /// The cell's current scene, as it is.
    Current,
}

/// One attempt to make.
#[derive(Debug, Clone, PartialEq)]
pub struct AttemptSpec {
    /// Scene, frame noise and crops follow from it.
    pub seed: u64,
    pub scene: SceneSource,
    /// The capture's lighting scenario.
    pub lighting: String,
    pub source: GraspSource,
}

/// What an attempt came to.
#[derive(Debug, Clone, PartialEq)]
pub enum Outcome {
    /// An object held after the lift and the shake, nothing invalid.
    Held { object: Option<String> },
    /// Executed, nothing held.
    NotHeld,
    /// Executed, but the arm marked the attempt invalid (its reason).
    Invalid(String),
    /// No grasp: perception found none (its reason), or the truth has no object or width.
    NoGrasp(String),
    /// The planner refused the grasp (its message).
    NotPlanned(String),
    /// The arm refused the plan (its error kind and message).
    NotExecuted(String),
}

impl Outcome {
    pub fn success(&self) -> bool {
        matches!(self, Outcome::Held { .. })
    }

    /// Why the attempt failed, as the attempt records say it (empty on success).
    pub fn reason(&self) -> String {
        match self {
            Outcome::Held { .. } => String::new(),
            Outcome::NotHeld => "not held".into(),
            Outcome::Invalid(why) => why.clone(),
            Outcome::NoGrasp(why) => format!("no grasp: {why}"),
            Outcome::NotPlanned(why) => format!("not planned: {why}"),
            Outcome::NotExecuted(why) => format!("not executed: {why}"),
        }
    }
}

/// Wall time of each step, ms (0 for a step the attempt did not reach).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct StepTimes {
    pub reset_ms: f64,
    pub capture_ms: f64,
    pub propose_ms: f64,
    pub plan_ms: f64,
    pub execute_ms: f64,
}

/// An attempt's steps, as incidents name them.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Step {
    Reset,
    Capture,
    Propose,
    Plan,
    Execute,
    Scene,
}

impl Step {
    pub fn as_str(self) -> &'static str {
        match self {
            Step::Reset => "reset",
            Step::Capture => "capture",
            Step::Propose => "propose",
            Step::Plan => "plan",
            Step::Execute => "execute",
            Step::Scene => "scene",
        }
    }
}

/// A step that did not complete for want of a node (not an outcome of the attempt).
#[derive(Debug, Clone, PartialEq)]
pub struct Incident {
    pub step: Step,
    pub reason: String,
}

/// A finished attempt.
#[derive(Debug, Clone)]
pub struct Attempt {
    /// The scene the attempt started from.
    pub scene: SceneState,
    /// The first object in the workspace at the start (the truth's target).
    pub first_object: Option<String>,
    pub grasp: Option<Grasp>,
    /// The method's predicted probability of its grasp.
    pub predicted: Option<f64>,
    pub crops: u32,
    pub outcome: Outcome,
    /// What the arm reported, when the plan was executed.
    pub executed: Option<GraspOutcome>,
    /// Objects outside the workspace after the drop or after the attempt (not the held one).
    pub outside: Vec<String>,
    /// The grasp centre lies on no object but in an object's shadow from the lamp.
    pub shadow_grasp: bool,
    pub sim_time_s: f64,
    pub steps: StepTimes,
    pub wall_ms: f64,
}

impl Attempt {
    pub fn objects_present(&self) -> u32 {
        self.scene.objects.iter().filter(|o| o.in_workspace).count() as u32
    }

    /// The attempt with its outcome and its whole wall time since `t0`.
    fn finish(mut self, outcome: Outcome, t0: Instant) -> Self {
        self.outcome = outcome;
        self.wall_ms = t0.elapsed().as_secs_f64() * 1e3;
        self
    }
}

/// The engine's answer: outer `Err`, the cell refused a well-formed request (the run cannot
/// go on); inner `Err`, an incident.
pub type Answer = anyhow::Result<Result<Attempt, Incident>>;

/// A timeout or a node that is not ready is an incident; any other error reply to a
/// request the engine built itself means the cell cannot run this attempt.
fn incident_or_fatal<T>(step: Step, e: BusError) -> anyhow::Result<Result<T, Incident>> {
    match &e {
        BusError::Timeout { .. } | BusError::NoReply { .. } | BusError::Zenoh(_) => {
            Ok(Err(Incident { step, reason: e.to_string() }))
        }
        BusError::Remote { kind: ErrorKind::NotReady, .. } => Ok(Err(Incident { step, reason: e.to_string() })),
        _ => Err(anyhow::anyhow!("{}: {e}", step.as_str())),
    }
}

/// Runs a step, mapping its failure to an incident or a fatal error.
macro_rules! step {
    ($step:expr, $e:expr) => {
        match $e {
            Ok(v) => v,
            Err(e) => return incident_or_fatal($step, e),
        }
    };
}

/// Makes one attempt on the cell `client` talks to. `lighting`: the cell's scenarios (the
/// lamp of a shadow check); `robot`: for the truth's widest grasp; `min_tcp_m`: the
/// planner's lowest TCP height (the truth's grasp height).
pub async fn attempt(
    client: &mut CellClient,
    spec: &AttemptSpec,
    t: &Timeouts,
    lighting: &LightingConfig,
    robot: &Sawyer,
    min_tcp_m: f64,
) -> Answer {
    let secs = Duration::from_secs_f64;
    let t0 = Instant::now();
    let mut last = Instant::now();
    let mut lap = move || {
        let ms = last.elapsed().as_secs_f64() * 1e3;
        last = Instant::now();
        ms
    };
    let mut steps = StepTimes::default();
    client.timeout = secs(t.reset_s);
    let scene = match &spec.scene {
        SceneSource::Reset(sel) => step!(Step::Reset, client.reset(spec.seed, sel.clone()).await),
        SceneSource::Current => step!(Step::Scene, client.scene().await),
    };
    steps.reset_ms = lap();
    let first = scene.objects.iter().find(|o| o.in_workspace);
    let mut a = Attempt {
        first_object: first.map(|o| o.spec.name.clone()),
        outside: scene.objects.iter().filter(|o| !o.in_workspace).map(|o| o.spec.name.clone()).collect(),
        scene: scene.clone(),
        grasp: None,
        predicted: None,
        crops: 0,
        outcome: Outcome::NotHeld,
        executed: None,
        shadow_grasp: false,
        sim_time_s: 0.0,
        steps,
        wall_ms: 0.0,
    };
    // The grasps to try, in order, until the planner accepts one.
    let candidates: Vec<Grasp> = match &spec.source {
        GraspSource::Method { method, policy, crop } => {
            client.timeout = secs(t.capture_s);
            let frame = step!(Step::Capture, client.capture(&spec.lighting, Some(spec.seed)).await);
            a.steps.capture_ms = lap();
            client.timeout = secs(t.propose_s);
            client.crop = *crop;
            let p = step!(Step::Propose, client.propose(frame, method, policy, spec.seed).await);
            a.steps.propose_ms = lap();
            a.crops = p.crops_tried;
            match p.grasp {
                Some(g) => {
                    a.predicted = Some(p.quality);
                    vec![g]
                }
                None => return Ok(Ok(a.finish(Outcome::NoGrasp(p.reason), t0))),
            }
        }
        GraspSource::Truth => {
            let Some(target) = first else {
                return Ok(Ok(a.finish(Outcome::NoGrasp("no object in the workspace".into()), t0)));
            };
            let truth = truth_grasps(target, robot.max_grasp_width_m(), min_tcp_m);
            if truth.is_empty() {
                return Ok(Ok(a.finish(Outcome::NoGrasp("no width of the object fits the gripper".into()), t0)));
            }
            truth.into_iter().take(TRUTH_CANDIDATES).map(|c| c.grasp).collect()
        }
        GraspSource::Fixed(g) => vec![g.clone()],
    };
    client.timeout = secs(t.plan_s);
    let mut plan = None;
    let mut refusal = String::new();
    for g in candidates {
        match client.plan(g.clone(), Some(scene.joints_rad)).await {
            Ok(p) => {
                plan = Some(p);
                a.grasp = Some(g);
                break;
            }
            Err(BusError::Remote { message, .. }) => {
                refusal = message;
                a.grasp.get_or_insert(g);
            }
            Err(e) => return incident_or_fatal(Step::Plan, e),
        }
    }
    if let Some(g) = &a.grasp {
        let lamp = lighting.scenarios.get(&spec.lighting).and_then(|s| s.lamp(spec.seed));
        a.shadow_grasp = shadow_grasp(&scene, lamp.as_ref(), g.x_m, g.y_m);
    }
    let Some(plan) = plan else { return Ok(Ok(a.finish(Outcome::NotPlanned(refusal), t0))) };
    a.steps.plan_ms = lap();
    client.timeout = secs(t.execute_s);
    let out = match client.execute(plan).await {
        Ok(o) => o,
        // The arm refused the plan (a driver's own checks): a failed attempt.
        Err(BusError::Remote { kind, message, .. }) if kind != ErrorKind::NotReady => {
            return Ok(Ok(a.finish(Outcome::NotExecuted(format!("{kind:?}: {message}")), t0)));
        }
        Err(e) => return incident_or_fatal(Step::Execute, e),
    };
    a.steps.execute_ms = lap();
    a.sim_time_s = out.sim_time_s;
    let outcome = if out.succeeded() {
        Outcome::Held { object: out.object_name.clone() }
    } else {
        out.invalid.clone().map_or(Outcome::NotHeld, Outcome::Invalid)
    };
    // Objects the attempt pushed out of the workspace.
    client.timeout = secs(t.reset_s);
    let after = step!(Step::Scene, client.scene().await);
    let held = out.object_name.clone().filter(|_| outcome.success());
    for o in after.objects.iter().filter(|o| !o.in_workspace) {
        let name = &o.spec.name;
        if Some(name) != held.as_ref() && !a.outside.contains(name) {
            a.outside.push(name.clone());
        }
    }
    a.executed = Some(out);
    Ok(Ok(a.finish(outcome, t0)))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn outcomes_say_their_reason_as_the_records_do() {
        let cases = [
            (Outcome::Held { object: Some("cup".into()) }, ""),
            (Outcome::NotHeld, "not held"),
            (Outcome::Invalid("object left the workspace".into()), "object left the workspace"),
            (Outcome::NoGrasp("empty map".into()), "no grasp: empty map"),
            (Outcome::NotPlanned("unreachable".into()), "not planned: unreachable"),
            (Outcome::NotExecuted("Refused: too fast".into()), "not executed: Refused: too fast"),
        ];
        for (o, want) in cases {
            assert_eq!(o.reason(), want);
            assert_eq!(o.success(), want.is_empty(), "{o:?}");
        }
    }

    #[test]
    fn truth_is_a_grasp_source_like_a_method() {
        assert_eq!(GraspSource::named(TRUTH, "argmax", None), GraspSource::Truth);
        let m = GraspSource::named("rgbd-m", "argmax", None);
        assert_eq!(m, GraspSource::Method { method: "rgbd-m".into(), policy: "argmax".into(), crop: None });
        assert_eq!(TRUTH_CANDIDATES, 8);
    }
}
