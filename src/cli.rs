//! The command-line interface: one subcommand, one library call. Subcommands
//! read and write the same JSON as the HTTP API (docs/model.md §11), and report errors
//! on stderr as the same problem documents, with a non-zero exit.

use std::io::Read;
use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Args, Parser, Subcommand};

use crate::api::{
    EvaluateQuery, EvaluateRequest, PlanQuery, PlanRequest, PlannerKind, from_json_slice,
};
use crate::error::Problem;
use crate::plan::{PlanError, PolicyPlanner, plan_one};
use crate::plot::{OPTIMIZER_COLOR, POLICY_COLOR, PlotPath, SFM_COLOR, STRAIGHT_COLOR, draw_scene};
use crate::policy::runtime::{PolicyRuntime, RuntimeConfig};
use crate::server::problem::ApiError;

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
    #[cfg_attr(
        not(feature = "train"),
        command(about = "Train a policy with PPO (not in this build: `make build` has it).")
    )]
    Train(crate::train::TrainArgs),
    /// Evaluate a policy against the optimiser and the SFM; write docs/evaluation.md.
    Eval(crate::eval::EvalArgs),
    /// Serve the HTTP API (docs/model.md §11) on the models of a folder.
    Serve(crate::server::config::ServeArgs),
    /// Print the OpenAPI 3.1 document of the HTTP API (`pedplan openapi > openapi/openapi.json`).
    Openapi,
    /// Exit 0 when a running server answers `GET /healthz` with 200 (for container health checks).
    Healthcheck(crate::server::config::HealthcheckArgs),
    /// Score a 12-point path: an evaluate request (JSON) in, reward breakdown and metrics out.
    Evaluate(InputArgs),
    /// Plan a path: a plan request (JSON) in, the plan response out.
    Plan(PlanArgs),
    /// Draw a plan request's scene with the paths of every planner (SVG or PNG).
    Plot(PlotArgs),
}

/// Where a JSON request comes from.
#[derive(Debug, Args)]
pub struct InputArgs {
    /// A JSON file, or `-` (the default) for standard input.
    #[arg(default_value = "-")]
    pub input: String,
}

/// Where the policy models are.
#[derive(Debug, Args)]
pub struct ModelArgs {
    /// Folder of policy models (`<id>.onnx` + `<id>.json`).
    #[arg(long = "models", env = "PEDPLAN_MODELS", default_value = "models")]
    pub models_dir: PathBuf,
    /// The ONNX Runtime shared library (default: ORT_DYLIB_PATH, the Makefile's
    /// `.ort/` copy, beside the executable, then the system path).
    #[arg(long = "ort-library", env = "ORT_DYLIB_PATH")]
    pub ort_library: Option<PathBuf>,
}

#[derive(Debug, Args)]
pub struct PlanArgs {
    #[command(flatten)]
    pub input: InputArgs,
    #[command(flatten)]
    pub models: ModelArgs,
    /// Print the JSON on one line rather than indented.
    #[arg(long)]
    pub compact: bool,
}

#[derive(Debug, Args)]
pub struct PlotArgs {
    #[command(flatten)]
    pub input: InputArgs,
    /// The image to write: `*.svg` or `*.png`.
    #[arg(short, long)]
    pub output: PathBuf,
    #[command(flatten)]
    pub models: ModelArgs,
}

/// A failure of a subcommand: a problem document (the request's fault) or any
/// other error (the environment's).
enum CliError {
    Problem(Problem),
    Other(anyhow::Error),
}

impl From<anyhow::Error> for CliError {
    fn from(e: anyhow::Error) -> Self {
        CliError::Other(e)
    }
}

pub fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Train(args) => crate::train::run_cli(&args).map_err(CliError::Other),
        Command::Eval(args) => crate::eval::run_eval(&args).map_err(CliError::Other),
        Command::Evaluate(args) => run_evaluate(&args),
        Command::Plan(args) => run_plan(&args),
        Command::Plot(args) => run_plot(&args),
        Command::Serve(args) => crate::server::serve(args).map_err(CliError::Other),
        Command::Openapi => {
            print!("{}", crate::server::openapi::document_json());
            Ok(())
        }
        Command::Healthcheck(args) => crate::server::healthcheck(&args).map_err(CliError::Other),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(CliError::Problem(p)) => {
            eprintln!(
                "{}",
                serde_json::to_string_pretty(&p).expect("problems serialise")
            );
            ExitCode::from(2)
        }
        Err(CliError::Other(e)) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}

fn read_input(args: &InputArgs) -> Result<Vec<u8>, CliError> {
    let mut buf = Vec::new();
    if args.input == "-" {
        std::io::stdin()
            .read_to_end(&mut buf)
            .map_err(|e| CliError::Other(anyhow::anyhow!("reading standard input: {e}")))?;
    } else {
        buf = std::fs::read(&args.input)
            .map_err(|e| CliError::Other(anyhow::anyhow!("reading {}: {e}", args.input)))?;
    }
    Ok(buf)
}

fn parse<T: serde::de::DeserializeOwned>(bytes: &[u8]) -> Result<T, CliError> {
    from_json_slice(bytes).map_err(|e| CliError::Problem(Problem::bad_json(&e)))
}

fn print_json<T: serde::Serialize>(v: &T, compact: bool) -> Result<(), CliError> {
    let s = if compact {
        serde_json::to_string(v)
    } else {
        serde_json::to_string_pretty(v)
    }
    .map_err(|e| CliError::Other(e.into()))?;
    println!("{s}");
    Ok(())
}

fn run_evaluate(args: &InputArgs) -> Result<(), CliError> {
    let req: EvaluateRequest = parse(&read_input(args)?)?;
    let q =
        EvaluateQuery::try_from(&req).map_err(|e| CliError::Problem(Problem::validation(&e)))?;
    print_json(&crate::plan::evaluate_response(&q), false)
}

/// The policy models of `args`, or why there are none (ONNX Runtime missing,
/// a refused model, an empty folder).
fn load_policy(args: &ModelArgs) -> Result<Box<dyn PolicyPlanner>, anyhow::Error> {
    let config = RuntimeConfig {
        ort_library: args.ort_library.clone(),
        sessions: 1,
        ..RuntimeConfig::new(&args.models_dir)
    };
    let runtime = PolicyRuntime::load(&config)?;
    if runtime.is_empty() {
        anyhow::bail!(
            "no policy model in {}; point --models (PEDPLAN_MODELS) at a folder with <id>.onnx + <id>.json, or use \"planner\": \"optimizer\"",
            args.models_dir.display()
        );
    }
    Ok(Box::new(runtime))
}

/// The server's mapping of planning errors ([`ApiError`]), so that the CLI
/// prints the same problem document the server answers for the same input;
/// a server fault there is an error of the environment here.
fn plan_error(e: PlanError) -> CliError {
    match ApiError::from(e) {
        ApiError::Internal(why) => CliError::Other(anyhow::anyhow!("{why}")),
        api => CliError::Problem(api.problem()),
    }
}

fn run_plan(args: &PlanArgs) -> Result<(), CliError> {
    let req: PlanRequest = parse(&read_input(&args.input)?)?;
    let q = PlanQuery::try_from(&req).map_err(|e| CliError::Problem(Problem::validation(&e)))?;
    let policy = if q.planner == PlannerKind::Policy || q.model.is_some() {
        Some(load_policy(&args.models)?)
    } else {
        load_policy(&args.models).ok()
    };
    let resp = plan_one(&q, policy.as_deref()).map_err(plan_error)?;
    print_json(&resp, args.compact)
}

fn run_plot(args: &PlotArgs) -> Result<(), CliError> {
    let req: PlanRequest = parse(&read_input(&args.input)?)?;
    let mut q =
        PlanQuery::try_from(&req).map_err(|e| CliError::Problem(Problem::validation(&e)))?;
    let policy = load_policy(&args.models);
    let mut paths = vec![PlotPath {
        label: "straight line".into(),
        color: STRAIGHT_COLOR,
        points: vec![
            (q.scene.start().x, q.scene.start().y),
            (q.scene.goal().x, q.scene.goal().y),
        ],
        dashed: true,
        markers: false,
    }];
    match &policy {
        Ok(policy) => {
            q.planner = PlannerKind::Policy;
            q.sfm = false;
            // A query the policy refuses (too many obstacles, a personality
            // outside its ranges) is still drawn with the optimiser and SFM.
            match plan_one(&q, Some(policy.as_ref())) {
                Ok(r) => paths.push(planned_path("policy", POLICY_COLOR, &r)),
                Err(e) => eprintln!("note: not drawing the policy's path: {e}"),
            }
        }
        Err(e) => eprintln!("note: not drawing the policy's path: {e:#}"),
    }
    q.planner = PlannerKind::Optimizer;
    q.sfm = true;
    let r = plan_one(&q, policy.as_ref().ok().map(|p| p.as_ref())).map_err(plan_error)?;
    paths.push(planned_path("optimiser", OPTIMIZER_COLOR, &r));
    if let Some(sfm) = &r.sfm {
        paths.push(PlotPath {
            label: format!("SFM (R = {:.4})", sfm.reward.total),
            color: SFM_COLOR,
            points: sfm.trajectory.iter().map(|p| (p.x, p.y)).collect(),
            dashed: true,
            markers: false,
        });
    }
    let title = match q.scene.obstacles() {
        [] => "no obstacle".to_string(),
        [o] => format!("danger {:.2}, radius {:.2} m", o.danger, o.radius_m),
        many => format!(
            "{} obstacles, danger {}",
            many.len(),
            many.iter()
                .map(|o| format!("{:.2}", o.danger))
                .collect::<Vec<_>>()
                .join(", ")
        ),
    };
    draw_scene(&args.output, &q.scene, &paths, &title)?;
    eprintln!("wrote {}", args.output.display());
    Ok(())
}

/// A planner's 12-point path as a solid, marked line labelled with its reward.
fn planned_path(
    name: &str,
    color: plotters::style::RGBColor,
    r: &crate::api::PlanResponse,
) -> PlotPath {
    PlotPath {
        label: format!("{name} (R = {:.4})", r.reward.total),
        color,
        points: r.path.iter().map(|p| (p.x, p.y)).collect(),
        dashed: false,
        markers: true,
    }
}
