//! What the method and the runner say: the chosen method's score map (an image and a grid
//! on the table) and each attempt's outcome (JSON).

use foxglove::messages as fx;
use nalgebra::Isometry3;

use glint_shared::msg::{AttemptRecord, ScoreMapMsg};

use super::{Derived, Deriver, encoded, fx_pose, stamp};

impl Deriver {
    /// The chosen method's score map (best probability per output cell): an `rgb8` image,
    /// one pixel per cell (row i at world y = origin + i cells, column j at x), on the
    /// inferno ramp from 0 (black) to 1 (pale yellow), and a `foxglove.Grid` of the
    /// probabilities lying on the table in the 3D view.
    pub fn score_map(&self, cell: &str, m: &ScoreMapMsg, time_ns: u64) -> Vec<Derived> {
        let (rows, cols) = (m.rows as usize, m.cols as usize);
        if rows == 0 || cols == 0 || m.values.len() != 4 * rows * cols || m.cell_m.is_nan() || m.cell_m <= 0.0 {
            return Vec::new();
        }
        let p = m.cell_values();
        let image = fx::RawImage {
            timestamp: stamp(time_ns),
            frame_id: format!("{cell}/world"),
            width: m.cols,
            height: m.rows,
            encoding: "rgb8".into(),
            step: 3 * m.cols,
            data: p.iter().flat_map(|&v| inferno(v)).collect::<Vec<u8>>().into(),
        };
        let h = m.cell_m / 2.0;
        let corner = Isometry3::translation(m.origin_m[0] - h, m.origin_m[1] - h, 0.002);
        let grid = fx::Grid {
            timestamp: stamp(time_ns),
            frame_id: format!("{cell}/world"),
            pose: fx_pose(&corner),
            column_count: m.cols,
            cell_size: Some(fx::Vector2 { x: m.cell_m, y: m.cell_m }),
            row_stride: 4 * m.cols,
            cell_stride: 4,
            fields: vec![fx::PackedElementField {
                name: "probability".into(),
                offset: 0,
                r#type: fx::packed_element_field::NumericType::Float32 as i32,
            }],
            data: m.values.clone().into(),
        };
        [encoded(format!("/{cell}/score_map"), &image), encoded(format!("/{cell}/score_grid"), &grid)]
            .into_iter()
            .flatten()
            .collect()
    }

    /// An attempt's outcome as JSON (`glint.Attempt`, with its JSON Schema).
    pub fn attempt(&self, cell: &str, a: &AttemptRecord, time_ns: u64) -> Vec<Derived> {
        let value = serde_json::json!({
            "timestamp": { "sec": time_ns / 1_000_000_000, "nsec": time_ns % 1_000_000_000 },
            "experiment": a.experiment, "method": a.method, "set": a.set, "lighting": a.lighting,
            "trial": a.trial, "attempt": a.attempt, "seed": a.seed, "success": a.success, "reason": a.reason,
        });
        super::json(format!("/{cell}/attempt"), "glint.Attempt", ATTEMPT_SCHEMA, &value)
    }
}

/// The inferno colour ramp (matplotlib's, five of its stops, linear between them) at `v`
/// clamped to 0..=1; NaN reads 0.
pub fn inferno(v: f32) -> [u8; 3] {
    const STOPS: [[f32; 3]; 5] =
        [[0.0, 0.0, 4.0], [87.0, 16.0, 110.0], [188.0, 55.0, 84.0], [249.0, 142.0, 9.0], [252.0, 255.0, 164.0]];
    let x = if v.is_nan() { 0.0 } else { v.clamp(0.0, 1.0) } * 4.0;
    let i = (x as usize).min(3);
    let f = x - i as f32;
    let (a, b) = (STOPS[i], STOPS[i + 1]);
    [0, 1, 2].map(|k| (a[k] + f * (b[k] - a[k])).round() as u8)
}

const ATTEMPT_SCHEMA: &str = r#"{
  "title": "glint.Attempt",
  "type": "object",
  "properties": {
    "timestamp": { "type": "object", "properties": { "sec": { "type": "integer" }, "nsec": { "type": "integer" } } },
    "experiment": { "type": "string" }, "method": { "type": "string" }, "set": { "type": "string" },
    "lighting": { "type": "string" }, "trial": { "type": "integer" }, "attempt": { "type": "integer" },
    "seed": { "type": "integer" }, "success": { "type": "boolean" }, "reason": { "type": "string" }
  }
}"#;

#[cfg(test)]
mod tests {
    use super::*;
    use foxglove::Decode;
    use glint_shared::config::CellConfig;

    #[test]
    fn the_score_map_is_an_inferno_image_and_a_grid_lying_on_its_cells() {
        // The ramp's ends and middle are matplotlib's inferno; NaN and out-of-range clamp.
        assert_eq!((inferno(0.0), inferno(0.5), inferno(1.0)), ([0, 0, 4], [188, 55, 84], [252, 255, 164]));
        assert_eq!((inferno(f32::NAN), inferno(-1.0), inferno(2.0)), (inferno(0.0), inferno(0.0), inferno(1.0)));
        let values: Vec<u8> = [0.0f32, 0.25, 0.5, 0.75, 1.0, 0.5].iter().flat_map(|v| v.to_le_bytes()).collect();
        let m = ScoreMapMsg { rows: 2, cols: 3, origin_m: [0.1, -0.2], cell_m: 0.012, values };
        let d = Deriver::new(&CellConfig::default()).score_map("c", &m, 5);
        let topics: Vec<&str> = d.iter().map(|d| d.topic.as_str()).collect();
        assert_eq!(topics, ["/c/score_map", "/c/score_grid"]);
        let img = fx::RawImage::decode(&d[0].data[..]).expect("image");
        assert_eq!((img.width, img.height, img.step, img.encoding.as_str()), (3, 2, 9, "rgb8"));
        assert_eq!(&img.data[9..12], &inferno(0.75), "row 1, column 0 is the fourth value");
        let grid = fx::Grid::decode(&d[1].data[..]).expect("grid");
        let p = grid.pose.and_then(|p| p.position).expect("pose");
        // The grid's corner half a cell before cell (0, 0)'s centre.
        assert!((p.x - 0.094).abs() < 1e-12 && (p.y + 0.206).abs() < 1e-12, "{p:?}");
        assert_eq!((grid.column_count, grid.row_stride, grid.data.len()), (3, 12, 24));
        // A map whose values do not fill it derives nothing.
        let short = ScoreMapMsg { values: vec![0; 8], ..m };
        assert!(Deriver::new(&CellConfig::default()).score_map("c", &short, 5).is_empty());
    }
}
