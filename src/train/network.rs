//! The actor-critic network being trained: the actor (an MLP whose output
//! row holds the mixture's means and gate, see [`super::mixture`]), the
//! critic (an MLP estimating the normalised reward), the shared log standard
//! deviation, the path basis `Q`, and the export of the deterministic policy
//! as a [`PolicyGraph`].
//!
//! The policy is a Gaussian (mixture) over pre-squash offsets `z ∈ R^10`;
//! the path is `u = clip(prior(obs) + s ⊙ tanh(z · Q), -5, 5)`, the prior
//! being the straight line S→G. The deterministic action (`z = mean`) is
//! therefore exactly `PolicyGraph`'s action map (the basis folded into the
//! output layer), so the export is exact. With `K ≥ 2` components their means
//! start spread across the corridor, left to right of the straight line.

use anyhow::Result;
use candle_core::{Device, Tensor, Var};
use rand::Rng;

use super::config::{MAX_MODES, PpoConfig};
use super::mixture::{Heads, output_width};
use crate::path::FREE_NODES;
use crate::policy::graph::{Dense, PolicyGraph};
use crate::policy::observation::{OBS_DIM, straight_line_prior};
use crate::scene::WALL_X_M;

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

    /// Sets every layer to `layers` (row-major `[out][in]`, as [`Self::to_dense`]
    /// gives them); refuses layers of other shapes.
    fn set_from_dense(&self, layers: &[Dense]) -> Result<()> {
        anyhow::ensure!(
            layers.len() == self.layers.len(),
            "expected {} layers",
            self.layers.len()
        );
        for ((w, b), d) in self.layers.iter().zip(layers) {
            let dev = w.as_tensor().device();
            let weight = Tensor::from_vec(d.weight.clone(), (d.out_dim, d.in_dim), dev)?;
            w.set(&weight.t()?.contiguous()?)?;
            b.set(&Tensor::from_vec(d.bias.clone(), d.out_dim, dev)?)?;
        }
        Ok(())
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

/// `z · Q` for one row.
fn to_nodes(q: &[[f64; FREE_NODES]; FREE_NODES], z: &[f32; FREE_NODES]) -> [f32; FREE_NODES] {
    std::array::from_fn(|k| (0..FREE_NODES).map(|j| z[j] as f64 * q[j][k]).sum::<f64>() as f32)
}

impl ActorCritic {
    /// The untrained network of `config`, its weights drawn from `rng` (the
    /// actor's first, then the critic's).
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

    /// Sets the actor to compute `graph`'s candidates ([`super::warm_start`]);
    /// the critic and the log standard deviation stay as drawn.
    pub fn warm_start(&self, graph: &PolicyGraph, config: &PpoConfig) -> Result<()> {
        let layers = super::warm_start::actor_layers(
            graph,
            &config.hidden,
            self.modes,
            self.offset_scale_m,
            &self.basis,
        )
        .map_err(anyhow::Error::msg)?;
        self.actor.set_from_dense(&layers)
    }

    /// Every trainable variable, in the optimiser's order: the actor's
    /// layers, the log standard deviation, the critic's layers.
    pub(super) fn vars(&self) -> Vec<Var> {
        let mut vars = self.actor.vars();
        vars.push(self.log_std.clone());
        vars.extend(self.critic.vars());
        vars
    }

    /// Components `K` of the mixture.
    pub fn modes(&self) -> usize {
        self.modes
    }

    pub(super) fn device(&self) -> &Device {
        &self.device
    }

    /// The actor's raw output for a batch of observations `[rows, OBS_DIM]`:
    /// `[rows, output_width(K)]` (see [`Heads`]).
    pub(super) fn actor_forward(&self, obs: &Tensor) -> Result<Tensor> {
        self.actor.forward(obs)
    }

    /// The critic's value for a batch of observations: `[rows, 1]`.
    pub(super) fn critic_forward(&self, obs: &Tensor) -> Result<Tensor> {
        self.critic.forward(obs)
    }

    /// The log standard deviation as a tensor `[1, 10]` (differentiable).
    pub(super) fn log_std_tensor(&self) -> &Tensor {
        self.log_std.as_tensor()
    }

    /// Holds the log standard deviation at `floor` or above (after a step).
    pub(super) fn clamp_log_std(&self, floor: f32) -> Result<()> {
        Ok(self
            .log_std
            .set(&self.log_std.as_tensor().clamp(floor, f32::INFINITY)?)?)
    }

    /// Node offsets `z · Q` of one action in the Gaussian's coordinates.
    pub fn to_nodes(&self, z: &[f32; FREE_NODES]) -> [f32; FREE_NODES] {
        to_nodes(&self.basis, z)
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

    /// The critic's value of each observation.
    pub(super) fn values(&self, obs: &[[f32; OBS_DIM]]) -> Result<Vec<f32>> {
        Ok(self
            .critic
            .forward(&self.obs_tensor(obs)?)?
            .flatten_all()?
            .to_vec1()?)
    }

    /// The current log standard deviation (`[f32; 10]` as a vector).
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
        let fold = |d: Dense| super::warm_start::mix_rows(&d, |k, j| q[j][k]);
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

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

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
