//! The room around the cell, as reflections and refractions see it: floor, walls and
//! ceiling with the structure of a lab (benches, cabinets, a whiteboard, a door, screens,
//! ceiling tiles), the overhead panels and the floor lamp as emitters, and the camera
//! with its mount above the table. Room surfaces are Lambertian, lit by the same lights
//! as the cell (no shadows in the room) plus the ambient light; the emitters' radiance
//! follows from their intensity and size. Values are linear, in lux-albedo units
//! (albedo x illuminance, i.e. pi x luminance), like every colour in [`crate::shade`].
//!
//! The room is the same in every capture, as a real lab is; only its lights change.

use parry3d::math::Vector;

use crate::light::Lights;
use crate::scene::{Slab, slab_hit};

/// Half sizes of the room around the workspace centre (x, y), m, and the floor below the
/// table top, m.
const ROOM_HALF: [f32; 2] = [2.6, 3.2];
const FLOOR_Z: f32 = -0.75;

/// A dark or grey box in the room (the camera, its mount, the lamp's stand).
#[derive(Debug, Clone, Copy)]
struct Block {
    lo: Vector,
    hi: Vector,
    albedo: f32,
}

/// An emitter: a ceiling panel (square, facing down) or the lamp (a sphere).
#[derive(Debug, Clone, Copy)]
struct Emitter {
    centre: Vector,
    /// Half side of a panel, or the radius of a lamp.
    half: f32,
    panel: bool,
    /// Radiance in lux-albedo units, per channel.
    value: [f32; 3],
}

/// The environment of one capture.
#[derive(Debug, Clone)]
pub struct Room {
    lo: Vector,
    hi: Vector,
    blocks: Vec<Block>,
    emitters: Vec<Emitter>,
    /// Lights as (position, intensity in cd, colour) for lighting the room's surfaces.
    sources: Vec<(Vector, f32, [f32; 3])>,
    ambient: f32,
}

impl Room {
    /// The room lit by `lights`, with the camera at `camera` (world, m).
    pub fn new(lights: &Lights, ceiling_m: f32, camera: Vector) -> Self {
        let lo = Vector::new(-ROOM_HALF[0], -ROOM_HALF[1], FLOOR_Z);
        let hi = Vector::new(ROOM_HALF[0], ROOM_HALF[1], ceiling_m);
        let b = |lo: [f32; 3], hi: [f32; 3], albedo| Block { lo: Vector::from(lo), hi: Vector::from(hi), albedo };
        let c = camera;
        let mut blocks = vec![
            // The sensor's housing (180 x 50 x 40 mm, black plastic), long side along the
            // projector baseline (world y), and a bracket above it.
            b([c.x - 0.025, c.y - 0.09, c.z], [c.x + 0.025, c.y + 0.09, c.z + 0.04], 0.04),
            b([c.x - 0.02, c.y - 0.02, c.z + 0.04], [c.x + 0.02, c.y + 0.02, c.z + 0.08], 0.3),
            // An aluminium boom out to a post beside the table (away from the robot).
            b([c.x - 0.015, c.y - 0.015, c.z + 0.08], [c.x + 0.95, c.y + 0.015, c.z + 0.11], 0.35),
            b([c.x + 0.92, c.y - 0.02, FLOOR_Z], [c.x + 0.96, c.y + 0.02, c.z + 0.11], 0.35),
        ];
        let mut emitters = Vec::new();
        let mut sources = Vec::new();
        for l in &lights.points {
            sources.push((l.position, l.intensity, l.rgb));
            if l.size > 0.0 {
                // A diffusing panel of side s: luminance I / s^2, i.e. pi I / s^2 here.
                let v = std::f32::consts::PI * l.intensity / (l.size * l.size);
                emitters.push(Emitter {
                    centre: Vector::new(l.position.x, l.position.y, ceiling_m - 0.005),
                    half: l.size / 2.0,
                    panel: true,
                    value: l.rgb.map(|c| c * v),
                });
            } else {
                // A lamp: a diffusing globe of radius r, luminance I / (pi r^2).
                let v = l.intensity / (l.radius * l.radius);
                emitters.push(Emitter {
                    centre: l.position,
                    half: l.radius,
                    panel: false,
                    value: l.rgb.map(|c| c * v),
                });
                let p = l.position;
                blocks.push(b([p.x - 0.012, p.y - 0.012, FLOOR_Z], [p.x + 0.012, p.y + 0.012, p.z - l.radius], 0.08));
            }
        }
        Self { lo, hi, blocks, emitters, sources, ambient: lights.ambient_lux }
    }

    /// Radiance seen along o + t d (d unit) for a ray that left the cell.
    pub fn radiance(&self, o: Vector, d: Vector) -> [f32; 3] {
        // The room's own faces: the nearest exit of the room box.
        let mut best = f32::INFINITY;
        let mut axis = 2;
        for k in 0..3 {
            if d[k].abs() > 1e-9 {
                let t = if d[k] > 0.0 { (self.hi[k] - o[k]) / d[k] } else { (self.lo[k] - o[k]) / d[k] };
                if t > 0.0 && t < best {
                    best = t;
                    axis = k;
                }
            }
        }
        let mut hit: Option<(f32, [f32; 3])> = None;
        for e in &self.emitters {
            if let Some(t) = emitter_hit(e, o, d)
                && t < best
                && hit.is_none_or(|(b, _)| t < b)
            {
                hit = Some((t, e.value));
            }
        }
        let mut block: Option<(f32, Vector, f32)> = None;
        for b in &self.blocks {
            if let Some((t, n)) = box_hit(b, o, d)
                && t < best
                && block.is_none_or(|(bt, _, _)| t < bt)
            {
                block = Some((t, n, b.albedo));
            }
        }
        match (hit, block) {
            (Some((te, v)), b) if b.is_none_or(|(tb, _, _)| te < tb) => v,
            (_, Some((t, n, albedo))) => self.lit(o + d * t, n, [albedo; 3]),
            _ => {
                if !best.is_finite() {
                    return [0.0; 3];
                }
                let p = o + d * best;
                let mut n = Vector::ZERO;
                n[axis] = -d[axis].signum();
                self.lit(p, n, self.albedo(p, axis, d[axis] > 0.0))
            }
        }
    }

    /// A Lambertian room surface at p (normal n): albedo x (direct + ambient).
    fn lit(&self, p: Vector, n: Vector, albedo: [f32; 3]) -> [f32; 3] {
        let mut e = [self.ambient; 3];
        for (pos, intensity, rgb) in &self.sources {
            let to = *pos - p;
            let d2 = to.length_squared().max(1e-4);
            let cos = n.dot(to) / d2.sqrt();
            if cos > 0.0 {
                for k in 0..3 {
                    e[k] += intensity * cos / d2 * rgb[k];
                }
            }
        }
        [albedo[0] * e[0], albedo[1] * e[1], albedo[2] * e[2]]
    }

    /// Albedo of the room's face `axis` (0, 1: walls, 2: floor or ceiling) at p.
    fn albedo(&self, p: Vector, axis: usize, positive: bool) -> [f32; 3] {
        if axis == 2 {
            if !positive {
                // Carpet tiles, 50 cm, dark blue-grey.
                let t = cell_hash((p.x / 0.5).floor() as i32, (p.y / 0.5).floor() as i32, 7);
                let g = 0.10 + 0.05 * t;
                return [g * 0.9, g * 0.95, g * 1.15];
            }
            // Ceiling tiles, 60 cm, with their grid.
            let f = |v: f32| ((v / 0.6).rem_euclid(1.0) - 0.5).abs() > 0.48;
            return if f(p.x) || f(p.y) { [0.35; 3] } else { [0.72, 0.72, 0.70] };
        }
        // Along the wall s, height z. Benches and cabinets up to 0.15 m above the table
        // top, then the wall with what hangs on it, in panels of 0.9 m.
        let s = if axis == 0 { p.y } else { p.x };
        let wall = (axis * 2 + positive as usize) as u32;
        if p.z < 0.0 {
            let door = cell_hash((s / 0.6).floor() as i32, 0, wall) > 0.8;
            return if door { [0.05; 3] } else { [0.22, 0.2, 0.18] };
        }
        if p.z < 0.03 {
            return [0.8; 3];
        }
        let k = (s / 0.9).floor() as i32;
        let inside = (s / 0.9).rem_euclid(1.0);
        let kind = cell_hash(k, 1, wall);
        let (z0, z1) = (0.35 + 0.3 * cell_hash(k, 2, wall), 1.2 + 0.5 * cell_hash(k, 3, wall));
        let on = (0.08..0.92).contains(&inside) && (z0..z1).contains(&p.z);
        let paint = [0.62, 0.62, 0.6];
        if !on {
            return paint;
        }
        match (kind * 5.0) as u32 {
            // A whiteboard.
            0 => [0.85, 0.85, 0.86],
            // A screen (off).
            1 => [0.03, 0.03, 0.035],
            // A poster.
            2 => [
                0.6 * cell_hash(k, 4, wall) + 0.1,
                0.5 * cell_hash(k, 5, wall) + 0.1,
                0.5 * cell_hash(k, 6, wall) + 0.1,
            ],
            // Shelving: dark with lighter boxes.
            3 => {
                let shelf = (p.z / 0.3).rem_euclid(1.0) < 0.1;
                if shelf { [0.5; 3] } else { [0.12, 0.11, 0.1] }
            }
            _ => paint,
        }
    }
}

fn emitter_hit(e: &Emitter, o: Vector, d: Vector) -> Option<f32> {
    if e.panel {
        if d.z <= 1e-6 {
            return None;
        }
        let t = (e.centre.z - o.z) / d.z;
        let p = o + d * t;
        (t > 0.0 && (p.x - e.centre.x).abs() <= e.half && (p.y - e.centre.y).abs() <= e.half).then_some(t)
    } else {
        let oc = e.centre - o;
        let tc = oc.dot(d);
        let d2 = oc.length_squared() - tc * tc;
        let r2 = e.half * e.half;
        (tc > 0.0 && d2 <= r2).then(|| tc - (r2 - d2).sqrt())
    }
}

/// Ray vs a block from outside: entry distance and face normal.
fn box_hit(b: &Block, o: Vector, d: Vector) -> Option<(f32, Vector)> {
    slab_hit(&Slab { lo: b.lo, hi: b.hi }, o, d, f32::INFINITY)
}

fn cell_hash(a: i32, b: i32, c: u32) -> f32 {
    let mut h =
        (a as u32).wrapping_mul(0x9E37_79B1) ^ (b as u32).wrapping_mul(0x85EB_CA77) ^ c.wrapping_mul(0xC2B2_AE3D);
    h ^= h >> 15;
    h = h.wrapping_mul(0x2C1B_3C6D);
    h ^= h >> 12;
    (h & 0xFFFF) as f32 / 65535.0
}

#[cfg(test)]
mod tests {
    use super::*;
    use glint_shared::config::LightingConfig;

    fn room(scenario: &str) -> Room {
        let cfg = LightingConfig::default();
        let lights = Lights::new(&cfg, cfg.scenario(scenario).expect("scenario"), 3);
        Room::new(&lights, cfg.ceiling_height_m as f32, Vector::new(0.0, 0.0, 0.7))
    }

    #[test]
    fn a_mirror_above_the_table_sees_the_camera_dark_and_a_panel_bright() {
        let r = room("standard");
        // Straight up from the table's centre: the camera's black housing.
        let up = r.radiance(Vector::new(0.0, 0.0, 0.01), Vector::Z);
        // Toward a panel centre (0.5, 0.6, ceiling).
        let to = (Vector::new(0.5, 0.6, 2.3) - Vector::new(0.0, 0.0, 0.01)).normalize();
        let panel = r.radiance(Vector::new(0.0, 0.0, 0.01), to);
        // A white 0.8 surface at 500 lux reads 400 in these units.
        assert!(up[1] < 20.0, "camera housing {up:?}");
        assert!(panel[1] > 10.0 * 400.0, "a panel saturates the camera many times over: {panel:?}");
    }

    #[test]
    fn the_room_has_bright_and_dark_regions() {
        let r = room("standard");
        let o = Vector::new(0.0, 0.0, 0.05);
        let mut vals: Vec<f32> = (0..720)
            .map(|i| {
                let a = i as f32 / 720.0 * std::f32::consts::TAU;
                // A ring of directions 10 degrees above the horizon: the walls.
                r.radiance(o, Vector::new(a.cos() * 0.985, a.sin() * 0.985, 0.17).normalize())[1]
            })
            .collect();
        vals.sort_by(f32::total_cmp);
        let (lo, hi) = (vals[36], vals[684]);
        assert!(hi > 4.0 * lo, "walls from {lo} to {hi}");
        assert!(vals.iter().all(|v| v.is_finite() && *v >= 0.0));
    }
}
