//! Physics of the cell world that rapier lacks and the arm adds: rolling resistance of
//! objects on the table.

use glint_arm::world::CellWorld;
use glint_planner::Planner;
use glint_shared::catalogue::Catalogue;
use glint_shared::config::CellConfig;
use glint_shared::robot::Sawyer;
use glint_shared::scene::{ObjectSpec, Shape};
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use rapier3d::prelude::Vector;

fn capsule() -> ObjectSpec {
    let mut spec = Catalogue::standard()
        .set("train")
        .expect("train set")
        .iter()
        .find(|s| s.family == "bar")
        .expect("a bar (a capsule)")
        .clone();
    spec.shape = Shape::Capsule { radius_m: 0.012, half_height_m: 0.01 };
    spec
}

fn world(cfg: &CellConfig) -> CellWorld {
    let planner = Planner::new(cfg).expect("planner");
    CellWorld::new(cfg, Sawyer::load().expect("URDF"), planner.home)
}

fn rvec(v: Vector3<f64>) -> Vector {
    Vector::new(v.x as f32, v.y as f32, v.z as f32)
}

/// A capsule lying on the table (axis along x) is set rolling at `spin` rad/s; returns how
/// far its centre travels in 3 s, m.
fn roll_distance(rolling_resistance: f64, spin: f64) -> f64 {
    let mut cfg = CellConfig::default();
    cfg.sim.rolling_resistance = rolling_resistance;
    let mut w = world(&cfg);
    let top = w.cell.table.center.z + w.cell.table.half.z;
    let lying = UnitQuaternion::from_axis_angle(&Vector3::y_axis(), std::f64::consts::FRAC_PI_2);
    let pose = Isometry3::from_parts(Translation3::new(0.0, 0.05, top + 0.012 + 0.0005), lying);
    w.add_object(0, &capsule(), &pose).expect("capsule");
    for _ in 0..120 {
        w.step();
    }
    let h = w.objects[0].handle.expect("body");
    let start = w.world.bodies[h].translation();
    let b = &mut w.world.bodies[h];
    b.set_angvel(rvec(Vector3::x() * spin), true);
    b.set_linvel(rvec(Vector3::new(0.0, -spin * 0.012, 0.0)), true);
    for _ in 0..(3.0 / w.dt) as usize {
        w.step();
    }
    let end = w.world.bodies[h].translation();
    ((end.x - start.x).powi(2) + (end.y - start.y).powi(2)).sqrt() as f64
}

#[test]
fn rolling_resistance_stops_a_nudged_capsule_within_centimetres() {
    // Creep: a barely moving capsule stays put.
    let creep = roll_distance(0.02, 0.05);
    assert!(creep < 0.001, "creep {creep} m");
    // A real roll at 3 cm/s slows down within a few centimetres...
    let with = roll_distance(0.02, 2.5);
    assert!(with > 0.002 && with < 0.04, "rolled {with} m");
    // ...where rapier alone (angular damping only) lets it roll much further.
    let without = roll_distance(0.0, 2.5);
    assert!(without > 2.0 * with, "without resistance {without} m, with {with} m");
}
