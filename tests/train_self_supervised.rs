//! Self-supervised training on a rendered dataset (the tiny preset): with ground-truth poses it
//! beats the untrained network, and the multi-task network trains. The trainer's own tests
//! (`trainer/tests/self_supervised.rs`) need no renderer.

mod common;
#[path = "../trainer/tests/common/mod.rs"]
mod trainer_common;

use std::path::Path;
use std::sync::OnceLock;

use burn::prelude::Device;
use common::{scratch, tiny_dataset as tiny};
use svdist_datasets::{GenerateConfig, GenerateOptions, Preset, Split, generate};
use svdist_trainer::eval::evaluate;
use svdist_trainer::self_supervised::PoseSource;
use svdist_trainer::training::{TrainConfig, train};
use trainer_common::{log, self_supervised, serial};

/// Abs Rel on the train split of `data`, metric or median-scaled.
fn abs_rel_of(run: &Path, data: &Path, median_scaling: bool) -> f64 {
    let report = evaluate(run, data, Split::Train, median_scaling, &Device::flex()).unwrap();
    assert!(report.overall.images > 0, "{report:?}");
    report.overall.abs_rel
}

/// Abs Rel on the train split of the tiny dataset.
fn abs_rel(run: &Path) -> f64 {
    abs_rel_of(run, tiny(), false)
}

/// Self-supervised with the ground-truth poses at a higher rate than the paper's and no drop:
/// these tests train for a few hundred steps, not 20 epochs.
fn short_run(steps: usize) -> TrainConfig {
    TrainConfig {
        learning_rate: 1e-3,
        drop_at: 1.0,
        ..self_supervised(steps, PoseSource::Gt)
    }
}

/// The untrained network of the tests' seed: one step at a rate of 1e-12 keeps its initial weights.
fn untrained(data: &Path, device: &Device) -> tempfile::TempDir {
    let run = tempfile::tempdir().unwrap();
    let frozen = TrainConfig {
        learning_rate: 1e-12,
        final_learning_rate: 1e-12,
        ..self_supervised(1, PoseSource::Gt)
    };
    train(data, run.path(), &frozen, false, device).unwrap();
    run
}

/// The tiny preset's train sequence (three frames × four cameras, 320×242) with the default
/// preset's texture sizes, 256 px for assets and facades and 512 px for the ground: detail at the
/// scale of a pixel, which issue 18 found a single-scale photometric loss cannot learn from.
fn default_textures() -> &'static Path {
    static DIR: OnceLock<tempfile::TempDir> = OnceLock::new();
    DIR.get_or_init(|| {
        let dir = scratch("default-textures");
        let toml = "sequences = 1\n\
                    [scene.parking-lot]\ntexture_size = 256\nground_texture_size = 512\n\
                    [scene.street]\ntexture_size = 256\nground_texture_size = 512\n";
        let config = GenerateConfig::from_toml_str(Preset::Tiny, toml, "default-textures.toml").unwrap();
        let report = generate(&config, &GenerateOptions::new(dir.path())).expect("the dataset renders");
        assert_eq!(report.rendered, 3);
        dir
    })
    .path()
}

/// The tiny preset's train split: one sequence of three frames × four cameras, of which the split
/// file lists the first two frames (the last has no t + 1).
const TRAIN_IMAGES: usize = 8;
const STEPS: usize = 88;

/// Self-supervised training with the ground-truth ego poses (metric, so no median
/// scaling is needed) lowers the photometric loss and the Abs Rel of the train images below
/// those of the untrained network: a run of one step at a learning rate of 1e-12, which keeps the
/// initial weights of the same seed.
///
/// The data order is a permutation per epoch (four steps of two images), so the first and the last
/// epoch see the same eight images: their mean photometric losses compare the network, not the
/// batches. Measured (88 steps at 1e-3, 128×96, base width 8, the default objective: c = 0.01,
/// three pyramid levels): the photometric loss 0.1213 → 0.0784 (1.55×), Abs Rel 1.721 → 0.301
/// (5.72×); asserted: at least 1.15× and 3× lower. (With c = 0.1 on the image alone, 90 steps
/// and a 6-step window that was not a whole epoch: 0.0757 → 0.0610, 1.24×, and 1.721 → 0.266;
/// before the renderer's texture filtering: Abs Rel 8.41 → 4.40, 1.91×.) The metric
/// counts the own car's body (valid ground truth at well under a metre), which the ego mask keeps
/// out of the photometric loss.
#[test]
fn self_supervised_training_lowers_the_photometric_loss_and_abs_rel() {
    let data = tiny();
    let _serial = serial();
    let device = Device::flex();
    let started = std::time::Instant::now();
    let run = tempfile::tempdir().unwrap();
    let config = short_run(STEPS);
    train(data, run.path(), &config, false, &device).unwrap();
    let seconds = started.elapsed().as_secs_f64();
    let untrained = untrained(data, &device);

    let photometric: Vec<f64> = log(run.path())
        .iter()
        .map(|l| {
            l["photometric"]
                .as_f64()
                .expect("a photometric field in every log line")
        })
        .collect();
    assert_eq!(photometric.len(), STEPS);
    let listed = std::fs::read_to_string(data.join(Split::Train.file_name())).unwrap();
    assert_eq!(listed.lines().count(), TRAIN_IMAGES);
    let per_epoch = TRAIN_IMAGES / config.batch_size;
    assert_eq!(STEPS % per_epoch, 0, "the last steps must be a whole epoch");
    let mean = |s: &[f64]| s.iter().sum::<f64>() / s.len() as f64;
    let (first, last) = (mean(&photometric[..per_epoch]), mean(&photometric[STEPS - per_epoch..]));
    let (before, after) = (abs_rel(untrained.path()), abs_rel(run.path()));
    eprintln!(
        "{STEPS} steps in {seconds:.1} s; photometric loss, first epoch {first:.4}, last {last:.4} ({:.2}×); \
         Abs Rel untrained {before:.3}, trained {after:.3} ({:.2}×)",
        first / last,
        before / after
    );
    assert!(
        last * 1.15 < first,
        "the photometric loss fell from {first} to {last} only"
    );
    assert!(
        after * 3.0 < before,
        "Abs Rel {after} after training, {before} untrained"
    );
}

/// With the default objective (c = 0.01, three pyramid levels), self-supervised training learns
/// the default textures' scenes: median-scaled Abs Rel on the train split falls below 0.3, the
/// bound issue 18 set, from that of the untrained network (the same seed after one step at a
/// rate of 1e-12). The objective before it (c = 0.1, the image alone) stayed at 0.53–0.66 on the
/// same data and budget.
///
/// Measured (200 steps at 1e-3, 128×96, base width 8, batch 2; 8 train images, the ground-truth
/// poses): median-scaled Abs Rel 0.695 untrained, 0.209 trained (95 s of training beside other
/// jobs); the same runs with seeds 0, 1 and 2 by a build that warped each pyramid level apart
/// (the same values up to rounding) gave 0.220, 0.209 and 0.219 (docs/RESULTS.md), so the bound
/// does not hang on the seed.
#[test]
fn self_supervised_training_learns_on_the_default_textures() {
    const STEPS: usize = 200;
    let data = default_textures();
    let _serial = serial();
    let device = Device::flex();
    let started = std::time::Instant::now();
    let run = tempfile::tempdir().unwrap();
    let config = short_run(STEPS);
    assert_eq!(
        (config.self_supervised.robust_scale, config.self_supervised.pyramid),
        (0.01, 3)
    );
    train(data, run.path(), &config, false, &device).unwrap();
    let seconds = started.elapsed().as_secs_f64();
    let median_scaled = abs_rel_of(run.path(), data, true);
    let before = abs_rel_of(untrained(data, &device).path(), data, true);
    eprintln!(
        "default textures: {STEPS} steps in {seconds:.1} s; median-scaled Abs Rel {before:.3} untrained, \
         {median_scaled:.3} trained"
    );
    assert!(
        median_scaled < 0.3 && before > 0.5,
        "median-scaled Abs Rel {median_scaled} on the default textures after {STEPS} steps, {before} untrained"
    );
}

/// The multi-task network (semantic decoder, guidance of the distance decoder, Kendall's
/// weighting, μ_t in a fraction of the steps) trains self-supervised: every log line has a finite
/// cross-entropy and σ1, σ2, and evaluation reports an mIoU in [0, 1].
#[test]
fn the_multi_task_network_trains_self_supervised() {
    let data = tiny();
    let _serial = serial();
    let device = Device::flex();
    let started = std::time::Instant::now();
    let run = tempfile::tempdir().unwrap();
    let mut config = self_supervised(3, PoseSource::Gt);
    config.model = config.model.with_semantic_guidance(true);
    assert!(config.model.semantic && config.model.guidance);
    train(data, run.path(), &config, false, &device).unwrap();
    let lines = log(run.path());
    assert_eq!(lines.len(), 3);
    for line in &lines {
        for key in ["cross_entropy", "sigma_1", "sigma_2", "photometric", "loss"] {
            let v = line[key].as_f64().unwrap_or_else(|| panic!("no {key} in {line}"));
            assert!(v.is_finite(), "{key} = {v} in {line}");
        }
        assert!(line["sigma_1"].as_f64().unwrap() > 0.0 && line["sigma_2"].as_f64().unwrap() > 0.0);
    }
    let report = evaluate(run.path(), data, Split::Train, false, &device).unwrap();
    let miou = report.miou.expect("an mIoU for a network with the semantic decoder");
    assert!((0.0..=1.0).contains(&miou), "mIoU {miou}");
    eprintln!(
        "multi-task: {lines:?}; mIoU {miou:.3}; {:.1} s",
        started.elapsed().as_secs_f64()
    );
}
