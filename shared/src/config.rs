//! The cell configuration (`cell.toml`): typed, with defaults for every field, unknown
//! fields rejected, and validated as a whole by [`CellConfig::validate`].

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::error::ConfigError;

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
}

/// The perception node.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PerceptionConfig {
    /// Weights of the depth teacher (relative paths from the working directory).
    pub teacher_weights: String,
    /// Weights of the students (RGB-ST, RGBD-ST); a missing file leaves its methods
    /// answering that the weights are missing, the node still serves the others.
    pub rgb_st_weights: String,
    pub rgbd_st_weights: String,
    /// Fusion (`rgbd-m`, `adaptive`) grasps at the teacher's grasp height where the grasp
    /// centre has depth (true), or always with the guarded descent (false, the default), as
    /// the paper's RGBD-M (its fused grasps have no height; choosing one from both
    /// modalities is its named future work).
    pub fused_grasp_height: bool,
}

impl Default for PerceptionConfig {
    fn default() -> Self {
        Self {
            teacher_weights: "models/teacher/weights.cbor".into(),
            rgb_st_weights: "models/rgb-st/weights.cbor".into(),
            rgbd_st_weights: "models/rgbd-st/weights.cbor".into(),
            fused_grasp_height: false,
        }
    }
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

/// How nodes reach each other: every node is a Zenoh client of the cell's router.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ZenohConfig {
    /// The router's endpoint: `glint cell up` and `glint cell router` listen here, nodes connect here.
    pub router: String,
    /// How long a request waits for its reply, ms.
    pub query_timeout_ms: u64,
    /// Must be set to use an endpoint that is not loopback (a multi-machine deployment).
    pub allow_non_loopback: bool,
    /// Other routers this cell's router connects to (other machines' cells joining one
    /// experiment): explicit endpoints, checked like `router`; no scouting.
    pub peers: Vec<String>,
    /// Zenoh's own user/password authentication and access control on the router: one
    /// identity per node, `arm/execute` and `arm/reset` only for the planner and the
    /// runner, the camera publishing only its frames (see `docs/nodes.md`).
    pub access_control: bool,
    /// `user:password` per line, one per identity (camera, perception, planner, arm,
    /// runner, recorder). Empty: `$XDG_CONFIG_HOME/glint/<cell>.credentials` (else
    /// `~/.config/glint/...`), generated with random passwords on first use. Keep it
    /// outside the repository.
    pub credentials: String,
    /// The identity this process's sessions use (set per node; `runner` for the command
    /// line's clients). Not read from the file.
    #[serde(skip)]
    pub identity: Option<String>,
    /// The credentials file in use and its entries, once loaded ([`CellConfig::resolve_access`]).
    #[serde(skip)]
    pub secrets: Option<(std::path::PathBuf, std::collections::BTreeMap<String, String>)>,
}

impl Default for ZenohConfig {
    fn default() -> Self {
        Self {
            router: "tcp/127.0.0.1:7447".into(),
            query_timeout_ms: 30_000,
            allow_non_loopback: false,
            peers: Vec::new(),
            access_control: false,
            credentials: String::new(),
            identity: None,
            secrets: None,
        }
    }
}

/// The table and the aluminium walls around the workspace (world frame: origin at the
/// workspace centre on the table top, x away from the robot).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct WorkspaceConfig {
    /// Inner size of the walled workspace along world x and y, m.
    pub size_m: [f64; 2],
    pub wall_height_m: f64,
    pub wall_thickness_m: f64,
    pub table_friction: f64,
}

impl WorkspaceConfig {
    /// The largest random crop that fits in the workspace: its shorter side.
    pub fn max_crop_side_m(&self) -> f64 {
        self.size_m[0].min(self.size_m[1])
    }
}

impl Default for WorkspaceConfig {
    fn default() -> Self {
        Self { size_m: [0.38, 0.65], wall_height_m: 0.05, wall_thickness_m: 0.02, table_friction: 0.5 }
    }
}

impl WorkspaceConfig {
    /// Is (x, y) inside the walls, at least `margin` from them?
    pub fn contains(&self, x: f64, y: f64, margin: f64) -> bool {
        x.abs() <= self.size_m[0] / 2.0 - margin && y.abs() <= self.size_m[1] / 2.0 - margin
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RobotConfig {
    /// Position of right_arm_base_link in the world frame, m.
    pub base_xyz_m: [f64; 3],
    /// Yaw of right_arm_base_link about world z, rad.
    pub base_yaw_rad: f64,
    /// TCP position of the home pose (gripper pointing down), world frame. Held objects
    /// are released here, so it lies outside the workspace and out of the camera's view.
    pub home_tcp_m: [f64; 3],
}

impl Default for RobotConfig {
    fn default() -> Self {
        Self { base_xyz_m: [-0.65, 0.0, 0.10], base_yaw_rad: 0.0, home_tcp_m: [-0.1, 0.45, 0.30] }
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct GripperConfig {
    /// Grip force limit per finger, N (the electric gripper's effort limit is 20 N).
    pub force_n: f64,
    /// Finger speed while closing or opening, m/s per finger.
    pub speed_mps: f64,
    /// Friction of the finger pads.
    pub pad_friction: f64,
}

impl Default for GripperConfig {
    fn default() -> Self {
        Self { force_n: 10.0, speed_mps: 0.08, pad_friction: 1.0 }
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PlannerConfig {
    /// Pre-grasp: TCP this far above the grasp point, m.
    pub approach_height_m: f64,
    /// Lift after closing, m.
    pub lift_height_m: f64,
    /// Fraction of the URDF joint velocity limits that trajectories may use.
    pub velocity_scale: f64,
    /// Joint acceleration limits, rad/s^2 (not in the URDF; conservative values).
    pub acceleration_rad_s2: [f64; 7],
    /// Cartesian speed of descents and lifts, m/s.
    pub linear_speed_mps: f64,
    /// Lowest TCP height a grasp may ask for, m above the table.
    pub min_tcp_height_m: f64,
    /// A guarded descent is planned down to this TCP height and stops on contact.
    pub guarded_floor_m: f64,
    /// Sample period of planned trajectories, s.
    pub trajectory_dt_s: f64,
    /// Shake after the lift: amplitude along the closing axis (m), frequency (Hz), cycles.
    pub shake_amplitude_m: f64,
    pub shake_frequency_hz: f64,
    pub shake_cycles: u32,
    /// IK acceptance: position (m) and orientation (rad) error.
    pub ik_position_tol_m: f64,
    pub ik_angle_tol_rad: f64,
    /// Clearance that arm links must keep from the table and the walls, m.
    pub collision_margin_m: f64,
}

impl Default for PlannerConfig {
    fn default() -> Self {
        Self {
            approach_height_m: 0.15,
            lift_height_m: 0.2,
            velocity_scale: 0.6,
            acceleration_rad_s2: [6.0, 5.0, 8.0, 8.0, 12.0, 12.0, 15.0],
            linear_speed_mps: 0.1,
            min_tcp_height_m: 0.006,
            guarded_floor_m: 0.002,
            trajectory_dt_s: 1.0 / 120.0,
            shake_amplitude_m: 0.008,
            shake_frequency_hz: 1.5,
            shake_cycles: 2,
            ik_position_tol_m: 0.001,
            ik_angle_tol_rad: 0.01,
            collision_margin_m: 0.005,
        }
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SimConfig {
    /// Physics step, s.
    pub dt_s: f64,
    /// Solver iterations per step (8: with 4, friction at point contacts creeps).
    pub solver_iterations: u32,
    /// Inner PGS iterations per solver iteration. Two are needed for the finger servo
    /// and friction to converge (measured: 1 lets heavier objects slip out).
    pub pgs_iterations: u32,
    /// Contact spring frequency (Hz) and damping ratio (see reference/rapier.md).
    pub contact_hz: f64,
    pub contact_damping: f64,
    /// Objects are dropped from a box this size (x, y) centred over the workspace...
    pub drop_box_m: [f64; 2],
    /// ...at heights between these, m above the table.
    pub drop_height_m: [f64; 2],
    /// Longest settling time after a drop, s.
    pub settle_max_s: f64,
    /// An object counts as held if it is at least this far above the table at the check.
    pub hold_min_height_m: f64,
    /// Coefficient of rolling resistance (resisting torque = coefficient x weight x height
    /// of the centre of mass above the table) for objects resting on the table or on each
    /// other. rapier models none: without it, round objects that look still creep by
    /// millimetres once woken and a nudged cylinder rolls across the table.
    pub rolling_resistance: f64,
}

impl Default for SimConfig {
    fn default() -> Self {
        Self {
            dt_s: 1.0 / 240.0,
            solver_iterations: 8,
            pgs_iterations: 2,
            contact_hz: 120.0,
            contact_damping: 2.0,
            drop_box_m: [0.2, 0.3],
            drop_height_m: [0.06, 0.2],
            settle_max_s: 8.0,
            hold_min_height_m: 0.1,
            rolling_resistance: 0.02,
        }
    }
}

/// The overhead RGB-D camera (an ASUS Xtion Pro Live by default).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct CameraConfig {
    pub width_px: u32,
    pub height_px: u32,
    /// Focal lengths and principal point, px. The defaults follow from 58 x 45 degrees.
    pub fx_px: f64,
    pub fy_px: f64,
    pub cx_px: f64,
    pub cy_px: f64,
    /// Optical centre in the world frame, m.
    pub position_m: [f64; 3],
    /// The point the optical axis goes through.
    pub look_at_m: [f64; 3],
    /// World direction that appears toward the top of the image.
    pub image_up: [f64; 3],
    /// IR projector offset along the image x axis, m (PrimeSense: 75 mm).
    pub projector_baseline_m: f64,
    /// Depth outside this range reads 0, m.
    pub min_range_m: f64,
    pub max_range_m: f64,
    /// "fixed" (brightness follows the light) or "auto" (mean brightness held constant).
    pub exposure: Exposure,
    /// Fixed exposure: illuminance at which a white (0.8) surface reads 0.8 linear, lux.
    pub reference_lux: f64,
    /// Electrons at code 1.0 (sets the shot noise; 700 matches the red channel's noise on
    /// the real PrimeSense frames' board, docs/camera.md).
    pub full_well_e: f64,
    /// Read noise, electrons.
    pub read_noise_e: f64,
    /// Blur of the lens and the optical low-pass filter before the Bayer mosaic
    /// (Gaussian sigma, px); demosaicing adds its own.
    pub lens_blur_px: f64,
}

/// Exposure mode of the colour camera.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Exposure {
    Fixed,
    Auto,
}

impl Default for CameraConfig {
    fn default() -> Self {
        // 640 x 480 with 58 x 45 degrees: fx = 320 / tan 29 deg, fy = 240 / tan 22.5 deg.
        Self {
            width_px: 640,
            height_px: 480,
            fx_px: 577.3,
            fy_px: 579.4,
            cx_px: 319.5,
            cy_px: 239.5,
            position_m: [0.0, 0.0, 0.7],
            look_at_m: [0.0, 0.0, 0.0],
            image_up: [-1.0, 0.0, 0.0],
            projector_baseline_m: 0.075,
            min_range_m: 0.4,
            max_range_m: 3.5,
            exposure: Exposure::Fixed,
            reference_lux: 500.0,
            full_well_e: 700.0,
            read_noise_e: 5.0,
            lens_blur_px: 0.3,
        }
    }
}

/// The work-surface families the colour camera renders (`glint_camera::table::Family`).
pub const TABLE_SURFACES: [&str; 5] = ["oak", "walnut", "laminate", "fabric", "board"];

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
        crate::bus::check_endpoint(&self.zenoh.router, self.zenoh.allow_non_loopback)
            .map_err(|e| invalid("zenoh.router", e.to_string()))?;
        for p in &self.zenoh.peers {
            crate::bus::check_endpoint(p, self.zenoh.allow_non_loopback)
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

/// Writes a credentials file with a random 128-bit password per identity, readable by
/// its owner only.
fn generate_credentials(path: &Path) -> Result<(), ConfigError> {
    use std::io::Read;
    let p = path.display().to_string();
    let err = |e: std::io::Error| ConfigError::Read { path: p.clone(), reason: e.to_string() };
    if let Some(dir) = path.parent() {
        std::fs::create_dir_all(dir).map_err(err)?;
    }
    let mut random = std::fs::File::open("/dev/urandom").map_err(err)?;
    let mut text = String::from("# Glint cell credentials (user:password), generated; keep outside the repository.\n");
    for id in crate::keys::NodeName::ALL {
        let mut b = [0u8; 16];
        random.read_exact(&mut b).map_err(err)?;
        let hex: String = b.iter().map(|x| format!("{x:02x}")).collect();
        text.push_str(&format!("{id}:{hex}\n"));
    }
    let mut opts = std::fs::OpenOptions::new();
    opts.write(true).create_new(true);
    #[cfg(unix)]
    std::os::unix::fs::OpenOptionsExt::mode(&mut opts, 0o600);
    let mut f = opts.open(path).map_err(err)?;
    std::io::Write::write_all(&mut f, text.as_bytes()).map_err(err)?;
    Ok(())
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
