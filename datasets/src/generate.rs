//! `svdist generate`: plan, render, encode, write. One renderer on the calling thread renders
//! frame after frame while a pool of worker threads encodes and writes the frames before.
//!
//! - Deterministic: every byte depends only on the config (no clocks, no paths, no thread
//!   timing: each file's bytes come from its own frame alone).
//! - Resumable: every file is written atomically; on start, frames whose files are all present
//!   and pass the same checks as `svdist inspect` are skipped, and leftovers of a killed run's
//!   temporary files are removed, so a killed run continues and ends with a clean run's files.
//! - Shardable: `Shard { index, count }` renders the frames `[index·N/count, (index+1)·N/count)`
//!   of the N frames; every shard writes the same manifest and split files.

use std::ops::Range;
use std::path::PathBuf;
use std::sync::Mutex;
use std::sync::mpsc;
use std::time::{Duration, Instant};

use rayon::prelude::*;
use svdist_camera::{Calibration, CameraName, Rig};
use svdist_renderer::{Frame, GpuScene, Renderer};
use svdist_scenes::Scene;

use crate::config::GenerateConfig;
use crate::error::{DatasetError, Result};
use crate::fs::{self, write_atomic};
use crate::layout::{FileKind, Layout};
use crate::plan::{Plan, SequencePlan};
use crate::validate::ImageChecker;
use crate::writer::{self, VehicleData};

/// The i-th of n disjoint parts of a dataset.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Shard {
    pub index: usize,
    pub count: usize,
}

impl Default for Shard {
    fn default() -> Self {
        Shard { index: 0, count: 1 }
    }
}

impl std::str::FromStr for Shard {
    type Err = DatasetError;
    /// `i/n` with 0 ≤ i < n.
    fn from_str(s: &str) -> Result<Shard> {
        let bad = || DatasetError::Invalid(format!("--shard: expected i/n with 0 ≤ i < n (e.g. 0/4), got `{s}`"));
        let (i, n) = s.split_once('/').ok_or_else(bad)?;
        let index: usize = i.trim().parse().map_err(|_| bad())?;
        let count: usize = n.trim().parse().map_err(|_| bad())?;
        if count == 0 || index >= count {
            return Err(bad());
        }
        Ok(Shard { index, count })
    }
}

impl std::fmt::Display for Shard {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

impl Shard {
    /// This shard's contiguous range of frames out of `total`. The ranges of all shards tile
    /// 0..total, so their union is the whole dataset; contiguous ranges keep each sequence's
    /// previous image a copy of its frame before, except at the one frame where a range starts.
    pub fn range(&self, total: u64) -> Range<u64> {
        let (i, n) = (self.index as u128, self.count as u128);
        let t = total as u128;
        ((t * i / n) as u64)..((t * (i + 1) / n) as u64)
    }
}

#[derive(Clone, Debug)]
pub struct GenerateOptions {
    pub out: PathBuf,
    pub shard: Shard,
    /// Encoder threads (0: as many as the machine has cores, at most 8).
    pub jobs: usize,
    /// Draw a progress bar on stderr (only where stderr is a terminal).
    pub progress: bool,
}

impl GenerateOptions {
    pub fn new(out: impl Into<PathBuf>) -> GenerateOptions {
        GenerateOptions {
            out: out.into(),
            shard: Shard::default(),
            jobs: 0,
            progress: false,
        }
    }
}

#[derive(Clone, Debug, PartialEq)]
pub struct GenerateReport {
    /// Frames (of four images) in this shard.
    pub frames: u64,
    pub rendered: u64,
    /// Already complete on disk.
    pub skipped: u64,
    /// Stale temporary files of an earlier, killed run that were removed.
    pub removed_temp_files: usize,
    /// Problems of existing files that were found damaged (each names its file); their frames
    /// were rendered again.
    pub damaged: Vec<String>,
    pub elapsed: Duration,
    pub adapter: Option<String>,
}

impl GenerateReport {
    pub fn frames_per_second(&self) -> f64 {
        self.rendered as f64 / self.elapsed.as_secs_f64().max(1e-9)
    }
}

/// What a worker writes for one frame.
struct Job {
    frame: u64,
    frames: Vec<Frame>,
    previous_rgb: Vec<Vec<u8>>,
    calibrations: Vec<Calibration>,
    vehicle: VehicleData,
    vehicle_previous: VehicleData,
}

pub fn generate(config: &GenerateConfig, options: &GenerateOptions) -> Result<GenerateReport> {
    let started = Instant::now();
    let plan = Plan::new(config)?;
    let layout = Layout::new(&options.out);
    let manifest = plan.manifest();
    let manifest_bytes = manifest.to_bytes();

    fs::create_dir_all(&layout.root)?;
    if !layout.root.is_dir() {
        return Err(DatasetError::Invalid(format!(
            "{}: not a folder",
            layout.root.display()
        )));
    }
    match std::fs::read(layout.manifest()) {
        Ok(existing) if existing != manifest_bytes => {
            if let Err(e) = crate::manifest::Manifest::parse(&existing, &layout.manifest()) {
                return Err(DatasetError::Invalid(format!(
                    "{e}; the folder's manifest is damaged: remove it to write this dataset into {}",
                    layout.root.display()
                )));
            }
            return Err(DatasetError::Invalid(format!(
                "{}: holds another dataset (its manifest.json differs from what this config and seed \
                 give); resume only with the same config, seed and generator, or choose another --out",
                layout.root.display()
            )));
        }
        Ok(_) => {}
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
        Err(e) => return Err(DatasetError::read(layout.manifest(), e)),
    }
    for dir in layout.folders() {
        fs::create_dir_all(&dir)?;
    }
    let range = options.shard.range(plan.frame_count());
    let removed_temp_files = remove_stale_temp_files(&layout, &plan, options.shard, &range)?;
    write_atomic(&layout.manifest(), &manifest_bytes)?;
    for (split, text) in plan.split_files() {
        write_atomic(&layout.root.join(split.file_name()), text.as_bytes())?;
    }

    // Frames already complete (a resumed run) are skipped; "complete" means every file passes
    // inspect's per-image checks.
    let checker = ImageChecker::new(layout.clone(), manifest);
    let frames: Vec<u64> = range.clone().collect();
    let checked: Vec<(u64, Vec<String>)> = frames
        .par_iter()
        .map(|&f| {
            let problems = CameraName::ALL
                .iter()
                .flat_map(|&cam| checker.check(f, cam).problems)
                .collect();
            (f, problems)
        })
        .collect();
    let pending: Vec<u64> = checked.iter().filter(|(_, p)| !p.is_empty()).map(|(f, _)| *f).collect();
    // Files that exist but are broken (not merely not written yet) are reported, then rewritten.
    let damaged: Vec<String> = checked
        .into_iter()
        .flat_map(|(_, p)| p)
        .filter(|p| !p.ends_with(": missing") && !p.contains("has no files (not generated yet)"))
        .collect();
    let total = range.end - range.start;
    let mut report = GenerateReport {
        frames: total,
        rendered: 0,
        skipped: total - pending.len() as u64,
        removed_temp_files,
        damaged,
        elapsed: Duration::ZERO,
        adapter: None,
    };
    if pending.is_empty() {
        report.elapsed = started.elapsed();
        return Ok(report);
    }

    let mut renderer = Renderer::new(config.render.settings())?;
    report.adapter = Some(renderer.adapter());
    let bar = progress_bar(options.progress, total, report.skipped);
    let jobs = match options.jobs {
        0 => std::thread::available_parallelism().map_or(2, |n| n.get()).min(8),
        n => n,
    };
    let (job_tx, job_rx) = mpsc::sync_channel::<Job>(jobs);
    let job_rx = Mutex::new(job_rx);
    let (done_tx, done_rx) = mpsc::channel::<Result<u64>>();
    std::thread::scope(|scope| -> Result<()> {
        for _ in 0..jobs {
            let (job_rx, done_tx, layout, bar) = (&job_rx, done_tx.clone(), &layout, &bar);
            scope.spawn(move || {
                loop {
                    let job = job_rx.lock().unwrap_or_else(|e| e.into_inner()).recv();
                    let Ok(job) = job else { break };
                    let result = write_frame(layout, &job).map(|()| job.frame);
                    if result.is_ok() {
                        bar.inc(1);
                    }
                    if done_tx.send(result).is_err() {
                        break;
                    }
                }
            });
        }
        drop(done_tx);
        let rendered = render_frames(&plan, &pending, &mut renderer, &job_tx, &done_rx);
        drop(job_tx);
        let (mut written, mut first_error) = match rendered {
            Ok(n) => (n, None),
            Err(e) => (0, Some(e)),
        };
        for r in done_rx {
            match r {
                Ok(_) => written += 1,
                Err(e) => {
                    first_error.get_or_insert(e);
                }
            }
        }
        report.rendered = written;
        first_error.map_or(Ok(()), Err)
    })?;
    bar.finish_and_clear();
    report.elapsed = started.elapsed();
    Ok(report)
}

fn progress_bar(enabled: bool, total: u64, done: u64) -> indicatif::ProgressBar {
    if !enabled {
        return indicatif::ProgressBar::hidden();
    }
    let bar = indicatif::ProgressBar::new(total);
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "{elapsed_precise} [{wide_bar}] {pos}/{len} frames  {per_sec}  ETA {eta}",
        )
        .expect("a valid progress template")
        .progress_chars("=> "),
    );
    bar.set_position(done);
    bar.reset_eta();
    bar
}

/// Renders the pending frames in order and hands them to the workers. Stops at the first
/// worker error. Returns how many frames the workers reported written meanwhile.
fn render_frames(
    plan: &Plan,
    pending: &[u64],
    renderer: &mut Renderer,
    job_tx: &mpsc::SyncSender<Job>,
    done_rx: &mpsc::Receiver<Result<u64>>,
) -> Result<u64> {
    let rate = plan.frame_rate();
    // The scene being rendered, and the RGB of the last frame rendered (the next frame's
    // previous image).
    let mut current: Option<(usize, Scene, GpuScene, Rig)> = None;
    let mut last_rgb: Option<(u64, Vec<Vec<u8>>)> = None;
    let mut written = 0;
    for &frame in pending {
        // A worker's failure (a full disk, say) ends the run before more is rendered.
        while let Ok(r) = done_rx.try_recv() {
            r?;
            written += 1;
        }
        let (seq, k) = plan.locate(frame);
        if current.as_ref().is_none_or(|c| c.0 != seq.index) {
            let scene = svdist_scenes::generate(plan.scene_config(seq.kind), seq.scene_seed)?;
            let gpu = renderer.upload(&scene)?;
            current = Some((seq.index, scene, gpu, plan.rig(seq)));
        }
        let (_, scene, gpu, rig) = current.as_ref().expect("set above");
        let t = seq.time(k as i64, rate);
        let t_prev = seq.time(k as i64 - 1, rate);
        let previous_rgb = match last_rgb.take() {
            Some((f, rgb)) if k > 0 && f + 1 == frame => rgb,
            _ => renderer
                .render_rig(gpu, scene, t_prev, rig)?
                .into_iter()
                .map(|f| f.rgb)
                .collect(),
        };
        let frames = renderer.render_rig(gpu, scene, t, rig)?;
        last_rgb = Some((frame, frames.iter().map(|f| f.rgb.clone()).collect()));
        let job = Job {
            frame,
            previous_rgb,
            calibrations: CameraName::ALL.iter().map(|&c| plan.calibration(seq, c)).collect(),
            vehicle: vehicle_data(scene, seq, frame, t),
            vehicle_previous: vehicle_data(scene, seq, frame, t_prev),
            frames,
        };
        if job_tx.send(job).is_err() {
            break;
        }
    }
    Ok(written)
}

fn vehicle_data(scene: &Scene, seq: &SequencePlan, frame: u64, t: f64) -> VehicleData {
    VehicleData {
        sequence: Some(seq.index),
        frame: Some(frame),
        ..crate::render::vehicle_at(scene, t)
    }
}

fn write_frame(layout: &Layout, job: &Job) -> Result<()> {
    for (i, cam) in CameraName::ALL.into_iter().enumerate() {
        let f = &job.frames[i];
        let (w, h) = (f.width, f.height);
        let path = |kind| layout.path(kind, job.frame, cam);
        write_atomic(&path(FileKind::Rgb), &writer::encode_rgb_png(w, h, &f.rgb))?;
        write_atomic(
            &path(FileKind::Previous),
            &writer::encode_rgb_png(w, h, &job.previous_rgb[i]),
        )?;
        write_atomic(&path(FileKind::GtLabels), &writer::encode_gray8_png(w, h, &f.class))?;
        write_atomic(
            &path(FileKind::RgbLabels),
            &writer::encode_rgb_png(w, h, &writer::rgb_labels(&f.class)),
        )?;
        write_atomic(
            &path(FileKind::Distance),
            &writer::encode_distance_exr(w, h, &f.distance, &f.valid),
        )?;
        write_atomic(&path(FileKind::Instance), &writer::encode_gray16_png(w, h, &f.instance))?;
        write_atomic(&path(FileKind::Calibration), job.calibrations[i].to_json().as_bytes())?;
        write_atomic(&path(FileKind::VehicleData), &writer::to_json_pretty(&job.vehicle))?;
        write_atomic(
            &path(FileKind::VehicleDataPrevious),
            &writer::to_json_pretty(&job.vehicle_previous),
        )?;
    }
    Ok(())
}

/// Removes the temporary files that a killed run left: in a single run all of them; in a shard,
/// those of its own frames, and root files' ones whose writer is gone (same host, dead process).
fn remove_stale_temp_files(layout: &Layout, plan: &Plan, shard: Shard, range: &Range<u64>) -> Result<usize> {
    let mut removed = 0;
    let mut remove = |t: &fs::TempFile| -> Result<()> {
        match std::fs::remove_file(&t.path) {
            Ok(()) => {
                removed += 1;
                Ok(())
            }
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(()),
            Err(e) => Err(DatasetError::write(&t.path, e)),
        }
    };
    let single = shard.count == 1;
    for t in fs::temp_files(&layout.root) {
        if single || !fs::writer_may_be_alive(&t) {
            remove(&t)?;
        }
    }
    for dir in layout.folders() {
        for t in fs::temp_files(&dir) {
            let ours = crate::layout::parse_image_name(
                t.final_name
                    .strip_suffix(".exr")
                    .or_else(|| t.final_name.strip_suffix(".json"))
                    .unwrap_or(&t.final_name),
            )
            .is_some_and(|(f, _)| range.contains(&f) && f < plan.frame_count());
            if single || ours || !fs::writer_may_be_alive(&t) {
                remove(&t)?;
            }
        }
    }
    Ok(removed)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shards_tile_the_frames() {
        for total in [0u64, 1, 7, 9, 100] {
            for n in 1..6 {
                let mut next = 0;
                for i in 0..n {
                    let r = Shard { index: i, count: n }.range(total);
                    assert_eq!(r.start, next);
                    next = r.end;
                }
                assert_eq!(next, total);
            }
        }
        assert_eq!("2/4".parse::<Shard>().unwrap(), Shard { index: 2, count: 4 });
        for bad in ["4/4", "1", "a/2", "0/0"] {
            assert!(bad.parse::<Shard>().is_err(), "{bad}");
        }
    }
}
