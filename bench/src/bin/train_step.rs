//! The trainer's supervised step on random data of the training shapes, timed as a whole and split
//! into forward (network + loss + the loss read back, as the training loop does), backward
//! (`loss.backward()` + `GradientsParams::from_grads`) and the Adam step; and `grid_sample_2d`
//! forward + backward (bilinear, zeros padding, align_corners false) on autodiff. Medians after a
//! warm-up, printed as JSON (and written with `--out`). With `--serve` it answers `step` / `grid`
//! lines on stdin instead, which is how `bench/torch/compare.py` interleaves it with the PyTorch
//! reference. Only the step is timed: the data are one random batch made once.
//! Run: `RAYON_NUM_THREADS=2 cargo run --release -p svdist-bench --bin train_step -- --steps 10`.

use std::path::PathBuf;
use std::time::{Duration, Instant};

use anyhow::{Context, Result, bail};
use burn::optim::{AdamConfig, GradientsParams, ModuleOptimizer};
use burn::prelude::*;
use burn::tensor::Distribution;
use burn::tensor::ops::{GridSampleOptions, GridSamplePaddingMode, InterpolateMode};
use clap::Parser;
use serde_json::json;
use svdist_camera::{Calibration, Pose};
use svdist_trainer::DeviceKind;
use svdist_trainer::camera_input::{CT_CHANNELS, CameraTensors, camera_channels};
use svdist_trainer::data::{Item, Source, batch};
use svdist_trainer::losses::supervised::log_l1;
use svdist_trainer::model::{DistanceNet, ModelConfig};
use svdist_trainer::runtime;
use svdist_trainer::self_supervised::{Mode, PoseSource, SelfSupervisedConfig, StepContext, Trainable, step_loss};

#[derive(Parser)]
struct Args {
    /// Measured training steps (after the warm-up).
    #[arg(long, default_value_t = 10)]
    steps: usize,
    #[arg(long, default_value_t = 2)]
    warmup: usize,
    #[arg(long, default_value_t = 4)]
    batch: usize,
    /// Network input, WxH (multiples of 32).
    #[arg(long, default_value = "256x192")]
    size: String,
    #[arg(long, default_value_t = 16)]
    base_channels: usize,
    /// Blocks per encoder stage, e.g. 1,1,1,1.
    #[arg(long, value_delimiter = ',', default_values_t = [1, 1, 1, 1])]
    blocks: Vec<usize>,
    /// Measured grid-sample forward+backward repetitions (0: skip).
    #[arg(long, default_value_t = 20)]
    grid_iters: usize,
    /// Skip the training step (grid sample only).
    #[arg(long)]
    no_step: bool,
    /// Measured self-supervised steps (0: skip): the trainer's own `step_loss` with the default
    /// objective and ground-truth poses, t − 1 and t + 1 of WoodScape's front lens.
    #[arg(long, default_value_t = 0)]
    ssl_steps: usize,
    /// After the warm-up, answer `step` / `grid` / `quit` lines on stdin with one JSON line each
    /// (bench/torch/compare.py interleaves single steps of burn and PyTorch this way).
    #[arg(long)]
    serve: bool,
    #[arg(long, value_enum, default_value = "cpu")]
    device: DeviceKind,
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Also write the JSON report here.
    #[arg(long)]
    out: Option<PathBuf>,
}

fn ms(d: Duration) -> f64 {
    d.as_secs_f64() * 1e3
}

fn median(v: &[f64]) -> f64 {
    let mut v = v.to_vec();
    v.sort_by(f64::total_cmp);
    match v.len() {
        0 => f64::NAN,
        n if n % 2 == 1 => v[n / 2],
        n => 0.5 * (v[n / 2 - 1] + v[n / 2]),
    }
}

fn sync(device: &Device) -> Result<()> {
    device.sync().map_err(|e| anyhow::anyhow!("device sync: {e:?}"))
}

fn scalar(t: Tensor<1>) -> Result<f32> {
    let v = t
        .into_data()
        .try_to_vec::<f32>()
        .map_err(|e| anyhow::anyhow!("{e:?}"))?;
    v.first().copied().context("an empty loss")
}

/// Process CPU time (user + system, all threads) in ms, from /proc/self/stat (Linux; USER_HZ is
/// 100 there); NaN elsewhere.
fn cpu_ms() -> f64 {
    let Ok(stat) = std::fs::read_to_string("/proc/self/stat") else {
        return f64::NAN;
    };
    // Fields after the parenthesised command name: state is field 3, utime 14, stime 15.
    let rest = stat.rsplit_once(')').map_or("", |(_, r)| r);
    let f: Vec<&str> = rest.split_whitespace().collect();
    let ticks = |i: usize| f.get(i - 3).and_then(|x| x.parse::<f64>().ok()).unwrap_or(f64::NAN);
    (ticks(14) + ticks(15)) * 10.0
}

/// One timed training step of `module`: forward (`loss`, read back as the training loop does),
/// backward (`loss.backward()` and `GradientsParams::from_grads`), the Adam step; on rayon's
/// workers, as `training::train` runs its steps.
fn timed_step<M: burn::module::Module>(
    device: &Device,
    optimizer: &mut ModuleOptimizer,
    module: M,
    loss: impl FnOnce(&M) -> Result<Tensor<1>> + Send,
) -> Result<(M, Step)> {
    runtime::on_workers(|| timed_step_here(device, optimizer, module, loss))
}

fn timed_step_here<M: burn::module::Module>(
    device: &Device,
    optimizer: &mut ModuleOptimizer,
    module: M,
    loss: impl FnOnce(&M) -> Result<Tensor<1>>,
) -> Result<(M, Step)> {
    sync(device)?;
    let (c0, t0) = (cpu_ms(), Instant::now());
    let loss = loss(&module)?;
    let value = scalar(loss.clone())?;
    let t1 = Instant::now();
    let grads = GradientsParams::from_grads(loss.backward(), &module);
    sync(device)?;
    let t2 = Instant::now();
    let module = optimizer.step(4e-4, module, grads);
    sync(device)?;
    let (c3, t3) = (cpu_ms(), Instant::now());
    if !value.is_finite() {
        bail!("the loss became {value}");
    }
    let step = Step {
        forward: ms(t1 - t0),
        backward: ms(t2 - t1),
        optimizer: ms(t3 - t2),
        total: ms(t3 - t0),
        cpu: c3 - c0,
        loss: value,
    };
    Ok((module, step))
}

/// One training step's times, ms.
struct Step {
    forward: f64,
    backward: f64,
    optimizer: f64,
    total: f64,
    cpu: f64,
    loss: f32,
}

/// The supervised step of `svdist_trainer::training::train` on a fixed random batch, and a
/// grid-sample forward + backward, ready to be timed one at a time.
struct Bench {
    device: Device,
    model: Option<DistanceNet>,
    optimizer: ModuleOptimizer,
    params: usize,
    image: Tensor<4>,
    ct: CameraTensors,
    distance: Tensor<4>,
    valid: Tensor<4>,
    grid_image: Tensor<4>,
    grid: Tensor<4>,
    /// Built when `--serve` or `--ssl-steps` asks for it.
    ssl: Option<SelfSupervised>,
}

/// The self-supervised step of `svdist_trainer::training::train` (`--mode self-supervised
/// --pose gt`, the default objective) on fixed random items: every item is WoodScape's front lens
/// at the network size, with random images at t − 1, t and t + 1 and a 0.5 m forward motion with
/// a small turn between frames.
struct SelfSupervised {
    trainable: Option<Trainable>,
    optimizer: ModuleOptimizer,
    items: Vec<Item>,
    lens: svdist_camera::Camera,
    config: SelfSupervisedConfig,
    step: usize,
}

/// WoodScape's front camera (the calibration fixture the trainer's tests use), resized.
fn front_lens((w, h): (usize, usize)) -> Result<svdist_camera::Camera> {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../datasets/tests/fixtures/woodscape/calibration_data/calibration/00000_FV.json"
    );
    let calibration = Calibration::load(path).with_context(|| format!("reading {path}"))?;
    Ok(calibration.camera.resized(w as u32, h as u32)?)
}

/// The self-supervised step's lens, for the PyTorch reference of the same step.
fn lens_json(camera: &svdist_camera::Camera) -> Result<serde_json::Value> {
    let svdist_camera::Intrinsics::RadialPoly(m) = camera.intrinsics() else {
        bail!("the bench lens is not WoodScape's polynomial model");
    };
    let a = camera.affine();
    Ok(
        json!({"k": [m.k1, m.k2, m.k3, m.k4], "fx": a.fx, "fy": a.fy, "cx": a.cx, "cy": a.cy,
              "theta_max": camera.theta_max(), "width": camera.size().0, "height": camera.size().1}),
    )
}

impl SelfSupervised {
    fn new(model: &ModelConfig, b: usize, size: (usize, usize), device: &Device) -> Result<SelfSupervised> {
        let lens = front_lens(size)?;
        let ct = camera_channels(&lens, model.input())?;
        // Fixed random images, normalised like the data (mean 0, spread 1).
        let random = || -> Result<Vec<f32>> {
            Tensor::<4>::random([1, 3, size.1, size.0], Distribution::Normal(0.0, 1.0), device)
                .into_data()
                .try_to_vec::<f32>()
                .map_err(|e| anyhow::anyhow!("{e:?}"))
        };
        let motion = |sign: f64| {
            Pose::new(
                glam::DQuat::from_rotation_y(sign * 0.02),
                glam::DVec3::new(0.0, 0.0, -sign * 0.5),
            )
        };
        let items = (0..b)
            .map(|i| {
                Ok(Item {
                    name: format!("bench_{i}"),
                    camera: svdist_camera::CameraName::FV,
                    lens_set: None,
                    image: random()?,
                    ct: ct.clone(),
                    distance: vec![0.0; size.0 * size.1],
                    valid: vec![false; size.0 * size.1],
                    lens,
                    semantics: None,
                    ego_mask: None,
                    previous: Some(Source {
                        image: random()?,
                        camera_to_source: Some(motion(-1.0)),
                        travelled: 0.5,
                    }),
                    next: Some(Source {
                        image: random()?,
                        camera_to_source: Some(motion(1.0)),
                        travelled: 0.5,
                    }),
                })
            })
            .collect::<Result<Vec<_>>>()?;
        let config = SelfSupervisedConfig {
            pose: PoseSource::Gt,
            ..Default::default()
        };
        Ok(SelfSupervised {
            trainable: Some(Trainable::new(model, Mode::SelfSupervised, &config, device)),
            optimizer: AdamConfig::new().init(),
            items,
            lens,
            config,
            step: 0,
        })
    }

    /// Forward (network, view synthesis of both sources, the losses, the loss read back),
    /// backward, Adam step. The batch is stacked from the items before the clock starts.
    fn step(&mut self, device: &Device) -> Result<Step> {
        let trainable = self.trainable.take().context("no model")?;
        let refs: Vec<&Item> = self.items.iter().collect();
        let stacked = batch(&refs, device);
        self.step += 1;
        let cx = StepContext {
            mode: Mode::SelfSupervised,
            ss: &self.config,
            seed: 0,
            step: self.step,
        };
        let (trainable, step) = timed_step(device, &mut self.optimizer, trainable, |t| {
            Ok(step_loss(t, &refs, stacked, &cx, device)?.total)
        })?;
        self.trainable = Some(trainable);
        Ok(step)
    }
}

impl Bench {
    fn new(args: &Args, (w, h): (usize, usize), device: &Device) -> Result<Bench> {
        let blocks: [usize; 4] = args
            .blocks
            .clone()
            .try_into()
            .map_err(|_| anyhow::anyhow!("--blocks takes four numbers"))?;
        let config = ModelConfig::new()
            .with_base_channels(args.base_channels)
            .with_blocks(blocks);
        config.check().map_err(anyhow::Error::msg)?;
        device.seed(args.seed);
        let model = config.init(device);
        let b = args.batch;
        let uniform =
            |shape: [usize; 4], lo: f64, hi: f64| Tensor::<4>::random(shape, Distribution::Uniform(lo, hi), device);
        Ok(Bench {
            device: device.clone(),
            params: model.num_params(),
            model: Some(model),
            optimizer: AdamConfig::new().init(),
            image: Tensor::random([b, 3, h, w], Distribution::Normal(0.0, 1.0), device),
            ct: std::array::from_fn(|k| uniform([b, CT_CHANNELS, h >> k, w >> k], -1.0, 1.0)),
            distance: uniform([b, 1, h, w], 0.5, 40.0),
            valid: uniform([b, 1, h, w], 0.0, 1.0).lower_elem(0.9).float(),
            grid_image: uniform([b, 3, h, w], 0.0, 1.0),
            // Some samples land outside [-1, 1], where zeros padding applies.
            grid: uniform([b, h, w, 2], -1.1, 1.1),
            // Last: its images must not shift the random draws of the supervised batch above.
            ssl: (args.serve || args.ssl_steps > 0)
                .then(|| SelfSupervised::new(&config, b, (w, h), device))
                .transpose()?,
        })
    }

    /// Forward (network, loss, the loss read back as the training loop does), backward
    /// (`loss.backward()` and `GradientsParams::from_grads`), Adam step.
    fn step(&mut self) -> Result<Step> {
        let model = self.model.take().context("no model")?;
        let (model, step) = timed_step(&self.device, &mut self.optimizer, model, |m| {
            let pred = m.forward(self.image.clone(), self.ct.clone());
            Ok(log_l1(pred, self.distance.clone(), self.valid.clone()))
        })?;
        self.model = Some(model);
        Ok(step)
    }

    /// `grid_sample_2d` forward + backward on `[b, 3, h, w]` sampled at a `[b, h, w, 2]` grid that
    /// requires grad (as view synthesis's grid does, through the predicted distance); the image
    /// does not (it is data). Returns (wall ms, CPU ms).
    fn grid_sample(&self) -> Result<(f64, f64)> {
        runtime::on_workers(|| self.grid_sample_here())
    }

    fn grid_sample_here(&self) -> Result<(f64, f64)> {
        let options = GridSampleOptions::new(InterpolateMode::Bilinear)
            .with_padding_mode(GridSamplePaddingMode::Zeros)
            .with_align_corners(false);
        let grid = self.grid.clone().require_grad();
        sync(&self.device)?;
        let (c0, t0) = (cpu_ms(), Instant::now());
        let out = self.grid_image.clone().grid_sample_2d(grid.clone(), options);
        let grads = out.sum().backward();
        let g = grid.grad(&grads).context("the grid has no gradient")?;
        // Read one value back, so that lazy backends have finished.
        let _ = g.slice([0..1, 0..1, 0..1, 0..1]).into_data();
        Ok((ms(t0.elapsed()), cpu_ms() - c0))
    }
}

fn step_json(s: &Step) -> serde_json::Value {
    json!({"step_ms": s.total, "forward_ms": s.forward, "backward_ms": s.backward, "optimizer_ms": s.optimizer,
           "cpu_ms": s.cpu, "loss": s.loss})
}

/// `--serve`: one line of JSON per command read from stdin (`step`, `grid`, `quit`), so that a
/// driver can interleave single steps with another framework's.
fn serve(bench: &mut Bench, header: serde_json::Value) -> Result<()> {
    use std::io::{BufRead, Write};
    let mut out = std::io::stdout().lock();
    writeln!(out, "{}", serde_json::to_string(&header)?)?;
    out.flush()?;
    for line in std::io::stdin().lock().lines() {
        let reply = match line?.trim() {
            "step" => step_json(&bench.step()?),
            "ssl" => match bench.ssl.as_mut() {
                Some(ssl) => step_json(&ssl.step(&bench.device)?),
                None => json!({"error": "no self-supervised step was set up"}),
            },
            "grid" => {
                let (wall, cpu) = bench.grid_sample()?;
                json!({"grid_sample_ms": wall, "cpu_ms": cpu})
            }
            "quit" | "" => break,
            other => json!({"error": format!("unknown command `{other}`")}),
        };
        writeln!(out, "{}", serde_json::to_string(&reply)?)?;
        out.flush()?;
    }
    Ok(())
}

fn main() -> Result<()> {
    let args = Args::parse();
    runtime::retain_freed_memory();
    let (w, h) = args.size.split_once('x').context("--size must be WxH")?;
    let size: (usize, usize) = (w.parse()?, h.parse()?);
    let device = args.device.device().autodiff();
    let threads = std::env::var("RAYON_NUM_THREADS").ok();

    let mut report = json!({
        "framework": "burn 0.22.1",
        "device": format!("{:?}", args.device),
        "rayon_threads": rayon::current_num_threads(),
        "RAYON_NUM_THREADS": threads,
        "batch": args.batch,
        "width": size.0,
        "height": size.1,
        "base_channels": args.base_channels,
        "blocks": args.blocks,
    });
    let mut bench = Bench::new(&args, size, &device)?;
    report["params"] = json!(bench.params);
    if let Some(ssl) = &bench.ssl {
        report["lens"] = lens_json(&ssl.lens)?;
    }
    report["warmup"] = json!(args.warmup);
    let steps = if args.no_step { 0 } else { args.warmup };
    for _ in 0..steps {
        bench.step()?;
    }
    for _ in 0..2.min(args.grid_iters) {
        bench.grid_sample()?;
    }
    if let Some(ssl) = bench.ssl.as_mut() {
        for _ in 0..args.warmup {
            ssl.step(&device)?;
        }
    }
    if args.serve {
        return serve(&mut bench, report);
    }
    if !args.no_step {
        let t: Vec<Step> = (0..args.steps).map(|_| bench.step()).collect::<Result<_>>()?;
        let col = |f: fn(&Step) -> f64| t.iter().map(f).collect::<Vec<f64>>();
        report["steps"] = json!(args.steps);
        report["step_ms"] = json!(median(&col(|s| s.total)));
        report["forward_ms"] = json!(median(&col(|s| s.forward)));
        report["backward_ms"] = json!(median(&col(|s| s.backward)));
        report["optimizer_ms"] = json!(median(&col(|s| s.optimizer)));
        report["cpu_ms"] = json!(median(&col(|s| s.cpu)));
        report["step_ms_all"] = json!(col(|s| s.total));
        report["loss_first_last"] = json!([t.first().map(|s| s.loss), t.last().map(|s| s.loss)]);
    }
    if let Some(ssl) = bench.ssl.as_mut().filter(|_| args.ssl_steps > 0) {
        let t: Vec<Step> = (0..args.ssl_steps).map(|_| ssl.step(&device)).collect::<Result<_>>()?;
        let col = |f: fn(&Step) -> f64| t.iter().map(f).collect::<Vec<f64>>();
        report["ssl_steps"] = json!(args.ssl_steps);
        report["ssl_step_ms"] = json!(median(&col(|s| s.total)));
        report["ssl_forward_ms"] = json!(median(&col(|s| s.forward)));
        report["ssl_backward_ms"] = json!(median(&col(|s| s.backward)));
        report["ssl_optimizer_ms"] = json!(median(&col(|s| s.optimizer)));
        report["ssl_loss_first_last"] = json!([t.first().map(|s| s.loss), t.last().map(|s| s.loss)]);
    }
    if args.grid_iters > 0 {
        let g: Vec<f64> = (0..args.grid_iters)
            .map(|_| bench.grid_sample().map(|(wall, _)| wall))
            .collect::<Result<_>>()?;
        report["grid_sample_ms"] = json!(median(&g));
        report["grid_sample_ms_all"] = json!(g);
    }
    let text = serde_json::to_string_pretty(&report)?;
    println!("{text}");
    if let Some(out) = &args.out {
        if let Some(dir) = out.parent() {
            std::fs::create_dir_all(dir)?;
        }
        std::fs::write(out, text + "\n").with_context(|| format!("writing {}", out.display()))?;
    }
    Ok(())
}
