//! What the trainer's tests share: the WoodScape-shaped fixture, the lock that keeps burn's global
//! seed to one test at a time, and readers of a run's tensors and log. The workspace's rendered
//! training tests (`tests/train_*.rs`) include this file too, so that the trainer itself never
//! depends on the renderer, not even for its tests.

#![allow(dead_code)] // each test file uses its own part

use std::path::Path;

use burn::prelude::*;
use svdist_trainer::model::ModelConfig;
use svdist_trainer::self_supervised::{Mode, PoseSource, SelfSupervisedConfig};
use svdist_trainer::training::TrainConfig;

/// The WoodScape-shaped fixture: real WoodScape's layout, no rendering needed.
pub fn woodscape_fixture() -> &'static Path {
    Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../datasets/tests/fixtures/woodscape"
    ))
}

/// burn seeds its CPU backend globally: two tests that draw weights in parallel threads would
/// draw each other's. Tests that seed, initialise or train take this lock.
pub fn serial() -> std::sync::MutexGuard<'static, ()> {
    static LOCK: std::sync::Mutex<()> = std::sync::Mutex::new(());
    LOCK.lock().unwrap_or_else(|e| e.into_inner())
}

pub fn values<const D: usize>(t: Tensor<D>) -> Vec<f32> {
    t.into_data().try_to_vec::<f32>().unwrap()
}

/// Every line of a run's `metrics.jsonl`.
pub fn log(run: &Path) -> Vec<serde_json::Value> {
    std::fs::read_to_string(run.join("metrics.jsonl"))
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect()
}

/// Six self-supervised steps with the pose network at 64×64, base width 4, a checkpoint every
/// three: step 3 and step 6 are on disk. Trains in well under a second on the fixture.
pub fn six_pose_net_steps() -> TrainConfig {
    TrainConfig {
        model: ModelConfig::new().with_base_channels(4),
        mode: Mode::SelfSupervised,
        self_supervised: SelfSupervisedConfig {
            pose: PoseSource::Net,
            pose_base_channels: 4,
            ..Default::default()
        },
        steps: 6,
        batch_size: 1,
        width: 64,
        height: 64,
        checkpoint_every: 3,
        log_every: 1,
        ..Default::default()
    }
}

/// Self-supervised training at 128×96, base width 8, batch 2, one checkpoint at the end.
pub fn self_supervised(steps: usize, pose: PoseSource) -> TrainConfig {
    TrainConfig {
        model: ModelConfig::new().with_base_channels(8),
        mode: Mode::SelfSupervised,
        self_supervised: SelfSupervisedConfig {
            pose,
            ..Default::default()
        },
        steps,
        batch_size: 2,
        width: 128,
        height: 96,
        checkpoint_every: steps,
        log_every: 1,
        ..Default::default()
    }
}
