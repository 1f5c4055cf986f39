//! `pedplan train`: the offline PPO trainer of the bundled policy (docs/model.md §7
//! `policy`, paper §3.2, §4, §7).
//!
//! Design note. The paper trains with Unity ML-Agents: one step per episode
//! (observe the scene, output ten node positions, receive the reward of
//! docs/model.md §4), so the task is a contextual bandit and PPO's machinery
//! reduces to a clipped policy-gradient step on `R - V(obs)`. The pieces:
//!
//! - [`config`] — every hyperparameter in one [`PpoConfig`], the named configs
//!   `paper` and `default`, loaded from JSON and overridden by flags.
//! - [`env`] — the vectorised batch of scenes and personalities, the paper's
//!   reset mechanism, rewards computed on all cores.
//! - [`network`] — the actor-critic on candle (automatic differentiation):
//!   MLPs, the path basis, the export of the deterministic policy as a graph.
//! - [`mixture`] — the policy's action distribution (a Gaussian mixture), its
//!   sampling and its log-density, in `f64` and on tensors.
//! - [`ppo`] — the training loop in cleanrl's phases.
//! - [`export`] — the trained actor as a `PolicyGraph`, written as
//!   `models/<id>.onnx` + its card (docs/model.md §9); [`curve`], the reward
//!   curve as a plot.
//!
//! Everything on candle (`network`, `mixture`, `ppo`, `export`, `curve`, [`run`])
//! sits behind the cargo feature `train` (on by default): a build without it
//! (`make run`) serves and evaluates without compiling candle, and its
//! `pedplan train` says how to get the trainer. The config, the environment
//! and the flags are always there (`pedplan train --print-config` works in
//! either build).
//!
//! The policy is conditioned on the personality (weight ratios are part of the
//! observation) and only ever sees keep-left scenes; keep-right is served by
//! mirroring. The path is parameterised around the straight line S→G and
//! squashed (`tanh`), so the nodes stay in the corridor, and the mean path
//! starts left of the straight line so that it commits to one side of an
//! obstacle instead of averaging the two.
//!
//! The numerical core ([`ppo::train`]) does no IO; [`run`] reads the config,
//! draws the progress bar and writes the files.

pub mod config;
#[cfg(feature = "train")]
pub mod curve;
pub mod env;
#[cfg(feature = "train")]
pub mod export;
#[cfg(feature = "train")]
pub mod mixture;
#[cfg(feature = "train")]
pub mod network;
#[cfg(feature = "train")]
pub mod ppo;
#[cfg(feature = "train")]
pub mod warm_start;

#[cfg(feature = "train")]
use std::path::Path as FsPath;
use std::path::PathBuf;

use anyhow::{Context, Result, bail};
#[cfg(feature = "train")]
use indicatif::{ProgressBar, ProgressStyle};

pub use config::PpoConfig;
#[cfg(feature = "train")]
pub use ppo::{LogRow, Trained, train};

/// Flags of `pedplan train`; each overrides the config's value.
#[derive(Debug, clap::Args)]
pub struct TrainArgs {
    /// A named config (`default`, `paper`) or a JSON file overriding `default`.
    #[arg(long, default_value = "default")]
    pub config: String,
    /// Model id: writes <out>/<id>.onnx, <id>.json, <id>.curve.csv, <id>.curve.png.
    #[arg(long, default_value = "default")]
    pub id: String,
    /// Output folder.
    #[arg(long, default_value = "models")]
    pub out: PathBuf,
    #[arg(long)]
    pub seed: Option<u64>,
    #[arg(long)]
    pub total_timesteps: Option<usize>,
    #[arg(long)]
    pub learning_rate: Option<f64>,
    #[arg(long)]
    pub num_envs: Option<usize>,
    #[arg(long)]
    pub buffer_size: Option<usize>,
    #[arg(long)]
    pub minibatch_size: Option<usize>,
    #[arg(long)]
    pub update_epochs: Option<usize>,
    /// Turn the paper's reset mechanism off (replace every scene after one episode).
    #[arg(long)]
    pub no_reset: bool,
    /// Attempts at a conflicting scene before it is replaced.
    #[arg(long)]
    pub max_attempts: Option<usize>,
    /// Worker threads (0: all cores).
    #[arg(long)]
    pub threads: Option<usize>,
    /// Any other hyperparameter, as key=JSON (repeatable), e.g. --set hidden=[256,256].
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub sets: Vec<String>,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
    /// Print the resolved configuration as JSON and exit (a config file to start from).
    #[arg(long)]
    pub print_config: bool,
    /// After training, compare with the optimiser on this many held-out queries.
    #[arg(long, default_value_t = 0)]
    pub eval_queries: usize,
}

impl TrainArgs {
    /// The job these flags describe: the config, then the flags over it.
    pub fn job(&self) -> anyhow::Result<TrainJob> {
        let mut c = load_config(&self.config)?;
        c = apply_overrides(&c, &self.sets)?;
        macro_rules! over {
            ($($f:ident),*) => { $( if let Some(v) = self.$f { c.$f = v; } )* };
        }
        over!(
            seed,
            total_timesteps,
            learning_rate,
            num_envs,
            buffer_size,
            minibatch_size,
            update_epochs,
            max_attempts,
            threads
        );
        if self.no_reset {
            c.reset_on_success = false;
        }
        Ok(TrainJob {
            config: c,
            out_dir: self.out.clone(),
            id: self.id.clone(),
            progress: !self.quiet,
            eval_queries: self.eval_queries,
        })
    }
}

/// Options of `pedplan train` besides the hyperparameters.
#[derive(Debug, Clone)]
pub struct TrainJob {
    /// The hyperparameters, after the config file and the flags.
    pub config: PpoConfig,
    /// Where the model files go (`models/`).
    pub out_dir: PathBuf,
    /// The model id: files `<id>.onnx`, `<id>.json`, `<id>.curve.csv`, `<id>.curve.png`.
    pub id: String,
    /// Draw the progress bar.
    pub progress: bool,
    /// After training, compare the network with the optimiser on this many
    /// held-out queries and check docs/model.md §8 (0: skip).
    pub eval_queries: usize,
}

/// Loads a config: a named one (`paper`, `default`) or a JSON file whose
/// fields override the `default` config.
pub fn load_config(name_or_path: &str) -> Result<PpoConfig> {
    if let Some(c) = PpoConfig::named(name_or_path) {
        return Ok(c);
    }
    let text = std::fs::read_to_string(name_or_path).with_context(|| {
        format!("config {name_or_path:?} is neither `paper`, `default` nor a readable JSON file")
    })?;
    let value: serde_json::Value =
        serde_json::from_str(&text).with_context(|| format!("{name_or_path}: not JSON"))?;
    from_value_over_default(value).with_context(|| format!("config file {name_or_path}"))
}

fn from_value_over_default(value: serde_json::Value) -> Result<PpoConfig> {
    let mut base = serde_json::to_value(PpoConfig::default())?;
    merge(&mut base, value);
    Ok(serde_path_to_error::deserialize(base)?)
}

fn merge(base: &mut serde_json::Value, over: serde_json::Value) {
    match (base, over) {
        (serde_json::Value::Object(b), serde_json::Value::Object(o)) => {
            for (k, v) in o {
                match b.get_mut(&k) {
                    Some(slot) => merge(slot, v),
                    None => {
                        b.insert(k, v);
                    }
                }
            }
        }
        (slot, v) => *slot = v,
    }
}

/// Applies `key=value` overrides (value as JSON, or a bare string) to a config.
pub fn apply_overrides(config: &PpoConfig, sets: &[String]) -> Result<PpoConfig> {
    let mut value = serde_json::to_value(config)?;
    for s in sets {
        let Some((key, raw)) = s.split_once('=') else {
            bail!("--set {s:?}: expected key=value");
        };
        let v: serde_json::Value = serde_json::from_str(raw)
            .unwrap_or_else(|_| serde_json::Value::String(raw.to_string()));
        let obj = value.as_object_mut().expect("config is an object");
        if !obj.contains_key(key) {
            bail!("--set {key}: no such hyperparameter (see models/default.config.json)");
        }
        merge(obj.get_mut(key).expect("checked"), v);
    }
    serde_path_to_error::deserialize(value).context("--set")
}

/// `pedplan train`: prints the resolved config, or trains and exports.
pub fn run_cli(args: &TrainArgs) -> Result<()> {
    let job = args.job()?;
    if args.print_config {
        println!("{}", serde_json::to_string_pretty(&job.config)?);
        return Ok(());
    }
    train_and_export(&job)
}

/// The policy a config's `setting` (`init_from`, `companion`) names, read
/// from its ONNX file.
#[cfg(feature = "train")]
fn read_policy(
    setting: &str,
    path: Option<&PathBuf>,
) -> Result<Option<crate::policy::graph::PolicyGraph>> {
    let Some(path) = path else {
        return Ok(None);
    };
    let bytes = std::fs::read(path)
        .with_context(|| format!("{setting}: reading the policy {}", path.display()))?;
    let graph = crate::policy::onnx::graph_from_onnx(&bytes)
        .map_err(|e| anyhow::anyhow!("{setting} {}: {e}", path.display()))?;
    Ok(Some(graph))
}

#[cfg(feature = "train")]
fn train_and_export(job: &TrainJob) -> Result<()> {
    run(job).map(|_| ())
}

/// What `pedplan train` says in a build without the trainer.
pub const TRAINER_LEFT_OUT: &str = "this pedplan was built without the trainer (cargo feature `train`, \
     left out by `make run`); build it with `make build` or \
     `cargo build --release --features train`, then run ./target/release/pedplan train";

#[cfg(not(feature = "train"))]
fn train_and_export(_job: &TrainJob) -> Result<()> {
    bail!(TRAINER_LEFT_OUT)
}

/// Trains, then writes the model, its card (docs/model.md §9), its reward curve (CSV
/// and plot, the paper's Figure 3); returns the training outcome.
#[cfg(feature = "train")]
pub fn run(job: &TrainJob) -> Result<Trained> {
    let derived = job.config.derive().map_err(anyhow::Error::msg)?;
    std::fs::create_dir_all(&job.out_dir)
        .with_context(|| format!("creating {}", job.out_dir.display()))?;
    let total = (derived.num_iterations * job.config.buffer_size) as u64;
    let bar = if job.progress {
        ProgressBar::new(total)
    } else {
        ProgressBar::hidden()
    };
    bar.set_style(
        ProgressStyle::with_template(
            "{elapsed_precise} [{bar:30}] {human_pos}/{human_len} steps  {msg}  ETA {eta}",
        )
        .expect("valid template")
        .progress_chars("=> "),
    );
    let quiet_every = (derived.num_iterations / 10).max(1);
    let start = read_policy("init_from", job.config.init_from.as_ref())?;
    let companion = read_policy("companion", job.config.companion.as_ref())?;
    let trained = ppo::train_from(&job.config, start.as_ref(), |row| {
        if !job.progress && row.iteration % quiet_every == 0 {
            eprintln!(
                "step {:>9}  mean reward {:+.4}  det. {:+.4}  collisions {:.3}  std {:.3}  {:.0} steps/s",
                row.global_step,
                row.mean_reward,
                row.deterministic_reward,
                row.collision_rate,
                row.action_std,
                row.steps_per_second
            );
        }
        bar.set_position(row.global_step as u64);
        bar.set_message(format!(
            "mean reward {:+.4} (det. {:+.4})  {:.0} steps/s  kl {:.4}",
            row.mean_reward, row.deterministic_reward, row.steps_per_second, row.approx_kl
        ));
    })?;
    bar.finish();
    write_curve_csv(&curve_path(&job.out_dir, &job.id, "csv"), &trained.log)?;
    curve::draw_reward_curve(
        &curve_path(&job.out_dir, &job.id, "png"),
        &trained.log,
        &format!("pedplan train --config {}: reward curve", job.id),
    )?;
    eprintln!(
        "trained {} steps in {:.1} s ({:.0} steps/s); final mean reward {:+.4}",
        trained.log.last().map_or(0, |r| r.global_step),
        trained.wall_time_s,
        trained.log.last().map_or(0.0, |r| r.steps_per_second),
        trained.log.last().map_or(f64::NAN, |r| r.mean_reward)
    );
    let card = export::export(
        &job.out_dir,
        &job.id,
        &job.config,
        &trained,
        companion.as_ref(),
        &format!("{}.curve.csv", job.id),
        &std::env::args().collect::<Vec<_>>().join(" "),
    )?;
    eprintln!(
        "wrote {}/{}.onnx (sha256 {}) and its card",
        job.out_dir.display(),
        job.id,
        card.onnx_sha256
    );
    if job.eval_queries > 0 {
        let graph = trained.model.to_graph()?;
        let planner = crate::eval::graph_planner(&graph, &card);
        let queries = crate::eval::held_out_set(
            job.eval_queries,
            crate::eval::HELD_OUT_SEED,
            &job.config.weight_ranges,
        );
        let h = crate::eval::compare(&queries, &planner)?;
        let checks = crate::eval::behaviours(&planner, card.moving_obstacles)?;
        eprint!("{}", crate::eval::summary_text(&h, &checks));
        if job.config.moving_probability > 0.0 {
            let queries = crate::eval::held_out_moving_set(
                job.eval_queries,
                crate::eval::HELD_OUT_SEED,
                &job.config.weight_ranges,
            );
            let h = crate::eval::compare(&queries, &planner)?;
            eprint!(
                "with moving obstacles:\n{}",
                crate::eval::summary_text(&h, &[])
            );
        }
    }
    Ok(trained)
}

/// `<dir>/<id>.curve.<ext>`.
#[cfg(feature = "train")]
pub fn curve_path(dir: &FsPath, id: &str, ext: &str) -> PathBuf {
    dir.join(format!("{id}.curve.{ext}"))
}

/// Writes the training log as CSV, one row per update.
#[cfg(feature = "train")]
pub fn write_curve_csv(path: &FsPath, log: &[LogRow]) -> Result<()> {
    let mut out = String::from(
        "iteration,global_step,mean_reward,deterministic_reward,collision_rate,learning_rate,pg_loss,v_loss,entropy,approx_kl,clipfrac,explained_variance,action_std,steps_per_second,rollout_s,update_s,wall_time_s\n",
    );
    for r in log {
        out.push_str(&format!(
            "{},{},{:.6},{:.6},{:.6},{:.6e},{:.6},{:.6},{:.6},{:.6},{:.6},{:.6},{:.6},{:.1},{:.3},{:.3},{:.3}\n",
            r.iteration,
            r.global_step,
            r.mean_reward,
            r.deterministic_reward,
            r.collision_rate,
            r.learning_rate,
            r.pg_loss,
            r.v_loss,
            r.entropy,
            r.approx_kl,
            r.clipfrac,
            r.explained_variance,
            r.action_std,
            r.steps_per_second,
            r.rollout_s,
            r.update_s,
            r.wall_time_s
        ));
    }
    std::fs::write(path, out).with_context(|| format!("writing {}", path.display()))
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;

    #[derive(Parser)]
    struct Flags {
        #[command(flatten)]
        train: TrainArgs,
    }

    fn flags(args: &[&str]) -> TrainArgs {
        Flags::parse_from(std::iter::once("train").chain(args.iter().copied())).train
    }

    #[test]
    fn the_flags_override_the_named_config() {
        let args = [
            "--config",
            "paper",
            "--seed",
            "9",
            "--set",
            "hidden=[8]",
            "--no-reset",
        ];
        let job = flags(&args).job().unwrap();
        assert_eq!(job.config.seed, 9);
        assert_eq!(job.config.hidden, [8]);
        assert!(!job.config.reset_on_success);
        assert_eq!(job.config.learning_rate, PpoConfig::paper().learning_rate);
    }

    #[cfg(not(feature = "train"))]
    #[test]
    fn without_the_trainer_pedplan_train_says_how_to_get_it() {
        let err = run_cli(&flags(&["--quiet"])).unwrap_err().to_string();
        assert!(err.contains("make build"), "{err}");
        assert!(err.contains("--features train"), "{err}");
        // The config is still there to print.
        assert!(run_cli(&flags(&["--print-config"])).is_ok());
    }
}
