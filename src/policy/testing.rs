//! Test fixtures for code that needs a policy model without training one:
//! a seeded random [`PolicyGraph`], a card for it, and a model written to a
//! folder. Public (not `cfg(test)`) so integration tests in `tests/` and
//! benchmarks use the same fixtures; nothing here is used when serving.
//!
//! A random model is a real ONNX model with the real observation layout; it
//! just plans poorly. Its card says so (`final_mean_reward: null`,
//! `training.config.kind = "random-fixture"`).

use std::path::Path;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::card::{ModelCard, TrainingInfo};
use super::graph::{AlternativeMode, Dense, PolicyGraph};
use super::observation::{OBS_DIM, RatioRange, WeightRanges, straight_line_prior};
use super::onnx::{ExportError, write_model};
use crate::path::FREE_NODES;

/// Hidden widths of [`write_random_model`]'s network (small, fast to load).
pub const FIXTURE_HIDDEN: [usize; 2] = [32, 32];

/// Weight-ratio ranges of fixture models: every `ρ_i` in `[0.25, 4]`, i.e.
/// each weight between a quarter and four times its default ratio to
/// `shortest_path`.
pub const FIXTURE_WEIGHT_RANGES: WeightRanges = {
    const R: RatioRange = RatioRange {
        min: 0.25,
        max: 4.0,
    };
    WeightRanges {
        direction_change: R,
        parallel: R,
        walking_side: R,
        boundary: R,
        obstacle: R,
    }
};

/// A random dense layer: Glorot-uniform weights, biases uniform in ±0.1.
fn random_dense(rng: &mut impl Rng, in_dim: usize, out_dim: usize) -> Dense {
    let limit = (6.0 / (in_dim + out_dim) as f32).sqrt();
    Dense {
        in_dim,
        out_dim,
        weight: (0..in_dim * out_dim)
            .map(|_| rng.random_range(-limit..limit))
            .collect(),
        bias: (0..out_dim).map(|_| rng.random_range(-0.1..0.1)).collect(),
    }
}

/// A seeded random MLP `obs_dim → hidden… → 10` (Glorot-uniform weights,
/// small random biases) with the straight-line prior when `obs_dim` is
/// [`OBS_DIM`] (a small random prior otherwise) and every offset scale
/// `offset_scale` (metres).
pub fn random_graph(seed: u64, obs_dim: usize, hidden: &[usize], offset_scale: f32) -> PolicyGraph {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut widths = vec![obs_dim];
    widths.extend_from_slice(hidden);
    widths.push(FREE_NODES);
    let layers = widths
        .windows(2)
        .map(|w| random_dense(&mut rng, w[0], w[1]))
        .collect();
    let (prior_matrix, prior_offset) = if obs_dim == OBS_DIM {
        straight_line_prior()
    } else {
        (
            (0..obs_dim * FREE_NODES)
                .map(|_| rng.random_range(-1.0..1.0))
                .collect(),
            vec![0.0; FREE_NODES],
        )
    };
    PolicyGraph {
        obs_dim,
        layers,
        prior_matrix,
        prior_offset,
        offset_scale: vec![offset_scale; FREE_NODES],
        alternative: None,
        candidate_means: Vec::new(),
    }
}

/// [`random_graph`] turned into a two-component mixture policy: a seeded
/// random second mean and gate on the last hidden layer (the gate's bias is
/// centred so that both components win on random observations).
pub fn random_mixture_graph(
    seed: u64,
    obs_dim: usize,
    hidden: &[usize],
    offset_scale: f32,
) -> PolicyGraph {
    let mut g = random_graph(seed, obs_dim, hidden, offset_scale);
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x5eed);
    let in_dim = g.layers.last().expect("at least one layer").in_dim;
    let mean = random_dense(&mut rng, in_dim, FREE_NODES);
    let gate = random_dense(&mut rng, in_dim, 1);
    g.alternative = Some(AlternativeMode { mean, gate });
    // Centre the gate on random observations, so both components win often.
    let mut logits: Vec<f32> = random_observations(seed ^ 0x9a7e, 201, obs_dim)
        .chunks_exact(obs_dim)
        .map(|o| g.gate(o).expect("two modes"))
        .collect();
    logits.sort_by(f32::total_cmp);
    if let Some(alt) = &mut g.alternative {
        alt.gate.bias[0] -= logits[100];
    }
    g
}

/// A card for a fixture model (id and hash are filled in by `write_model`).
pub fn fixture_card() -> ModelCard {
    let mut card = ModelCard::new(
        FIXTURE_WEIGHT_RANGES,
        TrainingInfo {
            config: serde_json::json!({"kind": "random-fixture"}),
            seed: 0,
            steps: 0,
            wall_time_s: 0.0,
        },
    );
    card.created_by = "pedplan::policy::testing (random weights, untrained)".into();
    card
}

/// Writes a small random model `<dir>/<id>.onnx` + `<dir>/<id>.json`
/// (hidden [`FIXTURE_HIDDEN`], offset scale 5 m, ranges
/// [`FIXTURE_WEIGHT_RANGES`]) and returns its card. The same seed gives the
/// same bytes.
pub fn write_random_model(dir: &Path, id: &str, seed: u64) -> Result<ModelCard, ExportError> {
    let graph = random_graph(seed, OBS_DIM, &FIXTURE_HIDDEN, 5.0);
    let mut card = fixture_card();
    card.training.seed = seed;
    write_model(dir, id, &graph, &card)
}

/// Seeded random observations, `n × obs_dim` row-major, each entry uniform in
/// `[-1.5, 1.5]` (a little wider than real observations).
pub fn random_observations(seed: u64, n: usize, obs_dim: usize) -> Vec<f32> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    (0..n * obs_dim)
        .map(|_| rng.random_range(-1.5..1.5))
        .collect()
}
