//! # pedplan
//!
//! Plans a pedestrian's path through a corridor around an obstacle, in
//! accordance with how dangerous the obstacle feels and with the walker's
//! personality (Trinh, Vu & Kimura; see `docs/model.md`).
//!
//! Module map:
//! - [`scene`] — the corridor frame, the obstacle and the validated scene (docs/model.md §1).
//! - [`frame`] — the world frame of docs/model.md §10: a simulator's coordinates to and from the corridor's.
//! - [`path`] — the 12-point path and its 221 index-based samples (docs/model.md §2–§3).
//! - [`reward`] — the six reward components, their breakdown and the metrics (docs/model.md §4, §11).
//! - [`personality`] — weights, bias, walking side and the named presets (docs/model.md §6).
//! - [`distribution`] — the seeded distribution of scenes and personalities (trainer and eval).
//! - [`api`] — the JSON of docs/model.md §11 and its parsing into the types above.
//! - [`sfm`] — the Social Force Model baseline (docs/model.md §7).
//! - [`optimizer`] — the per-request reward optimiser, the reference optimum (docs/model.md §7).
//! - [`plan`] — requests to responses for every planner; the policy behind a trait.
//! - [`policy`] — the trained policy: observation, ONNX graph, ONNX Runtime (docs/model.md §7, §9).
//! - [`error`] — field-level validation errors shared by the CLI and the server.
//! - [`server`] — the HTTP service (`pedplan serve`) around all of the above.
//!
//! The planning core (everything above) is pure, synchronous and does no IO.

pub mod api;
pub mod candidates;
pub mod cli;
pub mod distribution;
pub mod error;
pub mod eval;
pub mod frame;
pub mod optimizer;
pub mod path;
pub mod personality;
pub mod plan;
pub mod plot;
pub mod policy;
pub mod repair;
pub mod reward;
pub mod scene;
pub mod server;
pub mod sfm;
pub mod train;
