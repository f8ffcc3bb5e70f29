//! The input and output of a distance network for the PyTorch loader's parity check
//! (bench/torch/load_svdist.py): a network of the given config, initialised from `--seed` and
//! then every parameter and batch-norm statistic perturbed (so that gamma, beta, the running mean
//! and the running variance all differ and a mix-up of any two shows), saved as the trainer saves
//! it (`model.safetensors`, with its metadata), read back from that file into a network built
//! from the metadata alone, and run in inference on two images with the C_t (or the rays) of
//! WoodScape's front lens.
//!
//! Writes `DIR/model.safetensors` and `DIR/sample.safetensors` (`image` `[2, 3, h, w]`, `ct.0` …
//! `ct.4`, `distance` `[2, 1, h, w]` and, with a semantic decoder, `semantic`), all float32.
//! Run: `cargo run --release -p svdist-bench --bin torch_parity -- --out /tmp/parity`, then
//! `python3 bench/torch/load_svdist.py /tmp/parity`.

use std::path::PathBuf;

use anyhow::{Context, Result};
use burn::module::{ModuleMapper, Param};
use burn::prelude::*;
use burn::tensor::Distribution;
use clap::Parser;
use svdist_camera::{Camera, RadialPoly};
use svdist_trainer::camera_input::camera_channels;
use svdist_trainer::checkpoint::ModelMetadata;
use svdist_trainer::model::{CT_CHANNELS, CameraInput, ModelConfig};
use svdist_trainer::training::{TrainConfig, load_weights, model_safetensors};

#[derive(Parser)]
struct Args {
    /// Output folder.
    #[arg(long)]
    out: PathBuf,
    /// Network input, WxH (multiples of 32).
    #[arg(long, default_value = "128x96")]
    size: String,
    #[arg(long, default_value_t = 16)]
    base_channels: usize,
    /// Blocks per encoder stage, e.g. 1,1,1,1.
    #[arg(long, value_delimiter = ',', default_values_t = [2, 1, 1, 1])]
    blocks: Vec<usize>,
    /// none, ct, ct-paper or rays.
    #[arg(long, default_value = "ct")]
    camera_input: CameraInput,
    /// A semantic decoder too (without guidance: the PyTorch mirror has no pixel-adaptive
    /// convolutions).
    #[arg(long)]
    semantic: bool,
    #[arg(long, default_value_t = 0)]
    seed: u64,
}

/// Moves every float parameter by uniform noise of ±(0.3·its spread, or 0.1 for a constant
/// tensor such as a fresh gamma, beta, running mean or variance): deterministic (xorshift from
/// the seed), and keeps variances positive (1 ± 0.1).
struct Perturb {
    state: u64,
}

impl Perturb {
    fn next(&mut self) -> f32 {
        self.state ^= self.state << 13;
        self.state ^= self.state >> 7;
        self.state ^= self.state << 17;
        (self.state >> 40) as f32 / (1u64 << 24) as f32 * 2.0 - 1.0
    }
}

impl ModuleMapper for Perturb {
    fn map_float<const D: usize>(&mut self, param: Param<Tensor<D>>) -> Param<Tensor<D>> {
        param.map(|t| {
            let device = t.device();
            let shape = t.shape();
            let v: Vec<f32> = t.into_data().try_to_vec::<f32>().expect("float parameters");
            let (lo, hi) = v.iter().fold((f32::INFINITY, f32::NEG_INFINITY), |(lo, hi), &x| {
                (lo.min(x), hi.max(x))
            });
            let amplitude = if hi > lo { 0.3 * (hi - lo) / 2.0 } else { 0.1 };
            let out: Vec<f32> = v.iter().map(|&x| x + amplitude * self.next()).collect();
            Tensor::from_data(TensorData::new(out, shape), &device)
        })
    }
}

/// A safetensors file of float32 tensors, in the order given.
fn safetensors(tensors: &[(String, Vec<usize>, Vec<f32>)]) -> Vec<u8> {
    let mut header = serde_json::Map::new();
    let mut offset = 0usize;
    for (name, shape, data) in tensors {
        let end = offset + 4 * data.len();
        header.insert(
            name.clone(),
            serde_json::json!({"dtype": "F32", "shape": shape, "data_offsets": [offset, end]}),
        );
        offset = end;
    }
    let mut text = serde_json::to_vec(&header).expect("plain data");
    text.resize(text.len().div_ceil(8) * 8, b' ');
    let mut out = (text.len() as u64).to_le_bytes().to_vec();
    out.extend_from_slice(&text);
    for (_, _, data) in tensors {
        out.extend(data.iter().flat_map(|x| x.to_le_bytes()));
    }
    out
}

fn values<const D: usize>(t: Tensor<D>) -> Result<(Vec<usize>, Vec<f32>)> {
    let shape = t.dims().to_vec();
    let v = t
        .into_data()
        .try_to_vec::<f32>()
        .map_err(|e| anyhow::anyhow!("{e:?}"))?;
    Ok((shape, v))
}

fn main() -> Result<()> {
    let args = Args::parse();
    let (w, h) = args
        .size
        .split_once('x')
        .and_then(|(w, h)| Some((w.parse::<u32>().ok()?, h.parse::<u32>().ok()?)))
        .context("--size takes WxH")?;
    let blocks: [usize; 4] = args
        .blocks
        .clone()
        .try_into()
        .map_err(|_| anyhow::anyhow!("--blocks takes four numbers"))?;
    let model = ModelConfig::new()
        .with_base_channels(args.base_channels)
        .with_blocks(blocks)
        .with_camera_input(args.camera_input)
        .with_semantic_guidance(false);
    let model = ModelConfig {
        semantic: args.semantic,
        ..model
    };
    model.check().map_err(anyhow::Error::msg)?;
    let train = TrainConfig {
        model: model.clone(),
        width: w,
        height: h,
        ..Default::default()
    };
    train.validate()?;
    std::fs::create_dir_all(&args.out)?;

    let device = Device::flex();
    device.seed(args.seed);
    let net = model.init(&device).map(&mut Perturb {
        state: 0x9E37_79B9_7F4A_7C15 ^ args.seed,
    });
    let weights = args.out.join("model.safetensors");
    std::fs::write(&weights, model_safetensors(&net, &train, &weights)?)?;

    // What another tool sees: the network the file's metadata describes, loaded from the file.
    let bytes = std::fs::read(&weights)?;
    let meta = ModelMetadata::from_safetensors(&bytes)
        .map_err(anyhow::Error::msg)?
        .context("no svdist metadata in the file just written")?;
    let mut loaded = meta.model.init(&device);
    load_weights(&mut loaded, &weights)?;

    let batch = 2;
    let camera = Camera::new(RadialPoly::WOODSCAPE_FRONT)?.resized(w, h)?;
    let channels = camera_channels(&camera, model.camera_input)?;
    let (w, h) = (w as usize, h as usize);
    let image = Tensor::<4>::random([batch, 3, h, w], Distribution::Normal(0.0, 1.0), &device);
    let ct: [Tensor<4>; 5] = std::array::from_fn(|k| {
        let data: Vec<f32> = (0..batch).flat_map(|_| channels[k].clone()).collect();
        Tensor::from_data(TensorData::new(data, [batch, CT_CHANNELS, h >> k, w >> k]), &device)
    });
    let out = loaded.forward_all(image.clone(), ct.clone());

    let mut tensors = Vec::new();
    let (s, v) = values(image)?;
    tensors.push(("image".to_owned(), s, v));
    for (k, t) in ct.into_iter().enumerate() {
        let (s, v) = values(t)?;
        tensors.push((format!("ct.{k}"), s, v));
    }
    let (s, distance) = values(out.distance)?;
    let (lo, hi) = distance
        .iter()
        .fold((f32::INFINITY, f32::NEG_INFINITY), |(lo, hi), &x| {
            (lo.min(x), hi.max(x))
        });
    tensors.push(("distance".to_owned(), s, distance));
    if let Some(sem) = out.semantic {
        let (s, v) = values(sem)?;
        tensors.push(("semantic".to_owned(), s, v));
    }
    std::fs::write(args.out.join("sample.safetensors"), safetensors(&tensors))?;
    println!(
        "{}",
        serde_json::json!({
            "out": args.out,
            "model": model,
            "width": w, "height": h, "batch": batch,
            "params": loaded.num_params(),
            "distance_range_m": [lo, hi],
        })
    );
    Ok(())
}
