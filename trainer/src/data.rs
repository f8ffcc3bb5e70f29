//! From samples (of any [`svdist_datasets::SampleSource`]) to tensors: images normalised, ground
//! truth, validity, and the camera input at every scale the network needs, computed exactly from
//! each sample's calibration; for
//! self-supervised training also the neighbouring frames, the ego motion, semantic labels and
//! the ego mask.

use burn::prelude::*;
use svdist_camera::{Camera, CameraName, Pose};
use svdist_datasets::reader::NeighbourMotion;
use svdist_datasets::{Dataset, Entry, LoadOptions, Sample};

use crate::camera_input::{CameraChannels, CameraInput, CameraTensors, camera_channels, camera_tensors};
use crate::error::TrainError;
use crate::model::SIZE_MULTIPLE;

/// ImageNet-style normalisation, as monodepth's encoders expect: [`normalise`] maps x ∈ [0, 1] to
/// (x − IMAGE_MEAN)/IMAGE_STD, [`crate::losses::unit_range`] back.
pub const IMAGE_MEAN: f64 = 0.45;
pub const IMAGE_STD: f64 = 0.225;

/// One image at the network's size, in host memory.
#[derive(Clone, Debug)]
pub struct Item {
    pub name: String,
    pub camera: CameraName,
    /// The lens set (svdist datasets).
    pub lens_set: Option<usize>,
    /// `[3][h][w]`, normalised.
    pub image: Vec<f32>,
    /// The camera input at 1/2^k of the size, k = 0..=4, each `[6][h/2^k][w/2^k]`.
    pub ct: CameraChannels,
    /// Metres, 0 where not valid.
    pub distance: Vec<f32>,
    pub valid: Vec<bool>,
    /// The lens at the network's size.
    pub lens: Camera,
    /// WoodScape class ids, when loaded.
    pub semantics: Option<Vec<u8>>,
    /// 1 where a pixel may count in the photometric loss: not the own car's body (the paper's
    /// ego mask, [`crate::ego_mask`]). None where the dataset does not say where the body is.
    pub ego_mask: Option<Vec<bool>>,
    /// Frames t − 1 and t + 1 of the same camera, when loaded.
    pub previous: Option<Source>,
    pub next: Option<Source>,
}

/// A source frame of view synthesis.
#[derive(Clone, Debug)]
pub struct Source {
    /// `[3][h][w]`, normalised.
    pub image: Vec<f32>,
    /// Maps points of the target camera frame into the source's (from the ground-truth ego poses).
    pub camera_to_source: Option<Pose>,
    /// Metres the vehicle travelled between the frames, from the ego speeds and timestamps
    /// alone (what a real car's odometry gives): ½(v_t + v_t')·|Δt|.
    pub travelled: f64,
}

impl Source {
    fn new(image: &svdist_datasets::reader::RgbImage, motion: Option<&NeighbourMotion>, speed_kmh: f64) -> Source {
        Source {
            image: normalise(&image.data, image.width, image.height),
            camera_to_source: motion.and_then(|m| m.camera_to_neighbour),
            travelled: motion.map_or(0.0, |m| 0.5 * (speed_kmh + m.speed_kmh) / 3.6 * m.dt.abs()),
        }
    }
}

/// What to read besides the image, C_t and (where the dataset has it) distance.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct ItemOptions {
    /// t − 1 and t + 1, with the ego motion.
    pub neighbours: bool,
    pub semantics: bool,
    /// What the camera channels carry.
    pub camera_input: CameraInput,
}

pub fn check_size(width: u32, height: u32) -> Result<(), TrainError> {
    if width == 0 || height == 0 || !width.is_multiple_of(SIZE_MULTIPLE) || !height.is_multiple_of(SIZE_MULTIPLE) {
        return Err(TrainError::Config(format!(
            "the network size must be a positive multiple of {SIZE_MULTIPLE} in both directions, got {width}×{height}"
        )));
    }
    Ok(())
}

pub fn normalise(rgb: &[u8], width: u32, height: u32) -> Vec<f32> {
    let n = (width * height) as usize;
    let mut out = vec![0.0f32; 3 * n];
    for i in 0..n {
        for c in 0..3 {
            out[c * n + i] = (rgb[3 * i + c] as f32 / 255.0 - IMAGE_MEAN as f32) / IMAGE_STD as f32;
        }
    }
    out
}

/// One channel value of a [`normalise`]d image back in [0, 1] (unclamped).
pub fn unnormalise(x: f32) -> f32 {
    x * IMAGE_STD as f32 + IMAGE_MEAN as f32
}

impl Item {
    pub fn from_sample(sample: Sample, input: CameraInput) -> Result<Item, TrainError> {
        let ego_mask = crate::ego_mask::of_sample(&sample);
        let camera = sample.calibration.camera;
        let (w, h) = camera.size();
        let (distance, valid) = match sample.distance {
            Some(d) => (d.distance, d.valid),
            None => (vec![0.0; (w * h) as usize], vec![false; (w * h) as usize]),
        };
        let speed = sample.ego.as_ref().map_or(0.0, |e| e.speed_kmh);
        let motion = |next: bool| {
            sample
                .ego
                .as_ref()
                .and_then(|e| if next { e.next.as_ref() } else { e.previous.as_ref() })
        };
        Ok(Item {
            semantics: sample.semantics.map(|m| m.data),
            ego_mask,
            previous: sample.previous.as_ref().map(|i| Source::new(i, motion(false), speed)),
            next: sample.next.as_ref().map(|i| Source::new(i, motion(true), speed)),
            name: sample.entry.name.clone(),
            camera: sample.entry.camera,
            lens_set: sample.entry.lens_set,
            image: normalise(&sample.image.data, w, h),
            ct: camera_channels(&camera, input)?,
            distance,
            valid,
            lens: camera,
        })
    }

    pub fn size(&self) -> (u32, u32) {
        self.lens.size()
    }
}

/// Reads and resizes entries to the network's size (in parallel): image, C_t and distance.
/// For another camera input, [`load_items_with`].
pub fn load_items(dataset: &Dataset, entries: &[&Entry], width: u32, height: u32) -> Result<Vec<Item>, TrainError> {
    load_items_with(dataset, entries, width, height, ItemOptions::default())
}

/// [`load_items`], with neighbours and semantics as asked. Distance is read where the dataset
/// has it (a real WoodScape layout has none).
pub fn load_items_with(
    dataset: &Dataset,
    entries: &[&Entry],
    width: u32,
    height: u32,
    what: ItemOptions,
) -> Result<Vec<Item>, TrainError> {
    use rayon::prelude::*;
    let options = LoadOptions {
        size: Some((width, height)),
        neighbours: what.neighbours,
        semantics: what.semantics,
        distance: dataset.kind == svdist_datasets::DatasetKind::Svdist,
        // The instance map is only needed to find the own car's body (the ego mask).
        instances: dataset.kind == svdist_datasets::DatasetKind::Svdist,
    };
    entries
        .par_iter()
        .map(|e| {
            let sample = dataset.load(e, &options)?;
            Item::from_sample(sample, what.camera_input)
        })
        .collect()
}

/// A batch on the device.
pub struct Batch {
    pub image: Tensor<4>,
    pub ct: CameraTensors,
    pub distance: Tensor<4>,
    pub valid: Tensor<4>,
}

pub fn batch(items: &[&Item], device: &Device) -> Batch {
    let (w, h) = items[0].size();
    let (w, h) = (w as usize, h as usize);
    let b = items.len();
    let stack = |f: &dyn Fn(&Item) -> Vec<f32>, c: usize, hh: usize, ww: usize| {
        let data: Vec<f32> = items.iter().flat_map(|it| f(it)).collect();
        Tensor::<4>::from_data(TensorData::new(data, [b, c, hh, ww]), device)
    };
    let ct = camera_tensors(&items.iter().map(|it| &it.ct).collect::<Vec<_>>(), w, h, device);
    Batch {
        image: stack(&|it| it.image.clone(), 3, h, w),
        ct,
        distance: stack(&|it| it.distance.clone(), 1, h, w),
        valid: stack(&|it| it.valid.iter().map(|&v| v as u8 as f32).collect(), 1, h, w),
    }
}

/// One source slot (t − 1 or t + 1) of a batch.
pub struct SourceBatch {
    /// `[b, 3, h, w]`, normalised; an item without this source repeats its target here.
    pub image: Tensor<4>,
    /// `[b, 1, 1, 1]`: 1 where the item has this source.
    pub present: Tensor<4>,
    /// T_{t→t'} from the ground-truth ego poses, when every item has it.
    pub ground_truth: Option<(Tensor<3>, Tensor<2>)>,
    /// Metres travelled (from speed and timestamps), `[b]`.
    pub travelled: Tensor<1>,
}

/// The source slot `next` (t + 1) or not (t − 1) of a batch; None when no item has it.
pub fn source_batch(items: &[&Item], next: bool, device: &Device) -> Option<SourceBatch> {
    fn pick(it: &Item, next: bool) -> Option<&Source> {
        if next { it.next.as_ref() } else { it.previous.as_ref() }
    }
    if items.iter().all(|it| pick(it, next).is_none()) {
        return None;
    }
    let (w, h) = items[0].size();
    let (w, h, b) = (w as usize, h as usize, items.len());
    let image: Vec<f32> = items
        .iter()
        .flat_map(|it| pick(it, next).map_or(it.image.clone(), |s| s.image.clone()))
        .collect();
    let present: Vec<f32> = items.iter().map(|it| pick(it, next).is_some() as u8 as f32).collect();
    let poses: Option<Vec<Pose>> = items
        .iter()
        .map(|it| pick(it, next).and_then(|s| s.camera_to_source))
        .collect();
    let travelled: Vec<f32> = items
        .iter()
        .map(|it| pick(it, next).map_or(0.0, |s| s.travelled as f32))
        .collect();
    Some(SourceBatch {
        image: Tensor::from_data(TensorData::new(image, [b, 3, h, w]), device),
        present: Tensor::from_data(TensorData::new(present, [b, 1, 1, 1]), device),
        ground_truth: poses.map(|p| crate::view_synthesis::pose_tensors(&p, device)),
        travelled: Tensor::from_data(TensorData::new(travelled, [b]), device),
    })
}
