//! Where a network's time goes: one of the two `.tflite` files optimised as the crate loads it
//! and run 50 times on a fixed input, then its time a run and its operators' time a run,
//! summed by operator kind and, for the slowest, by node.
//!
//! `cargo run --release -p landmarks --example network_profile -- assets/mediapipe/face_landmark.tflite 192`
//! (the detector: `face_detection_short_range.tflite 128`)

use std::collections::BTreeMap;
use std::time::Instant;
use tract_tflite::internal::tract_core::plan::eval;
use tract_tflite::internal::*;

const RUNS: usize = 50;

fn main() -> TractResult<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let [path, side] = args.as_slice() else {
        bail!("usage: network_profile MODEL.tflite INPUT_SIDE_PX");
    };
    let side: usize = side.parse()?;
    let bytes = std::fs::read(path).with_context(|| format!("reading {path}"))?;
    let model = tract_tflite::tflite().model_for_read(&mut bytes.as_slice())?;
    let mut state = model.into_optimized()?.into_runnable()?.spawn()?;
    let input: Vec<f32> = (0..side * side * 3).map(|i| ((i * 7919) % 255) as f32 / 255.0).collect();
    let (mut by_kind, mut by_node) = (BTreeMap::<String, (f64, usize)>::new(), BTreeMap::<(usize, String), f64>::new());
    let mut run_ms = Vec::new();
    // Five runs to warm up, then the measured ones.
    for run in 0..RUNS + 5 {
        let measured = run >= 5;
        let tensor = Tensor::from_shape(&[1, side, side, 3], &input)?;
        let started = Instant::now();
        state.run_plan_with_eval(tvec!(tensor.into()), |context, op_state, node, inputs| {
            let node_started = Instant::now();
            let outputs = eval(context, op_state, node, inputs);
            if measured {
                let ms = node_started.elapsed().as_secs_f64() * 1e3;
                let kind = by_kind.entry(node.op().name().to_string()).or_default();
                kind.0 += ms;
                kind.1 += 1;
                *by_node.entry((node.id, format!("{} ({})", node.name, node.op().name()))).or_default() += ms;
            }
            outputs
        })?;
        if measured {
            run_ms.push(started.elapsed().as_secs_f64() * 1e3);
        }
    }
    run_ms.sort_by(f64::total_cmp);
    println!("{path}: {:.2} ms a run (median of {RUNS}), fastest {:.2} ms", run_ms[RUNS / 2], run_ms[0]);
    println!("\n| operator | ms a run | nodes |\n|---|---|---|");
    let mut kinds: Vec<_> = by_kind.into_iter().collect();
    kinds.sort_by(|a, b| b.1.0.total_cmp(&a.1.0));
    for (name, (ms, count)) in kinds {
        println!("| {name} | {:.3} | {} |", ms / RUNS as f64, count / RUNS);
    }
    println!("\n| slowest nodes | ms a run |\n|---|---|");
    let mut nodes: Vec<_> = by_node.into_iter().collect();
    nodes.sort_by(|a, b| b.1.total_cmp(&a.1));
    for ((_, name), ms) in nodes.iter().take(12) {
        println!("| {name} | {:.3} |", ms / RUNS as f64);
    }
    Ok(())
}
