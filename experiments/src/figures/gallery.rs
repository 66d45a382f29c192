//! The report's pictures of attempts: the colour and the depth around each attempt's grasp,
//! the grasp drawn on both (the closing axis across the open jaws, the jaws at its ends),
//! taken from the frame the attempt's method saw. That frame comes from the run's
//! recording when there is one (the last `camera/frames` of the attempt's cell before the
//! runner's record of the attempt, its seed checked), and is rendered again otherwise:
//! every attempt resets its cell with its own seed and objects, which the protocol gives
//! again from the records (as the runner rebuilds a trial to resume), so the cell's scene
//! and frame follow (the process test checks both ways give the same pictures).

use std::collections::HashMap;
use std::path::PathBuf;

use anyhow::Context;
use image::{Rgb, RgbImage};
use nalgebra::{Point3, Vector3};
use rayon::prelude::*;

use glint_arm::ArmSim;
use glint_camera::Renderer;
use glint_planner::Planner;
use glint_recorder::read::Reader;
use glint_recorder::topics::{Kind, classify};
use glint_shared::codec::decode;
use glint_shared::config::CellConfig;
use glint_shared::msg::{AttemptRecord, RgbdFrame};

use crate::runner::protocol::{AttemptPlan, TrialKey};
use crate::runner::spec::Experiment;
use crate::runner::store::{AttemptRow, RowGrasp};

/// Side of the square of table around a grasp that a picture shows, metres.
pub const CROP_M: f64 = 0.16;
/// Side of a picture, pixels.
pub const CROP_PX: u32 = 128;
/// Successful attempts shown per experiment (evenly spaced over its records), beside
/// every failure.
pub const SUCCESS_SAMPLE: usize = 24;
/// Failed attempts shown per experiment by default (`--gallery-max`): a page of about
/// 30 KB per attempt shown (measured: 13 cards and a plot, 383 KB).
pub const GALLERY_MAX: usize = 300;
/// Half the length of a jaw drawn at each end of the closing axis, metres.
const JAW_HALF_M: f64 = 0.012;
/// Depth without a reading.
pub const NO_READING: [u8; 3] = [255, 0, 255];
const HELD: [u8; 3] = [40, 220, 80];
const FAILED: [u8; 3] = [240, 40, 40];
/// Outside the frame.
const OUTSIDE: [u8; 3] = [60, 60, 60];

/// An attempt: its trial and its index.
pub type AttemptId = (TrialKey, u32);

/// Where a picture's frame came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Source {
    Recording,
    Rendered,
}

impl Source {
    pub fn as_str(self) -> &'static str {
        match self {
            Source::Recording => "recording",
            Source::Rendered => "rendered again from the seed",
        }
    }
}

/// An attempt's pictures.
#[derive(Debug, Clone)]
pub struct Shot {
    pub colour: RgbImage,
    pub depth: RgbImage,
    pub source: Source,
    /// The picture is of the whole frame (the attempt had no grasp to centre on).
    pub whole: bool,
}

/// `n` of `v` evenly spaced (all of it when it has no more).
fn spread(v: &[usize], n: usize) -> Vec<usize> {
    if v.len() <= n { v.to_vec() } else { (0..n).map(|k| v[k * v.len() / n]).collect() }
}

/// The attempts a gallery shows (indices into `rows`, in record order): every failure
/// (`max_failures` of them evenly spaced where there are more) and [`SUCCESS_SAMPLE`]
/// successes evenly spaced; and how many failures were left out.
pub fn chosen(rows: &[AttemptRow], max_failures: usize) -> (Vec<usize>, usize) {
    let failed: Vec<usize> = (0..rows.len()).filter(|&i| !rows[i].success).collect();
    let held: Vec<usize> = (0..rows.len()).filter(|&i| rows[i].success).collect();
    let left_out = failed.len().saturating_sub(max_failures);
    let mut out = spread(&failed, max_failures);
    out.extend(spread(&held, SUCCESS_SAMPLE));
    out.sort_unstable();
    (out, left_out)
}

/// Where a world point falls in a frame: pixel column, row and depth along the optical
/// axis; `None` behind the camera.
fn project(frame: &RgbdFrame, p: Point3<f64>) -> Option<(f64, f64, f64)> {
    let q = frame.camera_pose.to_isometry().inverse_transform_point(&p);
    let k = &frame.intrinsics;
    (q.z > 1e-6).then(|| (k.fx * q.x / q.z + k.cx, k.fy * q.y / q.z + k.cy, q.z))
}

/// Draws a 2-pixel line from `a` to `b` (picture coordinates).
fn line(img: &mut RgbImage, a: (f64, f64), b: (f64, f64), c: [u8; 3]) {
    let n = ((b.0 - a.0).hypot(b.1 - a.1) * 2.0).ceil().max(1.0) as usize;
    for k in 0..=n {
        let t = k as f64 / n as f64;
        let (x, y) = (a.0 + t * (b.0 - a.0), a.1 + t * (b.1 - a.1));
        for (dx, dy) in [(0.0, 0.0), (1.0, 0.0), (0.0, 1.0), (1.0, 1.0)] {
            let (px, py) = ((x - 0.5 + dx).floor(), (y - 0.5 + dy).floor());
            if px >= 0.0 && py >= 0.0 && (px as u32) < img.width() && (py as u32) < img.height() {
                img.put_pixel(px as u32, py as u32, Rgb(c));
            }
        }
    }
}

/// The pictures of `frame` around grasp `g` (the whole frame without one), the grasp
/// drawn in green when the attempt held an object and in red when it failed; `jaw_m`: the
/// open gripper's width.
pub fn shot(frame: &RgbdFrame, g: Option<&RowGrasp>, held: bool, jaw_m: f64, source: Source) -> anyhow::Result<Shot> {
    frame.validate().context("the attempt's frame")?;
    let (w, h) = (frame.intrinsics.width as f64, frame.intrinsics.height as f64);
    let depth = frame.depth_values();
    let centre = g.and_then(|g| project(frame, Point3::new(g.x_m, g.y_m, g.z_m.unwrap_or(0.0))));
    // The picture's window in the frame: left, top and side, pixels.
    let (x0, y0, side, whole) = match centre {
        Some((u, v, z)) => {
            let side = frame.intrinsics.fx * CROP_M / z;
            (u - side / 2.0, v - side / 2.0, side, false)
        }
        None => (0.0, (h - w) / 2.0, w, true),
    };
    let scale = side / CROP_PX as f64;
    let at = |i: u32, j: u32| -> Option<usize> {
        let (x, y) = (x0 + (i as f64 + 0.5) * scale, y0 + (j as f64 + 0.5) * scale);
        (x >= 0.0 && y >= 0.0 && x < w && y < h).then(|| y as usize * frame.intrinsics.width as usize + x as usize)
    };
    let valid: Vec<f32> = (0..CROP_PX * CROP_PX)
        .filter_map(|k| at(k % CROP_PX, k / CROP_PX))
        .map(|p| depth[p])
        .filter(|d| *d > 0.0)
        .collect();
    let lo = valid.iter().copied().fold(f32::INFINITY, f32::min);
    let hi = valid.iter().copied().fold(f32::NEG_INFINITY, f32::max).max(lo + 0.01);
    let mut colour = RgbImage::new(CROP_PX, CROP_PX);
    let mut dimg = RgbImage::new(CROP_PX, CROP_PX);
    for j in 0..CROP_PX {
        for i in 0..CROP_PX {
            let (c, d) = match at(i, j) {
                None => (OUTSIDE, OUTSIDE),
                Some(p) => {
                    let c = [frame.rgb[3 * p], frame.rgb[3 * p + 1], frame.rgb[3 * p + 2]];
                    let d = depth[p];
                    // Near is light, far dark, over the picture's own range.
                    let grey = |d: f32| (235.0 - 195.0 * ((d - lo) / (hi - lo)).clamp(0.0, 1.0)).round() as u8;
                    (c, if d > 0.0 { [grey(d); 3] } else { NO_READING })
                }
            };
            colour.put_pixel(i, j, Rgb(c));
            dimg.put_pixel(i, j, Rgb(d));
        }
    }
    if let (Some(g), false) = (g, whole) {
        let z = g.z_m.unwrap_or(0.0);
        let (axis, across) = (
            Vector3::new(g.angle_rad.cos(), g.angle_rad.sin(), 0.0),
            Vector3::new(-g.angle_rad.sin(), g.angle_rad.cos(), 0.0),
        );
        let c = Point3::new(g.x_m, g.y_m, z);
        let pic = |p: Point3<f64>| project(frame, p).map(|(u, v, _)| ((u - x0) / scale, (v - y0) / scale));
        let ends = [c - axis * (jaw_m / 2.0), c + axis * (jaw_m / 2.0)];
        let mut segments = vec![(ends[0], ends[1])];
        segments.extend(ends.iter().map(|e| (e - across * JAW_HALF_M, e + across * JAW_HALF_M)));
        let ink = if held { HELD } else { FAILED };
        for (a, b) in segments {
            if let (Some(a), Some(b)) = (pic(a), pic(b)) {
                line(&mut colour, a, b, ink);
                line(&mut dimg, a, b, ink);
            }
        }
    }
    Ok(Shot { colour, depth: dimg, source, whole })
}

/// The pictures of the attempts `want` of experiment `experiment` found in the recording
/// `files` (read in order, as one).
pub fn recorded(
    files: &[PathBuf],
    experiment: &str,
    want: &HashMap<AttemptId, &AttemptRow>,
    jaw_m: f64,
) -> anyhow::Result<HashMap<AttemptId, Shot>> {
    let mut last: HashMap<String, RgbdFrame> = HashMap::new();
    let mut out = HashMap::new();
    for f in files {
        let reader = Reader::open(f).with_context(|| format!("the recording {}", f.display()))?;
        for m in reader {
            let m = m.with_context(|| format!("reading {}", f.display()))?;
            let Some(t) = classify(&m.key) else { continue };
            match t.kind {
                Kind::Frame => {
                    if let Ok(frame) = decode::<RgbdFrame>(&m.data) {
                        last.insert(t.cell.to_string(), frame);
                    }
                }
                Kind::Attempt => {
                    let Ok(a) = decode::<AttemptRecord>(&m.data) else { continue };
                    let frame = last.remove(t.cell);
                    if a.experiment != experiment {
                        continue;
                    }
                    let key = TrialKey { method: a.method, set: a.set, lighting: a.lighting, trial: a.trial };
                    let id = (key, a.attempt);
                    if let (Some(row), Some(frame)) = (want.get(&id), frame.filter(|f| f.seed == a.seed)) {
                        out.insert(id, shot(&frame, row.grasp.as_ref(), row.success, jaw_m, Source::Recording)?);
                    }
                }
                _ => {}
            }
        }
    }
    Ok(out)
}

/// The frame of attempt `plan` rendered again: the cell reset with the attempt's seed and
/// objects, the capture under its lighting with its seed, as the runner asks the cell.
pub fn render_again(
    cfg: &CellConfig,
    home: &[f64; glint_shared::robot::DOF],
    renderer: &Renderer,
    plan: &AttemptPlan,
    lighting: &str,
) -> anyhow::Result<RgbdFrame> {
    let scene = ArmSim::new(cfg, *home).reset(plan.seed, &plan.selection())?;
    let render = renderer.render(&scene, lighting, plan.seed, None)?;
    Ok(renderer.frame(&render, lighting, plan.seed, scene.seed, 0))
}

/// The pictures of every attempt in `want` that `have` lacks, rendered again (attempts
/// side by side: each its own scene, so the same bytes whatever the thread count). An
/// attempt that cannot be rendered (a catalogue without its objects, say) is left without
/// a picture; the reasons are returned.
pub fn rendered(
    cfg: &CellConfig,
    e: &Experiment,
    rows: &[AttemptRow],
    want: &HashMap<AttemptId, &AttemptRow>,
    have: &mut HashMap<AttemptId, Shot>,
    jaw_m: f64,
) -> anyhow::Result<Vec<String>> {
    let mut plans: Vec<(AttemptId, AttemptPlan)> = Vec::new();
    crate::runner::work::rebuild(e, rows, |r, plan| {
        let id = (r.key.clone(), r.attempt);
        if want.contains_key(&id) && !have.contains_key(&id) {
            plans.push((id, plan.clone()));
        }
    })?;
    if plans.is_empty() {
        return Ok(Vec::new());
    }
    let home = Planner::new(cfg)?.home;
    let renderer = Renderer::new(cfg)?;
    let bar = crate::work::bar(plans.len() as u64, &format!("{}: frames rendered again", e.name));
    let shots: Vec<(AttemptId, anyhow::Result<Shot>)> = plans
        .into_par_iter()
        .map(|(id, plan)| {
            let row = want[&id];
            let s = render_again(cfg, &home, &renderer, &plan, &id.0.lighting)
                .and_then(|frame| shot(&frame, row.grasp.as_ref(), row.success, jaw_m, Source::Rendered));
            bar.inc(1);
            (id, s)
        })
        .collect();
    bar.finish_and_clear();
    let mut failed = Vec::new();
    for (id, s) in shots {
        match s {
            Ok(s) => {
                have.insert(id, s);
            }
            Err(err) => {
                failed.push(format!("{} attempt {}: no picture, rendering it again failed: {err:#}", id.0, id.1))
            }
        }
    }
    Ok(failed)
}

/// Where a report's pictures come from.
#[derive(Debug, Clone)]
pub struct Pictures<'a> {
    /// The cell's configuration (the camera and lighting that render a frame again).
    pub cfg: &'a CellConfig,
    /// The run's recording, its files in order (none: every frame is rendered again).
    pub recordings: &'a [PathBuf],
    /// Failed attempts shown per experiment at most.
    pub max_failures: usize,
}

/// An experiment's gallery: the attempts shown (indices into its rows), their pictures,
/// how many failures were left out, and why an attempt shown has no picture.
#[derive(Debug, Default)]
pub struct Gallery {
    pub shown: Vec<usize>,
    pub shots: HashMap<AttemptId, Shot>,
    pub left_out: usize,
    pub unpictured: Vec<String>,
}

/// The gallery of experiment `e`: pictures from the recording where it has the attempt,
/// rendered again for the others.
pub fn gallery(p: &Pictures, e: &Experiment, rows: &[AttemptRow]) -> anyhow::Result<Gallery> {
    let (shown, left_out) = chosen(rows, p.max_failures);
    let want: HashMap<AttemptId, &AttemptRow> =
        shown.iter().map(|&i| ((rows[i].key.clone(), rows[i].attempt), &rows[i])).collect();
    let jaw_m = glint_shared::robot::Sawyer::load()?.max_grasp_width_m();
    let mut shots = recorded(p.recordings, &e.name, &want, jaw_m)?;
    let unpictured = rendered(p.cfg, e, rows, &want, &mut shots, jaw_m)?;
    Ok(Gallery { shown, shots, left_out, unpictured })
}

#[cfg(test)]
mod tests {
    use super::*;
    use glint_shared::geometry::Pose;
    use glint_shared::msg::{Header, Intrinsics, SCHEMA_VERSION};
    use nalgebra::{Isometry3, UnitQuaternion};

    /// A 200 x 160 frame from a camera 0.5 m above the origin looking straight down
    /// (optical x along world x, y along world -y), depth 0.5 m except a hole left of the
    /// centre.
    fn frame() -> RgbdFrame {
        let (w, h) = (200u32, 160u32);
        let down = UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI);
        let pose = Pose::from_isometry(&Isometry3::from_parts(Vector3::new(0.0, 0.0, 0.5).into(), down));
        let mut depth = Vec::new();
        for v in 0..h {
            for u in 0..w {
                let hole = (80..95).contains(&u) && (70..90).contains(&v);
                depth.extend_from_slice(&(if hole { 0.0f32 } else { 0.5 + 0.0001 * u as f32 }).to_le_bytes());
            }
        }
        RgbdFrame {
            schema: SCHEMA_VERSION,
            header: Header::new(0, "camera_optical"),
            intrinsics: Intrinsics { width: w, height: h, fx: 400.0, fy: 400.0, cx: 100.0, cy: 80.0 },
            camera_pose: pose,
            rgb: vec![128; (3 * w * h) as usize],
            depth_m: depth,
            scenario: "standard".into(),
            seed: 1,
            scene_seed: 1,
            lux: 500.0,
        }
    }

    #[test]
    fn the_picture_is_centred_on_the_grasp_with_the_jaws_drawn_across_it_and_holes_marked() {
        let f = frame();
        // The grasp at the origin projects to the principal point; the window is 0.16 m
        // at 0.5 m: 128 frame pixels, one per picture pixel.
        let g = RowGrasp { x_m: 0.0, y_m: 0.0, angle_rad: 0.0, z_m: Some(0.0) };
        let s = shot(&f, Some(&g), false, 0.08, Source::Rendered).expect("shot");
        assert_eq!((s.colour.width(), s.colour.height(), s.whole), (CROP_PX, CROP_PX, false));
        // The closing axis along world x is a horizontal red line through the centre,
        // 0.08 m long = 64 pixels; the jaws vertical at its ends.
        let red = |img: &RgbImage, x: u32, y: u32| img.get_pixel(x, y).0 == FAILED;
        assert!(red(&s.colour, 64, 64) && red(&s.colour, 40, 64) && red(&s.depth, 88, 64));
        assert!(!red(&s.colour, 64 + 40, 64) && !red(&s.colour, 64, 64 + 10));
        assert!(red(&s.colour, 32, 64 - 8) && red(&s.colour, 96, 64 + 8), "the jaws stand across the axis");
        // The hole (frame columns 80..95, rows 70..90) is magenta at its place: picture
        // column = frame column - 36.
        assert_eq!(s.depth.get_pixel(80 - 36 + 2, 75 - 16).0, NO_READING);
        assert_ne!(s.depth.get_pixel(100, 20).0, NO_READING);
        // A held grasp is green; without a grasp the picture is the whole frame.
        let ok = shot(&f, Some(&g), true, 0.08, Source::Recording).expect("shot");
        assert_eq!(ok.colour.get_pixel(64, 64).0, HELD);
        let whole = shot(&f, None, false, 0.08, Source::Recording).expect("shot");
        assert!(whole.whole && whole.colour.pixels().all(|p| p.0 == [128; 3] || p.0 == OUTSIDE));
        // A frame whose buffers do not match its size is refused by name.
        let mut bad = frame();
        bad.rgb.pop();
        assert!(
            format!("{:#}", shot(&bad, Some(&g), false, 0.08, Source::Recording).expect_err("bad")).contains("rgb")
        );
    }

    #[test]
    fn every_failure_and_an_even_sample_of_successes_are_chosen() {
        let row = |i: u32, success: bool| AttemptRow {
            key: TrialKey { method: "m".into(), set: "s".into(), lighting: "standard".into(), trial: 0 },
            attempt: i,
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
            steps: Default::default(),
            wall_ms: 0.0,
        };
        // 10 failures, 100 successes.
        let rows: Vec<AttemptRow> = (0..110).map(|i| row(i, i % 11 != 0)).collect();
        let (all, left) = chosen(&rows, usize::MAX);
        assert_eq!(left, 0);
        assert_eq!(all.iter().filter(|&&i| !rows[i].success).count(), 10);
        assert_eq!(all.iter().filter(|&&i| rows[i].success).count(), SUCCESS_SAMPLE);
        // Four failures of ten, spread over the records (0, 22, 55, 77: every method of
        // a long experiment gets its share), six left out.
        let (some, left) = chosen(&rows, 4);
        let failed: Vec<usize> = some.into_iter().filter(|&i| !rows[i].success).collect();
        assert_eq!((failed, left), (vec![0, 22, 55, 77], 6));
        assert_eq!(SUCCESS_SAMPLE, 24);
    }
}
