//! An attempt's pictures: the colour and the depth of the table around its grasp, the
//! grasp drawn on both (the closing axis across the open jaws, the jaws at its ends).

use anyhow::Context;
use image::{Rgb, RgbImage};
use nalgebra::{Point3, Vector3};

use glint_shared::msg::RgbdFrame;

use crate::runner::store::RowGrasp;

/// Side of the square of table around a grasp that a picture shows, metres.
pub const CROP_M: f64 = 0.16;
/// Side of a picture, pixels.
pub const CROP_PX: u32 = 128;
/// Half the length of a jaw drawn at each end of the closing axis, metres.
const JAW_HALF_M: f64 = 0.012;
/// Depth without a reading.
pub const NO_READING: [u8; 3] = [255, 0, 255];
const HELD: [u8; 3] = [40, 220, 80];
const FAILED: [u8; 3] = [240, 40, 40];
/// Outside the frame.
const OUTSIDE: [u8; 3] = [60, 60, 60];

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
}
