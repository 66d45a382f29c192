//! The runner: hands an experiment's trials out to the live cells on the bus and drives
//! each attempt over Zenoh only (reset, capture, propose, plan, execute), recording every
//! attempt in the database in its own transaction.
//!
//! Resume: the trials' states are rebuilt from the recorded attempts, so a killed runner
//! started again continues where the database ends. Each attempt is a function of its
//! seed and the objects that remain, so the rows do not depend on which cell ran them,
//! how many cells there were, or how often the runner was stopped.
//!
//! A step that gets no answer in its time is an *incident*, not an outcome: it is
//! recorded in its own table, the worker waits for its cell's nodes to be alive again,
//! and runs the same attempt again. A cell that stays silent for `timeouts.cell_lost_s`
//! gives its trial back to the queue for another cell.

use std::collections::VecDeque;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use anyhow::{Context, bail};

use glint_shared::bus;
use glint_shared::catalogue::Catalogue;
use glint_shared::config::CellConfig;
use glint_shared::keys::{Keys, NodeName};
use glint_shared::msg::{AttemptRecord, Header, SCHEMA_VERSION};
use glint_shared::robot::Sawyer;

use super::attempt::{AttemptSpec, GraspSource, Incident, Outcome, SceneSource, attempt};
use super::protocol::{AttemptPlan, TrialKey, TrialState};
use super::spec::{Experiment, Protocol};
use super::store::{AttemptRow, RowGrasp, Store};
use crate::cell::SIM_NODES;
use crate::cell::client::CellClient;

type Queue = Arc<Mutex<VecDeque<(TrialKey, TrialState)>>>;

/// Incidents one attempt may have (on any cells) before the run stops with the last one's
/// reason: a node that stays alive but never answers in time must not loop for ever.
pub const MAX_INCIDENTS: usize = 5;

/// What a run did.
#[derive(Debug, Clone, Default)]
pub struct RunReport {
    pub attempts_recorded: usize,
    pub attempts_before: usize,
    pub trials: usize,
    pub cells_used: Vec<String>,
    pub incidents: usize,
}

/// The cells on the bus whose four nodes are all alive.
pub async fn live_cells(session: &zenoh::Session) -> anyhow::Result<Vec<String>> {
    let tokens = bus::live_tokens(session, Keys::alive_every_cell(), Duration::from_millis(500)).await?;
    let mut cells: Vec<String> = tokens.iter().filter_map(|k| k.split('/').nth(1).map(str::to_string)).collect();
    cells.dedup();
    Ok(cells
        .into_iter()
        .filter(|c| SIM_NODES.iter().all(|n| tokens.iter().any(|k| *k == format!("glint/{c}/alive/{}", n.as_str()))))
        .collect())
}

/// Rebuilds every trial's state from its recorded attempts, as the protocol made them:
/// `each` sees every row beside the plan it ran (its seed and objects). A row out of the
/// protocol's order is an error.
pub fn rebuild(
    e: &Experiment,
    rows: &[AttemptRow],
    mut each: impl FnMut(&AttemptRow, &AttemptPlan),
) -> anyhow::Result<Vec<(TrialKey, TrialState)>> {
    let cat = Catalogue::standard();
    let mut out = Vec::new();
    for key in super::protocol::trials(e) {
        let set: Vec<String> = cat
            .set(&key.set)
            .with_context(|| format!("unknown set {}", key.set))?
            .iter()
            .map(|o| o.name.clone())
            .collect();
        let mut state = TrialState::new(e, &key, &set);
        for r in rows.iter().filter(|r| r.key == key) {
            match state.next(key.trial) {
                Some(plan) if plan.index == r.attempt => each(r, &plan),
                _ => bail!("{key}: the database has attempt {} where {} comes next", r.attempt, state.attempts),
            }
            state.apply(&r.result());
        }
        out.push((key, state));
    }
    Ok(out)
}

/// Every unfinished trial's state, rebuilt from the database, in order; and how many
/// attempts it holds.
fn pending(e: &Experiment, store: &Store) -> anyhow::Result<(Vec<(TrialKey, TrialState)>, usize)> {
    let rows = store.attempts()?;
    let out = rebuild(e, &rows, |_, _| {})?.into_iter().filter(|(_, s)| s.stop().is_none()).collect();
    Ok((out, rows.len()))
}

/// Runs experiment `e` on every live cell reachable through `session`, recording into
/// `store` (shared: the caller reads the rows back). Returns when every trial has stopped.
pub async fn run(
    e: &Experiment,
    cfg: &CellConfig,
    session: zenoh::Session,
    store: Arc<Mutex<Store>>,
    progress: &indicatif::ProgressBar,
) -> anyhow::Result<RunReport> {
    let (todo, before) = {
        let s = store.lock().map_err(|_| anyhow::anyhow!("store poisoned"))?;
        pending(e, &s)?
    };
    let trials_left: u64 = todo.len() as u64;
    progress.set_length(super::protocol::trials(e).len() as u64);
    progress.set_position(super::protocol::trials(e).len() as u64 - trials_left);
    let mut report = RunReport { attempts_before: before, trials: todo.len(), ..Default::default() };
    let queue: Queue = Arc::new(Mutex::new(todo.into_iter().collect()));
    let mut workers: tokio::task::JoinSet<(String, anyhow::Result<usize>)> = tokio::task::JoinSet::new();
    let mut busy: Vec<String> = Vec::new();
    let mut last_live = Instant::now();
    // Per cell: the runner's side of the bus there (its stats) and its attempt topic.
    let mut announce: std::collections::HashMap<
        String,
        (glint_shared::telemetry::NodeBus, Arc<glint_shared::telemetry::Topic>),
    > = Default::default();
    let lost = Duration::from_secs_f64(e.timeouts.cell_lost_s);
    let robot = Arc::new(Sawyer::load()?);
    loop {
        let remaining = queue.lock().map(|q| q.len()).unwrap_or(0);
        if remaining == 0 && workers.is_empty() {
            break;
        }
        for cell in live_cells(&session).await? {
            if remaining > 0 && !busy.contains(&cell) {
                busy.push(cell.clone());
                if !report.cells_used.contains(&cell) {
                    report.cells_used.push(cell.clone());
                }
                let mut c = cfg.clone();
                c.cell.id = cell.clone();
                if !announce.contains_key(&cell) {
                    let keys = Keys::new(&cell);
                    let nb = glint_shared::telemetry::NodeBus::start(&session, &keys, NodeName::Runner).await?;
                    let topic = Arc::new(nb.topic(keys.attempts()).await?);
                    announce.insert(cell.clone(), (nb, topic));
                }
                let attempts = announce.get(&cell).map(|(_, t)| t.clone());
                let w = Worker {
                    attempts,
                    e: e.clone(),
                    client: CellClient::with_session(session.clone(), &c),
                    cell: cell.clone(),
                    queue: queue.clone(),
                    store: store.clone(),
                    lighting: c.lighting.clone(),
                    robot: robot.clone(),
                    min_tcp_m: c.planner.min_tcp_height_m,
                    progress: progress.clone(),
                };
                workers.spawn(async move { (cell, w.run().await) });
            }
        }
        if !busy.is_empty() {
            last_live = Instant::now();
        } else if last_live.elapsed() > lost {
            bail!(
                "no live cell for {:.0} s with {remaining} trials to go (what is recorded stays in the database)",
                lost.as_secs_f64()
            );
        }
        // Reap finished workers; a worker's error (the database, a bad reply) ends the run.
        while let Some(done) = workers.try_join_next() {
            let (cell, r) = done.context("a worker panicked")?;
            busy.retain(|c| c != &cell);
            report.attempts_recorded += r.with_context(|| format!("cell {cell}"))?;
        }
        tokio::time::sleep(Duration::from_millis(200)).await;
    }
    report.incidents = store.lock().map_err(|_| anyhow::anyhow!("store poisoned"))?.incidents()?.len();
    // The final counts, for a recorder whose last stats query would come after we left.
    for (nb, _) in announce.values() {
        if let Err(e) = nb.finish().await {
            tracing::warn!(error = %e, "final counts not published");
        }
    }
    Ok(report)
}

struct Worker {
    /// Where each finished attempt is announced (recorders flush on it).
    attempts: Option<Arc<glint_shared::telemetry::Topic>>,
    e: Experiment,
    client: CellClient,
    cell: String,
    queue: Queue,
    store: Arc<Mutex<Store>>,
    lighting: glint_shared::config::LightingConfig,
    robot: Arc<Sawyer>,
    min_tcp_m: f64,
    progress: indicatif::ProgressBar,
}

impl Worker {
    fn lock(&self) -> anyhow::Result<std::sync::MutexGuard<'_, Store>> {
        self.store.lock().map_err(|_| anyhow::anyhow!("store poisoned"))
    }

    /// Takes trials until the queue is empty (Ok) or the cell is lost (Ok, the trial
    /// given back); returns how many attempts it recorded.
    async fn run(mut self) -> anyhow::Result<usize> {
        let mut recorded = 0;
        loop {
            let next = self.queue.lock().map_err(|_| anyhow::anyhow!("queue poisoned"))?.pop_front();
            let Some((key, mut state)) = next else { return Ok(recorded) };
            while let Some(plan) = state.next(key.trial) {
                match self.attempt(&key, &plan).await? {
                    Ok(mut row) => {
                        let mut after = state.clone();
                        after.apply(&row.result());
                        row.stop = after.stop().map(|s| s.as_str());
                        self.lock()?.record(&row)?;
                        recorded += 1;
                        if let Some(t) = &self.attempts {
                            let rec = AttemptRecord {
                                schema: SCHEMA_VERSION,
                                header: Header::new(recorded as u64, "world"),
                                experiment: self.e.name.clone(),
                                method: key.method.clone(),
                                set: key.set.clone(),
                                lighting: key.lighting.clone(),
                                trial: key.trial,
                                attempt: row.attempt,
                                seed: row.seed,
                                success: row.success,
                                reason: row.reason.clone(),
                            };
                            let _ = t.put_async(&rec).await;
                        }
                        state = after;
                    }
                    Err(inc) => {
                        tracing::warn!(cell = %self.cell, step = inc.step.as_str(), "{key} attempt {}: {}", plan.index, inc.reason);
                        let n = {
                            let store = self.lock()?;
                            store.incident(&self.cell, &key, plan.index, inc.step.as_str(), &inc.reason)?;
                            store.incidents_of(&key, plan.index)?
                        };
                        if n >= MAX_INCIDENTS {
                            // A node that is alive but never answers in time would loop here.
                            bail!(
                                "{key} attempt {}: {n} incidents, the last at {} on cell {}: {} (what is recorded \
                                 stays; fix the cell or the timeouts and run the same command again)",
                                plan.index,
                                inc.step.as_str(),
                                self.cell,
                                inc.reason
                            );
                        }
                        if !self.wait_alive().await {
                            // Give the trial back (its recorded attempts stay) for another cell.
                            self.queue.lock().map_err(|_| anyhow::anyhow!("queue poisoned"))?.push_front((key, state));
                            return Ok(recorded);
                        }
                    }
                }
            }
            tracing::info!(
                cell = %self.cell,
                "{key}: {} of {} attempts held, {}",
                state.successes,
                state.attempts,
                state.stop().map(|s| s.as_str()).unwrap_or_default()
            );
            self.progress.inc(1);
        }
    }

    /// Waits until every node of the cell is alive again (true), or `cell_lost_s` passes.
    async fn wait_alive(&self) -> bool {
        let t0 = Instant::now();
        while t0.elapsed().as_secs_f64() < self.e.timeouts.cell_lost_s {
            if let Ok(live) = self.client.live_nodes().await
                && SIM_NODES.iter().all(|n| live.iter().any(|l| l == n.as_str()))
            {
                return true;
            }
            tokio::time::sleep(Duration::from_millis(250)).await;
        }
        false
    }

    /// One attempt through the engine, as its row. Outer `Err`: the run cannot go on (a
    /// node refused a well-formed request: the cell is misconfigured); inner `Err`: an
    /// incident.
    async fn attempt(&mut self, key: &TrialKey, plan: &AttemptPlan) -> anyhow::Result<Result<AttemptRow, Incident>> {
        let spec = AttemptSpec {
            seed: plan.seed,
            scene: SceneSource::Reset(plan.selection()),
            lighting: key.lighting.clone(),
            source: GraspSource::named(&key.method, &self.e.policy.name, self.e.crop()),
        };
        let min_tcp = self.min_tcp_m;
        let a = match attempt(&mut self.client, &spec, &self.e.timeouts, &self.lighting, &self.robot, min_tcp).await? {
            Ok(a) => a,
            Err(inc) => return Ok(Err(inc)),
        };
        let target = match self.e.protocol {
            Protocol::Isolated => plan.objects.first().cloned(),
            Protocol::Sampled => a.first_object.clone(),
            Protocol::Clutter => None,
        };
        Ok(Ok(AttemptRow {
            key: key.clone(),
            attempt: plan.index,
            seed: plan.seed,
            objects_present: a.objects_present(),
            target,
            grasp: a.grasp.as_ref().map(RowGrasp::from),
            predicted: a.predicted,
            crops: a.crops,
            success: a.outcome.success(),
            held_object: match &a.outcome {
                Outcome::Held { object } => object.clone(),
                _ => None,
            },
            reason: a.outcome.reason(),
            outside: a.outside,
            stop: None,
            sim_time_s: a.sim_time_s,
            shadow_grasp: a.shadow_grasp,
            cell: self.cell.clone(),
            steps: a.steps,
            wall_ms: a.wall_ms,
        }))
    }
}
