//! The object catalogue: procedurally generated, seeded objects in named sets.
//!
//! Sets: `train` (100 opaque training objects) and `test-opaque`, `test-transparent`,
//! `test-specular` (15 each), all disjoint. Every set cycles through the same shape
//! families, so that across the test sets the category is the material, not the shape.
//! Every object can be held by the Sawyer gripper (57 mm open gap) across at least one
//! horizontal extent in any resting pose: at least two of its three dimensions are at
//! most 45 mm, leaving at least 6 mm of clearance per finger.

use crate::geometry::Pose;
use crate::rng::Rng;
use crate::scene::{Category, Material, ObjectSpec, Pattern, Shape};

/// Shape families, in the order every set cycles through them.
pub const FAMILIES: [&str; 5] = ["box", "cylinder", "hull", "capsule", "prism"];

/// Names of the catalogue sets.
pub const SETS: [&str; 4] = ["train", "test-opaque", "test-transparent", "test-specular"];

const TRAIN_SIZE: usize = 100;
const TEST_SIZE: usize = 15;

/// All catalogue objects, grouped by set.
#[derive(Debug, Clone)]
pub struct Catalogue {
    sets: Vec<(String, Vec<ObjectSpec>)>,
}

impl Default for Catalogue {
    fn default() -> Self {
        Self::standard()
    }
}

impl Catalogue {
    /// The standard catalogue; the same on every machine.
    pub fn standard() -> Self {
        let sets = vec![
            ("train".to_string(), make_set("train", Category::Opaque, TRAIN_SIZE, 0x7A11)),
            ("test-opaque".to_string(), make_set("opaque", Category::Opaque, TEST_SIZE, 0x0E01)),
            ("test-transparent".to_string(), make_set("transparent", Category::Transparent, TEST_SIZE, 0x0E02)),
            ("test-specular".to_string(), make_set("specular", Category::Specular, TEST_SIZE, 0x0E03)),
        ];
        Self { sets }
    }

    /// A named set, or `None`.
    pub fn set(&self, name: &str) -> Option<&[ObjectSpec]> {
        self.sets.iter().find(|(n, _)| n == name).map(|(_, v)| v.as_slice())
    }

    pub fn set_names(&self) -> impl Iterator<Item = &str> {
        self.sets.iter().map(|(n, _)| n.as_str())
    }

    /// Looks an object up by name in every set.
    pub fn get(&self, name: &str) -> Option<&ObjectSpec> {
        self.sets.iter().flat_map(|(_, v)| v).find(|o| o.name == name)
    }
}

fn make_set(prefix: &str, category: Category, n: usize, seed: u64) -> Vec<ObjectSpec> {
    (0..n)
        .map(|i| {
            let family = FAMILIES[i % FAMILIES.len()];
            let mut rng = Rng::fork(seed, i as u64);
            let shape = make_shape(family, &mut rng);
            let material = make_material(category, &mut rng);
            // Solid plastic, wood and filled containers: 700-1800 kg/m^3.
            let density = rng.uniform(700.0, 1800.0);
            let mass_kg = (shape.volume() * density).clamp(0.04, 0.4);
            ObjectSpec {
                name: format!("{prefix}-{i:03}-{family}"),
                family: family.to_string(),
                shape,
                material,
                mass_kg,
            }
        })
        .collect()
}

fn make_shape(family: &str, r: &mut Rng) -> Shape {
    match family {
        "box" => {
            Shape::Box { half_extents_m: [r.uniform(0.011, 0.024), r.uniform(0.011, 0.024), r.uniform(0.02, 0.05)] }
        }
        "cylinder" => Shape::Cylinder { radius_m: r.uniform(0.012, 0.024), half_height_m: r.uniform(0.02, 0.055) },
        "capsule" => Shape::Capsule { radius_m: r.uniform(0.012, 0.021), half_height_m: r.uniform(0.01, 0.035) },
        "prism" => {
            // A regular n-gon prism (hexagonal nut, triangular bar, ...).
            let sides = 3 + r.below(4) as usize;
            let rad = r.uniform(0.013, 0.022);
            let hh = r.uniform(0.015, 0.045);
            let phase = r.uniform(0.0, std::f64::consts::TAU);
            let mut pts = Vec::with_capacity(2 * sides);
            for k in 0..sides {
                let a = phase + std::f64::consts::TAU * k as f64 / sides as f64;
                pts.push([rad * a.cos(), rad * a.sin(), -hh]);
                pts.push([rad * a.cos(), rad * a.sin(), hh]);
            }
            Shape::ConvexHull { points_m: pts }
        }
        _ => {
            // Random convex blob: points on a jittered ellipsoid.
            let ax = [r.uniform(0.013, 0.023), r.uniform(0.013, 0.023), r.uniform(0.018, 0.045)];
            let pts = (0..24)
                .map(|_| {
                    let q = r.unit_quaternion();
                    let v =
                        nalgebra::UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(q[3], q[0], q[1], q[2]))
                            * nalgebra::Vector3::x();
                    let s = r.uniform(0.85, 1.0);
                    [v.x * ax[0] * s, v.y * ax[1] * s, v.z * ax[2] * s]
                })
                .collect();
            Shape::ConvexHull { points_m: pts }
        }
    }
}

fn make_material(category: Category, r: &mut Rng) -> Material {
    match category {
        Category::Opaque => {
            let color_rgb = [r.uniform(0.05, 0.9), r.uniform(0.05, 0.9), r.uniform(0.05, 0.9)];
            let roughness = r.uniform(0.4, 1.0);
            let second = [r.uniform(0.05, 0.9), r.uniform(0.05, 0.9), r.uniform(0.05, 0.9)];
            // A third of the opaque objects carry a printed pattern.
            let pattern = match r.below(6) {
                0 => Pattern::Stripes { period_m: r.uniform(0.008, 0.02), color_rgb: second },
                1 => Pattern::Checker { period_m: r.uniform(0.008, 0.02), color_rgb: second },
                _ => Pattern::Plain,
            };
            Material { category, color_rgb, ior: 1.5, roughness, friction: 0.5, pattern }
        }
        Category::Transparent => {
            let t = r.uniform(0.0, 0.06);
            Material {
                category,
                color_rgb: [0.95 - t, 0.97, 0.95 - t * 0.5],
                ior: r.uniform(1.45, 1.55),
                roughness: r.uniform(0.0, 0.05),
                friction: 0.5,
                pattern: Pattern::Plain,
            }
        }
        Category::Specular => {
            // Steel, aluminium, brass, copper-ish reflectances.
            let metals = [[0.56, 0.57, 0.58], [0.91, 0.92, 0.92], [0.91, 0.78, 0.42], [0.95, 0.64, 0.54]];
            Material {
                category,
                color_rgb: metals[r.below(metals.len() as u64) as usize],
                ior: 1.5,
                roughness: r.uniform(0.02, 0.25),
                friction: 0.5,
                pattern: Pattern::Plain,
            }
        }
    }
}

/// The pose that puts an object at rest on its largest face, centred at (x, y).
pub fn resting_pose(spec: &ObjectSpec, x: f64, y: f64, yaw: f64) -> Pose {
    let h = spec.shape.half_extents();
    let iso = nalgebra::Isometry3::new(nalgebra::Vector3::new(x, y, h[2]), nalgebra::Vector3::z() * yaw);
    Pose::from_isometry(&iso)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sets_have_the_right_sizes_unique_names_and_share_families() {
        let c = Catalogue::standard();
        assert_eq!(c.set("train").map(|s| s.len()), Some(100));
        for s in ["test-opaque", "test-transparent", "test-specular"] {
            let set = c.set(s).expect("set exists");
            assert_eq!(set.len(), 15);
            let fam: Vec<_> = set.iter().map(|o| o.family.clone()).collect();
            let opaque: Vec<_> = c.set("test-opaque").expect("set").iter().map(|o| o.family.clone()).collect();
            assert_eq!(fam, opaque);
        }
        let mut names: Vec<_> = SETS.iter().flat_map(|s| c.set(s).expect("set")).map(|o| o.name.clone()).collect();
        let n = names.len();
        names.sort();
        names.dedup();
        assert_eq!(names.len(), n);
    }

    #[test]
    fn every_object_fits_the_gripper_and_has_a_sane_mass() {
        let c = Catalogue::standard();
        for s in SETS {
            for o in c.set(s).expect("set") {
                let mut h = o.shape.half_extents();
                h.sort_by(f64::total_cmp);
                assert!(2.0 * h[1] <= 0.05, "{}: second dimension {} m", o.name, 2.0 * h[1]);
                assert!((0.03..=0.4).contains(&o.mass_kg), "{}: {}", o.name, o.mass_kg);
            }
        }
    }

    #[test]
    fn deterministic() {
        assert_eq!(Catalogue::standard().set("train"), Catalogue::standard().set("train"));
    }
}
