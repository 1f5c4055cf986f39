//! The handlers of docs/model.md §11, each with its OpenAPI description.
//!
//! Handlers are thin: read the body with [`ApiJson`], parse it into a validated
//! query (`api`), weigh it and admit it ([`admission`](super::admission)),
//! hand the work to the planning core, answer with the core's DTO (a
//! batch's answer is made and sent chunk by chunk by [`batch`](super::batch)).
//!
//! No planning or inference runs on the async workers: lone policy plans go
//! to the micro-batching thread, everything else (the SFM, the optimiser,
//! batches) to tokio's blocking pool, whose threads hand optimiser queries on
//! to their own rayon pool. Only scoring one given path (`/v1/evaluate`, a
//! few microseconds) runs inline.
//!
//! Each planning handler holds a [`Cancel`] guard: when its future is dropped
//! (the request timed out, the client went away) the flag is set and the
//! planning stops between queries and inside optimiser runs. The admission
//! permits travel with the work, so they are given back when the work has
//! stopped, not when the handler gave up.

use std::sync::Arc;
use std::time::Instant;

use axum::Json;
use axum::extract::State;
use axum::http::{StatusCode, header};
use axum::response::{IntoResponse, Response};
use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

use super::admission::{batch_cost, parse_cost, query_cost};
use super::batch::BatchAnswer;
use super::extract::{ApiJson, JsonBytes};
use super::metrics;
use super::problem::{ApiError, Problem};
use super::state::{AppState, ModelsResponse};
use crate::api::json::plan_response_json;
use crate::api::with_batch_limit;
use crate::api::{
    BatchRequest, BatchResponse, EvaluateQuery, EvaluateRequest, EvaluateResponse,
    PersonalitiesResponse, PlanQuery, PlanRequest, PlanResponse, PlannerKind, parse_batch,
};
use crate::plan::{Cancel, evaluate_response, prepare};

/// `GET /healthz`: the process is up.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct Health {
    #[schema(example = "ok")]
    pub status: String,
}

/// `GET /readyz`: a policy model is loaded.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct Readiness {
    #[schema(example = "ready")]
    pub status: String,
    /// Number of loaded models.
    #[schema(example = 1)]
    pub models: usize,
    #[schema(example = "default")]
    pub default_model: Option<String>,
}

/// Runs CPU-heavy work on the blocking pool; a panic there is a 500, not a
/// dropped connection.
async fn blocking<T, F>(work: F) -> Result<T, ApiError>
where
    F: FnOnce() -> T + Send + 'static,
    T: Send + 'static,
{
    tokio::task::spawn_blocking(work)
        .await
        .map_err(|e| ApiError::Internal(format!("planning task failed: {e}")))
}

fn planner_label(q: &PlanQuery) -> &'static str {
    match (q.planner, q.sfm) {
        (PlannerKind::Policy, false) => "policy",
        (PlannerKind::Policy, true) => "policy+sfm",
        (PlannerKind::Optimizer, false) => "optimizer",
        (PlannerKind::Optimizer, true) => "optimizer+sfm",
    }
}

/// Plan one walker's path.
///
/// `planner: policy` (the default) runs the trained policy, one ONNX forward
/// pass; `planner: optimizer` optimises the reward for this request (slower,
/// the reference optimum). `sfm: true` adds the Social Force Model baseline.
#[utoipa::path(
    post,
    path = "/v1/plan",
    operation_id = "plan",
    tag = "planning",
    request_body(
        content = PlanRequest,
        description = "The scene and the walker. Only `start` and `goal` are required. Obstacles come as a list, `obstacles` (up to 16), or one as `obstacle`."
    ),
    responses(
        (status = 200, description = "The path, its reward breakdown and metrics", body = PlanResponse),
        (status = 400, description = "The body is not valid JSON (including numbers too large for a 64-bit float)", body = Problem, content_type = "application/problem+json"),
        (status = 413, description = "The body is larger than the body limit", body = Problem, content_type = "application/problem+json"),
        (status = 415, description = "The body is not sent as application/json, or is sent compressed (a `Content-Encoding` other than `identity`; the answer then has `Accept-Encoding: identity`)", body = Problem, content_type = "application/problem+json"),
        (status = 422, description = "Invalid fields, each named by its JSON pointer: wrong types, unknown or missing fields, out-of-range values (an obstacle entry as `/obstacles/3/radius`), more than 16 obstacles (`/obstacles`), both `obstacle` and `obstacles` (`/obstacle`), a start or goal inside an obstacle (`/start` or `/goal`, the message naming the obstacle, e.g. `/obstacles/2`; the start is checked against where each obstacle is at the departure, the goal against still obstacles only), a `depart_s` outside 0 to 86 400 s, an obstacle's speed over 15 m/s (`/obstacles/2/velocity`) or a velocity without `x` or `y`, an unknown preset or model; for the policy planner, a personality outside the model's trained ranges, more obstacles of danger above 0 than the model takes (`/obstacles`), or a moving obstacle for a model that does not read motion (its `velocity`; the optimiser plans all three)", body = Problem, content_type = "application/problem+json"),
        (status = 503, description = "The server is at capacity (`/problems/overloaded`, with `Retry-After`), a policy request while no policy model is loaded (use `planner: optimizer`), or the request took longer than the request timeout", body = Problem, content_type = "application/problem+json"),
        (status = 500, description = "A server fault; its cause is logged under the request's x-request-id", body = Problem, content_type = "application/problem+json"),
    )
)]
pub async fn plan(
    State(state): State<Arc<AppState>>,
    ApiJson(request): ApiJson<PlanRequest>,
) -> Result<Response, ApiError> {
    let query = PlanQuery::try_from(&request)?;
    let admitted = state.admission.try_admit(query_cost(&query))?;
    let planner = state.planner();
    let label = planner_label(&query);
    let started = Instant::now();
    let response = if let (PlannerKind::Policy, false, Some(batcher)) =
        (query.planner, query.sfm, state.batcher.as_ref())
    {
        // Lone policy plans share ONNX Runtime calls (see `batcher`); a job
        // whose handler is gone (its reply's receiver dropped) is skipped.
        let answer = batcher.plan(query).await;
        drop(admitted);
        answer.map_err(|e| match e {
            super::batcher::BatcherError::Full => ApiError::Overloaded {
                retry_after_s: super::admission::RETRY_AFTER_S,
            },
            super::batcher::BatcherError::Gone => {
                ApiError::Internal("the policy batching thread is gone".into())
            }
        })??
    } else {
        let cancel = Cancel::new();
        let _cancel_on_drop = cancel.on_drop();
        blocking(move || {
            let _admitted = admitted;
            let prepared = prepare(std::slice::from_ref(&query), planner.as_deref(), false)?;
            prepared
                .answer_with(0..1, &cancel, &metrics::record_planned)
                .map(|mut v| v.remove(0))
        })
        .await??
    };
    metrics::record_planner("plan", label, started.elapsed());
    Ok((
        [(header::CONTENT_TYPE, "application/json")],
        plan_response_json(&response),
    )
        .into_response())
}

/// Plan many walkers' paths at once, all or nothing.
///
/// Policy queries run as one batched ONNX call per model. If any query is
/// invalid, nothing is planned and the 422 lists every bad field as
/// `/queries/<index>/...`.
#[utoipa::path(
    post,
    path = "/v1/plan/batch",
    operation_id = "plan_batch",
    tag = "planning",
    request_body(
        content = BatchRequest,
        description = "Up to the batch limit (10 000 by default) plan requests."
    ),
    responses(
        (status = 200, description = "One result per query, in order", body = BatchResponse),
        (status = 400, description = "The body is not valid JSON", body = Problem, content_type = "application/problem+json"),
        (status = 413, description = "The body is larger than the batch body limit", body = Problem, content_type = "application/problem+json"),
        (status = 415, description = "The body is not sent as application/json, or is sent compressed (a `Content-Encoding` other than `identity`; the answer then has `Accept-Encoding: identity`)", body = Problem, content_type = "application/problem+json"),
        (status = 422, description = "Invalid queries (each listed with its index), or more queries than the batch limit", body = Problem, content_type = "application/problem+json"),
        (status = 503, description = "The server is at capacity (`/problems/overloaded`, with `Retry-After`), policy queries while no policy model is loaded, or the batch took longer than the request timeout", body = Problem, content_type = "application/problem+json"),
        (status = 500, description = "A server fault", body = Problem, content_type = "application/problem+json"),
    )
)]
pub async fn plan_batch_route(
    State(state): State<Arc<AppState>>,
    body: JsonBytes,
) -> Result<Response, ApiError> {
    let cancel = Cancel::new();
    let cancel_on_drop = cancel.on_drop();
    let queries = parse_batch_body(&state, body).await?;
    let admitted = state.admission.try_admit(batch_cost(&queries))?;
    metrics::record_batch_size(queries.len());
    let answer = BatchAnswer::start(
        queries,
        admitted,
        state.planner(),
        cancel,
        state.stream_stall_limit,
    );
    answer.respond(cancel_on_drop).await
}

/// The queries of a batch body, parsed and validated on the blocking pool
/// (a batch is up to megabytes of JSON); the parser refuses a batch at its
/// first query beyond the batch limit, and one with more optimiser queries
/// than the optimiser limit is refused before anything is planned.
///
/// Parsing is admitted too (a unit per kilobyte, about what planning one
/// policy query costs), so a flood of large bodies cannot queue parsing
/// work without bound before the planning is weighed.
async fn parse_batch_body(state: &AppState, body: JsonBytes) -> Result<Vec<PlanQuery>, ApiError> {
    let limit = state.batch_limit;
    let parsing = state.admission.try_admit(parse_cost(body.0.len()))?;
    let queries = blocking(move || -> Result<Vec<PlanQuery>, ApiError> {
        let _parsing = parsing;
        let request: BatchRequest = with_batch_limit(limit, || body.parse())?;
        drop(body);
        Ok(parse_batch(&request, limit)?)
    })
    .await??;
    let optimizer = queries
        .iter()
        .filter(|q| q.planner == PlannerKind::Optimizer)
        .count();
    if optimizer > state.batch_optimizer_limit {
        return Err(ApiError::TooManyOptimizerQueries {
            got: optimizer,
            limit: state.batch_optimizer_limit,
        });
    }
    Ok(queries)
}

/// Score a given path: the reward breakdown and metrics of any 12-point path.
///
/// The path is scored exactly as a plan is (the same reward, samples and
/// metrics), so a plan's path posted back scores what its plan said; the
/// answer adds each point's time at the walker's speed.
#[utoipa::path(
    post,
    path = "/v1/evaluate",
    operation_id = "evaluate",
    tag = "planning",
    request_body(
        content = EvaluateRequest,
        description = "The scene, the personality and the path to score (12 points: start, one on each node line y = -10, -8, …, 8, goal)."
    ),
    responses(
        (status = 200, description = "The path with its times, its reward breakdown and metrics", body = EvaluateResponse),
        (status = 400, description = "The body is not valid JSON", body = Problem, content_type = "application/problem+json"),
        (status = 413, description = "The body is larger than the body limit", body = Problem, content_type = "application/problem+json"),
        (status = 415, description = "The body is not sent as application/json, or is sent compressed (a `Content-Encoding` other than `identity`; the answer then has `Accept-Encoding: identity`)", body = Problem, content_type = "application/problem+json"),
        (status = 422, description = "Invalid fields, each named by its JSON pointer: a path point off its node line or outside the corridor, and the scene's problems as for `POST /v1/plan` (an obstacle entry as `/obstacles/3/radius`, more than 16 obstacles, both obstacle forms, a start or goal inside an obstacle, a `depart_s` or an obstacle's velocity out of range)", body = Problem, content_type = "application/problem+json"),
    )
)]
pub async fn evaluate_route(
    ApiJson(request): ApiJson<EvaluateRequest>,
) -> Result<Json<EvaluateResponse>, ApiError> {
    let q = EvaluateQuery::try_from(&request)?;
    Ok(Json(evaluate_response(&q)))
}

/// The personality presets with their weights, bias and walking side.
///
/// A request names one as `personality.preset` and may override any of its
/// weights, its bias or its walking side.
#[utoipa::path(
    get,
    path = "/v1/personalities",
    operation_id = "list_personalities",
    tag = "reference",
    responses((status = 200, description = "Every preset a request may name", body = PersonalitiesResponse))
)]
pub async fn personalities() -> Json<PersonalitiesResponse> {
    Json(PersonalitiesResponse::all())
}

/// The loaded policy models with their model cards.
///
/// A card says what a model was trained for: its observation version, how
/// many obstacles it takes, the personality weight ranges it accepts and how
/// it was trained. A request names a model by `model`; none: the default.
#[utoipa::path(
    get,
    path = "/v1/models",
    operation_id = "list_models",
    tag = "reference",
    responses((status = 200, description = "The loaded models and the default one", body = ModelsResponse))
)]
pub async fn models(State(state): State<Arc<AppState>>) -> Json<ModelsResponse> {
    Json(ModelsResponse::clone(&state.policy.listing))
}

/// Liveness: the process is up and answering.
///
/// Always 200 while the server runs, with or without a policy model.
#[utoipa::path(
    get,
    path = "/healthz",
    operation_id = "health",
    tag = "operations",
    responses((status = 200, description = "Alive", body = Health))
)]
pub async fn healthz() -> Json<Health> {
    Json(Health {
        status: "ok".to_string(),
    })
}

/// Readiness: at least one policy model is loaded.
///
/// 503 while none is: the optimiser and the SFM still answer, policy
/// requests do not.
#[utoipa::path(
    get,
    path = "/readyz",
    operation_id = "readiness",
    tag = "operations",
    responses(
        (status = 200, description = "Ready to serve policy requests", body = Readiness),
        (status = 503, description = "No policy model is loaded", body = Problem, content_type = "application/problem+json"),
    )
)]
pub async fn readyz(State(state): State<Arc<AppState>>) -> Result<Json<Readiness>, ApiError> {
    if !state.policy.is_ready() {
        return Err(ApiError::NoModel);
    }
    Ok(Json(Readiness {
        status: "ready".to_string(),
        models: state.policy.listing.models.len(),
        default_model: state.policy.listing.default_model.clone(),
    }))
}

/// Prometheus metrics in the text exposition format.
///
/// Request counts and latency histograms per route and status, planner
/// timings, queries planned per planner, refusals, and the models loaded.
#[utoipa::path(
    get,
    path = "/metrics",
    operation_id = "metrics",
    tag = "operations",
    responses((status = 200, description = "Request counts and latency histograms per route and status, planner timings, models loaded", body = String, content_type = "text/plain"))
)]
pub async fn metrics_text() -> impl IntoResponse {
    (
        StatusCode::OK,
        [(
            header::CONTENT_TYPE,
            "text/plain; version=0.0.4; charset=utf-8",
        )],
        metrics::handle().render(),
    )
}
