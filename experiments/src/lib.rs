//! `glint-experiments`: the `glint` command line and the experiment machinery.

pub mod trials;
