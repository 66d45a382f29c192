//! One simulated attempt, physics only (the plan is made beforehand and the scene is
//! reset outside the timed region). Target (issue 2): <= 100 ms wall on one core.

use criterion::{BatchSize, Criterion, criterion_group, criterion_main};

use glint_arm::ArmSim;
use glint_planner::Planner;
use glint_shared::config::CellConfig;
use glint_shared::grasp_truth::truth_grasp;
use glint_shared::msg::ObjectSelection;

fn bench(c: &mut Criterion) {
    let cfg = CellConfig::default();
    let planner = Planner::new(&cfg).expect("planner");
    let sel = ObjectSelection::Named { names: vec!["opaque-008-box".into()] };
    let setup = || {
        let mut arm = ArmSim::new(&cfg, planner.home);
        let scene = arm.reset(9, &sel).expect("reset");
        let g = truth_grasp(&scene.objects[0], 0.053, 0.006).expect("graspable").grasp;
        let plan = planner.plan(&g, None).expect("plan");
        (arm, plan)
    };
    let mut group = c.benchmark_group("arm");
    group.sample_size(30);
    group.bench_function("attempt_physics", |b| {
        b.iter_batched(setup, |(mut arm, plan)| arm.execute(&plan).expect("execute"), BatchSize::LargeInput)
    });
    group.bench_function("reset_drop_and_settle_1_object", |b| {
        b.iter(|| ArmSim::new(&cfg, planner.home).reset(9, &sel).expect("reset"))
    });
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
