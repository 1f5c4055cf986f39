//! PPO for the one-step planning task (a contextual bandit), on candle's
//! automatic differentiation.
//!
//! The policy is a Gaussian over pre-squash offsets `z ∈ R^10` with a mean
//! from an MLP (ReLU hidden layers) and a state-independent log standard
//! deviation; the path is `u = clip(prior(obs) + s ⊙ tanh(z), -5, 5)`, the
//! prior being the straight line S→G. The deterministic action (`z = mean`)
//! is therefore exactly `PolicyGraph`'s action map, so the export is exact.
//! The log-probabilities are those of `z`: the squash's Jacobian cancels in
//! PPO's ratio, so the loss never evaluates `tanh` (slow on candle's CPU).
//!
//! With `action_modes = K ≥ 2` the policy is a mixture of `K` such Gaussians
//! (`K` means and `K` gate logits from the same MLP, one shared standard
//! deviation), their means starting spread across the corridor (left to
//! right of the straight line). A rollout picks a component by the gate's
//! softmax and draws from it; PPO's ratio uses the mixture's density. The
//! export answers all `K` means as candidate paths, and the server keeps the
//! one with the best exact reward: where the scene offers several discrete
//! ways around its obstacles, each component can commit to one, instead of a
//! single mean averaging them into an obstacle.
//!
//! One step per episode means no discounting and no bootstrapping: the value
//! head estimates the expected (normalised) reward of the observation. The
//! advantage is `R - V(obs)` (`baseline = "critic"`) or, by default, `R`
//! minus the mean reward of the other actions sampled at the same scene
//! (`baseline = "group"`, leave-one-out), which is free of critic error.
//!
//! The loop is cleanrl's `ppo_continuous_action.py` in named steps:
//! `annealed_learning_rate` → `collect_rollout` → `advantages` →
//! `update` (the minibatch steps, `mb_`) → `log_row`.

use std::time::Instant;

use anyhow::Result;
use candle_core::{DType, Device, Tensor, Var};
use candle_nn::{AdamW, Optimizer, ParamsAdamW};
use rand::seq::SliceRandom;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use serde::Serialize;

use super::config::{Baseline, PpoConfig};
use super::env::{BatchEnv, SafetyMargin, SceneDistribution};
use crate::path::FREE_NODES;
use crate::policy::graph::{Dense, PolicyGraph};
use crate::policy::observation::{OBS_DIM, straight_line_prior};
use crate::scene::WALL_X_M;

const LN_2PI: f64 = 1.837_877_066_409_345_5;

/// A dense ReLU network whose weights are candle variables, stored `[in, out]`
/// so that a layer is `x · W + b`.
#[derive(Debug)]
pub struct Mlp {
    layers: Vec<(Var, Var)>,
}

impl Mlp {
    /// PyTorch's default (Kaiming-uniform) initialisation, the output layer
    /// scaled by `out_gain`, drawn from `rng` so runs are reproducible.
    fn new(dims: &[usize], out_gain: f64, rng: &mut impl Rng, dev: &Device) -> Result<Self> {
        let mut layers = Vec::new();
        for (l, w) in dims.windows(2).enumerate() {
            let (fan_in, fan_out) = (w[0], w[1]);
            let bound = 1.0 / (fan_in as f64).sqrt();
            let gain = if l + 2 == dims.len() { out_gain } else { 1.0 };
            let weight: Vec<f32> = (0..fan_in * fan_out)
                .map(|_| (rng.random_range(-bound..bound) * gain) as f32)
                .collect();
            let bias: Vec<f32> = (0..fan_out)
                .map(|_| (rng.random_range(-bound..bound) * gain) as f32)
                .collect();
            layers.push((
                Var::from_tensor(&Tensor::from_vec(weight, (fan_in, fan_out), dev)?)?,
                Var::from_tensor(&Tensor::from_vec(bias, fan_out, dev)?)?,
            ));
        }
        Ok(Mlp { layers })
    }

    fn forward(&self, x: &Tensor) -> Result<Tensor> {
        let mut h = x.clone();
        let last = self.layers.len() - 1;
        for (l, (w, b)) in self.layers.iter().enumerate() {
            h = h.matmul(w.as_tensor())?.broadcast_add(b.as_tensor())?;
            if l != last {
                h = h.relu()?;
            }
        }
        Ok(h)
    }

    fn vars(&self) -> Vec<Var> {
        self.layers
            .iter()
            .flat_map(|(w, b)| [w.clone(), b.clone()])
            .collect()
    }

    /// The layers as `PolicyGraph` dense layers (row-major `[out][in]`).
    fn to_dense(&self) -> Result<Vec<Dense>> {
        self.layers
            .iter()
            .map(|(w, b)| {
                let (in_dim, out_dim) = w.as_tensor().dims2()?;
                let weight = w.as_tensor().t()?.contiguous()?.flatten_all()?.to_vec1()?;
                Ok(Dense {
                    in_dim,
                    out_dim,
                    weight,
                    bias: b.as_tensor().to_vec1()?,
                })
            })
            .collect()
    }
}

/// The actor-critic being trained.
#[derive(Debug)]
pub struct ActorCritic {
    /// Outputs the `K` means (10 each), then with `K ≥ 2` the `K` gate logits.
    actor: Mlp,
    /// Components `K` of the Gaussian mixture.
    modes: usize,
    critic: Mlp,
    log_std: Var,
    offset_scale_m: f64,
    /// `Q`, the map from the Gaussian's coordinates to node offsets
    /// (row-vector convention: `z_node = z · Q`); the identity, or the
    /// orthonormal sine basis (symmetric, its own inverse).
    basis: [[f64; FREE_NODES]; FREE_NODES],
    device: Device,
}

/// The orthonormal sine basis (DST-I) of offsets that vanish at S and G:
/// `Q[j][k] = sqrt(2/11) · sin(π (j+1)(k+1) / 11)`.
pub fn sine_basis() -> [[f64; FREE_NODES]; FREE_NODES] {
    let n = (FREE_NODES + 1) as f64;
    std::array::from_fn(|j| {
        std::array::from_fn(|k| {
            (2.0 / n).sqrt() * (std::f64::consts::PI * ((j + 1) * (k + 1)) as f64 / n).sin()
        })
    })
}

fn identity() -> [[f64; FREE_NODES]; FREE_NODES] {
    std::array::from_fn(|j| std::array::from_fn(|k| if j == k { 1.0 } else { 0.0 }))
}

/// One row of the actor's output: the `K` components' means and, with
/// `K ≥ 2`, their gate logits.
#[derive(Debug, Clone)]
pub struct Heads {
    pub means: Vec<[f32; FREE_NODES]>,
    /// Empty for one component.
    pub logits: Vec<f32>,
}

impl Heads {
    fn from_row(row: &[f32], modes: usize) -> Self {
        let means = (0..modes)
            .map(|j| {
                row[j * FREE_NODES..(j + 1) * FREE_NODES]
                    .try_into()
                    .expect("10 means")
            })
            .collect();
        let logits = if modes > 1 {
            row[modes * FREE_NODES..modes * FREE_NODES + modes].to_vec()
        } else {
            Vec::new()
        };
        Heads { means, logits }
    }

    /// `ln softmax` of the gate logits (`[0]` for one component).
    pub fn log_weights(&self) -> Vec<f64> {
        if self.logits.is_empty() {
            return vec![0.0];
        }
        let hi = self
            .logits
            .iter()
            .copied()
            .fold(f32::NEG_INFINITY, f32::max) as f64;
        let lse = hi
            + self
                .logits
                .iter()
                .map(|l| (*l as f64 - hi).exp())
                .sum::<f64>()
                .ln();
        self.logits.iter().map(|l| *l as f64 - lse).collect()
    }
}

/// `ln Σ_k e^{x_k}`, stably.
fn log_sum_exp(xs: &[f64]) -> f64 {
    let hi = xs.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    hi + xs.iter().map(|x| (x - hi).exp()).sum::<f64>().ln()
}

/// `z · Q` for one row.
fn to_nodes(q: &[[f64; FREE_NODES]; FREE_NODES], z: &[f32; FREE_NODES]) -> [f32; FREE_NODES] {
    std::array::from_fn(|k| (0..FREE_NODES).map(|j| z[j] as f64 * q[j][k]).sum::<f64>() as f32)
}

impl ActorCritic {
    pub fn new(config: &PpoConfig, rng: &mut impl Rng) -> Result<Self> {
        let device = Device::Cpu;
        let modes = config.action_modes.clamp(1, MAX_MODES);
        let mut dims = vec![OBS_DIM];
        dims.extend(&config.hidden);
        dims.push(output_width(modes));
        let actor = Mlp::new(&dims, 0.01, rng, &device)?;
        let basis = if config.smooth_basis {
            sine_basis()
        } else {
            identity()
        };
        // Start the mean path `initial_offset_m` from the straight line: the
        // node-space shift is constant, in the Gaussian's coordinates `shift · Q`.
        // Further components start spread evenly from there to as far on the
        // other side (and wider still with more than two).
        let shift_z = |offset_m: f64| -> Vec<f32> {
            let shift = (offset_m / config.offset_scale_m).atanh();
            (0..FREE_NODES)
                .map(|j| (0..FREE_NODES).map(|k| shift * basis[k][j]).sum::<f64>() as f32)
                .collect()
        };
        let mut shifts = Vec::new();
        for offset in initial_offsets(config.initial_offset_m, config.offset_scale_m, modes) {
            shifts.extend(shift_z(offset));
        }
        if modes > 1 {
            shifts.extend(std::iter::repeat_n(0.0, modes));
        }
        let (_, b) = actor.layers.last().expect("at least one layer");
        let width = shifts.len();
        b.set(&(b.as_tensor() + Tensor::from_vec(shifts, width, &device)?)?)?;
        let mut cdims = vec![OBS_DIM];
        cdims.extend(&config.critic_hidden);
        cdims.push(1);
        let critic = Mlp::new(&cdims, 1.0, rng, &device)?;
        let log_std: Vec<f32> = (0..FREE_NODES)
            .map(|j| {
                (config.initial_log_std - config.mode_std_decay * ((j + 1) as f64).ln()) as f32
            })
            .collect();
        let log_std = Var::from_tensor(&Tensor::from_vec(log_std, (1, FREE_NODES), &device)?)?;
        Ok(ActorCritic {
            actor,
            critic,
            log_std,
            modes,
            offset_scale_m: config.offset_scale_m,
            basis,
            device,
        })
    }

    fn obs_tensor(&self, obs: &[[f32; OBS_DIM]]) -> Result<Tensor> {
        let flat: Vec<f32> = obs.iter().flatten().copied().collect();
        Ok(Tensor::from_vec(flat, (obs.len(), OBS_DIM), &self.device)?)
    }

    /// The actor's outputs (pre-squash means, gate) for a batch of observations.
    pub fn heads(&self, obs: &[[f32; OBS_DIM]]) -> Result<Vec<Heads>> {
        let m = self.actor.forward(&self.obs_tensor(obs)?)?;
        let flat: Vec<f32> = m.flatten_all()?.to_vec1()?;
        let width = output_width(self.modes);
        Ok(flat
            .chunks_exact(width)
            .map(|r| Heads::from_row(r, self.modes))
            .collect())
    }

    /// The pre-squash node offsets of every component's mean (`mean · Q`):
    /// the candidate paths of the deterministic policy.
    pub fn node_means(&self, obs: &[[f32; OBS_DIM]]) -> Result<Vec<Vec<[f32; FREE_NODES]>>> {
        Ok(self
            .heads(obs)?
            .iter()
            .map(|h| h.means.iter().map(|m| to_nodes(&self.basis, m)).collect())
            .collect())
    }

    fn basis_tensor(&self) -> Result<Tensor> {
        let flat: Vec<f32> = self.basis.iter().flatten().map(|v| *v as f32).collect();
        Ok(Tensor::from_vec(
            flat,
            (FREE_NODES, FREE_NODES),
            &self.device,
        )?)
    }

    fn values(&self, obs: &[[f32; OBS_DIM]]) -> Result<Vec<f32>> {
        Ok(self
            .critic
            .forward(&self.obs_tensor(obs)?)?
            .flatten_all()?
            .to_vec1()?)
    }

    pub fn log_std(&self) -> Result<Vec<f32>> {
        Ok(self.log_std.as_tensor().flatten_all()?.to_vec1()?)
    }

    /// The deterministic candidates computed with candle tensors (the
    /// trainer's own forward pass, for the export parity test):
    /// `clip(obs·A + c + s ⊙ tanh(mean_k), -5, 5)` for each component `k`,
    /// `K·10` numbers a row, candidate by candidate.
    pub fn deterministic_action(&self, obs: &[[f32; OBS_DIM]]) -> Result<Vec<Vec<f32>>> {
        let x = self.obs_tensor(obs)?;
        let (a, c) = straight_line_prior();
        let a = Tensor::from_vec(a, (OBS_DIM, FREE_NODES), &self.device)?;
        let c = Tensor::from_vec(c, FREE_NODES, &self.device)?;
        let s = Tensor::full(self.offset_scale_m as f32, FREE_NODES, &self.device)?;
        let out = self.actor.forward(&x)?;
        let prior = x.matmul(&a)?.broadcast_add(&c)?;
        let mut rows: Vec<Vec<f32>> = vec![Vec::new(); obs.len()];
        for k in 0..self.modes {
            let mean = out.narrow(1, k * FREE_NODES, FREE_NODES)?;
            let offset = mean
                .matmul(&self.basis_tensor()?)?
                .tanh()?
                .broadcast_mul(&s)?;
            let u = prior
                .add(&offset)?
                .clamp(-WALL_X_M as f32, WALL_X_M as f32)?;
            let flat: Vec<f32> = u.flatten_all()?.to_vec1()?;
            for (row, c) in rows.iter_mut().zip(flat.chunks_exact(FREE_NODES)) {
                row.extend_from_slice(c);
            }
        }
        Ok(rows)
    }

    /// The deterministic policy as plain numbers for the ONNX exporter.
    pub fn to_graph(&self) -> Result<PolicyGraph> {
        let (prior_matrix, prior_offset) = straight_line_prior();
        let mut layers = self.actor.to_dense()?;
        let out = layers.pop().expect("at least one layer");
        let in_dim = out.in_dim;
        // Output rows `first..first + len` of the output layer as a layer.
        let rows = |first: usize, len: usize| Dense {
            in_dim,
            out_dim: len,
            weight: out.weight[first * in_dim..(first + len) * in_dim].to_vec(),
            bias: out.bias[first..first + len].to_vec(),
        };
        // Fold the basis into a mean's layer: `W' = Qᵀ W`, `b' = Qᵀ b`.
        let q = &self.basis;
        let fold = |d: Dense| {
            let mut weight = vec![0f32; d.weight.len()];
            let mut bias = vec![0f32; FREE_NODES];
            for k in 0..FREE_NODES {
                for i in 0..in_dim {
                    weight[k * in_dim + i] = (0..FREE_NODES)
                        .map(|j| q[j][k] * d.weight[j * in_dim + i] as f64)
                        .sum::<f64>() as f32;
                }
                bias[k] = (0..FREE_NODES)
                    .map(|j| q[j][k] * d.bias[j] as f64)
                    .sum::<f64>() as f32;
            }
            Dense { weight, bias, ..d }
        };
        layers.push(fold(rows(0, FREE_NODES)));
        // Every further component is a candidate path; the gate is not
        // exported (the server picks by the exact reward).
        let candidate_means = (1..self.modes)
            .map(|k| fold(rows(k * FREE_NODES, FREE_NODES)))
            .collect();
        Ok(PolicyGraph {
            obs_dim: OBS_DIM,
            layers,
            prior_matrix,
            prior_offset,
            offset_scale: vec![self.offset_scale_m as f32; FREE_NODES],
            alternative: None,
            candidate_means,
        })
    }
}

/// The most mixture components a policy may have.
pub const MAX_MODES: usize = 8;

/// Width of the actor's output for `modes` components.
fn output_width(modes: usize) -> usize {
    FREE_NODES * modes + if modes > 1 { modes } else { 0 }
}

/// The lateral offsets (metres from the straight line) the components'
/// means start at: `first` alone for one; `first` and `-first` for two; for
/// more, evenly from `first·w` to `-first·w` with `w = (K-1)/2` (so two
/// neighbours stay about `|first|` apart), kept inside the squash's range.
pub fn initial_offsets(first: f64, offset_scale_m: f64, modes: usize) -> Vec<f64> {
    if modes <= 1 {
        return vec![first];
    }
    let w = ((modes - 1) as f64 / 2.0).max(1.0);
    let edge = (first * w).clamp(-0.8 * offset_scale_m, 0.8 * offset_scale_m);
    (0..modes)
        .map(|k| edge * (1.0 - 2.0 * k as f64 / (modes - 1) as f64))
        .collect()
}

/// Node positions from a pre-squash offset: `clip(prior + s·tanh(z), -5, 5)`.
pub fn squash(prior: &[f64; FREE_NODES], z: &[f32; FREE_NODES], s: f64) -> [f64; FREE_NODES] {
    std::array::from_fn(|k| (prior[k] + s * (z[k] as f64).tanh()).clamp(-WALL_X_M, WALL_X_M))
}

/// One row of the training log (the CSV beside the model).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct LogRow {
    pub iteration: usize,
    pub global_step: usize,
    /// Mean reward of the rollout's (stochastic) episodes: paper Figure 3.
    pub mean_reward: f64,
    /// Mean reward of the deterministic action on the environments' current tasks.
    pub deterministic_reward: f64,
    /// Share of rollout paths with an obstacle that entered it.
    pub collision_rate: f64,
    pub learning_rate: f64,
    pub pg_loss: f64,
    pub v_loss: f64,
    pub entropy: f64,
    pub approx_kl: f64,
    pub clipfrac: f64,
    pub explained_variance: f64,
    /// Mean standard deviation of the pre-squash Gaussian.
    pub action_std: f64,
    pub steps_per_second: f64,
    /// Seconds of this update spent collecting the rollout.
    pub rollout_s: f64,
    /// Seconds of this update spent in gradient steps.
    pub update_s: f64,
    pub wall_time_s: f64,
}

/// What a training run produced.
#[derive(Debug)]
pub struct Trained {
    pub model: ActorCritic,
    pub log: Vec<LogRow>,
    pub wall_time_s: f64,
}

/// Running mean and variance (Chan et al.'s parallel update).
#[derive(Debug, Clone, Copy)]
struct RunningStats {
    count: f64,
    mean: f64,
    m2: f64,
}

impl RunningStats {
    fn update(&mut self, xs: &[f64]) {
        let n = xs.len() as f64;
        let mean = xs.iter().sum::<f64>() / n;
        let m2: f64 = xs.iter().map(|x| (x - mean).powi(2)).sum();
        let total = self.count + n;
        let delta = mean - self.mean;
        self.mean += delta * n / total;
        self.m2 += m2 + delta * delta * self.count * n / total;
        self.count = total;
    }

    fn std(&self) -> f64 {
        (self.m2 / self.count).sqrt().max(1e-8)
    }
}

fn scalar(t: &Tensor) -> Result<f64> {
    Ok(t.to_dtype(DType::F64)?.to_scalar::<f64>()?)
}

/// Trains a policy with `config`; `progress` is called after every update
/// with the new log row (progress bar, early inspection).
///
/// Each iteration is cleanrl's: anneal the learning rate, collect a rollout,
/// compute the advantages, run the minibatch updates, log.
pub fn train(config: &PpoConfig, mut progress: impl FnMut(&LogRow)) -> Result<Trained> {
    let derived = config.derive().map_err(anyhow::Error::msg)?;
    keep_freed_memory();
    let threads = if config.threads == 0 {
        std::thread::available_parallelism().map_or(1, |n| n.get())
    } else {
        config.threads
    };
    let mut rng = ChaCha8Rng::seed_from_u64(config.seed);
    let model = ActorCritic::new(config, &mut rng)?;
    let mut vars = model.actor.vars();
    vars.push(model.log_std.clone());
    vars.extend(model.critic.vars());
    let mut optimizer = AdamW::new(
        vars.clone(),
        ParamsAdamW {
            lr: config.learning_rate,
            eps: 1e-5,
            weight_decay: 0.0,
            ..Default::default()
        },
    )?;
    let dist = SceneDistribution {
        obstacle_probability: config.obstacle_probability,
        max_obstacles: config.max_obstacles,
        default_ratio_probability: config.default_ratio_probability,
        weight_ranges: config.weight_ranges,
    };
    let safety = SafetyMargin {
        margin_m: config.safety_margin_m,
        coef: config.safety_coef,
    };
    let mut env = BatchEnv::new(
        dist,
        config.num_envs,
        config.reset_on_success,
        config.max_attempts,
        threads,
        rng.random(),
    )
    .with_safety(safety);
    let mut reward_stats = RunningStats {
        count: 0.0,
        mean: 0.0,
        m2: 0.0,
    };
    let started = Instant::now();
    let mut global_step = 0;
    let mut log = Vec::with_capacity(derived.num_iterations);

    for iteration in 1..=derived.num_iterations {
        let lr = annealed_learning_rate(config, iteration, derived.num_iterations);
        optimizer.set_learning_rate(lr);

        let rollout_started = Instant::now();
        let rollout = collect_rollout(&model, &mut env, &mut rng, config, derived.num_steps)?;
        global_step += config.buffer_size;
        let values = model.values(&rollout.obs)?;
        let (returns, advantages) = advantages(config, &rollout, &mut reward_stats, &values);
        let rollout_s = rollout_started.elapsed().as_secs_f64();

        let update_started = Instant::now();
        let stats = update(
            &model,
            &mut optimizer,
            &vars,
            &mut rng,
            config,
            &rollout,
            &returns,
            &advantages,
        )?;
        let update_s = update_started.elapsed().as_secs_f64();

        let row = log_row(
            &model,
            &env,
            threads,
            config,
            LogInputs {
                iteration,
                global_step,
                learning_rate: lr,
                rollout: &rollout,
                returns: &returns,
                values: &values,
                stats: &stats,
                rollout_s,
                update_s,
                wall_time_s: started.elapsed().as_secs_f64(),
            },
        )?;
        progress(&row);
        log.push(row);
    }
    let wall_time_s = started.elapsed().as_secs_f64();
    Ok(Trained {
        model,
        log,
        wall_time_s,
    })
}

/// Phase 1: the learning rate of `iteration`, annealed linearly to 0 when
/// the config says so.
fn annealed_learning_rate(config: &PpoConfig, iteration: usize, iterations: usize) -> f64 {
    if config.anneal_lr {
        let frac = 1.0 - (iteration - 1) as f64 / iterations as f64;
        frac * config.learning_rate
    } else {
        config.learning_rate
    }
}

/// One rollout's storage (cleanrl's `obs`, `actions`, `logprobs`, `rewards`),
/// already flat: `obs` holds one row per scene, the other vectors one entry
/// per action (`samples_per_scene` consecutive actions per scene).
struct Rollout {
    obs: Vec<[f32; OBS_DIM]>,
    z: Vec<[f32; FREE_NODES]>,
    logp: Vec<f32>,
    rewards: Vec<f64>,
    /// The safety margin's penalties (empty when it is off): they enter the
    /// advantages, not the logged rewards.
    penalties: Vec<f64>,
    /// Actions taken at a scene with an obstacle, and those that entered one.
    with_obstacle: usize,
    collisions: usize,
}

/// Phase 2: `num_steps` batched one-step episodes. At each scene the policy
/// draws `samples_per_scene` actions: with several components it picks one
/// by the gate, then draws from its Gaussian; the log-probability is the
/// mixture's.
fn collect_rollout(
    model: &ActorCritic,
    env: &mut BatchEnv,
    rng: &mut ChaCha8Rng,
    config: &PpoConfig,
    num_steps: usize,
) -> Result<Rollout> {
    let n = config.buffer_size;
    let kk = config.samples_per_scene;
    let s = config.offset_scale_m;
    let std: Vec<f64> = model.log_std()?.iter().map(|l| (*l as f64).exp()).collect();
    let log_std_sum: f64 = std.iter().map(|s| s.ln()).sum();
    let norm = -0.5 * LN_2PI * FREE_NODES as f64 - log_std_sum;
    let mut r = Rollout {
        obs: Vec::with_capacity(n / kk),
        z: Vec::with_capacity(n),
        logp: Vec::with_capacity(n),
        rewards: Vec::with_capacity(n),
        penalties: Vec::with_capacity(n),
        with_obstacle: 0,
        collisions: 0,
    };
    for _ in 0..num_steps {
        let obs: Vec<[f32; OBS_DIM]> = env.tasks().iter().map(|t| t.obs).collect();
        let heads = model.heads(&obs)?;
        let mut actions = Vec::with_capacity(obs.len() * kk);
        for (task, h) in env.tasks().iter().zip(&heads) {
            let prior = crate::path::straight_free_nodes(&task.scene);
            let log_w = h.log_weights();
            for _ in 0..kk {
                let pick = if log_w.len() > 1 {
                    let mut u = rng.random::<f64>();
                    let mut pick = log_w.len() - 1;
                    for (j, lw) in log_w.iter().enumerate() {
                        u -= lw.exp();
                        if u < 0.0 {
                            pick = j;
                            break;
                        }
                    }
                    pick
                } else {
                    0
                };
                let m = &h.means[pick];
                let mut z = [0f32; FREE_NODES];
                for k in 0..FREE_NODES {
                    let eps: f64 = StandardNormal.sample(rng);
                    z[k] = (m[k] as f64 + std[k] * eps) as f32;
                }
                let terms: Vec<f64> = h
                    .means
                    .iter()
                    .zip(&log_w)
                    .map(|(o, lw)| {
                        let sq: f64 = (0..FREE_NODES)
                            .map(|k| ((z[k] - o[k]) as f64 / std[k]).powi(2))
                            .sum();
                        lw + norm - 0.5 * sq
                    })
                    .collect();
                let logp = log_sum_exp(&terms);
                actions.push(squash(&prior, &to_nodes(&model.basis, &z), s));
                r.z.push(z);
                r.logp.push(logp as f32);
            }
        }
        r.with_obstacle += kk
            * env
                .tasks()
                .iter()
                .filter(|t| !t.scene.obstacles().is_empty())
                .count();
        let out = env.step(&actions);
        r.penalties.extend(&out.penalties);
        r.collisions += out.collided.iter().filter(|c| **c).count();
        r.obs.extend(obs);
        r.rewards.extend(out.rewards);
    }
    Ok(r)
}

/// Phase 3: the normalised returns and the advantages `R - b`, `b` the
/// critic's `V(obs)` (`values`, one per scene) or the other actions' mean
/// at the same scene.
fn advantages(
    config: &PpoConfig,
    rollout: &Rollout,
    reward_stats: &mut RunningStats,
    values: &[f32],
) -> (Vec<f32>, Vec<f32>) {
    let kk = config.samples_per_scene;
    if config.norm_reward {
        reward_stats.update(&rollout.rewards);
    }
    let (r_mean, r_std) = if config.norm_reward {
        (reward_stats.mean, reward_stats.std())
    } else {
        (0.0, 1.0)
    };
    let returns: Vec<f32> = rollout
        .rewards
        .iter()
        .enumerate()
        .map(|(i, r)| ((r - rollout.penalties.get(i).unwrap_or(&0.0) - r_mean) / r_std) as f32)
        .collect();
    let advantages: Vec<f32> = match config.baseline {
        Baseline::Critic => returns
            .iter()
            .enumerate()
            .map(|(i, r)| r - values[i / kk])
            .collect(),
        Baseline::Group => returns
            .chunks(kk)
            .flat_map(|g| {
                let sum: f32 = g.iter().sum();
                let others = (kk - 1) as f32;
                g.iter().map(move |r| r - (sum - r) / others)
            })
            .collect(),
    };
    (returns, advantages)
}

/// What the minibatch updates report (means over the minibatches).
struct UpdateStats {
    pg_loss: f64,
    v_loss: f64,
    approx_kl: f64,
    clipfrac: f64,
    entropy: f64,
}

/// Phase 4: `update_epochs` passes of clipped-PPO minibatch steps over the
/// rollout, minibatches of whole scenes (all actions of a scene together),
/// gradients clipped by global norm; stops early past `target_kl`.
#[allow(clippy::too_many_arguments)]
fn update(
    model: &ActorCritic,
    optimizer: &mut AdamW,
    vars: &[Var],
    rng: &mut ChaCha8Rng,
    config: &PpoConfig,
    rollout: &Rollout,
    returns: &[f32],
    advantages: &[f32],
) -> Result<UpdateStats> {
    let kk = config.samples_per_scene;
    let b_obs_flat: Vec<f32> = rollout.obs.iter().flatten().copied().collect();
    let b_z_flat: Vec<f32> = rollout.z.iter().flatten().copied().collect();
    let scenes = config.buffer_size / kk;
    let mb_scenes = config.minibatch_size / kk;
    let mut b_inds: Vec<usize> = (0..scenes).collect();
    let (mut pg_sum, mut v_sum, mut kl_sum, mut clip_sum, mut count) = (0.0, 0.0, 0.0, 0.0, 0usize);
    let mut approx_kl = 0.0;
    let mut entropy = 0.0;
    'epochs: for _epoch in 0..config.update_epochs {
        b_inds.shuffle(rng);
        for mb_inds in b_inds.chunks(mb_scenes) {
            let rows = mb_inds.len();
            let mb = rows * kk;
            let mut mb_obs = Vec::with_capacity(rows * OBS_DIM);
            let mut mb_z = Vec::with_capacity(mb * FREE_NODES);
            let mut mb_logp = Vec::with_capacity(mb);
            let mut mb_adv = Vec::with_capacity(mb);
            let mut mb_ret = Vec::with_capacity(mb);
            for &i in mb_inds {
                mb_obs.extend_from_slice(&b_obs_flat[i * OBS_DIM..(i + 1) * OBS_DIM]);
                let (a, b) = (i * kk, (i + 1) * kk);
                mb_z.extend_from_slice(&b_z_flat[a * FREE_NODES..b * FREE_NODES]);
                mb_logp.extend_from_slice(&rollout.logp[a..b]);
                mb_adv.extend_from_slice(&advantages[a..b]);
                mb_ret.extend_from_slice(&returns[a..b]);
            }
            if config.norm_adv {
                let m = mb_adv.iter().sum::<f32>() / mb as f32;
                let v = mb_adv.iter().map(|a| (a - m).powi(2)).sum::<f32>() / mb as f32;
                let sd = v.sqrt() + 1e-8;
                mb_adv.iter_mut().for_each(|a| *a = (*a - m) / sd);
            }
            let dev = &model.device;
            let mb_obs = Tensor::from_vec(mb_obs, (rows, OBS_DIM), dev)?;
            let mb_z = Tensor::from_vec(mb_z, (rows, kk, FREE_NODES), dev)?;
            let mb_logp = Tensor::from_vec(mb_logp, (rows, kk), dev)?;
            let mb_adv = Tensor::from_vec(mb_adv, (rows, kk), dev)?;
            let mb_ret = Tensor::from_vec(mb_ret, (rows, kk), dev)?;

            let out = model.actor.forward(&mb_obs)?;
            let log_std = model.log_std.as_tensor();
            let inv_std = log_std.neg()?.exp()?;
            let log_std_total = log_std.sum_all()?;
            // `ln N(z; mean, σ)` for every stored action, `[rows, kk]`.
            let gaussian = |mean: &Tensor| -> Result<Tensor> {
                let diff = mb_z
                    .broadcast_sub(&mean.unsqueeze(1)?)?
                    .broadcast_mul(&inv_std)?;
                Ok(diff
                    .sqr()?
                    .sum(2)?
                    .affine(-0.5, -0.5 * LN_2PI * FREE_NODES as f64)?
                    .broadcast_sub(&log_std_total)?)
            };
            let k_modes = model.modes;
            let new_logp = if k_modes > 1 {
                // ln Σ_k softmax(g)_k N(z; mean_k, σ), `[rows, kk]`.
                let logits = out.narrow(1, k_modes * FREE_NODES, k_modes)?;
                let log_w = candle_nn::ops::log_softmax(&logits, 1)?;
                let terms: Vec<Tensor> = (0..k_modes)
                    .map(|k| {
                        gaussian(&out.narrow(1, k * FREE_NODES, FREE_NODES)?)?
                            .broadcast_add(&log_w.narrow(1, k, 1)?)
                            .map_err(anyhow::Error::from)
                    })
                    .collect::<Result<_>>()?;
                let stacked = Tensor::stack(&terms, 2)?;
                let hi = stacked.max_keepdim(2)?.detach();
                let sum = stacked.broadcast_sub(&hi)?.exp()?.sum_keepdim(2)?;
                (sum.log()? + hi)?.squeeze(2)?
            } else {
                gaussian(&out)?
            };
            let logratio = (new_logp - &mb_logp)?;
            let ratio = logratio.exp()?;
            let pg1 = (mb_adv.neg()? * &ratio)?;
            let pg2 = (mb_adv.neg()?
                * ratio.clamp(1.0 - config.clip_coef as f32, 1.0 + config.clip_coef as f32)?)?;
            let pg_loss = pg1.maximum(&pg2)?.mean_all()?;
            let value = model.critic.forward(&mb_obs)?;
            let v_loss = (mb_ret.broadcast_sub(&value)?.sqr()?.mean_all()? * 0.5)?;
            let ent = (log_std_total.clone() + 0.5 * (1.0 + LN_2PI) * FREE_NODES as f64)?;
            let loss = ((&pg_loss - (&ent * config.ent_coef)?)? + (&v_loss * config.vf_coef)?)?;

            let mut grads = loss.backward()?;
            let mut norm2 = 0.0;
            for v in vars {
                if let Some(g) = grads.get(v) {
                    norm2 += scalar(&g.sqr()?.sum_all()?)?;
                }
            }
            let norm = norm2.sqrt();
            if norm > config.max_grad_norm {
                let scale = config.max_grad_norm / (norm + 1e-6);
                for v in vars {
                    if let Some(g) = grads.remove(v) {
                        grads.insert(v, (g * scale)?);
                    }
                }
            }
            optimizer.step(&grads)?;
            let floor = config.min_log_std as f32;
            model
                .log_std
                .set(&model.log_std.as_tensor().clamp(floor, f32::INFINITY)?)?;

            // Diagnostics under cleanrl's names.
            let ratios: Vec<f32> = ratio.flatten_all()?.to_vec1()?;
            let logratios: Vec<f32> = logratio.flatten_all()?.to_vec1()?;
            approx_kl = ratios
                .iter()
                .zip(&logratios)
                .map(|(r, l)| ((r - 1.0) - l) as f64)
                .sum::<f64>()
                / mb as f64;
            let clipped = ratios
                .iter()
                .filter(|r| (**r - 1.0).abs() as f64 > config.clip_coef)
                .count();
            pg_sum += scalar(&pg_loss)?;
            v_sum += scalar(&v_loss)?;
            kl_sum += approx_kl;
            clip_sum += clipped as f64 / mb as f64;
            entropy = scalar(&ent)?;
            count += 1;
        }
        if config.target_kl.is_some_and(|t| approx_kl > t) {
            break 'epochs;
        }
    }
    let c = count.max(1) as f64;
    Ok(UpdateStats {
        pg_loss: pg_sum / c,
        v_loss: v_sum / c,
        approx_kl: kl_sum / c,
        clipfrac: clip_sum / c,
        entropy,
    })
}

/// What `log_row` reads besides the model and the environments.
struct LogInputs<'a> {
    iteration: usize,
    global_step: usize,
    learning_rate: f64,
    rollout: &'a Rollout,
    returns: &'a [f32],
    values: &'a [f32],
    stats: &'a UpdateStats,
    rollout_s: f64,
    update_s: f64,
    wall_time_s: f64,
}

/// Phase 5: the log row of an iteration: the rollout's mean reward, the
/// deterministic policy's reward on the environments' current tasks (as
/// served: the candidate with the best exact reward), the update's
/// diagnostics under cleanrl's names, and the timings.
fn log_row(
    model: &ActorCritic,
    env: &BatchEnv,
    threads: usize,
    config: &PpoConfig,
    x: LogInputs<'_>,
) -> Result<LogRow> {
    let kk = config.samples_per_scene;
    let s = config.offset_scale_m;
    let (_, y_var) = mean_var(x.returns.iter().map(|r| *r as f64));
    let (_, resid_var) = mean_var(
        x.returns
            .iter()
            .enumerate()
            .map(|(i, r)| (r - x.values[i / kk]) as f64),
    );
    let explained_variance = if y_var == 0.0 {
        f64::NAN
    } else {
        1.0 - resid_var / y_var
    };
    let det_obs: Vec<[f32; OBS_DIM]> = env.tasks().iter().map(|t| t.obs).collect();
    let det_actions: Vec<[f64; FREE_NODES]> = model
        .node_means(&det_obs)?
        .iter()
        .zip(env.tasks())
        .map(|(ms, t)| {
            let prior = crate::path::straight_free_nodes(&t.scene);
            ms.iter()
                .map(|m| squash(&prior, m, s))
                .map(|u| (crate::reward::total_reward(&t.scene, &t.personality, &u), u))
                .max_by(|a, b| a.0.total_cmp(&b.0))
                .expect("at least one component")
                .1
        })
        .collect();
    let (det_rewards, _, _) = super::env::score_parallel(env.tasks(), &det_actions, threads, None);
    let std_now = model.log_std()?;
    Ok(LogRow {
        iteration: x.iteration,
        global_step: x.global_step,
        mean_reward: x.rollout.rewards.iter().sum::<f64>() / config.buffer_size as f64,
        deterministic_reward: det_rewards.iter().sum::<f64>() / det_rewards.len() as f64,
        collision_rate: x.rollout.collisions as f64 / x.rollout.with_obstacle.max(1) as f64,
        learning_rate: x.learning_rate,
        pg_loss: x.stats.pg_loss,
        v_loss: x.stats.v_loss,
        entropy: x.stats.entropy,
        approx_kl: x.stats.approx_kl,
        clipfrac: x.stats.clipfrac,
        explained_variance,
        action_std: std_now.iter().map(|l| (*l as f64).exp()).sum::<f64>() / FREE_NODES as f64,
        steps_per_second: x.global_step as f64 / x.wall_time_s,
        rollout_s: x.rollout_s,
        update_s: x.update_s,
        wall_time_s: x.wall_time_s,
    })
}

fn mean_var(xs: impl Iterator<Item = f64> + Clone) -> (f64, f64) {
    let (mut n, mut sum, mut sq) = (0.0, 0.0, 0.0);
    for x in xs {
        n += 1.0;
        sum += x;
        sq += x * x;
    }
    let mean = sum / n;
    (mean, (sq / n - mean * mean).max(0.0))
}

/// Tells glibc's allocator to keep freed memory instead of returning it to
/// the OS: candle allocates fresh buffers for every tensor, and without this
/// a third of the training time goes to page faults.
fn keep_freed_memory() {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    // SAFETY: mallopt only changes allocator thresholds; it is called before
    // the training threads start.
    unsafe {
        libc::mallopt(libc::M_MMAP_THRESHOLD, 32 << 20);
        libc::mallopt(libc::M_TRIM_THRESHOLD, 1 << 30);
        libc::mallopt(libc::M_TOP_PAD, 256 << 20);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn log_sum_exp_and_the_gate_weights_are_stable() {
        assert!((log_sum_exp(&[0.0, 0.0]) - 2f64.ln()).abs() < 1e-12);
        assert!((log_sum_exp(&[-800.0, -800.0]) - (-800.0 + 2f64.ln())).abs() < 1e-9);
        assert_eq!(log_sum_exp(&[1000.0, 0.0]), 1000.0);
        let h = Heads {
            means: vec![[0.0; FREE_NODES]; 3],
            logits: vec![500.0, 0.0, -500.0],
        };
        let w = h.log_weights();
        assert!(w[0].abs() < 1e-12 && w[2] < -999.0);
        let total: f64 = w.iter().map(|l| l.exp()).sum();
        assert!((total - 1.0).abs() < 1e-12);
    }

    #[test]
    fn the_components_start_spread_across_the_corridor_with_undecided_gates() {
        for modes in [2usize, 4] {
            let config = PpoConfig {
                hidden: vec![16],
                action_modes: modes,
                ..PpoConfig::default_config()
            };
            let model = ActorCritic::new(&config, &mut ChaCha8Rng::seed_from_u64(3)).unwrap();
            let offsets = initial_offsets(config.initial_offset_m, config.offset_scale_m, modes);
            if modes == 2 {
                assert_eq!(offsets, [-1.0, 1.0]);
            }
            let obs = [[0.1f32; OBS_DIM]; 3];
            for h in model.heads(&obs).unwrap() {
                assert_eq!(h.means.len(), modes);
                let s = config.offset_scale_m;
                for (m, want) in h.means.iter().zip(&offsets) {
                    let nodes = to_nodes(&model.basis, m);
                    for n in nodes {
                        assert!((s * (n as f64).tanh() - want).abs() < 0.1);
                    }
                }
                for l in &h.logits {
                    assert!(l.abs() < 0.1, "the gate starts undecided: {l}");
                }
            }
            let graph = model.to_graph().unwrap();
            assert_eq!(graph.candidate_count(), modes);
            let ours = model.deterministic_action(&obs).unwrap();
            let plain = graph.forward(&obs[0]);
            assert_eq!(ours[0].len(), modes * FREE_NODES);
            for (a, b) in ours[0].iter().zip(&plain) {
                assert!((a - b).abs() < 1e-5);
            }
        }
    }
}
