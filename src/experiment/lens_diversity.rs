//! `svdist experiment lens-diversity`: does telling the network its camera let it generalise to
//! lenses it never saw, and does that grow with the number of lenses it trains on?
//!
//! Lens space is partitioned (`svdist_camera::LensSpace`): a training region, an interpolation
//! band inside it that training never draws from, and an extrapolation shell outside it. The
//! sweep trains on N distinct lenses of the training region (each N a dataset on disk, the
//! same scenes for every N, the lenses of a smaller N a subset of a larger one's) and online (a
//! fresh lens for every image), × camera input (none, ct, ct-paper, rays) × seeds. For each (N, seed) every
//! camera input gets the same steps, data order and initial weights. Every run is evaluated on
//! three fixed test sets that share their scenes and instants and differ in their lenses only:
//! fresh lenses of the training region ("seen" region), of the interpolation band, and of the
//! extrapolation shell. The report gives the mean and 95 % interval over seeds and the paired
//! differences against `none`. Everything is resumable: datasets, runs and evaluations that are
//! complete on disk are kept.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context, Result, bail};
use burn::prelude::Device;
use indicatif::{MultiProgress, ProgressBar, ProgressStyle};
use serde::{Deserialize, Serialize};
use svdist_camera::{CameraName, LensRegion, write_atomic};
use svdist_datasets::online::{OnlineConfig, OnlineSource};
use svdist_datasets::{
    Dataset, Filter, GenerateConfig, GenerateOptions, Overrides, Preset, SampleSource, Split, generate,
};
use svdist_trainer::data::{ItemOptions, load_items_with, unnormalise};
use svdist_trainer::eval::{EvalReport, evaluate_filter, load_model, predict_items};
use svdist_trainer::metrics::DistanceMetrics;
use svdist_trainer::model::{CameraInput, ModelConfig};
use svdist_trainer::training::{TrainConfig, disk_source, latest_checkpoint, run_config, train_from};

use super::chart::{Panel, Series, line_chart};
use super::stats::{Interval, mean_interval, paired_difference};

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DiversityPreset {
    /// Seconds: for the test suite.
    Tiny,
    /// Fits two CPU cores in about an hour (measured in docs/RESULTS.md).
    Cpu,
    /// For a GPU machine: larger network and images, more steps and seeds.
    Full,
}

/// Everything the sweep runs with.
#[derive(Clone, Debug, Serialize)]
pub struct DiversitySettings {
    /// Distinct training lenses: a number (a dataset on disk), or None for online.
    pub lenses: Vec<Option<usize>>,
    pub inputs: Vec<CameraInput>,
    pub seeds: usize,
    pub train: TrainConfig,
    /// The world the scenes come from (its textures, scene configs, mounts).
    #[serde(skip)]
    pub world: Preset,
    /// Each fixed-N training set: these sequences (the same scenes for every N) × frames.
    pub train_sequences: usize,
    pub train_frames: usize,
    /// Each test set: lenses (a multiple of 4, so every pose has as many), sequences, frames.
    pub test_lenses: usize,
    pub test_sequences: usize,
    pub test_frames: usize,
    /// The online source's scene pool and its renewal.
    pub pool: usize,
    pub renew_every: usize,
}

impl DiversityPreset {
    pub fn settings(self) -> DiversitySettings {
        match self {
            DiversityPreset::Tiny => DiversitySettings {
                lenses: vec![Some(4), None],
                inputs: CameraInput::ALL.to_vec(),
                seeds: 2,
                train: TrainConfig {
                    model: ModelConfig::new().with_base_channels(4),
                    steps: 3,
                    batch_size: 2,
                    width: 64,
                    height: 64,
                    checkpoint_every: 3,
                    log_every: 1,
                    ..Default::default()
                },
                world: Preset::Tiny,
                train_sequences: 1,
                train_frames: 3,
                test_lenses: 4,
                test_sequences: 1,
                test_frames: 2,
                pool: 2,
                renew_every: 2,
            },
            DiversityPreset::Cpu => DiversitySettings {
                lenses: vec![Some(4), Some(16), Some(64), None],
                inputs: CameraInput::ALL.to_vec(),
                seeds: 3,
                train: TrainConfig {
                    model: ModelConfig::new().with_base_channels(16),
                    steps: 400,
                    batch_size: 8,
                    width: 128,
                    height: 96,
                    checkpoint_every: 100,
                    log_every: 20,
                    ..Default::default()
                },
                world: Preset::Tiny,
                train_sequences: 16,
                train_frames: 9,
                test_lenses: 12,
                test_sequences: 12,
                test_frames: 3,
                pool: 16,
                renew_every: 400,
            },
            DiversityPreset::Full => DiversitySettings {
                lenses: vec![Some(4), Some(16), Some(64), Some(256), None],
                inputs: CameraInput::ALL.to_vec(),
                seeds: 5,
                train: super::full_training(),
                world: Preset::Default,
                train_sequences: 64,
                train_frames: 21,
                test_lenses: 32,
                test_sequences: 32,
                test_frames: 5,
                pool: 32,
                renew_every: 500,
            },
        }
    }
}

/// The test sets, in report order: (name, region).
const TEST_SETS: [(&str, LensRegion); 3] = [
    ("seen region", LensRegion::Train),
    ("interpolation", LensRegion::Interpolation),
    ("extrapolation", LensRegion::Extrapolation),
];

/// The seed of the fixed-N training sets and of the test sets: different seeds, so different
/// scenes; one seed for all three test sets, so the same scenes and instants.
const TRAIN_DATA_SEED: u64 = 0;
const TEST_DATA_SEED: u64 = 1;

fn lens_tag(n: Option<usize>) -> String {
    match n {
        Some(n) => format!("N{n:03}"),
        None => "online".into(),
    }
}

fn lens_label(n: Option<usize>) -> String {
    match n {
        Some(n) => n.to_string(),
        None => "online".into(),
    }
}

/// A dataset config of the sweep: the world's preset at the network's size, all sequences in
/// the train split, the lens sets drawn from `region`.
fn data_config(
    s: &DiversitySettings,
    region: LensRegion,
    count: usize,
    sequences: usize,
    frames: usize,
    seed: u64,
) -> Result<GenerateConfig> {
    let overrides = Overrides {
        seed: Some(seed),
        sequences: Some(sequences as i64),
        frames: Some(frames as i64),
        resolution: Some(format!("{}x{}", s.train.width, s.train.height)),
        ..Default::default()
    };
    let mut config = GenerateConfig::load(s.world, None, &overrides)?;
    config.lenses.count = count;
    config.lenses.region = Some(region);
    config.splits.held_out_per_pose = 0;
    config.splits.val_fraction = 0.0;
    config.splits.test_unseen_fraction = 0.0;
    config.validate()?;
    Ok(config)
}

/// The online stream's world: the fixed-N sets' config (scenes, mounts, drive span, lens space).
fn online_config(s: &DiversitySettings, train: &TrainConfig) -> Result<OnlineConfig> {
    let world = data_config(
        s,
        LensRegion::Train,
        4,
        s.train_sequences,
        s.train_frames,
        TRAIN_DATA_SEED,
    )?;
    let mut config = OnlineConfig::new(world, train.width, train.height, train.seed);
    config.pool = s.pool;
    config.renew_every = s.renew_every;
    Ok(config)
}

/// One run's evaluation on each test set, as stored beside it.
#[derive(Clone, Debug, Serialize, Deserialize)]
struct RunResult {
    lenses: Option<usize>,
    input: CameraInput,
    seed: u64,
    train_seconds: f64,
    /// Per test set (TEST_SETS order).
    reports: Vec<EvalReport>,
}

pub struct DiversityReport {
    pub markdown: String,
    pub report_path: PathBuf,
    pub seconds: f64,
}

pub fn run_lens_diversity(out: &Path, settings: &DiversitySettings, device: &Device) -> Result<DiversityReport> {
    let started = Instant::now();
    let s = settings;
    if s.lenses.is_empty() || s.inputs.is_empty() || s.seeds == 0 {
        bail!("the sweep needs at least one lens count, one camera input and one seed");
    }
    if s.lenses.iter().flatten().any(|&n| n == 0 || !n.is_multiple_of(4))
        || s.test_lenses == 0
        || !s.test_lenses.is_multiple_of(4)
    {
        bail!("lens counts must be positive multiples of 4 (each pose has as many)");
    }
    s.train.validate()?;
    // Validate every config before anything is written.
    let tests: Vec<(PathBuf, GenerateConfig)> = TEST_SETS
        .iter()
        .map(|(_, region)| {
            let config = data_config(
                s,
                *region,
                s.test_lenses,
                s.test_sequences,
                s.test_frames,
                TEST_DATA_SEED,
            )?;
            Ok((out.join("data").join(format!("test-{}", region.as_str())), config))
        })
        .collect::<Result<_>>()?;
    let trains: Vec<(PathBuf, GenerateConfig)> = s
        .lenses
        .iter()
        .flatten()
        .map(|&n| {
            let config = data_config(
                s,
                LensRegion::Train,
                n,
                s.train_sequences,
                s.train_frames,
                TRAIN_DATA_SEED,
            )?;
            Ok((out.join("data").join(format!("train-{}", lens_tag(Some(n)))), config))
        })
        .collect::<Result<_>>()?;
    online_config(s, &s.train)?.validate()?;
    // A folder of something else is never written into: only a new one, or an earlier sweep's.
    let foreign = std::fs::read_dir(out).is_ok_and(|mut d| d.next().is_some()) && !out.join("settings.json").exists();
    if foreign {
        bail!(
            "{}: not empty and not a lens-diversity sweep (no settings.json); choose another --out",
            out.display()
        );
    }
    std::fs::create_dir_all(out).with_context(|| format!("{}: cannot create the folder", out.display()))?;
    write_atomic(
        &out.join("settings.json"),
        &serde_json::to_vec_pretty(s).expect("plain data"),
    )
    .with_context(|| format!("{}: writing settings.json", out.display()))?;

    let bars = MultiProgress::new();
    let total = (tests.len() + trains.len() + s.lenses.len() * s.seeds * s.inputs.len()) as u64;
    let overall = bars.add(ProgressBar::new(total));
    overall.set_style(
        ProgressStyle::with_template(
            "{bar:30} {pos}/{len} datasets and runs  {msg}  [{elapsed_precise} < {eta_precise}]",
        )
        .expect("a valid template"),
    );
    for (path, config) in tests.iter().chain(&trains) {
        overall.set_message(format!("rendering {}", path.display()));
        let report = generate(config, &GenerateOptions::new(path))?;
        if report.rendered > 0 && bars.is_hidden() {
            eprintln!(
                "{}: {} frames rendered in {:.1} s",
                path.display(),
                report.rendered,
                report.elapsed.as_secs_f64()
            );
        }
        overall.inc(1);
    }

    let mut results = Vec::new();
    for &n in &s.lenses {
        for seed in 0..s.seeds as u64 {
            for &input in &s.inputs {
                let label = format!("N = {}, seed {seed}, {input}", lens_label(n));
                overall.set_message(label.clone());
                let run = out
                    .join("runs")
                    .join(lens_tag(n))
                    .join(format!("seed{seed}"))
                    .join(input.as_str());
                let result = run_one(s, &trains, &tests, n, seed, input, &run, device, &bars)
                    .with_context(|| format!("{label} ({})", run.display()))?;
                let line = format!(
                    "{label}: Abs Rel {}",
                    result
                        .reports
                        .iter()
                        .zip(TEST_SETS)
                        .map(|(r, (name, _))| format!("{name} {:.3}", r.overall.abs_rel))
                        .collect::<Vec<_>>()
                        .join(", ")
                );
                // Without a terminal (a log file) the bars are hidden; the lines still go out.
                if bars.is_hidden() {
                    eprintln!("{line}");
                } else {
                    bars.println(line)?;
                }
                results.push(result);
                overall.inc(1);
            }
        }
    }
    overall.finish_and_clear();

    let seconds = started.elapsed().as_secs_f64();
    let json = serde_json::to_vec_pretty(&results).expect("plain data");
    write_atomic(&out.join("results.json"), &json).context("writing results.json")?;
    let markdown = report(s, &results, seconds);
    let report_path = out.join("report.md");
    write_atomic(&report_path, markdown.as_bytes()).context("writing report.md")?;
    chart(s, &results, &out.join("chart.png"))?;
    samples(s, &tests, out, &out.join("samples.png"), device)?;
    Ok(DiversityReport {
        markdown,
        report_path,
        seconds,
    })
}

/// Trains one (N, seed, input) where it is not complete, and evaluates it on every test set
/// where its evaluation is not on disk.
#[allow(clippy::too_many_arguments)]
fn run_one(
    s: &DiversitySettings,
    trains: &[(PathBuf, GenerateConfig)],
    tests: &[(PathBuf, GenerateConfig)],
    n: Option<usize>,
    seed: u64,
    input: CameraInput,
    run: &Path,
    device: &Device,
    bars: &MultiProgress,
) -> Result<RunResult> {
    let result_path = run.join("lens-diversity.json");
    // Every input of an (N, seed) must follow the same schedule, which depends on the steps: a
    // run begun with other steps is not resumed into this sweep.
    if run.join("config.json").exists() {
        let (_, stored) = run_config(run)?;
        if stored.steps != s.train.steps {
            bail!(
                "{} was trained for {} steps, this sweep asks for {}; use another --out, or the same --steps",
                run.display(),
                stored.steps,
                s.train.steps
            );
        }
    }
    if let Ok(bytes) = std::fs::read(&result_path)
        && let Ok(done) = serde_json::from_slice::<RunResult>(&bytes)
        && latest_checkpoint(run).is_ok_and(|(step, _)| step >= s.train.steps)
    {
        return Ok(done);
    }
    let mut config = s.train.clone();
    config.seed = seed;
    config.model = config.model.with_camera_input(input);
    let done = latest_checkpoint(run).is_ok_and(|(step, _)| step >= config.steps);
    let mut train_seconds = 0.0;
    if !done {
        let resume = run.join("latest.json").exists();
        let summary = match n {
            Some(n) => {
                let data = &trains
                    .iter()
                    .find(|(_, c)| c.lenses.count == n)
                    .expect("a dataset per lens count")
                    .0;
                let open = |c: &TrainConfig| Ok(Box::new(disk_source(data, c)?) as Box<dyn SampleSource>);
                train_from(run, &config, resume, device, data, open, bars)?
            }
            None => {
                let online = online_config(s, &config)?;
                let open = move |c: &TrainConfig| {
                    let mut online = online;
                    online.seed = c.seed;
                    let source = OnlineSource::new(online)?;
                    Ok(Box::new(source) as Box<dyn SampleSource>)
                };
                train_from(run, &config, resume, device, Path::new(""), open, bars)?
            }
        };
        train_seconds = summary.seconds;
    }
    let all = Filter {
        splits: vec![Split::Train],
        ..Default::default()
    };
    let reports = tests
        .iter()
        .zip(TEST_SETS)
        .map(|((data, _), (name, _))| Ok(evaluate_filter(run, data, &all, name, false, device)?))
        .collect::<Result<Vec<_>>>()?;
    let result = RunResult {
        lenses: n,
        input,
        seed,
        train_seconds,
        reports,
    };
    write_atomic(&result_path, &serde_json::to_vec_pretty(&result).expect("plain data"))
        .with_context(|| format!("writing {}", result_path.display()))?;
    Ok(result)
}

/// The values of one metric by seed, for (N, input, test set, camera).
fn by_seed(
    results: &[RunResult],
    n: Option<usize>,
    input: CameraInput,
    set: usize,
    camera: Option<&str>,
    metric: Metric,
) -> BTreeMap<u64, f64> {
    results
        .iter()
        .filter(|r| r.lenses == n && r.input == input)
        .map(|r| {
            let report = &r.reports[set];
            let v = match camera {
                None => metric(&report.overall),
                Some(c) => report.per_camera.get(c).map_or(f64::NAN, metric),
            };
            (r.seed, v)
        })
        .collect()
}

/// Abs Rel of `input` minus that of `none`, paired by seed (the seeds both have).
fn paired_abs_rel(results: &[RunResult], n: Option<usize>, input: CameraInput, set: usize) -> Interval {
    let a = by_seed(results, n, input, set, None, |m| m.abs_rel);
    let b = by_seed(results, n, CameraInput::None, set, None, |m| m.abs_rel);
    let (x, y): (Vec<f64>, Vec<f64>) = a.iter().filter_map(|(s, v)| Some((*v, *b.get(s)?))).unzip();
    paired_difference(&x, &y)
}

/// Reads one metric of a result.
type Metric = fn(&DistanceMetrics) -> f64;

const METRICS: [(&str, Metric); 7] = [
    ("Abs Rel ↓", |m| m.abs_rel),
    ("Sq Rel ↓", |m| m.sq_rel),
    ("RMSE ↓", |m| m.rmse),
    ("RMSE log ↓", |m| m.rmse_log),
    ("δ<1.25 ↑", |m| m.a1),
    ("δ<1.25² ↑", |m| m.a2),
    ("δ<1.25³ ↑", |m| m.a3),
];

fn marked(i: Interval) -> String {
    let star = if i.excludes_zero() { " *" } else { "" };
    format!("{}{star}", i.display(3))
}

fn report(s: &DiversitySettings, results: &[RunResult], seconds: f64) -> String {
    let t = &s.train;
    let space = svdist_camera::LensSpace::default();
    let trained: f64 = results.iter().map(|r| r.train_seconds).sum();
    let mut md = format!(
        "# Lens diversity: camera input × number of training lenses\n\n\
         Supervised on exact distance; {} seeds; {} steps of batch {} at {}×{}; model base_channels {}, blocks {:?}. \
         Training lenses: N distinct lenses of the training region (a dataset of {} sequences × {} frames, the \
         same scenes for every N) or online (a fresh lens for every image, {} scenes renewed every {} steps). \
         Lens space: focal scale ±{} and each of k2, k3, k4 ±{} around WoodScape's front lens; with r the \
         largest of these offsets relative to its range, training draws r ≤ 1 outside the interpolation band \
         r ∈ [{}, {}]; extrapolation lenses have r ∈ [{}, {}]. Test sets: {} lenses each (all four poses), \
         {} sequences × {} frames of scenes that no training set uses, the same scenes and instants for all \
         three. Distances capped at 40 m, the own car's body left out.\n\n\
         Mean ± half-width of the 95 % confidence interval over seeds (Student's t, n − 1 degrees of freedom). \
         Differences are paired by seed (same data order and initial weights); * marks an interval that \
         excludes 0. This invocation took {:.0} s; the training it ran took {:.0} s (runs complete on disk are \
         evaluated, not trained again).\n",
        s.seeds,
        t.steps,
        t.batch_size,
        t.width,
        t.height,
        t.model.base_channels,
        t.model.blocks,
        s.train_sequences,
        s.train_frames,
        s.pool,
        s.renew_every,
        space.focal_scale,
        space.shape_scale,
        space.interpolation[0],
        space.interpolation[1],
        space.extrapolation[0],
        space.extrapolation[1],
        s.test_lenses,
        s.test_sequences,
        s.test_frames,
        seconds,
        trained
    );
    let none_in = s.inputs.contains(&CameraInput::None);
    for (k, (set, _)) in TEST_SETS.iter().enumerate() {
        md.push_str(&format!("\n## Abs Rel on the {set} test set\n\n| N |"));
        for input in &s.inputs {
            md.push_str(&format!(" {input} |"));
        }
        let others: Vec<CameraInput> = s.inputs.iter().copied().filter(|&i| i != CameraInput::None).collect();
        if none_in {
            for input in &others {
                md.push_str(&format!(" {input} − none |"));
            }
        }
        md.push('\n');
        md.push_str(&"|---".repeat(1 + s.inputs.len() + if none_in { others.len() } else { 0 }));
        md.push_str("|\n");
        for &n in &s.lenses {
            md.push_str(&format!("| {} |", lens_label(n)));
            for &input in &s.inputs {
                let v = by_seed(results, n, input, k, None, |m| m.abs_rel)
                    .into_values()
                    .collect::<Vec<_>>();
                md.push_str(&format!(" {} |", mean_interval(&v).display(3)));
            }
            if none_in {
                for &input in &others {
                    md.push_str(&format!(" {} |", marked(paired_abs_rel(results, n, input, k))));
                }
            }
            md.push('\n');
        }
    }
    md.push_str("\n## All seven metrics, over all cameras\n\n| test set | N | input |");
    for (name, _) in METRICS {
        md.push_str(&format!(" {name} |"));
    }
    md.push('\n');
    md.push_str(&"|---".repeat(3 + METRICS.len()));
    md.push_str("|\n");
    for (k, (set, _)) in TEST_SETS.iter().enumerate() {
        for &n in &s.lenses {
            for &input in &s.inputs {
                md.push_str(&format!("| {set} | {} | {input} |", lens_label(n)));
                for (_, metric) in METRICS {
                    md.push_str(&format!(
                        " {} |",
                        mean_interval(
                            &by_seed(results, n, input, k, None, metric)
                                .into_values()
                                .collect::<Vec<_>>()
                        )
                        .display(3)
                    ));
                }
                md.push('\n');
            }
        }
    }
    md.push_str("\n## Abs Rel per camera\n\n| test set | N | input |");
    for cam in CameraName::ALL {
        md.push_str(&format!(" {} |", cam.as_str()));
    }
    md.push('\n');
    md.push_str(&"|---".repeat(3 + 4));
    md.push_str("|\n");
    for (k, (set, _)) in TEST_SETS.iter().enumerate() {
        for &n in &s.lenses {
            for &input in &s.inputs {
                md.push_str(&format!("| {set} | {} | {input} |", lens_label(n)));
                for cam in CameraName::ALL {
                    let v = by_seed(results, n, input, k, Some(cam.as_str()), |m| m.abs_rel)
                        .into_values()
                        .collect::<Vec<_>>();
                    md.push_str(&format!(" {} |", mean_interval(&v).display(3)));
                }
                md.push('\n');
            }
        }
    }
    md.push_str(
        "\n## Abs Rel of every run (seeds in order)\n\n| test set | N | input | per seed |\n|---|---|---|---|\n",
    );
    for (k, (set, _)) in TEST_SETS.iter().enumerate() {
        for &n in &s.lenses {
            for &input in &s.inputs {
                let v: Vec<String> = by_seed(results, n, input, k, None, |m| m.abs_rel)
                    .into_values()
                    .collect::<Vec<_>>()
                    .iter()
                    .map(|x| format!("{x:.4}"))
                    .collect();
                md.push_str(&format!("| {set} | {} | {input} | {} |\n", lens_label(n), v.join(", ")));
            }
        }
    }
    md
}

/// Abs Rel against N on a log axis, online at the right end, a line per camera input and a
/// panel per test set, with the 95 % intervals as error bars.
fn chart(s: &DiversitySettings, results: &[RunResult], path: &Path) -> Result<()> {
    let largest = s.lenses.iter().flatten().copied().max().unwrap_or(4) as f64;
    let x = |n: Option<usize>| n.map_or(largest * 4.0, |n| n as f64);
    let ticks: Vec<(f64, String)> = s.lenses.iter().map(|&n| (x(n), lens_label(n))).collect();
    let panels: Vec<Panel> = TEST_SETS
        .iter()
        .enumerate()
        .map(|(k, (set, _))| Panel {
            title: format!("{set} lenses"),
            series: s
                .inputs
                .iter()
                .map(|&input| Series {
                    label: input.as_str().to_owned(),
                    points: s
                        .lenses
                        .iter()
                        .map(|&n| {
                            let i = mean_interval(
                                &by_seed(results, n, input, k, None, |m| m.abs_rel)
                                    .into_values()
                                    .collect::<Vec<_>>(),
                            );
                            (x(n), i.mean, i.half_width)
                        })
                        .collect(),
                })
                .collect(),
        })
        .collect();
    line_chart(&panels, "training lenses N", "Abs Rel", &ticks, path)
}

/// The first image of each test set for two poses: RGB, ground truth, and the prediction of
/// every camera input of the sweep's last lens count (online in every preset; seed 0),
/// colour-mapped 0–40 m.
fn samples(
    s: &DiversitySettings,
    tests: &[(PathBuf, GenerateConfig)],
    out: &Path,
    path: &Path,
    device: &Device,
) -> Result<()> {
    let n = *s.lenses.last().expect("checked above");
    let runs: Vec<PathBuf> = s
        .inputs
        .iter()
        .map(|i| out.join("runs").join(lens_tag(n)).join("seed0").join(i.as_str()))
        .collect();
    let models = runs
        .iter()
        .map(|run| load_model(run, device))
        .collect::<std::result::Result<Vec<_>, _>>()?;
    let (w, h) = (s.train.width as usize, s.train.height as usize);
    let columns = 2 + runs.len();
    let mut rows: Vec<Vec<[u8; 3]>> = Vec::new();
    for (data, _) in tests {
        let dataset = Dataset::open(data)?;
        for cam in [CameraName::FV, CameraName::MVL] {
            let filter = Filter {
                cameras: vec![cam],
                ..Default::default()
            };
            let Some(entry) = dataset.select(&filter).first().copied() else {
                continue;
            };
            let mut row = vec![[0u8; 3]; columns * w * h];
            let mut put = |col: usize, px: &dyn Fn(usize) -> [u8; 3]| {
                for y in 0..h {
                    for x in 0..w {
                        row[y * columns * w + col * w + x] = px(y * w + x);
                    }
                }
            };
            let colour = |d: f32, ok: bool| {
                if ok {
                    svdist_datasets::preview::distance_colour(d, 40.0)
                } else {
                    [0, 0, 0]
                }
            };
            for (col, (config, model)) in models.iter().enumerate() {
                let what = ItemOptions {
                    camera_input: config.model.input(),
                    ..Default::default()
                };
                let items = load_items_with(&dataset, &[entry], s.train.width, s.train.height, what)?;
                let item = &items[0];
                if col == 0 {
                    let plane = w * h;
                    put(0, &|i| {
                        std::array::from_fn(|c| (unnormalise(item.image[c * plane + i]).clamp(0.0, 1.0) * 255.0) as u8)
                    });
                    put(1, &|i| colour(item.distance[i], item.valid[i]));
                }
                let pred = predict_items(model, &[item], 1, device).remove(0);
                put(2 + col, &|i| colour(pred[i], item.valid[i]));
            }
            rows.push(row);
        }
    }
    let rgb: Vec<u8> = rows.iter().flatten().flatten().copied().collect();
    let png = svdist_datasets::codec::encode_rgb_png((columns * w) as u32, (rows.len() * h) as u32, &rgb);
    write_atomic(path, &png).with_context(|| format!("writing {}", path.display()))
}
