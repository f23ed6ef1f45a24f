//! Rebuilds the training patterns by simulating the face, trains the three region networks,
//! writes them to `assets/networks/`, and prints the closed test of §4-1 beside the paper's
//! Table 1, and the same test on random muscle vectors that were not trained on.
//!
//! `cargo run --release --bin train [-- --patterns paper|rich] [--inputs projected|flow]
//! [--seed N]`

use anyhow::{Context, Result};
use clap::Parser;
use face::{Face, FeaturePoints, MuscleVector, PresetGroup, Presets, Region};
use glam::Vec2;
use muscle_face::networks::{Estimator, RegionNetwork, region_names};
use muscle_face::normalise::FaceAxes;
use muscle_face::patterns::{self, Action};
use render::Camera;
use std::time::Instant;
use tissue::Solver;

/// Which training set to build.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
enum PatternSet {
    /// The paper's: each forehead muscle alone and the 6 expressions; the mouth's 13 actions;
    /// all at 11 steps (132 per forehead side, 143 for the mouth).
    Paper,
    /// The paper's plus random mixtures of muscles and of presets at random strengths.
    Rich,
}

/// What the networks learn to read.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
enum PatternInputs {
    /// The feature points' exact projections (markers, landmark tracks).
    Projected,
    /// The feature points as optical flow follows them on the faces rendered with a skin
    /// texture (paper §5; `patterns::followed_by_flow`).
    Flow,
}

#[derive(Parser, Debug)]
#[command(about = "Simulate training patterns, train the region networks, print the closed and open tests")]
struct Args {
    /// Which training set.
    #[arg(long, value_enum, default_value_t = PatternSet::Rich)]
    patterns: PatternSet,
    /// Random mixtures of muscles and presets over the whole face added by `--patterns rich`,
    /// shared by the three regions.
    #[arg(long, default_value_t = 900)]
    mixtures: usize,
    /// What the networks' inputs are made of. The closed and open tests below read the exact
    /// projections either way.
    #[arg(long, value_enum, default_value_t = PatternInputs::Projected)]
    inputs: PatternInputs,
    /// With `--inputs flow`: each feature point moves as the weighted mean motion of the
    /// points followed within this radius of it (cm), the paper's §5 masks (`estimate
    /// --flow-mask-cm`); 0 takes its own point.
    #[arg(long, value_name = "CM", default_value_t = 0.0, requires = "inputs")]
    flow_mask_cm: f32,
    /// Seed of the network initialisation, the shuffles and the mixtures. The shipped
    /// networks are the default's (seed 4 leaves the closed test's fear at 0.069 px, above the
    /// paper's 0.03; see `PAPER_WEIGHT_IN_RICH`).
    #[arg(long, default_value_t = 2)]
    seed: u64,
    /// Random unseen muscle vectors for the open test.
    #[arg(long, default_value_t = 40)]
    unseen: usize,
    /// Do not write the networks (measure only).
    #[arg(long)]
    dry_run: bool,
    /// Train nothing: print the closed and open tests of the networks in `assets/networks/`
    /// (or `$MUSCLE_FACE_ASSETS/networks/`) on the current face and solver.
    #[arg(long, conflicts_with_all = ["patterns", "mixtures", "inputs", "flow_mask_cm", "dry_run"])]
    shipped: bool,
}

/// Hidden units per hidden layer of the forehead and mouth networks: twice the paper's 20 and
/// 60. Trained the same way, the paper's sizes give a closed test of 0.025–0.075 px, over
/// Table 1 for anger, happiness and surprise; these meet it and infer in about 5 µs.
const FOREHEAD_HIDDEN: usize = 40;
const MOUTH_HIDDEN: usize = 120;

/// The weight of each of the paper's patterns among the rich set's mixtures: 132 or 143
/// patterns of weight 256 weigh about forty times the 900 mixtures, which keeps the trained
/// actions exact while the mixtures teach the regions between them. With the softer skin
/// (`assets/tissue.toml`), weight 32 left fear's closed test at 0.081 px (seed 2), 0.077 (3)
/// and 0.048 (4), over Table 1's 0.03, and 96 at 0.038 (seed 2); 256 gives 0.014 (seed 2) and
/// 0.069 (seed 4), and the unseen vectors' mean error 0.374 px against 0.335 at 32.
const PAPER_WEIGHT_IN_RICH: f32 = 256.0;

/// The loss metric's ridge (see `patterns::output_metric`): the squared muscle error's share
/// beside the squared pixel error. J is measured near rest, and at full strength some
/// combinations it cannot see move the points after all; 0.2 keeps them small (0.01 left the
/// closed test at 0.040–0.083 px, over Table 1 for fear and surprise).
const METRIC_RIDGE: f32 = 0.2;

/// How the networks are trained. No validation split: on mixtures, whose inverse is not
/// unique, the validation loss is lowest long before the paper's patterns are learned; the
/// unseen muscle vectors printed at the end are the held-out test instead. Mini-batch Adam
/// with a step size that decays, then full-batch L-BFGS to the minimum.
fn train_config(seed: u64, metric: Vec<f32>) -> mlp::TrainConfig {
    mlp::TrainConfig {
        seed,
        epochs: 500,
        epochs_per_stage: 30,
        validation_fraction: 0.0,
        cosine_decay: true,
        polish_iterations: 1000,
        output_metric: Some(metric),
        ..Default::default()
    }
}

/// The paper's Table 1 (closed test, px).
const PAPER_TABLE_1: [(&str, f32); 6] =
    [("anger", 0.05), ("disgust", 0.12), ("fear", 0.03), ("happiness", 0.07), ("sadness", 0.07), ("surprise", 0.04)];

struct Regenerated {
    feature_error_px: f32,
    muscle_error: f32,
}

/// Regenerates each original action from the networks' estimate and measures the mean
/// feature-point distance (px) and the mean absolute muscle-parameter error.
struct Trained<'a> {
    face: &'a Face,
    camera: &'a Camera,
    presets: &'a Presets,
    estimator: &'a Estimator,
    features: &'a FeaturePoints,
    axes: &'a FaceAxes,
    neutral_px: &'a [Option<Vec2>],
}

fn regenerate(
    trained: &Trained,
    solver: &mut Solver,
    originals: &[Action],
    original_px: &[Vec<Option<Vec2>>],
) -> Result<Vec<Regenerated>> {
    let Trained { face, camera, estimator, features, axes, neutral_px, .. } = *trained;
    let estimates: Vec<Action> = originals
        .iter()
        .zip(original_px)
        .map(|(action, points)| Action {
            name: action.name.clone(),
            strength: action.strength,
            muscles: estimator.estimate(face, axes, |v| {
                let v = v as usize;
                points[v].zip(neutral_px[v]).map_or(Vec2::ZERO, |(p, q)| p - q)
            }),
        })
        .collect();
    let regenerated_px = patterns::simulate(face, solver, camera, &estimates)?;
    Ok(originals
        .iter()
        .zip(&estimates)
        .zip(original_px.iter().zip(&regenerated_px))
        .map(|((original, estimate), (seen, made))| {
            let distances: Vec<f32> = features
                .points
                .iter()
                .filter_map(|p| Some(seen[p.vertex as usize]?.distance(made[p.vertex as usize]?)))
                .collect();
            Regenerated {
                feature_error_px: distances.iter().sum::<f32>() / distances.len().max(1) as f32,
                muscle_error: muscle_error(&original.muscles, &estimate.muscles),
            }
        })
        .collect())
}

/// The closed test (§4-1: the six expressions at full strength, as trained on) and the open
/// test (`unseen` random muscle vectors from a seed the training never used), printed.
fn print_tests(trained: &Trained, solver: &mut Solver, unseen: usize, seed: u64) -> Result<()> {
    let Trained { face, camera, presets, .. } = *trained;
    let expressions: Vec<Action> = presets
        .group(PresetGroup::Expression)
        .map(|p| Action { name: p.name.clone(), strength: 1.0, muscles: p.muscles.clone() })
        .collect();
    let expressions_px = patterns::simulate(face, solver, camera, &expressions)?;
    let closed = regenerate(trained, solver, &expressions, &expressions_px)?;
    let unseen = patterns::random_vectors(face, presets, unseen, 0xC0FFEE + seed);
    let unseen_px = patterns::simulate(face, solver, camera, &unseen)?;
    let open = regenerate(trained, solver, &unseen, &unseen_px)?;
    println!();
    println!("Closed test (§4-1): expressions regenerated from the networks' estimate, 640×480, face ≈300 px tall");
    println!("| expression | feature-point error (px) | paper, Table 1 (px) | muscle-parameter error |");
    println!("|---|---|---|---|");
    for (action, result) in expressions.iter().zip(&closed) {
        let paper =
            PAPER_TABLE_1.iter().find(|(n, _)| *n == action.name).map_or("—".to_string(), |(_, v)| format!("{v:.2}"));
        println!("| {} | {:.3} | {} | {:.4} |", action.name, result.feature_error_px, paper, result.muscle_error);
    }
    let px = open.iter().map(|x| x.feature_error_px).sum::<f32>() / open.len() as f32;
    let mu = open.iter().map(|x| x.muscle_error).sum::<f32>() / open.len() as f32;
    let worst = open.iter().map(|r| r.feature_error_px).fold(0.0, f32::max);
    println!();
    println!(
        "Unseen random muscle vectors ({}): mean feature-point error {px:.3} px (worst {worst:.3} px), mean muscle-parameter error {mu:.4}",
        open.len()
    );
    Ok(())
}

fn muscle_error(a: &MuscleVector, b: &MuscleVector) -> f32 {
    let sum: f32 =
        a.contractions.iter().zip(&b.contractions).map(|(x, y)| (x - y).abs()).sum::<f32>() + (a.jaw - b.jaw).abs();
    sum / (a.contractions.len() + 1) as f32
}

fn main() -> Result<()> {
    let args = Args::parse();
    let started = Instant::now();
    let face = muscle_face::default_face()?;
    let presets = muscle_face::default_presets(&face)?;
    let features = muscle_face::default_feature_points(&face)?;
    let camera = muscle_face::default_camera()?;
    let backend = gpu::Backend::resolve(gpu::BackendRequest::from_env()?, |notice| eprintln!("notice: {notice}"))?;
    let mut solver = Solver::new(face.tissue.clone(), backend);
    let neutral_px = muscle_face::fitting::rest_face_px(&face, &camera);
    let axes = FaceAxes::measure(&features, &neutral_px)?;
    let trained = |estimator| Trained {
        face: &face,
        camera: &camera,
        presets: &presets,
        estimator,
        features: &features,
        axes: &axes,
        neutral_px: &neutral_px,
    };
    if args.shipped {
        let estimator = muscle_face::load_estimator(&face, &features)?;
        println!("networks: the shipped ones; solver: {}", solver.backend_name());
        print_tests(&trained(&estimator), &mut solver, args.unseen, args.seed)?;
        println!("total {:.1} s", started.elapsed().as_secs_f64());
        return Ok(());
    }

    // Every region's own actions and the mixtures all regions share, simulated in one batch.
    let per_region: Vec<(Region, Vec<Action>)> =
        Region::ALL.iter().map(|&region| (region, patterns::paper_actions(&face, &presets, region))).collect();
    let mixtures = match args.patterns {
        PatternSet::Rich => patterns::random_vectors(&face, &presets, args.mixtures, args.seed * 1000),
        PatternSet::Paper => Vec::new(),
    };
    let all: Vec<Action> =
        per_region.iter().flat_map(|(_, a)| a.iter().cloned()).chain(mixtures.iter().cloned()).collect();
    let simulate_started = Instant::now();
    let surfaces_cm = patterns::simulate_surfaces(&face, &mut solver, &all)?;
    let response = face::LinearResponse::measure(&face, &mut solver)?;
    let simulate_s = simulate_started.elapsed().as_secs_f64();
    let feature_vertices: Vec<u32> = features.points.iter().map(|p| p.vertex).collect();
    let flow_started = Instant::now();
    let projected = match args.inputs {
        PatternInputs::Projected => {
            surfaces_cm.iter().map(|surface| muscle_face::fitting::projected_px(&camera, surface)).collect()
        }
        PatternInputs::Flow => {
            anyhow::ensure!(
                args.flow_mask_cm >= 0.0 && args.flow_mask_cm.is_finite(),
                "--flow-mask-cm {} must be 0 or more",
                args.flow_mask_cm
            );
            let inputs = patterns::FlowInputs { mask_radius_cm: args.flow_mask_cm, ..Default::default() };
            let mut renderer = render::Renderer::new(backend);
            patterns::followed_by_flow(&face, &camera, &mut renderer, &surfaces_cm, &feature_vertices, inputs)?
        }
    };
    let flow_s = flow_started.elapsed().as_secs_f64();
    let jacobian_px =
        muscle_face::refine::jacobian_px(&face, &response, &camera, glam::Mat2::IDENTITY, &feature_vertices);
    let mixtures_px = &projected[all.len() - mixtures.len()..];

    let train_started = Instant::now();
    let mut jobs = Vec::new();
    let mut offset = 0;
    let mut pattern_counts = Vec::new();
    for (region, actions) in &per_region {
        let (inputs, outputs) = region_names(&face, &features, *region);
        let hidden = if *region == Region::Mouth { MOUTH_HIDDEN } else { FOREHEAD_HIDDEN };
        let network = mlp::Network::paper(inputs.len(), hidden, outputs.len(), args.seed + *region as u64)?
            .with_names(inputs, outputs)?;
        let wired = RegionNetwork::wire(&face, &features, *region, network, region.name())?;
        let paper =
            patterns::region_patterns(&wired, &axes, &neutral_px, actions, &projected[offset..offset + actions.len()]);
        let patterns = match args.patterns {
            PatternSet::Paper => paper,
            PatternSet::Rich => paper
                .into_iter()
                .map(|p| p.with_weight(PAPER_WEIGHT_IN_RICH))
                .chain(patterns::region_patterns(&wired, &axes, &neutral_px, &mixtures, mixtures_px))
                .collect(),
        };
        offset += actions.len();
        pattern_counts.push(patterns.len());
        let config = train_config(args.seed, patterns::output_metric(&wired, &jacobian_px, METRIC_RIDGE));
        jobs.push((wired, patterns, config));
    }
    // The three networks train side by side, each on one thread, so each is reproducible.
    let networks = std::thread::scope(|scope| {
        let handles: Vec<_> = jobs
            .into_iter()
            .map(|(mut wired, patterns, config)| {
                scope.spawn(move || {
                    let report = wired
                        .network
                        .train(&patterns, &config)
                        .with_context(|| format!("training the {} network", wired.region.name()))?;
                    anyhow::Ok((wired, report))
                })
            })
            .collect();
        handles.into_iter().map(|h| h.join().expect("a training thread panicked")).collect::<Result<Vec<_>>>()
    })?;
    let train_s = train_started.elapsed().as_secs_f64();
    let (networks, reports): (Vec<RegionNetwork>, Vec<mlp::TrainReport>) = networks.into_iter().unzip();
    let estimator = Estimator { networks };

    if !args.dry_run {
        let folder = muscle_face::assets::writable_dir()?;
        std::fs::create_dir_all(folder.join("networks"))?;
        for network in &estimator.networks {
            let path = folder.join(muscle_face::assets::network(network.region));
            muscle_face::output::write_file(&path, network.network.to_json_string().as_bytes())?;
        }
    }

    println!(
        "patterns: {:?} set, {} per region (left forehead, right forehead, mouth), {} settles",
        args.patterns,
        pattern_counts.iter().map(|c| c.to_string()).collect::<Vec<_>>().join(" / "),
        all.len()
    );
    println!("solver: {}", solver.backend_name());
    if args.inputs == PatternInputs::Flow {
        let feature_points_followed = projected
            .iter()
            .flat_map(|points: &Vec<Option<Vec2>>| feature_vertices.iter().map(move |&v| points[v as usize]))
            .zip(surfaces_cm.iter().flat_map(|s| feature_vertices.iter().map(move |&v| camera.project(s[v as usize]))))
            .filter_map(|(followed, exact)| Some(followed?.distance(Vec2::from(exact?))))
            .collect::<Vec<f32>>();
        println!(
            "inputs followed by flow in {flow_s:.1} s: feature points {:.3} px from their projections on average",
            feature_points_followed.iter().sum::<f32>() / feature_points_followed.len().max(1) as f32
        );
    }
    for (network, report) in estimator.networks.iter().zip(&reports) {
        let sizes: Vec<String> = std::iter::once(network.network.input_count())
            .chain(network.network.layers().iter().map(|l| l.outputs()))
            .map(|n| n.to_string())
            .collect();
        let epochs: usize = report.stages.iter().map(|s| s.epochs).sum();
        println!(
            "{} network {}: {epochs} epochs, then {} L-BFGS iterations; training loss {:.2e}",
            network.region.name(),
            sizes.join("-"),
            report.polish_iterations,
            report.training_loss
        );
    }
    println!(
        "settling the patterns and the linear response: {simulate_s:.1} s; training three networks: {train_s:.1} s; total so far {:.1} s",
        started.elapsed().as_secs_f64()
    );
    print_tests(&trained(&estimator), &mut solver, args.unseen, args.seed)?;
    if !args.dry_run {
        println!("networks written to {}", muscle_face::assets::writable_dir()?.join("networks").display());
    }
    println!("total {:.1} s", started.elapsed().as_secs_f64());
    Ok(())
}
