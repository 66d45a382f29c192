//! Experiment files (`experiments/*.toml`): what to run, typed and validated, every
//! problem named by its key.

use std::path::Path;

use anyhow::{Context, bail};
use serde::{Deserialize, Serialize};

use glint_shared::catalogue::Catalogue;
use glint_shared::config::CellConfig;

/// The paper's constants the experiment files follow ([`glint_shared::paper`]).
pub const PAPER_CONSECUTIVE_FAILURES: u32 = glint_shared::paper::CONSECUTIVE_FAILURES;
pub const PAPER_CROP_SIDE_M: f64 = glint_shared::paper::CROP_SIDE_M;
pub const PAPER_CROP_THRESHOLD: f64 = glint_shared::paper::CROP_THRESHOLD;
pub const PAPER_TRIALS: u32 = glint_shared::paper::TRIALS;

/// One experiment file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Experiment {
    /// Name of the experiment: the database's and the report's name.
    pub name: String,
    pub protocol: Protocol,
    /// Perception methods, each run on the same scenes (the seeds do not depend on it).
    pub methods: Vec<String>,
    /// Object sets of the catalogue: one category each.
    pub sets: Vec<String>,
    /// Lighting scenarios of the cell config, each a condition of its own.
    #[serde(default = "standard_lighting")]
    pub lighting: Vec<String>,
    /// Trials per method, set and lighting.
    pub trials: u32,
    /// Base seed: every scene, frame and crop of the experiment follows from it.
    pub seed: u64,
    /// Which of the paper's tables the report puts beside this one.
    #[serde(default)]
    pub paper_table: PaperTable,
    pub policy: PolicySpec,
    #[serde(default)]
    pub clutter: Option<ClutterSpec>,
    /// Left out of the stored form when absent, so the hashes of earlier files stay.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sampled: Option<SampledSpec>,
    #[serde(default)]
    pub timeouts: Timeouts,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SampledSpec {
    /// Objects the cell draws from the set for each trial's scene.
    pub objects: u32,
}

fn standard_lighting() -> Vec<String> {
    vec!["standard".into()]
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Protocol {
    /// A trial is one attempt on each object of the set, each alone in the workspace.
    Isolated,
    /// A trial is a scene of `clutter.objects` objects grasped until a stop rule holds.
    Clutter,
    /// A trial is one attempt on a scene of `sampled.objects` objects of the set, which the
    /// cell draws by the trial's seed (`glint run`'s scenes).
    Sampled,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
pub enum PaperTable {
    #[default]
    #[serde(rename = "none")]
    None,
    #[serde(rename = "I")]
    I,
    #[serde(rename = "II")]
    II,
    #[serde(rename = "III")]
    III,
    #[serde(rename = "lighting")]
    Lighting,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PolicySpec {
    /// `argmax` or `random-crop`.
    pub name: String,
    /// Random-crop only: side of the square crop, m; the best grasp in it is accepted at
    /// or above `threshold`; at most `max_crops` crops per attempt.
    #[serde(default)]
    pub crop_side_m: Option<f64>,
    #[serde(default)]
    pub threshold: Option<f64>,
    #[serde(default)]
    pub max_crops: Option<u32>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ClutterSpec {
    /// Objects dropped into the workspace per trial, drawn from the set by the trial's seed.
    pub objects: u32,
    /// Stop after this many failed attempts in a row (the paper: 3).
    pub consecutive_failures: u32,
    /// Stop after this many attempts whatever happens (a cap the paper does not need).
    pub max_attempts: u32,
}

/// Per-step limits, s. A step past its limit fails the attempt's run (recorded as an
/// incident, the attempt retried); a cell silent for `cell_lost_s` gives its trial back.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Timeouts {
    pub reset_s: f64,
    pub capture_s: f64,
    pub propose_s: f64,
    pub plan_s: f64,
    pub execute_s: f64,
    pub cell_lost_s: f64,
}

impl Default for Timeouts {
    fn default() -> Self {
        Self { reset_s: 60.0, capture_s: 30.0, propose_s: 30.0, plan_s: 30.0, execute_s: 120.0, cell_lost_s: 60.0 }
    }
}

fn bad(key: &str, why: impl std::fmt::Display) -> anyhow::Error {
    anyhow::anyhow!("experiment key {key}: {why}")
}

impl Experiment {
    /// Reads and validates an experiment file against the cell config.
    pub fn load(path: &Path, cfg: &CellConfig) -> anyhow::Result<Self> {
        let text =
            std::fs::read_to_string(path).with_context(|| format!("cannot read experiment {}", path.display()))?;
        Self::parse(&text, cfg).with_context(|| format!("experiment {}", path.display()))
    }

    pub fn parse(text: &str, cfg: &CellConfig) -> anyhow::Result<Self> {
        let e: Self = toml::from_str(text).map_err(|e| anyhow::anyhow!("does not parse: {e}"))?;
        e.validate(cfg)?;
        Ok(e)
    }

    pub fn validate(&self, cfg: &CellConfig) -> anyhow::Result<()> {
        let key_chunk = |s: &str| !s.is_empty() && s.chars().all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_');
        if !key_chunk(&self.name) {
            bail!(bad("name", format!("{:?} must be letters, digits, - or _", self.name)));
        }
        if self.methods.is_empty() {
            bail!(bad("methods", "empty"));
        }
        for m in &self.methods {
            if m != crate::names::TRUTH
                && let Err(e) = m.parse::<glint_shared::method::Method>()
            {
                bail!(bad("methods", format!("{e}, or {:?} for the scene's ground truth", crate::names::TRUTH)));
            }
        }
        let cat = Catalogue::standard();
        if self.sets.is_empty() {
            bail!(bad("sets", "empty"));
        }
        for s in &self.sets {
            if cat.set(s).is_none() {
                bail!(bad("sets", format!("unknown set {s:?} (known: {:?})", cat.set_names().collect::<Vec<_>>())));
            }
        }
        if self.lighting.is_empty() {
            bail!(bad("lighting", "empty"));
        }
        for l in &self.lighting {
            if !cfg.lighting.scenarios.contains_key(l) {
                let known: Vec<_> = cfg.lighting.scenarios.keys().collect();
                bail!(bad("lighting", format!("unknown scenario {l:?} (the cell config has {known:?})")));
            }
        }
        if self.trials == 0 || self.trials > 1000 {
            bail!(bad("trials", format!("{} is outside 1..=1000", self.trials)));
        }
        for (k, dup) in [("methods", &self.methods), ("sets", &self.sets), ("lighting", &self.lighting)] {
            let mut v = dup.clone();
            v.sort();
            v.dedup();
            if v.len() != dup.len() {
                bail!(bad(k, "names an entry twice"));
            }
        }
        self.validate_policy(&cfg.workspace)?;
        self.validate_clutter(&cat)?;
        let t = &self.timeouts;
        for (k, v) in [
            ("timeouts.reset_s", t.reset_s),
            ("timeouts.capture_s", t.capture_s),
            ("timeouts.propose_s", t.propose_s),
            ("timeouts.plan_s", t.plan_s),
            ("timeouts.execute_s", t.execute_s),
            ("timeouts.cell_lost_s", t.cell_lost_s),
        ] {
            if !(v.is_finite() && (0.1..=3600.0).contains(&v)) {
                bail!(bad(k, format!("{v} s is outside 0.1..=3600")));
            }
        }
        Ok(())
    }

    fn validate_policy(&self, workspace: &glint_shared::config::WorkspaceConfig) -> anyhow::Result<()> {
        use glint_shared::method::PolicyName;
        let p = &self.policy;
        match p.name.parse::<PolicyName>().map_err(|e| bad("policy.name", e))? {
            PolicyName::Argmax => {
                if p.crop_side_m.is_some() || p.threshold.is_some() || p.max_crops.is_some() {
                    bail!(bad("policy", "crop_side_m, threshold and max_crops belong to the random-crop policy"));
                }
            }
            PolicyName::RandomCrop => {
                let side = p.crop_side_m.ok_or_else(|| bad("policy.crop_side_m", "missing (the paper: 0.2)"))?;
                let th = p.threshold.ok_or_else(|| bad("policy.threshold", "missing (the paper: 0.4)"))?;
                let n = p.max_crops.ok_or_else(|| bad("policy.max_crops", "missing (the paper: 50)"))?;
                let crop = glint_shared::msg::CropPolicy { side_m: side, threshold: th, max_crops: n };
                crop.check(workspace.max_crop_side_m()).map_err(|(field, why)| {
                    let key =
                        if field == "side_m" { "policy.crop_side_m".to_string() } else { format!("policy.{field}") };
                    bad(&key, why)
                })?;
            }
        }
        Ok(())
    }

    fn validate_clutter(&self, cat: &Catalogue) -> anyhow::Result<()> {
        match (self.protocol, &self.clutter) {
            (Protocol::Isolated, Some(_)) => bail!(bad("clutter", "only for protocol = \"clutter\"")),
            (Protocol::Clutter, None) => bail!(bad("clutter", "missing (objects, consecutive_failures, max_attempts)")),
            (Protocol::Clutter, Some(c)) => {
                let smallest = self.sets.iter().filter_map(|s| cat.set(s)).map(|s| s.len()).min().unwrap_or(0);
                if c.objects == 0 || c.objects as usize > smallest {
                    bail!(bad("clutter.objects", format!("{} is outside 1..={smallest} (the sets' size)", c.objects)));
                }
                if c.consecutive_failures == 0 {
                    bail!(bad("clutter.consecutive_failures", "must be at least 1"));
                }
                if c.max_attempts < c.objects || c.max_attempts > 1000 {
                    bail!(bad(
                        "clutter.max_attempts",
                        format!("{} is outside clutter.objects..=1000 ({}..=1000)", c.max_attempts, c.objects)
                    ));
                }
            }
            (Protocol::Isolated | Protocol::Sampled, None) => {}
            (Protocol::Sampled, Some(_)) => bail!(bad("clutter", "only for protocol = \"clutter\"")),
        }
        match (self.protocol, &self.sampled) {
            (Protocol::Sampled, None) => bail!(bad("sampled", "missing (objects)")),
            (Protocol::Sampled, Some(s)) => {
                let smallest = self.sets.iter().filter_map(|s| cat.set(s)).map(|s| s.len()).min().unwrap_or(0);
                if s.objects == 0 || s.objects as usize > smallest {
                    bail!(bad("sampled.objects", format!("{} is outside 1..={smallest} (the sets' size)", s.objects)));
                }
            }
            (_, Some(_)) => bail!(bad("sampled", "only for protocol = \"sampled\"")),
            (_, None) => {}
        }
        Ok(())
    }

    /// A stable hash of what decides the results (everything but the timeouts): a database
    /// refuses to resume under another configuration.
    pub fn config_hash(&self) -> String {
        let mut e = self.clone();
        e.timeouts = Timeouts::default();
        let text = serde_json::to_string(&e).unwrap_or_default();
        // FNV-1a, 64 bit: stable across builds and platforms.
        let h = text.bytes().fold(0xcbf2_9ce4_8422_2325u64, |h, b| (h ^ b as u64).wrapping_mul(0x0100_0000_01b3));
        format!("{h:016x}")
    }

    /// The random-crop parameters sent with each proposal.
    pub fn crop(&self) -> Option<glint_shared::msg::CropPolicy> {
        let p = &self.policy;
        Some(glint_shared::msg::CropPolicy { side_m: p.crop_side_m?, threshold: p.threshold?, max_crops: p.max_crops? })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cfg() -> CellConfig {
        CellConfig::default()
    }

    fn load(name: &str) -> Experiment {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join(name);
        Experiment::load(&path, &cfg()).unwrap_or_else(|e| panic!("{name}: {e:#}"))
    }

    #[test]
    fn the_committed_experiment_files_parse_and_hold_the_papers_rules() {
        let iso = load("isolated.toml");
        assert_eq!(iso.protocol, Protocol::Isolated);
        assert_eq!(iso.trials, PAPER_TRIALS);
        assert_eq!(iso.policy.name, "argmax");
        let clutter = load("clutter.toml");
        let c = clutter.clutter.as_ref().expect("clutter section");
        assert_eq!(c.consecutive_failures, PAPER_CONSECUTIVE_FAILURES);
        assert_eq!(clutter.trials, PAPER_TRIALS);
        assert_eq!(clutter.policy.name, "random-crop");
        assert_eq!(clutter.policy.crop_side_m, Some(PAPER_CROP_SIDE_M));
        assert_eq!(clutter.policy.threshold, Some(PAPER_CROP_THRESHOLD));
        let nocrop = load("clutter-nocrop.toml");
        assert_eq!(nocrop.policy.name, "argmax");
        assert_eq!(nocrop.clutter, clutter.clutter, "the same clutter trials, only the policy differs");
        let light = load("lighting.toml");
        assert_eq!(light.lighting, ["standard", "bright", "extreme"]);
        assert_eq!(light.methods, ["rgbd-m"]);
        // Every table of the paper is covered.
        let tables: Vec<_> = [&iso, &clutter, &nocrop, &light].iter().map(|e| e.paper_table).collect();
        assert_eq!(tables, [PaperTable::I, PaperTable::II, PaperTable::III, PaperTable::Lighting]);
        for e in [&iso, &clutter, &nocrop] {
            assert_eq!(e.methods, glint_shared::method::Method::NAMES, "{}: every method", e.name);
        }
    }

    #[test]
    fn the_papers_constants_are_the_ones_named() {
        assert_eq!((PAPER_CONSECUTIVE_FAILURES, PAPER_TRIALS), (3, 5));
        assert_eq!((PAPER_CROP_SIDE_M, PAPER_CROP_THRESHOLD), (0.2, 0.4));
    }

    const SMALL: &str = r#"
name = "small"
protocol = "clutter"
methods = ["fc-gqcnn"]
sets = ["test-opaque"]
trials = 1
seed = 3
[policy]
name = "random-crop"
crop_side_m = 0.2
threshold = 0.4
max_crops = 50
[clutter]
objects = 3
consecutive_failures = 3
max_attempts = 6
"#;

    #[test]
    fn bad_files_are_refused_with_the_key_named() {
        assert!(Experiment::parse(SMALL, &cfg()).is_ok());
        let cases = [
            ("trials = 1", "trials = 0", "trials"),
            ("methods = [\"fc-gqcnn\"]", "methods = [\"depth\"]", "methods"),
            ("sets = [\"test-opaque\"]", "sets = [\"glass\"]", "sets"),
            ("threshold = 0.4", "threshold = 1.5", "policy.threshold"),
            ("crop_side_m = 0.2", "crop_side_m = 2.0", "policy.crop_side_m"),
            ("objects = 3", "objects = 40", "clutter.objects"),
            ("consecutive_failures = 3", "consecutive_failures = 0", "clutter.consecutive_failures"),
            ("max_attempts = 6", "max_attempts = 2", "clutter.max_attempts"),
            ("seed = 3", "seed = 3\nlighting = [\"disco\"]", "lighting"),
            ("seed = 3", "seed = 3\ncolour = 1", "colour"),
            ("name = \"random-crop\"", "name = \"greedy\"", "policy.name"),
        ];
        for (from, to, key) in cases {
            let text = SMALL.replacen(from, to, 1);
            let e = Experiment::parse(&text, &cfg()).expect_err(to);
            let msg = format!("{e:#}");
            assert!(msg.contains(key), "{to}: {msg}");
        }
    }

    #[test]
    fn the_hash_follows_what_decides_the_results_and_not_the_timeouts() {
        let a = Experiment::parse(SMALL, &cfg()).expect("small");
        let mut b = a.clone();
        b.timeouts.plan_s = 5.0;
        assert_eq!(a.config_hash(), b.config_hash());
        b.seed += 1;
        assert_ne!(a.config_hash(), b.config_hash());
    }
}
