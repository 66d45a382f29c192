//! `[lighting]`: named scenarios of overhead lights and an optional floor lamp.

use serde::{Deserialize, Serialize};

use super::ConfigError;

/// Lighting: named scenarios, each overhead lights plus an optional floor lamp.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct LightingConfig {
    /// Share of the direct illuminance that arrives again as shadowless ambient light
    /// (interreflection from the room).
    pub ambient_fraction: f64,
    /// Height of the ceiling (overhead panels), m above the table.
    pub ceiling_height_m: f64,
    /// The work surface the colour camera sees: one of the families of
    /// `glint_camera::table` (oak, walnut, laminate, fabric, board).
    pub table_surface: String,
    /// Correlated colour temperature of the overhead panels (the camera is white-balanced
    /// to them) and of the floor lamp, K.
    pub panel_kelvin: f64,
    pub lamp_kelvin: f64,
    pub scenarios: std::collections::BTreeMap<String, LightingScenario>,
}

/// One lighting condition. Illuminances are at the workspace centre on the table.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct LightingScenario {
    /// Direct illuminance from the overhead panels, lux.
    pub overhead_lux: f64,
    /// Direct illuminance from the floor lamp, lux (0 = no lamp).
    pub lamp_lux: f64,
    /// Lamp height above the table and horizontal distance from the workspace centre, m.
    pub lamp_height_m: f64,
    pub lamp_distance_m: f64,
    /// Lamp azimuth about the workspace centre, degrees from world x; `None` = drawn from
    /// the capture seed (a lamp "moved around the workspace").
    pub lamp_azimuth_deg: Option<f64>,
    /// Range the lamp illuminance is drawn from when `lamp_lux_max` > `lamp_lux`.
    pub lamp_lux_max: f64,
    /// Panels on a dimmer: the overhead illuminance is drawn from the capture seed in
    /// [`overhead_lux`, `overhead_lux_max`] when the latter is larger (0 = fixed).
    pub overhead_lux_max: f64,
    /// Domain randomisation of the colour image (the paired training captures): the table
    /// surface, the lamp's colour temperature and the camera's white balance are drawn
    /// from the capture seed (ranges in `glint_camera::light`).
    pub randomise: bool,
}

/// Where a scenario's floor lamp stands for one capture, and its direct illuminance at
/// the workspace centre.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Lamp {
    /// Position relative to the workspace centre on the table, m.
    pub position_m: [f64; 3],
    pub lux: f64,
}

impl LightingScenario {
    /// The lamp of a capture with `seed` (azimuth and illuminance drawn from it where the
    /// scenario leaves them open); `None` when the scenario has no lamp.
    pub fn lamp(&self, seed: u64) -> Option<Lamp> {
        if self.lamp_lux <= 0.0 {
            return None;
        }
        let mut r = crate::rng::Rng::fork(seed, 0x1A4B);
        let az = self.lamp_azimuth_deg.map(|a| a.to_radians()).unwrap_or_else(|| r.uniform(0.0, std::f64::consts::TAU));
        let lux =
            if self.lamp_lux_max > self.lamp_lux { r.uniform(self.lamp_lux, self.lamp_lux_max) } else { self.lamp_lux };
        let position_m = [self.lamp_distance_m * az.cos(), self.lamp_distance_m * az.sin(), self.lamp_height_m];
        Some(Lamp { position_m, lux })
    }
}

impl Default for LightingScenario {
    fn default() -> Self {
        Self {
            overhead_lux: 500.0,
            lamp_lux: 0.0,
            lamp_height_m: 1.2,
            lamp_distance_m: 1.0,
            lamp_azimuth_deg: None,
            lamp_lux_max: 0.0,
            overhead_lux_max: 0.0,
            randomise: false,
        }
    }
}

impl Default for LightingConfig {
    fn default() -> Self {
        let mut s = std::collections::BTreeMap::new();
        let base = LightingScenario::default();
        s.insert(
            "standard".to_string(),
            LightingScenario { overhead_lux: 435.0, lamp_azimuth_deg: Some(0.0), ..base.clone() },
        );
        s.insert(
            "dim".to_string(),
            LightingScenario { overhead_lux: 152.0, lamp_azimuth_deg: Some(0.0), ..base.clone() },
        );
        s.insert(
            "bright".to_string(),
            LightingScenario {
                overhead_lux: 435.0,
                lamp_lux: 217.0,
                lamp_lux_max: 391.0,
                lamp_height_m: 1.3,
                lamp_distance_m: 0.9,
                lamp_azimuth_deg: None,
                overhead_lux_max: 0.0,
                randomise: false,
            },
        );
        s.insert(
            "pairs".to_string(),
            LightingScenario {
                overhead_lux: 100.0,
                overhead_lux_max: 300.0,
                lamp_lux: 52.0,
                lamp_lux_max: 135.0,
                lamp_height_m: 1.2,
                lamp_distance_m: 1.0,
                lamp_azimuth_deg: None,
                randomise: true,
            },
        );
        s.insert(
            "extreme".to_string(),
            LightingScenario {
                overhead_lux: 0.0,
                lamp_lux: 152.0,
                lamp_lux_max: 0.0,
                lamp_height_m: 0.45,
                lamp_distance_m: 1.1,
                lamp_azimuth_deg: Some(60.0),
                overhead_lux_max: 0.0,
                randomise: false,
            },
        );
        Self {
            ambient_fraction: 0.15,
            ceiling_height_m: 2.3,
            table_surface: "oak".into(),
            panel_kelvin: 4000.0,
            lamp_kelvin: 2700.0,
            scenarios: s,
        }
    }
}

impl LightingConfig {
    /// Looks a scenario up by name, with the list of names in the error.
    pub fn scenario(&self, name: &str) -> Result<&LightingScenario, ConfigError> {
        self.scenarios.get(name).ok_or_else(|| ConfigError::Invalid {
            field: "lighting scenario".into(),
            reason: format!("{name:?} is not one of {:?}", self.scenarios.keys().collect::<Vec<_>>()),
        })
    }
}
