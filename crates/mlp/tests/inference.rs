//! Inference: shapes, layer wiring and the allocation-free path.

use mlp::{Activation, LayerSpec, Network, Scratch, ShapeError};

#[test]
fn the_paper_mouth_network_maps_52_movements_to_28_muscle_parameters() {
    let network = Network::paper(52, 60, 28, 0).unwrap();
    let widths: Vec<(usize, usize, Activation)> =
        network.layers().iter().map(|l| (l.inputs(), l.outputs(), l.activation())).collect();
    assert_eq!(widths, [(52, 60, Activation::Linear), (60, 60, Activation::Sigmoid), (60, 28, Activation::Linear)]);
    assert_eq!(network.predict(&[0.0; 52]).unwrap().len(), 28);
}

#[test]
fn forward_into_gives_the_same_outputs_as_predict_and_reuses_its_buffers() {
    let network = Network::paper(16, 20, 8, 3).unwrap();
    let mut scratch = Scratch::new(&network);
    let mut output = [0.0; 8];
    for k in 0..5 {
        let input: Vec<f32> = (0..16).map(|j| ((j * 7 + k) as f32).sin()).collect();
        network.forward_into(&input, &mut scratch, &mut output).unwrap();
        assert_eq!(output.to_vec(), network.predict(&input).unwrap());
    }
}

#[test]
fn outputs_follow_the_layer_formula_written_out_by_hand() {
    // One sigmoid unit fed by one linear unit: y = σ(w₂·(w₁·x + b₁) + b₂), with the weights
    // read from the network and the formula evaluated here in f64.
    let network = Network::new(1, &[LayerSpec::linear(1), LayerSpec::sigmoid(1)], 42).unwrap();
    let (l1, l2) = (&network.layers()[0], &network.layers()[1]);
    let x = 0.75f64;
    let h = f64::from(l1.weights()[0]) * x + f64::from(l1.biases()[0]);
    let expected = 1.0 / (1.0 + (-(f64::from(l2.weights()[0]) * h + f64::from(l2.biases()[0]))).exp());
    let y = f64::from(network.predict(&[0.75]).unwrap()[0]);
    assert!((y - expected).abs() < 1e-6, "{y} vs {expected}");
}

#[test]
fn a_wrongly_shaped_input_is_an_error_not_a_panic() {
    let network = Network::paper(16, 20, 8, 0).unwrap();
    assert_eq!(network.predict(&[0.0; 15]), Err(ShapeError::Input { expected: 16, found: 15 }));
    let mut scratch = Scratch::new(&network);
    assert_eq!(
        network.forward_into(&[0.0; 16], &mut scratch, &mut [0.0; 9]),
        Err(ShapeError::Output { expected: 8, found: 9 })
    );
}

#[test]
fn scratch_made_for_a_narrower_network_is_an_error() {
    let narrow = Network::paper(16, 20, 8, 0).unwrap();
    let wide = Network::paper(52, 60, 28, 0).unwrap();
    let mut scratch = Scratch::new(&narrow);
    assert_eq!(
        wide.forward_into(&[0.0; 52], &mut scratch, &mut [0.0; 28]),
        Err(ShapeError::Scratch { expected: 60, found: 20 })
    );
    // The other way round is fine: scratch only needs to be wide enough.
    let mut wide_scratch = Scratch::new(&wide);
    assert!(narrow.forward_into(&[0.0; 16], &mut wide_scratch, &mut [0.0; 8]).is_ok());
}

#[test]
fn the_same_seed_gives_the_same_initial_weights_and_another_seed_different_ones() {
    let a = Network::paper(16, 20, 8, 7).unwrap();
    assert_eq!(a, Network::paper(16, 20, 8, 7).unwrap());
    assert_ne!(a, Network::paper(16, 20, 8, 8).unwrap());
}

#[test]
fn names_must_match_the_input_and_output_counts() {
    let names = |prefix: &str, n: usize| (0..n).map(|k| format!("{prefix}{k}")).collect::<Vec<_>>();
    let network = Network::paper(4, 3, 2, 0).unwrap();
    assert_eq!(network.input_names(), names("input_", 4));
    assert_eq!(network.output_names(), names("output_", 2));
    assert_eq!(
        network.clone().with_names(names("m", 3), names("muscle", 2)),
        Err(ShapeError::InputNames { expected: 4, found: 3 })
    );
    assert_eq!(
        network.clone().with_names(names("m", 4), names("muscle", 3)),
        Err(ShapeError::OutputNames { expected: 2, found: 3 })
    );
    let named = network.with_names(names("m", 4), names("muscle", 2)).unwrap();
    assert_eq!(named.output_names(), ["muscle0", "muscle1"]);
}

#[test]
fn a_network_needs_inputs_and_non_empty_layers() {
    assert_eq!(Network::new(0, &[LayerSpec::linear(1)], 0), Err(ShapeError::NoInputs));
    assert_eq!(Network::new(3, &[], 0), Err(ShapeError::NoLayers));
    assert_eq!(
        Network::new(3, &[LayerSpec::linear(2), LayerSpec::sigmoid(0)], 0),
        Err(ShapeError::EmptyLayer { layer: 1 })
    );
}
