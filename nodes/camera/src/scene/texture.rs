//! The table's own procedural surface, the one the IR path was calibrated on.

/// Low-contrast wood-like texture of the table, around 1.
pub fn table_texture(x: f32, y: f32) -> f32 {
    let grain = (x * 180.0 + (y * 23.0).sin() * 2.5).sin() * 0.04;
    let blotch = value_noise(x * 40.0, y * 40.0) * 0.10 + value_noise(x * 160.0, y * 160.0) * 0.06;
    0.92 + grain + blotch
}

fn hash(ix: i32, iy: i32) -> f32 {
    let mut h = (ix as u32).wrapping_mul(0x27d4_eb2d) ^ (iy as u32).wrapping_mul(0x1656_67b1);
    h ^= h >> 15;
    h = h.wrapping_mul(0x2c1b_3c6d);
    h ^= h >> 12;
    (h & 0xFFFF) as f32 / 65535.0
}

/// Smooth value noise in [0, 1] on a unit lattice.
pub(crate) fn value_noise(x: f32, y: f32) -> f32 {
    let (ix, iy) = (crate::floors::floor_i32(x), crate::floors::floor_i32(y));
    let (fx, fy) = (x - ix as f32, y - iy as f32);
    let s = |t: f32| t * t * (3.0 - 2.0 * t);
    let (a, b, c, d) = (hash(ix, iy), hash(ix + 1, iy), hash(ix, iy + 1), hash(ix + 1, iy + 1));
    let (u, v) = (s(fx), s(fy));
    a + (b - a) * u + (c - a) * v + (a - b - c + d) * u * v
}
