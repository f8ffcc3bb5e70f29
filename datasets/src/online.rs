//! Training samples rendered while training runs, never written: every image has a lens of its
//! own, drawn from the training region of lens space, in a scene from a bounded pool, at an
//! instant of its drive, from one of the four mounting poses. Each is rendered directly at the
//! network's size with the calibration scaled exactly, so no ground truth is ever resized, and
//! carries what an image read from disk carries: RGB, distance, validity, classes, instances
//! (the own car's body among them), the ego motion and, for self-supervised modes, frames t − 1
//! and t + 1.
//!
//! Element j of step s depends on (seed, s, j) alone: the same seed gives the same bytes, and a
//! resumed run continues the same stream. A producer thread owns the renderer and the scene pool
//! and renders whole batches ahead into a bounded queue; memory is the pool plus the queue,
//! whatever the number of steps.

use std::sync::mpsc;
use std::thread::JoinHandle;

use rand_chacha::ChaCha8Rng;
use rand_core::{RngCore, SeedableRng};
use svdist_camera::{Calibration, Camera, CameraName, Extrinsic, LensRegion};
use svdist_renderer::{GpuScene, Renderer, View};
use svdist_scenes::{Scene, SceneConfig, SceneKind};

use crate::config::{GenerateConfig, nominal_lens};
use crate::error::{DatasetError, Result};
use crate::reader::{DistanceMap, EgoMotion, Entry, LabelMap, RgbImage, Sample, neighbour_motion};
use crate::render::vehicle_at;
use crate::source::SampleSource;
use crate::splits::Split;

/// What to render, and how much to hold at once.
#[derive(Clone, Debug, PartialEq)]
pub struct OnlineConfig {
    /// The world: scene kinds and their configs, mounting poses, render settings, frame rate,
    /// the span of the drive (`start_time`, `frames`) and the lens space whose training region
    /// every lens is drawn from (`lenses.space`). Its dataset-only keys (sequences, splits,
    /// resolution, lens count) are not used.
    pub world: GenerateConfig,
    /// The network's input size: images are rendered at it.
    pub width: u32,
    pub height: u32,
    /// Render frames t − 1 and t + 1 as well (self-supervised modes).
    pub neighbours: bool,
    /// Scenes held at once, and the steps after which every one is replaced.
    pub pool: usize,
    pub renew_every: usize,
    /// Batches rendered ahead of the trainer.
    pub queue: usize,
    pub seed: u64,
}

impl OnlineConfig {
    pub fn new(world: GenerateConfig, width: u32, height: u32, seed: u64) -> OnlineConfig {
        OnlineConfig {
            world,
            width,
            height,
            neighbours: false,
            pool: 8,
            renew_every: 25,
            queue: 2,
            seed,
        }
    }

    pub fn validate(&self) -> Result<()> {
        self.world.validate()?;
        let bad = |key: &str, problem: String| Err(DatasetError::config("online", key, problem));
        if self.width == 0 || self.height == 0 {
            return bad("size", format!("must be positive, got {}×{}", self.width, self.height));
        }
        for (key, v) in [
            ("pool", self.pool),
            ("renew_every", self.renew_every),
            ("queue", self.queue),
        ] {
            if v == 0 {
                return bad(key, "must be at least 1".into());
            }
        }
        self.world
            .lens_space()
            .validate()
            .map_err(|e| DatasetError::config("online", e.field, e.problem))?;
        Ok(())
    }

    /// The instants an image may show: the span of a dataset's sequences, from the earliest
    /// start to the last frame of the latest, kept one frame away from time 0 so that t − 1
    /// exists.
    fn time_span(&self) -> (f64, f64) {
        let w = &self.world;
        let step = 1.0 / w.frame_rate;
        let t0 = w.start_time[0].max(step);
        let t1 = (w.start_time[1] + (w.frames.saturating_sub(1)) as f64 * step).max(t0);
        (t0, t1)
    }
}

/// What element j of step s shows, before anything is rendered.
#[derive(Clone, Debug, PartialEq)]
pub struct Draw {
    /// Index of the scene in the stream of scenes (generation · pool + slot).
    pub scene: u64,
    pub pose: CameraName,
    /// The lens at the nominal size (1280×966); rendered scaled exactly to the network's size.
    pub lens: Camera,
    pub time: f64,
}

/// Stream tags: every draw comes from its own ChaCha8 stream, apart from each other kind of draw.
const ELEMENT_TAG: u64 = 1 << 62;
const SCENE_TAG: u64 = 2 << 62;

fn rng(seed: u64, stream: u64) -> ChaCha8Rng {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(stream);
    rng
}

fn unit(rng: &mut ChaCha8Rng) -> f64 {
    (rng.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
}

/// The draw of element `j` of step `step`: a function of (seed, step, j) and the config only.
pub fn draw(config: &OnlineConfig, step: usize, j: usize) -> Result<Draw> {
    let mut r = rng(config.seed, ELEMENT_TAG | ((step as u64) << 20) | j as u64);
    let generation = (step / config.renew_every) as u64;
    let scene = generation * config.pool as u64 + r.next_u64() % config.pool as u64;
    let pose = CameraName::ALL[(r.next_u64() % 4) as usize];
    let (t0, t1) = config.time_span();
    let time = t0 + (t1 - t0) * unit(&mut r);
    let lens = config
        .world
        .lens_space()
        .draw(LensRegion::Train, &nominal_lens(), &mut r)
        .map_err(|e| DatasetError::config("online", e.field, e.problem))?;
    Ok(Draw {
        scene,
        pose,
        lens,
        time,
    })
}

/// The kind and seed of scene `index` of the stream.
fn scene_of(config: &OnlineConfig, index: u64) -> (SceneKind, u64) {
    let kinds = &config.world.scenes;
    let kind = kinds[(index % kinds.len() as u64) as usize];
    (kind, rng(config.seed, SCENE_TAG | index).next_u64())
}

/// Samples rendered on a thread of their own while training runs.
pub struct OnlineSource {
    config: OnlineConfig,
    scene_configs: Vec<(SceneKind, SceneConfig)>,
    /// A digest of the world's config, for [`SampleSource::describe`].
    world: u64,
    /// The step at which the producer stops rendering ahead.
    end: usize,
    producer: Option<Producer>,
}

struct Producer {
    /// The step and batch size that the next batch in the queue is for.
    next: (usize, usize),
    rx: mpsc::Receiver<Result<Vec<Sample>>>,
    handle: JoinHandle<()>,
}

impl OnlineSource {
    /// Validates the config (nothing is rendered until the first batch is asked for).
    pub fn new(config: OnlineConfig) -> Result<OnlineSource> {
        config.validate()?;
        let scene_configs = config
            .world
            .unique_scene_kinds()
            .into_iter()
            .map(|k| Ok((k, config.world.scene_config(k)?)))
            .collect::<Result<_>>()?;
        let world = toml::to_string(&config.world)
            .map_err(|e| DatasetError::config("online", "world", format!("does not serialise: {e}")))?;
        Ok(OnlineSource {
            world: fnv1a(world.as_bytes()),
            config,
            scene_configs,
            end: usize::MAX,
            producer: None,
        })
    }

    pub fn config(&self) -> &OnlineConfig {
        &self.config
    }

    fn start(&mut self, step: usize, batch_size: usize) {
        self.stop();
        let (tx, rx) = mpsc::sync_channel(self.config.queue);
        let mut worker = Worker {
            config: self.config.clone(),
            scene_configs: self.scene_configs.clone(),
            pool: (0..self.config.pool).map(|_| None).collect(),
        };
        let end = self.end;
        let handle = std::thread::spawn(move || worker.run(step..end, batch_size, tx));
        self.producer = Some(Producer {
            next: (step, batch_size),
            rx,
            handle,
        });
    }

    /// Ends the producer; the message of its panic, if it panicked.
    fn stop(&mut self) -> Option<String> {
        let p = self.producer.take()?;
        // Closing the queue makes the producer's next send fail, so it ends after the batch it
        // is rendering.
        drop(p.rx);
        p.handle.join().err().map(|payload| {
            payload
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| payload.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "a panic".into())
        })
    }
}

impl Drop for OnlineSource {
    fn drop(&mut self) {
        let _ = self.stop();
    }
}

impl SampleSource for OnlineSource {
    fn batch(&mut self, step: usize, batch_size: usize) -> Result<Vec<Sample>> {
        if self.producer.as_ref().is_none_or(|p| p.next != (step, batch_size)) {
            self.start(step, batch_size);
        }
        if step >= self.end {
            return Err(DatasetError::Invalid(format!(
                "the online source was told to end at step {}, asked for step {step}",
                self.end
            )));
        }
        let producer = self.producer.as_mut().expect("started above");
        let Ok(batch) = producer.rx.recv() else {
            let why = self.stop().unwrap_or_else(|| "it ended".into());
            return Err(DatasetError::Invalid(format!("the online renderer stopped: {why}")));
        };
        producer.next = (step + 1, batch_size);
        if batch.is_err() {
            let _ = self.stop();
        }
        batch
    }

    fn end_at(&mut self, step: usize) {
        if step != self.end {
            let _ = self.stop();
            self.end = step;
        }
    }

    fn describe(&self) -> String {
        let c = &self.config;
        format!(
            "online: seed {}, {}×{}, neighbours {}, pool {} renewed every {} steps, world {:016x}",
            c.seed, c.width, c.height, c.neighbours, c.pool, c.renew_every, self.world
        )
    }
}

/// A stable 64-bit digest (FNV-1a): the same text gives the same number on every machine.
fn fnv1a(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325, |h, &b| {
        (h ^ b as u64).wrapping_mul(0x0100_0000_01b3)
    })
}

/// The producer: the renderer and the pool of scenes live on its thread only.
struct Worker {
    config: OnlineConfig,
    scene_configs: Vec<(SceneKind, SceneConfig)>,
    /// Slot i holds scene `index` with index % pool == i, of the current generation or older.
    pool: Vec<Option<(u64, Scene, GpuScene)>>,
}

impl Worker {
    fn run(&mut self, steps: std::ops::Range<usize>, batch_size: usize, tx: mpsc::SyncSender<Result<Vec<Sample>>>) {
        let mut renderer = match Renderer::new(self.config.world.render.settings()) {
            Ok(r) => r,
            Err(e) => {
                let _ = tx.send(Err(e.into()));
                return;
            }
        };
        for step in steps {
            let batch = (0..batch_size)
                .map(|j| self.sample(&mut renderer, step, j))
                .collect::<Result<Vec<Sample>>>();
            let failed = batch.is_err();
            if tx.send(batch).is_err() || failed {
                return;
            }
        }
    }

    /// Scene `index`, generated and uploaded where its slot holds another.
    fn scene(&mut self, renderer: &Renderer, index: u64) -> Result<&(u64, Scene, GpuScene)> {
        let slot = (index % self.config.pool as u64) as usize;
        if self.pool[slot].as_ref().is_none_or(|(i, _, _)| *i != index) {
            // The old scene goes first, so that at most `pool` scenes are held.
            self.pool[slot] = None;
            let (kind, seed) = scene_of(&self.config, index);
            let config = &self
                .scene_configs
                .iter()
                .find(|(k, _)| *k == kind)
                .expect("every kind in use has a config")
                .1;
            let scene = svdist_scenes::generate(config, seed)?;
            let gpu = renderer.upload(&scene)?;
            self.pool[slot] = Some((index, scene, gpu));
        }
        Ok(self.pool[slot].as_ref().expect("filled above"))
    }

    fn sample(&mut self, renderer: &mut Renderer, step: usize, j: usize) -> Result<Sample> {
        let d = draw(&self.config, step, j)?;
        let c = &self.config;
        let (w, h) = (c.width, c.height);
        let neighbours = c.neighbours;
        let dt = 1.0 / c.world.frame_rate;
        let extrinsic = c.world.mounts.get(d.pose).pose();
        let camera = d
            .lens
            .resized(w, h)
            .map_err(|e| DatasetError::config("online", "size", format!("the lens does not scale to {w}×{h}: {e}")))?;
        let calibration = Calibration {
            name: d.pose.as_str().to_owned(),
            extrinsic: Extrinsic::from_pose(&extrinsic),
            camera,
        };
        let extrinsic = calibration.extrinsic.pose();
        let (_, scene, gpu) = self.scene(renderer, d.scene)?;
        let mut render = |t: f64| {
            let view = View {
                lens: &calibration.camera,
                camera_to_world: scene.ego.trajectory.pose_at(t) * extrinsic,
            };
            let frame = renderer.render_one(gpu, scene, t, view)?;
            let what = format!("a training image of scene {} at t = {t} s", d.scene);
            crate::render::refuse_blank(&frame, &renderer.adapter(), what)?;
            Ok::<_, DatasetError>(frame)
        };
        let frame = render(d.time)?;
        let rgb = |data: Vec<u8>| RgbImage {
            width: w,
            height: h,
            data,
        };
        let (previous, next) = if neighbours {
            (Some(rgb(render(d.time - dt)?.rgb)), Some(rgb(render(d.time + dt)?.rgb)))
        } else {
            (None, None)
        };
        let here = vehicle_at(scene, d.time);
        let ego = if neighbours {
            let motion = |t: f64| neighbour_motion(&here, &vehicle_at(scene, t), extrinsic);
            EgoMotion::new(&here, Some(motion(d.time - dt)), Some(motion(d.time + dt)))
        } else {
            EgoMotion::new(&here, None, None)
        };
        let label = |data| LabelMap {
            width: w,
            height: h,
            data,
        };
        Ok(Sample {
            entry: Entry {
                name: format!("online-{step:08}-{j:03}_{}", d.pose.as_str()),
                frame: (step as u64) << 20 | j as u64,
                camera: d.pose,
                sequence: None,
                lens_set: None,
                split: Some(Split::Train),
                next: None,
            },
            semantics: Some(label(frame.class)),
            instances: Some(LabelMap {
                width: w,
                height: h,
                data: frame.instance,
            }),
            distance: Some(DistanceMap {
                width: w,
                height: h,
                distance: frame.distance,
                valid: frame.valid,
            }),
            image: rgb(frame.rgb),
            previous,
            next,
            calibration,
            ego: Some(ego),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::Preset;

    fn config() -> OnlineConfig {
        OnlineConfig::new(GenerateConfig::preset(Preset::Tiny), 64, 64, 7)
    }

    #[test]
    fn draws_are_a_function_of_seed_step_and_index() {
        let c = config();
        assert_eq!(draw(&c, 5, 2).unwrap(), draw(&c, 5, 2).unwrap());
        assert_ne!(draw(&c, 5, 2).unwrap(), draw(&c, 5, 3).unwrap());
        assert_ne!(draw(&c, 5, 2).unwrap(), draw(&c, 6, 2).unwrap());
        let other = OnlineConfig { seed: 8, ..c.clone() };
        assert_ne!(draw(&c, 5, 2).unwrap(), draw(&other, 5, 2).unwrap());
        // Scenes are renewed on schedule: a generation's draws come from its own pool.
        for step in [0, 24, 25, 60] {
            let d = draw(&c, step, 0).unwrap();
            assert_eq!(d.scene / c.pool as u64, (step / c.renew_every) as u64);
        }
    }

    #[test]
    fn training_draws_never_land_in_a_test_region() {
        let c = config();
        let space = c.world.lens_space();
        let nominal = nominal_lens();
        let (t0, t1) = c.time_span();
        let mut poses = [0; 4];
        for step in 0..200 {
            for j in 0..4 {
                let d = draw(&c, step, j).unwrap();
                let svdist_camera::Intrinsics::RadialPoly(lens) = d.lens.intrinsics() else {
                    panic!("online lenses are radial polynomials");
                };
                assert_eq!(
                    space.region_of(&nominal, lens),
                    Some(LensRegion::Train),
                    "step {step}, element {j}: {lens:?}"
                );
                assert!((t0..=t1).contains(&d.time));
                poses[d.pose.index()] += 1;
            }
        }
        assert!(poses.iter().all(|&n| n > 150), "every pose is drawn: {poses:?}");
    }
}
