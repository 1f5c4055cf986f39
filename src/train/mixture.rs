//! The policy's action distribution: a mixture of `K` Gaussians over the
//! pre-squash offsets `z ∈ R^10`, with one shared diagonal standard
//! deviation and a softmax gate (one plain Gaussian for `K = 1`).
//!
//! Its log-density is written twice, because it is needed twice: in `f64` on
//! plain numbers while collecting a rollout ([`Mixture::log_density`], the
//! stored `logprob` of each action), and on candle tensors in the update
//! ([`log_density_tensor`], differentiable, PPO's new `logprob`). PPO's ratio
//! is `exp(new − stored)`, so the two must agree; the tests hold them to each
//! other on random means, standard deviations, gates and actions.
//!
//! `ln p(z) = ln Σ_k w_k N(z; μ_k, σ)`, with `w = softmax(gate logits)` and
//! `ln N(z; μ, σ) = −½ Σ_j ((z_j − μ_j)/σ_j)² − Σ_j ln σ_j − 5 ln 2π`.

use anyhow::Result;
use candle_core::Tensor;
use rand::Rng;
use rand_distr::{Distribution, StandardNormal};

use crate::path::FREE_NODES;

/// `ln 2π`.
pub const LN_2PI: f64 = 1.837_877_066_409_345_5;

/// Width of the actor's output for `modes` components: the `K` means (10
/// each), then with `K ≥ 2` the `K` gate logits.
pub fn output_width(modes: usize) -> usize {
    FREE_NODES * modes + if modes > 1 { modes } else { 0 }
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
    /// Reads one row laid out as [`output_width`] says.
    pub fn from_row(row: &[f32], modes: usize) -> Self {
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

    /// The mixture these heads describe, with the shared standard deviation.
    pub fn mixture<'a>(&'a self, std: &'a SharedStd) -> Mixture<'a> {
        Mixture {
            means: &self.means,
            log_weights: self.log_weights(),
            std,
        }
    }
}

/// The shared standard deviation in `f64`, as the rollout uses it: `σ_j`
/// and the Gaussian's normalising term `−Σ_j ln σ_j − 5 ln 2π`.
#[derive(Debug, Clone)]
pub struct SharedStd {
    std: Vec<f64>,
    norm: f64,
}

impl SharedStd {
    /// From the model's log standard deviation (`[f32; 10]`).
    pub fn from_log_std(log_std: &[f32]) -> Self {
        let std: Vec<f64> = log_std.iter().map(|l| (*l as f64).exp()).collect();
        let log_std_sum: f64 = std.iter().map(|s| s.ln()).sum();
        let norm = -0.5 * LN_2PI * FREE_NODES as f64 - log_std_sum;
        SharedStd { std, norm }
    }
}

/// One observation's mixture in `f64`: the components' means, their log
/// weights and the shared standard deviation.
#[derive(Debug, Clone)]
pub struct Mixture<'a> {
    means: &'a [[f32; FREE_NODES]],
    log_weights: Vec<f64>,
    std: &'a SharedStd,
}

impl Mixture<'_> {
    /// Draws an action: a component by the gate (one uniform number, only
    /// with `K ≥ 2`), then `z = μ_k + σ ⊙ ε` (ten standard normals).
    pub fn sample(&self, rng: &mut impl Rng) -> [f32; FREE_NODES] {
        let pick = if self.log_weights.len() > 1 {
            let mut u = rng.random::<f64>();
            let mut pick = self.log_weights.len() - 1;
            for (j, lw) in self.log_weights.iter().enumerate() {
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
        let m = &self.means[pick];
        let mut z = [0f32; FREE_NODES];
        for k in 0..FREE_NODES {
            let eps: f64 = StandardNormal.sample(rng);
            z[k] = (m[k] as f64 + self.std.std[k] * eps) as f32;
        }
        z
    }

    /// `ln p(z)`, the mixture's log-density (the module docs' formula).
    pub fn log_density(&self, z: &[f32; FREE_NODES]) -> f64 {
        let std = &self.std.std;
        let terms: Vec<f64> = self
            .means
            .iter()
            .zip(&self.log_weights)
            .map(|(o, lw)| {
                let sq: f64 = (0..FREE_NODES)
                    .map(|k| ((z[k] - o[k]) as f64 / std[k]).powi(2))
                    .sum();
                lw + self.std.norm - 0.5 * sq
            })
            .collect();
        log_sum_exp(&terms)
    }
}

/// `ln Σ_k e^{x_k}`, stably.
pub fn log_sum_exp(xs: &[f64]) -> f64 {
    let hi = xs.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    hi + xs.iter().map(|x| (x - hi).exp()).sum::<f64>().ln()
}

/// The shared standard deviation on candle tensors, as the update uses it
/// (differentiable in the log standard deviation).
#[derive(Debug, Clone)]
pub struct SharedStdTensor {
    /// `1/σ`, `[1, 10]`.
    inv_std: Tensor,
    /// `Σ_j ln σ_j`, a scalar.
    log_std_total: Tensor,
}

impl SharedStdTensor {
    /// From the log standard deviation `[1, 10]`.
    pub fn new(log_std: &Tensor) -> Result<Self> {
        Ok(SharedStdTensor {
            inv_std: log_std.neg()?.exp()?,
            log_std_total: log_std.sum_all()?,
        })
    }

    /// The entropy of one component, `Σ_j ln σ_j + 5 (1 + ln 2π)` (PPO's
    /// entropy bonus).
    pub fn entropy(&self) -> Result<Tensor> {
        Ok((self.log_std_total.clone() + 0.5 * (1.0 + LN_2PI) * FREE_NODES as f64)?)
    }

    /// `ln N(z; mean, σ)` for every action of `z` (`[rows, kk, 10]`) under
    /// its row's `mean` (`[rows, 10]`): `[rows, kk]`.
    fn gaussian(&self, z: &Tensor, mean: &Tensor) -> Result<Tensor> {
        let diff = z
            .broadcast_sub(&mean.unsqueeze(1)?)?
            .broadcast_mul(&self.inv_std)?;
        Ok(diff
            .sqr()?
            .sum(2)?
            .affine(-0.5, -0.5 * LN_2PI * FREE_NODES as f64)?
            .broadcast_sub(&self.log_std_total)?)
    }
}

/// `ln p(z)` on candle tensors: the actor's output `out` (`[rows,
/// output_width(modes)]`), `kk` actions a row in `z` (`[rows, kk, 10]`);
/// returns `[rows, kk]`.
pub fn log_density_tensor(
    out: &Tensor,
    modes: usize,
    z: &Tensor,
    std: &SharedStdTensor,
) -> Result<Tensor> {
    if modes <= 1 {
        return std.gaussian(z, out);
    }
    // ln Σ_k softmax(g)_k N(z; mean_k, σ), `[rows, kk]`.
    let logits = out.narrow(1, modes * FREE_NODES, modes)?;
    let log_w = candle_nn::ops::log_softmax(&logits, 1)?;
    let terms: Vec<Tensor> = (0..modes)
        .map(|k| {
            std.gaussian(z, &out.narrow(1, k * FREE_NODES, FREE_NODES)?)?
                .broadcast_add(&log_w.narrow(1, k, 1)?)
                .map_err(anyhow::Error::from)
        })
        .collect::<Result<_>>()?;
    let stacked = Tensor::stack(&terms, 2)?;
    let hi = stacked.max_keepdim(2)?.detach();
    let sum = stacked.broadcast_sub(&hi)?.exp()?.sum_keepdim(2)?;
    Ok((sum.log()? + hi)?.squeeze(2)?)
}

#[cfg(test)]
mod tests {
    use super::*;
    use candle_core::{DType, Device};
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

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

    /// Random actor outputs (`rows` of `output_width(modes)`), log standard
    /// deviations and `kk` actions a row, some near a component's mean,
    /// some far from every one.
    fn random_case(
        rng: &mut ChaCha8Rng,
        modes: usize,
        rows: usize,
        kk: usize,
    ) -> (Vec<f32>, Vec<f32>, Vec<[f32; FREE_NODES]>) {
        let width = output_width(modes);
        let out: Vec<f32> = (0..rows * width)
            .map(|i| {
                let gate = i % width >= modes * FREE_NODES;
                rng.random_range(if gate { -3.0..3.0 } else { -2.0..2.0 })
            })
            .collect();
        let log_std: Vec<f32> = (0..FREE_NODES)
            .map(|_| rng.random_range(-2.5..0.5))
            .collect();
        let z = (0..rows * kk)
            .map(|i| {
                let row = &out[(i / kk) * width..];
                let k = rng.random_range(0..modes);
                let far = rng.random_bool(0.25);
                std::array::from_fn(|j| {
                    let spread = if far { 4.0 } else { 2.0 * log_std[j].exp() };
                    row[k * FREE_NODES + j] + rng.random_range(-spread..spread)
                })
            })
            .collect();
        (out, log_std, z)
    }

    /// The rollout's `f64` log-density of each action, row by row.
    fn rollout_log_density(
        out: &[f32],
        log_std: &[f32],
        z: &[[f32; FREE_NODES]],
        modes: usize,
        kk: usize,
    ) -> Vec<f64> {
        let std = SharedStd::from_log_std(log_std);
        out.chunks_exact(output_width(modes))
            .zip(z.chunks_exact(kk))
            .flat_map(|(row, zs)| {
                let heads = Heads::from_row(row, modes);
                let mixture = heads.mixture(&std);
                zs.iter()
                    .map(|z| mixture.log_density(z))
                    .collect::<Vec<_>>()
            })
            .collect()
    }

    /// The update's tensor log-density of the same actions, computed in `dtype`.
    fn update_log_density(
        out: &[f32],
        log_std: &[f32],
        z: &[[f32; FREE_NODES]],
        modes: usize,
        kk: usize,
        dtype: DType,
    ) -> Vec<f64> {
        let dev = Device::Cpu;
        let rows = z.len() / kk;
        let flat_z: Vec<f32> = z.iter().flatten().copied().collect();
        let tensor = |v: Vec<f32>, shape: &[usize]| {
            Tensor::from_vec(v, shape, &dev)
                .and_then(|t| t.to_dtype(dtype))
                .unwrap()
        };
        let out = tensor(out.to_vec(), &[rows, output_width(modes)]);
        let log_std = tensor(log_std.to_vec(), &[1, FREE_NODES]);
        let z = tensor(flat_z, &[rows, kk, FREE_NODES]);
        let std = SharedStdTensor::new(&log_std).unwrap();
        log_density_tensor(&out, modes, &z, &std)
            .unwrap()
            .to_dtype(DType::F64)
            .unwrap()
            .flatten_all()
            .unwrap()
            .to_vec1()
            .unwrap()
    }

    #[test]
    fn the_rollouts_and_the_updates_log_densities_agree() {
        let mut rng = ChaCha8Rng::seed_from_u64(21);
        let (rows, kk) = (16, 4);
        for modes in [1, 2, 3, 8] {
            for _ in 0..20 {
                let (out, log_std, z) = random_case(&mut rng, modes, rows, kk);
                let want = rollout_log_density(&out, &log_std, &z, modes, kk);
                let f64s = update_log_density(&out, &log_std, &z, modes, kk, DType::F64);
                let f32s = update_log_density(&out, &log_std, &z, modes, kk, DType::F32);
                assert_eq!(
                    (want.len(), f64s.len(), f32s.len()),
                    (rows * kk, rows * kk, rows * kk)
                );
                for ((w, a), b) in want.iter().zip(&f64s).zip(&f32s) {
                    assert!(w.is_finite(), "K = {modes}: {w}");
                    assert!(
                        (w - a).abs() <= 1e-9 * w.abs().max(1.0),
                        "K = {modes}, f64: {w} vs {a}"
                    );
                    assert!(
                        (w - b).abs() <= 1e-5 * w.abs().max(1.0),
                        "K = {modes}, f32: {w} vs {b}"
                    );
                }
            }
        }
    }

    #[test]
    fn sampled_actions_follow_the_gate_and_the_shared_spread() {
        // Two far-apart components, the gate 3:1: the draws split 3:1 and
        // scatter around each mean by σ.
        let heads = Heads {
            means: vec![[-3.0; FREE_NODES], [3.0; FREE_NODES]],
            logits: vec![3f32.ln(), 0.0],
        };
        let std = SharedStd::from_log_std(&[0.1f32.ln(); FREE_NODES]);
        let mixture = heads.mixture(&std);
        let mut rng = ChaCha8Rng::seed_from_u64(4);
        let draws: Vec<[f32; FREE_NODES]> = (0..4000).map(|_| mixture.sample(&mut rng)).collect();
        let left = draws.iter().filter(|z| z[0] < 0.0).count() as f64 / draws.len() as f64;
        assert!(
            (left - 0.75).abs() < 0.03,
            "share of the first component {left}"
        );
        let sq: f64 = draws
            .iter()
            .flat_map(|z| z.iter().map(|x| (x.abs() as f64 - 3.0).powi(2)))
            .sum();
        let sd = (sq / (draws.len() * FREE_NODES) as f64).sqrt();
        assert!((sd - 0.1).abs() < 0.005, "spread {sd}");
    }
}
