//! Colour: diffuse shading with shadows from every light, glass (Fresnel reflection,
//! refraction through both walls, Beer-Lambert tint) and metal (mirror reflection
//! blurred by roughness, highlights). Values are linear, in lux-albedo units.

use parry3d::math::Vector;

use glint_shared::rng::Rng;

use crate::light::Lights;
use crate::scene::{Hit, Optics, RenderScene};

const MAX_DEPTH: u32 = 4;
const FAR: f32 = 10.0;

fn reflect(d: Vector, n: Vector) -> Vector {
    d - n * (2.0 * d.dot(n))
}

/// Refracts unit `d` through a surface with unit normal `n` facing `d`'s origin side.
fn refract(d: Vector, n: Vector, eta: f32) -> Option<Vector> {
    let cos_i = -n.dot(d);
    let k = 1.0 - eta * eta * (1.0 - cos_i * cos_i);
    if k < 0.0 { None } else { Some(d * eta + n * (eta * cos_i - k.sqrt())) }
}

fn schlick(cos: f32, f0: f32) -> f32 {
    f0 + (1.0 - f0) * (1.0 - cos.clamp(0.0, 1.0)).powi(5)
}

fn add(a: [f32; 3], b: [f32; 3], s: f32) -> [f32; 3] {
    [a[0] + b[0] * s, a[1] + b[1] * s, a[2] + b[2] * s]
}

/// Illuminance arriving at p (normal n) from every light, with shadows, plus ambient.
/// Point lights are each tested for shadow. The area lights (overhead panels) share one
/// shadow ray per evaluation: one panel is drawn with probability proportional to its
/// unshadowed contribution, at a random point of its area, and weighted back. Fully lit
/// and fully shadowed points come out exact; penumbrae are soft and slightly noisy.
pub fn irradiance(scene: &RenderScene, lights: &Lights, p: Vector, n: Vector, rng: &mut Rng) -> [f32; 3] {
    let amb = lights.ambient_lux * (0.75 + 0.25 * n.z.max(-1.0));
    let mut e = [amb; 3];
    let origin = p + n * 2e-4;
    let direct = |l: &crate::light::PointLight, pos: Vector| -> f32 {
        let to = pos - p;
        let d2 = to.length_squared();
        let cos = n.dot(to) / d2.sqrt();
        if cos <= 0.0 { 0.0 } else { l.intensity * cos / d2 }
    };
    let mut area_total = 0.0f32;
    let mut shares = [0.0f32; 8];
    for (k, l) in lights.points.iter().enumerate() {
        if l.size == 0.0 {
            let de = direct(l, l.position);
            if de > 0.0 {
                e = add(e, scene.transmission(origin, l.position), de);
            }
        } else if k < shares.len() {
            shares[k] = direct(l, l.position);
            area_total += shares[k];
        }
    }
    if area_total > 0.0 {
        let jitter = |l: &crate::light::PointLight, rng: &mut Rng| {
            let h = (l.size / 2.0) as f64;
            l.position + Vector::new(rng.uniform(-h, h) as f32, rng.uniform(-h, h) as f32, 0.0)
        };
        let mut pick = rng.unit() as f32 * area_total;
        let k = shares.iter().position(|s| {
            pick -= *s;
            pick <= 0.0 && *s > 0.0
        });
        if let Some(l) = k.map(|k| &lights.points[k]) {
            let t = scene.transmission(origin, jitter(l, rng));
            if t[0] >= 1.0 && t[1] >= 1.0 && t[2] >= 1.0 {
                e = add(e, t, area_total);
            } else {
                // In a penumbra (or full shadow): two stratified rays to each panel (one
                // per half), weighted by its share, so shadow edges are smooth rather
                // than speckled.
                let mut acc = [0.0f32; 3];
                for (k, l) in lights.points.iter().enumerate().filter(|(k, _)| *k < shares.len() && shares[*k] > 0.0) {
                    let (q, h) = ((l.size / 4.0) as f64, (l.size / 2.0) as f64);
                    for sx in [-1.0, 1.0] {
                        let off = Vector::new((sx * q + rng.uniform(-q, q)) as f32, rng.uniform(-h, h) as f32, 0.0);
                        acc = add(acc, scene.transmission(origin, l.position + off), 0.5 * shares[k]);
                    }
                }
                e = add(e, acc, 1.0);
            }
        }
    }
    e
}

/// The room seen along a ray that leaves the scene: a grey room, the floor darker, the
/// lights as bright discs.
pub fn environment(lights: &Lights, o: Vector, d: Vector) -> [f32; 3] {
    let mut c = if d.z > 0.0 { lights.room } else { 0.4 * lights.room };
    for l in &lights.points {
        let to = l.position - o;
        let dist = to.length();
        let cos = to.dot(d) / dist;
        if cos > 0.0 && dist * (1.0 - cos * cos).max(0.0).sqrt() < l.radius {
            // A diffusing panel: luminance about intensity / area.
            c += l.intensity / (std::f32::consts::PI * l.radius * l.radius) * 0.5;
        }
    }
    [c; 3]
}

/// Colour seen along the ray o + t d (d unit).
pub fn trace(scene: &RenderScene, lights: &Lights, o: Vector, d: Vector, depth: u32, rng: &mut Rng) -> [f32; 3] {
    match scene.cast(o, d, FAR, None) {
        Some(h) => shade_hit(scene, lights, &h, d, depth, rng),
        None => environment(lights, o, d),
    }
}

/// Colour of a hit seen from direction d.
pub fn shade_hit(scene: &RenderScene, lights: &Lights, h: &Hit, d: Vector, depth: u32, rng: &mut Rng) -> [f32; 3] {
    let optics = h.item.map(|i| &scene.items[i].optics);
    match optics {
        Some(Optics::Glass { ior, tint }) if depth < MAX_DEPTH => glass(scene, lights, h, d, *ior, *tint, depth, rng),
        Some(Optics::Metal { f0, roughness }) if depth < MAX_DEPTH => {
            metal(scene, lights, h, d, *f0, *roughness, depth, rng)
        }
        _ => {
            let a = scene.albedo(h);
            let e = irradiance(scene, lights, h.point, h.normal, rng);
            [a[0] * e[0], a[1] * e[1], a[2] * e[2]]
        }
    }
}

#[allow(clippy::too_many_arguments)]
fn glass(
    scene: &RenderScene,
    lights: &Lights,
    h: &Hit,
    d: Vector,
    ior: f32,
    tint: [f32; 3],
    depth: u32,
    rng: &mut Rng,
) -> [f32; 3] {
    let n = h.normal;
    let cos = -d.dot(n);
    let f0 = ((ior - 1.0) / (ior + 1.0)).powi(2);
    let f = schlick(cos, f0);
    let r = reflect(d, n);
    let refl = trace(scene, lights, h.point + n * 2e-4, r, depth + 1, rng);
    let Some(i) = h.item else { return refl };
    let mut trans = [0.0f32; 3];
    if let Some(t_in) = refract(d, n, 1.0 / ior) {
        // Through the body: exit (or one internal reflection, then give up to the room).
        let mut p = h.point - n * 2e-4;
        let mut dir = t_in;
        let mut path = 0.0;
        let mut out = None;
        for _ in 0..3 {
            let Some((t, n_out)) = scene.exit(i, p, dir) else { break };
            path += t;
            p += dir * t;
            match refract(dir, -n_out, ior) {
                Some(o) => {
                    // A face resting on the table leaves the ray at the table top.
                    let mut q = p + n_out * 2e-4;
                    q.z = q.z.max(1e-4);
                    out = Some((q, o));
                    break;
                }
                None => {
                    dir = reflect(dir, -n_out);
                    p -= n_out * 2e-4;
                }
            }
        }
        let seen = match out {
            Some((q, o)) => trace(scene, lights, q, o, depth + 1, rng),
            None => environment(lights, p, dir),
        };
        // Beer-Lambert: the tint is the colour after 2 cm of material.
        for k in 0..3 {
            trans[k] = seen[k] * tint[k].max(1e-3).powf(path / 0.02);
        }
    }
    let mut c = [0.0; 3];
    for k in 0..3 {
        c[k] = f * refl[k] + (1.0 - f) * trans[k];
    }
    c
}

#[allow(clippy::too_many_arguments)]
fn metal(
    scene: &RenderScene,
    lights: &Lights,
    h: &Hit,
    d: Vector,
    f0: [f32; 3],
    rough: f32,
    depth: u32,
    rng: &mut Rng,
) -> [f32; 3] {
    let n = h.normal;
    // One reflection ray, its direction jittered by the roughness.
    let jitter = Vector::new(rng.normal() as f32, rng.normal() as f32, rng.normal() as f32) * (0.5 * rough);
    let mut r = (reflect(d, n) + jitter).normalize();
    if r.dot(n) <= 0.0 {
        r = reflect(d, n);
    }
    let cos = -d.dot(n);
    let seen = trace(scene, lights, h.point + n * 2e-4, r, depth + 1, rng);
    let mut c = [0.0; 3];
    for k in 0..3 {
        c[k] = seen[k] * schlick(cos, f0[k]);
    }
    // Highlights of the point lights (normalised Blinn-Phong lobe); the area panels are
    // already seen by the reflection ray.
    let s = (2.0 / (rough * rough).max(1e-3) - 2.0).min(2000.0);
    for l in lights.points.iter().filter(|l| l.size == 0.0) {
        let to = l.position - h.point;
        let d2 = to.length_squared();
        let lv = to / d2.sqrt();
        let cos_l = n.dot(lv);
        if cos_l <= 0.0 {
            continue;
        }
        let half = (lv - d).normalize();
        let lobe = (s + 2.0) / 8.0 * n.dot(half).max(0.0).powf(s);
        let t = scene.transmission(h.point + n * 2e-4, l.position);
        let e = l.intensity * cos_l / d2;
        for k in 0..3 {
            c[k] += f0[k] * lobe * e * t[k];
        }
    }
    c
}
