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
use std::sync::mpsc;
use std::sync::{Arc, Mutex, OnceLock};
use std::time::{Duration, Instant};

use rayon::prelude::*;
use svdist_camera::{Calibration, CameraName, Rig};
use svdist_renderer::{Frame, GpuScene, Renderer};
use svdist_scenes::Scene;

use crate::codec::{self, Encoding, VehicleData};
use crate::config::GenerateConfig;
use crate::error::{DatasetError, Result};
use crate::flow::{self, FlowJob};
use crate::fs::{self, write_atomic};
use crate::layout::{FileKind, Layout};
use crate::plan::{Plan, SequencePlan};
use crate::validate::ImageChecker;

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
    /// Time the renderer took for this run's frames (its thread's wall time in it).
    pub rendering: Duration,
    /// Time spent encoding and writing this run's files, summed over the encoder threads.
    pub encoding: Duration,
}

impl GenerateReport {
    pub fn frames_per_second(&self) -> f64 {
        self.rendered as f64 / self.elapsed.as_secs_f64().max(1e-9)
    }

    fn count_written(&mut self, encoding: Duration) {
        self.rendered += 1;
        self.encoding += encoding;
    }

    /// Encoding and writing's share of the time the two stages were busy. On a machine whose
    /// renderer runs on the CPU (lavapipe) both stages share the same cores, so this is where
    /// the cores' time went.
    pub fn encoding_share(&self) -> f64 {
        let (r, e) = (self.rendering.as_secs_f64(), self.encoding.as_secs_f64());
        if r + e > 0.0 { e / (r + e) } else { 0.0 }
    }
}

/// What a worker writes for one frame.
struct Job {
    frame: u64,
    frames: Rendered,
    /// The rig at t − 1, whose RGB images are this frame's previous images.
    previous: Rendered,
    /// With `[outputs] flow`: the frames at t ± 1 and the motions.
    flow: Option<FlowJob>,
    calibrations: Vec<Calibration>,
    vehicle: VehicleData,
    vehicle_previous: VehicleData,
    /// Ids of the instances that move in the world at t, sorted (motion_annotations).
    moving: Vec<u16>,
}

/// Most encoder threads: more than the frames in flight would only wait.
pub const MAX_JOBS: usize = 64;

impl GenerateOptions {
    /// Encoder threads to start: `jobs`, or the machine's cores (at most 8) for 0.
    fn worker_count(&self) -> Result<usize> {
        match self.jobs {
            0 => Ok(std::thread::available_parallelism().map_or(2, |n| n.get()).min(8)),
            n if n <= MAX_JOBS => Ok(n),
            n => Err(DatasetError::Invalid(format!(
                "--jobs: at most {MAX_JOBS} encoder threads, got {n}"
            ))),
        }
    }
}

pub fn generate(config: &GenerateConfig, options: &GenerateOptions) -> Result<GenerateReport> {
    let started = Instant::now();
    let jobs = options.worker_count()?;
    let plan = Plan::new(config)?;
    let layout = Layout::new(&options.out);
    let manifest = plan.manifest();
    let manifest_bytes = manifest.to_bytes();
    check_out_folder(&layout, &manifest_bytes)?;

    // Frames already complete (a resumed run) are skipped; "complete" means every file passes
    // inspect's per-image checks.
    let range = options.shard.range(plan.frame_count());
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

    // Everything that can still fail before rendering (the adapter, its limits, the scenes and
    // their assets) fails now, before anything is written.
    let prepared = match pending.first() {
        Some(&first) => Some(prepare(config, &plan, &pending, first)?),
        None => None,
    };

    fs::create_dir_all(&layout.root)?;
    write_atomic(&layout.manifest(), &manifest_bytes)?;
    for dir in layout.folders() {
        fs::create_dir_all(&dir)?;
    }
    if config.outputs.flow {
        for dir in layout.flow_folders() {
            fs::create_dir_all(&dir)?;
        }
    }
    let removed_temp_files = remove_stale_temp_files(&layout, &plan, options.shard, &range)?;
    for (split, text) in plan.split_files() {
        write_atomic(&layout.root.join(split.file_name()), text.as_bytes())?;
    }
    let total = range.end - range.start;
    let mut report = GenerateReport {
        frames: total,
        rendered: 0,
        skipped: total - pending.len() as u64,
        removed_temp_files,
        damaged,
        elapsed: Duration::ZERO,
        adapter: None,
        rendering: Duration::ZERO,
        encoding: Duration::ZERO,
    };
    let Some((mut renderer, first_scene)) = prepared else {
        report.elapsed = started.elapsed();
        return Ok(report);
    };
    report.adapter = Some(renderer.adapter());
    let bar = progress_bar(options.progress, total, report.skipped);
    let (job_tx, job_rx) = mpsc::sync_channel::<Job>(jobs);
    let job_rx = Mutex::new(job_rx);
    let (done_tx, done_rx) = mpsc::channel::<Result<Duration>>();
    std::thread::scope(|scope| -> Result<()> {
        for _ in 0..jobs {
            let (job_rx, done_tx, layout, bar) = (&job_rx, done_tx.clone(), &layout, &bar);
            let encoding = config.encoding;
            let spawned = std::thread::Builder::new()
                .name("svdist encoder".into())
                .spawn_scoped(scope, move || {
                    loop {
                        let job = job_rx.lock().unwrap_or_else(|e| e.into_inner()).recv();
                        let Ok(job) = job else { break };
                        let started = Instant::now();
                        let result = write_frame(layout, encoding, &job).map(|()| started.elapsed());
                        if result.is_ok() {
                            bar.inc(1);
                        }
                        if done_tx.send(result).is_err() {
                            break;
                        }
                    }
                });
            spawned
                .map_err(|e| DatasetError::Invalid(format!("cannot start an encoder thread (--jobs {jobs}): {e}")))?;
        }
        drop(done_tx);
        let rendered = render_frames(
            &plan,
            &pending,
            &mut renderer,
            first_scene,
            &job_tx,
            &done_rx,
            &mut report,
        );
        drop(job_tx);
        let mut first_error = rendered.err();
        for r in done_rx {
            match r {
                Ok(encoding) => report.count_written(encoding),
                Err(e) => {
                    first_error.get_or_insert(e);
                }
            }
        }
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
/// worker error. Counts the render time, and the frames the workers reported written meanwhile,
/// in `report`.
///
/// Each frame needs the rig at t and t − 1 (its previous image), and with `[outputs] flow` at
/// t + 1 too. The last instants rendered are kept, so that a run of consecutive frames renders
/// each instant once: t − 1 (and t) only at the first frame of a run (a sequence's first frame,
/// or a shard's, or one after a skipped frame), t + 1 at every frame, which the next frame
/// reuses as its t. A render depends only on the scene, the rig and the time, so a frame's files
/// are the same whichever shard renders it and whatever it rendered before.
fn render_frames(
    plan: &Plan,
    pending: &[u64],
    renderer: &mut Renderer,
    first_scene: Loaded,
    job_tx: &mpsc::SyncSender<Job>,
    done_rx: &mpsc::Receiver<Result<Duration>>,
    report: &mut GenerateReport,
) -> Result<()> {
    let rate = plan.frame_rate();
    let with_flow = plan.config.outputs.flow;
    // The scene being rendered, the rig renders kept, by (sequence, index in it), and with flow
    // the rig's rays of the sequence.
    let mut current: Option<Loaded> = Some(first_scene);
    let mut kept: Vec<Kept> = Vec::new();
    let mut rays: Option<(usize, Vec<Arc<flow::Rays>>)> = None;
    for &frame in pending {
        // A worker's failure (a full disk, say) ends the run before more is rendered.
        while let Ok(r) = done_rx.try_recv() {
            report.count_written(r?);
        }
        let (seq, k) = plan.locate(frame);
        if current.as_ref().is_none_or(|c| c.0 != seq.index) {
            current = Some(load(plan, seq, renderer)?);
        }
        let loaded = current.as_ref().expect("set above");
        let k = k as i64;
        let t = seq.time(k, rate);
        let t_prev = seq.time(k - 1, rate);
        let started = Instant::now();
        let previous = rig_at(renderer, loaded, &mut kept, k - 1, t_prev)?;
        let frames = rig_at(renderer, loaded, &mut kept, k, t)?;
        report.rendering += started.elapsed();
        let (_, scene, _, rig) = loaded;
        let flow = if with_flow {
            let t_next = seq.time(k + 1, rate);
            let started = Instant::now();
            let next = rig_at(renderer, loaded, &mut kept, k + 1, t_next)?;
            report.rendering += started.elapsed();
            if rays.as_ref().is_none_or(|r| r.0 != seq.index) {
                rays = Some((seq.index, flow::rig_rays(rig)));
            }
            let rays = &rays.as_ref().expect("set above").1;
            Some(FlowJob::new(
                scene,
                rig,
                rays,
                (t_prev, t, t_next),
                previous.frames.clone(),
                next.frames,
            ))
        } else {
            None
        };
        let job = Job {
            frame,
            previous,
            calibrations: CameraName::ALL.iter().map(|&c| plan.calibration(seq, c)).collect(),
            vehicle: vehicle_data(scene, seq, frame, t),
            vehicle_previous: vehicle_data(scene, seq, frame, t_prev),
            moving: crate::annotations::moving_instances(scene, t),
            frames,
            flow,
        };
        if job_tx.send(job).is_err() {
            break;
        }
    }
    Ok(())
}

/// A rig render of (sequence, index in it).
type Kept = ((usize, i64), Rendered);

/// A rig render, with each camera's RGB image as PNG bytes once encoded: frame k's RGB image and
/// frame k + 1's previous image are the same file, encoded once by whichever job needs it first.
#[derive(Clone, Debug)]
struct Rendered {
    frames: Arc<Vec<Frame>>,
    rgb_png: Arc<Vec<OnceLock<Vec<u8>>>>,
}

impl Rendered {
    fn new(frames: Vec<Frame>) -> Rendered {
        let rgb_png = Arc::new(frames.iter().map(|_| OnceLock::new()).collect());
        Rendered {
            frames: Arc::new(frames),
            rgb_png,
        }
    }

    fn rgb_png(&self, camera: usize, encoding: Encoding) -> &[u8] {
        self.rgb_png[camera].get_or_init(|| {
            let f = &self.frames[camera];
            encoding.rgb_png(f.width, f.height, &f.rgb)
        })
    }
}

/// The rig of the loaded sequence rendered at index `k` of it (time `t`): kept from before, or
/// rendered and kept. The three latest are kept (t − 1, t, t + 1 of one frame).
fn rig_at(renderer: &mut Renderer, loaded: &Loaded, kept: &mut Vec<Kept>, k: i64, t: f64) -> Result<Rendered> {
    let (index, scene, gpu, rig) = loaded;
    if let Some((_, rendered)) = kept.iter().find(|(key, _)| *key == (*index, k)) {
        return Ok(rendered.clone());
    }
    let frames = renderer.render_rig(gpu, scene, t, rig)?;
    for (c, f) in rig.cameras.iter().zip(frames.iter()) {
        let what = format!("camera {} of sequence {index} at t = {t} s", c.camera);
        crate::render::refuse_blank(f, &renderer.adapter(), what)?;
    }
    let rendered = Rendered::new(frames);
    if kept.len() == 3 {
        kept.remove(0);
    }
    kept.push(((*index, k), rendered.clone()));
    Ok(rendered)
}

/// A sequence's scene, on the GPU, with its rig.
type Loaded = (usize, Scene, GpuScene, Rig);

fn load(plan: &Plan, seq: &SequencePlan, renderer: &Renderer) -> Result<Loaded> {
    let scene = svdist_scenes::generate(plan.scene_config(seq.kind), seq.scene_seed)?;
    let gpu = renderer.upload(&scene)?;
    Ok((seq.index, scene, gpu, plan.rig(seq)))
}

/// The renderer, checked against every lens the pending frames use, and the first pending
/// sequence's scene; the first scene of every other kind they use is built once to check its
/// config and assets.
fn prepare(config: &GenerateConfig, plan: &Plan, pending: &[u64], first: u64) -> Result<(Renderer, Loaded)> {
    let renderer = Renderer::new(config.render.settings())?;
    let mut sequences: Vec<&SequencePlan> = pending.iter().map(|&f| plan.locate(f).0).collect();
    sequences.dedup_by_key(|s| s.index);
    for seq in &sequences {
        for rig_camera in &plan.rig(seq).cameras {
            renderer.check_view(&rig_camera.lens).map_err(|e| {
                let [w, h] = config.resolution;
                DatasetError::config(
                    config.source.file.as_deref().unwrap_or("config"),
                    "resolution",
                    format!("{w}×{h} cannot be rendered here: {e}; choose a smaller resolution (--resolution)"),
                )
            })?;
        }
    }
    let loaded = load(plan, plan.locate(first).0, &renderer)?;
    let mut kinds = vec![plan.locate(first).0.kind];
    for seq in sequences {
        if !kinds.contains(&seq.kind) {
            kinds.push(seq.kind);
            load(plan, seq, &renderer)?;
        }
    }
    Ok((renderer, loaded))
}

/// Refuses, before anything is written, an --out that is a file, that holds another dataset,
/// or that holds anything at all but no svdist manifest: a folder of the user's own.
fn check_out_folder(layout: &Layout, manifest_bytes: &[u8]) -> Result<()> {
    let root = &layout.root;
    match std::fs::metadata(root) {
        Ok(m) if !m.is_dir() => {
            return Err(DatasetError::Invalid(format!("{}: not a folder", root.display())));
        }
        Ok(_) => {}
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(()),
        Err(e) => return Err(DatasetError::write(root, e)),
    }
    match std::fs::read(layout.manifest()) {
        Ok(existing) if existing != manifest_bytes => {
            if let Err(e) = crate::manifest::Manifest::parse(&existing, &layout.manifest()) {
                return Err(DatasetError::Invalid(format!(
                    "{e}; the folder's manifest is damaged: remove it to write this dataset into {}",
                    root.display()
                )));
            }
            Err(DatasetError::Invalid(format!(
                "{}: holds another dataset (its manifest.json differs from what this config and seed \
                 give); resume only with the same config, seed and generator, or choose another --out",
                root.display()
            )))
        }
        Ok(_) => Ok(()),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            if let Some(foreign) = foreign_entry(layout)? {
                return Err(DatasetError::Invalid(format!(
                    "{}: not empty and not an svdist dataset (no manifest.json; it holds {}); \
                     nothing was written. Choose an empty or new folder for --out",
                    root.display(),
                    foreign.display()
                )));
            }
            Ok(())
        }
        Err(e) => Err(DatasetError::read(layout.manifest(), e)),
    }
}

/// Something in a folder without a manifest that a killed run of ours cannot have left: our
/// runs leave only temporary files and, from versions that made the folders first, empty
/// layout folders.
fn foreign_entry(layout: &Layout) -> Result<Option<PathBuf>> {
    let ours = layout.all_folders();
    let entries = std::fs::read_dir(&layout.root).map_err(|e| DatasetError::read(&layout.root, e))?;
    for entry in entries {
        let path = entry.map_err(|e| DatasetError::read(&layout.root, e))?.path();
        if fs::parse_temp(&path).is_some() && path.is_file() {
            continue;
        }
        if ours.contains(&path) && path.is_dir() {
            let inner = std::fs::read_dir(&path).map_err(|e| DatasetError::read(&path, e))?;
            let mut only_temp = true;
            for e in inner {
                let p = e.map_err(|e| DatasetError::read(&path, e))?.path();
                if fs::parse_temp(&p).is_none() {
                    return Ok(Some(p));
                }
                only_temp &= p.is_file();
            }
            if only_temp {
                continue;
            }
        }
        return Ok(Some(path));
    }
    Ok(None)
}

fn vehicle_data(scene: &Scene, seq: &SequencePlan, frame: u64, t: f64) -> VehicleData {
    VehicleData {
        sequence: Some(seq.index),
        frame: Some(frame),
        ..crate::render::vehicle_at(scene, t)
    }
}

fn write_frame(layout: &Layout, encoding: Encoding, job: &Job) -> Result<()> {
    for (i, cam) in CameraName::ALL.into_iter().enumerate() {
        let f = &job.frames.frames[i];
        let (w, h) = (f.width, f.height);
        let path = |kind| layout.path(kind, job.frame, cam);
        write_atomic(&path(FileKind::Rgb), job.frames.rgb_png(i, encoding))?;
        write_atomic(&path(FileKind::Previous), job.previous.rgb_png(i, encoding))?;
        write_atomic(&path(FileKind::GtLabels), &encoding.gray8_png(w, h, &f.class))?;
        write_atomic(
            &path(FileKind::RgbLabels),
            &encoding.rgb_png(w, h, &codec::rgb_labels(&f.class)),
        )?;
        write_atomic(
            &path(FileKind::Distance),
            &encoding.distance_exr(w, h, &f.distance, &f.valid),
        )?;
        write_atomic(&path(FileKind::Instance), &encoding.gray16_png(w, h, &f.instance))?;
        crate::annotations::write_annotations(
            layout,
            (job.frame, cam),
            (w, h),
            (&f.class, &f.instance),
            &job.moving,
            job.vehicle.ego_body_instance,
            encoding,
        )?;
        write_atomic(&path(FileKind::Calibration), job.calibrations[i].to_json().as_bytes())?;
        write_atomic(&path(FileKind::VehicleData), &codec::to_json_pretty(&job.vehicle))?;
        write_atomic(
            &path(FileKind::VehicleDataPrevious),
            &codec::to_json_pretty(&job.vehicle_previous),
        )?;
        if let Some(flow) = &job.flow {
            flow.write(layout, encoding, job.frame, i, cam, f)?;
        }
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
    for dir in layout.all_folders() {
        for t in fs::temp_files(&dir) {
            let ours = crate::layout::parse_image_name(
                t.final_name
                    .strip_suffix(".exr")
                    .or_else(|| t.final_name.strip_suffix(".json"))
                    .or_else(|| t.final_name.strip_suffix(".txt"))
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
    fn an_image_without_a_valid_pixel_is_refused_not_written() {
        // A driver that fails mid-run gives such images; an empty scene gives them on purpose.
        let plan = Plan::new(&GenerateConfig::preset(crate::Preset::Tiny)).unwrap();
        let mut renderer = Renderer::new(Default::default()).unwrap();
        let scene = Scene::empty();
        let gpu = renderer.upload(&scene).unwrap();
        let loaded = (0, scene, gpu, plan.rig(&plan.sequences[0]));
        let e = rig_at(&mut renderer, &loaded, &mut Vec::new(), 0, 1.0).expect_err("refused");
        assert!(e.to_string().contains("no valid pixel"), "{e}");
    }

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
