//! `glint-experiments`: the `glint` command line and the experiment machinery, by domain:
//!
//! - [`cli`]: the command line, a module per verb group;
//! - [`cell`]: running the router, the nodes or a whole simulated cell; a typed client;
//!   recording and replay;
//! - [`runner`]: experiments: the files, the protocols, the one attempt engine, the runner
//!   over Zenoh, the records, reports, and the fronts `glint run` and `eval isolated`;
//! - [`data`]: the teacher's data and the students' paired images, and their training;
//! - [`checks`]: `glint check ...`;
//! - [`figures`]: captures, the catalogue sheet, the heatmaps;
//! - [`reproduce`]: the whole paper from nothing;
//! - [`bench`]: `glint bench`, the speed of a frame and the proposals beside another build;
//! - leaves every domain may use: [`models`] (the trained networks' files, the cell's
//!   grid), [`names`] (the names a command line takes), [`work`] (threads, progress bars).
//!
//! No module imports one that imports it back (`docs/architecture.md`).

pub mod bench;
pub mod cell;
pub mod checks;
pub mod cli;
pub mod data;
pub mod figures;
pub mod models;
pub mod names;
pub mod reproduce;
pub mod runner;
pub mod work;
