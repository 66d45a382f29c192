//! `glint-shared`: the vocabulary every Glint node speaks.
//!
//! - [`msg`] and [`codec`]: message types and their one codec (CBOR, schema-versioned);
//! - [`keys`]: every Zenoh key expression;
//! - [`config`]: the typed `cell.toml`;
//! - [`bus`]: loopback-only Zenoh sessions and request helpers;
//! - [`telemetry`]: counted topics, query traces, node log lines (what recorders read);
//! - [`geometry`], [`scene`], [`catalogue`]: frames, objects and the object sets;
//! - [`robot`]: the Sawyer URDF and its forward kinematics;
//! - [`rng`]: the portable seeded generator behind every random choice;
//! - [`paths`]: where models, experiment files and real frames are found.

pub mod access;
pub mod bench;
pub mod bus;
pub mod catalogue;
pub mod cell;
pub mod codec;
pub mod config;
pub mod endpoint;
pub mod geometry;
pub mod grasp_quality;
pub mod grasp_truth;
pub mod keys;
pub mod method;
pub mod msg;
pub mod paper;
pub mod paths;
pub mod rng;
pub mod robot;
pub mod scene;
pub mod shapes;
pub mod telemetry;

pub use bus::BusError;
pub use codec::CodecError;
pub use config::ConfigError;
pub use robot::ModelError;
