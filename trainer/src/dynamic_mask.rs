//! μ_t, the dynamic-object mask of SVDistNet ("Dealing With Dynamic Objects", eq. semantic_mask):
//! 1 where neither the target's segmentation M_t nor the source's segmentation warped to the
//! target, M_{t'→t}, shows a class of S_DC; 0 elsewhere. Moving objects break the static-world
//! assumption of view synthesis, so their pixels must not teach the distance network; the warped
//! source labels catch the places a moving object covered in the source frame, which the target's
//! labels alone miss.

use burn::prelude::*;
use svdist_datasets::reader::LabelMap;
use svdist_scenes::SemanticClass;

/// S_DC by default: WoodScape's classes that may move ([`SemanticClass::is_dynamic`]): person 4,
/// rider 5, vehicles 6, bicycle 7, motorcycle 8.
pub const S_DC: [u8; 5] = [
    SemanticClass::Person as u8,
    SemanticClass::Rider as u8,
    SemanticClass::Vehicles as u8,
    SemanticClass::Bicycle as u8,
    SemanticClass::Motorcycle as u8,
];

/// 1 where the class id of `labels` (`[n, 1, h, w]`, ids as floats) is in `classes`, else 0.
pub fn in_classes(labels: Tensor<4>, classes: &[u8]) -> Tensor<4> {
    classes.iter().fold(labels.zeros_like(), |hit, &c| {
        hit + labels.clone().equal_elem(c as f32).float()
    })
}

/// μ_t from M_t and M_{t'→t} (both `[n, 1, h, w]` class ids; the warped one from
/// `view_synthesis::warp_nearest`, since ids must not be interpolated). With several source
/// frames there is one μ_t per source.
pub fn mu_t(m_t: Tensor<4>, m_warped: Tensor<4>, s_dc: &[u8]) -> Tensor<4> {
    let keep = |m: Tensor<4>| in_classes(m, s_dc).neg().add_scalar(1.0);
    keep(m_t) * keep(m_warped)
}

/// A label map as a `[1, 1, h, w]` tensor of class ids.
pub fn labels_tensor(labels: &LabelMap<u8>, device: &Device) -> Tensor<4> {
    let data: Vec<f32> = labels.data.iter().map(|&c| c as f32).collect();
    Tensor::from_data(
        TensorData::new(data, [1, 1, labels.height as usize, labels.width as usize]),
        device,
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn s_dc_is_the_dynamic_classes() {
        let dynamic: Vec<u8> = SemanticClass::ALL
            .into_iter()
            .filter(|c| c.is_dynamic())
            .map(SemanticClass::id)
            .collect();
        assert_eq!(dynamic, S_DC);
    }

    #[test]
    fn mu_t_is_zero_where_either_map_shows_a_dynamic_class() {
        let device = Device::flex();
        let t = |v: [f32; 6]| Tensor::<1>::from_floats(v, &device).reshape([1, 1, 2, 3]);
        // road, car, person | curb, void, sign  against  road, road, road | bicycle, void, rider
        let mu = mu_t(t([1., 6., 4., 3., 0., 9.]), t([1., 1., 1., 7., 0., 5.]), &S_DC);
        assert_eq!(
            mu.into_data().try_to_vec::<f32>().unwrap(),
            vec![1., 0., 0., 0., 1., 0.]
        );
    }
}
