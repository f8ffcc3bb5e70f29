//! Evaluation of a trained run on a split: the seven metrics per camera and overall, optionally
//! with median scaling.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use burn::prelude::*;
use serde::{Deserialize, Serialize};
use svdist_datasets::{Dataset, Filter, Split};

use crate::data::{Item, ItemOptions, batch, load_items_with};
use crate::ego_mask::scene_pixels;
use crate::error::TrainError;
use crate::metrics::{DistanceMetrics, FISHEYE_CAP, IouAccumulator, MetricAccumulator, PINHOLE_CAP};
use crate::model::DistanceNet;
use crate::training::{TrainConfig, checkpoint_model, intact_checkpoint, run_config};

/// A run's newest intact weights, on `device`, ready for inference: the checkpoint's files are
/// checked against their SHA-256 first, and a damaged checkpoint gives way to the previous one
/// ([`intact_checkpoint`]).
pub fn load_model(run: &Path, device: &Device) -> Result<(TrainConfig, DistanceNet), TrainError> {
    let (_, config) = run_config(run)?;
    let checkpoint = intact_checkpoint(run)?;
    let model = checkpoint_model(&checkpoint, &config.model, device)?;
    Ok((config, model.valid()))
}

/// The cap the metrics use for a lens: 80 m for a pinhole, 40 m for every fisheye model.
pub fn cap_for(item: &Item) -> f32 {
    if item.lens.model_name() == "pinhole" {
        PINHOLE_CAP
    } else {
        FISHEYE_CAP
    }
}

#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct EvalReport {
    pub run: PathBuf,
    pub data: PathBuf,
    pub split: String,
    pub median_scaling: bool,
    pub overall: DistanceMetrics,
    pub per_camera: BTreeMap<String, DistanceMetrics>,
    /// Semantic mIoU, for a network with the semantic decoder.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub miou: Option<f64>,
}

/// Predicted distance for items, in batches, on `device`.
pub fn predict_items(model: &DistanceNet, items: &[&Item], batch_size: usize, device: &Device) -> Vec<Vec<f32>> {
    predict_all(model, items, batch_size, device).0
}

/// Predicted distance and, for a network with the semantic decoder, class maps.
pub fn predict_all(
    model: &DistanceNet,
    items: &[&Item],
    batch_size: usize,
    device: &Device,
) -> (Vec<Vec<f32>>, Option<Vec<Vec<u8>>>) {
    let mut distance = Vec::with_capacity(items.len());
    let mut classes: Option<Vec<Vec<u8>>> = model.has_semantics().then(Vec::new);
    for chunk in items.chunks(batch_size.max(1)) {
        let b = batch(chunk, device);
        let out = model.forward_all(b.image, b.ct);
        let pred = out.distance.into_data().try_to_vec::<f32>().expect("f32 output");
        let per = pred.len() / chunk.len();
        distance.extend(pred.chunks(per).map(<[f32]>::to_vec));
        if let (Some(all), Some(logits)) = (classes.as_mut(), out.semantic) {
            let ids = logits
                .argmax(1)
                .into_data()
                .convert::<i64>()
                .try_to_vec::<i64>()
                .expect("class ids");
            all.extend(ids.chunks(per).map(|c| c.iter().map(|&i| i as u8).collect()));
        }
    }
    (distance, classes)
}

pub fn evaluate(
    run: &Path,
    data: &Path,
    split: Split,
    median_scaling: bool,
    device: &Device,
) -> Result<EvalReport, TrainError> {
    evaluate_filter(run, data, &Filter::split(split), split.as_str(), median_scaling, device)
}

/// [`evaluate`] on the images `filter` selects; `label` names them in the report (a split's name).
pub fn evaluate_filter(
    run: &Path,
    data: &Path,
    filter: &Filter,
    label: &str,
    median_scaling: bool,
    device: &Device,
) -> Result<EvalReport, TrainError> {
    let (config, model) = load_model(run, device)?;
    let dataset = Dataset::open(data)?;
    let entries = dataset.select(filter);
    if entries.is_empty() {
        return Err(TrainError::Data(format!("{}: no images in {label}", data.display())));
    }
    let semantics = model.has_semantics() && dataset.kind == svdist_datasets::DatasetKind::Svdist;
    let what = ItemOptions {
        neighbours: false,
        semantics,
        camera_input: config.model.input(),
    };
    let items = load_items_with(&dataset, &entries, config.width, config.height, what)?;
    let refs: Vec<&Item> = items.iter().collect();
    let (preds, classes) = predict_all(&model, &refs, config.batch_size, device);
    let mut iou = IouAccumulator::default();
    if let Some(classes) = &classes {
        for (item, pred) in items.iter().zip(classes) {
            if let Some(gt) = &item.semantics {
                iou.add(pred, gt);
            }
        }
    }
    let mut overall = MetricAccumulator::default();
    let mut per_camera: BTreeMap<String, MetricAccumulator> = BTreeMap::new();
    for (item, pred) in items.iter().zip(&preds) {
        let mut acc = MetricAccumulator::default();
        acc.add(pred, &item.distance, &scene_pixels(item), cap_for(item), median_scaling);
        overall.merge(&acc);
        per_camera
            .entry(item.camera.as_str().to_owned())
            .or_default()
            .merge(&acc);
    }
    Ok(EvalReport {
        run: run.to_owned(),
        data: data.to_owned(),
        split: label.to_owned(),
        median_scaling,
        overall: overall.finish(),
        per_camera: per_camera.into_iter().map(|(k, v)| (k, v.finish())).collect(),
        miou: iou.miou(),
    })
}

impl EvalReport {
    /// A markdown table: one row per camera and the overall row.
    pub fn table(&self) -> String {
        let mut s =
            String::from("| camera | images | Abs Rel | Sq Rel | RMSE | RMSE log | δ<1.25 | δ<1.25² | δ<1.25³ |\n");
        s.push_str("|---|---|---|---|---|---|---|---|---|\n");
        let row = |name: &str, m: &DistanceMetrics| {
            let v = m.values();
            format!(
                "| {name} | {} | {:.3} | {:.3} | {:.3} | {:.3} | {:.3} | {:.3} | {:.3} |\n",
                m.images, v[0], v[1], v[2], v[3], v[4], v[5], v[6]
            )
        };
        for (name, m) in &self.per_camera {
            s.push_str(&row(name, m));
        }
        s.push_str(&row("all", &self.overall));
        if let Some(m) = self.miou {
            s.push_str(&format!("\nsemantic mIoU: {m:.3}\n"));
        }
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use svdist_camera::{Camera, CameraName, RadialPoly};

    #[test]
    fn the_own_body_does_not_count() {
        let camera = Camera::new(RadialPoly::WOODSCAPE_FRONT).unwrap().resized(4, 1).unwrap();
        let item = Item {
            name: "x".into(),
            camera: CameraName::RV,
            lens_set: None,
            image: vec![0.0; 12],
            ct: Default::default(),
            // A body pixel at 0.5 m that a prediction of 5 m gets badly wrong.
            distance: vec![5.0, 5.0, 0.5, 0.0],
            valid: vec![true, true, true, false],
            lens: camera,
            semantics: None,
            ego_mask: Some(vec![true, true, false, true]),
            previous: None,
            next: None,
        };
        assert_eq!(scene_pixels(&item), [true, true, false, false]);
        let mut acc = MetricAccumulator::default();
        acc.add(&[5.0; 4], &item.distance, &scene_pixels(&item), FISHEYE_CAP, false);
        assert_eq!(acc.finish().abs_rel, 0.0);
        let unmasked = Item { ego_mask: None, ..item };
        assert_eq!(scene_pixels(&unmasked), unmasked.valid);
    }
}
