//! `glint-experiments`: the `glint` command line and the experiment machinery.
//!
//! - [`cli`]: commands; [`cell`]: running the router and nodes; [`client`]: a typed
//!   client of a running cell; [`run`]: the main job; [`checks`]: `glint check ...`;
//!   [`trials`]: in-process scripted attempts.

pub mod camera;
pub mod cell;
pub mod checks;
pub mod cli;
pub mod client;
pub mod colour_check;
pub mod eval;
pub mod font;
pub mod heatmaps;
pub mod pairs;
pub mod parallax;
pub mod real;
pub mod record;
pub mod replay;
pub mod reproduce;
pub mod run;
pub mod runner;
pub mod sensor_check;
pub mod teacher;
pub mod trials;
