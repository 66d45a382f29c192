//! The shipped teacher weights: they load, and on the five real PrimeSense frames beside the
//! project (`../shared/data/real-primesense`, or `GLINT_REAL_FRAMES`) the top grasp lies on
//! the object's segmask in at least 4 of 5. When the frames are absent the test says so on
//! stderr and checks only the weights.

use glint_experiments::teacher::{load_weights, real_frame_grasps, real_frames_dir, resolve};
use glint_shared::config::CellConfig;

#[test]
fn shipped_weights_grasp_the_object_in_real_frames() {
    let cfg = CellConfig::default();
    let w = load_weights(&resolve(&cfg.perception.teacher_weights)).expect("shipped teacher weights");
    assert_eq!(w.arch, glint_perception::net::ARCH);
    let dir = real_frames_dir();
    if !dir.join("depth_0.npy").exists() {
        eprintln!(
            "REAL FRAMES ABSENT: {} has no depth_0.npy; the real-frame check did NOT run (set GLINT_REAL_FRAMES)",
            dir.display()
        );
        return;
    }
    let r = real_frame_grasps(&cfg, &w, &dir).expect("real frames");
    let on = r.iter().filter(|x| x.2).count();
    eprintln!("real frames: top grasp on the segmask in {on}/5: {r:?}");
    assert!(on >= 4, "top grasp on the object in only {on}/5 real frames: {r:?}");
}
