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

pub use sim::{ArmError, ArmSim, Execution};
