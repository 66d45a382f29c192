//! The object catalogue: procedurally generated, seeded household objects in named sets,
//! after the paper's (Weng et al. 2020: YCB-like opaque objects; drinking glasses, cups,
//! bottles and jars; metal cans, mugs, bowls, tins and utensils).
//!
//! Sets: `train` (100 opaque training objects) and `test-opaque`, `test-transparent`,
//! `test-specular` (15 each), all disjoint. Every set cycles through the same shape
//! families in the same order, so that across the test sets the category is the
//! material, not the shape: a glass tumbler, a ceramic tumbler and a steel tumbler.
//! Containers are hollow with walls 1.5-4 mm thick (open-topped where a cup is);
//! cans, tins, bars, boxes and fruit-like blobs are solid pieces (of glass too).
//! Every object can be held by the Sawyer gripper (57 mm open gap) across at least one
//! horizontal extent in any resting pose: at least two of its three dimensions are at
//! most 48 mm, leaving at least 4.5 mm of clearance per finger.

use crate::geometry::Pose;
use crate::rng::Rng;
use crate::scene::{Category, Material, ObjectSpec, Pattern, Shape};

/// Shape families, in the order every set cycles through them.
pub const FAMILIES: [&str; 10] = ["tumbler", "cup", "bottle", "jar", "can", "bowl", "tin", "bar", "box", "fruit"];

/// Families that are hollow containers.
pub const HOLLOW: [&str; 5] = ["tumbler", "cup", "bottle", "jar", "bowl"];

/// Wall thickness of the hollow containers, m (issue 9: 1.5-4 mm).
pub const WALL_RANGE_M: (f64, f64) = (0.0015, 0.004);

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
            // Solid plastic, wood and filled containers 700-1800 kg/m^3, ceramic 2300,
            // glass 2500, aluminium to steel 2700-7800.
            let density = match (category, HOLLOW.contains(&family)) {
                (Category::Opaque, false) => rng.uniform(700.0, 1800.0),
                (Category::Opaque, true) => 2300.0,
                (Category::Transparent, _) => 2500.0,
                (Category::Specular, _) => rng.uniform(2700.0, 7800.0),
            };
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

fn wall(r: &mut Rng) -> f64 {
    r.uniform(WALL_RANGE_M.0, WALL_RANGE_M.1)
}

fn make_shape(family: &str, r: &mut Rng) -> Shape {
    let revolved =
        |profile_m: Vec<[f64; 2]>, wall_m: f64, open_top: bool| Shape::Revolved { profile_m, wall_m, open_top };
    match family {
        // A drinking glass: tapered, open.
        "tumbler" => {
            let (rb, hh) = (r.uniform(0.017, 0.021), r.uniform(0.035, 0.05));
            let rt = rb + r.uniform(0.002, 0.003);
            revolved(vec![[rb - 0.002, -hh], [rb, -hh + 0.002], [rt, hh]], wall(r), true)
        }
        // A straight cup, open, with a rounded foot.
        "cup" => {
            let (rc, hh) = (r.uniform(0.018, 0.024), r.uniform(0.03, 0.045));
            revolved(vec![[rc - 0.003, -hh], [rc, -hh + 0.003], [rc, hh]], wall(r), true)
        }
        // A bottle: body, shoulder, open neck.
        "bottle" => {
            let (rb, hh, rn) = (r.uniform(0.016, 0.022), r.uniform(0.045, 0.06), r.uniform(0.008, 0.011));
            let w = r.uniform(WALL_RANGE_M.0, 0.0025);
            revolved(
                vec![
                    [rb - 0.002, -hh],
                    [rb, -hh + 0.002],
                    [rb, 0.3 * hh],
                    [rn + 0.004, 0.7 * hh],
                    [rn, 0.8 * hh],
                    [rn, hh],
                ],
                w,
                true,
            )
        }
        // A jar with rounded shoulders and a lid.
        "jar" => {
            let (rj, hh) = (r.uniform(0.02, 0.024), r.uniform(0.025, 0.04));
            revolved(
                vec![[rj - 0.003, -hh], [rj, -hh + 0.003], [rj, 0.6 * hh], [rj - 0.004, hh]],
                r.uniform(0.003, WALL_RANGE_M.1),
                false,
            )
        }
        // A can or a solid round block, bevelled rims.
        "can" => {
            let (rc, hh) = (r.uniform(0.015, 0.024), r.uniform(0.025, 0.055));
            revolved(vec![[rc - 0.002, -hh], [rc, -hh + 0.002], [rc, hh - 0.002], [rc - 0.002, hh]], 0.0, false)
        }
        // A small bowl (ramekin), flaring, open.
        "bowl" => {
            let (rb, rt, hh) = (r.uniform(0.012, 0.015), r.uniform(0.021, 0.024), r.uniform(0.015, 0.022));
            revolved(vec![[rb, -hh], [0.5 * (rb + rt) + 0.002, 0.0], [rt, hh]], r.uniform(0.002, 0.003), true)
        }
        // A flat tin or a rectangular block.
        "tin" => {
            Shape::Box { half_extents_m: [r.uniform(0.014, 0.024), r.uniform(0.02, 0.035), r.uniform(0.01, 0.02)] }
        }
        // A utensil handle, marker or rod.
        "bar" => Shape::Capsule { radius_m: r.uniform(0.008, 0.013), half_height_m: r.uniform(0.03, 0.05) },
        "box" => {
            Shape::Box { half_extents_m: [r.uniform(0.011, 0.024), r.uniform(0.011, 0.024), r.uniform(0.02, 0.05)] }
        }
        _ => {
            // A fruit-like blob: points on a jittered ellipsoid.
            let ax = [r.uniform(0.016, 0.023), r.uniform(0.016, 0.023), r.uniform(0.018, 0.035)];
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
                // Polished to brushed.
                roughness: r.uniform(0.02, 0.3),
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
                assert!(2.0 * h[1] <= 0.048, "{}: second dimension {} m", o.name, 2.0 * h[1]);
                assert!((0.03..=0.4).contains(&o.mass_kg), "{}: {}", o.name, o.mass_kg);
            }
        }
    }

    #[test]
    fn containers_are_hollow_with_walls_of_1_5_to_4_mm_and_cups_are_open() {
        let c = Catalogue::standard();
        let mut hollow = 0;
        for s in SETS {
            for o in c.set(s).expect("set") {
                if let Shape::Revolved { wall_m, open_top, profile_m } = &o.shape {
                    Shape::validate_revolved(profile_m, *wall_m).expect("valid profile");
                    if HOLLOW.contains(&o.family.as_str()) {
                        hollow += 1;
                        assert!((0.0015..=0.004).contains(wall_m), "{}: wall {wall_m}", o.name);
                        assert_eq!(*open_top, o.family != "jar", "{}", o.name);
                    } else {
                        assert_eq!(*wall_m, 0.0, "{} is a solid piece", o.name);
                    }
                }
            }
        }
        assert!(hollow >= 60, "{hollow} hollow containers");
        let glass = c.set("test-transparent").expect("set");
        assert!(glass.iter().any(|o| o.family == "tumbler") && glass.iter().any(|o| o.family == "can"));
    }

    #[test]
    fn deterministic() {
        assert_eq!(Catalogue::standard().set("train"), Catalogue::standard().set("train"));
    }
}
