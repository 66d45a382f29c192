//! Optics shared by the IR and the colour paths: mirror reflection, Snell refraction,
//! Schlick's Fresnel, rough reflection, the GGX lobe, and the walk of a ray through a
//! glass body (internal reflections, total internal reflection, the Fresnel split at
//! every exit).

use arrayvec::ArrayVec;
use parry3d::math::Vector;

use glint_shared::rng::Rng;

use crate::scene::RenderScene;

/// How far a ray starts off a surface it leaves, m.
pub const NUDGE: f32 = 2e-4;

pub fn reflect(d: Vector, n: Vector) -> Vector {
    d - n * (2.0 * d.dot(n))
}

/// Refracts unit `d` through a surface with unit normal `n` facing `d`'s origin side.
pub fn refract(d: Vector, n: Vector, eta: f32) -> Option<Vector> {
    let cos_i = -n.dot(d);
    let k = 1.0 - eta * eta * (1.0 - cos_i * cos_i);
    (k >= 0.0).then(|| d * eta + n * (eta * cos_i - k.sqrt()))
}

pub fn schlick(cos: f32, f0: f32) -> f32 {
    f0 + (1.0 - f0) * (1.0 - cos.clamp(0.0, 1.0)).powi(5)
}

/// Reflectance at normal incidence of a dielectric of index `ior` in air.
pub fn dielectric_f0(ior: f32) -> f32 {
    ((ior - 1.0) / (ior + 1.0)).powi(2)
}

/// A direction reflected about a microfacet normal drawn around `n` (angular sigma =
/// roughness); falls back to the mirror if it would leave below the surface.
pub fn rough_reflect(d: Vector, n: Vector, roughness: f32, rng: &mut Rng) -> Vector {
    let mirror = reflect(d, n);
    if roughness <= 0.0 {
        return mirror;
    }
    let a = if n.x.abs() < 0.9 { Vector::X } else { Vector::Y };
    let t1 = n.cross(a).normalize();
    let t2 = n.cross(t1);
    let (g1, g2) = rng.normal_pair();
    let m = (n + t1 * (roughness * g1 as f32) + t2 * (roughness * g2 as f32)).normalize();
    let r = reflect(d, m);
    if r.dot(n) > 0.0 { r } else { mirror }
}

/// GGX specular reflection of a light (direction `l` from the point) toward a viewer
/// (direction `v`), in radiance per unit irradiance.
pub fn specular_lobe(n: Vector, l: Vector, v: Vector, alpha: f32, f0: f32) -> f32 {
    let (nl, nv) = (n.dot(l), n.dot(v));
    if nl <= 0.0 || nv <= 0.0 {
        return 0.0;
    }
    let h = (l + v).normalize();
    let nh = n.dot(h);
    let a2 = alpha * alpha;
    let den = nh * nh * (a2 - 1.0) + 1.0;
    let d = a2 / (std::f32::consts::PI * den * den);
    let k = alpha / 2.0;
    let g = (nl / (nl * (1.0 - k) + k)) * (nv / (nv * (1.0 - k) + k));
    d * g * schlick(v.dot(h), f0) / (4.0 * nl * nv)
}

/// One way out of a glass body: the exit point, the direction, the share of the light
/// that entered which leaves there, and the path length inside, m.
#[derive(Debug, Clone, Copy)]
pub struct Exit {
    pub point: Vector,
    pub dir: Vector,
    pub share: f32,
    pub path_m: f32,
}

/// The most crossings of a glass body's walls one walk follows (each lets at most one
/// ray out, so a walk's exits fit on the stack: no allocation per glass hit).
pub const GLASS_WALKS: usize = 5;

/// Rays leaving glass item `i` entered at p (ray d, outward-facing normal n): each exit
/// (Fresnel at the exit; total internal reflection keeps the light inside). At most four
/// internal reflections are followed; light still inside after them, or whose share
/// falls below 0.02, is absorbed.
pub fn through_glass(
    scene: &RenderScene,
    i: usize,
    p: Vector,
    d: Vector,
    n: Vector,
    ior: f32,
) -> ArrayVec<Exit, GLASS_WALKS> {
    let mut out = ArrayVec::new();
    let Some(t_in) = refract(d, n, 1.0 / ior) else { return out };
    let mut p = p - n * NUDGE;
    let mut dir = t_in;
    let mut share = 1.0f32;
    let mut path = 0.0f32;
    for _ in 0..GLASS_WALKS {
        let Some((t, n_out)) = scene.exit(i, p, dir) else { break };
        p += dir * t;
        path += t;
        match refract(dir, -n_out, ior) {
            Some(o) => {
                let f = schlick(o.dot(n_out), dielectric_f0(ior));
                let mut q = p + n_out * NUDGE;
                // A face resting on the table lets the light out at the table top.
                q.z = q.z.max(1e-4);
                out.push(Exit { point: q, dir: o, share: share * (1.0 - f), path_m: path });
                share *= f;
                if share < 0.02 {
                    break;
                }
                dir = reflect(dir, -n_out);
            }
            None => dir = reflect(dir, -n_out),
        }
        p -= n_out * NUDGE;
    }
    out
}
