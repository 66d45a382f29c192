//! Figures: one RGB-D frame as files and the catalogue sheet ([`capture`]), the paper's
//! Figure 4 ([`heatmaps`]), and the bitmap font they and the reports draw with ([`font`]).

pub mod capture;
pub mod font;
pub mod heatmaps;
