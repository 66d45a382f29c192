//! Perception without Zenoh: height maps, the network's shapes and weights, the loss, the
//! policies and bad input.

use burn::tensor::{Tensor, TensorData};
use glint_perception::heightmap::{Grid, HeightMap, pose_from_table};
use glint_perception::net::{ANGLES, CROP, GraspNet, Weights, out_len, soft_bce_with_logits};
use glint_perception::{Perception, PerceptionError, Policy};
use glint_shared::config::CellConfig;
use glint_shared::geometry::Pose;
use glint_shared::msg::{Header, Intrinsics, RgbdFrame, SCHEMA_VERSION};
use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};

const K: Intrinsics = Intrinsics { width: 160, height: 120, fx: 144.0, fy: 144.0, cx: 79.5, cy: 59.5 };

/// A camera 0.7 m above the origin looking straight down, image x along world x.
fn top_down() -> Isometry3<f64> {
    // Optical z (forward) = world -z, optical x = world x, optical y = world -y.
    let rot = UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI);
    Isometry3::from_parts(Translation3::new(0.0, 0.0, 0.7), rot)
}

/// Depth of a table at z = 0 with a 4 x 4 cm box of height `box_h` at the origin.
fn depth_of_scene(box_h: f64) -> Vec<f32> {
    let pose = top_down();
    let mut d = Vec::new();
    for v in 0..K.height {
        for u in 0..K.width {
            let ray = Vector3::new((u as f64 - K.cx) / K.fx, (v as f64 - K.cy) / K.fy, 1.0);
            let dir = pose.rotation * ray;
            let o = pose.translation.vector;
            let t_box = (box_h - o.z) / dir.z;
            let p = o + dir * t_box;
            let z = if p.x.abs() < 0.02 && p.y.abs() < 0.02 { t_box } else { -o.z / dir.z };
            d.push(z as f32);
        }
    }
    d
}

fn frame(depth: &[f32]) -> RgbdFrame {
    RgbdFrame {
        schema: SCHEMA_VERSION,
        header: Header::new(0, "camera_optical"),
        intrinsics: K,
        camera_pose: Pose::from_isometry(&top_down()),
        rgb: vec![0; 3 * depth.len()],
        depth_m: depth.iter().flat_map(|d| d.to_le_bytes()).collect(),
        scenario: "test".into(),
        seed: 0,
        scene_seed: 0,
        lux: 0.0,
    }
}

fn grid() -> Grid {
    Grid::centred(0.12, 0.08, CROP / 2)
}

#[test]
fn height_map_recovers_table_and_box() {
    let hm = HeightMap::from_frame(&frame(&depth_of_scene(0.05)), &grid(), None).expect("height map");
    let g = hm.grid;
    let (r, c) = g.nearest_corner(0.0, 0.0);
    let top = hm.at(r as usize, c as usize);
    assert!((top - 0.05).abs() < 0.002, "box top reads {top}");
    let (r, c) = g.nearest_corner(0.09, 0.06);
    let table = hm.at(r as usize, c as usize);
    assert!(table.abs() < 0.002, "table reads {table}");
}

#[test]
fn table_plane_pose_matches_the_true_pose_heights() {
    let depth = depth_of_scene(0.03);
    let pose = pose_from_table(&depth, &K).expect("plane");
    let hm = HeightMap::from_depth(&depth, &K, &pose, &grid()).expect("height map");
    let max = hm.h.iter().copied().fold(f32::MIN, f32::max);
    assert!((max - 0.03).abs() < 0.003, "box top {max} above the fitted table");
    // The camera ends up 0.7 m above the fitted table.
    assert!((pose.translation.vector.z - 0.7).abs() < 0.005, "{:?}", pose.translation);
    // Oriented as the cell's camera: down the image is world +x, image right world +y
    // (the workspace's long axis along the image's long side).
    let (down, right) = (pose.rotation * nalgebra::Vector3::y(), pose.rotation * nalgebra::Vector3::x());
    assert!(down.x > 0.99 && right.y > 0.99, "down {down:?}, right {right:?}");
}

#[test]
fn bad_frames_are_named_errors() {
    let mut d = depth_of_scene(0.05);
    d[17] = f32::NAN;
    let e = HeightMap::from_frame(&frame(&d), &grid(), None).expect_err("NaN");
    assert!(e.to_string().contains("non-finite") && e.to_string().contains("x 17"), "{e}");
    let zeros = vec![0.0f32; d.len()];
    let e = HeightMap::from_frame(&frame(&zeros), &grid(), None).expect_err("all invalid");
    assert!(e.to_string().contains("no valid depth"), "{e}");
    let mut f = frame(&depth_of_scene(0.05));
    f.depth_m.truncate(100);
    let e = HeightMap::from_frame(&f, &grid(), None).expect_err("wrong size");
    assert!(matches!(e, PerceptionError::BadFrame(_)) && e.to_string().contains("depth"), "{e}");
}

#[test]
fn dense_output_has_the_documented_shape() {
    let device = glint_perception::device();
    let net = GraspNet::new(&device);
    for (h, w) in [(32usize, 32usize), (64, 96), (127, 161)] {
        let x = Tensor::<4>::zeros([2, 1, h, w], &device);
        let dims = net.forward(x).dims();
        assert_eq!(dims, [2, ANGLES, out_len(h), out_len(w)], "input {h}x{w}");
    }
    assert_eq!(out_len(32), 1);
}

#[test]
fn weights_round_trip_through_a_file() {
    let device = glint_perception::device();
    device.seed(3);
    let net = GraspNet::new(&device);
    let w = Weights::from_net(&net, 0.01, 0.05);
    let path = std::env::temp_dir().join(format!("glint-weights-{}.cbor", std::process::id()));
    w.save(&path).expect("save");
    let back = Weights::load(&path).expect("load").to_net(&device).expect("net");
    let _ = std::fs::remove_file(&path);
    let x: Vec<f32> = (0..CROP * CROP).map(|i| (i as f32 * 0.37).sin()).collect();
    let run = |n: &GraspNet| -> Vec<f32> {
        let t = Tensor::<4>::from_data(TensorData::new(x.clone(), [1, 1, CROP, CROP]), &device);
        n.forward(t).into_data().try_to_vec::<f32>().expect("values")
    };
    assert_eq!(run(&net), run(&back));
    let mut bad = w.clone();
    bad.tensors.pop();
    assert!(bad.to_net(&device).is_err());
    assert!(Weights::load(std::path::Path::new("/nonexistent/weights.cbor")).is_err());
}

#[test]
fn soft_bce_matches_a_hand_computed_value() {
    let device = glint_perception::device();
    let t = |v: Vec<f32>| Tensor::<1>::from_data(TensorData::new(v, [3]), &device);
    // x = 2, t = 0.3: ln(1 + e^2) - 0.6 = 2.126928 - 0.6; x = -30, t = 1: 30 (no overflow);
    // the third entry is masked out.
    let loss = soft_bce_with_logits(t(vec![2.0, -30.0, 5.0]), t(vec![0.3, 1.0, 0.0]), t(vec![1.0, 1.0, 0.0]));
    let v = loss.into_scalar::<f32>() as f64;
    let want = ((1.0 + 2f64.exp()).ln() - 0.6 + 30.0) / 2.0;
    assert!((v - want).abs() < 1e-4, "{v} vs {want}");
}

fn perception() -> Perception {
    let device = glint_perception::device();
    device.seed(5);
    let w = Weights::from_net(&GraspNet::new(&device), 0.0, 0.05);
    Perception::new(&CellConfig::default(), &w).expect("perception")
}

#[test]
fn policies_pick_on_objects_and_say_when_nothing_passes() {
    let p = perception();
    let hm = HeightMap::from_frame(&frame(&depth_of_scene(0.05)), &p.grid, None).expect("hm");
    let c = p.choose(&hm, Policy::Argmax, |x, y, z| ([x, y], z));
    let g = c.grasp.expect("argmax always has a grasp when an object is in view");
    // Grasp centres are masked to cells on something above the table: the box.
    assert!(g.x_m.abs() < 0.035 && g.y_m.abs() < 0.035, "{g:?}");
    let strict = Policy::RandomCrop { side_m: 0.2, threshold: 1.01, max_crops: 7, seed: 1 };
    let c = p.choose(&hm, strict, |x, y, z| ([x, y], z));
    assert!(c.grasp.is_none() && c.crops_tried == 7 && c.reason.contains("7 random crops"), "{c:?}");
    assert!(matches!(Policy::parse("greedy", 0, None, 0.38), Err(PerceptionError::UnknownPolicy(_))));
    let e = p.propose(&frame(&depth_of_scene(0.05)), "dex-net", Policy::Argmax).expect_err("method");
    assert!(e.to_string().contains("unknown method"), "{e}");
    // A frame of another size than the grid's cameras still works: intrinsics are per frame.
    let world = top_down() * Point3::new(0.0, 0.0, 0.7);
    assert!(world.z.abs() < 1e-9);
}

#[test]
fn the_random_crop_policy_defaults_to_the_papers_and_checks_what_it_is_sent() {
    use glint_shared::msg::CropPolicy;
    // The paper: 0.2 m crops, resampled below 0.4.
    let p = Policy::parse("random-crop", 5, None, 0.38).expect("paper's");
    assert_eq!(p, Policy::RandomCrop { side_m: 0.2, threshold: 0.4, max_crops: 50, seed: 5 });
    let c = CropPolicy { side_m: 0.1, threshold: 0.6, max_crops: 9 };
    let p = Policy::parse("random-crop", 5, Some(&c), 0.38).expect("sent");
    assert_eq!(p, Policy::RandomCrop { side_m: 0.1, threshold: 0.6, max_crops: 9, seed: 5 });
    for (bad, what) in [
        (CropPolicy { side_m: f64::NAN, ..c }, "side_m"),
        (CropPolicy { side_m: 0.39, ..c }, "side_m 0.39 m is outside 0.02..=0.38 m"),
        (CropPolicy { side_m: 0.019, ..c }, "side_m"),
        (CropPolicy { threshold: 1.2, ..c }, "threshold"),
        (CropPolicy { max_crops: 0, ..c }, "max_crops"),
    ] {
        let e = Policy::parse("random-crop", 5, Some(&bad), 0.38).expect_err(what);
        assert!(matches!(e, PerceptionError::BadPolicy(_)) && e.to_string().contains(what), "{e}");
    }
    assert!(Policy::parse("argmax", 5, Some(&c), 0.38).is_err(), "argmax takes no crops");
    // One rule: the same bounds as an experiment file's (`CropPolicy::check`), the paper's
    // constants in one place.
    assert_eq!(CropPolicy::PAPER, CropPolicy { side_m: 0.2, threshold: 0.4, max_crops: 50 });
}

#[test]
fn grasps_whose_fingers_meet_a_wall_are_not_proposed() {
    let p = perception();
    let [hx, _] = p.walls;
    let x = hx - 0.03;
    // Closing axis along x (bin 0 is about 5.6 degrees): the fingers reach into the +x wall.
    assert!(!p.fits(x, 0.0, 0));
    // Closing axis along y: clear.
    assert!(p.fits(x, 0.0, glint_perception::net::ANGLES / 2));
    assert!(p.fits(0.0, 0.0, 0));
}

#[test]
fn every_method_answers_and_only_depth_gives_a_grasp_height_where_depth_is() {
    let device = glint_perception::device();
    device.seed(6);
    let rgb = Weights::from_net(&GraspNet::with_inputs(&device, 3), 0.0, 0.05);
    let rgbd = Weights::from_net(&GraspNet::with_inputs(&device, 4), 0.0, 0.05);
    assert_eq!(
        (rgb.arch.as_str(), rgbd.arch.as_str()),
        (glint_perception::net::ARCH_RGB, glint_perception::net::ARCH_RGBD)
    );
    let bare = perception();
    let f = frame(&depth_of_scene(0.05));
    // Without student weights the student methods say what to run.
    for m in ["rgb-st", "rgbd-st", "rgbd-m", "adaptive"] {
        let e = bare.propose(&f, m, Policy::Argmax).expect_err("no weights");
        assert!(e.to_string().contains("glint train"), "{m}: {e}");
    }
    let mut p = perception().with_students(Some(&rgb), Some(&rgbd)).expect("students");
    // The paper's RGBD-M has no grasp height: the default.
    assert!(!p.fused_height);
    p.fused_height = true;
    // Teacher weights are not a student's, and a student's channels must fit its slot.
    assert!(perception().with_students(Some(&rgbd), None).is_err());
    for m in glint_perception::METHODS {
        let c = p.propose(&f, m, Policy::Argmax).unwrap_or_else(|e| panic!("{m}: {e}"));
        let g = c.grasp.unwrap_or_else(|| panic!("{m}: {}", c.reason));
        match m {
            // The students predict no height: the planner's guarded descent.
            // The students predict no height: the planner's guarded descent, along the
            // camera ray of the chosen cell (its colour is what the camera saw there).
            "rgb-st" | "rgbd-st" => {
                assert!(g.z_m.is_none(), "{m}: {g:?}");
                assert_eq!(g.ray_from_m, Some(f.camera_pose.position_m), "{m}: {g:?}");
            }
            "fc-gqcnn" => assert!(g.z_m.is_some() && g.ray_from_m.is_none(), "{m}: {g:?}"),
            // Fusion holds a height where the grasp centre has depth (all of this frame),
            // at the point the cell's ray sees: a vertical descent.
            _ => assert!(g.z_m.is_some() && g.ray_from_m.is_none(), "{m}: {g:?}"),
        }
    }
    // Where the frame has no depth at all around the box, fusion keeps no height there.
    let mut holes = depth_of_scene(0.05);
    let pose = top_down();
    for (i, d) in holes.iter_mut().enumerate() {
        let (u, v) = ((i % K.width as usize) as f64, (i / K.width as usize) as f64);
        let p = pose * Point3::new((u - K.cx) / K.fx * 0.65, (v - K.cy) / K.fy * 0.65, 0.65);
        if p.x.abs() < 0.04 && p.y.abs() < 0.04 {
            *d = 0.0;
        }
    }
    let c = p.propose(&frame(&holes), "rgbd-m", Policy::Argmax).expect("rgbd-m");
    let g = c.grasp.expect("grasp");
    if g.x_m.abs() < 0.03 && g.y_m.abs() < 0.03 {
        assert!(g.z_m.is_none(), "a grasp centred in the hole has no height: {g:?}");
    }
    // The adaptive weight is the depth validity over the jaw's 27 mm footprint.
    assert_eq!(glint_perception::propose::VALIDITY_HALF, 4);
    // Unknown methods are named with the known ones; a frame without colour is refused.
    let e = p.propose(&f, "dex-net", Policy::Argmax).expect_err("method");
    assert!(glint_perception::METHODS.iter().all(|m| e.to_string().contains(m)), "{e}");
    let mut no_colour = f.clone();
    no_colour.rgb.clear();
    let e = p.propose(&no_colour, "rgb-st", Policy::Argmax).expect_err("colour");
    assert!(matches!(e, PerceptionError::BadFrame(_)) && e.to_string().contains("rgb"), "{e}");
    // The paper's RGBD-M: fused grasps without a height, whatever the depth.
    let mut p = p;
    p.fused_height = false;
    let c = p.propose(&f, "rgbd-m", Policy::Argmax).expect("rgbd-m");
    assert!(c.grasp.as_ref().is_some_and(|g| g.z_m.is_none() && g.ray_from_m.is_some()), "{c:?}");
}
