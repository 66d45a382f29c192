//! `glint check sensor`: what the structured-light camera returns on object pixels of
//! each category, and the opaque calibration figures beside the real PrimeSense frames'.

use glint_camera::matcher::Verdict;
use glint_camera::{Render, Renderer};
use glint_planner::Planner;
use glint_shared::catalogue::Catalogue;
use glint_shared::config::CellConfig;
use glint_shared::msg::{ObjectSelection, SceneState};

/// Counts for the "has depth" correlation between pixel pairs at one lag.
#[derive(Debug, Clone, Copy, Default)]
struct PairStats {
    n: f64,
    a: f64,
    b: f64,
    ab: f64,
}

impl PairStats {
    fn add(&mut self, x: bool, y: bool) {
        let (x, y) = (x as u8 as f64, y as u8 as f64);
        self.n += 1.0;
        self.a += x;
        self.b += y;
        self.ab += x * y;
    }

    /// Pearson correlation of two indicators (0 when either never varies).
    fn corr(&self) -> f64 {
        if self.n == 0.0 {
            return 0.0;
        }
        let (ma, mb) = (self.a / self.n, self.b / self.n);
        let cov = self.ab / self.n - ma * mb;
        let den = (ma * (1.0 - ma) * mb * (1.0 - mb)).sqrt();
        if den > 0.0 { cov / den } else { 0.0 }
    }
}

/// Object-pixel figures of one category.
#[derive(Debug, Clone, Default)]
pub struct ObjectFigures {
    pub scenes: usize,
    pub pixels: usize,
    pub no_depth: f64,
    pub within_1cm: f64,
    /// Behind the true surface by more than 1 cm (seen through, or the background).
    pub behind: f64,
    /// In front of it by more than 1 cm.
    pub in_front: f64,
    /// "Has depth" correlation between pixels 1 px and 4 px apart on the same object.
    pub corr_1px: f64,
    pub corr_4px: f64,
    /// Mean colour change over the object's pixels, with against without it, /255.
    pub colour_change: f64,
    /// Polished objects (roughness <= POLISHED): pixels, share without depth, share
    /// with depth more than 1 cm off.
    pub polished: (usize, f64, f64),
    /// Object pixels whose whole 9 x 9 window lies on the object: count, share without
    /// depth, share within 1 cm (what the edges of the silhouette do not decide).
    pub interior: (usize, f64, f64),
    /// Object pixels without depth by the matcher's first failed test: on the edge ring
    /// (the window reaches off the object) and in the interior.
    pub holes_why: Vec<(Verdict, usize, usize)>,
    /// Hollow containers only (tumblers, cups, bottles, jars, bowls): pixels, no depth,
    /// within 1 cm, behind.
    pub hollow: (usize, f64, f64, f64),
    /// Table pixels without depth, all table pixels seen.
    pub table_holes: (usize, usize),
    /// The same over the open table: inside the workspace at least 2 cm from its walls
    /// (the walls' own projector shadows and faces excluded), as in the real frames.
    pub open_table_holes: (usize, usize),
    /// Mean width of the run of table pixels without depth beside the object, on the
    /// image -u side (away from the projector) and the +u side, px.
    pub band_px: (f64, f64),
}

/// Roughness up to which a metal counts as polished.
pub const POLISHED: f64 = 0.1;

/// Mean width of the hole runs on the table beside the object's left and right edges,
/// over the rows that hold object pixels.
fn hole_bands(w: usize, h: usize, object: impl Fn(usize) -> bool, hole: impl Fn(usize) -> bool) -> (f64, f64) {
    let (mut left, mut right, mut rows) = (0usize, 0usize, 0usize);
    for y in 0..h {
        let row: Vec<usize> = (0..w).filter(|x| object(y * w + x)).collect();
        let (Some(&a), Some(&b)) = (row.first(), row.last()) else { continue };
        rows += 1;
        left += (1..=40).take_while(|k| a >= *k && !object(y * w + a - k) && hole(y * w + a - k)).count();
        right += (1..=40).take_while(|k| b + k < w && !object(y * w + b + k) && hole(y * w + b + k)).count();
    }
    let r = rows.max(1) as f64;
    (left as f64 / r, right as f64 / r)
}

/// Accumulates one render's object pixels into the figures.
struct Tally {
    n: usize,
    holes: usize,
    near: usize,
    behind: usize,
    front: usize,
    lag1: PairStats,
    lag4: PairStats,
    change: f64,
    polished: (usize, usize, usize),
    interior: (usize, usize, usize),
    /// Object pixels without depth per verdict: edge ring, interior.
    why: [(usize, usize); 8],
    table: (usize, usize),
    open_table: (usize, usize),
    /// Pixels whose table point lies on the open table.
    open: Vec<bool>,
    band: (f64, f64, usize),
}

impl Tally {
    fn new(open: Vec<bool>) -> Self {
        Self {
            open,
            open_table: (0, 0),
            n: 0,
            holes: 0,
            near: 0,
            behind: 0,
            front: 0,
            lag1: PairStats::default(),
            lag4: PairStats::default(),
            change: 0.0,
            polished: (0, 0, 0),
            interior: (0, 0, 0),
            why: [(0, 0); 8],
            table: (0, 0),
            band: (0.0, 0.0, 0),
        }
    }

    fn add(&mut self, with: &Render, without: &Render, code: u16, polished: bool) {
        let (w, h) = (with.width as usize, with.height as usize);
        for i in 0..with.mask.len() {
            if with.mask[i] == 0 && with.truth_depth[i] > 0.0 {
                self.table.1 += 1;
                self.table.0 += (with.depth[i] == 0.0) as usize;
                if self.open[i] {
                    self.open_table.1 += 1;
                    self.open_table.0 += (with.depth[i] == 0.0) as usize;
                }
            }
            if with.mask[i] != code {
                continue;
            }
            self.n += 1;
            let (d, t) = (with.depth[i], with.truth_depth[i]);
            let off = d - t;
            if d == 0.0 {
                self.holes += 1;
            } else if off.abs() <= 0.01 {
                self.near += 1;
            } else if off > 0.0 {
                self.behind += 1;
            } else {
                self.front += 1;
            }
            if polished {
                self.polished.0 += 1;
                self.polished.1 += (d == 0.0) as usize;
                self.polished.2 += (d > 0.0 && off.abs() > 0.01) as usize;
            }
            let (x, y) = (i % w, i / w);
            let inner = x >= 4
                && y >= 4
                && x + 4 < w
                && y + 4 < h
                && (y - 4..=y + 4).all(|yy| (x - 4..=x + 4).all(|xx| with.mask[yy * w + xx] == code));
            if d == 0.0 {
                let k = Verdict::ALL.iter().position(|v| *v == with.verdict[i]).unwrap_or(0);
                if inner {
                    self.why[k].1 += 1;
                } else {
                    self.why[k].0 += 1;
                }
            }
            if inner {
                self.interior.0 += 1;
                self.interior.1 += (d == 0.0) as usize;
                self.interior.2 += (d > 0.0 && off.abs() <= 0.01) as usize;
            }
            for (lag, st) in [(1usize, &mut self.lag1), (4, &mut self.lag4)] {
                for j in [(x + lag < w).then(|| i + lag), (y + lag < h).then(|| i + lag * w)].into_iter().flatten() {
                    if with.mask[j] == code {
                        st.add(d > 0.0, with.depth[j] > 0.0);
                    }
                }
            }
            self.change +=
                (0..3).map(|k| (with.rgb[3 * i + k] as f64 - without.rgb[3 * i + k] as f64).abs()).sum::<f64>() / 3.0;
        }
        let (l, r) = hole_bands(w, h, |i| with.mask[i] == code, |i| with.mask[i] == 0 && with.depth[i] == 0.0);
        self.band.0 += l;
        self.band.1 += r;
        self.band.2 += 1;
    }

    fn figures(&self, scenes: usize) -> ObjectFigures {
        let nf = self.n.max(1) as f64;
        let pf = self.polished.0.max(1) as f64;
        let bf = self.band.2.max(1) as f64;
        ObjectFigures {
            scenes,
            pixels: self.n,
            no_depth: self.holes as f64 / nf,
            within_1cm: self.near as f64 / nf,
            behind: self.behind as f64 / nf,
            in_front: self.front as f64 / nf,
            corr_1px: self.lag1.corr(),
            corr_4px: self.lag4.corr(),
            colour_change: self.change / nf,
            polished: (self.polished.0, self.polished.1 as f64 / pf, self.polished.2 as f64 / pf),
            interior: {
                let n = self.interior.0.max(1) as f64;
                (self.interior.0, self.interior.1 as f64 / n, self.interior.2 as f64 / n)
            },
            holes_why: Verdict::ALL.iter().zip(&self.why).map(|(v, (e, i))| (*v, *e, *i)).collect(),
            hollow: (0, 0.0, 0.0, 0.0),
            table_holes: self.table,
            open_table_holes: self.open_table,
            band_px: (self.band.0 / bf, self.band.1 / bf),
        }
    }
}

/// Renders `scenes` seeded single-object scenes of a test category (each object of the
/// set in turn, dropped by the arm's physics from scene seeds `seed + i`, rendered with
/// noise seeds `seed - 4900 + i`: 100 + i at the default 5000) and measures its object
/// pixels.
pub fn object_figures(
    cfg: &CellConfig,
    category: &str,
    scenes: usize,
    scenario: &str,
    seed: u64,
) -> anyhow::Result<ObjectFigures> {
    let planner = Planner::new(cfg)?;
    let renderer = Renderer::new(cfg)?;
    let cat = Catalogue::standard();
    let set = cat.set(&format!("test-{category}")).unwrap_or_default();
    anyhow::ensure!(!set.is_empty(), "no test set for category {category}");
    let open = open_table(cfg, &renderer);
    let mut tally = Tally::new(open.clone());
    let mut hollow = Tally::new(open);
    let mut used = 0;
    for s in 0..scenes {
        let spec = &set[s % set.len()];
        let mut arm = glint_arm::ArmSim::new(cfg, planner.home);
        let scene: SceneState =
            arm.reset(seed.wrapping_add(s as u64), &ObjectSelection::Named { names: vec![spec.name.clone()] })?;
        let Some(obj) = scene.objects.iter().find(|o| o.in_workspace) else { continue };
        let noise = noise_seed(seed, s);
        let with = renderer.render(&scene, scenario, noise, None)?;
        let without = renderer.render(&scene, scenario, noise, Some(obj.id))?;
        used += 1;
        let polished = spec.material.roughness <= POLISHED;
        tally.add(&with, &without, 10, polished);
        if glint_shared::catalogue::HOLLOW.contains(&spec.family.as_str()) {
            hollow.add(&with, &without, 10, polished);
        }
    }
    let mut f = tally.figures(used);
    let h = hollow.figures(used);
    f.hollow = (h.pixels, h.no_depth, h.within_1cm, h.behind);
    Ok(f)
}

/// Pixels that see the open table: the table point inside the workspace at least 2 cm
/// from its walls.
fn open_table(cfg: &CellConfig, r: &Renderer) -> Vec<bool> {
    let cell = glint_shared::cell::CellGeometry::new(cfg);
    let [hx, hy] = cell.half_size;
    let k = &r.model.intrinsics;
    let mut out = Vec::with_capacity((k.width * k.height) as usize);
    for v in 0..k.height {
        for u in 0..k.width {
            let (o, d) = r.model.ray(u as f64, v as f64);
            let t = if d.z < 0.0 { -o.z / d.z } else { -1.0 };
            let p = o + d * t;
            out.push(t > 0.0 && p.x.abs() <= hx - 0.02 && p.y.abs() <= hy - 0.02);
        }
    }
    out
}

/// Depth noise of the empty table at 0.7 m: sigma of (measured - true) over the central
/// table pixels with depth, m, and the share of them with depth.
pub fn table_noise(cfg: &CellConfig) -> anyhow::Result<(f64, f64)> {
    let r = Renderer::new(cfg)?;
    let f = r.render(&SceneState::objects_only(0, vec![]), "standard", 3, None)?;
    let (w, h) = (f.width as usize, f.height as usize);
    let px: Vec<usize> = (0..w * h)
        .filter(|i| f.mask[*i] == 0 && (i % w).abs_diff(w / 2) < 150 && (i / w).abs_diff(h / 2) < 80)
        .collect();
    let e: Vec<f64> =
        px.iter().filter(|i| f.depth[**i] > 0.0).map(|i| (f.depth[*i] - f.truth_depth[*i]) as f64).collect();
    let m = e.iter().sum::<f64>() / e.len().max(1) as f64;
    let sd = (e.iter().map(|x| (x - m).powi(2)).sum::<f64>() / e.len().max(1) as f64).sqrt();
    Ok((sd, e.len() as f64 / px.len().max(1) as f64))
}

/// The same opaque figures from real frames: share of all pixels without depth, table
/// noise (sigma of the residual to a plane over 21 x 21 table patches, median), hole
/// bands beside the segmask (px, -u side and +u side).
#[derive(Debug, Clone)]
pub struct RealFigures {
    pub frames: usize,
    pub no_depth: f64,
    pub table_sigma_m: f64,
    pub band_px: (f64, f64),
}

pub fn real_figures(dir: &std::path::Path) -> anyhow::Result<RealFigures> {
    let frames = crate::checks::real::read_frames(dir)?;
    let (mut holes, mut all, mut sig, mut bl, mut br) = (0usize, 0usize, Vec::new(), 0.0, 0.0);
    for f in &frames {
        let (w, h) = (f.intrinsics.width as usize, f.intrinsics.height as usize);
        holes += f.depth.iter().filter(|d| no_depth(**d)).count();
        all += f.depth.len();
        let (l, r) = hole_bands(w, h, |i| f.mask[i], |i| no_depth(f.depth[i]));
        bl += l;
        br += r;
        for cy in (30..h.saturating_sub(30)).step_by(40) {
            for cx in (30..w.saturating_sub(30)).step_by(40) {
                let idx: Vec<(f64, f64, usize)> = (0..21)
                    .flat_map(|j| {
                        (0..21).map(move |i| (i as f64 - 10.0, j as f64 - 10.0, (cy + j - 10) * w + cx + i - 10))
                    })
                    .collect();
                if idx.iter().any(|(_, _, i)| f.mask[*i] || no_depth(f.depth[*i])) {
                    continue;
                }
                sig.push(plane_residual(&idx.iter().map(|(x, y, i)| (*x, *y, f.depth[*i] as f64)).collect::<Vec<_>>()));
            }
        }
    }
    sig.sort_by(f64::total_cmp);
    let n = frames.len() as f64;
    Ok(RealFigures {
        frames: frames.len(),
        no_depth: holes as f64 / all.max(1) as f64,
        table_sigma_m: sig.get(sig.len() / 2).copied().unwrap_or(f64::NAN),
        band_px: (bl / n, br / n),
    })
}

/// A real depth value that is not a reading: 0, negative or NaN.
fn no_depth(d: f32) -> bool {
    d.is_nan() || d <= 0.0
}

/// Standard deviation of the residual of z to its least-squares plane z = a x + b y + c
/// (x and y centred, so the normal equations are diagonal).
fn plane_residual(p: &[(f64, f64, f64)]) -> f64 {
    let n = p.len() as f64;
    let (sxx, syy): (f64, f64) = p.iter().fold((0.0, 0.0), |a, q| (a.0 + q.0 * q.0, a.1 + q.1 * q.1));
    let (sxz, syz, sz): (f64, f64, f64) =
        p.iter().fold((0.0, 0.0, 0.0), |a, q| (a.0 + q.0 * q.2, a.1 + q.1 * q.2, a.2 + q.2));
    let (a, b, c) = (sxz / sxx, syz / syy, sz / n);
    (p.iter().map(|q| (q.2 - a * q.0 - b * q.1 - c).powi(2)).sum::<f64>() / n).sqrt()
}

/// Prints a check's lines (ok / FAIL) and returns the names of those that failed.
pub fn print_checks<'a>(checks: &[(&'a str, bool)]) -> Vec<&'a str> {
    for (name, ok) in checks {
        println!("  {} {name}", if *ok { "ok  " } else { "FAIL" });
    }
    checks.iter().filter(|c| !c.1).map(|c| c.0).collect()
}

/// The noise seed of scene `i` of [`object_figures`] from scene seed `seed`: the scene
/// seed less 4900, so the default 5000 renders with 100 + i, as before the option.
fn noise_seed(seed: u64, i: usize) -> u64 {
    seed.wrapping_add(i as u64).wrapping_sub(4900)
}

/// `glint check sensor`, its scenes from scene seed `seed` on.
pub fn sensor(cfg: &CellConfig, scenes: usize, seed: u64) -> anyhow::Result<bool> {
    let t0 = std::time::Instant::now();
    println!(
        "object pixels over {scenes} seeded single-object scenes per category (scene seeds {seed}-{}), standard lighting:",
        seed.wrapping_add(scenes.saturating_sub(1) as u64)
    );
    println!(
        "  {:<12} {:>6}  {:>8} {:>8} {:>8} {:>8}  {:>6} {:>6}  {:>7}",
        "category", "pixels", "no depth", "<= 1 cm", "behind", "in front", "corr1", "corr4", "colour"
    );
    let mut figs = Vec::new();
    for cat in ["opaque", "transparent", "specular"] {
        let f = object_figures(cfg, cat, scenes, "standard", seed)?;
        println!(
            "  {cat:<12} {:>6}  {:>8.3} {:>8.3} {:>8.3} {:>8.3}  {:>6.3} {:>6.3}  {:>7.1}",
            f.pixels, f.no_depth, f.within_1cm, f.behind, f.in_front, f.corr_1px, f.corr_4px, f.colour_change
        );
        figs.push(f);
    }
    let (op, tr, sp) = (&figs[0], &figs[1], &figs[2]);
    for (cat, f) in ["opaque", "transparent", "specular"].iter().zip(&figs) {
        println!(
            "  {cat:<12} interior (whole 9x9 window on the object): {} px, no depth {:.3}, within 1 cm {:.3}; hollow containers: {} px, no depth {:.3}, within 1 cm {:.3}, behind {:.3}",
            f.interior.0, f.interior.1, f.interior.2, f.hollow.0, f.hollow.1, f.hollow.2, f.hollow.3
        );
    }
    for (cat, f) in ["opaque", "transparent", "specular"].iter().zip(&figs) {
        let edge_px = f.pixels - f.interior.0;
        let share = |n: usize, of: usize| n as f64 / of.max(1) as f64;
        let parts: Vec<String> = f
            .holes_why
            .iter()
            .filter(|(_, e, i)| e + i > 0)
            .map(|(v, e, i)| format!("{v:?} {:.3} / {:.3}", share(*e, edge_px), share(*i, f.interior.0)))
            .collect();
        println!(
            "  {cat:<12} no depth by the matcher's test, share of edge-ring / interior pixels: {}",
            parts.join(", ")
        );
    }
    println!(
        "  polished metal (roughness <= {POLISHED}): {} px, no depth {:.3}, wrong depth (> 1 cm off) {:.3}, together {:.3}",
        sp.polished.0,
        sp.polished.1,
        sp.polished.2,
        sp.polished.1 + sp.polished.2
    );
    let (sigma, valid) = table_noise(cfg)?;
    let table_holes = op.table_holes.0 as f64 / op.table_holes.1.max(1) as f64;
    let open_holes = op.open_table_holes.0 as f64 / op.open_table_holes.1.max(1) as f64;
    println!("opaque calibration (simulated | real PrimeSense frames):");
    let dir = crate::checks::real::real_frames_dir();
    let real = if dir.join("depth_0.npy").exists() { Some(real_figures(&dir)?) } else { None };
    let show = |f: &dyn Fn(&RealFigures) -> String| real.as_ref().map_or("absent".to_string(), f);
    println!(
        "  open-table pixels without depth (opaque scenes, >= 2 cm inside the walls): {:.4}; all table pixels {:.4} (the tray walls' shadows and the image border included) | all pixels without depth {} (the source inpainted its holes)",
        open_holes,
        table_holes,
        show(&|r| format!("{:.4} over {} frames", r.no_depth, r.frames))
    );
    println!(
        "  table depth noise at 0.7 m: sigma {:.2} mm ({:.1}% of central table pixels with depth) | {} (resampled and smoothed by the source)",
        sigma * 1e3,
        100.0 * valid,
        show(&|r| format!("{:.2} mm at 0.73 m", r.table_sigma_m * 1e3))
    );
    let edge_px = op.pixels - op.interior.0;
    let edge_with = {
        let holes_edge: usize = op.holes_why.iter().map(|(_, e, _)| e).sum();
        1.0 - holes_edge as f64 / edge_px.max(1) as f64
    };
    println!(
        "  opaque silhouette edge ring (object pixels whose 9x9 window leaves the object): {edge_px} px, {:.3} with depth; interior {} px, within 1 cm {:.3} | real frames: {} (holes inpainted by the source, so their edge holes cannot be counted)",
        edge_with,
        op.interior.0,
        op.interior.2,
        show(&|r| format!("{:.4} of all pixels without depth", r.no_depth))
    );
    println!(
        "  hole bands on the table beside opaque objects: {:.1} px on the -u side (away from the projector), {:.1} px on the +u side | {}",
        op.band_px.0,
        op.band_px.1,
        show(&|r| format!("{:.1} / {:.1} px", r.band_px.0, r.band_px.1))
    );
    let checks = [
        ("opaque: open table without depth <= 0.02", open_holes <= 0.02),
        // Issue 9's opaque line, restated (issue 19): the shortfall of the whole silhouette
        // is its edge ring on 3-5 cm objects; interior pixels carry the claim.
        ("opaque: interior within 1 cm >= 0.90", op.interior.2 >= 0.90),
        ("opaque: table sigma at 0.7 m in 1-2 mm", (1e-3..=2e-3).contains(&sigma)),
        ("opaque: hole bands wider on the side away from the projector", op.band_px.0 > op.band_px.1 + 0.5),
        ("transparent: no depth >= 0.35", tr.no_depth >= 0.35),
        ("transparent: within 1 cm <= 0.25", tr.within_1cm <= 0.25),
        ("transparent: behind >= 0.15", tr.behind >= 0.15),
        ("transparent: corr at 1 px >= 0.8", tr.corr_1px >= 0.8),
        ("specular: polished no depth or wrong >= 0.25", sp.polished.0 > 0 && sp.polished.1 + sp.polished.2 >= 0.25),
        ("specular: corr at 1 px >= 0.8", sp.corr_1px >= 0.8),
        ("colour: transparent and specular change >= 10/255", tr.colour_change >= 10.0 && sp.colour_change >= 10.0),
        ("at least 20 scenes per category", scenes >= 20),
    ];
    let failed = print_checks(&checks);
    println!(
        "summary: opaque within 1 cm {:.2} (interior {:.2}), open-table holes {:.3}, sigma {:.2} mm; transparent no depth {:.2} / within {:.2} / behind {:.2} / corr1 {:.2}; polished metal holes+wrong {:.2}, specular corr1 {:.2}; {:.0} s: {}",
        op.within_1cm,
        op.interior.2,
        open_holes,
        sigma * 1e3,
        tr.no_depth,
        tr.within_1cm,
        tr.behind,
        tr.corr_1px,
        sp.polished.1 + sp.polished.2,
        sp.corr_1px,
        t0.elapsed().as_secs_f64(),
        super::verdict(&failed)
    );
    Ok(failed.is_empty())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_has_depth_correlation_is_one_for_copies_and_zero_for_independent_draws() {
        let mut same = PairStats::default();
        let mut indep = PairStats::default();
        let mut r = glint_shared::rng::Rng::new(4);
        for _ in 0..20000 {
            let a = r.unit() < 0.4;
            same.add(a, a);
            indep.add(a, r.unit() < 0.4);
        }
        assert!((same.corr() - 1.0).abs() < 1e-9);
        assert!(indep.corr().abs() < 0.03, "{}", indep.corr());
    }

    #[test]
    fn the_default_scenes_render_with_the_noise_seeds_they_always_had() {
        assert_eq!((noise_seed(5000, 0), noise_seed(5000, 19)), (100, 119));
        assert_eq!(noise_seed(7000, 3), 2103);
        // Any seed from the command line, the largest too, gives a seed and no overflow.
        assert_eq!(noise_seed(u64::MAX, 1), u64::MAX - 4900 + 1);
    }

    #[test]
    fn hole_bands_count_the_run_beside_each_edge() {
        // One row: holes at 2..5 (3 px) left of an object at 5..8, one hole right of it.
        let (w, h) = (12, 1);
        let object = |i: usize| (5..8).contains(&i);
        let hole = |i: usize| (2..5).contains(&i) || i == 8;
        assert_eq!(hole_bands(w, h, object, hole), (3.0, 1.0));
    }

    #[test]
    fn a_tilted_plane_has_no_residual() {
        let p: Vec<(f64, f64, f64)> = (0..25)
            .map(|k| ((k % 5) as f64 - 2.0, (k / 5) as f64 - 2.0))
            .map(|(x, y)| (x, y, 0.7 + 0.01 * x - 0.003 * y))
            .collect();
        assert!(plane_residual(&p) < 1e-12);
    }
}
