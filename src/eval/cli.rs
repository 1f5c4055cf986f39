//! `pedplan eval` itself: the one part of the evaluation that loads ONNX
//! Runtime. It plans the policy as the server does, runs the held-out
//! comparison and the behaviours, draws the figures and writes the report.

use anyhow::Context;

use super::behaviours::behaviours;
use super::figures::{draw_figure4, draw_multi_panels};
use super::held_out::{
    HELD_OUT_SEED, compare, held_out_crowded_set, held_out_moving_set, held_out_set,
};
use super::report::{
    HeldOutSets, ReportSource, report_markdown, summary_text, summary_text_checks,
};
use crate::path::FREE_NODES;
use crate::personality::Personality;
use crate::plan::PolicyPlanner;
use crate::policy::card::ModelCard;
use crate::policy::runtime::{PolicyRuntime, RuntimeConfig};
use crate::scene::Scene;

/// Flags of `pedplan eval`.
#[derive(Debug, clap::Args)]
pub struct EvalArgs {
    /// The model to evaluate (`<folder>/<id>.onnx`; its card beside it).
    #[arg(long, default_value = "models/default.onnx")]
    pub model: std::path::PathBuf,
    /// Held-out queries (at least 1 000 for the report).
    #[arg(long, default_value_t = 1000)]
    pub queries: usize,
    /// Seed of the held-out set: another seed draws another set from the
    /// same distribution (docs/evaluation.md uses the default).
    #[arg(long, default_value_t = HELD_OUT_SEED)]
    pub seed: u64,
    /// The report to write.
    #[arg(long, default_value = "docs/evaluation.md")]
    pub out: std::path::PathBuf,
    /// Folder of the Figure 4 images, relative to the report's folder.
    #[arg(long, default_value = "figures")]
    pub figures: String,
    /// The ONNX Runtime shared library (default: ORT_DYLIB_PATH, the
    /// Makefile's `.ort/` copy, beside the executable, then the system path).
    #[arg(long = "ort-library", env = "ORT_DYLIB_PATH")]
    pub ort_library: Option<std::path::PathBuf>,
}

/// Loads the single model `<folder>/<id>.onnx` (its card beside it) through
/// ONNX Runtime: the runtime, the model's id and its card.
pub fn load_model(
    model: &std::path::Path,
    ort_library: Option<std::path::PathBuf>,
) -> anyhow::Result<(PolicyRuntime, String, ModelCard)> {
    let id = model
        .file_stem()
        .and_then(|s| s.to_str())
        .context("--model must name a <id>.onnx file")?
        .to_string();
    let dir = model
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(std::path::Path::new("."));
    let mut config = RuntimeConfig::new(dir);
    config.ort_library = ort_library;
    config.default_model = Some(id.clone());
    let runtime = PolicyRuntime::load(&config)?;
    let card = runtime
        .models()
        .into_iter()
        .find(|m| m.id == id)
        .with_context(|| format!("{} was not loaded", model.display()))?
        .card;
    Ok((runtime, id, card))
}

/// `pedplan eval`: runs the model through ONNX Runtime on the held-out set
/// and the docs/model.md §8 scenes, prints the tables and writes the report.
pub fn run_eval(args: &EvalArgs) -> anyhow::Result<()> {
    let (runtime, id, card) = load_model(&args.model, args.ort_library.clone())?;
    let planner = |queries: &[(Scene, Personality)]| -> anyhow::Result<Vec<[f64; FREE_NODES]>> {
        Ok(runtime.plan(Some(&id), queries)?.1)
    };
    let queries = held_out_set(args.queries, args.seed, &card.weight_ranges);
    let held_out = compare(&queries, &planner)?;
    // A model that does not read motion is refused every moving query.
    let moving = if card.moving_obstacles {
        let moving_queries = held_out_moving_set(args.queries, args.seed, &card.weight_ranges);
        Some(compare(&moving_queries, &planner)?)
    } else {
        None
    };
    // A model without windows is refused every crowded query.
    let crowded = if card.obstacle_windows {
        let crowded_queries = held_out_crowded_set(args.queries, args.seed, &card.weight_ranges);
        Some(compare(&crowded_queries, &planner)?)
    } else {
        None
    };
    let checks = behaviours(&planner, card.moving_obstacles)?;
    print!("{}", summary_text(&held_out, &[]));
    if let Some(m) = &moving {
        println!("with moving obstacles:");
        print!("{}", summary_text(m, &[]));
    }
    if let Some(c) = &crowded {
        println!("with more obstacles than the network's slots:");
        print!("{}", summary_text(c, &[]));
    }
    print!("{}", summary_text_checks(&checks));
    let report_dir = args
        .out
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(std::path::Path::new("."));
    let figures = draw_figure4(&report_dir.join(&args.figures), &planner)?;
    let multi = draw_multi_panels(
        &report_dir.join(&args.figures),
        &planner,
        card.moving_obstacles,
    )?;
    let seed = if args.seed == HELD_OUT_SEED {
        String::new()
    } else {
        format!(" --seed {}", args.seed)
    };
    let command = format!(
        "pedplan eval --model {} --queries {}{seed} --out {}",
        args.model.display(),
        args.queries,
        args.out.display()
    );
    let md = report_markdown(
        &ReportSource {
            model_label: &format!("`{id}` (sha256 `{}`)", card.onnx_sha256),
            command: &command,
            seed: args.seed,
        },
        &HeldOutSets {
            still: &held_out,
            moving: moving.as_ref(),
            crowded: crowded.as_ref(),
        },
        &checks,
        &figures,
        &multi,
        &args.figures,
    );
    std::fs::write(&args.out, md).with_context(|| format!("writing {}", args.out.display()))?;
    eprintln!("wrote {}", args.out.display());
    Ok(())
}
