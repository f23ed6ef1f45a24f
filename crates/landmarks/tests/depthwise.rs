//! The depthwise convolution the TFLite loader uses for float32 NHWC images
//! (`tract_tflite::DepthwiseNhwc`, see `vendor/README.md`) gives tract's own grouped
//! convolution's floats exactly, whatever the padding, stride, kernel or channel count.

use tract_tflite::DepthwiseNhwc;
use tract_tflite::internal::tract_core::ops::cnn::{Conv, KernelFormat, PaddingSpec, PoolSpec};
use tract_tflite::internal::tract_core::ops::nn::DataFormat;
use tract_tflite::internal::*;

/// Deterministic values in [−1, 1).
fn values(count: usize, seed: u64) -> Vec<f32> {
    let mut state = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
    (0..count)
        .map(|_| {
            state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            ((state >> 40) as f32 / (1u64 << 24) as f32) * 2.0 - 1.0
        })
        .collect()
}

struct Case {
    input: [usize; 4],
    kernel: [usize; 2],
    strides: [usize; 2],
    same: bool,
}

/// `model`'s one output on `image`, the model optimised as the loader's are.
fn run(model: TypedModel, image: &Tensor) -> Tensor {
    let plan = model.into_optimized().unwrap().into_runnable().unwrap();
    let mut outputs = plan.run(tvec!(image.clone().into())).unwrap();
    outputs.remove(0).into_tensor()
}

fn both(case: &Case, seed: u64) -> (Tensor, Tensor) {
    let [n, h, w, c] = case.input;
    let [kh, kw] = case.kernel;
    let image = Tensor::from_shape(&case.input, &values(n * h * w * c, seed)).unwrap();
    let kernel = Tensor::from_shape(&[1, kh, kw, c], &values(kh * kw * c, seed + 1)).unwrap();
    let bias = Tensor::from_shape(&[c], &values(c, seed + 2)).unwrap();

    let mut ours = TypedModel::default();
    let source = ours.add_source("image", f32::fact(case.input)).unwrap();
    let op = DepthwiseNhwc {
        kernel: kernel.clone().into_shape(&[kh, kw, c]).unwrap().into_arc_tensor(),
        bias: bias.clone().into_arc_tensor(),
        strides: case.strides,
        same: case.same,
    };
    let output = ours.wire_node("depthwise", op, &[source]).unwrap();
    ours.select_output_outlets(&output).unwrap();

    let mut tracts = TypedModel::default();
    let source = tracts.add_source("image", f32::fact(case.input)).unwrap();
    let kernel = tracts.add_const("kernel", kernel).unwrap();
    let bias = tracts.add_const("bias", bias).unwrap();
    let conv = Conv {
        pool_spec: PoolSpec {
            data_format: DataFormat::NHWC,
            kernel_shape: tvec!(kh, kw),
            padding: if case.same { PaddingSpec::SameUpper } else { PaddingSpec::Valid },
            dilations: Some(tvec!(1, 1)),
            strides: Some(tvec!(case.strides[0], case.strides[1])),
            input_channels: c,
            output_channels: c,
        },
        kernel_fmt: KernelFormat::OHWI,
        group: c,
        q_params: None,
    };
    let output = tracts.wire_node("conv", conv, &[source, kernel, bias]).unwrap();
    tracts.select_output_outlets(&output).unwrap();

    (run(ours, &image), run(tracts, &image))
}

#[test]
fn gives_tracts_grouped_convolution_to_the_bit() {
    let cases = [
        // The landmark model's: 3 × 3, SAME, stride 1 and 2, 16 to 128 channels.
        Case { input: [1, 24, 24, 16], kernel: [3, 3], strides: [1, 1], same: true },
        Case { input: [1, 24, 24, 32], kernel: [3, 3], strides: [2, 2], same: true },
        Case { input: [1, 6, 6, 128], kernel: [3, 3], strides: [1, 1], same: true },
        // Odd sizes, channels that are not a whole number of vectors, VALID, wide kernels,
        // unequal strides, two images.
        Case { input: [1, 9, 7, 12], kernel: [3, 3], strides: [1, 1], same: true },
        Case { input: [1, 10, 11, 5], kernel: [3, 3], strides: [2, 2], same: true },
        Case { input: [1, 9, 8, 20], kernel: [5, 5], strides: [1, 1], same: true },
        Case { input: [1, 9, 8, 20], kernel: [3, 5], strides: [1, 2], same: false },
        Case { input: [2, 7, 7, 8], kernel: [3, 3], strides: [1, 1], same: false },
        Case { input: [1, 3, 3, 32], kernel: [3, 3], strides: [1, 1], same: true },
    ];
    for (k, case) in cases.iter().enumerate() {
        let (ours, tracts) = both(case, 10 * k as u64);
        assert_eq!(ours.shape(), tracts.shape(), "case {k}: shapes");
        let (ours, tracts) = (ours.to_plain_array_view::<f32>().unwrap(), tracts.to_plain_array_view::<f32>().unwrap());
        let differing = ours.iter().zip(tracts.iter()).filter(|(a, b)| a.to_bits() != b.to_bits()).count();
        assert_eq!(
            differing,
            0,
            "case {k} ({:?}, kernel {:?}, strides {:?}, same {}): {differing} of {} outputs differ",
            case.input,
            case.kernel,
            case.strides,
            case.same,
            ours.len()
        );
    }
}
