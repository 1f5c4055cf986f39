//! The JSON of docs/model.md §11: request and response types shared, unchanged, by the
//! CLI and the HTTP server, and their parsing into validated domain types.
//!
//! Parse, don't validate: a raw request (`*Request`) becomes a [`PlanQuery`] or
//! an [`EvaluateQuery`] through `TryFrom`, which collects *every* problem with a
//! JSON pointer and a message that says how to fix it. Unknown fields are
//! rejected, so nothing a user sent is silently ignored.
//!
//! The rooms, in the order a request passes through them:
//! - `read` — a body's bytes to a request type ([`from_json_slice`]), a bad
//!   field named by its JSON pointer;
//! - `object_only` — the deserialisers that take objects only where the API
//!   has objects, and the batch limit they read under;
//! - the request and response types with their OpenAPI schemas, one concept
//!   each: `scene` (frame, start and goal, obstacles, points, and the scene
//!   part a plan and an evaluation share), `personality` (the walker and
//!   the presets), `plan`, `evaluate`, `batch`;
//! - `query` — the validated queries the planners take;
//! - `parse` — requests to queries (the `TryFrom`s);
//! - `answer` — an answer's path: points in the query's frame, with times;
//! - [`json`] — a plan's answer written straight into bytes.
//!
//! Every type is re-exported here: `crate::api::PlanRequest`, not
//! `crate::api::plan::PlanRequest`.

mod answer;
mod batch;
mod evaluate;
pub mod json;
pub(crate) mod object_only;
mod parse;
mod personality;
mod plan;
mod query;
mod read;
mod scene;

pub use answer::{TimedPoint, path_points, timed_path};
pub use batch::{BatchRequest, BatchResponse, DEFAULT_BATCH_LIMIT};
pub use evaluate::{EvaluateRequest, EvaluateResponse};
pub use object_only::with_batch_limit;
pub use parse::{parse_batch, parse_personality};
pub use personality::{PersonalitiesResponse, PersonalityDto, PresetDto, WeightsPatch};
pub use plan::{ModelRef, PlanRequest, PlanResponse, PlannerKind, SfmResultDto};
pub use query::{EvaluateQuery, PlanQuery};
pub use read::from_json_slice;
pub use scene::{EndPoint, FrameDto, ObstacleDto, PointDto, VelocityDto, WorldPointDto};
