//! IK and whole-plan benchmarks. Target (issue 2): IK median <= 1 ms.

use criterion::{Criterion, criterion_group, criterion_main};
use nalgebra::{Isometry3, Translation3};

use glint_planner::Planner;
use glint_planner::ik::{IkOptions, solve};
use glint_shared::config::CellConfig;
use glint_shared::geometry::top_down_rotation;
use glint_shared::msg::Grasp;

fn bench(c: &mut Criterion) {
    let cfg = CellConfig::default();
    let p = Planner::new(&cfg).expect("planner");
    let targets: Vec<Isometry3<f64>> = [(0.0, 0.0, 0.3), (0.15, -0.28, 1.2), (-0.15, 0.28, 2.5), (0.1, 0.2, 0.1)]
        .iter()
        .map(|&(x, y, a)| {
            p.cell.base.inverse() * Isometry3::from_parts(Translation3::new(x, y, 0.02), top_down_rotation(a))
        })
        .collect();
    let opts = IkOptions::default();
    let mut i = 0;
    c.bench_function("ik/grasp_pose_from_home", |b| {
        b.iter(|| {
            i = (i + 1) % targets.len();
            solve(&p.robot, &targets[i], &p.home, &opts).expect("reachable")
        })
    });
    let g = Grasp { x_m: 0.05, y_m: -0.1, angle_rad: 0.7, z_m: Some(0.02), quality: None, ray_from_m: None };
    c.bench_function("plan/whole_attempt", |b| b.iter(|| p.plan(&g, None).expect("plans")));
}

criterion_group!(benches, bench);
criterion_main!(benches);
