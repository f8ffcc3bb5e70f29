//! Train → eval → predict on a tiny generated dataset, resume after a simulated kill, and the
//! bad inputs a user meets first.

mod common;
#[path = "../trainer/tests/common/mod.rs"]
mod trainer_common;

use std::path::Path;

use burn::prelude::Device;
use common::tiny_dataset as tiny;
use svdist_datasets::Split;
use svdist_trainer::eval::evaluate;
use svdist_trainer::inference::predict;
use svdist_trainer::model::ModelConfig;
use svdist_trainer::training::{TrainConfig, latest_checkpoint, train};
use trainer_common::serial;

fn config(steps: usize) -> TrainConfig {
    TrainConfig {
        model: ModelConfig::new().with_base_channels(8),
        steps,
        batch_size: 2,
        width: 64,
        height: 64,
        checkpoint_every: 5,
        log_every: 5,
        ..Default::default()
    }
}

#[test]
fn train_eval_predict_end_to_end() {
    let data = tiny();
    let _serial = serial();
    let run = tempfile::tempdir().unwrap();
    let device = Device::flex();
    let summary = train(data, run.path(), &config(30), false, &device).unwrap();
    assert_eq!(summary.steps, 30);
    assert_eq!(latest_checkpoint(run.path()).unwrap().0, 30);
    let log = std::fs::read_to_string(run.path().join("metrics.jsonl")).unwrap();
    let losses: Vec<f64> = log
        .lines()
        .map(|l| {
            serde_json::from_str::<serde_json::Value>(l).unwrap()["loss"]
                .as_f64()
                .unwrap()
        })
        .collect();
    assert_eq!(losses.len(), 6);
    assert!(losses[5] < losses[0], "training did not lower the loss: {losses:?}");

    let report = evaluate(run.path(), data, Split::TestUnseen, false, &device).unwrap();
    assert!(report.overall.images > 0 && report.per_camera.len() == 4, "{report:?}");
    assert!(report.overall.abs_rel.is_finite() && report.overall.a1 >= 0.0 && report.overall.a1 <= 1.0);
    assert!(report.table().contains("| all |"));

    let image = data.join("rgb_images/00000_FV.png");
    let calib = data.join("calibration_data/calibration/00000_FV.json");
    let p = predict(run.path(), &image, &calib, &device).unwrap();
    let cal = svdist_camera::Calibration::load(&calib).unwrap();
    assert_eq!((p.width, p.height), cal.camera.size());
    assert!(p.distance.iter().all(|d| (0.1..=100.0).contains(d)));

    // A calibration for another image size is refused, naming both files.
    let other = tempfile::tempdir().unwrap();
    let small = other.path().join("small.json");
    let mut c = cal.clone();
    c.camera = c.camera.resized(160, 120).unwrap();
    c.save(&small).unwrap();
    let err = predict(run.path(), &image, &small, &device).err().unwrap().to_string();
    assert!(err.contains("small.json") && err.contains("160×120"), "{err}");
}

#[test]
fn resume_after_a_kill_continues_exactly() {
    let data = tiny();
    let _serial = serial();
    let device = Device::flex();
    let whole = tempfile::tempdir().unwrap();
    train(data, whole.path(), &config(10), false, &device).unwrap();
    // Simulate a kill after the step-5 checkpoint: step 10's checkpoint never happened.
    let killed = tempfile::tempdir().unwrap();
    train(data, killed.path(), &config(10), false, &device).unwrap();
    std::fs::remove_dir_all(killed.path().join("checkpoints/step-00000010")).unwrap();
    std::fs::write(
        killed.path().join("latest.json"),
        r#"{"step": 5, "checkpoint": "checkpoints/step-00000005"}"#,
    )
    .unwrap();
    // Without --resume the folder is refused rather than overwritten.
    let err = train(data, killed.path(), &config(10), false, &device)
        .err()
        .unwrap()
        .to_string();
    assert!(err.contains("--resume"), "{err}");
    train(data, killed.path(), &config(10), true, &device).unwrap();
    assert_eq!(latest_checkpoint(killed.path()).unwrap().0, 10);
    let read = |dir: &Path, f: &str| std::fs::read(dir.join(f)).unwrap();
    // The metrics log has each step once, and the loss at step 10 (which depends on the data
    // order, the weights and the schedule) matches the uninterrupted run.
    let log = |dir: &Path| {
        String::from_utf8(read(dir, "metrics.jsonl"))
            .unwrap()
            .lines()
            .map(|l| serde_json::from_str::<serde_json::Value>(l).unwrap())
            .collect::<Vec<_>>()
    };
    let (a, b) = (log(whole.path()), log(killed.path()));
    assert_eq!(a.len(), 2);
    assert_eq!(b.len(), 2);
    for (x, y) in a.iter().zip(&b) {
        assert_eq!(x["step"], y["step"]);
        assert_eq!(x["lr"], y["lr"]);
        // Bit for bit: weights, optimizer moments, data order and schedule all carried over.
        assert_eq!(x["loss"], y["loss"], "loss after resume vs uninterrupted");
    }
}

#[test]
fn bad_inputs_name_what_is_wrong() {
    let device = Device::flex();
    let run = tempfile::tempdir().unwrap();
    let err = train(
        Path::new("/nonexistent/dataset"),
        run.path(),
        &config(5),
        false,
        &device,
    )
    .err()
    .unwrap()
    .to_string();
    assert!(err.contains("/nonexistent/dataset"), "{err}");
    let empty = tempfile::tempdir().unwrap();
    let err = evaluate(empty.path(), tiny(), Split::TestUnseen, false, &device)
        .err()
        .unwrap()
        .to_string();
    assert!(err.contains("config.json") || err.contains("no checkpoint"), "{err}");
    let bad_size = TrainConfig {
        width: 100,
        ..config(5)
    };
    let err = train(tiny(), run.path(), &bad_size, false, &device)
        .err()
        .unwrap()
        .to_string();
    assert!(err.contains("multiple of 32"), "{err}");
}
