//! Collision checks of planned configurations against the table and the walls.
//!
//! Every collision primitive of the arm and gripper is covered by a few spheres
//! (conservatively: a cylinder or box becomes a row of spheres along its longest axis
//! whose radius covers its cross-section). Self-collision is not checked: top-down
//! grasps over the table keep the Sawyer far from its own links (noted in the README).

use nalgebra::{Isometry3, Point3, Translation3, Vector3};

use glint_shared::cell::CellGeometry;
use glint_shared::robot::{ARM_LINKS, Collider, DOF, Primitive, Sawyer};

/// A sphere fixed to one link.
#[derive(Debug, Clone, Copy)]
struct Sphere {
    /// Index into the FK link array (1..=8: right_l0 .. right_hand).
    link: usize,
    center: Point3<f64>,
    radius: f64,
    /// Fingers may go below the table-clearance check (the TCP floor guards them).
    finger: bool,
    part: &'static str,
}

/// Sphere cover of the moving robot.
#[derive(Debug, Clone)]
pub struct SphereModel {
    spheres: Vec<Sphere>,
}

/// A configuration that collides.
#[derive(Debug, Clone, PartialEq)]
pub struct Hit {
    pub part: &'static str,
    pub obstacle: &'static str,
    /// Penetration beyond the margin, m.
    pub depth_m: f64,
}

fn cover(c: &Collider) -> Vec<(Point3<f64>, f64)> {
    let (axis_len, cross_r, axis) = match c.primitive {
        Primitive::Sphere { radius } => {
            return vec![(Point3::from(c.origin.translation.vector), radius)];
        }
        Primitive::Cylinder { radius, length } => (length, radius, Vector3::z()),
        Primitive::Box { size } => {
            let k = (0..3).max_by(|a, b| size[*a].total_cmp(&size[*b])).unwrap_or(2);
            let others: Vec<f64> = (0..3).filter(|i| *i != k).map(|i| size[i] / 2.0).collect();
            let r = (others[0] * others[0] + others[1] * others[1]).sqrt();
            let mut a = Vector3::zeros();
            a[k] = 1.0;
            (size[k], r, a)
        }
    };
    let n = ((axis_len / cross_r).ceil() as usize).max(1) + 1;
    let spacing = axis_len / (n - 1) as f64;
    let r = (cross_r * cross_r + spacing * spacing / 4.0).sqrt();
    (0..n)
        .map(|i| {
            let local = axis * (-axis_len / 2.0 + spacing * i as f64);
            (c.origin * Point3::from(local), r)
        })
        .collect()
}

impl SphereModel {
    pub fn new(robot: &Sawyer) -> Self {
        let mut spheres = Vec::new();
        for (li, cols) in robot.link_colliders.iter().enumerate().skip(1) {
            for c in cols {
                for (center, radius) in cover(c) {
                    spheres.push(Sphere { link: li, center, radius, finger: false, part: ARM_LINKS[li] });
                }
            }
        }
        for c in &robot.gripper_body {
            for (center, radius) in cover(c) {
                spheres.push(Sphere { link: 8, center, radius, finger: false, part: "gripper" });
            }
        }
        // Fingers fully open (the widest they get), right finger mirrored in y.
        for (side, sign) in [("left_finger", 1.0), ("right_finger", -1.0)] {
            let slide = Translation3::new(0.0, sign * robot.finger_travel_m, 0.0);
            for c in &robot.finger {
                let mut o = c.origin;
                o.translation.vector.y *= sign;
                let placed = Collider {
                    origin: robot.hand_to_finger
                        * Isometry3::from_parts(slide, nalgebra::UnitQuaternion::identity())
                        * o,
                    primitive: c.primitive.clone(),
                };
                for (center, radius) in cover(&placed) {
                    spheres.push(Sphere { link: 8, center, radius, finger: true, part: side });
                }
            }
        }
        Self { spheres }
    }

    /// Checks one configuration against the table (top at z = 0) and the walls.
    pub fn check(&self, robot: &Sawyer, cell: &CellGeometry, q: &[f64; DOF], margin: f64) -> Result<(), Hit> {
        let fk = robot.fk(q);
        let mut world = [Isometry3::identity(); 9];
        for (w, l) in world.iter_mut().zip(fk.links.iter()) {
            *w = cell.base * l;
        }
        let walls = [("wall -x", 0), ("wall +x", 1), ("wall -y", 2), ("wall +y", 3)];
        for s in &self.spheres {
            let c = (world[s.link] * s.center).coords;
            if !s.finger {
                let clearance = c.z - s.radius;
                if clearance < margin {
                    return Err(Hit { part: s.part, obstacle: "table", depth_m: margin - clearance });
                }
            }
            for (name, i) in walls {
                let d = cell.walls[i].distance(&c) - s.radius;
                if d < margin {
                    return Err(Hit { part: s.part, obstacle: name, depth_m: margin - d });
                }
            }
        }
        Ok(())
    }

    pub fn len(&self) -> usize {
        self.spheres.len()
    }

    pub fn is_empty(&self) -> bool {
        self.spheres.is_empty()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glint_shared::config::CellConfig;
    use glint_shared::robot::NEUTRAL;

    #[test]
    fn neutral_is_clear_and_a_pose_through_the_table_is_not() {
        let robot = Sawyer::load().expect("URDF");
        let cell = CellGeometry::new(&CellConfig::default());
        let m = SphereModel::new(&robot);
        assert!(m.len() > 20);
        m.check(&robot, &cell, &NEUTRAL, 0.005).expect("neutral is above the table");
        // Shoulder pitched down hard: the forearm goes through the table.
        let mut q = NEUTRAL;
        q[1] = 0.6;
        let hit = m.check(&robot, &cell, &q, 0.005).unwrap_err();
        assert_eq!(hit.obstacle, "table", "{hit:?}");
    }
}
