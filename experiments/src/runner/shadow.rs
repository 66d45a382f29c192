//! Shadow grasps: a grasp whose centre lies on no object but in an object's shadow from
//! the floor lamp (the paper saw RGB pick shadows of glass in its extreme lighting). The
//! runner knows the scene and the capture's lamp, so it can tell from the true geometry.

use parry3d::math::Vector;
use parry3d::query::Ray;

use glint_shared::config::Lamp;
use glint_shared::msg::SceneState;
use glint_shared::shapes::{object_shape, to_parry};

/// The first object of the workspace a ray from `o` along `d` meets within `max_t`.
fn hits(scene: &SceneState, o: [f64; 3], d: [f64; 3], max_t: f64) -> bool {
    let v = |a: [f64; 3]| Vector::new(a[0] as f32, a[1] as f32, a[2] as f32);
    let ray = Ray::new(v(o), v(d));
    scene.objects.iter().filter(|obj| obj.in_workspace).any(|obj| {
        let Ok((shape, local)) = object_shape(&obj.spec.shape) else { return false };
        let pose = to_parry(&obj.pose.to_isometry()) * local;
        shape.cast_ray(&pose, &ray, max_t as f32, true).is_some()
    })
}

/// Whether the table point under grasp centre (x, y) is on no object and shadowed from
/// `lamp` by one. Without a lamp nothing casts a hard shadow (the panels are large area
/// lights high above), so nothing counts.
pub fn shadow_grasp(scene: &SceneState, lamp: Option<&Lamp>, x: f64, y: f64) -> bool {
    let Some(lamp) = lamp else { return false };
    // On an object: a vertical ray from above meets it.
    if hits(scene, [x, y, 1.0], [0.0, 0.0, -1.0], 1.0) {
        return false;
    }
    let o = [x, y, 0.001];
    let d = [lamp.position_m[0] - x, lamp.position_m[1] - y, lamp.position_m[2] - 0.001];
    let n = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
    hits(scene, o, [d[0] / n, d[1] / n, d[2] / n], n)
}

#[cfg(test)]
mod tests {
    use super::*;
    use glint_shared::geometry::Pose;
    use glint_shared::scene::{Category, SceneObject, Shape};

    #[test]
    fn the_table_behind_an_object_from_a_low_lamp_is_in_its_shadow_and_the_object_is_not() {
        // A 10 cm tall box at the origin; the lamp low along +x (0.2 m up, 1 m out).
        let pose = Pose { position_m: [0.0, 0.0, 0.05], orientation_xyzw: [0.0, 0.0, 0.0, 1.0] };
        let b = Shape::Box { half_extents_m: [0.02, 0.02, 0.05] };
        let scene = SceneState::objects_only(0, vec![SceneObject::plain(0, "box", b, Category::Transparent, pose)]);
        let lamp = Lamp { position_m: [1.0, 0.0, 0.2], lux: 150.0 };
        // The shadow runs to -x: 10 cm tall at slope 0.2 -> about 0.5 m behind the box.
        assert!(shadow_grasp(&scene, Some(&lamp), -0.1, 0.0));
        assert!(shadow_grasp(&scene, Some(&lamp), -0.4, 0.0));
        assert!(!shadow_grasp(&scene, Some(&lamp), 0.1, 0.0), "the lit side");
        assert!(!shadow_grasp(&scene, Some(&lamp), -0.1, 0.1), "beside the shadow");
        assert!(!shadow_grasp(&scene, Some(&lamp), 0.0, 0.0), "on the object");
        assert!(!shadow_grasp(&scene, None, -0.1, 0.0), "no lamp, no shadow");
    }
}
