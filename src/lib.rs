//! # pedplan
//!
//! Plans a pedestrian's path through a corridor around an obstacle, in
//! accordance with how dangerous the obstacle feels and with the walker's
//! personality (Trinh, Vu & Kimura; see `docs/model.md`).
//!
//! Module map, in layers, lowest first: a module imports only from its own
//! layer or below, never from above (`tests/architecture.rs` checks it from
//! the `use` lines, with no import circle either).
//!
//! The planning core, pure, synchronous and without IO:
//! - [`error`] — field-level validation errors shared by the CLI and the server.
//! - [`components`] — one value per reward component (`PerComponent<T>`), the six names once.
//! - [`scene`] — the corridor frame, the obstacles and the validated scene (docs/model.md §1).
//! - [`personality`] — weights, bias, walking side and the named presets (docs/model.md §6).
//! - [`path`] — the 12-point path and its 221 index-based samples (docs/model.md §2–§3).
//! - [`frame`] — the world frame of docs/model.md §10: a simulator's coordinates to and from the corridor's.
//! - [`frozen`] — a moving scene frozen along one path, as that path's walker meets its obstacles.
//! - [`reward`] — the six reward components, their breakdown and the metrics (docs/model.md §4–§5).
//! - [`sfm`] — the Social Force Model baseline (docs/model.md §7.3).
//! - [`optimizer`] — the per-request reward optimiser, the reference optimum (docs/model.md §7.2).
//! - [`repair`] — a policy path pushed out of the obstacles it enters and snapped onto lines (§7.1).
//! - [`polish`] — a policy path that still grazes an obstacle moved sideways by the reward's own slope (§7.1).
//! - [`escape`] — a path that still collides where something moves, against the optimiser's coarse grid (§7.1).
//! - [`api`] — the JSON of docs/model.md §11 and its parsing into the types above.
//! - [`candidates`] — the best of a policy's candidate paths and their repairs, by the exact reward.
//! - [`plan`] — requests to answers for every planner; the policy behind a trait.
//!
//! Around it:
//! - [`policy`] — the trained policy: observation, graph, ONNX files, ONNX Runtime (docs/model.md §7.1, §9).
//! - [`distribution`] — the seeded distribution of scenes and personalities (trainer and eval).
//! - [`plot`] — a scene and its paths drawn to scale (SVG, PNG).
//! - [`eval`] — `pedplan eval`: the held-out comparison, the behaviours and their report.
//! - [`train`] — `pedplan train`: PPO on CPU (candle) and the export of the policy.
//! - [`server`] — the HTTP service (`pedplan serve`).
//! - [`cli`] — the command line: one subcommand, one library call.

pub mod api;
pub mod berth;
pub mod candidates;
pub mod cli;
pub mod components;
pub mod distribution;
pub mod error;
pub mod escape;
pub mod eval;
pub mod frame;
pub mod frozen;
pub mod optimizer;
pub mod path;
pub mod personality;
pub mod plan;
pub mod plot;
pub mod policy;
pub mod polish;
pub mod repair;
pub mod reward;
pub mod scene;
pub mod server;
pub mod sfm;
pub mod train;
