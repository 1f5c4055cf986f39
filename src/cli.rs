//! The command-line interface: one subcommand, one library call. Subcommands
//! read and write the same JSON as the HTTP API (SPEC §9).

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand};

/// Pedestrian path planning around a dangerous obstacle.
#[derive(Debug, Parser)]
#[command(name = "pedplan", version, about, long_about = None)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Debug, Subcommand)]
pub enum Command {
    /// Train a policy with PPO and export it as models/<id>.onnx + models/<id>.json.
    Train(TrainArgs),
}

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
    /// After training, compare with the optimiser on this many held-out queries.
    #[arg(long, default_value_t = 0)]
    pub eval_queries: usize,
}

impl TrainArgs {
    /// The job these flags describe: the config, then the flags over it.
    pub fn job(&self) -> anyhow::Result<crate::train::TrainJob> {
        let mut c = crate::train::load_config(&self.config)?;
        c = crate::train::apply_overrides(&c, &self.sets)?;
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
        Ok(crate::train::TrainJob {
            config: c,
            out_dir: self.out.clone(),
            id: self.id.clone(),
            progress: !self.quiet,
            eval_queries: self.eval_queries,
        })
    }
}

pub fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Train(args) => args.job().and_then(|job| crate::train::run(&job).map(|_| ())),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}
