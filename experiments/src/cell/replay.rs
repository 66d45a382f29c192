//! `glint replay FILE`: a recording back onto the bus, or (`--check`) perception and
//! planning re-run on the recorded requests with the replies compared bit for bit.
//!
//! The raw channels of a recording (message encoding `cbor`) are read in file order; a
//! file whose recorder was killed ends at its last flush, and is read up to there. A
//! message belongs to the trial of the next `runner/attempt` record of its cell (an
//! attempt's messages all precede its record), which is how `--trial` selects.
//!
//! What "bit for bit" compares: the reply's encoded bytes after clearing what is the
//! wall clock, not the computation: every message header's time stamp and sequence number
//! and the plan's `planning_ms`. Everything else (the grasp, its pixel and probability,
//! the score map, every joint of every trajectory point) must be equal to the bit.

use std::collections::{BTreeMap, HashMap};
use std::path::PathBuf;
use std::time::{Duration, Instant};

use anyhow::Context;
use clap::Args;

use glint_recorder::read::{Reader, Recorded};
use glint_recorder::topics::{Kind, classify};
use glint_shared::codec::{decode, encode};
use glint_shared::config::CellConfig;
use glint_shared::msg::{ArmPlan, AttemptRecord, Header, PlanRequest, Proposal, ProposeRequest, QueryTrace};

use super::differ::{how_proposals_differ, same_grasp};

#[derive(Debug, Args)]
pub struct ReplayArgs {
    /// MCAP files written by `glint record`: one, or the files of one recording in order
    /// (`glint-000.mcap glint-001.mcap ...`, rolled by size), read as one; a folder stands
    /// for its `.mcap` files in name order.
    #[arg(required = true, num_args = 1..)]
    pub files: Vec<PathBuf>,
    /// Only this trial (the runner's trial number; with several methods or sets in the
    /// file, every trial of that number).
    #[arg(long)]
    pub trial: Option<u32>,
    /// Re-run perception and planning on the recorded requests and compare the replies
    /// bit for bit instead of republishing.
    #[arg(long)]
    pub check: bool,
    /// Republish as fast as possible instead of with the recorded timing.
    #[arg(long)]
    pub fast: bool,
    /// Republish onto this cell's keys (default: the cells recorded).
    #[arg(long)]
    pub to_cell: Option<String>,
}

/// A message's cell and, for an attempt record, its trial.
fn mark(m: &Recorded) -> (Option<String>, Option<u32>) {
    let Some(t) = classify(&m.key) else { return (None, None) };
    let trial = (t.kind == Kind::Attempt).then(|| decode::<AttemptRecord>(&m.data).ok().map(|a| a.trial)).flatten();
    (Some(t.cell.to_string()), trial)
}

/// The trial of every message from the marks of all of them, last to first.
fn trials_from(marks: &[(Option<String>, Option<u32>)]) -> Vec<Option<u32>> {
    let mut out = vec![None; marks.len()];
    let mut next: HashMap<&str, u32> = HashMap::new();
    for (i, (cell, trial)) in marks.iter().enumerate().rev() {
        let Some(cell) = cell else { continue };
        if let Some(t) = trial {
            next.insert(cell, *t);
        }
        out[i] = next.get(cell.as_str()).copied();
    }
    out
}

/// The trial of every message: that of the next attempt record of its cell (`None` after
/// the last record, or for keys outside any cell).
pub fn trials_of(msgs: &[Recorded]) -> Vec<Option<u32>> {
    trials_from(&msgs.iter().map(mark).collect::<Vec<_>>())
}

/// [`trials_of`] for the files of a recording, streamed (no frame's pixels decoded), and
/// why the last was cut (a killed recorder's), if it was.
pub fn trials_in(files: &[PathBuf]) -> anyhow::Result<(Vec<Option<u32>>, Option<String>)> {
    let mut marks = Vec::new();
    let mut cut = None;
    for f in files {
        anyhow::ensure!(cut.is_none(), "{} follows a file that ends early", f.display());
        let mut r = Reader::open(f)?.as_stored();
        for m in r.by_ref() {
            marks.push(mark(&m?));
        }
        cut = r.cut.map(|why| format!("{}: {why}", f.display()));
    }
    Ok((trials_from(&marks), cut))
}

/// The files of a recording from paths given: a file as it is, a folder as its `.mcap`
/// files in name order (the recorder numbers them in order: `glint-000.mcap`, ...).
pub fn mcap_files(paths: &[PathBuf]) -> anyhow::Result<Vec<PathBuf>> {
    let mut out = Vec::new();
    for p in paths {
        if p.is_dir() {
            let mut in_dir: Vec<PathBuf> = std::fs::read_dir(p)
                .with_context(|| format!("cannot read the folder {}", p.display()))?
                .filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|f| f.extension().is_some_and(|x| x == "mcap"))
                .collect();
            anyhow::ensure!(!in_dir.is_empty(), "the folder {} holds no .mcap file", p.display());
            in_dir.sort();
            out.extend(in_dir);
        } else {
            anyhow::ensure!(p.is_file(), "no recording at {}", p.display());
            out.push(p.clone());
        }
    }
    Ok(out)
}

/// The raw messages of the files of a recording, one after another, streamed.
pub fn messages(files: Vec<PathBuf>) -> impl Iterator<Item = Result<Recorded, glint_recorder::RecorderError>> {
    files.into_iter().flat_map(|f| match Reader::open(&f) {
        Ok(r) => Box::new(r) as Box<dyn Iterator<Item = _> + Send>,
        Err(e) => Box::new(std::iter::once(Err(e))),
    })
}

/// What a re-run is compared on: the reply without its wall-clock fields.
fn comparable_proposal(mut p: Proposal) -> anyhow::Result<Vec<u8>> {
    p.header = Header::default();
    Ok(encode(&p)?)
}

fn comparable_plan(mut p: ArmPlan) -> anyhow::Result<Vec<u8>> {
    p.header = Header::default();
    p.planning_ms = 0.0;
    Ok(encode(&p)?)
}

/// The result of `--check`.
#[derive(Debug, Default, Clone)]
pub struct CheckReport {
    pub proposals_same: usize,
    /// Proposals that differ in their bits but choose the same grasp (or the same "none").
    pub same_grasp: usize,
    pub plans_same: usize,
    /// Replies that differ (or failed now and not then, or the other way): what and why.
    pub differ: Vec<String>,
}

/// Re-runs every recorded `perception/propose` and `planner/plan` query (of `trial`, if
/// given) and compares the replies.
pub fn check(cfg: &CellConfig, msgs: &[Recorded], trial: Option<u32>) -> anyhow::Result<CheckReport> {
    check_stream(cfg, msgs.iter().cloned().map(Ok), &trials_of(msgs), trial)
}

/// [`check`] on messages as they are read, with the trial of each (`trials`, in order).
pub fn check_stream(
    cfg: &CellConfig,
    msgs: impl Iterator<Item = Result<Recorded, glint_recorder::RecorderError>>,
    trials: &[Option<u32>],
    trial: Option<u32>,
) -> anyhow::Result<CheckReport> {
    let mut perception = None;
    let mut planners: HashMap<String, glint_planner::Planner> = HashMap::new();
    let mut r = CheckReport::default();
    for (m, t) in msgs.zip(trials) {
        let m = m?;
        let Some(topic) = classify(&m.key) else { continue };
        if topic.kind != Kind::Trace || (trial.is_some() && *t != trial) {
            continue;
        }
        let trace =
            decode::<QueryTrace>(&m.data).with_context(|| format!("{}: a trace that does not decode", m.key))?;
        let what = format!("{} at {} ns", trace.key, m.log_time_ns);
        match topic.detail {
            "perception/propose" => {
                let req = decode::<ProposeRequest>(&trace.request)?;
                let p = match &mut perception {
                    Some(p) => p,
                    None => perception.insert(crate::models::load_perception(cfg)?),
                };
                let now = glint_perception::node::answer(p, &req, 0);
                match (now, trace.error) {
                    (Ok(now), None) => {
                        let then = decode::<Proposal>(&trace.reply)?;
                        let same_grasp = same_grasp(&now, &then);
                        let how = how_proposals_differ(&now, &then);
                        if comparable_proposal(now)? == comparable_proposal(then)? {
                            r.proposals_same += 1;
                        } else {
                            r.same_grasp += usize::from(same_grasp);
                            r.differ.push(format!("{what}: {} {} seed {}: {how}", req.method, req.policy, req.seed));
                        }
                    }
                    (Err((k, _)), Some(e)) if k == e.kind => r.proposals_same += 1,
                    (now, then) => {
                        r.differ.push(format!("{what}: now {:?}, recorded {:?}", now.err(), then.map(|e| e.message)))
                    }
                }
            }
            "planner/plan" => {
                let req = decode::<PlanRequest>(&trace.request)?;
                let planner = match planners.get_mut(topic.cell) {
                    Some(p) => p,
                    None => planners.entry(topic.cell.to_string()).or_insert(glint_planner::Planner::new(cfg)?),
                };
                match (planner.plan(&req.grasp, req.start_rad), trace.error) {
                    (Ok(now), None) => {
                        if comparable_plan(now)? == comparable_plan(decode::<ArmPlan>(&trace.reply)?)? {
                            r.plans_same += 1;
                        } else {
                            r.differ.push(format!("{what}: another plan for grasp {:?}", req.grasp));
                        }
                    }
                    (Err(e), Some(then)) if e.kind() == then.kind => r.plans_same += 1,
                    (now, then) => r.differ.push(format!(
                        "{what}: now {}, recorded {:?}",
                        now.map(|_| "a plan".to_string()).unwrap_or_else(|e| e.to_string()),
                        then.map(|e| e.message)
                    )),
                }
            }
            _ => {}
        }
    }
    Ok(r)
}

/// Republishes the messages (of `trial`, if given) with their recorded spacing (or as
/// fast as possible), onto their own keys or those of `to_cell`.
pub async fn republish(
    cfg: &CellConfig,
    msgs: impl Iterator<Item = Result<Recorded, glint_recorder::RecorderError>>,
    trials: &[Option<u32>],
    trial: Option<u32>,
    fast: bool,
    to_cell: Option<&str>,
) -> anyhow::Result<BTreeMap<String, u64>> {
    let session = glint_shared::bus::open_client(&cfg.zenoh, crate::cell::CONNECT_WAIT).await.context("replay")?;
    let mut publishers: HashMap<String, zenoh::pubsub::Publisher<'static>> = HashMap::new();
    let mut sent = BTreeMap::new();
    let (t0, mut first) = (Instant::now(), None);
    for (m, t) in msgs.zip(trials) {
        let m = m?;
        if trial.is_some() && *t != trial {
            continue;
        }
        let key = match (to_cell, classify(&m.key)) {
            (Some(c), Some(topic)) => m.key.replacen(&format!("glint/{}/", topic.cell), &format!("glint/{c}/"), 1),
            _ => m.key.clone(),
        };
        if !fast {
            let start = *first.get_or_insert(m.log_time_ns);
            let due = Duration::from_nanos(m.log_time_ns.saturating_sub(start));
            if let Some(wait) = due.checked_sub(t0.elapsed()) {
                tokio::time::sleep(wait).await;
            }
        }
        if !publishers.contains_key(&key) {
            let p = session
                .declare_publisher(key.clone())
                .congestion_control(zenoh::qos::CongestionControl::Block)
                .await
                .map_err(|e| anyhow::anyhow!("{key}: {e}"))?;
            publishers.insert(key.clone(), p);
        }
        if let Some(p) = publishers.get(&key) {
            p.put(m.data.clone()).await.map_err(|e| anyhow::anyhow!("{key}: {e}"))?;
            *sent.entry(key).or_default() += 1;
        }
    }
    let _ = session.close().await;
    Ok(sent)
}

/// `glint replay`.
pub async fn replay(cfg: &CellConfig, a: &ReplayArgs) -> anyhow::Result<bool> {
    let a = &ReplayArgs { files: mcap_files(&a.files)?, to_cell: a.to_cell.clone(), ..*a };
    // Two passes over the file, each streamed: the trial of every message (it is that of
    // a later record), then the messages themselves.
    let (trials, cut) = trials_in(&a.files)?;
    let name = a.files.iter().map(|f| f.display().to_string()).collect::<Vec<_>>().join(" ");
    if let Some(why) = &cut {
        println!("{name}: read up to its last flush ({} messages; then: {why})", trials.len());
    }
    if a.check {
        let (c, files, trial) = (cfg.clone(), a.files.clone(), a.trial);
        let r = tokio::task::spawn_blocking(move || -> anyhow::Result<CheckReport> {
            check_stream(&c, messages(files), &trials, trial)
        })
        .await??;
        for d in &r.differ {
            println!("DIFFERS {d}");
        }
        println!(
            "summary: {} replies re-run the same bit for bit ({} proposals, {} plans), {} differ",
            r.proposals_same + r.plans_same,
            r.proposals_same,
            r.plans_same,
            r.differ.len()
        );
        if r.same_grasp > 0 {
            println!("  of those that differ, {} proposals choose the same grasp as recorded", r.same_grasp);
        }
        anyhow::ensure!(
            r.proposals_same + r.plans_same + r.differ.len() > 0,
            "no propose or plan query recorded in {}",
            name
        );
        return Ok(r.differ.is_empty());
    }
    let sent = republish(cfg, messages(a.files.clone()), &trials, a.trial, a.fast, a.to_cell.as_deref()).await?;
    for (k, n) in &sent {
        println!("{n:>6}  {k}");
    }
    println!("summary: {} messages republished on {} keys", sent.values().sum::<u64>(), sent.len());
    Ok(!sent.is_empty())
}

#[cfg(test)]
mod tests {
    use super::*;
    use glint_recorder::sink::Sink;
    use glint_shared::keys::Keys;
    use glint_shared::msg::{Intrinsics, RgbdFrame, SCHEMA_VERSION};

    #[test]
    fn the_files_of_a_rolled_recording_read_as_one() {
        let dir = std::env::temp_dir().join(format!("glint-replay-rolled-{}", std::process::id()));
        // A file rolls past 1 MiB of payload: each 640 x 480 frame (2.1 MB) ends one.
        let mut sink = Sink::new(&dir, "r", 1, &CellConfig::default()).expect("sink");
        let key = Keys::new("c").frames();
        let sent: Vec<Vec<u8>> = (0..3u64)
            .map(|seq| {
                let f = RgbdFrame {
                    schema: SCHEMA_VERSION,
                    header: Header { seq, stamp_ns: 1, frame_id: "camera_optical".into() },
                    intrinsics: Intrinsics { width: 640, height: 480, fx: 570.0, fy: 570.0, cx: 320.0, cy: 240.0 },
                    camera_pose: Default::default(),
                    rgb: (0..640 * 480 * 3).map(|i| (i as u64 * 7 + seq) as u8).collect(),
                    depth_m: (0..640 * 480).flat_map(|i| (0.6 + i as f32 * 1e-6).to_le_bytes()).collect(),
                    scenario: "standard".into(),
                    seed: seq,
                    scene_seed: 1,
                    lux: 500.0,
                };
                encode(&f).expect("frame")
            })
            .collect();
        for (i, bytes) in sent.iter().enumerate() {
            sink.write(&key, bytes, 10 + i as u64).expect("write");
        }
        sink.close(&Default::default()).expect("close");
        let files = sink.files().to_vec();
        assert_eq!(files.len(), 3, "{files:?}");
        let (trials, cut) = trials_in(&files).expect("trials");
        assert_eq!((trials.len(), cut), (3, None));
        let back: Vec<Vec<u8>> = messages(files.clone()).map(|m| m.expect("message").data).collect();
        assert_eq!(back, sent, "every frame back, bit for bit, in order");
        // A missing file is named.
        let e = messages(vec![dir.join("none.mcap")]).next().expect("one").expect_err("missing");
        assert!(e.to_string().contains("none.mcap"), "{e}");
        let _ = std::fs::remove_dir_all(&dir);
    }
}
