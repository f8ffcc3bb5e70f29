//! Training on the online source (images rendered while training runs): the same seed gives the
//! same losses bit for bit, and a run killed and resumed continues the same stream, so its
//! losses are those of a run that never stopped.

#[path = "../trainer/tests/common/mod.rs"]
mod trainer_common;

use std::path::Path;

use burn::prelude::Device;
use indicatif::MultiProgress;
use svdist_datasets::online::{OnlineConfig, OnlineSource};
use svdist_datasets::{GenerateConfig, Preset, SampleSource};
use svdist_trainer::TrainError;
use svdist_trainer::model::{CameraInput, ModelConfig};
use svdist_trainer::training::{TrainConfig, train_from};
use trainer_common::serial;

fn config(steps: usize, input: CameraInput) -> TrainConfig {
    TrainConfig {
        model: ModelConfig::new().with_base_channels(4).with_camera_input(input),
        steps,
        batch_size: 2,
        width: 64,
        height: 64,
        checkpoint_every: 2,
        log_every: 1,
        ..Default::default()
    }
}

fn open(c: &TrainConfig) -> Result<Box<dyn SampleSource>, TrainError> {
    let mut online = OnlineConfig::new(GenerateConfig::preset(Preset::Tiny), c.width, c.height, c.seed);
    online.pool = 2;
    online.renew_every = 3;
    Ok(Box::new(OnlineSource::new(online)?))
}

fn run(dir: &Path, config: &TrainConfig, resume: bool) {
    let device = Device::flex();
    train_from(dir, config, resume, &device, Path::new(""), open, &MultiProgress::new()).unwrap();
}

fn losses(dir: &Path) -> Vec<u32> {
    std::fs::read_to_string(dir.join("metrics.jsonl"))
        .unwrap()
        .lines()
        .map(|l| {
            let v: serde_json::Value = serde_json::from_str(l).unwrap();
            (v["loss"].as_f64().unwrap() as f32).to_bits()
        })
        .collect()
}

#[test]
fn online_training_is_deterministic_and_resumes_the_same_stream() {
    let _serial = serial();
    let (a, b, c) = (
        tempfile::tempdir().unwrap(),
        tempfile::tempdir().unwrap(),
        tempfile::tempdir().unwrap(),
    );
    run(a.path(), &config(4, CameraInput::Rays), false);
    let straight = losses(a.path());
    assert_eq!(straight.len(), 4);
    assert!(straight.windows(2).any(|w| w[0] != w[1]), "each step sees other images");

    run(b.path(), &config(4, CameraInput::Rays), false);
    assert_eq!(losses(b.path()), straight, "the same seed gives the same losses");

    // Killed after its checkpoint at step 2, then resumed.
    run(c.path(), &config(2, CameraInput::Rays), false);
    run(c.path(), &config(4, CameraInput::Rays), true);
    assert_eq!(losses(c.path()), straight, "the resumed run continues the stream");

    let stored = std::fs::read_to_string(a.path().join("config.json")).unwrap();
    assert!(stored.contains("\"source\": \"online: seed 0"), "{stored}");
    assert!(stored.contains("\"camera_input\": \"rays\""), "{stored}");
}
