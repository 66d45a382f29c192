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
    frame.validate()?;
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

/// Writes the ground truth of a render beside its frame: `<stem>_truth_depth.png` (u16 mm
/// of the first surface along each ray, 0 = nothing), `<stem>_mask.png` (u16 object id,
/// 0 = no object), `<stem>_legend.json` (id -> object name and category) and
/// `<stem>_ir.png` (the 10-bit IR image the depth was matched from, in a u16 PNG).
pub fn save_truth(r: &crate::Render, dir: &Path, stem: &str) -> Result<Vec<PathBuf>, CameraError> {
    std::fs::create_dir_all(dir).map_err(|e| write_err(dir, e))?;
    let (w, h) = (r.width, r.height);
    let u16_png = |path: &Path, v: Vec<u16>| -> Result<(), CameraError> {
        let img: ImageBuffer<Luma<u16>, _> =
            ImageBuffer::from_raw(w, h, v).ok_or_else(|| write_err(path, "size mismatch"))?;
        img.save(path).map_err(|e| write_err(path, e))
    };
    let tpath = dir.join(format!("{stem}_truth_depth.png"));
    u16_png(&tpath, depth_mm(&r.truth_depth))?;
    // Render mask codes: 10 + i for object i; the file's ids are i + 1.
    let mpath = dir.join(format!("{stem}_mask.png"));
    u16_png(&mpath, r.mask.iter().map(|m| if *m >= 10 { m - 9 } else { 0 }).collect())?;
    let ipath = dir.join(format!("{stem}_ir.png"));
    u16_png(&ipath, r.ir.clone())?;
    let lpath = dir.join(format!("{stem}_legend.json"));
    let legend: serde_json::Map<String, serde_json::Value> = r
        .objects
        .iter()
        .zip(&r.categories)
        .enumerate()
        .map(|(i, (name, cat))| ((i + 1).to_string(), serde_json::json!({ "name": name, "category": cat.as_str() })))
        .collect();
    let meta = serde_json::json!({
        "mask_png": "uint16 object id per pixel (0 = table, wall, robot or nothing)",
        "truth_depth_png": "uint16 millimetres along the optical axis to the first surface, 0 = nothing",
        "ir_png": "uint16 holding the 10-bit IR image under the projector",
        "objects": legend,
    });
    std::fs::write(&lpath, serde_json::to_string_pretty(&meta).unwrap_or_default())
        .map_err(|e| write_err(&lpath, e))?;
    Ok(vec![tpath, mpath, lpath, ipath])
}
