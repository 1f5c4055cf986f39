//! Every hyperparameter of the trainer in one struct ([`PpoConfig`]), with the
//! values derived from them computed once ([`Derived`]), and the two named
//! configurations: `paper` (the paper's §7 numbers) and `default` (the one the
//! bundled policy is trained with).

use serde::{Deserialize, Serialize};

use crate::policy::observation::{RatioRange, WeightRanges};

/// The most mixture components a policy may have (the bound of
/// [`PpoConfig::action_modes`]).
pub const MAX_MODES: usize = 8;

/// The trainer's hyperparameters (cleanrl names). One episode is one step
/// (observe, output ten nodes, receive the reward), so there is no discount
/// factor and no GAE: the advantage is `R - V(obs)`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PpoConfig {
    /// Seed of every random choice (scenes, personalities, actions, shuffles, weights).
    pub seed: u64,
    /// Environment steps (= episodes) in the whole run.
    pub total_timesteps: usize,
    /// Adam's step size at the start (annealed linearly to 0 when `anneal_lr`).
    pub learning_rate: f64,
    /// Anneal the learning rate linearly to zero over the run.
    pub anneal_lr: bool,
    /// Environments stepped together (the vectorised batch).
    pub num_envs: usize,
    /// Actions sampled per scene in one step (`k` attempts at the same scene,
    /// sharing one forward pass of the networks in the update). The step
    /// counts below count actions.
    pub samples_per_scene: usize,
    /// Steps collected per update, over all environments (ML-Agents' "buffer size").
    pub buffer_size: usize,
    /// Samples per gradient step (ML-Agents' "batch size").
    pub minibatch_size: usize,
    /// Passes over the buffer per update.
    pub update_epochs: usize,
    /// PPO's surrogate clipping `ε`.
    pub clip_coef: f64,
    /// Weight of the entropy bonus.
    pub ent_coef: f64,
    /// Weight of the value loss.
    pub vf_coef: f64,
    /// Gradients are rescaled to at most this global L2 norm.
    pub max_grad_norm: f64,
    /// Stop an update's epochs early when the approximate KL exceeds this (`None`: never).
    pub target_kl: Option<f64>,
    /// Normalise advantages per minibatch.
    pub norm_adv: bool,
    /// Divide rewards by their running standard deviation (and remove the running mean).
    pub norm_reward: bool,
    /// The baseline subtracted from each reward to form its advantage.
    pub baseline: Baseline,
    /// Width of each hidden layer of the policy network.
    pub hidden: Vec<usize>,
    /// Width of each hidden layer of the value network.
    pub critic_hidden: Vec<usize>,
    /// Initial log standard deviation of the (pre-squash) Gaussian.
    pub initial_log_std: f64,
    /// Lower bound of the log standard deviation.
    pub min_log_std: f64,
    /// Explore in the sine basis of the path (modes vanishing at S and G)
    /// rather than node by node: smooth perturbations instead of zigzags.
    pub smooth_basis: bool,
    /// Mode `j` (1-based) starts with standard deviation `exp(initial_log_std) / j^mode_std_decay`.
    pub mode_std_decay: f64,
    /// Node offset from the prior, metres: `u = prior + offset_scale_m · tanh(z)`.
    pub offset_scale_m: f64,
    /// Initial offset of the mean path from the straight line, metres (negative:
    /// towards the left). Makes the mean commit to one side of an obstacle.
    pub initial_offset_m: f64,
    /// Components `K` of the policy's Gaussian mixture: 1 (one Gaussian), or
    /// up to [`MAX_MODES`] (`K` means and a softmax gate). With `K ≥ 2` the
    /// model answers all `K` means as candidate paths and the server keeps
    /// the best by the exact reward, so the policy can commit to one of
    /// several ways around the obstacles instead of averaging them into a
    /// path through one.
    pub action_modes: usize,
    /// Probability that a scene has any obstacle.
    pub obstacle_probability: f64,
    /// Probability that each obstacle moves, timed to meet the walker
    /// (`crate::distribution`; 0, the default of configs that do not name
    /// it: every scene still). A model trained with it above 0 reads motion
    /// (its card's `moving_obstacles`).
    #[serde(default)]
    pub moving_probability: f64,
    /// A scene with obstacles has `1..=max_obstacles` of them (uniformly);
    /// also the model card's `max_obstacles`. At most the observation's
    /// slots (4).
    pub max_obstacles: usize,
    /// Width of the training-only safety margin around the obstacle, metres
    /// (see [`super::env::SafetyMargin`]).
    pub safety_margin_m: f64,
    /// Strength of the safety margin's penalty (0: off, the plain docs/model.md reward).
    pub safety_coef: f64,
    /// Keep a scene whose path entered the obstacle for another attempt (paper §4).
    pub reset_on_success: bool,
    /// At most this many attempts at one conflicting scene before it is replaced.
    pub max_attempts: usize,
    /// Probability that each weight ratio is exactly the default (1) instead of
    /// drawn from its range.
    pub default_ratio_probability: f64,
    /// The weight-ratio ranges trained for (written to the model card).
    pub weight_ranges: WeightRanges,
    /// Worker threads for rewards and rollouts (0: all cores).
    pub threads: usize,
    /// A trained policy (`.onnx`) whose actor the run starts from instead of
    /// drawn weights (`super::warm_start`): same hidden widths, candidates
    /// and offset scale; a `pedplan-obs-v3` policy is widened to read motion.
    /// A relative path is read from the working directory.
    #[serde(default)]
    pub init_from: Option<std::path::PathBuf>,
    /// A trained policy (`.onnx`) that the exported model carries beside
    /// the trained network (`crate::policy::compose::side_by_side`): its
    /// candidates first, then the network's, every one scored by the exact
    /// reward. Same hidden depth, prior and offset scale; v3 is widened.
    #[serde(default)]
    pub companion: Option<std::path::PathBuf>,
}

/// The baseline of the advantage `A = R - b`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Baseline {
    /// `b = V(obs)`, the value head's estimate (cleanrl's, one-step GAE).
    Critic,
    /// `b` = the mean reward of the other `samples_per_scene − 1` actions at
    /// the same scene (the leave-one-out baseline, RLOO). Exact per scene, so
    /// the advantage carries no critic error: with a small action noise, the
    /// differences between actions at one scene are far smaller than the
    /// critic's error across scenes. Needs `samples_per_scene ≥ 2`. The value
    /// head is still trained and reported (explained variance).
    #[default]
    Group,
}

/// Values derived from a [`PpoConfig`], computed once.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Derived {
    /// Steps per environment per update (`buffer_size / (num_envs · samples_per_scene)`).
    pub num_steps: usize,
    /// Updates in the run (`total_timesteps / buffer_size`, rounded up).
    pub num_iterations: usize,
    /// Minibatches per epoch (`buffer_size / minibatch_size`).
    pub num_minibatches: usize,
}

impl PpoConfig {
    /// The configuration of the bundled policy: many more updates on smaller
    /// minibatches over a longer budget, 16 actions per scene, exploration in
    /// the path's sine basis, and a mean path that starts left of the
    /// straight line.
    pub fn default_config() -> Self {
        PpoConfig {
            seed: 1,
            total_timesteps: 40_000_000,
            learning_rate: 1e-3,
            anneal_lr: true,
            num_envs: 512,
            samples_per_scene: 16,
            buffer_size: 131_072,
            minibatch_size: 8192,
            update_epochs: 4,
            clip_coef: 0.2,
            ent_coef: 0.0,
            vf_coef: 0.5,
            max_grad_norm: 0.5,
            target_kl: None,
            norm_adv: true,
            norm_reward: true,
            baseline: Baseline::Group,
            hidden: vec![128, 128],
            critic_hidden: vec![64, 64],
            initial_log_std: -0.5,
            min_log_std: -5.0,
            smooth_basis: true,
            mode_std_decay: 1.0,
            offset_scale_m: 6.0,
            initial_offset_m: -1.0,
            action_modes: 2,
            // Most scenes hold obstacles (1-4 of them): they are where the
            // policy loses reward. The held-out set draws each count 0-4
            // equally often.
            obstacle_probability: 0.85,
            // Half the obstacles move: cyclists, walkers and now and then a
            // vehicle crossing at every angle (`crate::distribution`).
            moving_probability: 0.5,
            max_obstacles: 4,
            safety_margin_m: 0.15,
            safety_coef: 20.0,
            reset_on_success: true,
            max_attempts: 5,
            default_ratio_probability: 0.2,
            weight_ranges: default_weight_ranges(),
            threads: 0,
            init_from: None,
            companion: None,
        }
    }

    /// The paper's §7 hyperparameters (batch 20 480, buffer 204 800, learning
    /// rate 1.5e-3, 3 000 000 steps, 3 epochs) and its PPO's critic baseline,
    /// without the safety margin, with the authors' obstacle probability of
    /// 0.5, on the same network, action
    /// parameterisation and environment as `default`.
    pub fn paper() -> Self {
        PpoConfig {
            total_timesteps: 3_000_000,
            learning_rate: 1.5e-3,
            num_envs: 1280,
            buffer_size: 204_800,
            minibatch_size: 20_480,
            update_epochs: 3,
            // The paper's PPO (ML-Agents) subtracts the critic's value and
            // knows no safety margin.
            baseline: Baseline::Critic,
            action_modes: 1,
            safety_coef: 0.0,
            obstacle_probability: 0.5,
            moving_probability: 0.0,
            max_obstacles: 1,
            ..Self::default_config()
        }
    }

    /// A named configuration (`paper` or `default`).
    pub fn named(name: &str) -> Option<Self> {
        match name {
            "paper" => Some(Self::paper()),
            "default" => Some(Self::default_config()),
            _ => None,
        }
    }

    /// Checks consistency and computes the derived values.
    pub fn derive(&self) -> Result<Derived, String> {
        let mut bad = Vec::new();
        let k = self.samples_per_scene.max(1);
        if self.samples_per_scene == 0 {
            bad.push("samples_per_scene must be at least 1".into());
        }
        if self.num_envs == 0 || !self.buffer_size.is_multiple_of(self.num_envs * k) {
            bad.push(format!(
                "buffer_size ({}) must be a positive multiple of num_envs × samples_per_scene ({} × {k})",
                self.buffer_size, self.num_envs
            ));
        }
        if self.minibatch_size == 0
            || !self.buffer_size.is_multiple_of(self.minibatch_size)
            || !self.minibatch_size.is_multiple_of(k)
        {
            bad.push(format!(
                "buffer_size ({}) must be a positive multiple of minibatch_size ({}), itself a multiple of samples_per_scene ({k})",
                self.buffer_size, self.minibatch_size
            ));
        }
        if self.baseline == Baseline::Group && self.samples_per_scene < 2 {
            bad.push("baseline \"group\" needs samples_per_scene ≥ 2".into());
        }
        if self.total_timesteps == 0 {
            bad.push("total_timesteps must be positive".into());
        }
        if self.learning_rate.is_nan() || self.learning_rate <= 0.0 {
            bad.push("learning_rate must be positive".into());
        }
        if self.update_epochs == 0 {
            bad.push("update_epochs must be positive".into());
        }
        if self.hidden.is_empty() || self.critic_hidden.is_empty() {
            bad.push("hidden and critic_hidden need at least one layer".into());
        }
        if self.offset_scale_m.is_nan() || self.offset_scale_m <= self.initial_offset_m.abs() {
            bad.push("offset_scale_m must exceed |initial_offset_m|".into());
        }
        if !(self.safety_margin_m >= 0.0 && self.safety_coef >= 0.0) {
            bad.push("safety_margin_m and safety_coef must be ≥ 0".into());
        }
        if !(0.0..=1.0).contains(&self.obstacle_probability) {
            bad.push("obstacle_probability must lie in [0, 1]".into());
        }
        if !(0.0..=1.0).contains(&self.moving_probability) {
            bad.push("moving_probability must lie in [0, 1]".into());
        }
        if !(1..=crate::policy::observation::OBS_SLOTS).contains(&self.max_obstacles) {
            bad.push(format!(
                "max_obstacles must lie in 1..={}",
                crate::policy::observation::OBS_SLOTS
            ));
        }
        if !(1..=MAX_MODES).contains(&self.action_modes) {
            bad.push(format!("action_modes must lie in 1..={MAX_MODES}"));
        }
        if self.max_attempts == 0 {
            bad.push("max_attempts must be at least 1".into());
        }
        for (_, r) in self.weight_ranges.iter() {
            if !(r.min >= 0.0 && r.max >= r.min && r.max.is_finite()) {
                bad.push(format!("bad weight range {}..{}", r.min, r.max));
            }
        }
        if !bad.is_empty() {
            return Err(bad.join("; "));
        }
        Ok(Derived {
            num_steps: self.buffer_size / (self.num_envs * k),
            num_iterations: self.total_timesteps.div_ceil(self.buffer_size),
            num_minibatches: self.buffer_size / self.minibatch_size,
        })
    }
}

impl Default for PpoConfig {
    fn default() -> Self {
        Self::default_config()
    }
}

/// The ratio ranges (`ρ_i`, 1 = the default personality) of the bundled
/// policy: they hold every preset and reach 0–4 × default for
/// `walking_side`, `boundary` and `obstacle`.
pub fn default_weight_ranges() -> WeightRanges {
    WeightRanges {
        direction_change: RatioRange {
            min: 0.25,
            max: 2.0,
        },
        parallel: RatioRange {
            min: 0.25,
            max: 2.0,
        },
        walking_side: RatioRange { min: 0.0, max: 4.0 },
        boundary: RatioRange { min: 0.0, max: 4.0 },
        obstacle: RatioRange { min: 0.0, max: 4.0 },
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::personality::Preset;
    use crate::policy::observation::weight_ratios;

    #[test]
    fn the_paper_config_has_the_papers_numbers_and_fifteen_updates() {
        let c = PpoConfig::paper();
        assert_eq!(
            (
                c.minibatch_size,
                c.buffer_size,
                c.learning_rate,
                c.total_timesteps,
                c.update_epochs
            ),
            (20_480, 204_800, 1.5e-3, 3_000_000, 3)
        );
        let d = c.derive().unwrap();
        assert_eq!(
            (d.num_iterations, d.num_minibatches, d.num_steps),
            (15, 10, 10)
        );
    }

    #[test]
    fn the_default_ranges_hold_every_preset() {
        let ranges = default_weight_ranges();
        for p in Preset::ALL {
            assert!(ranges.check("m", &p.personality()).is_ok(), "{p:?}");
            assert!(weight_ratios(&p.personality().weights).is_some());
        }
    }

    #[test]
    fn an_inconsistent_config_is_refused_with_the_reason() {
        let c = PpoConfig {
            minibatch_size: 3000,
            ..PpoConfig::paper()
        };
        assert!(c.derive().unwrap_err().contains("minibatch_size"));
    }
}
