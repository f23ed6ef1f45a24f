//! The network file: round trips are exact and malformed files are errors.

use mlp::{FORMAT_VERSION, LoadError, Network, Pattern, TrainConfig};
use serde_json::{Value, json};

/// A small trained network, so weights and standardisation are not round numbers.
fn trained_network() -> Network {
    let patterns: Vec<Pattern> = (0..30)
        .map(|k| {
            let s = k as f32 / 29.0;
            Pattern::new(vec![s, (3.0 * s).cos(), 0.2], vec![s * s, 1.0 - s], s)
        })
        .collect();
    let names = |prefix: &str, n: usize| (0..n).map(|k| format!("{prefix}_{k}")).collect();
    let mut network = Network::paper(3, 5, 2, 21).unwrap().with_names(names("marker", 3), names("muscle", 2)).unwrap();
    let config = TrainConfig { epochs: 30, epochs_per_stage: 3, ..TrainConfig::default() };
    network.train(&patterns, &config).unwrap();
    network
}

fn outputs_bits(network: &Network) -> Vec<u32> {
    (0..100)
        .flat_map(|k| {
            let x = k as f32 * 0.013;
            network.predict(&[x, 1.0 - x, x * x]).unwrap()
        })
        .map(f32::to_bits)
        .collect()
}

fn parameter_bits(network: &Network) -> Vec<u32> {
    let standardisations = [network.input_standardisation(), network.output_standardisation()];
    network
        .layers()
        .iter()
        .flat_map(|l| l.weights().iter().chain(l.biases()))
        .chain(standardisations.iter().flat_map(|s| s.mean().iter().chain(s.std())))
        .map(|v| v.to_bits())
        .collect()
}

#[test]
fn a_saved_and_reloaded_network_gives_bit_identical_outputs() {
    let network = trained_network();
    let reloaded = Network::from_json_str(&network.to_json_string()).unwrap();
    assert_eq!(reloaded, network);
    assert_eq!(parameter_bits(&reloaded), parameter_bits(&network));
    assert_eq!(outputs_bits(&reloaded), outputs_bits(&network));
    assert_eq!(reloaded.input_names(), ["marker_0", "marker_1", "marker_2"]);
    assert_eq!(reloaded.output_names(), ["muscle_0", "muscle_1"]);
}

#[test]
fn every_weight_of_a_mouth_network_survives_a_stream_round_trip_bit_for_bit() {
    // 8 548 Glorot-random weights exercise the shortest-decimal formatting well.
    let network = Network::paper(52, 60, 28, 99).unwrap();
    let mut bytes = Vec::new();
    network.write_json(&mut bytes).unwrap();
    let reloaded = Network::read_json(bytes.as_slice()).unwrap();
    assert_eq!(parameter_bits(&reloaded), parameter_bits(&network));
}

#[test]
fn the_file_states_its_format_version() {
    let file: Value = serde_json::from_str(&trained_network().to_json_string()).unwrap();
    assert_eq!(file["format_version"], json!(FORMAT_VERSION));
    assert_eq!(file["layers"][1]["activation"], json!("sigmoid"));
}

/// Edits a valid file with `edit` and checks that loading it fails with `expected` (the
/// error's message).
fn check_rejected(edit: impl FnOnce(&mut Value), expected: &str) {
    let mut file: Value = serde_json::from_str(&trained_network().to_json_string()).unwrap();
    edit(&mut file);
    let error = Network::from_json_str(&file.to_string()).unwrap_err();
    assert_eq!(error.to_string(), expected);
}

#[test]
fn a_newer_format_version_is_rejected_before_its_contents_are_read() {
    check_rejected(
        |f| {
            f["format_version"] = json!(2);
            f["layers"] = json!("a layout this build cannot know");
        },
        "network format version 2 is not supported; this build reads version 1",
    );
}

#[test]
fn a_weight_matrix_of_the_wrong_size_is_rejected() {
    check_rejected(
        |f| {
            f["layers"][1]["weights"].as_array_mut().unwrap().pop();
        },
        "layers[1].weights has 24 entries, expected 25",
    );
}

#[test]
fn a_bias_vector_of_the_wrong_size_is_rejected() {
    check_rejected(
        |f| f["layers"][2]["biases"].as_array_mut().unwrap().push(json!(0.0)),
        "layers[2].biases has 3 entries, expected 2",
    );
}

#[test]
fn layers_whose_widths_do_not_chain_are_rejected() {
    check_rejected(|f| f["layers"][1]["inputs"] = json!(4), "layers[1].inputs has 4 entries, expected 5");
}

#[test]
fn a_name_list_of_the_wrong_length_is_rejected() {
    check_rejected(
        |f| f["output_names"].as_array_mut().unwrap().push(json!("jaw_rotation")),
        "output_names has 3 entries, expected 2",
    );
    check_rejected(|f| f["input_names"] = json!(["marker_0"]), "input_names has 1 entries, expected 3");
}

#[test]
fn a_standardisation_of_the_wrong_length_is_rejected() {
    check_rejected(
        |f| f["input_standardisation"]["std"] = json!([1.0, 1.0]),
        "input_standardisation.std has 2 entries, expected 3",
    );
}

#[test]
fn a_weight_too_large_for_f32_is_rejected_as_not_finite() {
    check_rejected(|f| f["layers"][0]["weights"][7] = json!(1e39), "layers[0].weights[7] is not finite");
}

#[test]
fn a_non_positive_standard_deviation_is_rejected() {
    check_rejected(
        |f| f["output_standardisation"]["std"][1] = json!(0.0),
        "output_standardisation.std[1] is not positive",
    );
}

#[test]
fn a_network_without_layers_is_rejected() {
    check_rejected(|f| f["layers"] = json!([]), "the network has no layers");
}

#[test]
fn a_layer_without_units_is_rejected() {
    check_rejected(
        |f| {
            let layer = &mut f["layers"][0];
            layer["inputs"] = json!(0);
            layer["weights"] = json!([]);
        },
        "layers[0].inputs is zero",
    );
}

#[test]
fn malformed_json_and_unknown_fields_and_missing_fields_are_json_errors() {
    let json = trained_network().to_json_string();
    let truncated = &json[..json.len() / 2];
    assert!(matches!(Network::from_json_str(truncated), Err(LoadError::Json(_))));
    assert!(matches!(Network::from_json_str("[1, 2, 3]"), Err(LoadError::Json(_))));

    let mut file: Value = serde_json::from_str(&json).unwrap();
    file["layers"][0]["dropout"] = json!(0.5);
    assert!(matches!(Network::from_json_str(&file.to_string()), Err(LoadError::Json(_))));

    let mut file: Value = serde_json::from_str(&json).unwrap();
    file.as_object_mut().unwrap().remove("output_names");
    assert!(matches!(Network::from_json_str(&file.to_string()), Err(LoadError::Json(_))));

    let mut file: Value = serde_json::from_str(&json).unwrap();
    file["layers"][0]["activation"] = json!("relu");
    assert!(matches!(Network::from_json_str(&file.to_string()), Err(LoadError::Json(_))));
}

#[test]
fn a_failing_reader_is_an_io_error() {
    struct Broken;
    impl std::io::Read for Broken {
        fn read(&mut self, _: &mut [u8]) -> std::io::Result<usize> {
            Err(std::io::Error::other("disk on fire"))
        }
    }
    assert!(matches!(Network::read_json(Broken), Err(LoadError::Io(_))));
}
