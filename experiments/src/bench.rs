//! `glint bench`: the speed of a frame's stages and of each method's proposal on the bench
//! scene (`glint_shared::bench`: ten household objects and the arm, standard light),
//! medians over rounds, and beside them another `glint` binary's (a previous commit's
//! build) measured in the same run, round for round, so that a change's gain is a ratio
//! on one machine at one time, not a remembered number.
//!
//! Each process first runs one untimed round (thread pools, caches, page faults), then its
//! timed rounds. A stage's figure is wall time in milliseconds on all the cores the process
//! has: `frame` the whole RGB-D frame, a first one (nothing carried from a frame before),
//! and `frame.cpu` the CPU time the process spent on it over all its threads (the work a
//! frame is, whatever the cores: wall time on more cores is about this over their number,
//! as far as the frame's parallel share goes; on unix);
//! `frame.next` the same frame right after one of other objects (the bench scene mirrored)
//! under the same arm, as a cell's next capture is (what the cell and the arm alone decide
//! is carried over: `glint_camera::Render::carried_nodes`); `frame.ir` the depth side's photon trace and
//! per-pixel pass (a depth-only render less its matching); `frame.match` IR noise,
//! matching and depth; `frame.colour` the frame less the depth-only render;
//! `propose.<method>` one argmax proposal on the frame (height map, network, policy), and
//! inside it `propose.height_map` and `propose.colour_map` (the frame resampled to the grid)
//! and each network alone (`net.*`: the teacher over its 8 grasp heights, the students);
//! with `--attempts`, one isolated attempt over Zenoh per round (`attempt`, its wall time,
//! and its steps `attempt.reset` ... `attempt.execute`, the engine's own step times); with
//! `--training`, one Adam step of a student (`train.student_step`: 64 crops of 96 cells, 3
//! channels) and of the teacher (`train.teacher_step`: 64 crops of 32 cells) by this
//! project's trainer, and the same step by burn's autodiff beside it (`..._burn`).

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::time::Instant;

use anyhow::{Context, bail};
use clap::Args;

use glint_camera::Renderer;
use glint_perception::{Perception, Policy};
use glint_shared::config::CellConfig;
use glint_shared::msg::{RgbdFrame, SceneState};

#[derive(Debug, Args)]
pub struct BenchArgs {
    /// Timed rounds (each stage once per round).
    #[arg(long, default_value_t = 11)]
    pub rounds: usize,
    /// Another glint binary, e.g. a previous commit's build: one round of its own
    /// (`bench --rounds 1 --json`) runs after each of this binary's, and its medians are
    /// printed beside this one's with the ratio.
    #[arg(long)]
    pub against: Option<PathBuf>,
    /// Print the rounds as JSON on stdout instead of the table (what --against reads).
    #[arg(long)]
    pub json: bool,
    /// Also time one isolated attempt per round through a cell started in this process on a
    /// free loopback port (fc-gqcnn, one object of the opaque test set, the step times).
    #[arg(long)]
    pub attempts: bool,
    /// Also time one training step per round, ours and burn's side by side from the same
    /// weights on the same batch: a student's (64 crops of 96 cells, 3 channels) and the
    /// teacher's (64 crops of 32 cells, depth).
    #[arg(long)]
    pub training: bool,
    /// With --training, also time burn's step on this training device (`wgpu`: a build
    /// with `--features wgpu`; a step first, untimed, compiles the kernels). This binary's
    /// rows only: an --against binary is not asked for them.
    #[arg(long, default_value = "cpu")]
    pub device: glint_perception::device::TrainDevice,
}

/// The methods whose proposals are timed.
pub const METHODS: [&str; 3] = ["fc-gqcnn", "rgb-st", "rgbd-m"];

/// Stage name -> milliseconds, one round.
pub type Round = BTreeMap<String, f64>;

struct Bench {
    renderer: Renderer,
    scene: SceneState,
    /// The bench scene's objects mirrored across the workspace's long axis: other
    /// objects under the same arm, rendered before `frame.next`.
    other: SceneState,
    perception: Perception,
    frame: RgbdFrame,
    seeded: bool,
}

impl Bench {
    fn new(cfg: &CellConfig) -> anyhow::Result<Self> {
        let renderer = Renderer::new(cfg)?;
        let scene = glint_shared::bench::clutter_10(&renderer.robot);
        let frame = renderer.frame(&renderer.render(&scene, "standard", 1, None)?, "standard", 1, scene.seed, 0);
        // The shipped weights where they are found; else seeded ones (a proposal's cost does
        // not depend on the weights' values, only which grasp it picks).
        let (perception, seeded) = match crate::models::load_perception(cfg) {
            Ok(p) if p.rgb_st.is_some() && p.rgbd_st.is_some() => (p, false),
            _ => {
                use glint_perception::net::{GraspNet, Weights};
                let device = glint_perception::device();
                device.seed(1);
                let w = |c| Weights::from_net(&GraspNet::with_inputs(&device, c), 0.0, 0.05);
                let p = Perception::new(cfg, &w(1))?.with_students(Some(&w(3)), Some(&w(4)))?;
                (p, true)
            }
        };
        let mut other = scene.clone();
        for o in &mut other.objects {
            o.pose.position_m[1] = -o.pose.position_m[1];
        }
        Ok(Self { renderer, scene, other, perception, frame, seeded })
    }

    /// One training step each way on a fixed batch: ours, then burn's, from the same
    /// seeded weights.
    fn training_round(r: &mut Round, on: glint_perception::device::TrainDevice) -> anyhow::Result<()> {
        use glint_perception::backprop::Trainer;
        use glint_perception::net::{GraspNet, Weights};
        use glint_perception::reference::{burn_steps, examples, random_batch};
        let device = glint_perception::device();
        device.seed(1);
        for (name, channels, side) in [("student", 3, 96), ("teacher", 1, glint_perception::net::CROP)] {
            let w = Weights::from_net(&GraspNet::with_inputs(&device, channels), 0.0, 1.0);
            let data = random_batch(64, channels, side, 2);
            let batch = examples(&data);
            let mut trainer = Trainer::new(&w)?;
            let t = Instant::now();
            trainer.step(&batch, side, 1e-5)?;
            r.insert(format!("train.{name}_step"), t.elapsed().as_secs_f64() * 1e3);
            let t = Instant::now();
            burn_steps(&w, std::slice::from_ref(&batch), side, 1e-5, |_, _| {})?;
            r.insert(format!("train.{name}_step_burn"), t.elapsed().as_secs_f64() * 1e3);
            if on != glint_perception::device::TrainDevice::Cpu {
                let mut s = glint_perception::device::Stepper::new(on, &w)?;
                s.step(&batch, side, 1e-5)?;
                let t = Instant::now();
                s.step(&batch, side, 1e-5)?;
                r.insert(format!("train.{name}_step_{on}"), t.elapsed().as_secs_f64() * 1e3);
            }
        }
        Ok(())
    }

    fn round(&self) -> anyhow::Result<Round> {
        let mut r = Round::new();
        let ms = |t: Instant| t.elapsed().as_secs_f64() * 1e3;
        self.renderer.forget_carried();
        let (t, cpu) = (Instant::now(), cpu_ms());
        self.renderer.render(&self.scene, "standard", 1, None)?;
        let frame = ms(t);
        if let (Some(a), Some(b)) = (cpu, cpu_ms()) {
            r.insert("frame.cpu".into(), b - a);
        }
        self.renderer.render(&self.other, "standard", 2, None)?;
        let t = Instant::now();
        self.renderer.render(&self.scene, "standard", 1, None)?;
        r.insert("frame.next".into(), ms(t));
        let t = Instant::now();
        let depth = self.renderer.render_depth(&self.scene, 1)?;
        let depth_only = ms(t);
        r.insert("frame".into(), frame);
        r.insert("frame.ir".into(), depth_only - depth.timings[2] * 1e3);
        r.insert("frame.match".into(), depth.timings[2] * 1e3);
        r.insert("frame.colour".into(), frame - depth_only);
        for m in METHODS {
            let t = Instant::now();
            self.perception.propose(&self.frame, m, Policy::Argmax)?;
            r.insert(format!("propose.{m}"), ms(t));
        }
        // Inside a proposal: the resampling to the grid and each network alone.
        let p = &self.perception;
        let t = Instant::now();
        let hm = glint_perception::HeightMap::from_frame(&self.frame, &p.grid, None)?;
        r.insert("propose.height_map".into(), ms(t));
        let t = Instant::now();
        let colour = glint_perception::colour::ColourMap::from_frame(&self.frame, &p.grid)?;
        r.insert("propose.colour_map".into(), ms(t));
        let zs = glint_perception::policy::depth_bins(&hm, p.min_tcp_m);
        let t = Instant::now();
        p.teacher.score(&hm, &zs);
        r.insert("net.teacher_8_heights".into(), ms(t));
        for (name, s) in [("rgb_st", &p.rgb_st), ("rgbd_st", &p.rgbd_st)] {
            if let Some(s) = s {
                let t = Instant::now();
                s.score(&colour, Some(&hm))?;
                r.insert(format!("net.{name}"), ms(t));
            }
        }
        Ok(r)
    }
}

/// The CPU time this process has used so far, over all its threads, ms (None where the
/// platform has no process CPU clock).
fn cpu_ms() -> Option<f64> {
    #[cfg(unix)]
    {
        Some(clock_ms(rustix::time::ClockId::ProcessCPUTime))
    }
    #[cfg(not(unix))]
    {
        None
    }
}

/// A clock's reading, ms.
#[cfg(unix)]
fn clock_ms(id: rustix::time::ClockId) -> f64 {
    let t = rustix::time::clock_gettime(id);
    t.tv_sec as f64 * 1e3 + t.tv_nsec as f64 * 1e-6
}

/// The median of each stage over rounds.
pub fn medians(rounds: &[Round]) -> Round {
    let mut by: BTreeMap<String, Vec<f64>> = BTreeMap::new();
    for r in rounds {
        for (k, v) in r {
            by.entry(k.clone()).or_default().push(*v);
        }
    }
    by.into_iter()
        .map(|(k, mut v)| {
            v.sort_by(f64::total_cmp);
            let n = v.len();
            let m = if n % 2 == 1 { v[n / 2] } else { (v[n / 2 - 1] + v[n / 2]) / 2.0 };
            (k, m)
        })
        .collect()
}

/// One round of the other binary, in a process of its own.
fn other_round(bin: &PathBuf, config: Option<&PathBuf>, attempts: bool, training: bool) -> anyhow::Result<Vec<Round>> {
    let mut cmd = std::process::Command::new(bin);
    if let Some(c) = config {
        cmd.arg("--config").arg(c);
    }
    cmd.args(["bench", "--rounds", "1", "--json"]);
    if attempts {
        cmd.arg("--attempts");
    }
    if training {
        cmd.arg("--training");
    }
    let out = cmd.output().with_context(|| format!("{}", bin.display()))?;
    if !out.status.success() {
        bail!("{} bench failed: {}", bin.display(), String::from_utf8_lossy(&out.stderr).trim());
    }
    serde_json::from_slice(&out.stdout).with_context(|| format!("{} bench --json", bin.display()))
}

/// One attempt's stages through a running cell, ms.
async fn attempt_round(cell: &mut AttemptCell, round: usize) -> anyhow::Result<Round> {
    use crate::runner::attempt::{AttemptSpec, GraspSource, SceneSource, attempt};
    let spec = AttemptSpec {
        seed: 1 + round as u64,
        scene: SceneSource::Reset(glint_shared::msg::ObjectSelection::FromSet { set: "test-opaque".into(), count: 1 }),
        lighting: "standard".into(),
        source: GraspSource::named("fc-gqcnn", "argmax", None),
    };
    let t = crate::runner::spec::Timeouts::default();
    let at = attempt(&mut cell.client, &spec, &t, &cell.cfg.lighting, &cell.robot, cell.cfg.planner.min_tcp_height_m)
        .await?
        .map_err(|i| anyhow::anyhow!("attempt: {}: {}", i.step.as_str(), i.reason))?;
    let s = &at.steps;
    Ok(Round::from([
        ("attempt".to_string(), at.wall_ms),
        ("attempt.reset".to_string(), s.reset_ms),
        ("attempt.capture".to_string(), s.capture_ms),
        ("attempt.propose".to_string(), s.propose_ms),
        ("attempt.plan".to_string(), s.plan_ms),
        ("attempt.execute".to_string(), s.execute_ms),
    ]))
}

/// A cell in this process for the attempt stages, and its client.
struct AttemptCell {
    cell: crate::cell::RunningCell,
    client: crate::cell::client::CellClient,
    cfg: CellConfig,
    robot: glint_shared::robot::Sawyer,
}

impl AttemptCell {
    async fn start(cfg: &CellConfig) -> anyhow::Result<Self> {
        let mut cfg = cfg.clone();
        cfg.zenoh.router = format!("tcp/127.0.0.1:{}", crate::cell::free_loopback_port()?);
        let (cell, client) =
            crate::cell::RunningCell::start_ready(&cfg, &crate::cell::SIM_NODES, std::time::Duration::from_secs(30))
                .await?;
        Ok(Self { cell, client, robot: glint_shared::robot::Sawyer::load()?, cfg })
    }
}

/// `glint bench`.
pub async fn bench(cfg: &CellConfig, a: &BenchArgs, config: Option<&PathBuf>) -> anyhow::Result<bool> {
    if a.rounds == 0 {
        bail!("--rounds must be at least 1");
    }
    let b = Bench::new(cfg)?;
    b.round()?;
    let mut cell = match a.attempts {
        true => {
            let mut c = AttemptCell::start(cfg).await?;
            attempt_round(&mut c, 0).await?;
            Some(c)
        }
        false => None,
    };
    let (mut own, mut other) = (Vec::new(), Vec::new());
    for i in 0..a.rounds {
        let mut r = b.round()?;
        if let Some(c) = cell.as_mut() {
            r.extend(attempt_round(c, i + 1).await?);
        }
        if a.training {
            Bench::training_round(&mut r, a.device)?;
        }
        own.push(r);
        if let Some(bin) = &a.against {
            other.extend(other_round(bin, config, a.attempts, a.training)?);
            if !a.json {
                eprintln!("  round {} of {}", i + 1, a.rounds);
            }
        }
    }
    if let Some(c) = cell {
        c.cell.stop().await;
    }
    if a.json {
        println!("{}", serde_json::to_string(&own)?);
        return Ok(true);
    }
    let (threads, mine) = (rayon::current_num_threads(), medians(&own));
    println!(
        "bench scene: {} objects and the arm, standard light, {}x{}; {} weights; {threads} threads; {} rounds",
        b.scene.objects.len(),
        b.frame.intrinsics.width,
        b.frame.intrinsics.height,
        if b.seeded { "seeded (no shipped students found)" } else { "the shipped" },
        a.rounds
    );
    let theirs = (!other.is_empty()).then(|| medians(&other));
    match &a.against {
        Some(bin) => {
            println!("{:<24} {:>10} {:>10} {:>7}   (against {})", "stage", "ms", "against", "ratio", bin.display())
        }
        None => println!("{:<24} {:>10}", "stage", "ms"),
    }
    for (k, v) in &mine {
        match theirs.as_ref().and_then(|t| t.get(k)) {
            Some(o) => println!("{k:<24} {v:>10.1} {o:>10.1} {:>7.3}", v / o),
            None => println!("{k:<24} {v:>10.1}"),
        }
    }
    Ok(true)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The process CPU clock counts the work of every thread: two threads that each run
    /// until their own thread's CPU clock has moved 50 ms add at least 100 ms to it, however
    /// loaded the machine (a clock of the calling thread alone would add 50, wall time
    /// anything).
    #[cfg(unix)]
    #[test]
    fn the_cpu_clock_counts_every_threads_work() {
        let thread_ms = || clock_ms(rustix::time::ClockId::ThreadCPUTime);
        let spin = || {
            let (start, mut x) = (thread_ms(), 0u64);
            while thread_ms() - start < 50.0 {
                x = std::hint::black_box(x.wrapping_add(1));
            }
            x
        };
        let a = cpu_ms().expect("a process CPU clock");
        std::thread::scope(|s| {
            let h = s.spawn(spin);
            spin();
            h.join().expect("spinner");
        });
        let cpu = cpu_ms().expect("a process CPU clock") - a;
        assert!(cpu >= 100.0, "{cpu:.1} ms of CPU for two threads' 50 ms each");
    }

    #[test]
    fn a_stages_median_is_the_middle_round_or_the_mean_of_the_two_middle_ones() {
        let r = |v: f64| Round::from([("frame".to_string(), v)]);
        assert_eq!(medians(&[r(5.0), r(1.0), r(3.0)])["frame"], 3.0);
        assert_eq!(medians(&[r(5.0), r(1.0), r(3.0), r(4.0)])["frame"], 3.5);
    }
}
