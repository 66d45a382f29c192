//! `glint-planner`: turns a top-down grasp into a Sawyer joint-space plan.
//!
//! - [`ik`]: damped-least-squares IK with limits and a pull toward the current pose;
//! - [`trajectory`]: trapezoidal time parameterisation within velocity and
//!   acceleration limits;
//! - [`collision`]: sphere-cover checks against the table and the walls;
//! - [`plan`]: the whole attempt (approach, descent, close, lift, shake, carry, release);
//! - [`check`]: the IK coverage figures behind `glint check kinematics`;
//! - [`node`]: the Zenoh adapter (`glint/<cell>/planner/plan`).

pub mod check;
pub mod collision;
pub mod ik;
pub mod node;
pub mod plan;
pub mod trajectory;

pub use plan::{PlanError, Planner};
