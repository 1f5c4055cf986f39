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
//! With `action_modes = 2` the policy is a mixture of two such Gaussians
//! (two means and a gate logit from the same MLP, one shared standard
//! deviation): one starts left of the straight line, the other right, and the
//! deterministic action is the mean of the likelier one, so the policy
//! commits to a side instead of averaging both sides into the obstacle.
//!
//! One step per episode means no discounting and no bootstrapping: the value
//! head estimates the expected (normalised) reward of the observation. The
//! advantage is `R - V(obs)` (`baseline = "critic"`) or, by default, `R`
//! minus the mean reward of the other actions sampled at the same scene
//! (`baseline = "group"`, leave-one-out), which is free of critic error.
//!
//! The loop reads top to bottom in the phases of cleanrl's
//! `ppo_continuous_action.py`: anneal → rollout → advantages → flatten (`b_`)
//! → minibatch update (`mb_`) → log.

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
use crate::policy::graph::{AlternativeMode, Dense, PolicyGraph};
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
    /// Outputs the first mean (10), then with two modes the second mean (10)
    /// and the gate logit (1).
    actor: Mlp,
    /// Components of the Gaussian mixture (1 or 2).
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

/// One row of the actor's output: the first component's mean, and with two
/// modes the second component's mean and the first's logit.
#[derive(Debug, Clone, Copy)]
pub struct Heads {
    pub a: [f32; FREE_NODES],
    pub b: Option<([f32; FREE_NODES], f32)>,
}

impl Heads {
    fn from_row(row: &[f32]) -> Self {
        let a = row[..FREE_NODES].try_into().expect("10 means");
        let b = (row.len() > FREE_NODES).then(|| {
            (
                row[FREE_NODES..2 * FREE_NODES]
                    .try_into()
                    .expect("10 means"),
                row[2 * FREE_NODES],
            )
        });
        Heads { a, b }
    }

    /// The deterministic action's mean: the likelier component's.
    pub fn deterministic(&self) -> &[f32; FREE_NODES] {
        match &self.b {
            Some((b, gate)) if *gate <= 0.0 => b,
            _ => &self.a,
        }
    }
}

/// `ln σ(x)`, stably: `min(x, 0) − ln(1 + e^{−|x|})`.
fn ln_sigmoid(x: f64) -> f64 {
    x.min(0.0) - (-x.abs()).exp().ln_1p()
}

/// `ln σ(x)` on a tensor.
fn ln_sigmoid_t(x: &Tensor) -> Result<Tensor> {
    let soft = (x.abs()?.neg()?.exp()? + 1.0)?.log()?;
    Ok(((x - x.relu()?)? - soft)?)
}

/// `z · Q` for one row.
fn to_nodes(q: &[[f64; FREE_NODES]; FREE_NODES], z: &[f32; FREE_NODES]) -> [f32; FREE_NODES] {
    std::array::from_fn(|k| (0..FREE_NODES).map(|j| z[j] as f64 * q[j][k]).sum::<f64>() as f32)
}

impl ActorCritic {
    pub fn new(config: &PpoConfig, rng: &mut impl Rng) -> Result<Self> {
        let device = Device::Cpu;
        let modes = config.action_modes.clamp(1, 2);
        let mut dims = vec![OBS_DIM];
        dims.extend(&config.hidden);
        dims.push(FREE_NODES * modes + (modes - 1));
        let actor = Mlp::new(&dims, 0.01, rng, &device)?;
        let basis = if config.smooth_basis {
            sine_basis()
        } else {
            identity()
        };
        // Start the mean path `initial_offset_m` from the straight line: the
        // node-space shift is constant, in the Gaussian's coordinates `shift · Q`.
        // A second component starts as far on the other side.
        let shift_z = |offset_m: f64| -> Vec<f32> {
            let shift = (offset_m / config.offset_scale_m).atanh();
            (0..FREE_NODES)
                .map(|j| (0..FREE_NODES).map(|k| shift * basis[k][j]).sum::<f64>() as f32)
                .collect()
        };
        let mut shifts = shift_z(config.initial_offset_m);
        if modes == 2 {
            shifts.extend(shift_z(-config.initial_offset_m));
            shifts.push(0.0);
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
        let width = FREE_NODES * self.modes + (self.modes - 1);
        Ok(flat.chunks_exact(width).map(Heads::from_row).collect())
    }

    /// The pre-squash node offsets of the deterministic action (`mean · Q`).
    pub fn node_mean(&self, obs: &[[f32; OBS_DIM]]) -> Result<Vec<[f32; FREE_NODES]>> {
        Ok(self
            .heads(obs)?
            .iter()
            .map(|h| to_nodes(&self.basis, h.deterministic()))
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

    /// The deterministic action computed with candle tensors (the trainer's own
    /// forward pass, for the export parity test): `clip(obs·A + c + s ⊙
    /// tanh(mean), -5, 5)`.
    pub fn deterministic_action(&self, obs: &[[f32; OBS_DIM]]) -> Result<Vec<[f32; FREE_NODES]>> {
        let x = self.obs_tensor(obs)?;
        let (a, c) = straight_line_prior();
        let a = Tensor::from_vec(a, (OBS_DIM, FREE_NODES), &self.device)?;
        let c = Tensor::from_vec(c, FREE_NODES, &self.device)?;
        let s = Tensor::full(self.offset_scale_m as f32, FREE_NODES, &self.device)?;
        let out = self.actor.forward(&x)?;
        let mean = if self.modes == 2 {
            let a = out.narrow(1, 0, FREE_NODES)?;
            let b = out.narrow(1, FREE_NODES, FREE_NODES)?;
            let first = out
                .narrow(1, 2 * FREE_NODES, 1)?
                .gt(0f32)?
                .broadcast_as(a.shape())?
                .contiguous()?;
            first.where_cond(&a.contiguous()?, &b.contiguous()?)?
        } else {
            out
        };
        let offset = mean
            .matmul(&self.basis_tensor()?)?
            .tanh()?
            .broadcast_mul(&s)?;
        let u = x
            .matmul(&a)?
            .broadcast_add(&c)?
            .add(&offset)?
            .clamp(-WALL_X_M as f32, WALL_X_M as f32)?;
        let flat: Vec<f32> = u.flatten_all()?.to_vec1()?;
        Ok(flat
            .chunks_exact(FREE_NODES)
            .map(|c| c.try_into().expect("10 per row"))
            .collect())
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
        let alternative = (self.modes == 2).then(|| AlternativeMode {
            mean: fold(rows(FREE_NODES, FREE_NODES)),
            gate: rows(2 * FREE_NODES, 1),
        });
        Ok(PolicyGraph {
            obs_dim: OBS_DIM,
            layers,
            prior_matrix,
            prior_offset,
            offset_scale: vec![self.offset_scale_m as f32; FREE_NODES],
            alternative,
            candidates: self.modes > 1,
        })
    }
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
    let mut env = BatchEnv::new(
        dist,
        config.num_envs,
        config.reset_on_success,
        config.max_attempts,
        threads,
        rng.random(),
    );
    let s = config.offset_scale_m;
    let safety = SafetyMargin {
        margin_m: config.safety_margin_m,
        coef: config.safety_coef,
    };
    let mut reward_stats = RunningStats {
        count: 0.0,
        mean: 0.0,
        m2: 0.0,
    };
    let started = Instant::now();
    let mut global_step = 0;
    let mut log = Vec::with_capacity(derived.num_iterations);
    let n = config.buffer_size;

    for iteration in 1..=derived.num_iterations {
        // Phase 1: anneal the learning rate.
        let frac = 1.0 - (iteration - 1) as f64 / derived.num_iterations as f64;
        let lr = if config.anneal_lr {
            frac * config.learning_rate
        } else {
            config.learning_rate
        };
        optimizer.set_learning_rate(lr);

        // Phase 2: rollout — `num_steps` batched one-step episodes.
        let rollout_started = Instant::now();
        let std: Vec<f64> = model.log_std()?.iter().map(|l| (*l as f64).exp()).collect();
        let log_std_sum: f64 = std.iter().map(|s| s.ln()).sum();
        // `b_obs` holds one row per scene, the other `b_` vectors one entry
        // per action (`kk` consecutive actions per scene).
        let kk = config.samples_per_scene;
        let mut b_obs: Vec<[f32; OBS_DIM]> = Vec::with_capacity(n / kk);
        let mut b_z: Vec<[f32; FREE_NODES]> = Vec::with_capacity(n);
        let mut b_logp: Vec<f32> = Vec::with_capacity(n);
        let mut b_rewards: Vec<f64> = Vec::with_capacity(n);
        // The safety margin's penalties (empty when it is off): they enter
        // the advantages, not the logged rewards.
        let mut b_penalties: Vec<f64> = Vec::with_capacity(n);
        let (mut with_obstacle, mut collisions) = (0usize, 0usize);
        for _ in 0..derived.num_steps {
            let obs: Vec<[f32; OBS_DIM]> = env.tasks().iter().map(|t| t.obs).collect();
            let heads = model.heads(&obs)?;
            let mut actions = Vec::with_capacity(obs.len() * kk);
            let norm = -0.5 * LN_2PI * FREE_NODES as f64 - log_std_sum;
            for (task, h) in env.tasks().iter().zip(&heads) {
                let prior = crate::path::straight_free_nodes(&task.scene);
                for _ in 0..kk {
                    // Pick the component, then draw from its Gaussian; the
                    // log-probability is the mixture's.
                    let (m, other) = match &h.b {
                        Some((b, gate)) => {
                            let first = rng.random::<f64>() < 1.0 / (1.0 + (-*gate as f64).exp());
                            if first {
                                (&h.a, Some((b, *gate as f64)))
                            } else {
                                (b, Some((&h.a, -*gate as f64)))
                            }
                        }
                        None => (&h.a, None),
                    };
                    let mut z = [0f32; FREE_NODES];
                    let mut sq = 0.0;
                    for k in 0..FREE_NODES {
                        let eps: f64 = StandardNormal.sample(&mut rng);
                        z[k] = (m[k] as f64 + std[k] * eps) as f32;
                        sq += eps * eps;
                    }
                    let mut logp = norm - 0.5 * sq;
                    if let Some((o, logit)) = other {
                        // `logit` is the picked component's logit.
                        let sq_other: f64 = (0..FREE_NODES)
                            .map(|k| ((z[k] - o[k]) as f64 / std[k]).powi(2))
                            .sum();
                        let la = ln_sigmoid(logit) + logp;
                        let lb = ln_sigmoid(-logit) + norm - 0.5 * sq_other;
                        let hi = la.max(lb);
                        logp = hi + ((la - hi).exp() + (lb - hi).exp()).ln();
                    }
                    actions.push(squash(&prior, &to_nodes(&model.basis, &z), s));
                    b_z.push(z);
                    b_logp.push(logp as f32);
                }
            }
            with_obstacle += kk
                * env
                    .tasks()
                    .iter()
                    .filter(|t| !t.scene.obstacles().is_empty())
                    .count();
            if safety.coef > 0.0 {
                for (i, a) in actions.iter().enumerate() {
                    b_penalties.push(safety.penalty(&env.tasks()[i / kk], a));
                }
            }
            let out = env.step(&actions);
            collisions += out.collided.iter().filter(|c| **c).count();
            b_obs.extend(obs);
            b_rewards.extend(out.rewards);
        }
        global_step += n;

        // Phase 3: advantages — `R - b` on normalised rewards, `b` the
        // critic's `V(obs)` or the other actions' mean at the same scene.
        if config.norm_reward {
            reward_stats.update(&b_rewards);
        }
        let (r_mean, r_std) = if config.norm_reward {
            (reward_stats.mean, reward_stats.std())
        } else {
            (0.0, 1.0)
        };
        let b_returns: Vec<f32> = b_rewards
            .iter()
            .enumerate()
            .map(|(i, r)| ((r - b_penalties.get(i).unwrap_or(&0.0) - r_mean) / r_std) as f32)
            .collect();
        let b_values = model.values(&b_obs)?;
        let b_advantages: Vec<f32> = match config.baseline {
            Baseline::Critic => b_returns
                .iter()
                .enumerate()
                .map(|(i, r)| r - b_values[i / kk])
                .collect(),
            Baseline::Group => b_returns
                .chunks(kk)
                .flat_map(|g| {
                    let sum: f32 = g.iter().sum();
                    let others = (kk - 1) as f32;
                    g.iter().map(move |r| r - (sum - r) / others)
                })
                .collect(),
        };

        // Phase 4: flatten — the buffer is already flat (`b_` vectors); the
        // observations and actions become tensors once per update.
        let b_obs_flat: Vec<f32> = b_obs.iter().flatten().copied().collect();
        let b_z_flat: Vec<f32> = b_z.iter().flatten().copied().collect();
        let rollout_s = rollout_started.elapsed().as_secs_f64();

        // Phase 5: minibatch updates.
        let update_started = Instant::now();
        let scenes = n / kk;
        let mb_scenes = config.minibatch_size / kk;
        let mut b_inds: Vec<usize> = (0..scenes).collect();
        let (mut pg_sum, mut v_sum, mut kl_sum, mut clip_sum, mut count) =
            (0.0, 0.0, 0.0, 0.0, 0usize);
        let mut approx_kl = 0.0;
        let mut entropy = 0.0;
        'epochs: for _epoch in 0..config.update_epochs {
            b_inds.shuffle(&mut rng);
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
                    mb_logp.extend_from_slice(&b_logp[a..b]);
                    mb_adv.extend_from_slice(&b_advantages[a..b]);
                    mb_ret.extend_from_slice(&b_returns[a..b]);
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
                let new_logp = if model.modes == 2 {
                    let la = gaussian(&out.narrow(1, 0, FREE_NODES)?)?;
                    let lb = gaussian(&out.narrow(1, FREE_NODES, FREE_NODES)?)?;
                    let gate = out.narrow(1, 2 * FREE_NODES, 1)?;
                    let la = la.broadcast_add(&ln_sigmoid_t(&gate)?)?;
                    let lb = lb.broadcast_add(&ln_sigmoid_t(&gate.neg()?)?)?;
                    let hi = la.maximum(&lb)?.detach();
                    let sum = ((la - &hi)?.exp()? + (lb - &hi)?.exp()?)?;
                    (sum.log()? + hi)?
                } else {
                    gaussian(&out)?
                };
                let logratio = (new_logp - &mb_logp)?;
                let ratio = logratio.exp()?;
                let pg1 = (mb_adv.neg()? * &ratio)?;
                let pg2 = (mb_adv.neg()?
                    * ratio
                        .clamp(1.0 - config.clip_coef as f32, 1.0 + config.clip_coef as f32)?)?;
                let pg_loss = pg1.maximum(&pg2)?.mean_all()?;
                let value = model.critic.forward(&mb_obs)?;
                let v_loss = (mb_ret.broadcast_sub(&value)?.sqr()?.mean_all()? * 0.5)?;
                let ent = (log_std_total.clone() + 0.5 * (1.0 + LN_2PI) * FREE_NODES as f64)?;
                let loss = ((&pg_loss - (&ent * config.ent_coef)?)? + (&v_loss * config.vf_coef)?)?;

                let mut grads = loss.backward()?;
                let mut norm2 = 0.0;
                for v in &vars {
                    if let Some(g) = grads.get(v) {
                        norm2 += scalar(&g.sqr()?.sum_all()?)?;
                    }
                }
                let norm = norm2.sqrt();
                if norm > config.max_grad_norm {
                    let scale = config.max_grad_norm / (norm + 1e-6);
                    for v in &vars {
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

        let update_s = update_started.elapsed().as_secs_f64();

        // Phase 6: log.
        let (y_mean, y_var) = mean_var(b_returns.iter().map(|x| *x as f64));
        let (_, resid_var) = mean_var(
            b_returns
                .iter()
                .enumerate()
                .map(|(i, r)| (r - b_values[i / kk]) as f64),
        );
        let explained_variance = if y_var == 0.0 {
            f64::NAN
        } else {
            1.0 - resid_var / y_var
        };
        let _ = y_mean;
        let det_obs: Vec<[f32; OBS_DIM]> = env.tasks().iter().map(|t| t.obs).collect();
        let det_actions: Vec<[f64; FREE_NODES]> = model
            .node_mean(&det_obs)?
            .iter()
            .zip(env.tasks())
            .map(|(m, t)| squash(&crate::path::straight_free_nodes(&t.scene), m, s))
            .collect();
        let (det_rewards, _) = super::env::score_parallel(env.tasks(), &det_actions, threads);
        let wall = started.elapsed().as_secs_f64();
        let std_now = model.log_std()?;
        let row = LogRow {
            iteration,
            global_step,
            mean_reward: b_rewards.iter().sum::<f64>() / n as f64,
            deterministic_reward: det_rewards.iter().sum::<f64>() / det_rewards.len() as f64,
            collision_rate: collisions as f64 / with_obstacle.max(1) as f64,
            learning_rate: lr,
            pg_loss: pg_sum / count.max(1) as f64,
            v_loss: v_sum / count.max(1) as f64,
            entropy,
            approx_kl: kl_sum / count.max(1) as f64,
            clipfrac: clip_sum / count.max(1) as f64,
            explained_variance,
            action_std: std_now.iter().map(|l| (*l as f64).exp()).sum::<f64>() / FREE_NODES as f64,
            steps_per_second: global_step as f64 / wall,
            rollout_s,
            update_s,
            wall_time_s: wall,
        };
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
    fn ln_sigmoid_is_stable_and_agrees_with_its_tensor_form() {
        let xs = [-800.0, -30.0, -2.5, -1e-3, 0.0, 1e-3, 2.5, 30.0, 800.0];
        for &x in &xs {
            let got = ln_sigmoid(x);
            assert!(got.is_finite() && got <= 0.0, "ln σ({x}) = {got}");
            if x.abs() < 30.0 {
                let naive = (1.0 / (1.0 + (-x).exp())).ln();
                assert!((got - naive).abs() < 1e-12, "ln σ({x}): {got} vs {naive}");
            }
        }
        // Far out: ln σ(x) ≈ x for x ≪ 0, ≈ −e^{−x} for x ≫ 0.
        assert_eq!(ln_sigmoid(-800.0), -800.0);
        assert!(ln_sigmoid(30.0).abs() < 1e-12);
        let t = Tensor::from_vec(xs.map(|x| x as f32).to_vec(), xs.len(), &Device::Cpu).unwrap();
        let tensor: Vec<f32> = ln_sigmoid_t(&t).unwrap().to_vec1().unwrap();
        for (x, v) in xs.iter().zip(tensor) {
            let want = ln_sigmoid(*x) as f32;
            assert!(
                (v - want).abs() <= 1e-5 * want.abs().max(1.0),
                "{x}: {v} vs {want}"
            );
        }
    }

    #[test]
    fn the_two_modes_start_on_either_side_and_the_gate_picks_the_likelier() {
        let config = PpoConfig {
            hidden: vec![16],
            ..PpoConfig::default_config()
        };
        let model = ActorCritic::new(&config, &mut ChaCha8Rng::seed_from_u64(3)).unwrap();
        let obs = [[0.1f32; OBS_DIM]; 3];
        for h in model.heads(&obs).unwrap() {
            let (b, gate) = h.b.expect("two modes");
            let a_nodes = to_nodes(&model.basis, &h.a);
            let b_nodes = to_nodes(&model.basis, &b);
            // −1 m and +1 m from the straight line (tanh⁻¹ of ∓1/6 each).
            let s = config.offset_scale_m;
            for k in 0..FREE_NODES {
                assert!((s * (a_nodes[k] as f64).tanh() + 1.0).abs() < 0.1);
                assert!((s * (b_nodes[k] as f64).tanh() - 1.0).abs() < 0.1);
            }
            assert!(gate.abs() < 0.1, "the gate starts undecided: {gate}");
            let want = if gate > 0.0 { h.a } else { b };
            assert_eq!(*h.deterministic(), want);
        }
        let forced = Heads {
            a: [1.0; FREE_NODES],
            b: Some(([2.0; FREE_NODES], -0.5)),
        };
        assert_eq!(*forced.deterministic(), [2.0; FREE_NODES]);
    }
}
