//! Real RGB-D frames on disk (for instance the five PrimeSense frames beside the
//! project): `depth_N.npy` (float32 metres), `segmask_N.png` (object = 255), optional
//! `color_N.png`, and the sensor's intrinsics from a file next to them, so that frames of
//! any sensor can be read:
//! - `*.intr`: the JSON written by Berkeley's perception/autolab_core `CameraIntrinsics`
//!   (`_fx`, `_fy`, `_cx`, `_cy`, `_width`, `_height`);
//! - `intrinsics.json`: `{"fx", "fy", "cx", "cy", "width", "height"}`.

use std::path::{Path, PathBuf};

use anyhow::Context;

use glint_shared::msg::Intrinsics;

/// Where the real PrimeSense frames are expected (never in the repository, for their
/// licence): `$GLINT_REAL_FRAMES`, else `real-primesense` in the data directory
/// ([`glint_shared::paths::data_dir`]) when it is there, else
/// `../shared/data/real-primesense` from the working directory (a checkout beside the
/// project's shared folder).
pub fn real_frames_dir() -> PathBuf {
    if let Some(p) = std::env::var_os("GLINT_REAL_FRAMES").filter(|p| !p.is_empty()) {
        return PathBuf::from(p);
    }
    glint_shared::paths::data_dir()
        .map(|d| d.join("real-primesense"))
        .filter(|d| d.exists())
        .unwrap_or_else(|| PathBuf::from("../shared/data/real-primesense"))
}

/// Reads a little-endian float32 `.npy` (v1/v2 header), returning its values.
pub fn read_npy_f32(path: &Path) -> anyhow::Result<Vec<f32>> {
    let b = std::fs::read(path).with_context(|| format!("reading {}", path.display()))?;
    anyhow::ensure!(b.len() > 12 && &b[..6] == b"\x93NUMPY", "{}: not a .npy file", path.display());
    let (hl, start) = if b[6] == 1 {
        (u16::from_le_bytes([b[8], b[9]]) as usize, 10)
    } else {
        (u32::from_le_bytes([b[8], b[9], b[10], b[11]]) as usize, 12)
    };
    anyhow::ensure!(b.len() >= start + hl, "{}: truncated header", path.display());
    let header = std::str::from_utf8(&b[start..start + hl])?;
    anyhow::ensure!(header.contains("'<f4'"), "{}: dtype is not little-endian float32: {header}", path.display());
    anyhow::ensure!(header.contains("'fortran_order': False"), "{}: Fortran order is not supported", path.display());
    Ok(b[start + hl..].chunks_exact(4).map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]])).collect())
}

/// Intrinsics from the text of an `.intr` or `intrinsics.json` file.
pub fn parse_intrinsics(text: &str, what: &str) -> anyhow::Result<Intrinsics> {
    let v: serde_json::Value = serde_json::from_str(text).with_context(|| format!("{what}: not JSON"))?;
    let get = |k: &str| -> anyhow::Result<f64> {
        v.get(k)
            .or_else(|| v.get(format!("_{k}")))
            .and_then(|x| x.as_f64())
            .with_context(|| format!("{what}: no number `{k}` (or `_{k}`)"))
    };
    let (fx, fy, cx, cy, w, h) = (get("fx")?, get("fy")?, get("cx")?, get("cy")?, get("width")?, get("height")?);
    anyhow::ensure!(
        fx.is_finite() && fy.is_finite() && fx > 0.0 && fy > 0.0,
        "{what}: focal lengths fx = {fx}, fy = {fy} must be positive"
    );
    anyhow::ensure!(cx.is_finite() && cy.is_finite(), "{what}: principal point ({cx}, {cy}) is not finite");
    anyhow::ensure!(
        (1.0..=8192.0).contains(&w) && (1.0..=8192.0).contains(&h) && w.fract() == 0.0 && h.fract() == 0.0,
        "{what}: image size {w} x {h} is not a whole number of pixels in 1..8192"
    );
    Ok(Intrinsics { width: w as u32, height: h as u32, fx, fy, cx, cy })
}

/// The intrinsics file of a frame folder: `intrinsics.json`, else the one `*.intr`.
pub fn read_intrinsics(dir: &Path) -> anyhow::Result<Intrinsics> {
    let json = dir.join("intrinsics.json");
    let path = if json.exists() {
        json
    } else {
        let mut intr: Vec<PathBuf> = std::fs::read_dir(dir)
            .with_context(|| format!("reading {}", dir.display()))?
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.extension().is_some_and(|e| e == "intr"))
            .collect();
        intr.sort();
        anyhow::ensure!(
            !intr.is_empty(),
            "{}: no intrinsics file (intrinsics.json or *.intr) beside the frames",
            dir.display()
        );
        anyhow::ensure!(intr.len() == 1, "{}: more than one *.intr file: {intr:?}", dir.display());
        intr.remove(0)
    };
    let text = std::fs::read_to_string(&path).with_context(|| format!("reading {}", path.display()))?;
    parse_intrinsics(&text, &path.display().to_string())
}

/// One real frame: depth (m, row-major), the object mask and the intrinsics.
#[derive(Debug, Clone)]
pub struct RealFrame {
    pub index: usize,
    pub intrinsics: Intrinsics,
    pub depth: Vec<f32>,
    /// true = object.
    pub mask: Vec<bool>,
    /// 8-bit RGB from `color_N.png`, when the folder has it.
    pub colour: Option<Vec<u8>>,
}

/// An image of the frame's size, or an error naming the file and both sizes.
fn open_sized(path: &Path, k: &Intrinsics) -> anyhow::Result<image::DynamicImage> {
    let img = image::open(path).with_context(|| format!("reading {}", path.display()))?;
    anyhow::ensure!(
        (img.width(), img.height()) == (k.width, k.height),
        "{} is {} x {}, not {} x {}",
        path.display(),
        img.width(),
        img.height(),
        k.width,
        k.height
    );
    Ok(img)
}

/// Frame `i` of a folder, checked against the folder's intrinsics.
pub fn read_frame(dir: &Path, i: usize) -> anyhow::Result<RealFrame> {
    let k = read_intrinsics(dir)?;
    let n = (k.width * k.height) as usize;
    let depth = read_npy_f32(&dir.join(format!("depth_{i}.npy")))?;
    anyhow::ensure!(
        depth.len() == n,
        "depth_{i}.npy has {} values, not {} x {} as the intrinsics say",
        depth.len(),
        k.width,
        k.height
    );
    let m = open_sized(&dir.join(format!("segmask_{i}.png")), &k)?.to_luma8();
    let cpath = dir.join(format!("color_{i}.png"));
    let colour = if cpath.exists() { Some(open_sized(&cpath, &k)?.to_rgb8().into_raw()) } else { None };
    Ok(RealFrame { index: i, intrinsics: k, depth, mask: m.pixels().map(|p| p.0[0] > 127).collect(), colour })
}

impl RealFrame {
    /// Whether image point `pixel` lies on the object's segmask (false outside the image).
    pub fn on_mask(&self, [u, v]: [f64; 2]) -> bool {
        let k = &self.intrinsics;
        u >= 0.0
            && v >= 0.0
            && (u as u32) < k.width
            && (v as u32) < k.height
            && self.mask[v as usize * k.width as usize + u as usize]
    }
}

/// Every frame 0, 1, ... of a folder until the first missing `depth_N.npy`.
pub fn read_frames(dir: &Path) -> anyhow::Result<Vec<RealFrame>> {
    let mut out = Vec::new();
    while dir.join(format!("depth_{}.npy", out.len())).exists() {
        out.push(read_frame(dir, out.len())?);
    }
    anyhow::ensure!(!out.is_empty(), "{}: no depth_0.npy", dir.display());
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn intrinsics_come_from_either_file_format_and_bad_ones_are_named() {
        let intr = r#"{"_cy": 239.5, "_cx": 319.5, "_fy": 525.0, "_height": 480, "_fx": 525.0, "_width": 640, "_skew": 0.0, "_K": 0, "_frame": "primesense_overhead"}"#;
        let k = parse_intrinsics(intr, "a.intr").expect("intr");
        assert_eq!((k.width, k.height, k.fx, k.cy), (640, 480, 525.0, 239.5));
        let j = r#"{"fx": 610.0, "fy": 611.0, "cx": 320.0, "cy": 240.0, "width": 848, "height": 480}"#;
        let k = parse_intrinsics(j, "intrinsics.json").expect("json");
        assert_eq!((k.width, k.fx, k.fy), (848, 610.0, 611.0));
        let e = parse_intrinsics(r#"{"fx": 1, "fy": 1, "cx": 0, "cy": 0, "width": 64}"#, "x.json").unwrap_err();
        assert!(e.to_string().contains("height"), "{e}");
        let e =
            parse_intrinsics(r#"{"fx": -5, "fy": 1, "cx": 0, "cy": 0, "width": 64, "height": 4}"#, "x").unwrap_err();
        assert!(e.to_string().contains("positive"), "{e}");
        assert!(parse_intrinsics("not json", "y").unwrap_err().to_string().contains("not JSON"));
    }

    #[test]
    fn a_folder_without_an_intrinsics_file_is_an_error_naming_it() {
        let dir = std::env::temp_dir().join(format!("glint-intr-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("dir");
        let e = read_intrinsics(&dir).unwrap_err();
        assert!(e.to_string().contains("no intrinsics file"), "{e}");
        std::fs::write(
            dir.join("intrinsics.json"),
            r#"{"fx": 500, "fy": 500, "cx": 1.5, "cy": 1.5, "width": 4, "height": 4}"#,
        )
        .expect("write");
        assert_eq!(read_intrinsics(&dir).expect("reads").width, 4);
        std::fs::remove_dir_all(&dir).ok();
    }
}
