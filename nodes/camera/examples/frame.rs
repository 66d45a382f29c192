//! Renders the bench scene (`glint_shared::bench::clutter_10`, or its first OBJECTS
//! objects) FRAMES times under standard light, seeds 1 and 2 in turn, and prints the
//! median of the whole render and of its stages, and a checksum of the first two frames'
//! bits (colour, IR, depth and the linear image): a change meant to keep the frame's bits
//! must keep the checksum.
//!
//! `cargo run -p glint-camera --example frame -- [FRAMES] [OBJECTS[@FIRST]] [SHIFT] [cold]`
//! (defaults 5, 10, 0): frame k takes OBJECTS of the bench scene's objects from the
//! (FIRST + k SHIFT)-th on (wrapping; FIRST 0 unless given: the bench's objects are 4
//! opaque, 3 glass and 3 metal, so `1@4` is one glass), so SHIFT 1 gives each frame other objects under the same
//! arm, as the attempts of an experiment do; `cold` drops what each frame carries to the
//! next (`Renderer::forget_carried`), measuring first frames.
//! The work of one frame, free of the machine's noise: the instructions `valgrind
//! --tool=callgrind` counts for FRAMES = 2 less those for FRAMES = 1.

use glint_camera::Renderer;
use glint_shared::codec::fnv1a64;
use glint_shared::config::CellConfig;
use glint_shared::robot::Sawyer;

fn main() -> anyhow::Result<()> {
    let arg = |i: usize, default: usize| -> anyhow::Result<usize> {
        std::env::args()
            .nth(i)
            .map_or(Ok(default), |s| s.parse().map_err(|e| anyhow::anyhow!("argument {i} ({s}): {e}")))
    };
    let spec = std::env::args().nth(2).unwrap_or_else(|| "10".into());
    let (objects, first) = spec.split_once('@').unwrap_or((&spec, "0"));
    let number = |s: &str| s.parse::<usize>().map_err(|e| anyhow::anyhow!("objects {spec}: {e}"));
    let (objects, first) = (number(objects)?, number(first)?);
    let (frames, shift) = (arg(1, 5)?.max(1), arg(3, 0)?);
    let cold = std::env::args().nth(4).is_some_and(|a| a == "cold");
    let t = std::time::Instant::now();
    let renderer = Renderer::new(&CellConfig::default())?;
    let setup_ms = t.elapsed().as_secs_f64() * 1e3;
    let bench = glint_shared::bench::clutter_10(&Sawyer::load()?);
    let all = bench.objects.len();
    let (mut total, mut stages, mut sum, mut carried) = (Vec::new(), Vec::new(), 0u64, [0; 4]);
    for k in 0..frames {
        let mut scene = bench.clone();
        scene.objects = (0..objects.min(all)).map(|i| bench.objects[(first + k * shift + i) % all].clone()).collect();
        if cold {
            renderer.forget_carried();
        }
        let t = std::time::Instant::now();
        let f = renderer.render(&scene, "standard", 1 + k as u64 % 2, None)?;
        total.push(t.elapsed().as_secs_f64() * 1e3);
        stages.push(f.timings.map(|s| s * 1e3));
        carried[0] += f.carried_nodes;
        carried[1] += f.carried_pixels;
        carried[2] += f.carried_light;
        carried[3] += f.carried_hits;
        if k < 2 {
            let mut bytes = f.rgb.clone();
            bytes.extend(f.ir.iter().flat_map(|v| v.to_le_bytes()));
            bytes.extend(f.depth.iter().flat_map(|v| v.to_le_bytes()));
            bytes.extend(f.linear.iter().flatten().flat_map(|v| v.to_le_bytes()));
            sum ^= fnv1a64(&bytes).rotate_left(k as u32);
        }
    }
    let median = |mut v: Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    let stage = |i: usize| median(stages.iter().map(|s| s[i]).collect());
    println!(
        "{} objects, {frames} frames: median {:.1} ms (projector photons {:.1}, per-pixel pass {:.1}, \
         IR noise and matching {:.1}, colour side {:.1}); renderer set up in {setup_ms:.0} ms; \
         carried {} grid nodes, {} pixels, {} pixels' light, {} hits; checksum {sum:016x}",
        objects.min(all),
        median(total),
        stage(0),
        stage(1),
        stage(2),
        stage(3),
        carried[0],
        carried[1],
        carried[2],
        carried[3],
    );
    Ok(())
}
