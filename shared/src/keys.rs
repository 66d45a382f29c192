//! Every Zenoh key expression Glint uses: `glint/<cell>/<node>/<name>`.

use std::fmt;

/// The nodes of a cell.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum NodeName {
    Camera,
    Perception,
    Planner,
    Arm,
    Runner,
    Recorder,
}

impl NodeName {
    pub const ALL: [NodeName; 6] =
        [Self::Camera, Self::Perception, Self::Planner, Self::Arm, Self::Runner, Self::Recorder];

    pub fn as_str(self) -> &'static str {
        match self {
            Self::Camera => "camera",
            Self::Perception => "perception",
            Self::Planner => "planner",
            Self::Arm => "arm",
            Self::Runner => "runner",
            Self::Recorder => "recorder",
        }
    }

    pub fn parse(s: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|n| n.as_str() == s)
    }
}

impl fmt::Display for NodeName {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

/// Key expressions of one cell.
#[derive(Debug, Clone)]
pub struct Keys {
    cell: String,
}

impl Keys {
    /// `cell` must be a single key chunk; [`crate::config`] validates it.
    pub fn new(cell: &str) -> Self {
        Self { cell: cell.to_string() }
    }

    pub fn cell(&self) -> &str {
        &self.cell
    }

    fn key(&self, node: NodeName, name: &str) -> String {
        format!("glint/{}/{}/{}", self.cell, node, name)
    }

    /// Queryable: [`crate::msg::PlanRequest`] -> [`crate::msg::ArmPlan`].
    pub fn plan(&self) -> String {
        self.key(NodeName::Planner, "plan")
    }
    /// Topic: every plan the planner made.
    pub fn plans(&self) -> String {
        self.key(NodeName::Planner, "plans")
    }
    /// Queryable: [`crate::msg::ResetRequest`] -> [`crate::msg::SceneState`].
    pub fn reset(&self) -> String {
        self.key(NodeName::Arm, "reset")
    }
    /// Queryable: [`crate::msg::ExecuteRequest`] -> [`crate::msg::GraspOutcome`].
    pub fn execute(&self) -> String {
        self.key(NodeName::Arm, "execute")
    }
    /// Queryable (empty request) -> the current [`crate::msg::SceneState`].
    pub fn scene_query(&self) -> String {
        self.key(NodeName::Arm, "scene/get")
    }
    /// Topic: [`crate::msg::SceneState`] after every reset and attempt.
    pub fn scene(&self) -> String {
        self.key(NodeName::Arm, "scene")
    }
    /// Topic: [`crate::msg::JointState`] while executing.
    pub fn joint_states(&self) -> String {
        self.key(NodeName::Arm, "joint_states")
    }
    /// Topic: [`crate::msg::GraspOutcome`] of every attempt.
    pub fn outcomes(&self) -> String {
        self.key(NodeName::Arm, "outcome")
    }
    /// Queryable: [`crate::msg::CaptureRequest`] -> [`crate::msg::RgbdFrame`].
    pub fn capture(&self) -> String {
        self.key(NodeName::Camera, "capture")
    }
    /// Topic: every [`crate::msg::RgbdFrame`] captured.
    pub fn frames(&self) -> String {
        self.key(NodeName::Camera, "frames")
    }
    /// Queryable: [`crate::msg::ProposeRequest`] -> [`crate::msg::Proposal`].
    pub fn propose(&self) -> String {
        self.key(NodeName::Perception, "propose")
    }
    /// Topic: every [`crate::msg::Proposal`] made.
    pub fn proposals(&self) -> String {
        self.key(NodeName::Perception, "proposals")
    }
    /// Liveliness token of a node.
    pub fn alive(&self, node: NodeName) -> String {
        format!("glint/{}/alive/{}", self.cell, node)
    }
    /// Every liveliness token of every cell on the bus (`glint/<cell>/alive/<node>`).
    pub fn alive_every_cell() -> &'static str {
        "glint/*/alive/*"
    }
    /// Every liveliness token of the cell.
    pub fn alive_all(&self) -> String {
        format!("glint/{}/alive/*", self.cell)
    }
    /// Structured log topic of a node ([`crate::msg::LogLine`]).
    pub fn log(&self, node: NodeName) -> String {
        format!("glint/{}/log/{}", self.cell, node)
    }
    /// Topic: every query the node answered on its queryable `name`
    /// ([`crate::msg::QueryTrace`]).
    pub fn trace(&self, node: NodeName, name: &str) -> String {
        format!("glint/{}/trace/{}/{}", self.cell, node, name)
    }
    /// Queryable: [`crate::msg::StatsRequest`] -> [`crate::msg::PublishStats`].
    pub fn stats(&self, node: NodeName) -> String {
        format!("glint/{}/stats/{}", self.cell, node)
    }
    /// Every node's stats queryable of the cell.
    pub fn stats_all(&self) -> String {
        format!("glint/{}/stats/*", self.cell)
    }
    /// Topic: [`crate::msg::AttemptRecord`] after every attempt the runner finished here.
    pub fn attempts(&self) -> String {
        self.key(NodeName::Runner, "attempt")
    }
    /// Everything published under the cell (what a recorder subscribes to).
    pub fn everything(&self) -> String {
        format!("glint/{}/**", self.cell)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn keys_follow_the_scheme() {
        let k = Keys::new("c1");
        assert_eq!(k.plan(), "glint/c1/planner/plan");
        assert_eq!(k.execute(), "glint/c1/arm/execute");
        assert_eq!(k.alive(NodeName::Arm), "glint/c1/alive/arm");
        assert_eq!(k.log(NodeName::Planner), "glint/c1/log/planner");
        assert_eq!(k.trace(NodeName::Perception, "propose"), "glint/c1/trace/perception/propose");
        assert_eq!(k.stats(NodeName::Arm), "glint/c1/stats/arm");
        assert_eq!(k.attempts(), "glint/c1/runner/attempt");
        for n in NodeName::ALL {
            assert_eq!(NodeName::parse(n.as_str()), Some(n));
        }
    }
}
