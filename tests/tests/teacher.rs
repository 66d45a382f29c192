//! The shipped teacher weights: they load, and on the five real PrimeSense frames beside the
//! project (`../shared/data/real-primesense`, or `GLINT_REAL_FRAMES`) the top grasp lies on
//! the object's segmask in at least 4 of 5. When the frames are absent the test says so on
//! stderr and checks only the weights.

use glint_experiments::checks::teacher::real_frame_grasps;
use glint_experiments::models::load_weights;
use glint_shared::config::CellConfig;
use glint_shared::paths::resolve;

#[test]
fn shipped_weights_grasp_the_object_in_real_frames() {
    let cfg = glint_tests::checkout_config();
    let w = load_weights(&resolve(&cfg.perception.teacher_weights)).expect("shipped teacher weights");
    assert_eq!(w.arch, glint_perception::net::ARCH);
    let dir = glint_tests::real_frames();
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

#[test]
fn teacher_data_and_training_are_deterministic_for_a_seed() {
    use glint_experiments::data::teacher::{DataArgs, make_data};
    use glint_perception::train::{TrainConfig, train};
    let cfg = CellConfig::default();
    let args = DataArgs { out: std::path::PathBuf::new(), scenes: 7, per_scene: 24, seed: 42, threads: 2 };
    let a = make_data(&cfg, &args).expect("data");
    let b = make_data(&cfg, &DataArgs { threads: 1, ..args.clone() }).expect("data again");
    assert!(a.samples.len() > 100, "{} samples", a.samples.len());
    assert_eq!(a.samples, b.samples, "same seed, same labelled grasps (thread count aside)");
    assert_eq!(a.maps, b.maps, "same seed, same height maps");
    let tc = TrainConfig { epochs: 1, batch: 16, ..TrainConfig::default() };
    let (wa, ma) = train(&a, &tc, |_| {}).expect("train");
    let (wb, mb) = train(&b, &tc, |_| {}).expect("train again");
    let bytes =
        |w: &glint_perception::net::Weights| w.tensors.iter().flat_map(|t| t.values.clone()).collect::<Vec<u8>>();
    assert_eq!(bytes(&wa), bytes(&wb), "same seed, same weights");
    assert_eq!(format!("{ma:?}"), format!("{mb:?}"), "same seed, same metrics");
    // Save and load round trip of the data folder.
    let dir = std::env::temp_dir().join(format!("glint-teacher-data-{}", std::process::id()));
    a.save(&dir).expect("save");
    let back = glint_perception::dataset::Dataset::load(&dir).expect("load");
    let _ = std::fs::remove_dir_all(&dir);
    assert_eq!(back.samples, a.samples);
    assert!(back.maps.iter().zip(&a.maps).all(|(x, y)| x.iter().zip(y).all(|(p, q)| (p - q).abs() <= 0.6e-4)));
    // A missing folder is a named error.
    let e =
        glint_perception::dataset::Dataset::load(std::path::Path::new("/nonexistent/teacher")).expect_err("missing");
    assert!(e.to_string().contains("manifest.json"), "{e}");
}
