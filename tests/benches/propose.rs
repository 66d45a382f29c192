//! One proposal on a 640 x 480 frame: resampling to the height map, all 8 grasp heights and
//! 16 angles over the workspace (one batched pass), and the argmax policy. The frame is a
//! rendered scene of 5 opaque test objects; the weights are a seeded initialisation (the cost
//! does not depend on their values). Every method is timed (issue 10: RGB-ST <= 30 ms,
//! RGBD-M and adaptive <= 150 ms).

use criterion::{Criterion, criterion_group, criterion_main};
use glint_perception::net::{GraspNet, Weights};
use glint_perception::{Perception, Policy};
use glint_shared::config::CellConfig;
use glint_shared::msg::ObjectSelection;

fn bench(c: &mut Criterion) {
    let cfg = CellConfig::default();
    let home = glint_planner::Planner::new(&cfg).expect("planner").home;
    let scene = glint_arm::ArmSim::new(&cfg, home)
        .reset(3, &ObjectSelection::FromSet { set: "test-opaque".into(), count: 5 })
        .expect("scene");
    let r = glint_camera::Renderer::new(&cfg).expect("renderer");
    let frame = r.frame(&r.render(&scene, "standard", 3, None).expect("render"), "standard", 3, 3, 0);
    let device = glint_perception::device();
    device.seed(1);
    let w = Weights::from_net(&GraspNet::new(&device), 0.0, 0.05);
    let rgb = Weights::from_net(&GraspNet::with_inputs(&device, 3), 0.0, 0.05);
    let rgbd = Weights::from_net(&GraspNet::with_inputs(&device, 4), 0.0, 0.05);
    let p = Perception::new(&cfg, &w).expect("perception").with_students(Some(&rgb), Some(&rgbd)).expect("students");
    let mut g = c.benchmark_group("perception");
    g.sample_size(20);
    g.bench_function("propose_640x480_argmax", |b| {
        b.iter(|| p.propose(&frame, "fc-gqcnn", Policy::Argmax).expect("proposal"))
    });
    for m in ["rgb-st", "rgbd-st", "rgbd-m", "adaptive"] {
        g.bench_function(format!("propose_640x480_argmax_{m}"), |b| {
            b.iter(|| p.propose(&frame, m, Policy::Argmax).expect("proposal"))
        });
    }
    let hm = glint_perception::HeightMap::from_frame(&frame, &p.grid, None).expect("height map");
    g.bench_function("height_map_640x480", |b| {
        b.iter(|| glint_perception::HeightMap::from_frame(&frame, &p.grid, None).expect("height map"))
    });
    let zs = glint_perception::policy::depth_bins(&hm, 0.006);
    g.bench_function("network_8_bins", |b| b.iter(|| p.teacher.score(&hm, &zs)));
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
