//! One 640x480 RGB-D frame of the 10-object clutter scene (`glint_shared::bench`: 4 opaque,
//! 3 transparent, 3 specular household objects) with the arm at home. Target (issue 9): median <= 250 ms
//! on a 2-core machine, structured-light depth included. The matcher alone and the
//! projector's photon trace alone are timed too; the per-pixel pass (colour and IR share
//! their camera rays) is the frame less those two; the colour pass is the frame less the
//! depth-only render.

use criterion::{Criterion, criterion_group, criterion_main};

use glint_camera::Renderer;
use glint_shared::config::CellConfig;
use glint_shared::robot::Sawyer;

fn bench(c: &mut Criterion) {
    let r = Renderer::new(&CellConfig::default()).expect("renderer");
    let scene = glint_shared::bench::clutter_10(&Sawyer::load().expect("URDF"));
    let mut g = c.benchmark_group("camera");
    g.sample_size(20);
    for scenario in ["standard", "extreme"] {
        g.bench_function(format!("frame_640x480_10_objects_{scenario}"), |b| {
            b.iter(|| r.render(&scene, scenario, 1, None).expect("render"))
        });
    }
    // The depth side alone (no colour): the colour pass is the frame less this.
    g.bench_function("depth_only_640x480_10_objects", |b| b.iter(|| r.render_depth(&scene, 1).expect("render")));
    let f = r.render(&scene, "standard", 1, None).expect("render");
    let ir: Vec<f32> = f.ir.iter().map(|v| *v as f32).collect();
    let mp = r.sensor.match_params();
    g.bench_function("match_640x480", |b| {
        b.iter(|| glint_camera::matcher::match_ir(&ir, 640, 480, &r.sensor.reference, &mp))
    });
    let rs = glint_camera::scene::RenderScene::new(
        &scene,
        &glint_shared::cell::CellGeometry::new(&CellConfig::default()),
        &Sawyer::load().expect("URDF"),
        None,
    )
    .expect("scene");
    g.bench_function("projector_photons", |b| {
        b.iter(|| glint_camera::ir::IrScene::new(&rs, &r.model, &r.sensor.pattern, r.sensor.params.optics, 1))
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
