//! Photometric and sensor tests of the camera core on hand-built scenes.

use glint_camera::render::linear_of;
use glint_camera::{CameraError, Renderer};
use glint_shared::catalogue::Catalogue;
use glint_shared::config::CellConfig;
use glint_shared::geometry::Pose;
use glint_shared::msg::SceneState;
use glint_shared::scene::{Category, SceneObject, Shape};

fn scene(objects: Vec<SceneObject>) -> SceneState {
    SceneState::objects_only(0, objects)
}

fn box_at(x: f64, y: f64, half: [f64; 3], category: Category) -> SceneObject {
    let pose = Pose { position_m: [x, y, half[2]], orientation_xyzw: [0.0, 0.0, 0.0, 1.0] };
    SceneObject::plain(0, "box", Shape::Box { half_extents_m: half }, category, pose)
}

/// Table pixels in the central part of the image (away from walls).
fn central_table(r: &glint_camera::Render) -> Vec<usize> {
    let (w, h) = (r.width as usize, r.height as usize);
    (0..w * h).filter(|i| r.mask[*i] == 0 && (i % w).abs_diff(w / 2) < 150 && (i / w).abs_diff(h / 2) < 80).collect()
}

#[test]
fn table_depth_noise_at_0_7_m_is_between_1_and_2_mm() {
    let r = Renderer::new(&CellConfig::default())
        .expect("renderer")
        .render(&scene(vec![]), "standard", 3, None)
        .expect("render");
    let px = central_table(&r);
    let errs: Vec<f64> =
        px.iter().filter(|i| r.depth[**i] > 0.0).map(|i| (r.depth[*i] - r.truth_depth[*i]) as f64).collect();
    assert!(errs.len() as f64 > 0.95 * px.len() as f64, "most table pixels have depth");
    let mean = errs.iter().sum::<f64>() / errs.len() as f64;
    let sd = (errs.iter().map(|e| (e - mean).powi(2)).sum::<f64>() / errs.len() as f64).sqrt();
    println!(
        "table depth noise at 0.7 m: sd {:.3} mm over {} pixels, mean error {:.3} mm",
        sd * 1e3,
        errs.len(),
        mean * 1e3
    );
    assert!((1e-3..=2e-3).contains(&sd), "table depth noise {sd} m");
    assert!(mean.abs() < 3e-4, "unbiased: {mean}");
}

/// Central pixels of an empty table seen from `height` m: (median |error| m, share valid,
/// whether every valid depth is f b / (k / 8)).
fn flat_plane(height: f64) -> (f64, f64, bool) {
    let mut cfg = CellConfig::default();
    cfg.camera.position_m = [0.0, 0.0, height];
    let r = Renderer::new(&cfg).expect("renderer");
    let f = r.render(&scene(vec![]), "standard", 21, None).expect("render");
    let px = central_table(&f);
    let mut errs: Vec<f64> =
        px.iter().filter(|i| f.depth[**i] > 0.0).map(|i| (f.depth[*i] - f.truth_depth[*i]).abs() as f64).collect();
    let valid = errs.len() as f64 / px.len() as f64;
    errs.sort_by(f64::total_cmp);
    let eighths = px.iter().filter(|i| f.depth[**i] > 0.0).all(|i| {
        let d8 = 8.0 * r.sensor.fb / f.depth[*i] as f64;
        (d8 - d8.round()).abs() < 1e-3
    });
    (errs[errs.len() / 2], valid, eighths)
}

#[test]
fn a_flat_plane_at_0_7_and_0_6_m_is_matched_to_its_depth_in_eighth_pixel_steps() {
    for h in [0.7, 0.6] {
        let (med, valid, eighths) = flat_plane(h);
        println!("flat plane at {h} m: median |error| {:.2} mm, {:.2}% valid", med * 1e3, 100.0 * valid);
        assert!(med <= 2e-3, "plane at {h} m: median error {med} m");
        assert!(valid >= 0.98, "plane at {h} m: {valid} valid");
        assert!(eighths, "plane at {h} m: every disparity is a whole number of 1/8 px");
    }
}

#[test]
fn covering_the_projector_leaves_no_depth_at_all() {
    let mut r = Renderer::new(&CellConfig::default()).expect("renderer");
    let obj = first_object("test-opaque", 0.3);
    let lit = r.render(&scene(vec![obj.clone()]), "bright", 2, None).expect("render");
    assert!(lit.depth.iter().filter(|d| **d > 0.0).count() > lit.depth.len() / 2, "with the projector on");
    r.sensor.params.optics.power = 0.0;
    let dark = r.render(&scene(vec![obj]), "bright", 2, None).expect("render");
    assert_eq!(dark.depth.iter().filter(|d| **d > 0.0).count(), 0, "covered projector, no depth");
    assert_eq!(dark.rgb, lit.rgb, "the colour camera does not see the IR projector");
}

#[test]
fn frames_are_byte_identical_whatever_the_thread_count() {
    let r = Renderer::new(&CellConfig::default()).expect("renderer");
    let cat = Catalogue::standard();
    let objs: Vec<SceneObject> = ["test-opaque", "test-transparent", "test-specular"]
        .iter()
        .enumerate()
        .map(|(i, s)| {
            let spec = cat.set(s).expect("set")[i + 1].clone();
            SceneObject {
                id: i as u32,
                pose: glint_shared::catalogue::resting_pose(&spec, 0.05 - 0.06 * i as f64, -0.03, 0.7),
                spec,
                in_workspace: true,
            }
        })
        .collect();
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().expect("pool");
        pool.install(|| r.render(&scene(objs.clone()), "standard", 9, None).expect("render"))
    };
    let (a, b) = (run(1), run(3));
    let depth_only = r.render_depth(&scene(objs.clone()), 9).expect("render");
    assert_eq!(depth_only.depth, a.depth, "the depth-only pass gives the same depth");
    assert!(a.photons > 0, "glass and metal bend the projector's light");
    assert_eq!(a.ir, b.ir);
    assert_eq!(a.rgb, b.rgb);
    assert_eq!(
        a.depth.iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
        b.depth.iter().map(|v| v.to_bits()).collect::<Vec<_>>()
    );
}

/// What a frame carries to the next (the panels' visibility from grid nodes only the
/// cell and the arm can shade, the albedos and fixed shadow of pixels that see the cell
/// or the arm first) changes no bit of it: frames of other objects under the same arm,
/// another scenario's panels of the same places, and then the arm moved, each rendered
/// after the one before, and then objects moved a centimetre and more at a time under the
/// moved arm (their shadows' edges sweeping over carried nodes), and last the camera's
/// principal point moved in place (the same arm and projector: every pixel's ray is
/// another, so no pixel may take the hit it kept), are the frames a fresh renderer gives,
/// bit for bit; the second and third took thousands of nodes and most pixels from the
/// frame before, the moved arm's frame none; most of the pixels that took their terms took
/// their first hit itself, uncast (their rays pass no object's sphere before it).
#[test]
fn what_a_frame_carries_changes_no_bit_of_the_next_frame() {
    let cfg = CellConfig::default();
    let robot = glint_shared::robot::Sawyer::load().expect("URDF");
    let bench = glint_shared::bench::clutter_10(&robot);
    let part = |from: usize, to: usize| {
        let mut s = bench.clone();
        s.objects = bench.objects[from..to].to_vec();
        s
    };
    let mut moved = part(3, 10);
    for l in moved.links.iter_mut().skip(3) {
        l.pose.position_m[0] += 0.02;
    }
    let sweep = |k: usize| {
        let mut s = moved.clone();
        s.objects = bench.objects[..4].to_vec();
        for (i, o) in s.objects.iter_mut().enumerate() {
            o.pose.position_m[0] += 0.011 * k as f64 * (1.0 + i as f64 / 4.0);
        }
        (s, "standard", 7 + k as u64)
    };
    let mut frames = vec![
        (part(0, 4), "standard", 3),
        (part(3, 10), "standard", 4),
        (part(4, 8), "bright", 5),
        (moved.clone(), "standard", 6),
    ];
    frames.extend((0..3).map(sweep));
    frames.push(sweep(2));
    let mut warm = Renderer::new(&cfg).expect("renderer");
    let bits = |f: &glint_camera::Render| {
        let mut b: Vec<u32> = f.rgb.iter().map(|v| *v as u32).collect();
        b.extend(f.ir.iter().map(|v| *v as u32));
        b.extend(f.depth.iter().chain(f.linear.iter().flatten()).map(|v| v.to_bits()));
        b
    };
    let mut shifted = cfg.clone();
    shifted.camera.cx_px += 3.0;
    let (mut carried, mut pixels, mut light, mut hits) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    for (k, (state, scenario, seed)) in frames.iter().enumerate() {
        let fresh = Renderer::new(if k + 1 < frames.len() { &cfg } else { &shifted }).expect("renderer");
        if k + 1 == frames.len() {
            (warm.model, warm.sensor) = (fresh.model.clone(), fresh.sensor.clone());
        }
        let a = warm.render(state, scenario, *seed, None).expect("render");
        let cold = fresh.render(state, scenario, *seed, None).expect("render");
        assert_eq!((cold.carried_nodes, cold.carried_pixels, cold.carried_light, cold.carried_hits), (0, 0, 0, 0));
        assert!(a.carried_hits <= a.carried_pixels, "a hit taken without its terms");
        assert!(bits(&a) == bits(&cold), "{scenario} frame of seed {seed} differs from a fresh renderer's");
        carried.push(a.carried_nodes);
        pixels.push(a.carried_pixels);
        light.push(a.carried_light);
        hits.push(a.carried_hits);
    }
    // The bright scenario's panels are stronger: their light is not taken.
    assert!(light[0] == 0 && light[2] == 0 && light[3] == 0 && light[7] == 0, "light carried: {light:?}");
    assert!(light[1] > 50_000 && light[5] > 50_000 && light[6] > 50_000, "light carried: {light:?}");
    assert!(pixels[0] == 0 && pixels[3] == 0 && pixels[7] == 0, "pixels carried: {pixels:?}");
    assert!(pixels[1] > 100_000 && pixels[2] > 100_000, "pixels carried: {pixels:?}");
    assert!(hits[0] == 0 && hits[3] == 0 && hits[7] == 0, "hits carried: {hits:?}");
    assert!(hits[1] > 100_000 && hits[2] > 100_000 && hits[5] > 100_000, "hits carried: {hits:?}");
    assert_eq!(carried[0], 0, "the first frame has nothing to take");
    assert!(carried[1] > 5000 && carried[2] > 5000 && carried[5] > 5000, "nodes carried: {carried:?}");
    assert_eq!(carried[3], 0, "the moved arm's frame took nodes of the old pose: {carried:?}");
}

#[test]
fn fixed_exposure_brightness_follows_illuminance() {
    let cfg = CellConfig::default();
    let r = Renderer::new(&cfg).expect("renderer");
    let mean = |scenario: &str| {
        let f = r.render(&scene(vec![]), scenario, 4, None).expect("render");
        let px = central_table(&f);
        px.iter().map(|i| (0..3).map(|k| linear_of(f.rgb[3 * i + k]) as f64).sum::<f64>() / 3.0).sum::<f64>()
            / px.len() as f64
    };
    let ratio = mean("dim") / mean("standard");
    println!("fixed exposure: mean linear table brightness 175 lux / 500 lux = {ratio:.3}");
    assert!((ratio - 0.35).abs() <= 0.035, "175 / 500 lux brightness ratio {ratio}");
}

#[test]
fn extreme_lamp_shadow_length_matches_its_elevation() {
    let cfg = CellConfig::default();
    let sc = cfg.lighting.scenario("extreme").expect("scenario").clone();
    let r = Renderer::new(&cfg).expect("renderer");
    let (hw, h) = (0.02, 0.1);
    // The box stands 10 cm toward the lamp so that its whole shadow falls on open table.
    let az = sc.lamp_azimuth_deg.expect("fixed azimuth").to_radians();
    let (cx, cy) = (0.1 * az.cos(), 0.1 * az.sin());
    let f = r
        .render(&scene(vec![box_at(cx, cy, [hw, hw, h / 2.0], Category::Opaque)]), "extreme", 5, None)
        .expect("render");
    // Walk from the box's far edge away from the lamp until the table is lit again.
    let away = nalgebra::Vector2::new(-az.cos(), -az.sin());
    let lit = |x: f64, y: f64| -> Option<f64> {
        let (u, v, _) = r.model.project(&nalgebra::Point3::new(x, y, 0.0))?;
        let i = v.round() as usize * f.width as usize + u.round() as usize;
        (f.mask[i] == 0).then(|| (0..3).map(|k| f.linear[i][k] as f64).sum::<f64>() / 3.0)
    };
    // Shadow level (ambient light only) just behind the box; the shadow ends where the
    // table is lit again (the lit level falls off with distance from the lamp, so the
    // edge is found against the shadow level).
    let dark = lit(cx + away.x * (hw * 1.8), cy + away.y * (hw * 1.8)).expect("table behind the box");
    let edge = hw / away.x.abs().max(away.y.abs()); // distance from centre to the box side along `away`
    // The first 1 mm step after which 5 steps in a row are lit (a lone pixel grazed by
    // a shadow ray along a box edge does not end the shadow).
    let mut len = None;
    let mut run = 0;
    for k in 1..600 {
        let s = edge + k as f64 * 0.001;
        let is_lit = lit(cx + away.x * s, cy + away.y * s).is_some_and(|b| b > 3.0 * dark);
        run = if is_lit { run + 1 } else { 0 };
        if run == 5 {
            len = Some(s - 0.004 - edge);
            break;
        }
    }
    let len = len.expect("the shadow ends in view");
    // Elevation of the lamp seen from the box's top edge.
    let d = sc.lamp_distance_m - 0.1 + edge;
    let alpha = ((sc.lamp_height_m - h) / d).atan();
    let want = h / alpha.tan();
    println!(
        "extreme lamp: shadow of a 10 cm box {len:.3} m, h / tan(alpha) = {want:.3} m (alpha {:.1} deg)",
        alpha.to_degrees()
    );
    assert!((len - want).abs() <= 0.1 * want, "shadow {len:.3} m, expected h / tan(alpha) = {want:.3} m");
}

#[test]
fn same_scene_and_seed_give_byte_identical_frames() {
    let cfg = CellConfig::default();
    let r = Renderer::new(&cfg).expect("renderer");
    let cat = Catalogue::standard();
    let objs: Vec<SceneObject> = ["test-opaque", "test-transparent", "test-specular"]
        .iter()
        .enumerate()
        .map(|(i, s)| {
            let spec = cat.set(s).expect("set")[i].clone();
            SceneObject {
                id: i as u32,
                pose: glint_shared::catalogue::resting_pose(&spec, -0.1 + 0.1 * i as f64, 0.05, 0.3),
                spec,
                in_workspace: true,
            }
        })
        .collect();
    let a = r.render(&scene(objs.clone()), "bright", 11, None).expect("render");
    let b = r.render(&scene(objs.clone()), "bright", 11, None).expect("render");
    assert_eq!(a.rgb, b.rgb);
    assert_eq!(
        a.depth.iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
        b.depth.iter().map(|v| v.to_bits()).collect::<Vec<_>>()
    );
    let fa = r.frame(&a, "bright", 11, 0, 1);
    let fb = r.frame(&b, "bright", 11, 0, 1);
    assert_eq!(fa.rgb, fb.rgb);
    assert_eq!(fa.depth_m, fb.depth_m);
    let c = r.render(&scene(objs), "bright", 12, None).expect("render");
    assert_ne!(a.rgb, c.rgb, "another seed, other noise");
}

#[test]
fn odd_scenes_and_cameras_give_a_frame_or_a_named_error() {
    let cfg = CellConfig::default();
    let r = Renderer::new(&cfg).expect("renderer");
    // Empty scene and an object far outside the view: valid frames.
    let f = r.render(&scene(vec![]), "standard", 1, None).expect("empty scene renders");
    assert_eq!(f.rgb.len(), 640 * 480 * 3);
    let far =
        r.render(&scene(vec![box_at(3.0, 3.0, [0.02; 3], Category::Opaque)]), "standard", 1, None).expect("renders");
    assert!(far.mask.iter().all(|m| *m < 10), "the far object is not in view");
    // NaN in an object pose: a named error.
    let mut bad = box_at(0.0, 0.0, [0.02; 3], Category::Opaque);
    bad.pose.position_m[0] = f64::NAN;
    let e = r.render(&scene(vec![bad]), "standard", 1, None).unwrap_err();
    assert!(e.to_string().contains("not finite"), "{e}");
    // Unknown scenario.
    let e = r.render(&scene(vec![]), "disco", 1, None).unwrap_err();
    assert!(matches!(e, CameraError::Scenario(_)) && e.to_string().contains("disco"), "{e}");
    // A camera below the table, zero and negative intrinsics.
    let mut c = cfg.clone();
    c.camera.position_m = [0.0, 0.0, -0.3];
    assert!(matches!(Renderer::new(&c), Err(CameraError::Pose(_))));
    let mut c = cfg.clone();
    c.camera.fx_px = 0.0;
    assert!(matches!(Renderer::new(&c), Err(CameraError::Intrinsics(_))));
    let mut c = cfg.clone();
    c.camera.fy_px = -500.0;
    assert!(Renderer::new(&c).unwrap_err().to_string().contains("fy"));
}

#[test]
fn ground_truth_files_hold_true_depth_an_object_id_mask_and_its_legend() {
    let r = Renderer::new(&CellConfig::default()).expect("renderer");
    let obj = first_object("test-transparent", 0.2);
    let f = r.render(&scene(vec![obj]), "standard", 5, None).expect("render");
    let dir = std::env::temp_dir().join(format!("glint-truth-{}", std::process::id()));
    let paths = glint_camera::output::save_truth(&f, &dir, "t").expect("written");
    assert_eq!(paths.len(), 4);
    let mask = image::open(dir.join("t_mask.png")).expect("mask").into_luma16();
    let truth = image::open(dir.join("t_truth_depth.png")).expect("truth").into_luma16();
    let i = f.mask.iter().position(|m| *m == 10).expect("object in view");
    let (x, y) = ((i % 640) as u32, (i / 640) as u32);
    assert_eq!(mask.get_pixel(x, y).0[0], 1, "object 0 has id 1");
    assert_eq!(truth.get_pixel(x, y).0[0], (f.truth_depth[i] * 1000.0).round() as u16);
    assert_eq!(mask.get_pixel(0, 0).0[0], 0);
    let legend: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("t_legend.json")).expect("legend")).expect("json");
    assert_eq!(legend["objects"]["1"]["category"], "transparent");
    assert_eq!(legend["objects"]["1"]["name"], f.objects[0].as_str());
    std::fs::remove_dir_all(&dir).ok();
}

/// The first object of a catalogue set, resting at the workspace centre turned by `yaw`.
fn first_object(set: &str, yaw: f64) -> SceneObject {
    let spec = Catalogue::standard().set(set).expect("set")[0].clone();
    SceneObject { id: 0, pose: glint_shared::catalogue::resting_pose(&spec, 0.0, 0.0, yaw), spec, in_workspace: true }
}

/// Luminance of the linear image at pixel i.
fn lum(r: &glint_camera::Render, i: usize) -> f64 {
    let c = r.linear[i];
    0.2126 * c[0] as f64 + 0.7152 * c[1] as f64 + 0.0722 * c[2] as f64
}

#[test]
fn a_glass_shadow_has_a_caustic_brighter_than_the_lit_table_and_dark_edges() {
    // A drinking glass under the low lamp alone: the light it lets through arrives bent,
    // so its shadow on the table holds spots brighter than the unshadowed table (the
    // curved glass focuses the lamp) and others darker than a straight-line filter would
    // leave (light sent away by refraction and total internal reflection).
    let cfg = CellConfig::default();
    let r = Renderer::new(&cfg).expect("renderer");
    let glass = first_object("test-transparent", 0.3);
    let with = r.render(&scene(vec![glass.clone()]), "extreme", 4, None).expect("render");
    let without = r.render(&scene(vec![]), "extreme", 4, None).expect("render");
    let ratios: Vec<f64> = (0..with.mask.len())
        .filter(|i| with.mask[*i] == 0 && without.mask[*i] == 0 && lum(&without, *i) > 0.05)
        .map(|i| lum(&with, i) / lum(&without, i))
        .filter(|q| (q - 1.0).abs() > 0.02)
        .collect();
    assert!(ratios.len() > 200, "the glass changes the light on {} table pixels", ratios.len());
    let max = ratios.iter().copied().fold(0.0, f64::max);
    let min = ratios.iter().copied().fold(f64::MAX, f64::min);
    println!("glass shadow under the lamp: {} pixels changed, ratio {min:.2}-{max:.2}", ratios.len());
    assert!(max > 1.15, "a caustic brighter than the lit table: max ratio {max}");
    assert!(min < 0.6, "dark edges: min ratio {min}");
}

#[test]
fn soft_shadows_carry_no_sampling_noise() {
    // Under the overhead panels an opaque box casts soft shadows whose visibility is
    // measured on one fixed grid of each panel for every pixel: the linear image (before
    // the camera's own noise) is the same for any noise seed, penumbra included. Shadow
    // rays drawn at random per pixel would make it differ from seed to seed.
    let r = Renderer::new(&CellConfig::default()).expect("renderer");
    let s = scene(vec![box_at(0.0, 0.0, [0.03, 0.03, 0.05], Category::Opaque)]);
    let (a, b) =
        (r.render(&s, "standard", 2, None).expect("render"), r.render(&s, "standard", 3, None).expect("render"));
    let empty = r.render(&scene(vec![]), "standard", 2, None).expect("render");
    // The penumbra: table pixels darkened by the box but not fully.
    let pen = (0..a.mask.len())
        .filter(|i| {
            a.mask[*i] == 0 && {
                let q = lum(&a, *i) / lum(&empty, *i);
                (0.3..0.97).contains(&q)
            }
        })
        .count();
    assert!(pen > 2000, "a soft shadow of {pen} px");
    assert!(a.linear == b.linear, "the linear image depends on the noise seed");
    assert_ne!(a.rgb, b.rgb, "the camera's noise does");
}
