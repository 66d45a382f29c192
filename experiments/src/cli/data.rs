//! `glint data` (the teacher's training data, the paired images) and `glint train`.

use std::path::PathBuf;

use clap::{Args, Subcommand};

use glint_perception::device::TrainDevice;
use glint_shared::config::CellConfig;

#[derive(Debug, Subcommand)]
pub enum DataCmd {
    /// The depth teacher's training data (seeded scenes of the opaque training objects,
    /// depth frames, labelled grasps).
    Teacher(TeacherDataArgs),
    /// Paired RGB-D images of opaque training clutter for supervision transfer, captured
    /// over Zenoh from a cell started here, filtered (D -> D') and labelled by the teacher.
    Pairs(PairsArgs),
}

#[derive(Debug, Args)]
pub struct TeacherDataArgs {
    #[arg(long, default_value = "data/teacher")]
    pub out: PathBuf,
    #[arg(long, default_value_t = 1200)]
    pub scenes: usize,
    #[arg(long, default_value_t = 96)]
    pub per_scene: usize,
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    #[arg(long, default_value_t = 2)]
    pub threads: usize,
}

#[derive(Debug, Args)]
pub struct PairsArgs {
    #[arg(long, default_value = "data/pairs")]
    pub out: PathBuf,
    #[arg(long, default_value_t = 200)]
    pub train: usize,
    #[arg(long, default_value_t = 50)]
    pub val: usize,
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Clutter frames of each test set captured only to check the filter.
    #[arg(long, default_value_t = 10)]
    pub check: usize,
}

#[derive(Debug, Subcommand)]
pub enum Train {
    /// The FC-GQCNN-style depth teacher, from `glint data teacher`'s folder.
    Teacher {
        #[arg(long, default_value = "data/teacher")]
        data: PathBuf,
        #[arg(long, default_value = "models/teacher")]
        out: PathBuf,
        #[arg(long, default_value_t = 7)]
        seed: u64,
        #[arg(long, default_value_t = 6)]
        epochs: usize,
        #[arg(long, default_value_t = 64)]
        batch: usize,
        #[arg(long, default_value_t = 1e-3)]
        lr: f64,
        /// Where the steps run: cpu (Glint's own step, bit for bit the same whatever the
        /// thread count) or wgpu (burn's step on a GPU; a build with `--features wgpu`).
        #[arg(long, default_value = "cpu")]
        device: TrainDevice,
    },
    /// RGB-ST: the colour student, from `glint data pairs`'s folder.
    RgbSt(StudentArgs),
    /// RGBD-ST: the colour-and-depth student.
    RgbdSt(StudentArgs),
}

#[derive(Debug, Args)]
pub struct StudentArgs {
    #[arg(long, default_value = "data/pairs")]
    pub data: PathBuf,
    /// Output folder (default models/rgb-st or models/rgbd-st).
    #[arg(long)]
    pub out: Option<PathBuf>,
    #[arg(long, default_value_t = 7)]
    pub seed: u64,
    /// At most this many epochs (training stops earlier when the validation AP has not
    /// improved for three).
    #[arg(long, default_value_t = 30)]
    pub epochs: usize,
    /// Augmented crops per epoch.
    #[arg(long, default_value_t = 4096)]
    pub crops: usize,
    #[arg(long, default_value_t = 64)]
    pub batch: usize,
    /// Adam's learning rate (the paper: 1e-5).
    #[arg(long, default_value_t = 1e-5)]
    pub lr: f64,
    /// Where the steps run: cpu (Glint's own step, bit for bit the same whatever the
    /// thread count) or wgpu (burn's step on a GPU; a build with `--features wgpu`).
    #[arg(long, default_value = "cpu")]
    pub device: TrainDevice,
}

pub async fn run(cfg: &CellConfig, cmd: DataCmd) -> anyhow::Result<bool> {
    match cmd {
        DataCmd::Teacher(TeacherDataArgs { out, scenes, per_scene, seed, threads }) => {
            crate::data::teacher::teacher_data(
                cfg,
                &crate::data::teacher::DataArgs { out, scenes, per_scene, seed, threads },
            )
        }
        DataCmd::Pairs(PairsArgs { out, train, val, seed, check }) => {
            crate::data::pairs::capture_pairs(cfg, &crate::data::pairs::PairArgs { out, train, val, seed, check }).await
        }
    }
}

pub fn train(cmd: Train) -> anyhow::Result<bool> {
    match cmd {
        Train::Teacher { data, out, seed, epochs, batch, lr, device } => {
            let tc = glint_perception::train::TrainConfig {
                seed,
                epochs,
                batch,
                learning_rate: lr,
                device,
                ..Default::default()
            };
            crate::data::teacher::train_teacher(&data, &out, &tc)
        }
        Train::RgbSt(a) => student(&a, "rgb-st", 3),
        Train::RgbdSt(a) => student(&a, "rgbd-st", 4),
    }
}

fn student(a: &StudentArgs, name: &str, channels: usize) -> anyhow::Result<bool> {
    let sc = glint_perception::student::StudentConfig {
        seed: a.seed,
        epochs: a.epochs,
        crops_per_epoch: a.crops,
        batch: a.batch,
        learning_rate: a.lr,
        device: a.device,
        ..glint_perception::student::StudentConfig::new(channels)
    };
    let out = a.out.clone().unwrap_or_else(|| PathBuf::from("models").join(name));
    crate::data::pairs::train(&a.data, &out, name, &sc)
}
