//! The inference pass (`glint_perception::infer`) against burn's forward pass on the
//! shipped networks and rendered frames: the score maps agree to about 1e-6 and the
//! proposals' grasps are the same (the policy's choice, not only the maps); each short
//! cut of a proposal chooses as the whole dense path does.

use glint_perception::Policy;
use glint_perception::heightmap::HeightMap;
use glint_perception::policy::depth_bins;
use glint_shared::msg::ObjectSelection;

fn max_diff(a: &[f32], b: &[f32]) -> f32 {
    assert_eq!(a.len(), b.len());
    a.iter().zip(b).map(|(x, y)| (x - y).abs()).fold(0.0, f32::max)
}

fn argmax(p: &[f32]) -> usize {
    (0..p.len()).max_by(|&i, &j| p[i].total_cmp(&p[j])).unwrap_or(0)
}

#[test]
fn the_shipped_networks_score_rendered_frames_as_burn_does() {
    let cfg = glint_tests::checkout_config();
    let p = glint_experiments::models::load_perception(&cfg).expect("the shipped networks");
    let (rgb, rgbd) = (p.rgb_st.as_ref().expect("RGB-ST"), p.rgbd_st.as_ref().expect("RGBD-ST"));
    let home = glint_planner::Planner::new(&cfg).expect("planner").home;
    let renderer = glint_camera::Renderer::new(&cfg).expect("renderer");
    for (seed, set) in [(3, "test-opaque"), (4, "test-transparent"), (5, "test-specular")] {
        let scene = glint_arm::ArmSim::new(&cfg, home)
            .reset(seed, &ObjectSelection::FromSet { set: set.into(), count: 5 })
            .expect("scene");
        let frame = renderer.frame(
            &renderer.render(&scene, "standard", seed, None).expect("render"),
            "standard",
            seed,
            seed,
            0,
        );
        let hm = HeightMap::from_frame(&frame, &p.grid, None).expect("height map");
        let zs = depth_bins(&hm, p.min_tcp_m);
        let (fast, slow) = (p.teacher.score(&hm, &zs), p.teacher.score_burn(&hm, &zs));
        let d = max_diff(&fast.p, &slow.p);
        assert!(d < 1e-5, "{set}: the teacher's maps differ by {d}");
        assert_eq!(argmax(&fast.p), argmax(&slow.p), "{set}: the teacher's best cell");
        let colour = glint_perception::colour::ColourMap::from_frame(&frame, &p.grid).expect("colour");
        for s in [rgb, rgbd] {
            let (fast, slow) =
                (s.score(&colour, Some(&hm)).expect("student"), s.score_burn(&colour, Some(&hm)).expect("student"));
            let d = max_diff(&fast, &slow);
            assert!(d < 1e-5, "{set}: the {}-channel student's maps differ by {d}", s.channels);
            assert_eq!(argmax(&fast), argmax(&slow), "{set}: the {}-channel student's best cell", s.channels);
        }
        eprintln!("{set}: teacher maps within {d:.2e}");
        // FC-GQCNN scores only the cells a grasp may be centred on: the same choice and the
        // same published map as from the whole map, under both policies.
        let objects = glint_perception::propose::object_mask(&hm, p.min_object_m);
        let step = zs[1] - zs[0];
        let whole = p.dense_of(&frame, &hm, glint_perception::Method::FcGqcnn).expect("dense");
        let project = |x: f64, y: f64, z: f64| ([x, y], z);
        for policy in [Policy::Argmax, Policy::RandomCrop { side_m: 0.2, threshold: 0.4, max_crops: 50, seed }] {
            let mut a = p.choose_dense(&hm, &whole, Some((&objects, step)), policy, project);
            let mut b = p.choose(&hm, policy, project);
            a.header.stamp_ns = 0;
            b.header.stamp_ns = 0;
            assert_eq!((&a.grasp, &a.reason, a.crops_tried), (&b.grasp, &b.reason, b.crops_tried), "{set}: {policy:?}");
            assert_eq!(a.score_map, b.score_map, "{set}: {policy:?}: the published map");
            if a.grasp.is_some() {
                assert_eq!((a.pixel, a.quality), (b.pixel, b.quality), "{set}: {policy:?}");
            }
            // RGB-ST's proposal (its network beside the height map) chooses as its dense
            // scores through the policy do.
            let dense = p.dense_of(&frame, &hm, glint_perception::Method::RgbSt).expect("dense");
            let projection = glint_perception::Perception::projection(&frame);
            let mut a = p.choose_dense(&hm, &dense, None, policy, projection);
            let mut b = p.propose(&frame, "rgb-st", policy).expect("rgb-st");
            a.header.stamp_ns = 0;
            b.header.stamp_ns = 0;
            assert_eq!(a, b, "{set}: {policy:?}: RGB-ST");
        }
    }
}
