//! `glint reproduce`: the whole paper from nothing, into one folder: the teacher's data
//! and the teacher, the paired images and both students, every experiment file, and the
//! report. `--reuse` keeps the steps whose output is already there (an experiment always
//! resumes its database).

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::Context;

use glint_perception::device::TrainDevice;
use glint_shared::config::CellConfig;

/// The seed the shipped teacher and students were trained with (`models/*/*.json`).
pub const TRAIN_SEED: u64 = 7;

/// How the reproduction trains its networks.
#[derive(Debug, Clone, Copy)]
pub struct Training {
    pub device: TrainDevice,
    /// The teacher's and both students' seed (weights' initialisation, batches, crops).
    pub seed: u64,
}

/// The experiment files the report covers, in the order they run.
pub const EXPERIMENTS: [&str; 4] = ["isolated", "clutter", "clutter-nocrop", "lighting"];

/// A step, with the time it took on this project's 2-core machine (seconds; the
/// reproduction of 2026-12-24 with 0eb3077's release build, 1827 s in all, the one that
/// trained the shipped models), which the progress line turns into an
/// estimate of the time left.
struct Step {
    name: &'static str,
    expected_s: f64,
    /// Whether its output already exists (kept under `--reuse`).
    done: Box<dyn Fn(&Path) -> bool>,
}

fn steps() -> Vec<Step> {
    let exists = |rel: &'static str| -> Box<dyn Fn(&Path) -> bool> { Box::new(move |d: &Path| d.join(rel).exists()) };
    let mut v = vec![
        Step { name: "teacher data", expected_s: 132.0, done: exists("data/teacher/manifest.json") },
        Step { name: "train teacher", expected_s: 114.0, done: exists("models/teacher/teacher.json") },
        Step { name: "capture pairs", expected_s: 78.0, done: exists("data/pairs/manifest.json") },
        Step {
            name: "train students",
            expected_s: 667.0,
            done: Box::new(|d: &Path| {
                d.join("models/rgb-st/rgb-st.json").exists() && d.join("models/rgbd-st/rgbd-st.json").exists()
            }),
        },
    ];
    // Experiments resume from their databases, so they are never skipped as a whole.
    for (name, s) in EXPERIMENTS.iter().zip([262.0, 128.0, 134.0, 165.0]) {
        v.push(Step { name, expected_s: s, done: Box::new(|_: &Path| false) });
    }
    v.push(Step { name: "report", expected_s: 147.0, done: Box::new(|_: &Path| false) });
    v
}

/// The cell config of the reproduction: every model from the output folder.
fn reproduction_config(cfg: &CellConfig, out: &Path) -> CellConfig {
    let mut c = cfg.clone();
    let p = |rel: &str| out.join(rel).to_string_lossy().into_owned();
    c.perception.teacher_weights = p("models/teacher/weights.cbor");
    c.perception.rgb_st_weights = p("models/rgb-st/weights.cbor");
    c.perception.rgbd_st_weights = p("models/rgbd-st/weights.cbor");
    c
}

fn fresh_port(cfg: &mut CellConfig) -> anyhow::Result<()> {
    cfg.zenoh.router = format!("tcp/127.0.0.1:{}", crate::cell::free_loopback_port()?);
    Ok(())
}

/// The teacher's training as shipped (`models/teacher/teacher.json`), with `how`'s seed.
fn teacher_config(how: Training) -> glint_perception::train::TrainConfig {
    glint_perception::train::TrainConfig {
        seed: how.seed,
        epochs: 6,
        batch: 64,
        learning_rate: 1e-3,
        device: how.device,
        ..Default::default()
    }
}

/// A student's training as shipped (`models/rgb-st/rgb-st.json`, `models/rgbd-st/rgbd-st.json`),
/// with `how`'s seed.
fn student_config(channels: usize, how: Training) -> glint_perception::student::StudentConfig {
    glint_perception::student::StudentConfig {
        seed: how.seed,
        epochs: 40,
        learning_rate: 1e-3,
        device: how.device,
        ..glint_perception::student::StudentConfig::new(channels)
    }
}

/// The students as shipped (`models/*/*.json` say so): lr 1e-3, at most 40 epochs, stopped
/// when the validation AP has not improved for `StudentConfig::patience` (3) epochs, the
/// best epoch kept; both trained side by side.
fn train_students(out: &Path, how: Training) -> anyhow::Result<()> {
    let data = out.join("data/pairs");
    let run = |name: &'static str, channels: usize| {
        let data = data.clone();
        let dir = out.join("models").join(name);
        std::thread::spawn(move || -> anyhow::Result<bool> {
            crate::data::pairs::train(&data, &dir, name, &student_config(channels, how))
        })
    };
    let (a, b) = (run("rgb-st", 3), run("rgbd-st", 4));
    for (name, h) in [("rgb-st", a), ("rgbd-st", b)] {
        h.join().map_err(|_| anyhow::anyhow!("training {name} panicked"))?.with_context(|| name)?;
    }
    Ok(())
}

pub async fn reproduce(
    cfg: &CellConfig,
    out: &Path,
    reuse: bool,
    how: Training,
    experiments_dir: &Path,
) -> anyhow::Result<bool> {
    std::fs::create_dir_all(out).with_context(|| format!("cannot create {}", out.display()))?;
    let steps = steps();
    let total: f64 = steps.iter().map(|s| s.expected_s).sum();
    let mut left = total;
    let t0 = Instant::now();
    let mut times = Vec::new();
    let rcfg = reproduction_config(cfg, out);
    for (k, step) in steps.iter().enumerate() {
        if reuse && (step.done)(out) {
            println!("[{}/{}] {}: kept (--reuse)", k + 1, steps.len(), step.name);
            left -= step.expected_s;
            times.push((step.name, None));
            continue;
        }
        println!(
            "[{}/{}] {} (about {:.0} min; about {:.0} min left in all, {:.0} min so far)",
            k + 1,
            steps.len(),
            step.name,
            step.expected_s / 60.0,
            left / 60.0,
            t0.elapsed().as_secs_f64() / 60.0
        );
        let ts = Instant::now();
        match step.name {
            "teacher data" => {
                let a = crate::data::teacher::DataArgs {
                    out: out.join("data/teacher"),
                    scenes: 1200,
                    per_scene: 96,
                    seed: 1,
                    threads: 2,
                };
                crate::data::teacher::teacher_data(cfg, &a)?;
            }
            "train teacher" => {
                let tc = teacher_config(how);
                crate::data::teacher::train_teacher(&out.join("data/teacher"), &out.join("models/teacher"), &tc)?;
            }
            "capture pairs" => {
                let mut c = rcfg.clone();
                fresh_port(&mut c)?;
                let a = crate::data::pairs::PairArgs {
                    out: out.join("data/pairs"),
                    train: 200,
                    val: 50,
                    seed: 1,
                    check: 20,
                };
                crate::data::pairs::capture_pairs(&c, &a).await?;
            }
            "train students" => train_students(out, how)?,
            "report" => {
                let dbs: Vec<PathBuf> =
                    EXPERIMENTS.iter().map(|n| out.join("results").join(format!("{n}.sqlite"))).collect();
                let pics = crate::figures::gallery::Pictures {
                    cfg: &rcfg,
                    recordings: &[],
                    max_failures: crate::figures::gallery::GALLERY_MAX,
                };
                let runs: Vec<(&str, PathBuf)> = EXPERIMENTS.iter().copied().zip(dbs.iter().cloned()).collect();
                let alpha = crate::runner::compare::ALPHA;
                let against = crate::runner::compare::against_shipped(&experiments_dir.join("shipped"), &runs, alpha)?;
                for line in against.iter().flat_map(|(_, lines)| lines) {
                    println!("  {line} (Fisher's exact test, Holm, alpha {alpha})");
                }
                let more = against.as_ref().map(|(section, _)| section.as_str());
                crate::runner::claims::write_all(&dbs, &out.join("report"), &pics, more)?;
            }
            name => {
                let mut c = rcfg.clone();
                fresh_port(&mut c)?;
                let file = experiments_dir.join(format!("{name}.toml"));
                let db = out.join("results").join(format!("{name}.sqlite"));
                crate::runner::run_file(&c, &file, Some(&db), crate::runner::Cells::Local(1), None).await?;
            }
        }
        left -= step.expected_s;
        times.push((step.name, Some(ts.elapsed().as_secs_f64())));
    }
    println!("reproduce: {:.0} s in all -> {}", t0.elapsed().as_secs_f64(), out.join("report").display());
    for (name, s) in &times {
        match s {
            Some(s) => println!("  {name:<16} {s:>7.0} s"),
            None => println!("  {name:<16}    kept"),
        }
    }
    Ok(true)
}

/// Where the experiment files are: `experiments/` of the working directory, else of the
/// data directory ([`glint_shared::paths`]).
pub fn experiments_dir() -> anyhow::Result<PathBuf> {
    let here = PathBuf::from("experiments");
    let data = glint_shared::paths::data_dir().map(|d| d.join("experiments"));
    [Some(here.clone()), data.clone()].into_iter().flatten().find(|d| d.join("isolated.toml").exists()).ok_or_else(
        || {
            let tried = data.map_or(String::new(), |d| format!(" or {}", d.display()));
            anyhow::anyhow!(
                "no experiment files (isolated.toml) in {}{tried}: run from a checkout or a cell folder",
                here.display()
            )
        },
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every key of a shipped model's recorded training config, against `ours` serialised.
    fn same_as_shipped(json: &str, ours: serde_json::Value) {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("..").join(json);
        let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        let shipped: serde_json::Value = serde_json::from_str(&text).expect("provenance JSON");
        let shipped = shipped["train_config"].as_object().expect("train_config");
        assert!(shipped.len() >= 5, "{json}: {shipped:?}");
        for (key, value) in shipped {
            assert_eq!(&ours[key], value, "{json}: {key}");
        }
    }

    #[test]
    fn the_reproduction_trains_as_the_shipped_models_were_trained() {
        let how = Training { device: TrainDevice::Cpu, seed: TRAIN_SEED };
        same_as_shipped("models/teacher/teacher.json", serde_json::to_value(teacher_config(how)).unwrap());
        same_as_shipped("models/rgb-st/rgb-st.json", serde_json::to_value(student_config(3, how)).unwrap());
        same_as_shipped("models/rgbd-st/rgbd-st.json", serde_json::to_value(student_config(4, how)).unwrap());
        // Another seed changes the seed and nothing else.
        let other = Training { seed: 8, ..how };
        assert_eq!(teacher_config(other).seed, 8);
        assert_eq!(student_config(3, other).seed, 8);
        assert_eq!(student_config(4, other).epochs, student_config(4, how).epochs);
    }
}
