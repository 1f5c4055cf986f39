//! The evaluation of a policy (`pedplan eval`, docs/model.md §8, paper §7 and
//! Figure 4): how it scores against the optimiser, the straight line and the
//! SFM on a seeded held-out set, and whether the paper's behaviours hold.
//!
//! One room a concept:
//! - [`held_out`] — the held-out set and its scoring: regret, captured share
//!   and collisions of every planner, overall and by obstacle count;
//! - [`planners`] — the planners compared, as batch functions ([`PlanFn`]):
//!   the trainer's graph in plain Rust and the optimiser seeded by the policy;
//! - [`scenes`] — the fixed scenes of Figure 4 and of the several-obstacle panels;
//! - [`behaviours`](mod@behaviours) — the checks of docs/model.md §8, one named function each;
//! - [`figures`] — the report's images;
//! - [`report`] — the Markdown report (docs/evaluation.md) and the terminal summary;
//! - [`cli`] — `pedplan eval` itself: loads the model through ONNX Runtime,
//!   runs all of the above and writes the report.
//!
//! Everything but [`cli`] takes the policy as a [`PlanFn`], so the trainer can
//! evaluate its own network without ONNX Runtime.

pub mod behaviours;
pub mod cli;
pub mod figures;
pub mod held_out;
pub mod planners;
pub mod report;
pub mod scenes;

pub use behaviours::{Behaviour, behaviours};
pub use cli::{EvalArgs, load_model, run_eval};
pub use figures::{draw_figure4, draw_multi_panels};
pub use held_out::{
    COLLISION_DANGER, HELD_OUT_MAX_OBSTACLES, HELD_OUT_MOVING_PROBABILITY, HELD_OUT_SEED, HeldOut,
    Outcome, Summaries, Summary, avoidable_dangerous, compare, held_out_crowded_set,
    held_out_moving_set, held_out_set,
};
pub use planners::{PlanFn, graph_planner, optimum_paths};
pub use report::{HeldOutSets, ReportSource, report_markdown, summary_text, summary_text_checks};
pub use scenes::{FigureScenes, MovingScenes};
