//! `glint check colour`: how visible each category is in the colour image, by figures a
//! real photo can be measured by too (they use only the colour image and the object
//! mask: `glint figure capture --truth` writes both), and the colour camera's calibration on the
//! five real PrimeSense frames.
//!
//! Per object: the ring is the table 4-14 px outside its silhouette.
//! - contrast: mean over the object's pixels of |rgb - the ring's mean| (/255, averaged
//!   over the channels), and that over the ring's own mean deviation from its mean;
//! - edge: mean luminance gradient in the 2 px band on either side of the silhouette
//!   over the ring's mean gradient;
//! - visible: the share of object pixels more than 12/255 from the ring's mean.
//!
//! Bare table: 16 x 16 blocks of table at least 16 px from anything else; the median
//! over blocks of the pixel noise (std of luminance minus its 3 x 3 mean) and of the
//! gradient (mean |step| between neighbours). Edge width: over high-contrast silhouette
//! edges (a step of 40/255 or more), step height over the steepest pixel step (1 for an
//! ideal step), median.

use anyhow::Context;

use glint_camera::Renderer;
use glint_camera::table::{Family, TableSurface};
use glint_planner::Planner;
use glint_shared::catalogue::Catalogue;
use glint_shared::config::CellConfig;
use glint_shared::msg::{ObjectSelection, SceneState};

/// Ring and band distances, px.
const RING: (f32, f32) = (4.0, 14.0);
const BAND: f32 = 2.0;
/// An object pixel is visible when it is this far from the ring's mean, /255.
const VISIBLE: f64 = 12.0;

/// The figures of one object in one image.
#[derive(Debug, Clone, Copy, Default)]
pub struct ObjectColour {
    pub contrast: f64,
    pub contrast_over_ring: f64,
    pub edge_over_ring: f64,
    pub visible: f64,
}

/// Chamfer distance (1, sqrt 2) from every pixel to the nearest pixel where `set` holds.
fn distance(set: &[bool], w: usize, h: usize) -> Vec<f32> {
    let mut d: Vec<f32> = set.iter().map(|s| if *s { 0.0 } else { f32::INFINITY }).collect();
    let r2 = std::f32::consts::SQRT_2;
    for y in 0..h {
        for x in 0..w {
            let i = y * w + x;
            let mut v = d[i];
            if x > 0 {
                v = v.min(d[i - 1] + 1.0);
            }
            if y > 0 {
                v = v.min(d[i - w] + 1.0);
                if x > 0 {
                    v = v.min(d[i - w - 1] + r2);
                }
                if x + 1 < w {
                    v = v.min(d[i - w + 1] + r2);
                }
            }
            d[i] = v;
        }
    }
    for y in (0..h).rev() {
        for x in (0..w).rev() {
            let i = y * w + x;
            let mut v = d[i];
            if x + 1 < w {
                v = v.min(d[i + 1] + 1.0);
            }
            if y + 1 < h {
                v = v.min(d[i + w] + 1.0);
                if x + 1 < w {
                    v = v.min(d[i + w + 1] + r2);
                }
                if x > 0 {
                    v = v.min(d[i + w - 1] + r2);
                }
            }
            d[i] = v;
        }
    }
    d
}

fn luminance(rgb: &[u8]) -> Vec<f64> {
    rgb.chunks(3).map(|p| 0.2126 * p[0] as f64 + 0.7152 * p[1] as f64 + 0.0722 * p[2] as f64).collect()
}

fn gradient(y: &[f64], w: usize, h: usize, i: usize) -> f64 {
    let (x, r) = (i % w, i / w);
    let gx = if x > 0 && x + 1 < w { (y[i + 1] - y[i - 1]) / 2.0 } else { 0.0 };
    let gy = if r > 0 && r + 1 < h { (y[i + w] - y[i - w]) / 2.0 } else { 0.0 };
    (gx * gx + gy * gy).sqrt()
}

/// The figures of the object `object` (true = object pixel) against the table `table`.
pub fn object_colour(rgb: &[u8], w: usize, h: usize, object: &[bool], table: &[bool]) -> Option<ObjectColour> {
    let out = distance(object, w, h);
    let inv: Vec<bool> = object.iter().map(|o| !o).collect();
    let inside = distance(&inv, w, h);
    let ring: Vec<usize> = (0..w * h).filter(|i| table[*i] && out[*i] >= RING.0 && out[*i] <= RING.1).collect();
    let obj: Vec<usize> = (0..w * h).filter(|i| object[*i]).collect();
    if ring.len() < 20 || obj.is_empty() {
        return None;
    }
    let mean = |px: &[usize]| {
        let mut m = [0.0f64; 3];
        for i in px {
            for (k, mk) in m.iter_mut().enumerate() {
                *mk += rgb[3 * i + k] as f64;
            }
        }
        m.map(|v| v / px.len() as f64)
    };
    let rm = mean(&ring);
    let dev = |i: usize| (0..3).map(|k| (rgb[3 * i + k] as f64 - rm[k]).abs()).sum::<f64>() / 3.0;
    let ring_dev = ring.iter().map(|i| dev(*i)).sum::<f64>() / ring.len() as f64;
    let obj_dev: Vec<f64> = obj.iter().map(|i| dev(*i)).collect();
    let contrast = obj_dev.iter().sum::<f64>() / obj.len() as f64;
    let y = luminance(rgb);
    let band: Vec<usize> =
        (0..w * h).filter(|i| (object[*i] && inside[*i] <= BAND) || (!object[*i] && out[*i] <= BAND)).collect();
    let g = |px: &[usize]| px.iter().map(|i| gradient(&y, w, h, *i)).sum::<f64>() / px.len().max(1) as f64;
    Some(ObjectColour {
        contrast,
        contrast_over_ring: contrast / ring_dev.max(1e-6),
        edge_over_ring: g(&band) / g(&ring).max(1e-6),
        visible: obj_dev.iter().filter(|d| **d > VISIBLE).count() as f64 / obj.len() as f64,
    })
}

/// Pixel noise of one channel of the bare table: the medians over blocks of its noise
/// (std of the value minus its 3 x 3 mean) and gradient (mean |step| between
/// neighbours), the median level, and the number of blocks.
#[derive(Debug, Clone, Copy, Default)]
pub struct ChannelNoise {
    pub noise: f64,
    pub grad: f64,
    pub level: f64,
    pub blocks: usize,
}

/// Per channel, over 16 x 16 blocks whose pixels and 16 px margin are all `table`, and
/// where the channel is not clipped (every value within 6..=249: a clipped channel has
/// no noise to measure).
pub fn table_noise(rgb: &[u8], w: usize, h: usize, table: &[bool]) -> [ChannelNoise; 3] {
    let mut per: [(Vec<f64>, Vec<f64>, Vec<f64>); 3] = Default::default();
    for by in (16..h.saturating_sub(32)).step_by(16) {
        for bx in (16..w.saturating_sub(32)).step_by(16) {
            if !(by - 16..by + 32).all(|r| (bx - 16..bx + 32).all(|c| table[r * w + c])) {
                continue;
            }
            for (k, acc) in per.iter_mut().enumerate() {
                let v = |r: usize, c: usize| rgb[3 * (r * w + c) + k] as f64;
                if !(by..by + 16).all(|r| (bx..bx + 16).all(|c| (6.0..=249.0).contains(&v(r, c)))) {
                    continue;
                }
                let (mut hp, mut g, mut gn, mut level) = (Vec::new(), 0.0, 0usize, 0.0);
                for r in by..by + 16 {
                    for c in bx..bx + 16 {
                        let m = (0..9).map(|q| v(r + q / 3 - 1, c + q % 3 - 1)).sum::<f64>() / 9.0;
                        hp.push(v(r, c) - m);
                        level += v(r, c);
                        if c + 1 < bx + 16 {
                            g += (v(r, c + 1) - v(r, c)).abs();
                            gn += 1;
                        }
                        if r + 1 < by + 16 {
                            g += (v(r + 1, c) - v(r, c)).abs();
                            gn += 1;
                        }
                    }
                }
                let n = hp.len() as f64;
                let m = hp.iter().sum::<f64>() / n;
                acc.0.push((hp.iter().map(|x| (x - m).powi(2)).sum::<f64>() / n).sqrt());
                acc.1.push(g / gn as f64);
                acc.2.push(level / n);
            }
        }
    }
    per.map(|(mut n, mut g, mut l)| ChannelNoise {
        blocks: n.len(),
        noise: median(&mut n).unwrap_or(f64::NAN),
        grad: median(&mut g).unwrap_or(f64::NAN),
        level: median(&mut l).unwrap_or(f64::NAN),
    })
}

/// The channels of several frames pooled: the median of their figures.
fn pool(frames: &[[ChannelNoise; 3]]) -> [ChannelNoise; 3] {
    [0, 1, 2].map(|k| {
        let with: Vec<&ChannelNoise> = frames.iter().map(|f| &f[k]).filter(|c| c.blocks > 0).collect();
        let f = |g: fn(&ChannelNoise) -> f64| median(&mut with.iter().map(|c| g(c)).collect::<Vec<_>>());
        ChannelNoise {
            noise: f(|c| c.noise).unwrap_or(f64::NAN),
            grad: f(|c| c.grad).unwrap_or(f64::NAN),
            level: f(|c| c.level).unwrap_or(f64::NAN),
            blocks: with.iter().map(|c| c.blocks).sum(),
        }
    })
}

/// Edge widths (step over the steepest pixel step) across the silhouette, along x and y,
/// where the step is at least 40/255.
pub fn edge_widths(rgb: &[u8], w: usize, h: usize, object: &[bool], out: &mut Vec<f64>) {
    let y = luminance(rgb);
    for (len, other, stride, step) in [(w, h, w, 1usize), (h, w, 1, w)] {
        for o in 0..other {
            for a in 5..len.saturating_sub(7) {
                let at = |k: usize| o * stride + k * step;
                if object[at(a)] == object[at(a + 1)] {
                    continue;
                }
                let p: Vec<f64> = (a - 4..a + 6).map(|k| y[at(k)]).collect();
                let s = ((p[7] + p[8] + p[9]) - (p[0] + p[1] + p[2])).abs() / 3.0;
                let steep = p.windows(2).map(|q| (q[1] - q[0]).abs()).fold(0.0, f64::max);
                if s >= 40.0 && steep > 0.0 {
                    out.push(s / steep);
                }
            }
        }
    }
}

fn median(v: &mut [f64]) -> Option<f64> {
    if v.is_empty() {
        return None;
    }
    v.sort_by(f64::total_cmp);
    Some(v[v.len() / 2])
}

/// Mean of a figure over objects.
fn mean_of(v: &[ObjectColour], f: impl Fn(&ObjectColour) -> f64) -> f64 {
    v.iter().map(f).sum::<f64>() / v.len().max(1) as f64
}

/// The real frames' figures: their objects (opaque), their board's noise per channel,
/// its median colour, their edge widths.
struct Real {
    objects: Vec<ObjectColour>,
    noise: [ChannelNoise; 3],
    colour: [f64; 3],
    edge: f64,
}

/// Chromaticity (r, g) of an 8-bit colour.
fn chroma(c: [f64; 3]) -> [f64; 2] {
    let s = (c[0] + c[1] + c[2]).max(1.0);
    [c[0] / s, c[1] / s]
}

fn real(dir: &std::path::Path) -> anyhow::Result<Option<Real>> {
    if !dir.join("color_0.png").exists() {
        return Ok(None);
    }
    let frames = crate::checks::real::read_frames(dir)?;
    let (mut objects, mut noise, mut widths) = (Vec::new(), Vec::new(), Vec::new());
    let mut colour: [Vec<f64>; 3] = Default::default();
    for f in &frames {
        let rgb = f.colour.as_ref().with_context(|| format!("real frame {} has no colour image", f.index))?;
        let (w, h) = (f.intrinsics.width as usize, f.intrinsics.height as usize);
        // The board: pixels of the chromaticity of the board 30-60 px around the object
        // (its brightness varies under the lamp, its colour does not).
        let out = distance(&f.mask, w, h);
        let around: Vec<usize> = (0..w * h).filter(|i| (30.0..=60.0).contains(&out[*i])).collect();
        let px = |i: usize| [0, 1, 2].map(|k| rgb[3 * i + k] as f64);
        let mut c = [0.0f64; 3];
        for i in &around {
            for (k, ck) in c.iter_mut().enumerate() {
                *ck += px(*i)[k] / around.len().max(1) as f64;
            }
        }
        let cc = chroma(c);
        let board: Vec<bool> = (0..w * h)
            .map(|i| {
                let q = chroma(px(i));
                !f.mask[i] && (q[0] - cc[0]).abs() < 0.06 && (q[1] - cc[1]).abs() < 0.06
            })
            .collect();
        for i in (0..w * h).filter(|i| board[*i] && out[*i] > 16.0) {
            for (k, ck) in colour.iter_mut().enumerate() {
                ck.push(px(i)[k]);
            }
        }
        if let Some(o) = object_colour(rgb, w, h, &f.mask, &board) {
            objects.push(o);
        }
        noise.push(table_noise(rgb, w, h, &board));
        edge_widths(rgb, w, h, &f.mask, &mut widths);
    }
    Ok(Some(Real {
        objects,
        noise: pool(&noise),
        colour: colour.map(|mut v| median(&mut v).unwrap_or(f64::NAN)),
        edge: median(&mut widths).unwrap_or(f64::NAN),
    }))
}

/// The simulated bare table (no objects) under standard light, on `surface`.
fn sim_table(cfg: &CellConfig, surface: TableSurface, seed: u64) -> anyhow::Result<[ChannelNoise; 3]> {
    let mut r = Renderer::new(cfg)?;
    r.table = Some(surface);
    let f = r.render(&SceneState::objects_only(0, vec![]), "standard", seed, None)?;
    let (w, h) = (f.width as usize, f.height as usize);
    let table: Vec<bool> = f.mask.iter().map(|m| *m == 0).collect();
    Ok(table_noise(&f.rgb, w, h, &table))
}

/// `glint check colour`.
pub fn colour(cfg: &CellConfig, scenes: usize, seed: u64) -> anyhow::Result<bool> {
    let t0 = std::time::Instant::now();
    let planner = Planner::new(cfg)?;
    let renderer = Renderer::new(cfg)?;
    let cat = Catalogue::standard();
    println!(
        "colour figures over {scenes} seeded single-object scenes per category, standard light, table {:?} (ring: table {}-{} px outside the silhouette):",
        cfg.lighting.table_surface, RING.0, RING.1
    );
    println!(
        "  {:<12} {:>8} {:>10} {:>10} {:>9} {:>8}",
        "category", "objects", "contrast", "/ring var", "edge/ring", "visible"
    );
    let mut by_cat = Vec::new();
    let mut widths = Vec::new();
    for name in ["opaque", "transparent", "specular"] {
        let set = cat.set(&format!("test-{name}")).unwrap_or_default();
        anyhow::ensure!(!set.is_empty(), "no test set for category {name}");
        let mut figs = Vec::new();
        for s in 0..scenes {
            let spec = &set[s % set.len()];
            let mut arm = glint_arm::ArmSim::new(cfg, planner.home);
            let scene =
                arm.reset(seed.wrapping_add(s as u64), &ObjectSelection::Named { names: vec![spec.name.clone()] })?;
            if !scene.objects.iter().any(|o| o.in_workspace) {
                continue;
            }
            let f = renderer.render(&scene, "standard", seed.wrapping_add(100 + s as u64), None)?;
            let (w, h) = (f.width as usize, f.height as usize);
            let object: Vec<bool> = f.mask.iter().map(|m| *m == 10).collect();
            let table: Vec<bool> = f.mask.iter().map(|m| *m == 0).collect();
            if let Some(o) = object_colour(&f.rgb, w, h, &object, &table) {
                figs.push(o);
            }
            if name == "opaque" {
                edge_widths(&f.rgb, w, h, &object, &mut widths);
            }
        }
        println!(
            "  {name:<12} {:>8} {:>10.1} {:>10.2} {:>9.2} {:>8.3}",
            figs.len(),
            mean_of(&figs, |o| o.contrast),
            mean_of(&figs, |o| o.contrast_over_ring),
            mean_of(&figs, |o| o.edge_over_ring),
            mean_of(&figs, |o| o.visible)
        );
        by_cat.push(figs);
    }
    let real = real(&crate::checks::real::real_frames_dir())?;
    if let Some(r) = &real {
        println!(
            "  {:<12} {:>8} {:>10.1} {:>10.2} {:>9.2} {:>8.3}   (the five real PrimeSense frames, their board as the table)",
            "real opaque",
            r.objects.len(),
            mean_of(&r.objects, |o| o.contrast),
            mean_of(&r.objects, |o| o.contrast_over_ring),
            mean_of(&r.objects, |o| o.edge_over_ring),
            mean_of(&r.objects, |o| o.visible)
        );
    }
    let cell = TableSurface::nominal(Family::parse(&cfg.lighting.table_surface).unwrap_or(Family::Oak));
    let cell_noise = sim_table(cfg, cell, 3)?;
    // The calibration surface: a board of the real board's colour (its median pixel,
    // undone through the sRGB curve; the standard light's centre illuminance is the
    // camera's reference, so albedo = linear value).
    let mut board = TableSurface::nominal(Family::Board);
    if let Some(r) = &real {
        board.base = r.colour.map(|c| glint_camera::rgb::linear_of(c.round().clamp(0.0, 255.0) as u8).clamp(0.01, 0.9));
    }
    let board_noise = sim_table(cfg, board, 3)?;
    let sim_edge = median(&mut widths).unwrap_or(f64::NAN);
    println!(
        "colour camera calibration: bare table per channel, 16 px blocks where the channel is not clipped: noise / gradient at level (blocks), /255"
    );
    let line = |c: &[ChannelNoise; 3]| {
        ["R", "G", "B"]
            .iter()
            .zip(c)
            .map(|(n, c)| format!("{n} {:.2} / {:.2} at {:.0} ({})", c.noise, c.grad, c.level, c.blocks))
            .collect::<Vec<_>>()
            .join(", ")
    };
    println!("  simulated board of the real board's colour {:?}: {}", board.base, line(&board_noise));
    println!("  simulated cell table ({}): {}", cfg.lighting.table_surface, line(&cell_noise));
    match &real {
        Some(r) => println!("  real PrimeSense board (median colour {:?}): {}", r.colour, line(&r.noise)),
        None => println!("  real PrimeSense frames ABSENT (set GLINT_REAL_FRAMES)"),
    }
    println!(
        "  edge width (opaque silhouettes, step / steepest step): {sim_edge:.2} px | real {}",
        real.as_ref().map_or("absent".into(), |r| format!("{:.2} px", r.edge))
    );
    let within = |sim: f64, real: f64| (sim - real).abs() <= 0.3 * real;
    let mut checks = vec![("at least 20 scenes per category", scenes >= 20)];
    // The channels both measure unclipped (the real board clips green near the lamp and
    // blue almost everywhere).
    let both: Vec<usize> = (0..3)
        .filter(|k| real.as_ref().is_some_and(|r| r.noise[*k].blocks >= 20) && board_noise[*k].blocks >= 20)
        .collect();
    let mut names = Vec::new();
    if let Some(r) = &real {
        for k in &both {
            names.push((
                *k,
                within(board_noise[*k].noise, r.noise[*k].noise),
                within(board_noise[*k].grad, r.noise[*k].grad),
            ));
        }
    }
    let noise_ok = names.iter().all(|n| n.1);
    let grad_ok = names.iter().all(|n| n.2);
    if real.is_some() {
        checks.push((
            "board pixel noise within 30% of the real frames' (each channel both measure)",
            noise_ok && !both.is_empty(),
        ));
        checks.push((
            "board gradient within 30% of the real frames' (each channel both measure)",
            grad_ok && !both.is_empty(),
        ));
    }
    let failed = crate::checks::sensor::print_checks(&checks);
    let vis = |k: usize| mean_of(&by_cat[k], |o| o.visible);
    println!(
        "summary: visible opaque {:.2} / transparent {:.2} / specular {:.2}; board R noise {:.2} (real {}); {:.0} s: {}",
        vis(0),
        vis(1),
        vis(2),
        board_noise[0].noise,
        real.as_ref().map_or("absent".into(), |r| format!("{:.2}", r.noise[0].noise)),
        t0.elapsed().as_secs_f64(),
        super::verdict(&failed)
    );
    Ok(failed.is_empty())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_grey_disc_on_a_flat_table_has_the_contrast_of_its_grey_and_a_sharp_edge() {
        let (w, h) = (64, 64);
        let object: Vec<bool> =
            (0..w * h).map(|i| ((i % w) as f64 - 32.0).hypot((i / w) as f64 - 32.0) < 10.0).collect();
        let table: Vec<bool> = object.iter().map(|o| !o).collect();
        let rgb: Vec<u8> = object.iter().flat_map(|o| if *o { [100u8; 3] } else { [140u8; 3] }).collect();
        let f = object_colour(&rgb, w, h, &object, &table).expect("figures");
        assert!((f.contrast - 40.0).abs() < 1e-9, "{f:?}");
        assert!((f.visible - 1.0).abs() < 1e-9);
        // A flat table has no variation: the ratios are huge, the edge is all gradient.
        assert!(f.edge_over_ring > 1e3 && f.contrast_over_ring > 1e3);
        let mut widths = Vec::new();
        edge_widths(&rgb, w, h, &object, &mut widths);
        assert!(!widths.is_empty() && widths.iter().all(|v| (*v - 1.0).abs() < 1e-9), "{widths:?}");
        // Flat: no noise, no gradient; a clipped channel is not measured.
        let mut flat = vec![140u8; 3 * 80 * 80];
        flat.iter_mut().skip(2).step_by(3).for_each(|b| *b = 255);
        let c = table_noise(&flat, 80, 80, &vec![true; 80 * 80]);
        assert_eq!((c[0].noise, c[0].grad, c[0].level, c[0].blocks), (0.0, 0.0, 140.0, 4));
        assert_eq!(c[2].blocks, 0);
    }

    #[test]
    fn the_ring_distance_is_euclidean_enough() {
        let (w, h) = (41, 41);
        let set: Vec<bool> = (0..w * h).map(|i| i == 20 * w + 20).collect();
        let d = distance(&set, w, h);
        assert_eq!(d[20 * w + 30], 10.0);
        assert!((d[30 * w + 30] - 10.0 * std::f32::consts::SQRT_2).abs() < 1e-4);
        // The chamfer metric overestimates oblique distances by at most 8%.
        assert!((d[24 * w + 30] - (116f32).sqrt()).abs() < 1.0);
    }
}
