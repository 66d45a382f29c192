//! The trained networks of a cell: their files found through the config
//! ([`glint_shared::paths`]), a clear error where they are missing, and the grid
//! perception uses for this cell.

use std::path::Path;

use glint_perception::heightmap::Grid;
use glint_perception::net::{CROP, Weights};
use glint_shared::config::CellConfig;

/// Loads teacher weights, naming where they were looked for and the command that makes
/// them when they are missing.
pub fn load_weights(path: &Path) -> anyhow::Result<Weights> {
    Weights::load(path).map_err(|e| {
        anyhow::anyhow!(
            "{e}; {} (make them with `glint data teacher` then `glint train teacher`)",
            glint_shared::paths::searched(path)
        )
    })
}

/// The grid perception uses for this cell.
pub fn cell_grid(cfg: &CellConfig) -> Grid {
    let [hx, hy] = glint_shared::cell::CellGeometry::new(cfg).half_size;
    Grid::centred(hx, hy, CROP / 2)
}

/// The perception node's networks from the config's weight files (a student whose
/// weights are missing makes its methods answer so).
pub fn load_perception(cfg: &CellConfig) -> anyhow::Result<glint_perception::Perception> {
    let path = glint_shared::paths::resolve(&cfg.perception.teacher_weights);
    let w = load_weights(&path)?;
    let student = |p: &str| {
        let path = glint_shared::paths::resolve(p);
        match glint_perception::net::Weights::load(&path) {
            Ok(w) => Some(w),
            Err(e) => {
                tracing::warn!("{e}: its methods will answer that the weights are missing");
                None
            }
        }
    };
    let (rgb, rgbd) = (student(&cfg.perception.rgb_st_weights), student(&cfg.perception.rgbd_st_weights));
    Ok(glint_perception::Perception::new(cfg, &w)?.with_students(rgb.as_ref(), rgbd.as_ref())?)
}
