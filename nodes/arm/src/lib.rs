//! `glint-arm`: the simulated Sawyer cell in rapier3d.
//!
//! - [`world`]: table, walls, kinematic arm links, force-limited fingers, objects;
//! - [`sim`]: the arm and its scene: reset (selection, drop and settle) and the driver of
//!   an execution;
//! - [`execution`]: a plan in the physics: validation, trajectories with the guarded
//!   descent, the gripper, the held / not-held judgement;
//! - [`node`]: the Zenoh adapter (reset, execute, scene; scene and joint-state topics);
//! - [`convert`]: the one nalgebra <-> glam boundary.
//!
//! Known limitations: the arm's links replay the plan kinematically (no arm dynamics),
//! so a link pushing an object cannot be stopped by it; contact before closing that
//! flings an object faster than 1 m/s marks the attempt invalid.

pub mod convert;
pub mod execution;
pub mod node;
pub mod sim;
pub mod world;

pub use sim::{ArmSim, Execution};

use glint_shared::msg::ErrorKind;
use glint_shared::robot::DOF;

/// Why the arm refused a request.
#[derive(Debug, Clone, thiserror::Error, PartialEq)]
#[non_exhaustive]
pub enum ArmError {
    #[error("bad input: {0}")]
    BadInput(String),
    #[error("bad input: {0}")]
    Object(#[from] glint_shared::scene::ObjectError),
    #[error("unknown catalogue {what}: {name:?}")]
    Unknown { what: &'static str, name: String },
    #[error("the plan starts at {plan:?} but the arm is at {arm:?} (max difference {diff:.4} rad)")]
    WrongStart { plan: [f64; DOF], arm: [f64; DOF], diff: f64 },
    #[error("no scene: reset first")]
    NoScene,
}

impl ArmError {
    pub fn kind(&self) -> ErrorKind {
        match self {
            ArmError::NoScene => ErrorKind::NotReady,
            _ => ErrorKind::BadInput,
        }
    }
}
