//! The paper's constants (Weng et al. 2020), in one place: every rule of Glint that follows
//! the paper reads them from here, and the test below pins each.

/// Random crops (§ IV-B): 0.2 m squares, a crop's best grasp taken at probability 0.4;
/// 50 crops at most per attempt (the paper does not say; after 50 the attempt has no grasp).
/// `glint_shared::msg::CropPolicy::PAPER` is these three.
pub const CROP_SIDE_M: f64 = 0.2;
pub const CROP_THRESHOLD: f64 = 0.4;
pub const CROP_MAX_CROPS: u32 = 50;
/// The clutter stop rule: a trial ends after this many failed attempts in a row (after
/// Viereck et al.).
pub const CONSECUTIVE_FAILURES: u32 = 3;
/// Trials per object category.
pub const TRIALS: u32 = 5;
/// The label rule: a grasp is good at a robustness (the share of perturbed copies that
/// hold) at or above Dex-Net's robust-metric threshold.
pub const ROBUST_THRESHOLD: f64 = 0.5;

#[cfg(test)]
mod tests {
    #[test]
    fn the_papers_constants_are_the_papers() {
        assert_eq!((super::CROP_SIDE_M, super::CROP_THRESHOLD, super::CROP_MAX_CROPS), (0.2, 0.4, 50));
        let c = crate::msg::CropPolicy::PAPER;
        assert_eq!((c.side_m, c.threshold, c.max_crops), (0.2, 0.4, 50));
        assert_eq!((super::CONSECUTIVE_FAILURES, super::TRIALS), (3, 5));
        assert_eq!(super::ROBUST_THRESHOLD, 0.5);
    }
}
