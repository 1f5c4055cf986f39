//! PPO for the one-step planning task (a contextual bandit), on candle's
//! automatic differentiation; the network is [`super::network`], its action
//! distribution [`super::mixture`].
//!
//! The log-probabilities are those of the pre-squash offsets `z`: the
//! squash's Jacobian cancels in PPO's ratio, so the loss never evaluates
//! `tanh` (slow on candle's CPU). With `action_modes = K ≥ 2` a rollout picks
//! a component by the gate's softmax and draws from it; PPO's ratio uses the
//! mixture's density. The export answers all `K` means as candidate paths,
//! and the server keeps the one with the best exact reward: where the scene
//! offers several discrete ways around its obstacles, each component can
//! commit to one, instead of a single mean averaging them into an obstacle.
//!
//! One step per episode means no discounting and no bootstrapping (GAE with
//! one step is `R − V`): the value head estimates the expected (normalised)
//! reward of the observation. The advantage is `R - V(obs)` (`baseline =
//! "critic"`) or, by default, `R` minus the mean reward of the other actions
//! sampled at the same scene (`baseline = "group"`, leave-one-out), which is
//! free of critic error.
//!
//! The loop is cleanrl's `ppo_continuous_action.py` in named steps:
//! [`annealed_learning_rate`] → [`collect_rollout`] → [`advantages`] →
//! [`update`] (epochs of minibatch steps: [`Minibatch`] → [`ppo_loss`] →
//! [`clipped_step`]) → [`log_row`].

use std::time::Instant;

use anyhow::Result;
use candle_core::{DType, Tensor, Var};
use candle_nn::{AdamW, Optimizer, ParamsAdamW};
use rand::seq::SliceRandom;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Serialize;

use super::config::{Baseline, PpoConfig};
use super::env::{BatchEnv, SafetyMargin, SceneDistribution};
use super::mixture::{SharedStd, SharedStdTensor, log_density_tensor};
use super::network::{ActorCritic, squash};
use crate::path::FREE_NODES;
use crate::policy::graph::PolicyGraph;
use crate::policy::observation::OBS_DIM;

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
#[derive(Debug, Clone, Copy, Default)]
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

/// The network and its optimiser (cleanrl's `agent` and `optimizer`).
struct Learner {
    model: ActorCritic,
    optimizer: AdamW,
    /// The model's trainable variables, in the optimiser's order.
    vars: Vec<Var>,
}

impl Learner {
    /// A fresh network (weights drawn from `rng`) and Adam (`eps` 1e-5, no
    /// weight decay, as cleanrl).
    fn new(config: &PpoConfig, start: Option<&PolicyGraph>, rng: &mut impl Rng) -> Result<Self> {
        let model = ActorCritic::new(config, rng)?;
        if let Some(graph) = start {
            model.warm_start(graph, config)?;
        }
        let vars = model.vars();
        let optimizer = AdamW::new(
            vars.clone(),
            ParamsAdamW {
                lr: config.learning_rate,
                eps: 1e-5,
                weight_decay: 0.0,
                ..Default::default()
            },
        )?;
        Ok(Learner {
            model,
            optimizer,
            vars,
        })
    }
}

/// The vectorised environments of `config`, their scenes drawn from `seed`.
fn training_env(config: &PpoConfig, threads: usize, seed: u64) -> BatchEnv {
    let dist = SceneDistribution {
        obstacle_probability: config.obstacle_probability,
        max_obstacles: config.max_obstacles,
        default_ratio_probability: config.default_ratio_probability,
        weight_ranges: config.weight_ranges,
        moving_probability: config.moving_probability,
    };
    let safety = SafetyMargin {
        margin_m: config.safety_margin_m,
        coef: config.safety_coef,
    };
    BatchEnv::new(
        dist,
        config.num_envs,
        config.reset_on_success,
        config.max_attempts,
        threads,
        seed,
    )
    .with_safety(safety)
}

/// Worker threads for `threads` (0: all cores).
fn worker_threads(threads: usize) -> usize {
    if threads == 0 {
        std::thread::available_parallelism().map_or(1, |n| n.get())
    } else {
        threads
    }
}

/// Trains a policy with `config`; `progress` is called after every update
/// with the new log row (progress bar, early inspection).
///
/// Each iteration is cleanrl's: anneal the learning rate, collect a rollout,
/// compute the advantages, run the minibatch updates, log.
pub fn train(config: &PpoConfig, progress: impl FnMut(&LogRow)) -> Result<Trained> {
    train_from(config, None, progress)
}

/// As [`train`], the actor starting from `start` (the policy of the
/// config's `init_from`, read by the caller) when given.
pub fn train_from(
    config: &PpoConfig,
    start: Option<&PolicyGraph>,
    mut progress: impl FnMut(&LogRow),
) -> Result<Trained> {
    let derived = config.derive().map_err(anyhow::Error::msg)?;
    let threads = worker_threads(config.threads);
    let mut rng = ChaCha8Rng::seed_from_u64(config.seed);
    let mut learner = Learner::new(config, start, &mut rng)?;
    let mut env = training_env(config, threads, rng.random());
    let mut reward_stats = RunningStats::default();
    let started = Instant::now();
    let mut log = Vec::with_capacity(derived.num_iterations);

    for iteration in 1..=derived.num_iterations {
        let lr = annealed_learning_rate(config, iteration, derived.num_iterations);
        learner.optimizer.set_learning_rate(lr);

        let rollout_started = Instant::now();
        let rollout = collect_rollout(
            &learner.model,
            &mut env,
            &mut rng,
            config,
            derived.num_steps,
        )?;
        let values = learner.model.values(&rollout.obs)?;
        let adv = advantages(config, &rollout, &mut reward_stats, &values);
        let rollout_s = rollout_started.elapsed().as_secs_f64();

        let update_started = Instant::now();
        let stats = update(&mut learner, &mut rng, config, &rollout, &adv)?;
        let update_s = update_started.elapsed().as_secs_f64();

        let inputs = LogInputs {
            iteration,
            global_step: iteration * config.buffer_size,
            learning_rate: lr,
            rollout: &rollout,
            returns: &adv.returns,
            values: &values,
            stats: &stats,
            rollout_s,
            update_s,
            wall_time_s: started.elapsed().as_secs_f64(),
        };
        let row = log_row(&learner.model, &env, threads, config, inputs)?;
        progress(&row);
        log.push(row);
    }
    Ok(Trained {
        model: learner.model,
        log,
        wall_time_s: started.elapsed().as_secs_f64(),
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
/// draws `samples_per_scene` actions from its mixture and stores each with
/// the mixture's log-density.
fn collect_rollout(
    model: &ActorCritic,
    env: &mut BatchEnv,
    rng: &mut ChaCha8Rng,
    config: &PpoConfig,
    num_steps: usize,
) -> Result<Rollout> {
    let n = config.buffer_size;
    let kk = config.samples_per_scene;
    let std = SharedStd::from_log_std(&model.log_std()?);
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
            let mixture = h.mixture(&std);
            for _ in 0..kk {
                let z = mixture.sample(rng);
                let logp = mixture.log_density(&z);
                actions.push(squash(&prior, &model.to_nodes(&z), config.offset_scale_m));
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

/// The regression targets and advantages of a rollout, one per action.
struct Advantages {
    /// The normalised rewards (less the safety margin's penalties).
    returns: Vec<f32>,
    advantages: Vec<f32>,
}

/// Phase 3: the normalised returns and the advantages `R - b`, `b` the
/// critic's `V(obs)` (`values`, one per scene) or the other actions' mean
/// at the same scene.
fn advantages(
    config: &PpoConfig,
    rollout: &Rollout,
    reward_stats: &mut RunningStats,
    values: &[f32],
) -> Advantages {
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
    Advantages {
        returns,
        advantages,
    }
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
fn update(
    learner: &mut Learner,
    rng: &mut ChaCha8Rng,
    config: &PpoConfig,
    rollout: &Rollout,
    adv: &Advantages,
) -> Result<UpdateStats> {
    let kk = config.samples_per_scene;
    let batch = Batch::flatten(rollout, adv);
    let mut b_inds: Vec<usize> = (0..config.buffer_size / kk).collect();
    let mut diagnostics = Diagnostics::default();
    for _epoch in 0..config.update_epochs {
        b_inds.shuffle(rng);
        for mb_inds in b_inds.chunks(config.minibatch_size / kk) {
            let mb = Minibatch::gather(&batch, mb_inds, config, learner.model.device())?;
            let losses = ppo_loss(&learner.model, config, &mb)?;
            clipped_step(learner, config, &losses.loss)?;
            diagnostics.record(&losses, config.clip_coef)?;
        }
        if config.target_kl.is_some_and(|t| diagnostics.approx_kl > t) {
            break;
        }
    }
    Ok(diagnostics.mean())
}

/// The rollout flattened for the minibatches (cleanrl's `b_` arrays).
struct Batch<'a> {
    b_obs: Vec<f32>,
    b_z: Vec<f32>,
    b_logp: &'a [f32],
    b_advantages: &'a [f32],
    b_returns: &'a [f32],
}

impl<'a> Batch<'a> {
    fn flatten(rollout: &'a Rollout, adv: &'a Advantages) -> Self {
        Batch {
            b_obs: rollout.obs.iter().flatten().copied().collect(),
            b_z: rollout.z.iter().flatten().copied().collect(),
            b_logp: &rollout.logp,
            b_advantages: &adv.advantages,
            b_returns: &adv.returns,
        }
    }
}

/// One minibatch of whole scenes as tensors (cleanrl's `mb_` slices):
/// `obs` `[rows, OBS_DIM]`, the others `[rows, kk]` (`z` `[rows, kk, 10]`).
struct Minibatch {
    obs: Tensor,
    z: Tensor,
    logp: Tensor,
    advantages: Tensor,
    returns: Tensor,
}

impl Minibatch {
    /// The scenes `mb_inds` of `batch`, their advantages normalised when the
    /// config says so.
    fn gather(
        batch: &Batch<'_>,
        mb_inds: &[usize],
        config: &PpoConfig,
        dev: &candle_core::Device,
    ) -> Result<Self> {
        let kk = config.samples_per_scene;
        let rows = mb_inds.len();
        let mb = rows * kk;
        let mut mb_obs = Vec::with_capacity(rows * OBS_DIM);
        let mut mb_z = Vec::with_capacity(mb * FREE_NODES);
        let mut mb_logp = Vec::with_capacity(mb);
        let mut mb_adv = Vec::with_capacity(mb);
        let mut mb_ret = Vec::with_capacity(mb);
        for &i in mb_inds {
            mb_obs.extend_from_slice(&batch.b_obs[i * OBS_DIM..(i + 1) * OBS_DIM]);
            let (a, b) = (i * kk, (i + 1) * kk);
            mb_z.extend_from_slice(&batch.b_z[a * FREE_NODES..b * FREE_NODES]);
            mb_logp.extend_from_slice(&batch.b_logp[a..b]);
            mb_adv.extend_from_slice(&batch.b_advantages[a..b]);
            mb_ret.extend_from_slice(&batch.b_returns[a..b]);
        }
        if config.norm_adv {
            let m = mb_adv.iter().sum::<f32>() / mb as f32;
            let v = mb_adv.iter().map(|a| (a - m).powi(2)).sum::<f32>() / mb as f32;
            let sd = v.sqrt() + 1e-8;
            mb_adv.iter_mut().for_each(|a| *a = (*a - m) / sd);
        }
        Ok(Minibatch {
            obs: Tensor::from_vec(mb_obs, (rows, OBS_DIM), dev)?,
            z: Tensor::from_vec(mb_z, (rows, kk, FREE_NODES), dev)?,
            logp: Tensor::from_vec(mb_logp, (rows, kk), dev)?,
            advantages: Tensor::from_vec(mb_adv, (rows, kk), dev)?,
            returns: Tensor::from_vec(mb_ret, (rows, kk), dev)?,
        })
    }
}

/// PPO's loss on one minibatch and the terms it is made of.
struct Losses {
    /// `pg_loss − ent_coef · entropy + vf_coef · v_loss`.
    loss: Tensor,
    pg_loss: Tensor,
    v_loss: Tensor,
    entropy: Tensor,
    /// `new_logp − stored_logp` and its exponential, per action.
    logratio: Tensor,
    ratio: Tensor,
}

/// The clipped surrogate objective, the value loss and the entropy bonus.
fn ppo_loss(model: &ActorCritic, config: &PpoConfig, mb: &Minibatch) -> Result<Losses> {
    let out = model.actor_forward(&mb.obs)?;
    let std = SharedStdTensor::new(model.log_std_tensor())?;
    let new_logp = log_density_tensor(&out, model.modes(), &mb.z, &std)?;
    let logratio = (new_logp - &mb.logp)?;
    let ratio = logratio.exp()?;
    let pg1 = (mb.advantages.neg()? * &ratio)?;
    let clip = config.clip_coef as f32;
    let pg2 = (mb.advantages.neg()? * ratio.clamp(1.0 - clip, 1.0 + clip)?)?;
    let pg_loss = pg1.maximum(&pg2)?.mean_all()?;
    let value = model.critic_forward(&mb.obs)?;
    let v_loss = (mb.returns.broadcast_sub(&value)?.sqr()?.mean_all()? * 0.5)?;
    let entropy = std.entropy()?;
    let loss = ((&pg_loss - (&entropy * config.ent_coef)?)? + (&v_loss * config.vf_coef)?)?;
    Ok(Losses {
        loss,
        pg_loss,
        v_loss,
        entropy,
        logratio,
        ratio,
    })
}

/// One optimiser step on `loss`: gradients rescaled to a global L2 norm of
/// at most `max_grad_norm`, then the log standard deviation held at
/// `min_log_std` or above.
fn clipped_step(learner: &mut Learner, config: &PpoConfig, loss: &Tensor) -> Result<()> {
    let mut grads = loss.backward()?;
    let mut norm2 = 0.0;
    for v in &learner.vars {
        if let Some(g) = grads.get(v) {
            norm2 += scalar(&g.sqr()?.sum_all()?)?;
        }
    }
    let norm = norm2.sqrt();
    if norm > config.max_grad_norm {
        let scale = config.max_grad_norm / (norm + 1e-6);
        for v in &learner.vars {
            if let Some(g) = grads.remove(v) {
                grads.insert(v, (g * scale)?);
            }
        }
    }
    learner.optimizer.step(&grads)?;
    learner.model.clamp_log_std(config.min_log_std as f32)
}

/// The minibatches' diagnostics under cleanrl's names, summed.
#[derive(Default)]
struct Diagnostics {
    pg_sum: f64,
    v_sum: f64,
    kl_sum: f64,
    clip_sum: f64,
    count: usize,
    /// The last minibatch's approximate KL (the early stop reads it).
    approx_kl: f64,
    /// The last minibatch's entropy.
    entropy: f64,
}

impl Diagnostics {
    fn record(&mut self, losses: &Losses, clip_coef: f64) -> Result<()> {
        let ratios: Vec<f32> = losses.ratio.flatten_all()?.to_vec1()?;
        let logratios: Vec<f32> = losses.logratio.flatten_all()?.to_vec1()?;
        let mb = ratios.len() as f64;
        self.approx_kl = ratios
            .iter()
            .zip(&logratios)
            .map(|(r, l)| ((r - 1.0) - l) as f64)
            .sum::<f64>()
            / mb;
        let clipped = ratios
            .iter()
            .filter(|r| (**r - 1.0).abs() as f64 > clip_coef)
            .count();
        self.pg_sum += scalar(&losses.pg_loss)?;
        self.v_sum += scalar(&losses.v_loss)?;
        self.kl_sum += self.approx_kl;
        self.clip_sum += clipped as f64 / mb;
        self.entropy = scalar(&losses.entropy)?;
        self.count += 1;
        Ok(())
    }

    fn mean(&self) -> UpdateStats {
        let c = self.count.max(1) as f64;
        UpdateStats {
            pg_loss: self.pg_sum / c,
            v_loss: self.v_sum / c,
            approx_kl: self.kl_sum / c,
            clipfrac: self.clip_sum / c,
            entropy: self.entropy,
        }
    }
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
