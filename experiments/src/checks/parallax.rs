//! `glint check parallax`: how far a student's labels lie from the object's colour, before
//! and after the labels are put on the camera's rays (issue 19, item 4; `glint_perception::seen`).
//!
//! Scenes of one opaque cylinder (2.5 cm radius, 4 and 8 cm tall) at the workspace's
//! corners and edges, rendered by the camera. The figure, in mm: the colour map shows the
//! top's centre at the table point of its camera ray; the label of that cell describes a
//! footprint, before this issue the cell's own, now the point the cell's ray sees on the
//! measured height map (and, apart from the sensor, on the true one). The distance between
//! that footprint and the top's centre is how far a label lies from the colour it is
//! learned with. (The teacher's label centroid on these lone cylinders was tried as a second
//! figure and dropped: its labels at the corners are too weak, 0.0004 to 0.15, for a
//! centroid to measure anything but the teacher.)

use glint_camera::Renderer;
use glint_perception::heightmap::HeightMap;
use glint_perception::seen::Rays;
use glint_shared::config::CellConfig;
use glint_shared::geometry::Pose;
use glint_shared::msg::SceneState;
use glint_shared::scene::{Category, SceneObject, Shape};

use crate::models::cell_grid;

/// The acceptance line: after, at most this far for objects up to 8 cm tall, mm.
pub const AFTER_MAX_MM: f64 = 3.0;
/// Cylinder heights, m, and how far inside the workspace's edge their centres stand.
pub const HEIGHTS_M: [f64; 2] = [0.04, 0.08];
pub const INSET_M: f64 = 0.04;

/// One object's figures, mm: the top centre's colour cell against the footprint its
/// label describes, before (the cell's own footprint) and after (the point the cell's ray
/// sees on the measured height map; `ideal` on the true one).
#[derive(Debug, Clone, Copy)]
struct Figures {
    before: f64,
    after: f64,
    ideal: f64,
    /// The height (m) the centre's ray met on the measured map (the top's is `height`).
    met_m: f64,
    /// Over every point of the top (a 3 mm lattice up to 3 mm inside the rim): the share
    /// whose ray sees a point within [`AFTER_MAX_MM`] of it on the measured map, and the
    /// median distance, mm. One ray can meet a false reading of the sensor; the lattice
    /// says how much of the top is aligned.
    top_within: f64,
    top_median: f64,
}

fn dist_mm(a: [f64; 2], b: [f64; 2]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt() * 1e3
}

fn measure(
    cfg: &CellConfig,
    renderer: &Renderer,
    at: [f64; 2],
    height: f64,
    seed: u64,
) -> anyhow::Result<Option<Figures>> {
    let grid = cell_grid(cfg);
    let shape = Shape::Cylinder { radius_m: 0.025, half_height_m: height / 2.0 };
    let pose = Pose { position_m: [at[0], at[1], height / 2.0], orientation_xyzw: [0.0, 0.0, 0.0, 1.0] };
    let mut obj = SceneObject::plain(1, "cylinder", shape, Category::Opaque, pose);
    obj.spec.material.color_rgb = [0.15, 0.35, 0.7];
    let scene = SceneState::objects_only(seed, vec![obj]);
    let r = renderer.render(&scene, "standard", seed, None)?;
    let frame = renderer.frame(&r, "standard", seed, seed, 0);
    let hm = HeightMap::from_frame(&frame, &grid, None)?;
    let world_from_camera = frame.camera_pose.to_isometry();
    let rays = Rays::new(&hm, &world_from_camera);
    // Geometric: the top centre's table point, and what the label there describes.
    let top = [at[0], at[1], height];
    let t = rays.table_point(top);
    let seen = rays.seen(t[0], t[1]);
    // The same rays over the true heights: what the method leaves, apart from the sensor.
    let truth = HeightMap::from_depth(&r.truth_depth, &frame.intrinsics, &world_from_camera, &grid)?;
    let ideal = Rays::new(&truth, &world_from_camera).seen(t[0], t[1]);
    let mut top_err = Vec::new();
    let (step, reach) = (0.003, 0.025 - 0.003);
    let n = (reach / step) as i32;
    for i in -n..=n {
        for j in -n..=n {
            let p = [at[0] + i as f64 * step, at[1] + j as f64 * step];
            if (p[0] - at[0]).hypot(p[1] - at[1]) <= reach {
                let t = rays.table_point([p[0], p[1], height]);
                let q = rays.seen(t[0], t[1]);
                top_err.push(dist_mm([q[0], q[1]], p));
            }
        }
    }
    top_err.sort_by(f64::total_cmp);
    let within = top_err.iter().filter(|e| **e <= AFTER_MAX_MM).count();
    Ok(Some(Figures {
        before: dist_mm(t, at),
        after: dist_mm([seen[0], seen[1]], at),
        ideal: dist_mm([ideal[0], ideal[1]], at),
        met_m: seen[2],
        top_within: within as f64 / top_err.len() as f64,
        top_median: top_err[top_err.len() / 2],
    }))
}

/// `glint check parallax`.
pub fn parallax(cfg: &CellConfig, seed: u64) -> anyhow::Result<bool> {
    let renderer = Renderer::new(cfg)?;
    let [hx, hy] = glint_shared::cell::CellGeometry::new(cfg).half_size;
    let (ex, ey) = (hx - INSET_M, hy - INSET_M);
    let spots = [[ex, ey], [-ex, ey], [ex, -ey], [-ex, -ey], [ex, 0.0], [0.0, ey], [0.0, 0.0]];
    println!("parallax: a 2.5 cm radius cylinder at the workspace's corners, edges and centre (mm; before -> after):");
    println!(
        "  {:>6} {:>16} {:>8} {:>8} {:>14} {:>8} {:>12} {:>10}",
        "height", "at (m)", "before", "after", "after (truth)", "met (m)", "top <= 3 mm", "top median"
    );
    let (mut worst, mut worst_ideal, mut within, mut n) = (0.0f64, 0.0f64, 0, 0);
    let mut top_shares = Vec::new();
    for (hi, &height) in HEIGHTS_M.iter().enumerate() {
        for (si, at) in spots.iter().enumerate() {
            let Some(f) = measure(cfg, &renderer, *at, height, seed.wrapping_add((hi * 10 + si) as u64))? else {
                println!("  {:>5.0}cm ({:>6.3}, {:>6.3}) not seen", height * 100.0, at[0], at[1]);
                continue;
            };
            println!(
                "  {:>5.0}cm ({:>6.3}, {:>6.3}) {:>8.1} {:>8.1} {:>14.1} {:>8.3} {:>12.3} {:>10.1}",
                height * 100.0,
                at[0],
                at[1],
                f.before,
                f.after,
                f.ideal,
                f.met_m,
                f.top_within,
                f.top_median
            );
            if at != &[0.0, 0.0] {
                worst = worst.max(f.after);
                worst_ideal = worst_ideal.max(f.ideal);
                within += (f.after <= AFTER_MAX_MM) as usize;
                top_shares.push(f.top_within);
                n += 1;
            }
        }
    }
    let pass = n > 0 && worst <= AFTER_MAX_MM;
    println!(
        "summary: after, at the workspace's edge, {within}/{n} objects up to {:.0} cm tall within {AFTER_MAX_MM} mm on the measured depth, the largest {worst:.1} mm ({worst_ideal:.1} mm on the true depth): {}",
        HEIGHTS_M[1] * 100.0,
        if pass { "PASS" } else { "FAIL" }
    );
    top_shares.sort_by(f64::total_cmp);
    if let (Some(lo), false) = (top_shares.first(), top_shares.is_empty()) {
        println!(
            "  over each top's lattice of points (one ray can meet a false in-front reading of the sensor): within {AFTER_MAX_MM} mm on the measured depth {:.3} of the points at the least, {:.3} at the median object",
            lo,
            top_shares[top_shares.len() / 2]
        );
    }
    Ok(pass)
}

#[cfg(test)]
mod tests {
    #[test]
    fn the_parallax_line_and_its_objects_are_the_issues() {
        assert_eq!((super::AFTER_MAX_MM, super::HEIGHTS_M, super::INSET_M), (3.0, [0.04, 0.08], 0.04));
    }
}
