//! `glint data pairs` (paired RGB-D images of opaque clutter, captured over Zenoh from
//! a running cell, filtered, labelled by the teacher) and `glint train rgb-st|rgbd-st`.

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use anyhow::Context;

use glint_perception::heightmap::HeightMap;
use glint_perception::net::arch_of;
use glint_perception::pairs::{PairImage, PairSet, object_validity};
use glint_perception::policy::Teacher;
use glint_perception::student::{StudentConfig, train_student};
use glint_shared::config::CellConfig;
use glint_shared::keys::NodeName;
use glint_shared::msg::ObjectSelection;
use glint_shared::paths::resolve;
use glint_shared::rng::Rng;

use crate::cell::RunningCell;
use crate::cell::client::CellClient;
use crate::models::{cell_grid, load_weights};

/// Depth validity over the object regions below which an image is dropped (D -> D'):
/// set from opaque frames only (see `docs/students.md`).
pub const MIN_VALIDITY: f32 = 0.75;
/// Objects per training scene: 1 to 8, drawn per scene.
pub const MAX_OBJECTS: u64 = 8;

#[derive(Debug, Clone)]
pub struct PairArgs {
    pub out: PathBuf,
    pub train: usize,
    pub val: usize,
    pub seed: u64,
    /// Frames of clutter from each test set captured only to check the filter.
    pub check: usize,
}

/// One captured scene: its validity and, when kept, the labelled image.
struct Captured {
    validity: f32,
    image: Option<PairImage>,
    label_s: f64,
}

#[allow(clippy::too_many_arguments)]
async fn capture_one(
    client: &mut CellClient,
    cfg: &CellConfig,
    teacher: &Teacher,
    set: &str,
    seed: u64,
    objects: u32,
    label: bool,
) -> anyhow::Result<Captured> {
    let grid = cell_grid(cfg);
    let half = glint_shared::cell::CellGeometry::new(cfg).half_size;
    client.reset(seed, ObjectSelection::FromSet { set: set.into(), count: objects }).await.context("reset")?;
    let frame = client.capture("pairs", Some(seed)).await.context("capture")?;
    let hm = HeightMap::from_frame(&frame, &grid, None)?;
    // Heights of cells with a return are their own (only holes are filled).
    let validity = object_validity(&hm.valid, &hm.h, &grid, half);
    if !label || validity < MIN_VALIDITY {
        return Ok(Captured { validity, image: None, label_s: 0.0 });
    }
    let t = Instant::now();
    let image = PairImage::label(&frame, &hm, teacher, cfg.planner.min_tcp_height_m as f32, seed, objects, validity)?;
    Ok(Captured { validity, image: Some(image), label_s: t.elapsed().as_secs_f64() })
}

/// `glint data pairs`.
pub async fn capture_pairs(cfg: &CellConfig, a: &PairArgs) -> anyhow::Result<bool> {
    let t0 = Instant::now();
    let weights = load_weights(&resolve(&cfg.perception.teacher_weights))?;
    let teacher = Teacher::from_weights(&weights, glint_perception::device())?;
    let nodes = [NodeName::Arm, NodeName::Camera];
    let (cell, mut client) = RunningCell::start_ready(cfg, &nodes, Duration::from_secs(30)).await?;
    let grid = cell_grid(cfg);
    let half = glint_shared::cell::CellGeometry::new(cfg).half_size;
    let mut set = PairSet { grid, half_size: half, train: Vec::new(), val: Vec::new() };
    let (mut tried, mut dropped, mut label_s) = (0u64, Vec::new(), 0.0);
    let want = a.train + a.val;
    let mut rng = Rng::fork(a.seed, 0xA1B);
    while set.train.len() + set.val.len() < want {
        if tried > 3 * want as u64 + 20 {
            anyhow::bail!(
                "{} of {tried} scenes kept: the depth filter drops too many",
                set.train.len() + set.val.len()
            );
        }
        let seed = a.seed * 1_000_003 + tried;
        tried += 1;
        let objects = 1 + rng.below(MAX_OBJECTS) as u32;
        let c = capture_one(&mut client, cfg, &teacher, "train", seed, objects, true).await?;
        label_s += c.label_s;
        match c.image {
            Some(im) if set.train.len() < a.train => set.train.push(im),
            Some(im) => set.val.push(im),
            None => dropped.push(c.validity),
        }
        if tried % 25 == 0 {
            println!(
                "  {tried} scenes: {} kept, {} dropped, {:.0} s",
                set.train.len() + set.val.len(),
                dropped.len(),
                t0.elapsed().as_secs_f64()
            );
        }
    }
    let capture_s = t0.elapsed().as_secs_f64() - label_s;
    let kept: Vec<f32> = set.train.iter().chain(&set.val).map(|im| im.validity).collect();
    let pct = |v: &[f32], q: f64| {
        let mut s = v.to_vec();
        s.sort_by(f32::total_cmp);
        s.get(((s.len() as f64 - 1.0) * q).round() as usize).copied().unwrap_or(f32::NAN)
    };
    println!(
        "opaque training scenes: {tried} captured, {} kept, {} dropped (validity < {MIN_VALIDITY}); kept validity min {:.3}, 5% {:.3}, median {:.3}",
        kept.len(),
        dropped.len(),
        pct(&kept, 0.0),
        pct(&kept, 0.05),
        pct(&kept, 0.5)
    );
    // The filter checked (never set) on clutter of the test sets.
    let mut check = Vec::new();
    for test in ["test-opaque", "test-transparent", "test-specular"] {
        let mut v = Vec::new();
        for i in 0..a.check {
            let seed = a.seed * 7_000_003 + i as u64;
            let objects = 1 + rng.below(MAX_OBJECTS) as u32;
            v.push(capture_one(&mut client, cfg, &teacher, test, seed, objects, false).await?.validity);
        }
        let kept = v.iter().filter(|x| **x >= MIN_VALIDITY).count();
        println!("  filter check on {test} clutter: {kept}/{} kept, median validity {:.3}", v.len(), pct(&v, 0.5));
        check.push(serde_json::json!({"set": test, "frames": v.len(), "kept": kept, "median_validity": pct(&v, 0.5)}));
    }
    cell.stop().await;
    std::fs::create_dir_all(&a.out)?;
    set.save(&a.out.join("pairs.cbor"))?;
    let manifest = serde_json::json!({
        "made_by": format!("glint data pairs --out {} --train {} --val {} --seed {} --check {}", a.out.display(), a.train, a.val, a.seed, a.check),
        "lighting": "pairs (cell.toml): panels 100-300 lux, lamp 52-135 lux at a random azimuth",
        "objects_per_scene": format!("1-{MAX_OBJECTS}, set train"),
        "filter": {"min_validity": MIN_VALIDITY, "captured": tried, "dropped": dropped.len(), "check": check},
        "labels": "teacher (cell.toml perception.teacher_weights), max over 8 grasp heights",
        "train_images": set.train.len(), "val_images": set.val.len(),
        "capture_seconds": capture_s, "label_seconds": label_s,
    });
    std::fs::write(a.out.join("manifest.json"), serde_json::to_string_pretty(&manifest)?)?;
    println!(
        "summary: {} training + {} validation pairs, capture {capture_s:.0} s, labels {label_s:.0} s -> {}",
        set.train.len(),
        set.val.len(),
        a.out.display()
    );
    Ok(true)
}

/// `glint train rgb-st|rgbd-st`.
pub fn train(data: &Path, out: &Path, name: &str, sc: &StudentConfig) -> anyhow::Result<bool> {
    let set = PairSet::load(&data.join("pairs.cbor")).context("paired data (make it with `glint data pairs`)")?;
    println!(
        "{name}: {} training and {} validation images, {} crops per epoch",
        set.train.len(),
        set.val.len(),
        sc.crops_per_epoch
    );
    let t0 = Instant::now();
    let (w, history) = train_student(&set, sc, |p| {
        if let Some(m) = &p.validation {
            println!(
                "  epoch {}: validation loss {:.4}, AP {:.3} ({:.0} s)",
                p.epoch + 1,
                m.loss,
                m.average_precision,
                t0.elapsed().as_secs_f64()
            );
        } else if p.step % 16 == 0 {
            println!(
                "  epoch {} step {}/{} loss {:.4} ({:.0} s)",
                p.epoch + 1,
                p.step,
                p.steps,
                p.loss,
                t0.elapsed().as_secs_f64()
            );
        }
    })?;
    for (e, m) in history.iter().enumerate() {
        println!(
            "  epoch {}: validation loss {:.4}, AP {:.3} against the teacher's labels (>= 0.5: {} of {} cells)",
            e + 1,
            m.loss,
            m.average_precision,
            m.positives,
            m.samples
        );
    }
    // The weights are those of the epoch with the highest validation AP (the stop rule's).
    let best = glint_perception::student::best_epoch(&history).unwrap_or(0);
    std::fs::create_dir_all(out)?;
    w.save(&out.join("weights.cbor"))?;
    let prov = serde_json::json!({
        "command": format!("glint train {name} --data {} --out {} --seed {} --epochs {} --lr {} --device {}", data.display(), out.display(), sc.seed, sc.epochs, sc.learning_rate, sc.device),
        "train_config": sc,
        "trainer": sc.device.trainer(),
        "architecture": arch_of(sc.channels),
        "data": std::fs::read_to_string(data.join("manifest.json")).ok().and_then(|s| serde_json::from_str::<serde_json::Value>(&s).ok()),
        "validation_metrics_per_epoch": history,
        "shipped_epoch": best + 1,
        "seconds": t0.elapsed().as_secs_f64(),
    });
    std::fs::write(out.join(format!("{name}.json")), serde_json::to_string_pretty(&prov)?)?;
    let m = &history[best];
    println!(
        "summary: {name} epoch {} of {} kept (highest validation AP): loss {:.4}, AP {:.3}, {:.0} s -> {}",
        best + 1,
        history.len(),
        m.loss,
        m.average_precision,
        t0.elapsed().as_secs_f64(),
        out.display()
    );
    Ok(true)
}

#[cfg(test)]
mod tests {
    #[test]
    fn the_filter_and_the_scene_sizes_are_the_documented_ones() {
        // D -> D': 0.75, set from opaque frames only (docs/students.md); the paper's
        // training clutter: 1 to 8 objects.
        assert_eq!((super::MIN_VALIDITY, super::MAX_OBJECTS), (0.75, 8));
        // The paper's data: 200 training and 50 validation images.
        let cli = <crate::cli::Cli as clap::Parser>::try_parse_from(["glint", "data", "pairs"]).expect("parses");
        match cli.command {
            crate::cli::Command::Data(crate::cli::data::DataCmd::Pairs(a)) => assert_eq!((a.train, a.val), (200, 50)),
            other => panic!("{other:?}"),
        }
    }
}
