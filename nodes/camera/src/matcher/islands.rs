//! The speckle filter: small islands of consistent disparity removed.

/// Zeroes 4-connected regions of valid disparity (neighbours within 1 px) smaller than
/// `min` pixels: the speckle filter of stereo and structured-light firmware.
pub(super) fn remove_islands(disp: &mut [f32], w: usize, h: usize, min: usize) {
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
