//! Files people can open: colour PNG, 16-bit depth PNG in millimetres, a depth preview,
//! and the intrinsics and pose as JSON.

use std::path::{Path, PathBuf};

use image::{ImageBuffer, Luma, Rgb};

use glint_shared::msg::RgbdFrame;

use crate::CameraError;

fn write_err(p: &Path, e: impl std::fmt::Display) -> CameraError {
    CameraError::Write { path: p.display().to_string(), reason: e.to_string() }
}

/// Depth in mm as u16 (0 = no reading; clamped to 65535).
pub fn depth_mm(depth_m: &[f32]) -> Vec<u16> {
    depth_m
        .iter()
        .map(|d| if d.is_finite() && *d > 0.0 { (d * 1000.0).round().min(65535.0) as u16 } else { 0 })
        .collect()
}

/// A grey preview of depth: near is bright, holes are black; `range` in m.
pub fn depth_preview(depth_m: &[f32], range: (f32, f32)) -> Vec<u8> {
    depth_m
        .iter()
        .map(|d| {
            if *d <= 0.0 {
                0
            } else {
                (255.0 - 235.0 * ((d - range.0) / (range.1 - range.0)).clamp(0.0, 1.0)).round() as u8
            }
        })
        .collect()
}

/// Writes `<stem>_color.png`, `<stem>_depth.png` (u16 mm), `<stem>_depth_preview.png`
/// and `<stem>_camera.json` into `dir`; returns the paths.
pub fn save_frame(frame: &RgbdFrame, dir: &Path, stem: &str) -> Result<Vec<PathBuf>, CameraError> {
    frame.validate().map_err(CameraError::Scene)?;
    std::fs::create_dir_all(dir).map_err(|e| write_err(dir, e))?;
    let (w, h) = (frame.intrinsics.width, frame.intrinsics.height);
    let color = dir.join(format!("{stem}_color.png"));
    let img: ImageBuffer<Rgb<u8>, _> =
        ImageBuffer::from_raw(w, h, frame.rgb.clone()).ok_or_else(|| write_err(&color, "size mismatch"))?;
    img.save(&color).map_err(|e| write_err(&color, e))?;
    let depth = frame.depth_values();
    let dpath = dir.join(format!("{stem}_depth.png"));
    let dimg: ImageBuffer<Luma<u16>, _> =
        ImageBuffer::from_raw(w, h, depth_mm(&depth)).ok_or_else(|| write_err(&dpath, "size mismatch"))?;
    dimg.save(&dpath).map_err(|e| write_err(&dpath, e))?;
    let ppath = dir.join(format!("{stem}_depth_preview.png"));
    let pimg: ImageBuffer<Luma<u8>, _> = ImageBuffer::from_raw(w, h, depth_preview(&depth, (0.55, 0.75)))
        .ok_or_else(|| write_err(&ppath, "size mismatch"))?;
    pimg.save(&ppath).map_err(|e| write_err(&ppath, e))?;
    let jpath = dir.join(format!("{stem}_camera.json"));
    let meta = serde_json::json!({
        "width": w, "height": h,
        "fx": frame.intrinsics.fx, "fy": frame.intrinsics.fy, "cx": frame.intrinsics.cx, "cy": frame.intrinsics.cy,
        "depth_png": "uint16 millimetres along the optical axis, 0 = no reading",
        "camera_pose_world_from_optical": frame.camera_pose,
        "scenario": frame.scenario, "lux": frame.lux, "seed": frame.seed, "scene_seed": frame.scene_seed,
    });
    std::fs::write(&jpath, serde_json::to_string_pretty(&meta).unwrap_or_default())
        .map_err(|e| write_err(&jpath, e))?;
    Ok(vec![color, dpath, ppath, jpath])
}
