//! `model.safetensors`' metadata: the model config, input size and output range, enough to
//! rebuild the network without the run folder (bench/torch/svdistnet.py does, in PyTorch). The
//! config read back builds a network that loads the weights and gives the same output; a
//! training run writes it under its checksums, byte for byte the same each time; weights
//! without it (older checkpoints) still load.

mod common;

use burn::prelude::*;
use burn::tensor::Distribution;
use common::{serial, values, woodscape_fixture};
use svdist_trainer::checkpoint::{
    META_INPUT, META_MODEL_CONFIG, META_OUTPUT, META_VERSION, METADATA_VERSION, ModelMetadata, canonical_safetensors,
    safetensors_metadata,
};
use svdist_trainer::model::{CLASSES, CT_CHANNELS, CameraInput, EncoderKind, ModelConfig};
use svdist_trainer::self_supervised::{Mode, PoseSource, SelfSupervisedConfig};
use svdist_trainer::training::{TrainConfig, intact_checkpoint, load_weights, model_safetensors, run_config, train};

fn forward(net: &svdist_trainer::model::DistanceNet, seed: u64, (w, h): (usize, usize)) -> Vec<f32> {
    let device = Device::flex();
    device.seed(seed);
    let image = Tensor::<4>::random([1, 3, h, w], Distribution::Normal(0.0, 1.0), &device);
    let ct = std::array::from_fn(|k| {
        Tensor::<4>::random(
            [1, CT_CHANNELS, h >> k, w >> k],
            Distribution::Uniform(-1.0, 1.0),
            &device,
        )
    });
    values(net.forward(image, ct))
}

/// A safetensors file with its `__metadata__` replaced by `meta` (none where `meta` is None).
fn with_metadata(bytes: &[u8], meta: Option<serde_json::Value>) -> Vec<u8> {
    let n = u64::from_le_bytes(bytes[..8].try_into().unwrap()) as usize;
    let mut header: serde_json::Map<String, serde_json::Value> = serde_json::from_slice(&bytes[8..8 + n]).unwrap();
    match meta {
        Some(m) => header.insert("__metadata__".into(), m),
        None => header.remove("__metadata__"),
    };
    let mut text = serde_json::to_vec(&header).unwrap();
    text.resize(text.len().div_ceil(8) * 8, b' ');
    let mut out = (text.len() as u64).to_le_bytes().to_vec();
    out.extend_from_slice(&text);
    out.extend_from_slice(&bytes[8 + n..]);
    out
}

#[test]
fn the_metadata_rebuilds_the_same_model_for_every_kind_of_config() {
    let _serial = serial();
    let configs = [
        ModelConfig::new(),
        ModelConfig::new()
            .with_base_channels(8)
            .with_blocks([2, 1, 3, 1])
            .with_camera_input(CameraInput::Rays),
        ModelConfig::new()
            .with_base_channels(8)
            .with_camera_input(CameraInput::None)
            .with_semantic_guidance(true),
        ModelConfig {
            encoder: EncoderKind::San,
            base_channels: 8,
            ..ModelConfig::new()
        },
    ];
    let dir = tempfile::tempdir().unwrap();
    let device = Device::flex();
    for (i, model) in configs.into_iter().enumerate() {
        let train = TrainConfig {
            model: model.clone(),
            width: 96,
            height: 64,
            ..Default::default()
        };
        device.seed(10 + i as u64);
        let net = model.init(&device);
        let path = dir.path().join(format!("model{i}.safetensors"));
        let bytes = model_safetensors(&net, &train, &path).unwrap();
        assert_eq!(
            model_safetensors(&net, &train, &path).unwrap(),
            bytes,
            "{model:?}: the same network, other bytes"
        );
        assert_eq!(
            canonical_safetensors(&bytes).unwrap(),
            bytes,
            "{model:?}: not canonical"
        );

        let raw = safetensors_metadata(&bytes).unwrap();
        assert_eq!(raw["producer"], "burn", "burn's own keys stay");
        assert_eq!(raw[META_VERSION], METADATA_VERSION);
        for key in [META_MODEL_CONFIG, META_INPUT, META_OUTPUT] {
            let v: serde_json::Value = serde_json::from_str(&raw[key]).unwrap_or_else(|e| panic!("{key}: {e}"));
            assert!(v.is_object(), "{key} is a JSON object");
        }
        let config: serde_json::Value = serde_json::from_str(&raw[META_MODEL_CONFIG]).unwrap();
        assert_eq!(config, serde_json::to_value(&model).unwrap(), "config.json's form");

        let meta = ModelMetadata::from_safetensors(&bytes).unwrap().expect("svdist's keys");
        assert_eq!(meta, ModelMetadata::new(&model, 96, 64));
        assert_eq!(meta.model, model);
        assert_eq!((meta.input.width, meta.input.height), (96, 64));
        assert_eq!((meta.input.camera_channels, meta.input.camera_scales), (6, 5));
        assert_eq!(
            (meta.input.image_mean, meta.input.image_std),
            (0.45, 0.225),
            "the data loader's normalisation"
        );
        assert_eq!(
            (
                meta.output.min_distance,
                meta.output.max_distance,
                meta.output.logit_offset
            ),
            (0.1, 100.0, -3.0)
        );
        assert_eq!(meta.output.semantic_classes, model.semantic.then_some(CLASSES));

        // Rebuilt from the metadata alone (other initial weights), then loaded: the same network.
        std::fs::write(&path, &bytes).unwrap();
        device.seed(99);
        let mut rebuilt = meta.model.init(&device);
        assert_eq!(rebuilt.num_params(), net.num_params());
        load_weights(&mut rebuilt, &path).unwrap();
        assert_eq!(
            forward(&rebuilt, 5, (96, 64)),
            forward(&net, 5, (96, 64)),
            "{model:?}: another output once rebuilt"
        );
    }
}

#[test]
fn weights_without_the_metadata_still_load() {
    let _serial = serial();
    let device = Device::flex();
    device.seed(3);
    let model = ModelConfig::new().with_base_channels(4);
    let net = model.init(&device);
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("model.safetensors");
    let train = TrainConfig {
        model: model.clone(),
        ..Default::default()
    };
    let bytes = model_safetensors(&net, &train, &path).unwrap();
    for meta in [
        None,
        Some(serde_json::json!({"format": "safetensors", "producer": "burn", "version": "0.22.1"})),
    ] {
        let old = with_metadata(&bytes, meta.clone());
        assert_eq!(ModelMetadata::from_safetensors(&old).unwrap(), None, "{meta:?}");
        std::fs::write(&path, &old).unwrap();
        device.seed(4);
        let mut again = model.init(&device);
        load_weights(&mut again, &path).unwrap();
        assert_eq!(forward(&again, 1, (64, 64)), forward(&net, 1, (64, 64)));
    }
    // svdist's keys present but not parsing: an error naming the key, not a silent None.
    let mut meta: serde_json::Value = serde_json::to_value(safetensors_metadata(&bytes).unwrap()).unwrap();
    meta[META_INPUT] = serde_json::json!("{\"width\": 1}");
    let err = ModelMetadata::from_safetensors(&with_metadata(&bytes, Some(meta))).unwrap_err();
    assert!(err.contains(META_INPUT), "{err}");
}

#[test]
fn a_training_run_writes_the_metadata_under_its_checksums_reproducibly() {
    let _serial = serial();
    let config = TrainConfig {
        model: ModelConfig::new().with_base_channels(4).with_blocks([1, 2, 1, 1]),
        mode: Mode::SelfSupervised,
        self_supervised: SelfSupervisedConfig {
            pose: PoseSource::Net,
            pose_base_channels: 4,
            ..Default::default()
        },
        steps: 2,
        batch_size: 1,
        width: 96,
        height: 64,
        checkpoint_every: 2,
        log_every: 1,
        ..Default::default()
    };
    let runs = [tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap()];
    for run in &runs {
        train(woodscape_fixture(), run.path(), &config, false, &Device::flex()).unwrap();
    }
    let checkpoint = intact_checkpoint(runs[0].path()).unwrap();
    assert!(checkpoint.verified, "the file with its metadata matches checksums.json");
    let bytes = checkpoint.file("model.safetensors").unwrap();
    let other = intact_checkpoint(runs[1].path()).unwrap();
    assert!(
        other.file("model.safetensors").unwrap() == bytes,
        "two identical runs, other bytes"
    );
    let meta = ModelMetadata::from_safetensors(bytes).unwrap().expect("svdist's keys");
    let (_, stored) = run_config(runs[0].path()).unwrap();
    assert_eq!(meta.model, stored.model, "the metadata is the run's model config");
    assert_eq!((meta.input.width, meta.input.height), (96, 64));
    // The pose network's file is not a distance network: no model config there.
    let pose = checkpoint.file("pose.safetensors").unwrap();
    assert!(!safetensors_metadata(pose).unwrap().contains_key(META_MODEL_CONFIG));
    // The network rebuilt from the metadata alone loads the checkpoint (checked against its sum).
    let mut net = meta.model.init(&Device::flex());
    load_weights(&mut net, &checkpoint.dir.join("model.safetensors")).unwrap();
}
