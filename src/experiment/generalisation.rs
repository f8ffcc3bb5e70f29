//! The experiment svdist exists for: train on the images of some lenses, test on lenses never
//! seen in training, with and without C_t (same seed, steps and data order), over seeds, and
//! report it laid out like the paper's "Ablation study on multiple cameras".

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::Instant;

use burn::prelude::Device;
use svdist_camera::{CameraName, write_atomic};
use svdist_datasets::{Dataset, Filter, GenerateConfig, GenerateOptions, Overrides, Preset, Split, generate};

use svdist_trainer::TrainError;
use svdist_trainer::data::{ItemOptions, load_items_with, unnormalise};
use svdist_trainer::eval::{EvalReport, evaluate, load_model, predict_items};
use svdist_trainer::metrics::DistanceMetrics;
use svdist_trainer::model::ModelConfig;
use svdist_trainer::self_supervised::Mode;
use svdist_trainer::training::{TrainConfig, latest_checkpoint, run_config, train};

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ExperimentPreset {
    /// About an hour or less on two CPU cores.
    Cpu,
    /// The real study: full-size dataset, ResNet-18, three seeds.
    Full,
}

/// Everything the experiment runs with.
#[derive(Clone, Debug)]
pub struct ExperimentSettings {
    pub sequences: i64,
    pub frames: i64,
    pub resolution: String,
    pub train: TrainConfig,
    pub seeds: usize,
}

impl ExperimentPreset {
    pub fn settings(self) -> ExperimentSettings {
        match self {
            ExperimentPreset::Cpu => ExperimentSettings {
                sequences: 8,
                frames: 8,
                resolution: "512x386".into(),
                train: TrainConfig {
                    model: ModelConfig::new().with_base_channels(16),
                    steps: 600,
                    batch_size: 4,
                    width: 256,
                    height: 192,
                    checkpoint_every: 100,
                    ..Default::default()
                },
                seeds: 1,
            },
            ExperimentPreset::Full => ExperimentSettings {
                sequences: 48,
                frames: 20,
                resolution: "1280x966".into(),
                train: super::full_training(),
                seeds: 3,
            },
        }
    }
}

pub struct ExperimentOptions {
    pub out: PathBuf,
    pub spread: String,
    /// An existing dataset to use instead of generating one.
    pub data: Option<PathBuf>,
    pub settings: ExperimentSettings,
}

/// One (C_t or not) × (seen or unseen) cell per camera, mean and spread over seeds.
#[derive(Clone, Debug, Default)]
pub struct Cell {
    pub runs: Vec<DistanceMetrics>,
}

impl Cell {
    fn stat(&self, f: fn(&DistanceMetrics) -> f64) -> (f64, f64) {
        let v: Vec<f64> = self.runs.iter().map(f).collect();
        let n = v.len().max(1) as f64;
        let mean = v.iter().sum::<f64>() / n;
        let sd = (v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n).sqrt();
        (mean, sd)
    }
}

pub struct ExperimentReport {
    pub markdown: String,
    pub seconds: f64,
    pub report_path: PathBuf,
}

const VARIANTS: [(&str, bool); 2] = [("with C_t", true), ("without C_t", false)];
const SPLITS: [(&str, Split); 2] = [
    ("seen lenses (val)", Split::Val),
    ("unseen lenses (test_unseen)", Split::TestUnseen),
];

pub fn run_generalisation(options: &ExperimentOptions, device: &Device) -> anyhow::Result<ExperimentReport> {
    let started = Instant::now();
    let s = &options.settings;
    let data = match &options.data {
        Some(d) => d.clone(),
        None => {
            let data = options.out.join(format!("data-{}", options.spread));
            let overrides = Overrides {
                sequences: Some(s.sequences),
                frames: Some(s.frames),
                resolution: Some(s.resolution.clone()),
                spread: Some(options.spread.clone()),
                ..Default::default()
            };
            let config = GenerateConfig::load(Preset::Default, None, &overrides)?;
            let mut generate_options = GenerateOptions::new(&data);
            generate_options.progress = true;
            // Resumable: a dataset already complete on disk is only checked.
            generate(&config, &generate_options)?;
            data
        }
    };
    let tag = tag(options);
    // A self-supervised network's scale is only as good as its pose's: report it as it comes
    // (metric from the ego speed or poses) and median-scaled, as the literature does.
    let scalings: &[bool] = if s.train.mode == Mode::Supervised {
        &[false]
    } else {
        &[false, true]
    };
    // cells[(scaling, variant, split, camera or "all")]
    let mut cells: BTreeMap<(usize, usize, usize, String), Cell> = BTreeMap::new();
    let mut last_runs = Vec::new();
    for seed in 0..s.seeds as u64 {
        for (v, (name, camera_tensor)) in VARIANTS.iter().enumerate() {
            let run = options
                .out
                .join(format!("runs-{tag}"))
                .join(format!("seed{seed}"))
                .join(name.replace(' ', "_"));
            let mut config = s.train.clone();
            config.seed = seed;
            config.model = config.model.with_camera_tensor(*camera_tensor);
            same_objective(&run, &config)?;
            let done = latest_checkpoint(&run)
                .map(|(step, _)| step >= config.steps)
                .unwrap_or(false);
            if !done {
                eprintln!("training {name}, seed {seed} → {}", run.display());
                train(&data, &run, &config, run.join("latest.json").exists(), device)?;
            }
            for (q, &median) in scalings.iter().enumerate() {
                for (k, (_, split)) in SPLITS.iter().enumerate() {
                    let report: EvalReport = evaluate(&run, &data, *split, median, device)?;
                    let json = serde_json::to_vec_pretty(&report).expect("plain data");
                    let suffix = if median { "-median" } else { "" };
                    let path = run.join(format!("eval-{}{suffix}.json", split.as_str()));
                    write_atomic(&path, &json).map_err(|e| TrainError::io(&path, e))?;
                    for (cam, m) in &report.per_camera {
                        cells.entry((q, v, k, cam.clone())).or_default().runs.push(*m);
                    }
                    cells
                        .entry((q, v, k, "all".into()))
                        .or_default()
                        .runs
                        .push(report.overall);
                }
            }
            if seed == 0 {
                last_runs.push(run);
            }
        }
    }
    let seconds = started.elapsed().as_secs_f64();
    let mut markdown = header(options, &data, seconds);
    for (q, &median) in scalings.iter().enumerate() {
        if scalings.len() > 1 {
            markdown.push_str(if median {
                "\n## Median-scaled (each prediction × median(gt)/median(pred))\n\n"
            } else {
                "\n## Metric (scale from the ego motion, no median scaling)\n\n"
            });
        }
        markdown.push_str(&table(&cells, q));
    }
    let report_path = options.out.join(format!("report-{tag}.md"));
    write_atomic(&report_path, markdown.as_bytes()).map_err(|e| TrainError::io(&report_path, e))?;
    chart(
        &cells,
        scalings.len() - 1,
        &options.out.join(format!("chart-{tag}.png")),
    )?;
    samples(
        &data,
        &last_runs,
        &options.out.join(format!("samples-{tag}.png")),
        device,
    )?;
    Ok(ExperimentReport {
        markdown,
        seconds,
        report_path,
    })
}

/// Refuses a run folder begun with another objective (an older default, say): its stored config
/// would be resumed and evaluated as it is, and mixed into a report that states this one's.
fn same_objective(run: &Path, config: &TrainConfig) -> anyhow::Result<()> {
    if !run.join("config.json").exists() {
        return Ok(());
    }
    let (_, stored) = run_config(run)?;
    if stored.mode != config.mode || stored.self_supervised != config.self_supervised {
        anyhow::bail!(
            "{}: trained with another objective than this experiment's (`mode` or `self_supervised` \
             in its config.json differ); use another --out",
            run.display()
        );
    }
    Ok(())
}

/// Names the runs and the report: the spread, and the mode where it is not supervised (so that
/// the supervised experiment's files keep their names).
fn tag(options: &ExperimentOptions) -> String {
    match options.settings.train.mode {
        Mode::Supervised => options.spread.clone(),
        Mode::SelfSupervised => format!("{}-self-supervised", options.spread),
        Mode::Hybrid => format!("{}-hybrid", options.spread),
    }
}

fn header(options: &ExperimentOptions, data: &Path, seconds: f64) -> String {
    let s = &options.settings;
    let t = &s.train;
    let mode = serde_json::to_value(t.mode).expect("plain data");
    let mut objective = format!("mode `{}`", mode.as_str().unwrap_or("?"));
    if t.mode != Mode::Supervised {
        let pose = serde_json::to_value(t.self_supervised.pose).expect("plain data");
        let ss = &t.self_supervised;
        objective.push_str(&format!(
            ", pose `{}`, robust scale c = {}{}, photometric pyramid of {} level(s)",
            pose.as_str().unwrap_or("?"),
            ss.robust_scale,
            if ss.learn_robust_scale { " (learned)" } else { "" },
            ss.pyramid
        ));
    }
    if t.model.semantic {
        objective.push_str(", semantic decoder with PAC guidance");
    }
    format!(
        "# Camera generalisation: spread `{}`, {objective}\n\nDataset `{}`; {} seed(s); {} steps of batch {} at {}×{}; \
         model base_channels {}, blocks {:?}. Mean ± spread (population s.d.) over seeds; distances capped at 40 m, \
         the own car's body left out. This invocation took {:.0} s (runs already complete on disk are evaluated, \
         not trained again; each run's `metrics.jsonl` has its training speed).\n\n",
        options.spread,
        data.display(),
        s.seeds,
        t.steps,
        t.batch_size,
        t.width,
        t.height,
        t.model.base_channels,
        t.model.blocks,
        seconds
    )
}

fn table(cells: &BTreeMap<(usize, usize, usize, String), Cell>, q: usize) -> String {
    let mut md = String::new();
    md.push_str(
        "| camera | C_t | lenses | Abs Rel ↓ | Sq Rel ↓ | RMSE ↓ | RMSE log ↓ | δ<1.25 ↑ | δ<1.25² ↑ | δ<1.25³ ↑ |\n",
    );
    md.push_str("|---|---|---|---|---|---|---|---|---|---|\n");
    let cams: Vec<String> = CameraName::ALL
        .iter()
        .map(|c| c.as_str().to_owned())
        .chain(["all".to_owned()])
        .collect();
    let getters: [fn(&DistanceMetrics) -> f64; 7] = [
        |m| m.abs_rel,
        |m| m.sq_rel,
        |m| m.rmse,
        |m| m.rmse_log,
        |m| m.a1,
        |m| m.a2,
        |m| m.a3,
    ];
    for cam in &cams {
        for (k, (split_name, _)) in SPLITS.iter().enumerate() {
            for (v, (variant, _)) in VARIANTS.iter().enumerate() {
                let Some(cell) = cells.get(&(q, v, k, cam.clone())) else {
                    continue;
                };
                let values: Vec<String> = getters
                    .iter()
                    .map(|g| {
                        let (mean, sd) = cell.stat(*g);
                        if cell.runs.len() > 1 {
                            format!("{mean:.3} ± {sd:.3}")
                        } else {
                            format!("{mean:.3}")
                        }
                    })
                    .collect();
                md.push_str(&format!(
                    "| {cam} | {variant} | {split_name} | {} |\n",
                    values.join(" | ")
                ));
            }
        }
    }
    md
}

/// Abs Rel per camera and over all, as the table has it: with / without C_t side by side, seen
/// lenses then unseen. `q` is the scaling charted; for self-supervised runs the median-scaled
/// one, since their metric scale mostly measures the pose's scale, not the lens generalisation.
fn chart(cells: &BTreeMap<(usize, usize, usize, String), Cell>, q: usize, path: &Path) -> anyhow::Result<()> {
    let mut groups = Vec::new();
    for cam in CameraName::ALL.iter().map(|c| c.as_str()).chain(["all"]) {
        let mut bars = Vec::new();
        for (k, (split, _)) in SPLITS.iter().enumerate() {
            for (v, (variant, _)) in VARIANTS.iter().enumerate() {
                // A missing cell (no images of that camera in a split) is a gap, not a zero.
                let (mean, spread) = cells
                    .get(&(q, v, k, cam.to_owned()))
                    .map_or((f64::NAN, 0.0), |cell| cell.stat(|m| m.abs_rel));
                let label = format!("{variant}, {split}");
                bars.push(super::chart::Bar { label, mean, spread });
            }
        }
        groups.push(super::chart::Group {
            name: cam.to_owned(),
            bars,
        });
    }
    let title = if q > 0 {
        "Abs Rel (median-scaled), lower is better"
    } else {
        "Abs Rel, lower is better"
    };
    super::chart::bar_chart(title, "Abs Rel", &groups, path)
}

/// The first unseen-lens image of each camera: RGB, ground truth, and the prediction of each
/// variant, colour-mapped 0–40 m, one row per camera.
fn samples(data: &Path, runs: &[PathBuf], out: &Path, device: &Device) -> anyhow::Result<()> {
    let dataset = Dataset::open(data)?;
    let mut picked = Vec::new();
    for cam in CameraName::ALL {
        let filter = Filter {
            splits: vec![Split::TestUnseen],
            cameras: vec![cam],
            ..Default::default()
        };
        if let Some(e) = dataset.select(&filter).first() {
            picked.push(*e);
        }
    }
    let Some(first_run) = runs.first() else { return Ok(()) };
    let (config, _) = load_model(first_run, device)?;
    let (w, h) = (config.width as usize, config.height as usize);
    let what = ItemOptions {
        camera_input: config.model.input(),
        ..Default::default()
    };
    let items = load_items_with(&dataset, &picked, config.width, config.height, what)?;
    let refs: Vec<_> = items.iter().collect();
    let mut preds = Vec::new();
    for run in runs {
        let (_, model) = load_model(run, device)?;
        preds.push(predict_items(&model, &refs, 4, device));
    }
    let columns = 2 + runs.len();
    let mut sheet = vec![0u8; columns * w * items.len() * h * 3];
    let mut put = |row: usize, col: usize, rgb: &dyn Fn(usize) -> [u8; 3]| {
        for y in 0..h {
            for x in 0..w {
                let at = ((row * h + y) * columns * w + col * w + x) * 3;
                sheet[at..at + 3].copy_from_slice(&rgb(y * w + x));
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
    for (row, item) in items.iter().enumerate() {
        let n = w * h;
        put(row, 0, &|i| {
            std::array::from_fn(|c| (unnormalise(item.image[c * n + i]).clamp(0.0, 1.0) * 255.0) as u8)
        });
        put(row, 1, &|i| colour(item.distance[i], item.valid[i]));
        for (r, p) in preds.iter().enumerate() {
            put(row, 2 + r, &|i| colour(p[row][i], item.valid[i]));
        }
    }
    let png = svdist_datasets::codec::encode_rgb_png((columns * w) as u32, (items.len() * h) as u32, &sheet);
    Ok(write_atomic(out, &png).map_err(|e| TrainError::io(out, e))?)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_run_with_another_objective_is_refused() {
        let run = tempfile::tempdir().unwrap();
        let wanted = ExperimentPreset::Cpu.settings().train;
        assert!(same_objective(run.path(), &wanted).is_ok(), "no run yet");
        let write = |train: &TrainConfig| {
            let json = serde_json::json!({"data": "data", "train": train});
            std::fs::write(run.path().join("config.json"), json.to_string()).unwrap();
        };
        write(&wanted);
        assert!(same_objective(run.path(), &wanted).is_ok());
        let mut older = wanted.clone();
        older.self_supervised.pyramid = 1;
        write(&older);
        let e = same_objective(run.path(), &wanted).unwrap_err().to_string();
        assert!(e.contains("config.json") && e.contains("another objective"), "{e}");
    }
}
