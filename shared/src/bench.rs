//! The fixed scene the speed benchmarks time (`glint bench`, the camera's criterion bench):
//! ten household objects of the test sets (4 opaque, 3 transparent, 3 specular) at seeded
//! resting poses in the workspace, and the arm at the default home pose.

use crate::catalogue::{Catalogue, resting_pose};
use crate::cell::CellGeometry;
use crate::config::CellConfig;
use crate::geometry::Pose;
use crate::msg::{Header, LinkPose, SCHEMA_VERSION, SceneState};
use crate::rng::Rng;
use crate::robot::{ARM_LINKS, DEFAULT_HOME, Sawyer};
use crate::scene::SceneObject;

/// The scene's seed (object poses).
pub const SEED: u64 = 10;

/// The ten-object clutter scene with the arm at home, in the default cell's geometry.
pub fn clutter_10(robot: &Sawyer) -> SceneState {
    let cat = Catalogue::standard();
    let mut r = Rng::new(SEED);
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
    let base = CellGeometry::new(&CellConfig::default()).base;
    let fk = robot.fk(&DEFAULT_HOME);
    let links = ARM_LINKS
        .iter()
        .zip(fk.links.iter())
        .map(|(n, l)| LinkPose { name: n.to_string(), pose: Pose::from_isometry(&(base * l)) })
        .collect();
    SceneState {
        schema: SCHEMA_VERSION,
        header: Header::new(0, "world"),
        seed: SEED,
        sim_time_s: 0.0,
        objects,
        links,
        joints_rad: DEFAULT_HOME,
        finger_gap_m: 0.057,
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn the_bench_scene_holds_ten_objects_of_three_categories_and_the_arm() {
        use crate::scene::Category;
        let robot = crate::robot::Sawyer::load().expect("URDF");
        let s = super::clutter_10(&robot);
        let count = |c: Category| s.objects.iter().filter(|o| o.spec.material.category == c).count();
        assert_eq!((count(Category::Opaque), count(Category::Transparent), count(Category::Specular)), (4, 3, 3));
        assert_eq!(s.links.len(), crate::robot::ARM_LINKS.len());
        let again = super::clutter_10(&robot);
        assert_eq!((&s.objects, &s.links), (&again.objects, &again.links), "fixed (all but the header's time)");
    }
}
