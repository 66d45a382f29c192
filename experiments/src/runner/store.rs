//! The attempt records: one SQLite database per experiment run (WAL, one transaction per
//! attempt), so a killed runner resumes with nothing lost or recorded twice. Reports are
//! queries over it.

use std::path::Path;

use anyhow::{Context, bail};
use rusqlite::{Connection, OptionalExtension, params};

use super::attempt::StepTimes;
use super::protocol::{AttemptResult, TrialKey};
use super::spec::Experiment;

const SCHEMA: &str = "
CREATE TABLE IF NOT EXISTS experiment (
    name TEXT PRIMARY KEY,
    config_hash TEXT NOT NULL,
    config TEXT NOT NULL
);
CREATE TABLE IF NOT EXISTS attempts (
    method TEXT NOT NULL,
    object_set TEXT NOT NULL,
    lighting TEXT NOT NULL,
    trial INTEGER NOT NULL,
    attempt INTEGER NOT NULL,
    seed INTEGER NOT NULL,
    objects_present INTEGER NOT NULL,
    target TEXT,
    grasp_x_m REAL,
    grasp_y_m REAL,
    grasp_angle_rad REAL,
    grasp_z_m REAL,
    predicted REAL,
    crops INTEGER NOT NULL,
    success INTEGER NOT NULL,
    held_object TEXT,
    reason TEXT NOT NULL,
    outside TEXT NOT NULL,
    stop TEXT,
    sim_time_s REAL NOT NULL,
    shadow_grasp INTEGER NOT NULL,
    cell TEXT NOT NULL,
    reset_ms REAL NOT NULL,
    capture_ms REAL NOT NULL,
    propose_ms REAL NOT NULL,
    plan_ms REAL NOT NULL,
    execute_ms REAL NOT NULL,
    wall_ms REAL NOT NULL,
    PRIMARY KEY (method, object_set, lighting, trial, attempt)
);
CREATE TABLE IF NOT EXISTS recordings (
    dir TEXT PRIMARY KEY
);
CREATE TABLE IF NOT EXISTS incidents (
    id INTEGER PRIMARY KEY AUTOINCREMENT,
    cell TEXT NOT NULL,
    method TEXT NOT NULL,
    object_set TEXT NOT NULL,
    lighting TEXT NOT NULL,
    trial INTEGER NOT NULL,
    attempt INTEGER NOT NULL,
    step TEXT NOT NULL,
    reason TEXT NOT NULL
);
";

/// One attempt as recorded.
#[derive(Debug, Clone, PartialEq)]
pub struct AttemptRow {
    pub key: TrialKey,
    pub attempt: u32,
    pub seed: u64,
    pub objects_present: u32,
    /// Isolated: the object; clutter: none.
    pub target: Option<String>,
    /// The grasp, when there was one.
    pub grasp: Option<RowGrasp>,
    pub predicted: Option<f64>,
    pub crops: u32,
    pub success: bool,
    pub held_object: Option<String>,
    /// Why it failed (empty on success).
    pub reason: String,
    pub outside: Vec<String>,
    /// Set on the attempt that ended its trial.
    pub stop: Option<String>,
    pub sim_time_s: f64,
    /// The grasp centre lay in an object's shadow and on no object (see the runner).
    pub shadow_grasp: bool,
    pub cell: String,
    /// Wall time per step, and of the whole attempt.
    pub steps: StepTimes,
    pub wall_ms: f64,
}

/// A recorded grasp: centre, closing-axis angle, and the TCP height (`None`: a guarded
/// descent).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RowGrasp {
    pub x_m: f64,
    pub y_m: f64,
    pub angle_rad: f64,
    pub z_m: Option<f64>,
}

impl From<&glint_shared::msg::Grasp> for RowGrasp {
    fn from(g: &glint_shared::msg::Grasp) -> Self {
        Self { x_m: g.x_m, y_m: g.y_m, angle_rad: g.angle_rad, z_m: g.z_m }
    }
}

impl AttemptRow {
    /// A row of trial `key`'s attempt `attempt` with nothing else in it (no grasp, no
    /// object, no time): the fixture tests fill in what they are about.
    #[cfg(test)]
    pub fn bare(key: TrialKey, attempt: u32, success: bool) -> Self {
        Self {
            key,
            attempt,
            seed: 0,
            objects_present: 1,
            target: None,
            grasp: None,
            predicted: None,
            crops: 0,
            success,
            held_object: None,
            reason: String::new(),
            outside: vec![],
            stop: None,
            sim_time_s: 0.0,
            shadow_grasp: false,
            cell: String::new(),
            steps: StepTimes::default(),
            wall_ms: 0.0,
        }
    }

    /// The row without what depends on the machine rather than on the seeds: the cell that
    /// ran it and the wall times (to compare runs).
    pub fn outcome_only(&self) -> Self {
        Self { cell: String::new(), steps: StepTimes::default(), wall_ms: 0.0, ..self.clone() }
    }

    pub fn result(&self) -> AttemptResult {
        AttemptResult { success: self.success, held: self.held_object.clone(), outside: self.outside.clone() }
    }
}

#[derive(Debug)]
pub struct Store {
    conn: Connection,
}

impl Store {
    /// A database in memory, for commands that keep nothing (`glint run`, `glint experiment eval`).
    pub fn in_memory(e: &Experiment) -> anyhow::Result<Self> {
        let conn = Connection::open_in_memory().context("an in-memory database")?;
        conn.execute_batch(SCHEMA).context("database schema")?;
        conn.execute(
            "INSERT INTO experiment (name, config_hash, config) VALUES (?1, ?2, ?3)",
            params![e.name, e.config_hash(), serde_json::to_string(e)?],
        )?;
        Ok(Self { conn })
    }

    /// Opens (or creates) the database of experiment `e`. A database made by another
    /// experiment, or by this one under another configuration, is refused.
    pub fn open(path: &Path, e: &Experiment) -> anyhow::Result<Self> {
        if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
        }
        let conn = Connection::open(path).with_context(|| format!("cannot open database {}", path.display()))?;
        // WAL: a reader (a report) never blocks the runner; FULL: a commit is on disk.
        conn.pragma_update(None, "journal_mode", "WAL")?;
        conn.pragma_update(None, "synchronous", "FULL")?;
        conn.busy_timeout(std::time::Duration::from_secs(10))?;
        conn.execute_batch(SCHEMA).context("database schema")?;
        let hash = e.config_hash();
        let have: Option<(String, String)> = conn
            .query_row("SELECT name, config_hash FROM experiment", [], |r| Ok((r.get(0)?, r.get(1)?)))
            .optional()?;
        match have {
            None => {
                let config = serde_json::to_string(e)?;
                conn.execute(
                    "INSERT INTO experiment (name, config_hash, config) VALUES (?1, ?2, ?3)",
                    params![e.name, hash, config],
                )?;
            }
            Some((name, _)) if name != e.name => {
                bail!("database {} holds experiment {name:?}, not {:?}", path.display(), e.name)
            }
            Some((_, h)) if h != hash => bail!(
                "database {} was made with another configuration of {} (hash {h}, now {hash}): \
                 use a new database or restore the file",
                path.display(),
                e.name
            ),
            Some(_) => {}
        }
        Ok(Self { conn })
    }

    /// Opens an existing database to read (reports).
    pub fn open_read(path: &Path) -> anyhow::Result<(Self, Experiment)> {
        if !path.exists() {
            bail!("no database at {}", path.display());
        }
        let conn = Connection::open(path).with_context(|| format!("cannot open database {}", path.display()))?;
        let config: String = conn
            .query_row("SELECT config FROM experiment", [], |r| r.get(0))
            .with_context(|| format!("{} holds no experiment", path.display()))?;
        let e: Experiment = serde_json::from_str(&config).context("the experiment stored in the database")?;
        Ok((Self { conn }, e))
    }

    /// Records one attempt in its own transaction. A second record of the same attempt is
    /// an error (the primary key), never a duplicate row.
    pub fn record(&mut self, a: &AttemptRow) -> anyhow::Result<()> {
        let tx = self.conn.transaction()?;
        let g = a.grasp;
        tx.execute(
            "INSERT INTO attempts VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10, ?11, ?12, ?13, ?14, ?15, ?16, ?17,
             ?18, ?19, ?20, ?21, ?22, ?23, ?24, ?25, ?26, ?27, ?28)",
            params![
                a.key.method,
                a.key.set,
                a.key.lighting,
                a.key.trial,
                a.attempt,
                a.seed as i64,
                a.objects_present,
                a.target,
                g.map(|g| g.x_m),
                g.map(|g| g.y_m),
                g.map(|g| g.angle_rad),
                g.and_then(|g| g.z_m),
                a.predicted,
                a.crops,
                a.success,
                a.held_object,
                a.reason,
                serde_json::to_string(&a.outside)?,
                a.stop,
                a.sim_time_s,
                a.shadow_grasp,
                a.cell,
                a.steps.reset_ms,
                a.steps.capture_ms,
                a.steps.propose_ms,
                a.steps.plan_ms,
                a.steps.execute_ms,
                a.wall_ms,
            ],
        )
        .with_context(|| format!("recording {} attempt {}", a.key, a.attempt))?;
        tx.commit()?;
        Ok(())
    }

    /// Records a step that failed for want of a node (the attempt is run again).
    pub fn incident(&self, cell: &str, key: &TrialKey, attempt: u32, step: &str, reason: &str) -> anyhow::Result<()> {
        self.conn.execute(
            "INSERT INTO incidents (cell, method, object_set, lighting, trial, attempt, step, reason)
             VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8)",
            params![cell, key.method, key.set, key.lighting, key.trial, attempt, step, reason],
        )?;
        Ok(())
    }

    /// How many incidents one attempt has had (on any cell).
    pub fn incidents_of(&self, key: &TrialKey, attempt: u32) -> anyhow::Result<usize> {
        let n: i64 = self.conn.query_row(
            "SELECT count(*) FROM incidents WHERE method = ?1 AND object_set = ?2 AND lighting = ?3 AND trial = ?4
             AND attempt = ?5",
            params![key.method, key.set, key.lighting, key.trial, attempt],
            |r| r.get(0),
        )?;
        Ok(n as usize)
    }

    pub fn incidents(&self) -> anyhow::Result<Vec<(String, String, String)>> {
        let mut st = self.conn.prepare("SELECT cell, step, reason FROM incidents ORDER BY id")?;
        let rows = st.query_map([], |r| Ok((r.get(0)?, r.get(1)?, r.get(2)?)))?;
        Ok(rows.collect::<Result<_, _>>()?)
    }

    /// Notes that the run's messages are recorded (MCAP) into folder `dir` (made absolute),
    /// for the report's pictures.
    pub fn note_recording(&self, dir: &Path) -> anyhow::Result<()> {
        let dir = std::path::absolute(dir).with_context(|| format!("the recording folder {}", dir.display()))?;
        self.conn.execute("INSERT OR IGNORE INTO recordings (dir) VALUES (?1)", params![dir.to_string_lossy()])?;
        Ok(())
    }

    /// The folders the runs of this database were recorded into, in the order noted
    /// (none for a database of before they were noted).
    pub fn recordings(&self) -> anyhow::Result<Vec<std::path::PathBuf>> {
        let has = self.conn.query_row(
            "SELECT count(*) FROM sqlite_master WHERE type = 'table' AND name = 'recordings'",
            [],
            |r| r.get::<_, i64>(0),
        )?;
        if has == 0 {
            return Ok(Vec::new());
        }
        let mut st = self.conn.prepare("SELECT dir FROM recordings ORDER BY rowid")?;
        let rows = st.query_map([], |r| r.get::<_, String>(0))?;
        Ok(rows.map(|r| r.map(std::path::PathBuf::from)).collect::<Result<_, _>>()?)
    }

    /// How many attempts are recorded.
    pub fn count(&self) -> anyhow::Result<usize> {
        Ok(self.conn.query_row("SELECT count(*) FROM attempts", [], |r| r.get::<_, i64>(0))? as usize)
    }

    /// Every recorded attempt, in trial and attempt order.
    pub fn attempts(&self) -> anyhow::Result<Vec<AttemptRow>> {
        let mut st = self.conn.prepare(
            "SELECT method, object_set, lighting, trial, attempt, seed, objects_present, target, grasp_x_m, grasp_y_m,
                    grasp_angle_rad, grasp_z_m, predicted, crops, success, held_object, reason, outside, stop,
                    sim_time_s, shadow_grasp, cell, reset_ms, capture_ms, propose_ms, plan_ms, execute_ms, wall_ms
             FROM attempts ORDER BY method, object_set, lighting, trial, attempt",
        )?;
        let rows = st.query_map([], |r| {
            let x: Option<f64> = r.get(8)?;
            let outside: String = r.get(17)?;
            Ok(AttemptRow {
                key: TrialKey { method: r.get(0)?, set: r.get(1)?, lighting: r.get(2)?, trial: r.get(3)? },
                attempt: r.get(4)?,
                seed: r.get::<_, i64>(5)? as u64,
                objects_present: r.get(6)?,
                target: r.get(7)?,
                grasp: x
                    .map(|x_m| -> rusqlite::Result<_> {
                        Ok(RowGrasp { x_m, y_m: r.get(9)?, angle_rad: r.get(10)?, z_m: r.get(11)? })
                    })
                    .transpose()?,
                predicted: r.get(12)?,
                crops: r.get(13)?,
                success: r.get(14)?,
                held_object: r.get(15)?,
                reason: r.get(16)?,
                outside: serde_json::from_str(&outside).unwrap_or_default(),
                stop: r.get(18)?,
                sim_time_s: r.get(19)?,
                shadow_grasp: r.get(20)?,
                cell: r.get(21)?,
                steps: StepTimes {
                    reset_ms: r.get(22)?,
                    capture_ms: r.get(23)?,
                    propose_ms: r.get(24)?,
                    plan_ms: r.get(25)?,
                    execute_ms: r.get(26)?,
                },
                wall_ms: r.get(27)?,
            })
        })?;
        Ok(rows.collect::<Result<_, _>>()?)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn experiment() -> Experiment {
        let text = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/isolated.toml")).expect("file");
        Experiment::parse(&text, &glint_shared::config::CellConfig::default()).expect("parses")
    }

    fn row(trial: u32, attempt: u32) -> AttemptRow {
        AttemptRow {
            key: TrialKey { method: "rgb-st".into(), set: "test-opaque".into(), lighting: "standard".into(), trial },
            attempt,
            seed: u64::MAX - 3,
            objects_present: 1,
            target: Some("mug".into()),
            grasp: Some(RowGrasp { x_m: 0.1, y_m: -0.2, angle_rad: 0.3, z_m: None }),
            predicted: Some(0.8),
            crops: 0,
            success: true,
            held_object: Some("mug".into()),
            reason: String::new(),
            outside: vec!["cup".into()],
            stop: None,
            sim_time_s: 3.5,
            shadow_grasp: false,
            cell: "cell0".into(),
            steps: StepTimes { reset_ms: 1.0, capture_ms: 2.0, propose_ms: 3.0, plan_ms: 4.0, execute_ms: 5.0 },
            wall_ms: 15.0,
        }
    }

    #[test]
    fn attempts_are_stored_once_read_back_whole_and_a_database_knows_its_experiment() {
        let dir = std::env::temp_dir().join(format!("glint-store-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let path = dir.join("x.sqlite");
        let e = experiment();
        {
            let mut s = Store::open(&path, &e).expect("open");
            s.record(&row(0, 0)).expect("first");
            s.record(&row(0, 1)).expect("second");
            let e2 = s.record(&row(0, 1)).expect_err("the same attempt twice");
            assert!(format!("{e2:#}").contains("attempt 1"), "{e2:#}");
        }
        let s = Store::open(&path, &e).expect("reopen");
        let rows = s.attempts().expect("rows");
        assert_eq!(rows, vec![row(0, 0), row(0, 1)]);
        let mut other = e.clone();
        other.seed += 1;
        let err = Store::open(&path, &other).expect_err("another configuration");
        assert!(format!("{err:#}").contains("another configuration"), "{err:#}");
        let mut renamed = e.clone();
        renamed.name = "clutter".into();
        assert!(Store::open(&path, &renamed).is_err());
        let (_, back) = Store::open_read(&path).expect("read");
        assert_eq!(back, e);
        // The recording folders of the runs, absolute, each once.
        s.note_recording(Path::new("rec")).expect("note");
        s.note_recording(&dir.join("other")).expect("note");
        s.note_recording(Path::new("rec")).expect("again");
        let cwd = std::env::current_dir().expect("cwd");
        assert_eq!(s.recordings().expect("recordings"), vec![cwd.join("rec"), dir.join("other")]);
        let _ = std::fs::remove_dir_all(&dir);
    }
}
