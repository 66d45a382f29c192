//! `glint figure heatmaps`: the paper's Figure 4. Rows: test objects (opaque, transparent,
//! specular), each alone on the table; columns: colour, depth, and each method's map of the
//! best score of a grasp whose fingertips lie horizontal in the image, centred at each
//! pixel's point on the table, all on one colour scale (legend at the right).

use std::path::Path;

use anyhow::Context;

use crate::figures::font::text;
use image::{ImageBuffer, Rgb, RgbImage};
use nalgebra::Point3;

use glint_perception::net::{ANGLES, CROP, STRIDE, Weights};
use glint_perception::policy::bin_angle;
use glint_perception::{HeightMap, METHODS, Method, Perception};
use glint_shared::catalogue::Catalogue;
use glint_shared::config::CellConfig;
use glint_shared::msg::{ObjectSelection, RgbdFrame};
use glint_shared::paths::resolve;

use crate::models::load_weights;

/// Objects per category (the first ones of each test set) and the tile scale.
const PER_SET: usize = 2;
const TILE: (u32, u32) = (320, 240);

/// A perceptually ordered ramp (dark blue, teal, green, yellow) for scores in [0, 1].
fn ramp(p: f32) -> [u8; 3] {
    const STOPS: [[f32; 3]; 5] =
        [[0.27, 0.00, 0.33], [0.23, 0.32, 0.55], [0.13, 0.57, 0.55], [0.37, 0.79, 0.38], [0.99, 0.91, 0.14]];
    let x = p.clamp(0.0, 1.0) * (STOPS.len() - 1) as f32;
    let i = (x.floor() as usize).min(STOPS.len() - 2);
    let f = x - i as f32;
    std::array::from_fn(|c| ((STOPS[i][c] * (1.0 - f) + STOPS[i + 1][c] * f) * 255.0).round() as u8)
}

/// The angle bin whose closing axis looks horizontal in the image at the workspace centre.
fn horizontal_bin(frame: &RgbdFrame) -> usize {
    let pose = frame.camera_pose.to_isometry().inverse();
    let k = &frame.intrinsics;
    let px = |x: f64, y: f64| {
        let p = pose * Point3::new(x, y, 0.02);
        (k.fx * p.x / p.z, k.fy * p.y / p.z)
    };
    let (u0, v0) = px(0.0, 0.0);
    (0..ANGLES)
        .min_by(|a, b| {
            let tilt = |k: usize| {
                let (u, v) = px(0.01 * bin_angle(k).cos(), 0.01 * bin_angle(k).sin());
                ((v - v0) / (u - u0).hypot(v - v0)).abs()
            };
            tilt(*a).total_cmp(&tilt(*b))
        })
        .unwrap_or(0)
}

/// One tile: a method's scores at bin `k`, read at each pixel's point on the table.
fn score_tile(
    frame: &RgbdFrame,
    hm: &HeightMap,
    p: &[f32],
    oh: usize,
    ow: usize,
    k: usize,
    half: [f64; 2],
) -> RgbImage {
    let pose = frame.camera_pose.to_isometry();
    let ki = &frame.intrinsics;
    let g = hm.grid;
    let step = ki.width / TILE.0;
    ImageBuffer::from_fn(TILE.0, TILE.1, |tx, ty| {
        let (u, v) = ((tx * step) as f64, (ty * step) as f64);
        let dir = pose.rotation * nalgebra::Vector3::new((u - ki.cx) / ki.fx, (v - ki.cy) / ki.fy, 1.0);
        let o = pose.translation.vector;
        if dir.z >= 0.0 {
            return Rgb([40, 40, 40]);
        }
        let t = -o.z / dir.z;
        let (x, y) = (o.x + t * dir.x, o.y + t * dir.y);
        if x.abs() > half[0] || y.abs() > half[1] {
            return Rgb([40, 40, 40]);
        }
        let i = ((y - g.y0) / g.res - (CROP / 2) as f64) / STRIDE as f64;
        let j = ((x - g.x0) / g.res - (CROP / 2) as f64) / STRIDE as f64;
        if !(i >= 0.0 && j >= 0.0 && i <= (oh - 1) as f64 && j <= (ow - 1) as f64) {
            return Rgb([40, 40, 40]);
        }
        let (i0, j0) = ((i as usize).min(oh - 2), (j as usize).min(ow - 2));
        let (fi, fj) = ((i - i0 as f64) as f32, (j - j0 as f64) as f32);
        let at = |a: usize, b: usize| p[(k * oh + a) * ow + b];
        let s = (at(i0, j0) * (1.0 - fj) + at(i0, j0 + 1) * fj) * (1.0 - fi)
            + (at(i0 + 1, j0) * (1.0 - fj) + at(i0 + 1, j0 + 1) * fj) * fi;
        Rgb(ramp(s))
    })
}

/// `glint figure heatmaps`.
pub fn heatmaps(cfg: &CellConfig, out: &Path, seed: u64) -> anyhow::Result<bool> {
    let teacher = load_weights(&resolve(&cfg.perception.teacher_weights))?;
    let student = |p: &str| Weights::load(&resolve(p)).with_context(|| format!("student weights {p}"));
    let (rgb, rgbd) = (student(&cfg.perception.rgb_st_weights)?, student(&cfg.perception.rgbd_st_weights)?);
    let p = Perception::new(cfg, &teacher)?.with_students(Some(&rgb), Some(&rgbd))?;
    let renderer = glint_camera::Renderer::new(cfg)?;
    let half = glint_shared::cell::CellGeometry::new(cfg).half_size;
    let cat = Catalogue::standard();
    let sets = ["test-opaque", "test-transparent", "test-specular"];
    let cols = 2 + METHODS.len() as u32;
    let (label_w, head_h, legend_w) = (150u32, 40u32, 120u32);
    let rows = (sets.len() * PER_SET) as u32;
    let mut sheet: RgbImage =
        ImageBuffer::from_pixel(label_w + cols * TILE.0 + legend_w, head_h + rows * TILE.1, Rgb([255, 255, 255]));
    for (c, name) in ["colour", "depth"].iter().chain(METHODS.iter()).enumerate() {
        text(&mut sheet, label_w + c as u32 * TILE.0 + 8, 12, name, 2, [0, 0, 0]);
    }
    let mut row = 0u32;
    for set in sets {
        let objects = cat.set(set).with_context(|| format!("unknown set {set}"))?;
        for obj in objects.iter().take(PER_SET) {
            let scene = crate::figures::capture::scene_here(
                cfg,
                seed,
                &ObjectSelection::Named { names: vec![obj.name.clone()] },
            )?;
            let r = renderer.render(&scene, "standard", seed, None)?;
            let frame = renderer.frame(&r, "standard", seed, seed, 0);
            let hm = HeightMap::from_frame(&frame, &p.grid, None)?;
            let k = horizontal_bin(&frame);
            let (y0, step) = (head_h + row * TILE.1, frame.intrinsics.width / TILE.0);
            text(&mut sheet, 6, y0 + TILE.1 / 2 - 7, set.trim_start_matches("test-"), 2, [0, 0, 0]);
            let w = frame.intrinsics.width;
            for ty in 0..TILE.1 {
                for tx in 0..TILE.0 {
                    let i = ((ty * step) * w + tx * step) as usize;
                    let c = [frame.rgb[3 * i], frame.rgb[3 * i + 1], frame.rgb[3 * i + 2]];
                    sheet.put_pixel(label_w + tx, y0 + ty, Rgb(c));
                    let d = r.depth[i];
                    let g = if d <= 0.0 { 0 } else { (255.0 * (1.0 - ((d - 0.45) / 0.3).clamp(0.0, 1.0))) as u8 };
                    sheet.put_pixel(label_w + TILE.0 + tx, y0 + ty, Rgb([g, g, g]));
                }
            }
            for (m, name) in METHODS.iter().enumerate() {
                let d = p.dense_of(&frame, &hm, name.parse::<Method>()?)?;
                let tile = score_tile(&frame, &hm, &d.p, d.oh, d.ow, k, half);
                image::imageops::overlay(&mut sheet, &tile, (label_w + (2 + m as u32) * TILE.0) as i64, y0 as i64);
            }
            row += 1;
        }
    }
    // The legend: the shared scale, 0 at the bottom, 1 at the top.
    let (lx, ly, lh) = (label_w + cols * TILE.0 + 20, head_h + 20, rows * TILE.1 - 40);
    for y in 0..lh {
        let c = ramp(1.0 - y as f32 / (lh - 1) as f32);
        for x in 0..24 {
            sheet.put_pixel(lx + x, ly + y, Rgb(c));
        }
    }
    for (v, s) in [(1.0f32, "1.0"), (0.5, "0.5"), (0.0, "0.0")] {
        text(&mut sheet, lx + 30, ly + ((1.0 - v) * (lh - 1) as f32) as u32 - 7, s, 2, [0, 0, 0]);
    }
    sheet.save(out).with_context(|| format!("writing {}", out.display()))?;
    println!(
        "summary: {} rows (opaque, transparent, specular) x colour, depth, {} -> {}",
        rows,
        METHODS.join(", "),
        out.display()
    );
    Ok(true)
}
