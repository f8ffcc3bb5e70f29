//! A convolution of features joined with the camera input, `conv(cat(x, C_t))`, computed as
//! `conv(x, W_x) + conv(C_t, W_ct)`: the layer's one weight, split by input channel.
//!
//! It is the same layer with the same parameters (a checkpoint does not see the difference) and
//! the same function up to float rounding. What changes is the work: C_t needs no gradient, so
//! the backward pass computes no input gradient for its six channels, and no joined copy of the
//! activations is made going forward (the `cat`) or backward (slicing the gradient apart).

use burn::module::Param;
use burn::nn::PaddingConfig2d;
use burn::nn::conv::Conv2d;
use burn::prelude::*;
use burn::tensor::module::conv2d;
use burn::tensor::ops::ConvOptions;

/// `conv.forward(cat([x, ct], 1))`, without the cat. A convolution this split does not fit (groups,
/// padding other than explicit, channels that do not add up) takes the cat.
pub fn conv_joined(conv: &Conv2d, x: Tensor<4>, ct: Tensor<4>) -> Tensor<4> {
    let [co, joined, _, _] = conv.weight.dims();
    let (c, c_ct) = (x.dims()[1], ct.dims()[1]);
    let padding = match conv.padding {
        PaddingConfig2d::Explicit(top, left, bottom, right) => Some([(top, bottom), (left, right)]),
        _ => None,
    };
    let Some(padding) = padding.filter(|_| conv.groups == 1 && c + c_ct == joined) else {
        return conv.forward(Tensor::cat(vec![x, ct], 1));
    };
    let options = ConvOptions::new_with_padding(conv.stride, padding, conv.dilation, 1);
    let weight = conv.weight.val();
    let bias = conv.bias.as_ref().map(Param::val);
    let features = conv2d(x, weight.clone().slice([0..co, 0..c]), bias, options.clone());
    features + conv2d(ct, weight.slice([0..co, c..joined]), None, options)
}

#[cfg(test)]
mod tests {
    use burn::nn::conv::Conv2dConfig;
    use burn::tensor::{Distribution, Gradients};

    use super::*;

    fn values<const D: usize>(t: Tensor<D>) -> Vec<f32> {
        t.into_data().convert::<f32>().try_to_vec::<f32>().unwrap()
    }

    fn random<const D: usize>(shape: [usize; D], device: &Device) -> Tensor<D> {
        Tensor::random(shape, Distribution::Normal(0.0, 1.0), device)
    }

    /// The largest difference relative to the largest magnitude.
    fn relative(a: &[f32], b: &[f32]) -> f32 {
        assert_eq!(a.len(), b.len());
        let scale = a.iter().fold(1e-6f32, |m, v| m.max(v.abs()));
        a.iter().zip(b).fold(0.0f32, |m, (x, y)| m.max((x - y).abs())) / scale
    }

    fn grad<const D: usize>(t: &Tensor<D>, grads: &Gradients) -> Vec<f32> {
        values(t.grad(grads).expect("tracked"))
    }

    #[test]
    fn the_split_layer_is_the_joined_layer_with_its_gradients() {
        let device = Device::flex().autodiff();
        device.seed(11);
        // (kernel, stride, padding, bias): the encoder's 3×3 and 1×1 stride-2 layers, the
        // decoder's 3×3, and a `Same` padding that takes the cat.
        let cases = [
            (3, 1, PaddingConfig2d::Explicit(1, 1, 1, 1), true),
            (3, 2, PaddingConfig2d::Explicit(1, 1, 1, 1), false),
            (1, 2, PaddingConfig2d::Explicit(0, 0, 0, 0), false),
            (3, 1, PaddingConfig2d::Same, true),
        ];
        for (kernel, stride, padding, bias) in cases {
            let (c, c_ct, co) = (5, 6, 7);
            let conv = Conv2dConfig::new([c + c_ct, co], [kernel, kernel])
                .with_stride([stride, stride])
                .with_padding(padding.clone())
                .with_bias(bias)
                .init(&device);
            let x = random([2, c, 9, 12], &device).require_grad();
            let ct = random([2, c_ct, 9, 12], &device);
            let project = |y: Tensor<4>| {
                let dims = y.dims();
                y * Tensor::<4>::from_data(
                    TensorData::new((0..dims.iter().product()).map(|i| (i % 7) as f32 - 3.0).collect(), dims),
                    &device,
                )
            };
            let split = conv_joined(&conv, x.clone(), ct.clone());
            let joined = conv.forward(Tensor::cat(vec![x.clone(), ct.clone()], 1));
            assert_eq!(split.dims(), joined.dims());
            let case = format!("kernel {kernel}, stride {stride}, {padding:?}, bias {bias}");
            let diff = relative(&values(split.clone()), &values(joined.clone()));
            assert!(diff < 1e-5, "{case}: output differs by {diff}");
            let (gs, gj) = (project(split).sum().backward(), project(joined).sum().backward());
            for (what, a, b) in [
                ("x", grad(&x, &gs), grad(&x, &gj)),
                ("weight", grad(&conv.weight.val(), &gs), grad(&conv.weight.val(), &gj)),
            ] {
                let diff = relative(&a, &b);
                assert!(diff < 1e-5, "{case}: gradient of {what} differs by {diff}");
                assert!(a.iter().any(|v| v.abs() > 1e-3), "{case}: gradient of {what} is zero");
            }
            if let Some(b) = &conv.bias {
                let diff = relative(&grad(&b.val(), &gs), &grad(&b.val(), &gj));
                assert!(diff < 1e-5, "{case}: gradient of the bias differs by {diff}");
            }
        }
    }
}
