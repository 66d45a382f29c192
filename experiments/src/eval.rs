//! `glint eval isolated`: success per test category through the whole cell over Zenoh
//! (capture -> propose -> plan -> execute), each test object alone, several times.

use std::time::Duration;

use anyhow::Context;

use glint_shared::catalogue::Catalogue;
use glint_shared::config::CellConfig;
use glint_shared::msg::{GraspOutcome, ObjectSelection};

use crate::cell::{RunningCell, SIM_NODES};
use crate::client::CellClient;

#[derive(Debug, Clone)]
pub struct EvalOptions {
    pub method: String,
    pub policy: String,
    pub per_object: usize,
    pub seed: u64,
    pub scenario: String,
    pub sets: Vec<String>,
}

/// One attempt through the cell: capture, propose, plan, execute. `Ok(None)` when perception
/// found no grasp or the planner refused it (a failed attempt, with the reason printed).
pub async fn attempt(
    client: &mut CellClient,
    scenario: &str,
    method: &str,
    policy: &str,
    seed: u64,
    joints: [f64; 7],
) -> anyhow::Result<Result<GraspOutcome, String>> {
    let frame = client.capture(scenario, Some(seed)).await.context("capture")?;
    let p = client.propose(frame, method, policy, seed).await.context("propose")?;
    let Some(g) = p.grasp else { return Ok(Err(format!("no grasp: {}", p.reason))) };
    match client.plan(g, Some(joints)).await {
        Ok(plan) => Ok(Ok(client.execute(plan).await.context("execute")?)),
        Err(e) => Ok(Err(format!("not planned: {e}"))),
    }
}

pub async fn isolated(cfg: &CellConfig, o: &EvalOptions) -> anyhow::Result<bool> {
    let cell = RunningCell::start(cfg, &SIM_NODES).await?;
    cell.wait_ready(cfg, &SIM_NODES, Duration::from_secs(30)).await?;
    let mut client = CellClient::connect(cfg, Duration::from_secs(5)).await?;
    let cat = Catalogue::standard();
    let t0 = std::time::Instant::now();
    let mut rates = Vec::new();
    for set in &o.sets {
        let objects = cat.set(set).with_context(|| format!("unknown set {set}"))?;
        let (mut ok, mut n) = (0usize, 0usize);
        for (i, obj) in objects.iter().enumerate() {
            let mut line = String::new();
            for t in 0..o.per_object {
                let seed = o.seed + 1000 * i as u64 + t as u64;
                let scene = client
                    .reset(seed, ObjectSelection::Named { names: vec![obj.name.clone()] })
                    .await
                    .context("reset")?;
                let r = attempt(&mut client, &o.scenario, &o.method, &o.policy, seed, scene.joints_rad).await?;
                let good = matches!(&r, Ok(out) if out.held && out.invalid.is_none());
                ok += good as usize;
                n += 1;
                line.push(if good { '+' } else { '.' });
                if !good && std::env::var_os("GLINT_EVAL_VERBOSE").is_some() {
                    let why = match r {
                        Ok(out) => out.invalid.unwrap_or_else(|| "not held".into()),
                        Err(e) => e,
                    };
                    println!("    {} seed {seed}: {why}", obj.name);
                }
            }
            println!("  {:<28} {line}", obj.name);
        }
        let rate = ok as f64 / n.max(1) as f64;
        println!("{set:<18} {ok}/{n} = {rate:.3}");
        rates.push((set.clone(), rate, n));
    }
    cell.stop().await;
    let opaque = rates.iter().find(|r| r.0 == "test-opaque").map(|r| r.1);
    let pass = opaque.is_some_and(|r| r >= 0.85) && o.per_object >= 5;
    println!(
        "summary: {} success through the cell ({} policy, {} attempts per object, {:.0} s): {} (need opaque >= 0.85, >= 5 per object): {}",
        o.method,
        o.policy,
        o.per_object,
        t0.elapsed().as_secs_f64(),
        rates.iter().map(|r| format!("{} {:.3}", r.0.trim_start_matches("test-"), r.1)).collect::<Vec<_>>().join(", "),
        if pass { "PASS" } else { "FAIL" }
    );
    Ok(pass)
}
