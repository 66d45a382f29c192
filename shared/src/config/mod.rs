//! The cell configuration (`cell.toml`): typed, with defaults for every field, unknown
//! fields rejected, and validated as a whole by [`CellConfig::validate`].

use std::path::Path;

use serde::{Deserialize, Serialize};

mod camera;
mod cell;
mod lighting;
mod perception;
mod view;
mod zenoh;

pub use camera::*;
pub use cell::*;
pub use lighting::*;
pub use perception::*;
pub use view::*;
use zenoh::generate_credentials;

/// Problems with a cell configuration.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ConfigError {
    #[error("cannot read config file {path}: {reason}")]
    Read { path: String, reason: String },
    #[error("config {path} does not parse: {reason}")]
    Parse { path: String, reason: String },
    #[error("config value {field} is invalid: {reason}")]
    Invalid { field: String, reason: String },
}
pub use zenoh::*;

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(default, deny_unknown_fields)]
pub struct CellConfig {
    pub cell: CellSection,
    pub zenoh: ZenohConfig,
    pub workspace: WorkspaceConfig,
    pub robot: RobotConfig,
    pub gripper: GripperConfig,
    pub planner: PlannerConfig,
    pub sim: SimConfig,
    pub camera: CameraConfig,
    pub lighting: LightingConfig,
    pub perception: PerceptionConfig,
    pub view: ViewConfig,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct CellSection {
    /// Key prefix of this cell: `glint/<id>/...`. One key chunk: letters, digits, `-`, `_`.
    pub id: String,
}

impl Default for CellSection {
    fn default() -> Self {
        Self { id: "cell0".into() }
    }
}

fn invalid(field: &str, reason: impl Into<String>) -> ConfigError {
    ConfigError::Invalid { field: field.into(), reason: reason.into() }
}

fn positive(field: &str, v: f64) -> Result<(), ConfigError> {
    if v.is_finite() && v > 0.0 { Ok(()) } else { Err(invalid(field, format!("must be a positive number, got {v}"))) }
}

fn finite(field: &str, v: &[f64]) -> Result<(), ConfigError> {
    if v.iter().all(|x| x.is_finite()) { Ok(()) } else { Err(invalid(field, format!("must be finite, got {v:?}"))) }
}

impl CellConfig {
    /// Reads, parses and validates a config file.
    pub fn load(path: &Path) -> Result<Self, ConfigError> {
        let p = path.display().to_string();
        let text =
            std::fs::read_to_string(path).map_err(|e| ConfigError::Read { path: p.clone(), reason: e.to_string() })?;
        Self::parse(&text, &p)
    }

    /// Makes the relative file paths found beside the config file (folder `dir`) point
    /// there: the weights and a credentials file ([`crate::paths`]). Paths not found
    /// there stay as they are, for the working directory and the data directory.
    pub fn anchor(&mut self, dir: &Path) {
        let p = &mut self.perception;
        for path in [&mut p.teacher_weights, &mut p.rgb_st_weights, &mut p.rgbd_st_weights, &mut self.zenoh.credentials]
        {
            if let Some(found) = crate::paths::beside(dir, path) {
                *path = found;
            }
        }
    }

    /// Parses and validates config text; `origin` names it in errors.
    pub fn parse(text: &str, origin: &str) -> Result<Self, ConfigError> {
        let cfg: Self =
            toml::from_str(text).map_err(|e| ConfigError::Parse { path: origin.into(), reason: e.to_string() })?;
        cfg.validate()?;
        Ok(cfg)
    }

    /// With `zenoh.access_control`, loads the credentials file (generating the default one
    /// with random passwords if it does not exist yet); every identity must be in it.
    pub fn resolve_access(&mut self) -> Result<(), ConfigError> {
        if !self.zenoh.access_control || self.zenoh.secrets.is_some() {
            return Ok(());
        }
        let path = if self.zenoh.credentials.is_empty() {
            let base = std::env::var_os("XDG_CONFIG_HOME")
                .map(std::path::PathBuf::from)
                .or_else(|| std::env::var_os("HOME").map(|h| std::path::PathBuf::from(h).join(".config")))
                .ok_or_else(|| invalid("zenoh.credentials", "empty, and neither XDG_CONFIG_HOME nor HOME is set"))?;
            let path = base.join("glint").join(format!("{}.credentials", self.cell.id));
            if !path.exists() {
                generate_credentials(&path)?;
            }
            path
        } else {
            std::path::PathBuf::from(&self.zenoh.credentials)
        };
        let p = path.display().to_string();
        let text =
            std::fs::read_to_string(&path).map_err(|e| ConfigError::Read { path: p.clone(), reason: e.to_string() })?;
        let mut map = std::collections::BTreeMap::new();
        for (n, line) in text.lines().enumerate().filter(|(_, l)| !l.trim().is_empty() && !l.starts_with('#')) {
            let (u, pw) = line
                .split_once(':')
                .filter(|(u, pw)| !u.is_empty() && !pw.is_empty())
                .ok_or_else(|| invalid("zenoh.credentials", format!("{p} line {}: not user:password", n + 1)))?;
            map.insert(u.to_string(), pw.to_string());
        }
        for id in crate::keys::NodeName::ALL {
            if !map.contains_key(id.as_str()) {
                return Err(invalid("zenoh.credentials", format!("{p} has no entry for the identity {id}")));
            }
        }
        self.zenoh.secrets = Some((path, map));
        Ok(())
    }

    pub fn validate(&self) -> Result<(), ConfigError> {
        let id = &self.cell.id;
        if id.is_empty() || !id.chars().all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_') {
            return Err(invalid("cell.id", format!("{id:?} must be letters, digits, '-' or '_'")));
        }
        crate::endpoint::check_endpoint(&self.zenoh.router, self.zenoh.allow_non_loopback)
            .map_err(|e| invalid("zenoh.router", e.to_string()))?;
        for p in &self.zenoh.peers {
            crate::endpoint::check_endpoint(p, self.zenoh.allow_non_loopback)
                .map_err(|e| invalid("zenoh.peers", e.to_string()))?;
            if *p == self.zenoh.router {
                return Err(invalid("zenoh.peers", format!("{p} is this cell's own router")));
            }
        }
        if self.zenoh.access_control && !self.zenoh.peers.is_empty() {
            return Err(invalid(
                "zenoh.access_control",
                "not supported with zenoh.peers yet (the routers would need identities of their own)",
            ));
        }
        self.view.check()?;
        if self.zenoh.query_timeout_ms == 0 {
            return Err(invalid("zenoh.query_timeout_ms", "must be > 0"));
        }
        let w = &self.workspace;
        positive("workspace.size_m[0]", w.size_m[0])?;
        positive("workspace.size_m[1]", w.size_m[1])?;
        positive("workspace.wall_height_m", w.wall_height_m)?;
        positive("workspace.wall_thickness_m", w.wall_thickness_m)?;
        positive("workspace.table_friction", w.table_friction)?;
        finite("robot.base_xyz_m", &self.robot.base_xyz_m)?;
        finite("robot.home_tcp_m", &self.robot.home_tcp_m)?;
        finite("robot.base_yaw_rad", &[self.robot.base_yaw_rad])?;
        let g = &self.gripper;
        positive("gripper.force_n", g.force_n)?;
        if g.force_n > 20.0 {
            return Err(invalid(
                "gripper.force_n",
                format!("{} N is above the gripper's 20 N effort limit", g.force_n),
            ));
        }
        positive("gripper.speed_mps", g.speed_mps)?;
        positive("gripper.pad_friction", g.pad_friction)?;
        let p = &self.planner;
        for (f, v) in [
            ("planner.approach_height_m", p.approach_height_m),
            ("planner.lift_height_m", p.lift_height_m),
            ("planner.velocity_scale", p.velocity_scale),
            ("planner.linear_speed_mps", p.linear_speed_mps),
            ("planner.trajectory_dt_s", p.trajectory_dt_s),
            ("planner.shake_frequency_hz", p.shake_frequency_hz),
            ("planner.ik_position_tol_m", p.ik_position_tol_m),
            ("planner.ik_angle_tol_rad", p.ik_angle_tol_rad),
        ] {
            positive(f, v)?;
        }
        if p.velocity_scale > 1.0 {
            return Err(invalid("planner.velocity_scale", "must be at most 1"));
        }
        for (i, a) in p.acceleration_rad_s2.iter().enumerate() {
            positive(&format!("planner.acceleration_rad_s2[{i}]"), *a)?;
        }
        finite(
            "planner.shake_amplitude_m",
            &[p.shake_amplitude_m, p.min_tcp_height_m, p.guarded_floor_m, p.collision_margin_m],
        )?;
        let s = &self.sim;
        positive("sim.dt_s", s.dt_s)?;
        if s.dt_s > 0.02 {
            return Err(invalid("sim.dt_s", format!("{} s is too coarse for stable grasps (at most 0.02)", s.dt_s)));
        }
        if s.solver_iterations == 0 || s.pgs_iterations == 0 {
            return Err(invalid("sim.solver_iterations", "solver_iterations and pgs_iterations must be > 0"));
        }
        positive("sim.contact_hz", s.contact_hz)?;
        positive("sim.contact_damping", s.contact_damping)?;
        positive("sim.settle_max_s", s.settle_max_s)?;
        if !(0.0..=1.0).contains(&s.rolling_resistance) {
            return Err(invalid("sim.rolling_resistance", format!("{} must be in [0, 1]", s.rolling_resistance)));
        }
        finite("sim.drop_box_m", &s.drop_box_m)?;
        if s.drop_height_m[0] > s.drop_height_m[1] || s.drop_height_m[0] < 0.0 {
            return Err(invalid(
                "sim.drop_height_m",
                format!("{:?} must be [low, high] with 0 <= low <= high", s.drop_height_m),
            ));
        }
        let c = &self.camera;
        if c.width_px == 0 || c.height_px == 0 || c.width_px > 4096 || c.height_px > 4096 {
            return Err(invalid(
                "camera.width_px/height_px",
                format!("{} x {} must be between 1 and 4096", c.width_px, c.height_px),
            ));
        }
        for (f, v) in [
            ("camera.fx_px", c.fx_px),
            ("camera.fy_px", c.fy_px),
            ("camera.reference_lux", c.reference_lux),
            ("camera.full_well_e", c.full_well_e),
            ("camera.max_range_m", c.max_range_m),
        ] {
            positive(f, v)?;
        }
        for (f, v, max) in [("camera.read_noise_e", c.read_noise_e, 1e4), ("camera.lens_blur_px", c.lens_blur_px, 5.0)]
        {
            if !(0.0..=max).contains(&v) {
                return Err(invalid(f, format!("must be in [0, {max}], got {v}")));
            }
        }
        finite("camera.cx_px/cy_px", &[c.cx_px, c.cy_px, c.projector_baseline_m, c.min_range_m])?;
        finite("camera.position_m", &c.position_m)?;
        finite("camera.look_at_m", &c.look_at_m)?;
        finite("camera.image_up", &c.image_up)?;
        if c.position_m[2] <= 0.0 {
            return Err(invalid(
                "camera.position_m",
                format!("the camera is at z = {} m, at or below the table top", c.position_m[2]),
            ));
        }
        let d: Vec<f64> = (0..3).map(|k| c.look_at_m[k] - c.position_m[k]).collect();
        let n = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
        let u = c.image_up;
        let dot = (d[0] * u[0] + d[1] * u[1] + d[2] * u[2])
            / n.max(1e-12)
            / (u[0] * u[0] + u[1] * u[1] + u[2] * u[2]).sqrt().max(1e-12);
        if n < 1e-6 || dot.abs() > 0.999 {
            return Err(invalid(
                "camera.look_at_m/image_up",
                "the optical axis must have a length and must not be parallel to image_up",
            ));
        }
        let l = &self.lighting;
        if !(0.0..=1.0).contains(&l.ambient_fraction) {
            return Err(invalid("lighting.ambient_fraction", "must be in [0, 1]"));
        }
        positive("lighting.ceiling_height_m", l.ceiling_height_m)?;
        if !TABLE_SURFACES.contains(&l.table_surface.as_str()) {
            return Err(invalid(
                "lighting.table_surface",
                format!("{:?} is not one of {TABLE_SURFACES:?}", l.table_surface),
            ));
        }
        for (k, v) in [("lighting.panel_kelvin", l.panel_kelvin), ("lighting.lamp_kelvin", l.lamp_kelvin)] {
            if !(1000.0..=20000.0).contains(&v) {
                return Err(invalid(k, format!("must be a colour temperature in 1000-20000 K, got {v}")));
            }
        }
        if l.scenarios.is_empty() {
            return Err(invalid("lighting.scenarios", "at least one scenario is needed"));
        }
        for (name, sc) in &l.scenarios {
            let f = |k: &str| format!("lighting.scenarios.{name}.{k}");
            for (k, v) in [
                ("overhead_lux", sc.overhead_lux),
                ("lamp_lux", sc.lamp_lux),
                ("lamp_lux_max", sc.lamp_lux_max),
                ("overhead_lux_max", sc.overhead_lux_max),
            ] {
                if !(v.is_finite() && v >= 0.0) {
                    return Err(invalid(&f(k), format!("must be >= 0, got {v}")));
                }
            }
            if sc.lamp_lux > 0.0 {
                positive(&f("lamp_height_m"), sc.lamp_height_m)?;
                positive(&f("lamp_distance_m"), sc.lamp_distance_m)?;
            }
            if sc.overhead_lux + sc.lamp_lux <= 0.0 {
                return Err(invalid(&f("overhead_lux"), "a scenario needs some light"));
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn committed_cell_toml_parses_and_equals_the_defaults() {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../cell.toml");
        let cfg = CellConfig::load(&path).expect("cell.toml parses");
        assert_eq!(cfg, CellConfig::default(), "cell.toml documents the defaults; keep them in step");
    }

    #[test]
    fn unknown_fields_and_bad_values_are_named() {
        let e = CellConfig::parse("[cell]\nid = \"a\"\ncolour = 3\n", "t").unwrap_err();
        assert!(e.to_string().contains("colour"), "{e}");
        let e = CellConfig::parse("[gripper]\nforce_n = -1.0\n", "t").unwrap_err();
        assert!(e.to_string().contains("gripper.force_n"), "{e}");
        let e = CellConfig::parse("[sim]\nrolling_resistance = -0.1\n", "t").unwrap_err();
        assert!(e.to_string().contains("sim.rolling_resistance"), "{e}");
        let e = CellConfig::parse("[cell]\nid = \"a/b\"\n", "t").unwrap_err();
        assert!(e.to_string().contains("cell.id"), "{e}");
        // Every interface (built at run time so no config file ever contains it).
        let any = ["0"; 4].join(".");
        let e = CellConfig::parse(&format!("[zenoh]\nrouter = \"tcp/{any}:7447\"\n"), "t").unwrap_err();
        assert!(e.to_string().contains("loopback"), "{e}");
        let e = CellConfig::load(Path::new("/nonexistent/cell.toml")).unwrap_err();
        assert!(e.to_string().contains("/nonexistent/cell.toml"), "{e}");
    }

    #[test]
    fn access_control_loads_credentials_and_generates_a_default_file_with_every_identity() {
        let dir = std::env::temp_dir().join(format!("glint-creds-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let mut cfg = CellConfig::default();
        cfg.zenoh.access_control = true;
        cfg.zenoh.credentials = dir.join("given").display().to_string();
        let e = cfg.clone().resolve_access().unwrap_err();
        assert!(e.to_string().contains("given"), "a missing file is named: {e}");
        std::fs::create_dir_all(&dir).expect("dir");
        std::fs::write(dir.join("given"), "camera:a\nplanner:b\n").expect("write");
        let e = cfg.clone().resolve_access().unwrap_err();
        assert!(e.to_string().contains("no entry for the identity perception"), "{e}");
        // The generated default: every identity, 32 hex digits each, owner-only.
        let path = dir.join("generated");
        generate_credentials(&path).expect("generate");
        cfg.zenoh.credentials = path.display().to_string();
        cfg.resolve_access().expect("loads");
        let (_, map) = cfg.zenoh.secrets.as_ref().expect("secrets");
        assert_eq!(map.len(), crate::keys::NodeName::ALL.len());
        assert!(map.values().all(|p| p.len() == 32 && p.chars().all(|c| c.is_ascii_hexdigit())));
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt;
            let mode = std::fs::metadata(&path).expect("meta").permissions().mode() & 0o777;
            assert_eq!(mode, 0o600);
        }
        assert!(generate_credentials(&path).is_err(), "an existing file is never overwritten");
        std::fs::remove_dir_all(&dir).ok();
    }
}
