//! The paper's results (real robot, success rate mean and std over 5 trials), from
//! `docs/sources.md` (The paper), to set beside the simulated ones.

use super::spec::PaperTable;

/// (method, [opaque, transparent, specular] as (mean, std)).
pub type Row = (&'static str, [(f64, f64); 3]);

pub const TABLE_I: [Row; 4] = [
    ("fc-gqcnn", [(0.92, 0.06), (0.40, 0.08), (0.48, 0.17)]),
    ("rgb-st", [(0.89, 0.04), (0.79, 0.09), (0.71, 0.04)]),
    ("rgbd-st", [(0.91, 0.06), (0.77, 0.08), (0.83, 0.04)]),
    ("rgbd-m", [(0.91, 0.14), (0.85, 0.06), (0.81, 0.07)]),
];

pub const TABLE_II: [Row; 4] = [
    ("fc-gqcnn", [(0.84, 0.06), (0.23, 0.21), (0.35, 0.16)]),
    ("rgb-st", [(0.77, 0.11), (0.67, 0.10), (0.68, 0.12)]),
    ("rgbd-st", [(0.86, 0.09), (0.67, 0.27), (0.35, 0.10)]),
    ("rgbd-m", [(0.97, 0.15), (0.51, 0.32), (0.63, 0.12)]),
];

pub const TABLE_III: [Row; 4] = [
    ("fc-gqcnn", [(0.95, 0.05), (0.26, 0.25), (0.35, 0.23)]),
    ("rgb-st", [(0.77, 0.10), (0.77, 0.15), (0.68, 0.15)]),
    ("rgbd-st", [(0.62, 0.26), (0.67, 0.19), (0.75, 0.08)]),
    ("rgbd-m", [(0.75, 0.13), (0.60, 0.18), (0.47, 0.28)]),
];

/// (condition, transparent, specular).
pub type LightingRow = (&'static str, (f64, f64), (f64, f64));

/// RGBD-M on isolated objects per lighting condition.
pub const LIGHTING: [LightingRow; 3] = [
    ("standard", (0.85, 0.06), (0.81, 0.07)),
    ("bright", (0.81, 0.12), (0.79, 0.09)),
    ("extreme", (0.52, 0.18), (0.60, 0.12)),
];

/// The category index (0 opaque, 1 transparent, 2 specular) of a test set.
pub fn category(set: &str) -> Option<usize> {
    match set {
        "test-opaque" => Some(0),
        "test-transparent" => Some(1),
        "test-specular" => Some(2),
        _ => None,
    }
}

/// The paper's figure for a method on a set under a lighting condition, where it has one.
pub fn figure(table: PaperTable, method: &str, set: &str, lighting: &str) -> Option<(f64, f64)> {
    let cat = category(set)?;
    let rows: &[Row] = match table {
        PaperTable::I => &TABLE_I,
        PaperTable::II => &TABLE_II,
        PaperTable::III => &TABLE_III,
        PaperTable::Lighting => {
            if method != "rgbd-m" {
                return None;
            }
            let (_, t, s) = LIGHTING.iter().find(|l| l.0 == lighting)?;
            return match cat {
                1 => Some(*t),
                2 => Some(*s),
                _ => None,
            };
        }
        PaperTable::None => return None,
    };
    rows.iter().find(|r| r.0 == method).map(|r| r.1[cat])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_papers_figures_are_looked_up_by_table_method_set_and_lighting() {
        assert_eq!(figure(PaperTable::I, "fc-gqcnn", "test-transparent", "standard"), Some((0.40, 0.08)));
        assert_eq!(figure(PaperTable::II, "rgbd-m", "test-opaque", "standard"), Some((0.97, 0.15)));
        assert_eq!(figure(PaperTable::III, "rgbd-st", "test-specular", "standard"), Some((0.75, 0.08)));
        assert_eq!(figure(PaperTable::Lighting, "rgbd-m", "test-specular", "extreme"), Some((0.60, 0.12)));
        assert_eq!(figure(PaperTable::Lighting, "rgbd-m", "test-opaque", "extreme"), None);
        assert_eq!(figure(PaperTable::I, "adaptive", "test-opaque", "standard"), None, "beyond the paper");
    }
}
