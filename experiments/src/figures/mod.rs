//! Figures: one RGB-D frame as files and the catalogue sheet ([`capture`]), the paper's
//! Figure 4 ([`heatmaps`]), the bitmap font they and the reports draw with ([`font`]), the
//! reports' pictures of attempts ([`shot`], chosen and sourced by [`gallery`]) and their
//! page ([`html`]).

pub mod bars;
pub mod capture;
pub mod font;
pub mod gallery;
pub mod heatmaps;
pub mod html;
pub mod shot;
