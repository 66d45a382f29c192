//! How two replies to the same recorded request differ (`glint replay --check`): two
//! proposals may differ in their bits (probabilities summed in another order) and still
//! choose the same grasp.

use glint_shared::msg::{Grasp, Proposal};

/// Whether two proposals choose the same grasp (its place, angle and height; its
/// probability aside), or both none for the same reason.
pub fn same_grasp(now: &Proposal, then: &Proposal) -> bool {
    let place = |p: &Proposal| p.grasp.clone().map(|g| Grasp { quality: None, ..g });
    place(now) == place(then) && now.reason == then.reason
}

/// How two proposals for the same request differ: the same grasp or another, their
/// probabilities, and the largest difference between their score maps' cells.
pub fn how_proposals_differ(now: &Proposal, then: &Proposal) -> String {
    let (a, b) = (now.score_map.cell_values(), then.score_map.cell_values());
    let map = if a.len() == b.len() && now.score_map.rows == then.score_map.rows {
        let d = a.iter().zip(&b).filter(|(x, y)| x.is_finite() && y.is_finite()).map(|(x, y)| (x - y).abs());
        format!("score maps differ by at most {:.2e}", d.fold(0.0f32, f32::max))
    } else {
        format!("score maps of {} and {} cells", a.len(), b.len())
    };
    let grasp = if same_grasp(now, then) {
        "the same grasp".to_string()
    } else {
        format!(
            "another grasp (pixel {:.1?} at {:.3} rad, recorded {:.1?} at {:.3} rad)",
            now.pixel, now.image_angle_rad, then.pixel, then.image_angle_rad
        )
    };
    format!("{grasp}, probability {:.6} (recorded {:.6}), {map}", now.quality, then.quality)
}

#[cfg(test)]
mod tests {
    use super::*;
    use glint_shared::msg::{Header, SCHEMA_VERSION};

    /// A proposal whose bits differ only in its probabilities chooses the same grasp; one
    /// of another place does not; the report says by how much the score maps differ.
    #[test]
    fn proposals_that_differ_only_in_probability_choose_the_same_grasp() {
        let map = |v: [f32; 2]| glint_shared::msg::ScoreMapMsg {
            rows: 1,
            cols: 2,
            origin_m: [0.0; 2],
            cell_m: 0.005,
            values: v.iter().flat_map(|x| x.to_le_bytes()).collect(),
        };
        let grasp = Grasp { x_m: 0.1, y_m: 0.0, angle_rad: 0.3, z_m: None, quality: Some(0.9), ray_from_m: None };
        let then = Proposal {
            schema: SCHEMA_VERSION,
            header: Header::default(),
            grasp: Some(grasp.clone()),
            reason: String::new(),
            pixel: [300.0, 200.0],
            image_angle_rad: 0.3,
            depth_m: 0.0,
            quality: 0.9,
            crops_tried: 0,
            score_map: map([0.9, 0.2]),
        };
        let now = Proposal {
            grasp: Some(Grasp { quality: Some(0.9000001), ..grasp.clone() }),
            quality: 0.9000001,
            score_map: map([0.9000001, 0.2]),
            ..then.clone()
        };
        assert!(same_grasp(&now, &then));
        let how = how_proposals_differ(&now, &then);
        assert!(how.starts_with("the same grasp") && how.contains("at most 1.19e-7"), "{how}");
        let moved = Proposal { grasp: Some(Grasp { x_m: 0.105, ..grasp }), ..then.clone() };
        assert!(!same_grasp(&moved, &then));
        assert!(how_proposals_differ(&moved, &then).starts_with("another grasp"));
        let none = Proposal { grasp: None, reason: "nothing above 0.4".into(), ..then.clone() };
        assert!(!same_grasp(&none, &then) && same_grasp(&none, &none));
    }
}
