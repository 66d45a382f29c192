//! One 640x480 RGB-D frame of a 10-object clutter scene (4 opaque, 3 transparent,
//! 3 specular household objects) with the arm at home. Target (issue 9): median <= 250 ms
//! on a 2-core machine, structured-light depth included. The matcher alone and the
//! projector's photon trace alone are timed too; the per-pixel pass (colour and IR share
//! their camera rays) is the frame less those two; the colour pass is the frame less the
//! depth-only render.

use criterion::{Criterion, criterion_group, criterion_main};

use glint_camera::Renderer;
use glint_shared::catalogue::{Catalogue, resting_pose};
use glint_shared::config::CellConfig;
use glint_shared::geometry::Pose;
use glint_shared::msg::{Header, LinkPose, SCHEMA_VERSION, SceneState};
use glint_shared::rng::Rng;
use glint_shared::robot::{ARM_LINKS, Sawyer};
use glint_shared::scene::SceneObject;

/// The default cell's home configuration.
const HOME: [f64; 7] = glint_shared::robot::DEFAULT_HOME;

/// Ten objects at seeded resting poses in the workspace, and the arm at home.
pub fn clutter() -> SceneState {
    let cat = Catalogue::standard();
    let mut r = Rng::new(10);
    let mut objects = Vec::new();
    for (set, n) in [("test-opaque", 4), ("test-transparent", 3), ("test-specular", 3)] {
        for spec in cat.set(set).unwrap_or_default().iter().take(n) {
            let (x, y, yaw) = (r.uniform(-0.15, 0.15), r.uniform(-0.28, 0.28), r.uniform(0.0, std::f64::consts::TAU));
            objects.push(SceneObject {
                id: objects.len() as u32,
                spec: spec.clone(),
                pose: resting_pose(spec, x, y, yaw),
                in_workspace: true,
            });
        }
    }
    SceneState {
        schema: SCHEMA_VERSION,
        header: Header::new(0, "world"),
        seed: 10,
        sim_time_s: 0.0,
        objects,
        links: arm_links(),
        joints_rad: HOME,
        finger_gap_m: 0.057,
    }
}

fn arm_links() -> Vec<LinkPose> {
    let cfg = CellConfig::default();
    let base = glint_shared::cell::CellGeometry::new(&cfg).base;
    let fk = Sawyer::load().expect("URDF").fk(&HOME);
    ARM_LINKS
        .iter()
        .zip(fk.links.iter())
        .map(|(n, l)| LinkPose { name: n.to_string(), pose: Pose::from_isometry(&(base * l)) })
        .collect()
}

fn bench(c: &mut Criterion) {
    let r = Renderer::new(&CellConfig::default()).expect("renderer");
    let scene = clutter();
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
