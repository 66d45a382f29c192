//! `glint figure capture` and `glint figure catalogue`.

use std::path::{Path, PathBuf};
use std::time::Duration;

use anyhow::Context;
use clap::Args;
use image::{ImageBuffer, Rgb};

use glint_arm::ArmSim;
use glint_camera::Renderer;
use glint_camera::output::{depth_preview, save_frame, save_truth};
use glint_planner::Planner;
use glint_shared::catalogue::{Catalogue, resting_pose};
use glint_shared::config::CellConfig;
use glint_shared::msg::{ObjectSelection, SceneState};

use crate::cell::client::CellClient;

#[derive(Debug, Args)]
pub struct CaptureArgs {
    /// Lighting scenario (standard, dim, bright, extreme).
    #[arg(long, default_value = "standard")]
    pub scenario: String,
    /// Sensor-noise seed.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Scene seed (objects dropped with it) when rendering in this process.
    #[arg(long, default_value_t = 1)]
    pub scene_seed: u64,
    #[arg(long, default_value = "test-opaque", value_parser = crate::names::sets())]
    pub set: String,
    #[arg(long, default_value_t = 5)]
    pub objects: u32,
    /// Capture from the running cell over Zenoh instead of rendering here.
    #[arg(long)]
    pub live: bool,
    /// Also write the ground truth: true depth, object-id mask, legend, IR image.
    #[arg(long)]
    pub truth: bool,
    #[arg(long, default_value = "capture")]
    pub out: PathBuf,
    /// File name stem (default: the scenario).
    #[arg(long)]
    pub name: Option<String>,
}

/// A settled scene made in this process (the arm core, no Zenoh).
pub fn scene_here(cfg: &CellConfig, seed: u64, sel: &ObjectSelection) -> anyhow::Result<SceneState> {
    let home = Planner::new(cfg)?.home;
    Ok(ArmSim::new(cfg, home).reset(seed, sel)?)
}

pub async fn capture(cfg: &CellConfig, a: &CaptureArgs) -> anyhow::Result<bool> {
    cfg.lighting.scenario(&a.scenario)?;
    let stem = a.name.clone().unwrap_or_else(|| a.scenario.clone());
    anyhow::ensure!(!(a.live && a.truth), "--truth needs a frame rendered here: the live camera sends no ground truth");
    let mut truth = None;
    let frame = if a.live {
        let mut c = CellClient::connect(cfg, Duration::from_secs(5)).await?;
        c.capture(&a.scenario, Some(a.seed)).await.context("capture from the running cell")?
    } else {
        let scene = scene_here(cfg, a.scene_seed, &ObjectSelection::FromSet { set: a.set.clone(), count: a.objects })?;
        let r = Renderer::new(cfg)?;
        let t0 = std::time::Instant::now();
        let render = r.render(&scene, &a.scenario, a.seed, None)?;
        println!("rendered {}x{} in {:.0} ms", render.width, render.height, t0.elapsed().as_secs_f64() * 1e3);
        let frame = r.frame(&render, &a.scenario, a.seed, scene.seed, 0);
        if a.truth {
            truth = Some(render);
        }
        frame
    };
    let depth = frame.depth_values();
    let valid = depth.iter().filter(|d| **d > 0.0).count() as f64 / depth.len().max(1) as f64;
    for p in save_frame(&frame, &a.out, &stem)? {
        println!("wrote {}", p.display());
    }
    if let Some(render) = &truth {
        for p in save_truth(render, &a.out, &stem)? {
            println!("wrote {}", p.display());
        }
    }
    println!("summary: {} frame at {:.0} lux, {:.1}% of pixels with depth", frame.scenario, frame.lux, 100.0 * valid);
    Ok(true)
}

const TILE: u32 = 128;

/// Renders every test object alone at the workspace centre and tiles colour | depth.
pub fn catalogue(cfg: &CellConfig, out: &Path, scenario: &str) -> anyhow::Result<bool> {
    cfg.lighting.scenario(scenario)?;
    let cat = Catalogue::standard();
    let renderer = Renderer::new(cfg)?;
    let sets = ["test-opaque", "test-transparent", "test-specular"];
    let cols = 15u32;
    let mut sheet: ImageBuffer<Rgb<u8>, Vec<u8>> =
        ImageBuffer::from_pixel(cols * TILE, 3 * 2 * TILE, Rgb([255, 255, 255]));
    let mut n = 0;
    for (row, set) in sets.iter().enumerate() {
        for (col, spec) in cat.set(set).unwrap_or_default().iter().enumerate() {
            let obj = glint_shared::scene::SceneObject {
                id: 0,
                spec: spec.clone(),
                pose: resting_pose(spec, 0.0, 0.0, 0.5),
                in_workspace: true,
            };
            let scene = SceneState::objects_only(0, vec![obj]);
            let r = renderer.render(&scene, scenario, 7, None)?;
            let preview = depth_preview(&r.depth, (0.55, 0.72));
            // Crop around the image centre (the object), 1:1 pixels.
            let (w, h) = (r.width, r.height);
            let (x0, y0) = (w / 2 - TILE / 2, h / 2 - TILE / 2);
            for dy in 0..TILE {
                for dx in 0..TILE {
                    let i = ((y0 + dy) * w + x0 + dx) as usize;
                    let c = Rgb([r.rgb[3 * i], r.rgb[3 * i + 1], r.rgb[3 * i + 2]]);
                    let g = preview[i];
                    let (tx, ty) = (col as u32 * TILE + dx, row as u32 * 2 * TILE + dy);
                    sheet.put_pixel(tx, ty, c);
                    sheet.put_pixel(tx, ty + TILE, Rgb([g, g, g]));
                }
            }
            n += 1;
        }
    }
    sheet.save(out).with_context(|| format!("writing {}", out.display()))?;
    println!(
        "summary: wrote {} with {n} objects (rows: opaque, transparent, specular; colour above depth)",
        out.display()
    );
    Ok(true)
}
