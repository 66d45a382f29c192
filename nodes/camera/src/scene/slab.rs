//! The walls' axis-aligned boxes: ray and segment tests against them.

use parry3d::math::Vector;

use super::EPS;

/// Axis-aligned box (walls).
#[derive(Debug, Clone, Copy)]
pub(crate) struct Slab {
    pub lo: Vector,
    pub hi: Vector,
}

/// Whether one of the box's face planes has p and the whole horizontal square of half
/// side `half` centred at q strictly on its outer side: then no segment between them
/// enters the box (a wall a shading point lies on cannot shadow the lights in front of
/// it).
pub(super) fn separated(s: &Slab, p: Vector, q: Vector, half: f32) -> bool {
    (0..3).any(|k| {
        let ext = if k < 2 { half } else { 0.0 };
        (p[k] < s.lo[k] && q[k] + ext < s.lo[k]) || (p[k] > s.hi[k] && q[k] - ext > s.hi[k])
    })
}

pub(super) fn inside(s: &Slab, p: Vector) -> bool {
    (0..3).all(|k| p[k] >= s.lo[k] && p[k] <= s.hi[k])
}

/// The bounding box of the segment p + t d, t in [0, len], widened by 10 um against
/// rounding: a box it does not reach, the segment cannot meet ([`reaches`]).
pub(super) fn segment_box(p: Vector, d: Vector, len: f32) -> (Vector, Vector) {
    let (q, margin) = (p + d * len, Vector::splat(1e-5));
    (p.min(q) - margin, p.max(q) + margin)
}

/// Whether box `s` overlaps the box (lo, hi): six comparisons in front of the slab test's
/// divisions; a camera ray that has met the table, or a shadow ray, passes most walls so.
pub(super) fn reaches(s: &Slab, (lo, hi): (Vector, Vector)) -> bool {
    lo.cmple(s.hi).all() && hi.cmpge(s.lo).all()
}

/// Ray vs axis-aligned box: entry distance and face normal.
pub(crate) fn slab_hit(s: &Slab, o: Vector, d: Vector, max_t: f32) -> Option<(f32, Vector)> {
    let (mut t0, mut t1) = (0.0f32, max_t);
    let mut axis = 0;
    for k in 0..3 {
        let (ok, dk, lo, hi) = (o[k], d[k], s.lo[k], s.hi[k]);
        if dk.abs() < 1e-9 {
            if ok < lo || ok > hi {
                return None;
            }
            continue;
        }
        let (mut a, mut b) = ((lo - ok) / dk, (hi - ok) / dk);
        if a > b {
            std::mem::swap(&mut a, &mut b);
        }
        if a > t0 {
            t0 = a;
            axis = k;
        }
        t1 = t1.min(b);
        if t0 > t1 {
            return None;
        }
    }
    if t0 <= EPS {
        return None;
    }
    let mut n = Vector::ZERO;
    n[axis] = -d[axis].signum();
    Some((t0, n))
}
