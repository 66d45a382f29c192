//! What each published key of a cell carries (`glint/<cell>/...`, see `docs/wire.md`).

/// The message type a topic carries.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    Frame,
    Proposal,
    Plan,
    Scene,
    JointState,
    Outcome,
    Log,
    Trace,
    Attempt,
}

impl Kind {
    /// The message's name in `glint_shared::msg` (kept in the raw channel's metadata).
    pub fn message(self) -> &'static str {
        match self {
            Self::Frame => "RgbdFrame",
            Self::Proposal => "Proposal",
            Self::Plan => "ArmPlan",
            Self::Scene => "SceneState",
            Self::JointState => "JointState",
            Self::Outcome => "GraspOutcome",
            Self::Log => "LogLine",
            Self::Trace => "QueryTrace",
            Self::Attempt => "AttemptRecord",
        }
    }
}

/// A published key split into its cell and what it carries.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct TopicOf<'a> {
    pub cell: &'a str,
    pub kind: Kind,
    /// The node of a log topic, the `<node>/<queryable>` of a trace.
    pub detail: &'a str,
}

/// Classifies a key; `None` for keys that are not Glint topics.
pub fn classify(key: &str) -> Option<TopicOf<'_>> {
    let rest = key.strip_prefix("glint/")?;
    let (cell, path) = rest.split_once('/')?;
    let (kind, detail) = match path {
        "camera/frames" => (Kind::Frame, ""),
        "perception/proposals" => (Kind::Proposal, ""),
        "planner/plans" => (Kind::Plan, ""),
        "arm/scene" => (Kind::Scene, ""),
        "arm/joint_states" => (Kind::JointState, ""),
        "arm/outcome" => (Kind::Outcome, ""),
        "runner/attempt" => (Kind::Attempt, ""),
        p => {
            if let Some(node) = p.strip_prefix("log/") {
                (Kind::Log, node)
            } else if let Some(q) = p.strip_prefix("trace/") {
                (Kind::Trace, q)
            } else {
                return None;
            }
        }
    };
    Some(TopicOf { cell, kind, detail })
}

#[cfg(test)]
mod tests {
    use super::*;
    use glint_shared::keys::{Keys, NodeName};

    #[test]
    fn every_published_key_of_a_cell_is_classified() {
        let k = Keys::new("c7");
        let cases = [
            (k.frames(), Kind::Frame),
            (k.proposals(), Kind::Proposal),
            (k.plans(), Kind::Plan),
            (k.scene(), Kind::Scene),
            (k.joint_states(), Kind::JointState),
            (k.outcomes(), Kind::Outcome),
            (k.attempts(), Kind::Attempt),
            (k.log(NodeName::Arm), Kind::Log),
            (k.trace(NodeName::Planner, "plan"), Kind::Trace),
        ];
        for (key, kind) in cases {
            let t = classify(&key).unwrap_or_else(|| panic!("{key} not classified"));
            assert_eq!((t.cell, t.kind), ("c7", kind), "{key}");
        }
        assert_eq!(classify(&k.trace(NodeName::Planner, "plan")).map(|t| t.detail), Some("planner/plan"));
        assert_eq!(classify("glint/c7/arm/execute"), None);
        assert_eq!(classify("other/c7/camera/frames"), None);
    }
}
