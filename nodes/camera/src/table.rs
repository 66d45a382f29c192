//! The work surface in colour: procedural families of real table tops (wood, laminate,
//! fabric, a painted board), each a base colour and a texture with the contrast of the
//! real thing at the camera's 1.2 mm per pixel. No image files: every texture is a
//! function of the table point and a few numbers drawn per surface.
//!
//! The IR side keeps the table the depth sensor was calibrated on
//! ([`crate::scene::table_texture`]); only the colour image sees these surfaces.

use glint_shared::rng::Rng;

/// A family of table tops.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Family {
    /// Light wood (oak, beech): growth rings along x, pores, slow colour drift.
    Oak,
    /// Dark wood (walnut): the same structure, darker and redder, stronger figure.
    Walnut,
    /// High-pressure laminate: an even colour with a fine granular fleck.
    Laminate,
    /// Woven fabric or felt: a weave of about 1.5 mm and slow mottling.
    Fabric,
    /// A painted or foam board: a saturated even colour, faint mottling.
    Board,
}

impl Family {
    pub const ALL: [Family; 5] = [Family::Oak, Family::Walnut, Family::Laminate, Family::Fabric, Family::Board];

    /// The family named in `cell.toml` (`lighting.table_surface`).
    pub fn parse(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|f| f.name() == name)
    }

    pub fn name(self) -> &'static str {
        match self {
            Family::Oak => "oak",
            Family::Walnut => "walnut",
            Family::Laminate => "laminate",
            Family::Fabric => "fabric",
            Family::Board => "board",
        }
    }
}

/// One table top: a family, its base colour (linear albedo) and texture parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TableSurface {
    pub family: Family,
    pub base: [f32; 3],
    /// Relative amplitude of the family's main figure (grain, fleck, weave).
    pub contrast: f32,
    /// Spatial scale of the figure (1 = the family's nominal scale).
    pub scale: f32,
    /// Direction of the grain or weave, rad about z.
    pub angle: f32,
    /// Offset of the pattern, m (so two tables of one family differ).
    pub offset: [f32; 2],
}

impl TableSurface {
    /// The family's nominal table: the cell's own work surface.
    pub fn nominal(family: Family) -> Self {
        let (base, contrast) = match family {
            Family::Oak => ([0.50, 0.36, 0.21], 0.22),
            Family::Walnut => ([0.20, 0.11, 0.06], 0.30),
            Family::Laminate => ([0.45, 0.45, 0.43], 0.10),
            Family::Fabric => ([0.18, 0.22, 0.30], 0.18),
            Family::Board => ([0.30, 0.55, 0.04], 0.03),
        };
        Self { family, base, contrast, scale: 1.0, angle: 0.0, offset: [0.0, 0.0] }
    }

    /// A table drawn for domain randomisation: any family, its colour and figure varied
    /// within what real surfaces of that family show (pinned by a test).
    pub fn random(seed: u64) -> Self {
        let mut r = Rng::fork(seed, 0x7AB1_E5F0);
        let family = Family::ALL[r.below(Family::ALL.len() as u64) as usize];
        let mut s = Self::nominal(family);
        let base = match family {
            // Wood: hue and lightness of real species, light beech to dark walnut.
            Family::Oak | Family::Walnut => {
                let l = r.uniform(0.6, 1.4) as f32;
                [s.base[0] * l, s.base[1] * l * r.uniform(0.9, 1.1) as f32, s.base[2] * l * r.uniform(0.8, 1.2) as f32]
            }
            // Laminate, fabric and boards come in any colour: a random hue and saturation.
            _ => {
                let (h, sat, val) = (r.uniform(0.0, 1.0), r.uniform(0.0, 0.9), r.uniform(0.08, 0.75));
                hsv(h as f32, sat as f32, val as f32)
            }
        };
        s.base = base.map(|c| c.clamp(0.01, 0.9));
        s.contrast *= r.uniform(0.6, 1.5) as f32;
        s.scale = r.uniform(0.7, 1.4) as f32;
        s.angle = r.uniform(0.0, std::f64::consts::PI) as f32;
        s.offset = [r.uniform(-5.0, 5.0) as f32, r.uniform(-5.0, 5.0) as f32];
        s
    }

    /// Linear albedo at table point (x, y), m.
    pub fn albedo(&self, x: f32, y: f32) -> [f32; 3] {
        self.albedo_turned(self.turn(), x, y)
    }

    /// The cosine and sine of the grain's direction (what [`Self::albedo_turned`] takes,
    /// so that a renderer finds them once per frame instead of once per pixel).
    pub fn turn(&self) -> (f32, f32) {
        (self.angle.cos(), self.angle.sin())
    }

    /// [`Self::albedo`] given [`Self::turn`].
    pub fn albedo_turned(&self, (c, s): (f32, f32), x: f32, y: f32) -> [f32; 3] {
        // Along-grain u, across-grain v, in mm.
        let u = ((x * c + y * s) + self.offset[0]) * 1000.0 / self.scale;
        let v = ((-x * s + y * c) + self.offset[1]) * 1000.0 / self.scale;
        let k = self.contrast;
        let (m, tint) = match self.family {
            Family::Oak | Family::Walnut => {
                // Growth rings: a sawtooth of early and late wood across the grain, its
                // phase wandering slowly along it; pores as short dark streaks.
                // Rings about 8 mm apart (flat-sawn oak seen at 1.2 mm per pixel), their
                // phase wandering by up to two rings along the board.
                let warp = 16.0 * fbm(u * 0.003, v * 0.008) + 4.0 * (u * 0.002).sin();
                let ring = crate::floors::fract_euclid((v + warp) / 8.0);
                let late = smooth(0.55, 0.9, ring) * (1.0 - smooth(0.9, 1.0, ring));
                let pores = (noise(u * 0.08, v * 1.2) - 0.5).max(0.0) * 0.8;
                let drift = fbm(u * 0.002, v * 0.006) - 0.5;
                let m = 1.0 + k * (0.5 - 1.6 * late) - k * pores + 0.5 * k * drift;
                // Late wood is darker and redder.
                (m, [1.0 + 0.15 * late * k, 1.0, 1.0 - 0.2 * late * k])
            }
            Family::Laminate => {
                let fleck = noise(u * 0.9, v * 0.9) - 0.5;
                let coarse = noise(u * 0.15, v * 0.15) - 0.5;
                (1.0 + k * (1.2 * fleck + 0.6 * coarse), [1.0; 3])
            }
            Family::Fabric => {
                // A plain weave: threads along u and v alternating over and under.
                let (a, b) = ((u / 1.5).rem_euclid(2.0), (v / 1.5).rem_euclid(2.0));
                let over = if (a < 1.0) == (b < 1.0) { 1.0 } else { -1.0 };
                let thread = (std::f32::consts::PI * a).sin().abs().min((std::f32::consts::PI * b).sin().abs());
                let mottle = fbm(u * 0.01, v * 0.01) - 0.5;
                (1.0 + k * (0.35 * over + 0.6 * (thread - 0.6)) + 0.6 * k * mottle, [1.0; 3])
            }
            Family::Board => {
                let mottle = fbm(u * 0.02, v * 0.02) - 0.5;
                (1.0 + k * 2.0 * mottle, [1.0; 3])
            }
        };
        [0, 1, 2].map(|i| (self.base[i] * m * tint[i]).clamp(0.0, 0.95))
    }
}

fn smooth(a: f32, b: f32, x: f32) -> f32 {
    let t = ((x - a) / (b - a)).clamp(0.0, 1.0);
    t * t * (3.0 - 2.0 * t)
}

fn hsv(h: f32, s: f32, v: f32) -> [f32; 3] {
    let f = |n: f32| {
        let k = (n + h * 6.0).rem_euclid(6.0);
        v - v * s * (k.min(4.0 - k).clamp(0.0, 1.0))
    };
    [f(5.0), f(3.0), f(1.0)]
}

/// Smooth value noise in [0, 1] (the scene's own).
fn noise(x: f32, y: f32) -> f32 {
    crate::scene::value_noise(x, y)
}

/// Three octaves of value noise, in [0, 1].
fn fbm(x: f32, y: f32) -> f32 {
    (4.0 * noise(x, y) + 2.0 * noise(2.03 * x + 17.0, 2.03 * y) + noise(4.1 * x, 4.1 * y + 31.0)) / 7.0
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Relative std of luminance over a 20 cm square, sampled at 1.2 mm (a pixel).
    fn contrast(t: &TableSurface) -> f32 {
        let ys: Vec<f32> = (0..160 * 160)
            .map(|i| {
                let a = t.albedo((i % 160) as f32 * 0.0012, (i / 160) as f32 * 0.0012);
                0.2126 * a[0] + 0.7152 * a[1] + 0.0722 * a[2]
            })
            .collect();
        let m = ys.iter().sum::<f32>() / ys.len() as f32;
        (ys.iter().map(|y| (y - m).powi(2)).sum::<f32>() / ys.len() as f32).sqrt() / m
    }

    #[test]
    fn every_family_has_the_figure_of_its_real_surface() {
        // Wood and fabric show their figure (relative std of 5-25%), laminate a fine
        // fleck, a board is nearly even.
        let want = |f: Family| match f {
            Family::Oak | Family::Walnut => (0.05, 0.25),
            Family::Fabric => (0.04, 0.25),
            Family::Laminate => (0.02, 0.10),
            Family::Board => (0.002, 0.03),
        };
        for f in Family::ALL {
            let c = contrast(&TableSurface::nominal(f));
            let (lo, hi) = want(f);
            assert!((lo..=hi).contains(&c), "{}: relative std {c}", f.name());
            assert_eq!(Family::parse(f.name()), Some(f));
        }
    }

    #[test]
    fn random_tables_cover_every_family_within_the_ranges() {
        let mut seen = [0usize; 5];
        for s in 0..200 {
            let t = TableSurface::random(s);
            seen[Family::ALL.iter().position(|f| *f == t.family).expect("family")] += 1;
            assert!(t.base.iter().all(|c| (0.01..=0.9).contains(c)), "{t:?}");
            let k = TableSurface::nominal(t.family).contrast;
            assert!(t.contrast >= 0.6 * k - 1e-6 && t.contrast <= 1.5 * k + 1e-6);
            assert!((0.7..=1.4).contains(&t.scale));
            assert_eq!(t, TableSurface::random(s), "a seed gives one table");
        }
        assert!(seen.iter().all(|n| *n >= 25), "{seen:?}");
    }
}
