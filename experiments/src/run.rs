//! `glint run`: the newcomer's main job. Starts a whole simulated cell in this process
//! (router, camera, perception, planner and arm, each on its own loopback Zenoh session),
//! then acts as the experiment runner over Zenoh: for each trial it resets the scene with
//! seeded objects, and either captures a frame and asks perception for a grasp
//! (`--method fc-gqcnn`, the default) or takes the ground-truth grasp from the published
//! scene (`--method truth`), asks the planner for a plan and the arm to execute it, and
//! prints the outcome and a per-set summary.

use std::time::Duration;

use anyhow::Context;

use glint_shared::config::CellConfig;
use glint_shared::grasp_truth::truth_grasps;
use glint_shared::msg::ObjectSelection;

use crate::cell::{RunningCell, SIM_NODES};
use crate::client::CellClient;

#[derive(Debug, Clone)]
pub struct RunOptions {
    pub method: String,
    pub attempts: usize,
    pub set: String,
    pub objects: u32,
    pub seed: u64,
    /// Also record every message into this folder (MCAP).
    pub record: Option<std::path::PathBuf>,
}

/// Returns false when the recording (with `record`) lacks messages the nodes published.
pub async fn run(cfg: &CellConfig, opts: &RunOptions) -> anyhow::Result<bool> {
    let mut cell = RunningCell::start(cfg, &SIM_NODES).await?;
    cell.wait_ready(cfg, &SIM_NODES, Duration::from_secs(20)).await?;
    let recorder = match &opts.record {
        Some(dir) => Some(crate::record::Background::start(cfg, dir, false).await?),
        None => None,
    };
    let mut client = CellClient::connect(cfg, Duration::from_secs(5)).await?;
    println!("cell {} up on {}: nodes {:?}", cfg.cell.id, cfg.zenoh.router, client.live_nodes().await?);
    let max_w = glint_shared::robot::Sawyer::load()?.open_gap_m() - 0.004;
    let (mut held, mut tried) = (0usize, 0usize);
    let t0 = std::time::Instant::now();
    for i in 0..opts.attempts {
        let seed = opts.seed + i as u64;
        let scene = client
            .reset(seed, ObjectSelection::FromSet { set: opts.set.clone(), count: opts.objects })
            .await
            .with_context(|| format!("reset seed {seed}"))?;
        let Some(target) = scene.objects.iter().find(|o| o.in_workspace) else {
            println!("trial {i:>3} seed {seed}: no object left in the workspace");
            continue;
        };
        let mut outcome = None;
        let mut refusal = String::from("no width of the object fits the gripper");
        if opts.method == "truth" {
            for c in truth_grasps(target, max_w, cfg.planner.min_tcp_height_m).into_iter().take(8) {
                match client.plan(c.grasp.clone(), Some(scene.joints_rad)).await {
                    Ok(plan) => {
                        outcome = Some(client.execute(plan).await.context("execute")?);
                        break;
                    }
                    Err(e) => refusal = e.to_string(),
                }
            }
        } else {
            match crate::eval::attempt(&mut client, "standard", &opts.method, "argmax", seed, scene.joints_rad).await?.1
            {
                Ok(o) => outcome = Some(o),
                Err(why) => refusal = why,
            }
        }
        tried += 1;
        match outcome {
            Some(o) => {
                let ok = o.held && o.invalid.is_none();
                held += ok as usize;
                println!(
                    "trial {i:>3} seed {seed}: {:<28} {} (sim {:.2} s, {:.0} ms wall)",
                    target.spec.name,
                    if ok {
                        "held and removed".to_string()
                    } else {
                        o.invalid.clone().unwrap_or_else(|| "not held".into())
                    },
                    o.sim_time_s,
                    o.wall_ms
                );
            }
            None => println!("trial {i:>3} seed {seed}: {:<28} not planned: {refusal}", target.spec.name),
        }
    }
    let secs = t0.elapsed().as_secs_f64();
    println!(
        "summary: {held}/{tried} {} grasps held on set {} ({:.1}%), {:.2} s per attempt over Zenoh",
        opts.method,
        opts.set,
        100.0 * held as f64 / tried.max(1) as f64,
        secs / tried.max(1) as f64
    );
    let complete = match recorder {
        Some(r) => r.finish().await?,
        None => true,
    };
    cell.stop().await;
    Ok(complete)
}
