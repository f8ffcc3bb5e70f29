//! From the datasets reader to tensors: images normalised, ground truth, validity, and C_t at
//! every scale the network needs, computed exactly from each sample's calibration.

use burn::prelude::*;
use svdist_camera::{Camera, CameraName, CameraTensor};
use svdist_datasets::{Dataset, Entry, LoadOptions, Sample};

use crate::error::TrainError;
use crate::model::{CT_CHANNELS, CameraTensors, SIZE_MULTIPLE};

/// ImageNet-style normalisation, as monodepth's encoders expect.
const MEAN: f32 = 0.45;
const STD: f32 = 0.225;

/// One image at the network's size, in host memory.
#[derive(Clone, Debug)]
pub struct Item {
    pub name: String,
    pub camera: CameraName,
    pub lens: Option<usize>,
    /// `[3][h][w]`, normalised.
    pub image: Vec<f32>,
    /// C_t at 1/2^k of the size, k = 0..=4, each `[6][h/2^k][w/2^k]`.
    pub ct: [Vec<f32>; 5],
    /// Metres, 0 where not valid.
    pub distance: Vec<f32>,
    pub valid: Vec<bool>,
    /// The calibration at the network's size.
    pub lens_model: Camera,
}

pub fn check_size(width: u32, height: u32) -> Result<(), TrainError> {
    if width == 0 || height == 0 || !width.is_multiple_of(SIZE_MULTIPLE) || !height.is_multiple_of(SIZE_MULTIPLE) {
        return Err(TrainError::Config(format!(
            "the network size must be a positive multiple of {SIZE_MULTIPLE} in both directions, got {width}×{height}"
        )));
    }
    Ok(())
}

/// C_t of a lens at the five scales, from the calibration scaled exactly to each.
pub fn camera_tensors(camera: &Camera) -> Result<[Vec<f32>; 5], TrainError> {
    let (w, h) = camera.size();
    let mut out: [Vec<f32>; 5] = Default::default();
    for (k, slot) in out.iter_mut().enumerate() {
        let t = CameraTensor::at_size(camera, w >> k, h >> k).map_err(|e| TrainError::Data(e.to_string()))?;
        *slot = t.data;
    }
    Ok(out)
}

pub fn normalise(rgb: &[u8], width: u32, height: u32) -> Vec<f32> {
    let n = (width * height) as usize;
    let mut out = vec![0.0f32; 3 * n];
    for i in 0..n {
        for c in 0..3 {
            out[c * n + i] = (rgb[3 * i + c] as f32 / 255.0 - MEAN) / STD;
        }
    }
    out
}

impl Item {
    pub fn from_sample(sample: Sample) -> Result<Item, TrainError> {
        let camera = sample.calibration.camera;
        let (w, h) = camera.size();
        let (distance, valid) = match sample.distance {
            Some(d) => (d.distance, d.valid),
            None => (vec![0.0; (w * h) as usize], vec![false; (w * h) as usize]),
        };
        Ok(Item {
            name: sample.entry.name.clone(),
            camera: sample.entry.camera,
            lens: sample.entry.lens,
            image: normalise(&sample.image.data, w, h),
            ct: camera_tensors(&camera)?,
            distance,
            valid,
            lens_model: camera,
        })
    }

    pub fn size(&self) -> (u32, u32) {
        self.lens_model.size()
    }
}

/// Reads and resizes entries to the network's size (in parallel).
pub fn load_items(dataset: &Dataset, entries: &[&Entry], width: u32, height: u32) -> Result<Vec<Item>, TrainError> {
    use rayon::prelude::*;
    let options = LoadOptions {
        size: Some((width, height)),
        neighbours: false,
        semantics: false,
        distance: true,
        instances: false,
    };
    entries
        .par_iter()
        .map(|e| {
            let sample = dataset
                .load(e, &options)
                .map_err(|err| TrainError::Data(err.to_string()))?;
            Item::from_sample(sample)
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
    let ct = std::array::from_fn(|k| stack(&|it| it.ct[k].clone(), CT_CHANNELS, h >> k, w >> k));
    Batch {
        image: stack(&|it| it.image.clone(), 3, h, w),
        ct,
        distance: stack(&|it| it.distance.clone(), 1, h, w),
        valid: stack(&|it| it.valid.iter().map(|&v| v as u8 as f32).collect(), 1, h, w),
    }
}
