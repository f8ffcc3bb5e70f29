//! `predict`: one image and its calibration in, a distance map out, at the image's own size.

use std::path::Path;

use burn::prelude::*;
use burn::tensor::module::interpolate;
use burn::tensor::ops::{InterpolateMode, InterpolateOptions};
use svdist_camera::{Calibration, CameraName};
use svdist_datasets::codec::decode_png;
use svdist_datasets::resize::resize_u8;

use crate::camera_input::camera_channels;
use crate::data::{Item, batch, normalise};
use crate::error::TrainError;
use crate::eval::load_model;

/// Distance in metres at the image's size, row-major.
pub struct Prediction {
    pub width: u32,
    pub height: u32,
    pub distance: Vec<f32>,
}

pub fn predict(run: &Path, image: &Path, calibration: &Path, device: &Device) -> Result<Prediction, TrainError> {
    let (config, model) = load_model(run, device)?;
    let bytes = std::fs::read(image).map_err(|e| TrainError::io(image, e))?;
    let rgb = decode_png(&bytes, image)?.to_rgb8();
    let (w, h) = rgb.dimensions();
    let cal = Calibration::load(calibration)?;
    if cal.camera.size() != (w, h) {
        let (cw, ch) = cal.camera.size();
        return Err(TrainError::Data(format!(
            "{}: the calibration is for {cw}×{ch} images, but {} is {w}×{h}",
            calibration.display(),
            image.display()
        )));
    }
    let (nw, nh) = (config.width, config.height);
    let camera = cal.camera.resized(nw, nh)?;
    let small = resize_u8(rgb.as_raw(), w, h, 3, nw, nh);
    let n = (nw * nh) as usize;
    let item = Item {
        name: image.display().to_string(),
        camera: cal.name.parse().unwrap_or(CameraName::FV),
        lens_set: None,
        image: normalise(&small, nw, nh),
        ct: camera_channels(&camera, config.model.input())?,
        distance: vec![0.0; n],
        valid: vec![false; n],
        lens: camera,
        semantics: None,
        ego_mask: None,
        previous: None,
        next: None,
    };
    let b = batch(&[&item], device);
    let d = model.forward(b.image, b.ct);
    let d = interpolate(
        d,
        InterpolateOptions::new(InterpolateMode::Bilinear).with_output_size([h as usize, w as usize]),
    );
    let distance = d
        .into_data()
        .try_to_vec::<f32>()
        .map_err(|e| TrainError::Data(format!("{e:?}")))?;
    Ok(Prediction {
        width: w,
        height: h,
        distance,
    })
}
