//! The network on synthetic tensors: C_t wiring, learning, checkpoints.

mod common;

use burn::optim::{AdamConfig, GradientsParams};
use burn::prelude::*;
use common::serial;
use svdist_camera::{Camera, RadialPoly};
use svdist_trainer::camera_input::camera_channels;
use svdist_trainer::data::{Item, batch};
use svdist_trainer::losses::log_l1;
use svdist_trainer::model::{CameraInput, DistanceNet, ModelConfig};
use svdist_trainer::training::load_weights;

const W: u32 = 64;
const H: u32 = 64;

fn item(lens: RadialPoly, seed: u32) -> Item {
    let camera = Camera::new(lens).unwrap().resized(W, H).unwrap();
    let n = (W * H) as usize;
    // A smooth synthetic scene: distance grows with the row, the image encodes it.
    let distance: Vec<f32> = (0..n)
        .map(|i| 1.0 + (i as u32 / W) as f32 * 0.2 + (seed % 3) as f32)
        .collect();
    let image: Vec<f32> = (0..3 * n)
        .map(|i| (distance[i % n] / 10.0).sin() + (i / n) as f32 * 0.1)
        .collect();
    Item {
        name: format!("{seed:05}_FV"),
        camera: svdist_camera::CameraName::FV,
        lens_set: Some(0),
        image,
        ct: camera_channels(&camera, CameraInput::Ct).unwrap(),
        distance,
        valid: vec![true; n],
        lens: camera,
        semantics: None,
        ego_mask: None,
        previous: None,
        next: None,
    }
}

fn output(model: &DistanceNet, it: &Item, device: &Device) -> Vec<f32> {
    let b = batch(&[it], device);
    model.forward(b.image, b.ct).into_data().try_to_vec::<f32>().unwrap()
}

#[test]
fn camera_tensor_reaches_the_output_only_when_switched_on() {
    let _serial = serial();
    let device = Device::flex();
    let a = item(RadialPoly::WOODSCAPE_FRONT, 0);
    // Same image and ground truth, another lens: only C_t differs.
    let mut b = item(
        RadialPoly {
            k1: 250.0,
            cx_offset: 30.0,
            ..RadialPoly::WOODSCAPE_FRONT
        },
        0,
    );
    b.image = a.image.clone();
    assert_ne!(a.ct[0], b.ct[0]);
    for (on, should_differ) in [(true, true), (false, false)] {
        device.seed(1);
        let model = ModelConfig::new()
            .with_base_channels(8)
            .with_camera_tensor(on)
            .init(&device);
        let (ya, yb) = (output(&model, &a, &device), output(&model, &b, &device));
        let diff = ya.iter().zip(&yb).map(|(x, y)| (x - y).abs()).fold(0.0f32, f32::max);
        assert_eq!(diff > 1e-5, should_differ, "C_t {on}: max output difference {diff}");
    }
}

#[test]
fn every_camera_input_starts_from_the_same_weights() {
    let _serial = serial();
    let device = Device::flex();
    let mut it = item(RadialPoly::WOODSCAPE_FRONT, 0);
    // With the camera channels zero, networks of the same weights give the same output; any
    // weight drawn differently (another architecture, another draw order) changes it.
    it.ct = camera_channels(&it.lens, CameraInput::None).unwrap();
    let outputs: Vec<Vec<f32>> = CameraInput::ALL
        .into_iter()
        .map(|input| {
            device.seed(3);
            let model = ModelConfig::new()
                .with_base_channels(8)
                .with_camera_input(input)
                .init(&device);
            output(&model, &it, &device)
        })
        .collect();
    assert_eq!(outputs[0], outputs[1], "none and ct");
    assert_eq!(outputs[0], outputs[2], "none and rays");
    device.seed(4);
    let other = ModelConfig::new().with_base_channels(8).init(&device);
    assert_ne!(output(&other, &it, &device), outputs[0], "another seed, other weights");
}

#[test]
fn overfits_one_tiny_batch_and_checkpoints_round_trip() {
    let _serial = serial();
    let device = Device::flex().autodiff();
    device.seed(2);
    let items = [
        item(RadialPoly::WOODSCAPE_FRONT, 0),
        item(RadialPoly::WOODSCAPE_FRONT, 1),
    ];
    let refs: Vec<&Item> = items.iter().collect();
    let mut model = ModelConfig::new().with_base_channels(8).init(&device);
    let mut optimizer = AdamConfig::new().init();
    let loss_of = |m: &DistanceNet| {
        let b = batch(&refs, &device);
        log_l1(m.forward(b.image, b.ct), b.distance, b.valid)
    };
    let first = loss_of(&model).into_data().try_to_vec::<f32>().unwrap()[0];
    for _ in 0..120 {
        let loss = loss_of(&model);
        let grads = GradientsParams::from_grads(loss.backward(), &model);
        model = optimizer.step(2e-3, model, grads);
    }
    let last = loss_of(&model.valid()).into_data().try_to_vec::<f32>().unwrap()[0];
    // Stated bound: 120 Adam steps at 2·10⁻³ cut the log-L1 loss on one batch at least fivefold.
    // Measured over seeds 0–7 the cut was 21–49×; at 60 steps it was only 4–15×, because the loss
    // is taken with batch norm's running statistics, which lag the weights early on.
    assert!(last < first / 5.0, "loss {first} → {last}");

    // Save → load into a fresh model gives identical outputs.
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("model.safetensors");
    use burn::store::{ModuleSnapshot, SafetensorsStore};
    model.save_into(&mut SafetensorsStore::from_file(&path)).unwrap();
    let plain = Device::flex();
    let trained = model.valid();
    let mut fresh = ModelConfig::new().with_base_channels(8).init(&plain);
    load_weights(&mut fresh, &path).unwrap();
    let (a, b) = (
        output(&trained, &items[0], &plain),
        output(&fresh.valid(), &items[0], &plain),
    );
    assert_eq!(a, b, "a reloaded checkpoint gives other outputs");

    // A checkpoint of another architecture is refused with a clear error.
    let mut wider = ModelConfig::new().with_base_channels(16).init(&plain);
    let err = load_weights(&mut wider, &path).unwrap_err().to_string();
    assert!(err.contains("model.safetensors"), "{err}");
}
