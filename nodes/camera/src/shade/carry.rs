//! What a colour frame carries to the next of the same arm pose, panels and projector
//! (`docs/camera.md`): the panels' visibility from the plane grids' nodes that only the
//! cell's fixed parts and the arm could shade, and a fixed pixel's ambient and direct light
//! where no object stood among its lights' blockers, with the tests that say where they
//! hold again. Every value taken is one the frame would have computed, bit for bit.

use parry3d::math::Vector;

use super::{Light, PlaneShadow, Shader, add, mul};
use crate::optics::NUDGE;
use crate::scene::Hit;

/// Cells a side of the tiles that say whether objects stand in any of their nodes' cones
/// (a tile's nodes are tested once a frame, for all the pixels that read them).
pub(super) const TILE: usize = 8;

/// A fixed pixel's light ([`Shader::fixed_colour`]): ambient and direct, no caustics,
/// where nothing but the cell's fixed parts and the arm could shade it; the grid and tile
/// its visibility is read from (`grid` u16::MAX: none).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Lit {
    e: [f32; 3],
    grid: u16,
    tile: u32,
    /// The lights in front of the point ([`super::Light::facing`]): their places are the
    /// same whenever the light is taken.
    facing: u32,
}

/// The panels' visibility from the plane grids' nodes that nothing but the cell's fixed
/// parts (table, walls) and the arm could shade, carried from one frame to the next
/// ([`crate::render::Renderer`] keeps it with the arm's pose and the panels' places it
/// holds for): per grid, per panel, per node, NaN where a node has no such value. A node
/// whose blockers are again the arm's parts alone takes the value without tracing: the
/// same inputs, so the same bits (`what_a_frame_carries_changes_no_bit_of_the_next_frame`).
pub type Carried = Vec<Vec<Option<Vec<f32>>>>;

impl PlaneShadow {
    /// The tile holding cell (r, c).
    fn tile(&self, (r, c): (usize, usize)) -> usize {
        (r / TILE) * self.tile_cols + c / TILE
    }

    /// What this grid carries to the next frame: the values traced or taken this frame
    /// that only fixed parts could shade, and the earlier ones of the nodes not read.
    fn carry(&self) -> Vec<Option<Vec<f32>>> {
        self.vis
            .iter()
            .enumerate()
            .map(|(k, v)| {
                let prior = self.prior.get(k).and_then(Option::as_ref);
                v.as_ref().map(|v| {
                    v.iter()
                        .enumerate()
                        .map(|(i, n)| match n.get() {
                            Some(&(x, true)) => x,
                            Some(_) => f32::NAN,
                            None => prior.map_or(f32::NAN, |p| p[i]),
                        })
                        .collect()
                })
            })
            .collect()
    }
}

impl Shader<'_> {
    /// What this frame carries to the next one of the same fixed parts ([`Carried`]).
    pub fn carry(&self) -> Carried {
        self.shadows.iter().map(PlaneShadow::carry).collect()
    }

    /// How many grid nodes took their value from the previous frame.
    pub fn reused(&self) -> usize {
        self.reused.load(std::sync::atomic::Ordering::Relaxed)
    }

    /// Whether no object stands in the cone of any node of tile `t` of grid `g` toward
    /// panel `k` this frame (tested once, for every pixel that asks): then every node's
    /// blockers there are the cell's and the arm's alone, as `plane_node` would find them.
    fn tile_clear(&self, g: &PlaneShadow, k: usize, t: usize) -> bool {
        let Some(tiles) = g.clear.get(k).and_then(Option::as_ref) else { return false };
        *tiles[t].get_or_init(|| {
            let l = &self.lights.points[k];
            let (r0, c0) = ((t / g.tile_cols) * TILE, (t % g.tile_cols) * TILE);
            let n = g.normal();
            (r0..=(r0 + TILE).min(g.rows - 1)).all(|r| {
                (c0..=(c0 + TILE).min(g.cols - 1))
                    .all(|c| !self.scene.objects_in_cone(g.node(r, c) + n * NUDGE, l.position, l.size / 2.0))
            })
        })
    }

    /// Colour of a diffuse first hit `h` on the cell's fixed parts or the arm, of albedo
    /// `albedo` ([`crate::ir::Fixed`]); `light`: its ambient and direct light (no
    /// caustics) an earlier frame of the same lights left where nothing but the cell's
    /// fixed parts and the arm could shade it, taken where that holds again ([`Self::
    /// still_lit`]), and kept for the next frame where it holds now. Returns the colour
    /// and whether `light` was taken.
    pub fn fixed_colour(&self, h: &Hit, albedo: [f32; 3], light: &mut Option<Lit>) -> ([f32; 3], bool) {
        let (p, n) = (h.point, h.normal);
        let kept = light.filter(|lit| self.still_lit(p, n, lit));
        let e = match kept {
            Some(lit) => lit.e,
            None => {
                let Light { e, fixed, plane, facing } = self.lit(p, n, 0, h.item);
                *light = (fixed && self.lights.points.len() <= 32).then(|| {
                    let (grid, tile) = plane.map_or((u16::MAX, 0), |g| (g.id, g.tile(g.cell(p).0) as u32));
                    Lit { e, grid, tile, facing }
                });
                e
            }
        };
        (mul(albedo, add(e, self.caustics.irradiance(p, n), 1.0)), kept.is_some())
    }

    /// Whether nothing but the cell's fixed parts and the arm can shade p (normal n) from
    /// any light in front of it this frame (`lit.facing`), as when `lit` was measured: on
    /// a plane grid its tile is clear of objects for each panel ([`Self::tile_clear`]);
    /// elsewhere, and for a point light, no object's bounding sphere meets its cone to the
    /// light (the cone its blockers come from) or its segment to it.
    fn still_lit(&self, p: Vector, n: Vector, lit: &Lit) -> bool {
        let origin = p + n * NUDGE;
        let grid = self.shadows.get(lit.grid as usize);
        self.lights.points.iter().enumerate().all(|(k, l)| {
            if lit.facing & (1 << k) == 0 {
                return true;
            }
            match grid {
                _ if l.size == 0.0 => !self.scene.objects_near(origin, l.position),
                Some(g) => self.tile_clear(g, k, lit.tile as usize),
                None => !self.scene.objects_in_cone(origin, l.position, l.size / 2.0),
            }
        })
    }
}
