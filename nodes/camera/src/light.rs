//! Lighting: overhead panels and an optional floor lamp as point lights calibrated in
//! lux at the workspace centre, plus shadowless ambient light; their colour temperatures,
//! the camera's white balance and the table surface of one capture (drawn from its seed
//! where the scenario randomises them).

use parry3d::math::Vector;

use glint_shared::config::{LightingConfig, LightingScenario};
use glint_shared::rng::Rng;

use crate::table::{Family, TableSurface};

/// Domain randomisation: the lamp's colour temperature range, K (warm tungsten to a
/// daylight LED) and the camera's white-balance error (relative gain of red and blue).
pub const RANDOM_LAMP_KELVIN: (f64, f64) = (2700.0, 6500.0);
pub const RANDOM_WHITE_BALANCE: f64 = 0.10;

/// A point light: `intensity` in candela (lux at 1 m, normal incidence).
#[derive(Debug, Clone, Copy)]
pub struct PointLight {
    pub position: Vector,
    pub intensity: f32,
    /// Rendered size for reflections in metals and glass, m.
    pub radius: f32,
    /// Side of a square area light (0 = a point), m.
    pub size: f32,
    /// Relative colour of its light (linear RGB, green = 1).
    pub rgb: [f32; 3],
}

#[derive(Debug, Clone)]
pub struct Lights {
    pub points: Vec<PointLight>,
    /// Shadowless illuminance, lux.
    pub ambient_lux: f32,
    /// Total illuminance at the workspace centre (direct + ambient), lux.
    pub centre_lux: f32,
    /// Colour of the ambient light: the mean of the lights' colours weighted by their
    /// illuminance at the centre.
    pub ambient_rgb: [f32; 3],
    /// The colour camera's white-balance gains (linear RGB) for this capture.
    pub white_balance: [f32; 3],
    /// The table surface the colour camera sees.
    pub table: TableSurface,
}

/// The colour of a black body at `kelvin` in linear RGB, green = 1: Planck's law at the
/// dominant wavelengths of the sRGB primaries (610, 550 and 465 nm).
pub fn kelvin_rgb(kelvin: f64) -> [f32; 3] {
    let planck = |nm: f64| {
        let l = nm * 1e-9;
        1.0 / (l.powi(5) * ((1.438_777e-2 / (l * kelvin)).exp() - 1.0))
    };
    let g = planck(550.0);
    [(planck(610.0) / g) as f32, 1.0, (planck(465.0) / g) as f32]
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
        let mut dr = Rng::fork(seed, 0xD0_4A1E);
        let panel_rgb = kelvin_rgb(cfg.panel_kelvin);
        let lamp_kelvin =
            if sc.randomise { dr.uniform(RANDOM_LAMP_KELVIN.0, RANDOM_LAMP_KELVIN.1) } else { cfg.lamp_kelvin };
        let lamp_rgb = kelvin_rgb(lamp_kelvin);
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
                    rgb: panel_rgb,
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
                rgb: lamp_rgb,
            });
        }
        let direct = (overhead_lux + lamp_lux) as f32;
        let ambient_lux = direct * cfg.ambient_fraction as f32;
        let mix = |k: usize| {
            let w = (overhead_lux as f32, lamp_lux as f32);
            if direct > 0.0 { (w.0 * panel_rgb[k] + w.1 * lamp_rgb[k]) / direct } else { 1.0 }
        };
        let ambient_rgb = [mix(0), mix(1), mix(2)];
        // The camera balances the light that reaches the table (grey world of the lights),
        // off by up to RANDOM_WHITE_BALANCE in red and blue when randomised.
        let mut white_balance = ambient_rgb.map(|c| 1.0 / c.max(1e-3));
        if sc.randomise {
            let e = RANDOM_WHITE_BALANCE;
            white_balance[0] *= dr.uniform(1.0 - e, 1.0 + e) as f32;
            white_balance[2] *= dr.uniform(1.0 - e, 1.0 + e) as f32;
        }
        let table = if sc.randomise {
            TableSurface::random(seed)
        } else {
            TableSurface::nominal(Family::parse(&cfg.table_surface).unwrap_or(Family::Oak))
        };
        Self { points, ambient_lux, centre_lux: direct + ambient_lux, ambient_rgb, white_balance, table }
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

    #[test]
    fn colour_temperatures_and_white_balance() {
        // A tungsten lamp is redder than the office panels, daylight bluer.
        let (t, o, d) = (kelvin_rgb(2700.0), kelvin_rgb(4000.0), kelvin_rgb(6500.0));
        assert!(t[0] > o[0] && o[0] > d[0] && t[2] < o[2] && o[2] < d[2], "{t:?} {o:?} {d:?}");
        assert!((d[0] / d[2] - 1.0).abs() < 0.25, "6500 K is near white: {d:?}");
        let cfg = LightingConfig::default();
        // Panels only: the camera's balance makes them neutral; the table is the cell's.
        let std = Lights::new(&cfg, cfg.scenario("standard").expect("scenario"), 4);
        for k in 0..3 {
            assert!((std.white_balance[k] * std.points[0].rgb[k] - 1.0).abs() < 1e-5);
        }
        assert_eq!(std.table, TableSurface::nominal(Family::Oak));
        // Randomised captures: the lamp's colour, the balance error and the table vary
        // within the pinned ranges.
        let sc = cfg.scenario("pairs").expect("scenario");
        assert!(sc.randomise);
        let (mut warm, mut cool, mut tables) = (0, 0, std::collections::BTreeSet::new());
        for s in 0..100 {
            let l = Lights::new(&cfg, sc, s);
            let lamp = l.points.iter().find(|p| p.size == 0.0).expect("pairs have a lamp");
            let (lo, hi) = (kelvin_rgb(RANDOM_LAMP_KELVIN.1), kelvin_rgb(RANDOM_LAMP_KELVIN.0));
            assert!(lamp.rgb[0] >= lo[0] - 1e-5 && lamp.rgb[0] <= hi[0] + 1e-5);
            let neutral: Vec<f32> = (0..3).map(|k| 1.0 / l.ambient_rgb[k]).collect();
            for k in [0, 2] {
                let err = l.white_balance[k] / neutral[k] - 1.0;
                assert!(err.abs() <= RANDOM_WHITE_BALANCE as f32 + 1e-5, "{err}");
            }
            warm += (lamp.rgb[0] > 1.3) as usize;
            cool += (lamp.rgb[0] < 1.1) as usize;
            tables.insert(l.table.family.name());
        }
        assert!(warm > 10 && cool > 10, "lamp colours {warm} warm, {cool} cool");
        assert_eq!(tables.len(), 5, "{tables:?}");
    }
}
