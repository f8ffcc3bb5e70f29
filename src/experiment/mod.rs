//! The experiments svdist exists for, above the trainer: they generate datasets (or render
//! online), train, evaluate and report. `generalisation`: with and without C_t on a dataset's
//! seen and held-out lenses; `lens_diversity`: camera input × number of training lenses, tested
//! on the training region, an interpolation band and an extrapolation shell of lens space.

pub mod chart;
pub mod generalisation;
pub mod lens_diversity;
pub mod stats;

use svdist_trainer::model::ModelConfig;
use svdist_trainer::training::TrainConfig;

/// The `full` presets' training, for a machine with a GPU: the paper's ResNet-18-sized network
/// (base width 64, blocks [2, 2, 2, 2]) at 512×384, batch 8, 20 000 steps.
fn full_training() -> TrainConfig {
    TrainConfig {
        model: ModelConfig::new().with_base_channels(64).with_blocks([2, 2, 2, 2]),
        steps: 20_000,
        batch_size: 8,
        width: 512,
        height: 384,
        checkpoint_every: 500,
        ..Default::default()
    }
}
