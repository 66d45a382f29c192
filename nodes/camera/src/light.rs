//! Lighting: overhead panels and an optional floor lamp as point lights calibrated in
//! lux at the workspace centre, plus shadowless ambient light.

use parry3d::math::Vector;

use glint_shared::config::{LightingConfig, LightingScenario};
use glint_shared::rng::Rng;

/// A point light: `intensity` in candela (lux at 1 m, normal incidence).
#[derive(Debug, Clone, Copy)]
pub struct PointLight {
    pub position: Vector,
    pub intensity: f32,
    /// Rendered size for reflections in metals and glass, m.
    pub radius: f32,
    /// Side of a square area light (0 = a point), m.
    pub size: f32,
}

#[derive(Debug, Clone)]
pub struct Lights {
    pub points: Vec<PointLight>,
    /// Shadowless illuminance, lux.
    pub ambient_lux: f32,
    /// Total illuminance at the workspace centre (direct + ambient), lux.
    pub centre_lux: f32,
    /// Brightness of the room seen in reflections (lux-albedo units).
    pub room: f32,
}

/// Overhead panel positions relative to the workspace centre (x, y), m.
const PANELS: [(f32, f32); 4] = [(-0.5, -0.6), (-0.5, 0.6), (0.5, -0.6), (0.5, 0.6)];

fn normal_illuminance(pos: Vector, intensity: f32) -> f32 {
    // At the origin on the table (normal +z).
    let d2 = pos.length_squared();
    intensity * (pos.z / d2.sqrt()) / d2
}

impl Lights {
    /// The lights of a scenario; a lamp without a fixed azimuth or with a lux range is
    /// placed by `seed`.
    pub fn new(cfg: &LightingConfig, sc: &LightingScenario, seed: u64) -> Self {
        let mut points = Vec::new();
        let h = cfg.ceiling_height_m as f32;
        let mut overhead_lux = sc.overhead_lux;
        if sc.overhead_lux_max > sc.overhead_lux {
            overhead_lux = Rng::fork(seed, 0x0E4D).uniform(sc.overhead_lux, sc.overhead_lux_max);
        }
        if overhead_lux > 0.0 {
            let per = overhead_lux as f32 / PANELS.len() as f32;
            for (x, y) in PANELS {
                let p = Vector::new(x, y, h);
                points.push(PointLight {
                    position: p,
                    intensity: per / normal_illuminance(p, 1.0),
                    radius: 0.3,
                    size: 0.6,
                });
            }
        }
        let mut lamp_lux = 0.0;
        if let Some(lamp) = sc.lamp(seed) {
            lamp_lux = lamp.lux;
            let [x, y, z] = lamp.position_m;
            let p = Vector::new(x as f32, y as f32, z as f32);
            points.push(PointLight {
                position: p,
                intensity: lamp_lux as f32 / normal_illuminance(p, 1.0),
                radius: 0.08,
                size: 0.0,
            });
        }
        let direct = (overhead_lux + lamp_lux) as f32;
        let ambient_lux = direct * cfg.ambient_fraction as f32;
        Self { points, ambient_lux, centre_lux: direct + ambient_lux, room: 0.35 * (direct + ambient_lux) }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn scenarios_give_the_papers_illuminance() {
        let cfg = LightingConfig::default();
        let lux = |name: &str, seed| Lights::new(&cfg, cfg.scenario(name).expect("scenario"), seed).centre_lux;
        assert!((lux("standard", 0) - 500.0).abs() < 2.0, "{}", lux("standard", 0));
        assert!((lux("dim", 0) - 175.0).abs() < 2.0);
        assert!((lux("extreme", 0) - 175.0).abs() < 2.0);
        for s in 0..20 {
            let b = lux("bright", s);
            assert!((748.0..=952.0).contains(&b), "bright {b}");
        }
        // Paired training images (the paper: 175-500 lux), spread over the range.
        let pairs: Vec<f32> = (0..60).map(|s| lux("pairs", s)).collect();
        assert!(pairs.iter().all(|l| (174.0..=501.0).contains(l)), "{pairs:?}");
        let (lo, hi) = pairs.iter().fold((f32::MAX, 0f32), |(a, b), l| (a.min(*l), b.max(*l)));
        assert!(lo < 250.0 && hi > 420.0, "pairs span {lo}-{hi}");
        // The direct part adds up at the centre.
        let l = Lights::new(&cfg, cfg.scenario("standard").expect("scenario"), 0);
        let direct: f32 = l.points.iter().map(|p| normal_illuminance(p.position, p.intensity)).sum();
        assert!((direct + l.ambient_lux - 500.0).abs() < 2.0);
    }
}
