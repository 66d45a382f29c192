//! The protocols as pure state machines: which attempt comes next in a trial, with which
//! seed and objects, and when the trial stops. No Zenoh and no clock: the runner feeds in
//! outcomes (live, or read back from the database on resume) and asks what is next.

use glint_shared::msg::ObjectSelection;
use glint_shared::rng::Rng;

use super::spec::{Experiment, Protocol};

/// One trial of an experiment: a method on one object set under one lighting condition.
#[derive(Debug, Clone, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct TrialKey {
    pub method: String,
    pub set: String,
    pub lighting: String,
    pub trial: u32,
}

impl std::fmt::Display for TrialKey {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{} / {} / {} / trial {}", self.method, self.set, self.lighting, self.trial)
    }
}

/// Every trial of an experiment, in the order they are handed out.
pub fn trials(e: &Experiment) -> Vec<TrialKey> {
    let mut v = Vec::new();
    for method in &e.methods {
        for lighting in &e.lighting {
            for set in &e.sets {
                for trial in 0..e.trials {
                    v.push(TrialKey { method: method.clone(), set: set.clone(), lighting: lighting.clone(), trial });
                }
            }
        }
    }
    v
}

/// What the next attempt is: its index in the trial, its seed (scene, frame noise and
/// crops), the objects dropped into the workspace, and (isolated) the one it is about.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct AttemptPlan {
    pub index: u32,
    pub seed: u64,
    pub objects: Vec<String>,
    /// Sampled: the set and how many of its objects the cell draws by the seed (`objects`
    /// is then empty).
    pub draw: Option<(String, u32)>,
}

impl AttemptPlan {
    /// The reset's object selection.
    pub fn selection(&self) -> ObjectSelection {
        match &self.draw {
            Some((set, count)) => ObjectSelection::FromSet { set: set.clone(), count: *count },
            None => ObjectSelection::Named { names: self.objects.clone() },
        }
    }
}

/// What an attempt came to, as far as the protocol cares.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct AttemptResult {
    pub success: bool,
    /// The object taken out of the scene by a successful grasp.
    pub held: Option<String>,
    /// Objects outside the workspace after the drop or after the attempt.
    pub outside: Vec<String>,
}

/// Why a trial ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stop {
    /// Isolated: one attempt on every object of the set.
    EveryObjectTried,
    /// Clutter: every object grasped.
    AllGrasped,
    /// Clutter: this many failed attempts in a row (the paper: 3).
    ConsecutiveFailures(u32),
    /// Clutter: no object left in the workspace that was not grasped.
    AllOutside,
    /// Clutter: the experiment's cap on attempts.
    AttemptCap(u32),
    /// Sampled: the trial's one attempt made.
    OneAttempt,
}

impl Stop {
    pub fn as_str(&self) -> String {
        match self {
            Self::EveryObjectTried => "every object tried".into(),
            Self::AllGrasped => "all objects grasped".into(),
            Self::ConsecutiveFailures(n) => format!("{n} consecutive failures"),
            Self::AllOutside => "all remaining objects outside the workspace".into(),
            Self::AttemptCap(n) => format!("attempt cap {n}"),
            Self::OneAttempt => "one attempt".into(),
        }
    }
}

/// A trial in progress.
#[derive(Debug, Clone)]
pub struct TrialState {
    protocol: Protocol,
    seed: u64,
    set_objects: Vec<String>,
    /// Clutter: the objects of this trial not yet grasped nor out of the workspace.
    pub remaining: Vec<String>,
    pub attempts: u32,
    pub successes: u32,
    pub consecutive_failures: u32,
    /// Objects of the trial's scene at its start.
    pub objects: u32,
    max_failures: u32,
    max_attempts: u32,
    /// Sampled: the set and the objects the cell draws from it.
    draw: Option<(String, u32)>,
}

/// Seeds of isolated attempts: object i of trial t gets `seed + 1000 i + t`, the seeds of
/// `glint experiment eval isolated`, so both give the same scenes.
pub fn isolated_seed(base: u64, object: u32, trial: u32) -> u64 {
    base + 1000 * object as u64 + trial as u64
}

/// Seed of sampled trial t: `seed + t`, the seeds of `glint run`, so both give the same
/// scenes.
pub fn sampled_seed(base: u64, trial: u32) -> u64 {
    base + trial as u64
}

/// Seed of clutter attempt a of trial t: its own stream, apart from the isolated seeds.
pub fn clutter_seed(base: u64, trial: u32, attempt: u32) -> u64 {
    base + 1_000_000 + 10_000 * trial as u64 + attempt as u64
}

impl TrialState {
    /// The start of trial `key` of experiment `e`; `set_objects` are the set's names in
    /// catalogue order.
    pub fn new(e: &Experiment, key: &TrialKey, set_objects: &[String]) -> Self {
        let (remaining, max_failures, max_attempts) = match (&e.protocol, &e.clutter) {
            (Protocol::Clutter, Some(c)) => {
                // The trial's objects: `objects` of the set drawn without replacement by the
                // trial's seed (all of them when it asks for the whole set), in set order.
                let mut idx: Vec<usize> = (0..set_objects.len()).collect();
                let mut r = Rng::fork(e.seed, 7000 + key.trial as u64);
                for i in (1..idx.len()).rev() {
                    idx.swap(i, r.below(i as u64 + 1) as usize);
                }
                let mut take: Vec<usize> = idx.into_iter().take(c.objects as usize).collect();
                take.sort_unstable();
                (take.into_iter().map(|i| set_objects[i].clone()).collect(), c.consecutive_failures, c.max_attempts)
            }
            (Protocol::Sampled, _) => (Vec::new(), u32::MAX, 1),
            _ => (set_objects.to_vec(), u32::MAX, set_objects.len() as u32),
        };
        let draw = e.sampled.as_ref().filter(|_| e.protocol == Protocol::Sampled).map(|s| (key.set.clone(), s.objects));
        Self {
            protocol: e.protocol,
            seed: e.seed,
            set_objects: set_objects.to_vec(),
            objects: remaining.len() as u32,
            remaining,
            attempts: 0,
            successes: 0,
            consecutive_failures: 0,
            max_failures,
            max_attempts,
            draw,
        }
    }

    /// The next attempt of trial `trial`, or `None` when the trial has stopped.
    pub fn next(&self, trial: u32) -> Option<AttemptPlan> {
        if self.stop().is_some() {
            return None;
        }
        let index = self.attempts;
        Some(match self.protocol {
            Protocol::Isolated => AttemptPlan {
                index,
                seed: isolated_seed(self.seed, index, trial),
                objects: vec![self.set_objects[index as usize].clone()],
                draw: None,
            },
            Protocol::Clutter => AttemptPlan {
                index,
                seed: clutter_seed(self.seed, trial, index),
                objects: self.remaining.clone(),
                draw: None,
            },
            Protocol::Sampled => {
                AttemptPlan { index, seed: sampled_seed(self.seed, trial), objects: vec![], draw: self.draw.clone() }
            }
        })
    }

    /// Takes an attempt's result into the trial.
    pub fn apply(&mut self, r: &AttemptResult) {
        self.attempts += 1;
        if r.success {
            self.successes += 1;
            self.consecutive_failures = 0;
        } else {
            self.consecutive_failures += 1;
        }
        if self.protocol == Protocol::Clutter {
            self.remaining.retain(|o| Some(o) != r.held.as_ref() && !r.outside.contains(o));
        }
    }

    /// Whether the trial has ended, and why (checked in the paper's order).
    pub fn stop(&self) -> Option<Stop> {
        match self.protocol {
            Protocol::Isolated => (self.attempts as usize >= self.set_objects.len()).then_some(Stop::EveryObjectTried),
            Protocol::Sampled => (self.attempts >= self.max_attempts).then_some(Stop::OneAttempt),
            Protocol::Clutter => {
                if self.remaining.is_empty() {
                    Some(if self.successes == self.objects { Stop::AllGrasped } else { Stop::AllOutside })
                } else if self.consecutive_failures >= self.max_failures {
                    Some(Stop::ConsecutiveFailures(self.max_failures))
                } else if self.attempts >= self.max_attempts {
                    Some(Stop::AttemptCap(self.max_attempts))
                } else {
                    None
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::runner::spec::{ClutterSpec, PAPER_CONSECUTIVE_FAILURES, PolicySpec, SampledSpec, Timeouts};

    fn experiment(protocol: Protocol, objects: u32) -> Experiment {
        Experiment {
            name: "t".into(),
            protocol,
            methods: vec!["fc-gqcnn".into()],
            sets: vec!["test-opaque".into()],
            lighting: vec!["standard".into()],
            trials: 2,
            seed: 11,
            paper_table: Default::default(),
            policy: PolicySpec { name: "argmax".into(), crop_side_m: None, threshold: None, max_crops: None },
            clutter: (protocol == Protocol::Clutter).then_some(ClutterSpec {
                objects,
                consecutive_failures: PAPER_CONSECUTIVE_FAILURES,
                max_attempts: 20,
            }),
            sampled: (protocol == Protocol::Sampled).then_some(SampledSpec { objects }),
            timeouts: Timeouts::default(),
        }
    }

    fn names(n: usize) -> Vec<String> {
        (0..n).map(|i| format!("o{i}")).collect()
    }

    fn key(trial: u32) -> TrialKey {
        TrialKey { method: "fc-gqcnn".into(), set: "test-opaque".into(), lighting: "standard".into(), trial }
    }

    fn fail() -> AttemptResult {
        AttemptResult { success: false, held: None, outside: vec![] }
    }

    #[test]
    fn an_isolated_trial_tries_each_object_alone_once_with_the_eval_seeds() {
        let e = experiment(Protocol::Isolated, 0);
        let mut s = TrialState::new(&e, &key(3), &names(15));
        let mut seen = Vec::new();
        while let Some(p) = s.next(3) {
            assert_eq!(p.objects.len(), 1);
            assert_eq!(p.seed, 11 + 1000 * p.index as u64 + 3);
            seen.push(p.objects[0].clone());
            s.apply(&fail());
        }
        assert_eq!(seen, names(15));
        assert_eq!(s.stop(), Some(Stop::EveryObjectTried));
    }

    #[test]
    fn clutter_stops_after_three_failures_in_a_row_and_a_success_resets_the_count() {
        let e = experiment(Protocol::Clutter, 5);
        let mut s = TrialState::new(&e, &key(0), &names(15));
        assert_eq!(s.remaining.len(), 5);
        let first = s.remaining[0].clone();
        s.apply(&fail());
        s.apply(&fail());
        assert_eq!(s.stop(), None, "two failures in a row do not stop");
        s.apply(&AttemptResult { success: true, held: Some(first.clone()), outside: vec![] });
        assert!(!s.remaining.contains(&first), "a grasped object leaves the scene");
        s.apply(&fail());
        s.apply(&fail());
        assert_eq!(s.stop(), None);
        s.apply(&fail());
        assert_eq!(s.stop(), Some(Stop::ConsecutiveFailures(3)));
        assert_eq!(s.next(0), None);
    }

    #[test]
    fn clutter_stops_when_everything_is_grasped_or_outside_and_at_the_cap() {
        let e = experiment(Protocol::Clutter, 3);
        let mut s = TrialState::new(&e, &key(1), &names(15));
        let objs = s.remaining.clone();
        for o in &objs {
            let p = s.next(1).expect("next");
            assert!(p.objects.contains(o), "each attempt drops what remains");
            s.apply(&AttemptResult { success: true, held: Some(o.clone()), outside: vec![] });
        }
        assert_eq!(s.stop(), Some(Stop::AllGrasped));
        let mut s = TrialState::new(&e, &key(1), &names(15));
        s.apply(&AttemptResult { success: true, held: Some(objs[0].clone()), outside: vec![objs[1].clone()] });
        s.apply(&AttemptResult { success: false, held: None, outside: vec![objs[2].clone()] });
        assert_eq!(s.stop(), Some(Stop::AllOutside));
        // The cap: alternate success and failure on a scene that never empties.
        let mut e = experiment(Protocol::Clutter, 3);
        e.clutter.as_mut().expect("clutter").max_attempts = 4;
        let mut s = TrialState::new(&e, &key(1), &names(15));
        for i in 0..4 {
            s.apply(&AttemptResult { success: i % 2 == 0, held: None, outside: vec![] });
        }
        assert_eq!(s.stop(), Some(Stop::AttemptCap(4)));
    }

    #[test]
    fn clutter_scenes_are_drawn_by_seed_and_differ_between_trials() {
        let e = experiment(Protocol::Clutter, 5);
        let a = TrialState::new(&e, &key(0), &names(15)).remaining;
        assert_eq!(a, TrialState::new(&e, &key(0), &names(15)).remaining);
        assert_ne!(a, TrialState::new(&e, &key(1), &names(15)).remaining);
        let all = TrialState::new(&experiment(Protocol::Clutter, 15), &key(0), &names(15)).remaining;
        assert_eq!(all, names(15), "the whole set, in set order");
        let p = TrialState::new(&e, &key(2), &names(15)).next(2).expect("first");
        assert_eq!(p.seed, clutter_seed(11, 2, 0));
    }

    #[test]
    fn a_sampled_trial_is_one_attempt_on_a_scene_the_cell_draws_by_the_trials_seed() {
        let e = experiment(Protocol::Sampled, 3);
        for trial in 0..4 {
            let mut st = TrialState::new(&e, &key(trial), &names(15));
            let p = st.next(trial).expect("one attempt");
            assert_eq!((p.index, p.seed), (0, e.seed + trial as u64), "glint run's seeds");
            assert_eq!(p.selection(), ObjectSelection::FromSet { set: "test-opaque".into(), count: 3 });
            st.apply(&AttemptResult { success: false, held: None, outside: vec![] });
            assert_eq!(st.stop(), Some(Stop::OneAttempt));
            assert!(st.next(trial).is_none());
        }
    }
}
