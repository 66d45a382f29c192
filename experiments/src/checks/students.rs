//! `glint check students`.

use std::path::Path;

use glint_shared::config::CellConfig;
use glint_shared::paths::resolve;

use crate::models::load_weights;

/// `glint check students`: RGB-ST's top grasp on the real PrimeSense colour frames (the
/// table plane estimated from each frame's depth, so that the colour can be put on the
/// grid): how many lie on the object's segmask. No target: sim-to-real for colour is the
/// open question.
pub fn check_students(cfg: &CellConfig, dir: &Path) -> anyhow::Result<bool> {
    use glint_perception::{Perception, Policy};
    use glint_shared::msg::{Header, RgbdFrame, SCHEMA_VERSION};
    let teacher = load_weights(&resolve(&cfg.perception.teacher_weights))?;
    let rgb = glint_perception::net::Weights::load(&resolve(&cfg.perception.rgb_st_weights))?;
    let p = Perception::new(cfg, &teacher)?.with_students(Some(&rgb), None)?;
    let (mut on, mut n) = (0, 0);
    for f in crate::checks::real::read_frames(dir)? {
        let Some(colour) = f.colour.clone() else { continue };
        let k = f.intrinsics;
        let pose = glint_perception::heightmap::pose_from_table(&f.depth, &k)?;
        let frame = RgbdFrame {
            schema: SCHEMA_VERSION,
            header: Header::new(f.index as u64, "camera_optical"),
            intrinsics: k,
            camera_pose: glint_shared::geometry::Pose::from_isometry(&pose),
            rgb: colour,
            depth_m: f.depth.iter().flat_map(|d| d.to_le_bytes()).collect(),
            scenario: "real".into(),
            seed: 0,
            scene_seed: 0,
            lux: 0.0,
        };
        let c = p.propose(&frame, "rgb-st", Policy::Argmax)?;
        let [u, v] = c.pixel;
        let hit = c.grasp.is_some() && f.on_mask(c.pixel);
        println!(
            "  real frame {}: RGB-ST top grasp at pixel ({u:.0}, {v:.0}), p {:.3}: {}",
            f.index,
            c.quality,
            if hit { "on the object" } else { "off the object" }
        );
        on += hit as usize;
        n += 1;
    }
    println!("summary: RGB-ST's top grasp on the segmask in {on}/{n} real colour frames (no target)");
    Ok(n > 0)
}
