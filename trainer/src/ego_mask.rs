//! The ego mask: the pixels of the own car's body, which is not part of the scene. It keeps the
//! body out of the photometric loss (the paper's ego mask) and out of the metrics. Known where
//! the dataset says where the body is (an svdist dataset's instance map and the body's id in the
//! vehicle data); everywhere else every pixel counts.

use burn::prelude::*;
use svdist_datasets::Sample;

use crate::data::Item;

/// Per pixel, true where it may count (not the own car's body); None where the sample does not
/// say where the body is.
pub fn of_sample(sample: &Sample) -> Option<Vec<bool>> {
    let body = sample.ego.as_ref().and_then(|e| e.body_instance);
    sample
        .instances
        .as_ref()
        .zip(body)
        .map(|(map, id)| map.data.iter().map(|&i| i != id).collect())
}

/// The ego mask of a batch, `[b, 1, h, w]` (1 = may count; all ones where unknown).
pub fn tensor(items: &[&Item], device: &Device) -> Tensor<4> {
    let (w, h) = items[0].size();
    let (w, h) = (w as usize, h as usize);
    let data: Vec<f32> = items
        .iter()
        .flat_map(|it| match &it.ego_mask {
            Some(m) => m.iter().map(|&v| v as u8 as f32).collect::<Vec<_>>(),
            None => vec![1.0; w * h],
        })
        .collect();
    Tensor::from_data(TensorData::new(data, [items.len(), 1, h, w]), device)
}

/// The pixels the metrics count: valid ground truth that is not the own car's body. The body is
/// not part of the scene (WoodScape's evaluations mask it too), a self-supervised network cannot
/// learn it (the ego mask keeps it out of the photometric loss), and at well under a metre it
/// would dominate Abs Rel.
pub fn scene_pixels(item: &Item) -> Vec<bool> {
    match &item.ego_mask {
        Some(keep) => item.valid.iter().zip(keep).map(|(v, k)| *v && *k).collect(),
        None => item.valid.clone(),
    }
}
