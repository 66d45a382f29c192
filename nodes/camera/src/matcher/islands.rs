//! The speckle filter: small islands of consistent disparity removed.

/// Zeroes 4-connected regions of valid disparity (neighbours within 1 px) smaller than
/// `min` pixels: the speckle filter of stereo and structured-light firmware.
///
/// The regions are the connected components of the graph whose edges join valid
/// 4-neighbours within 1 px of each other, so any labelling of that graph removes the
/// same pixels: one pass in raster order joins each pixel to its left and upper
/// neighbours in a union-find forest (union by index, paths halved), a second counts each
/// root's pixels and a third zeroes the small regions. Memory is read in order, where a
/// flood fill from each unlabelled pixel jumped between rows (the flood fill is kept as
/// the definition the tests hold this to).
pub(super) fn remove_islands(disp: &mut [f32], w: usize, h: usize, min: usize) {
    if min <= 1 || w == 0 {
        return;
    }
    let n = w * h;
    // parent[i]: a pixel of i's region met before i in raster order, or i itself for the
    // region's first; a union points the later root at the earlier.
    let mut parent: Vec<u32> = vec![0; n];
    let find = |parent: &mut [u32], mut i: u32| -> u32 {
        while parent[i as usize] != i {
            let up = parent[parent[i as usize] as usize];
            parent[i as usize] = up;
            i = up;
        }
        i
    };
    let joined = |a: f32, b: f32| a > 0.0 && b > 0.0 && (a - b).abs() <= 1.0;
    // A pixel not joined to any (NaN among them) is a region of its own.
    let kept = |d: f32| d > 0.0 || d.is_nan();
    for y in 0..h {
        for x in 0..w {
            let i = y * w + x;
            let d = disp[i];
            if !kept(d) {
                continue;
            }
            let left = x > 0 && joined(d, disp[i - 1]);
            let up = y > 0 && joined(d, disp[i - w]);
            parent[i] = match (left, up) {
                (false, false) => i as u32,
                (true, false) => parent[i - 1],
                (false, true) => parent[i - w],
                (true, true) => {
                    let (a, b) = (find(&mut parent, (i - 1) as u32), find(&mut parent, (i - w) as u32));
                    let (lo, hi) = (a.min(b), a.max(b));
                    parent[hi as usize] = lo;
                    lo
                }
            };
        }
    }
    // Each pixel's root in place of its parent (a root precedes its pixels, so it is
    // final when they are reached), and each region's size at its root.
    let mut size = vec![0u32; n];
    for i in 0..n {
        if kept(disp[i]) {
            let r = parent[parent[i] as usize];
            parent[i] = r;
            size[r as usize] += 1;
        }
    }
    for i in 0..n {
        if kept(disp[i]) && (size[parent[i] as usize] as usize) < min {
            disp[i] = 0.0;
        }
    }
}

/// [`remove_islands`] by a flood fill from each pixel not yet labelled, as it was first
/// written: the definition the union-find pass is held to.
#[cfg(test)]
fn remove_islands_by_flood(disp: &mut [f32], w: usize, h: usize, min: usize) {
    if min <= 1 {
        return;
    }
    let mut label = vec![u32::MAX; w * h];
    let mut stack = Vec::new();
    let mut region = Vec::new();
    for start in 0..w * h {
        if disp[start] <= 0.0 || label[start] != u32::MAX {
            continue;
        }
        region.clear();
        stack.push(start);
        label[start] = start as u32;
        while let Some(i) = stack.pop() {
            region.push(i);
            let (x, y) = (i % w, i / w);
            let mut visit = |j: usize| {
                if disp[j] > 0.0 && label[j] == u32::MAX && (disp[j] - disp[i]).abs() <= 1.0 {
                    label[j] = start as u32;
                    stack.push(j);
                }
            };
            if x > 0 {
                visit(i - 1);
            }
            if x + 1 < w {
                visit(i + 1);
            }
            if y > 0 {
                visit(i - w);
            }
            if y + 1 < h {
                visit(i + w);
            }
        }
        if region.len() < min {
            for &i in &region {
                disp[i] = 0.0;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The union-find pass removes exactly the flood fill's pixels: on images of random
    /// disparity plateaus with ramps, holes, NaN and negative values (regions of every
    /// size, chains that join only through a later row, U shapes whose arms meet low),
    /// for several thresholds and odd sizes.
    #[test]
    fn the_union_find_pass_removes_the_flood_fills_islands() {
        let mut r = glint_shared::rng::Rng::new(21);
        let mut removed = 0usize;
        for (w, h) in [(64, 48), (17, 5), (1, 9), (9, 1), (33, 33)] {
            for trial in 0..12 {
                let base = r.uniform(20.0, 80.0);
                let disp: Vec<f32> = (0..w * h)
                    .map(|i| {
                        let (x, y) = ((i % w) as f64, (i / w) as f64);
                        match r.below(10) {
                            0 => 0.0,
                            1 if trial % 3 == 0 => f32::NAN,
                            2 => -1.0,
                            3 => (base + r.uniform(-3.0, 3.0)) as f32,
                            _ => (base + 0.3 * x + 0.9 * ((y / 3.0).floor() % 4.0)) as f32,
                        }
                    })
                    .collect();
                for min in [0, 1, 2, 5, 20, 200] {
                    let (mut a, mut b) = (disp.clone(), disp.clone());
                    remove_islands(&mut a, w, h, min);
                    remove_islands_by_flood(&mut b, w, h, min);
                    let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
                    assert_eq!(bits(&a), bits(&b), "{w}x{h}, trial {trial}, min {min}");
                    removed += disp.iter().zip(&a).filter(|(x, y)| x.to_bits() != y.to_bits()).count();
                }
            }
        }
        assert!(removed > 1000, "the images must hold islands to remove ({removed} pixels removed)");
    }
}
