//! The reports' bar chart: success per category, simulation beside the paper.

use image::{Rgb, RgbImage};

use super::font::{ADVANCE, text};
use crate::runner::cells::Cell;
use crate::runner::paper;

/// A bar chart: per method and lighting a group of three categories, simulation (solid)
/// beside the paper (pale), error bars one std.
pub fn plot(cells: &[Cell]) -> RgbImage {
    const COLOURS: [[u8; 3]; 3] = [[90, 90, 90], [40, 140, 220], [220, 150, 30]];
    let groups: Vec<(String, String)> = {
        let mut g: Vec<(String, String)> = cells.iter().map(|c| (c.method.clone(), c.lighting.clone())).collect();
        g.dedup();
        g
    };
    let (bar, gap, h, top, base) = (14u32, 24u32, 360u32, 40u32, 300u32);
    let group_w = 6 * bar + gap;
    let w = 60 + groups.len() as u32 * group_w + 20;
    let mut img = RgbImage::from_pixel(w.max(300), h, Rgb([255, 255, 255]));
    let y_of = |v: f64| base - ((v.clamp(0.0, 1.0)) * (base - top) as f64).round() as u32;
    for t in 0..=4 {
        let v = t as f64 / 4.0;
        let y = y_of(v);
        for x in 50..img.width() - 10 {
            img.put_pixel(x, y, Rgb([225, 225, 225]));
        }
        text(&mut img, 10, y.saturating_sub(3), &format!("{v:.2}"), 1, [0, 0, 0]);
    }
    let fill = |img: &mut RgbImage, x0: u32, x1: u32, y0: u32, y1: u32, c: [u8; 3]| {
        for x in x0..x1.min(img.width()) {
            for y in y0..y1.min(img.height()) {
                img.put_pixel(x, y, Rgb(c));
            }
        }
    };
    for (gi, (method, lighting)) in groups.iter().enumerate() {
        let gx = 60 + gi as u32 * group_w;
        for c in cells.iter().filter(|c| &c.method == method && &c.lighting == lighting) {
            let Some(k) = paper::category(&c.set) else { continue };
            let x = gx + 2 * k as u32 * bar;
            let pale = COLOURS[k].map(|v| 255 - (255 - v) / 3);
            let draw = |img: &mut RgbImage, x: u32, (m, sd): (f64, f64), colour: [u8; 3]| {
                fill(img, x, x + bar - 2, y_of(m), base, colour);
                let (hi, lo) = (y_of(m + sd), y_of(m - sd));
                fill(img, x + bar / 2 - 2, x + bar / 2, hi, lo + 1, [0, 0, 0]);
                fill(img, x + 2, x + bar - 4, hi, hi + 1, [0, 0, 0]);
                fill(img, x + 2, x + bar - 4, lo, lo + 1, [0, 0, 0]);
            };
            draw(&mut img, x, c.success, COLOURS[k]);
            if let Some(p) = c.paper {
                draw(&mut img, x + bar, p, pale);
            }
        }
        text(&mut img, gx, base + 8, method, 1, [0, 0, 0]);
        if groups.iter().any(|g| &g.1 != lighting) || lighting != "standard" {
            text(&mut img, gx, base + 20, lighting, 1, [80, 80, 80]);
        }
    }
    let legend = [("opaque", 0usize), ("transparent", 1), ("specular", 2)];
    let mut x = 60;
    for (name, k) in legend {
        fill(&mut img, x, x + 10, 12, 22, COLOURS[k]);
        text(&mut img, x + 14, 14, name, 1, [0, 0, 0]);
        x += 14 + ADVANCE * name.len() as u32 + 16;
    }
    text(&mut img, x, 14, "solid: simulation, pale: paper, bars: 1 std", 1, [0, 0, 0]);
    img
}
