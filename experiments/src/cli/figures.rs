//! `glint figure`: one RGB-D frame as files, the catalogue sheet, the paper's Figure 4.

use std::path::PathBuf;

use clap::{Args, Subcommand};

use glint_shared::config::CellConfig;

pub use crate::figures::capture::CaptureArgs;

#[derive(Debug, Subcommand)]
pub enum FigureCmd {
    /// Render one RGB-D frame and save it as PNG files (colour, 16-bit depth in mm,
    /// depth preview) plus the intrinsics as JSON.
    Capture(CaptureArgs),
    /// Write a contact sheet of every test object, colour beside depth.
    Catalogue(CatalogueArgs),
    /// The paper's Figure 4: colour, depth and every method's score map for test objects.
    Heatmaps(HeatmapsArgs),
}

#[derive(Debug, Args)]
pub struct CatalogueArgs {
    #[arg(long, default_value = "catalogue.png")]
    pub out: PathBuf,
    #[arg(long, default_value = "standard")]
    pub scenario: String,
}

#[derive(Debug, Args)]
pub struct HeatmapsArgs {
    #[arg(long, default_value = "heatmaps.png")]
    pub out: PathBuf,
    #[arg(long, default_value_t = 4)]
    pub seed: u64,
}

pub async fn run(cfg: &CellConfig, cmd: FigureCmd) -> anyhow::Result<bool> {
    match cmd {
        FigureCmd::Capture(a) => crate::figures::capture::capture(cfg, &a).await,
        FigureCmd::Catalogue(CatalogueArgs { out, scenario }) => {
            crate::figures::capture::catalogue(cfg, &out, &scenario)
        }
        FigureCmd::Heatmaps(HeatmapsArgs { out, seed }) => crate::figures::heatmaps::heatmaps(cfg, &out, seed),
    }
}
