//! `glint check`: print figures and check them against what the issues require.

use clap::Subcommand;

use glint_shared::config::CellConfig;

#[derive(Debug, Subcommand)]
pub enum Check {
    /// FK test vectors and IK coverage of the workspace.
    Kinematics {
        #[arg(long, default_value_t = 11)]
        nx: usize,
        #[arg(long, default_value_t = 20)]
        ny: usize,
        #[arg(long, default_value_t = 16)]
        angles: usize,
    },
    /// The grasp label metric against physics rollouts.
    Labels {
        #[arg(long, default_value_t = 1000)]
        grasps: usize,
        #[arg(long, default_value_t = 2)]
        threads: usize,
        /// First scene seed (scenes are seed, seed + 1, ...).
        #[arg(long, default_value_t = 20_000)]
        seed: u64,
        #[arg(long)]
        verbose: bool,
    },
    /// The depth teacher: average precision on fresh held-out scenes, real frames.
    Teacher {
        /// The teacher's weights (default: the config's `perception.teacher_weights`).
        #[arg(long)]
        weights: Option<String>,
        #[arg(long, default_value_t = 60)]
        scenes: usize,
        #[arg(long, default_value_t = 2)]
        threads: usize,
    },
    /// RGB-ST's top grasp on the real PrimeSense colour frames.
    Students,
    /// Depth and colour figures of the camera per object category.
    Sensor {
        #[arg(long, default_value_t = 20)]
        scenes: usize,
        /// First scene seed (scene i is dropped from seed + i and rendered with noise
        /// seed seed - 4900 + i: 100 + i at the default).
        #[arg(long, default_value_t = 5000)]
        seed: u64,
    },
    /// How visible each category is in colour; the colour camera against the real frames.
    Colour {
        #[arg(long, default_value_t = 20)]
        scenes: usize,
        /// First scene seed (the renders use seed + 100 + i).
        #[arg(long, default_value_t = 5000)]
        seed: u64,
    },
    /// How far the students' labels lie from the object's colour (tall objects at the
    /// workspace's edge), before and after the labels are put on the camera's rays.
    Parallax {
        #[arg(long, default_value_t = 4000)]
        seed: u64,
    },
    /// Ground-truth and deliberately bad grasps in physics.
    Grasps {
        #[arg(long, default_value_t = 150)]
        attempts: usize,
        #[arg(long, default_value_t = 2)]
        threads: usize,
        #[arg(long, default_value_t = 1000)]
        seed: u64,
        #[arg(long)]
        verbose: bool,
    },
}

/// The teacher `check teacher` checks: `--weights`, else the one the config's cell runs.
fn teacher_weights(cfg: &CellConfig, given: Option<String>) -> std::path::PathBuf {
    glint_shared::paths::resolve(given.as_deref().unwrap_or(&cfg.perception.teacher_weights))
}

pub fn run(cfg: &CellConfig, cmd: Check) -> anyhow::Result<bool> {
    match cmd {
        Check::Kinematics { nx, ny, angles } => crate::checks::kinematics(cfg, nx, ny, angles),
        Check::Labels { grasps, threads, seed, verbose } => crate::checks::labels(cfg, grasps, threads, seed, verbose),
        Check::Teacher { weights, scenes, threads } => {
            crate::checks::teacher::check_teacher(cfg, &teacher_weights(cfg, weights), scenes, threads)
        }
        Check::Students => crate::checks::students::check_students(cfg, &crate::checks::real::real_frames_dir()),
        Check::Sensor { scenes, seed } => crate::checks::sensor::sensor(cfg, scenes, seed),
        Check::Colour { scenes, seed } => crate::checks::colour::colour(cfg, scenes, seed),
        Check::Parallax { seed } => crate::checks::parallax::parallax(cfg, seed),
        Check::Grasps { attempts, threads, seed, verbose } => {
            crate::checks::grasps(cfg, attempts, threads, seed, verbose)
        }
    }
}

#[cfg(test)]
mod tests {
    use clap::Parser;

    use super::*;

    #[test]
    fn check_teacher_checks_the_configs_teacher_unless_told_another() {
        let cli = crate::cli::Cli::try_parse_from(["glint", "check", "teacher"]).expect("parses");
        let crate::cli::Command::Check(Check::Teacher { weights, .. }) = cli.command else { panic!("check teacher") };
        assert_eq!(weights, None);
        let mut cfg = CellConfig::default();
        cfg.perception.teacher_weights = "/elsewhere/teacher.cbor".into();
        assert_eq!(teacher_weights(&cfg, weights), std::path::PathBuf::from("/elsewhere/teacher.cbor"));
        assert_eq!(teacher_weights(&cfg, Some("/given.cbor".into())), std::path::PathBuf::from("/given.cbor"));
    }
}
