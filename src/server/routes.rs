//! The handlers of SPEC §9, each with its OpenAPI description.
//!
//! Handlers are thin: read the body with [`ApiJson`], parse it into a validated
//! query (`api`), hand the work to the planning core, answer with the core's
//! DTO. The optimiser (milliseconds) and batches run on tokio's blocking pool
//! so that they cannot stall the async workers; one policy plan (an inference
//! of about 10 µs, with the SFM about 40 µs) and scoring one given path
//! (`/v1/evaluate`) run inline, where a thread hop would cost more than the work.

use std::time::Instant;

use axum::Json;
use axum::extract::State;
use axum::http::{StatusCode, header};
use axum::response::{IntoResponse, Response};
use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

use super::metrics;
use super::problem::{ApiError, ApiJson, JsonBytes, Problem};
use super::state::{AppState, ModelsResponse};
use crate::api::{
    BatchRequest, BatchResponse, EvaluateQuery, EvaluateRequest, EvaluateResponse,
    PersonalitiesResponse, PlanQuery, PlanRequest, PlanResponse, PlannerKind, parse_batch,
};
use crate::plan::{evaluate_response, plan_batch, plan_one};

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
    tag = "planning",
    request_body(
        content = PlanRequest,
        description = "The scene and the walker. Only `start` and `goal` are required. Obstacles come as a list, `obstacles` (up to 16), or one as `obstacle`.",
        example = json!({
            "start": {"x": -1.0, "y": -12.0},
            "goal": {"x": -2.0, "y": 10.0},
            "obstacles": [
                {"x": 2.5, "y": -6.0, "radius": 0.8, "danger": 0.3},
                {"x": -1.2, "y": 0.0, "radius": 1.0, "danger": 0.8},
                {"x": -3.5, "y": 5.0, "radius": 1.5, "danger": 0.5}
            ],
            "personality": {"preset": "default", "weights": {"obstacle": 0.2}, "bias": 40.0, "walking_side": "left"},
            "planner": "policy",
            "sfm": false
        })
    ),
    responses(
        (status = 200, description = "The path, its reward breakdown and metrics", body = PlanResponse),
        (status = 400, description = "The body is not valid JSON (including numbers too large for a 64-bit float)", body = Problem, content_type = "application/problem+json"),
        (status = 413, description = "The body is larger than the body limit", body = Problem, content_type = "application/problem+json"),
        (status = 415, description = "The body is not sent as application/json", body = Problem, content_type = "application/problem+json"),
        (status = 422, description = "Invalid fields, each named by its JSON pointer: wrong types, unknown or missing fields, out-of-range values (an obstacle entry as `/obstacles/3/radius`), more than 16 obstacles (`/obstacles`), both `obstacle` and `obstacles` (`/obstacle`), a start or goal inside an obstacle (`/start` or `/goal`, the message naming the obstacle, e.g. `/obstacles/2`), an unknown preset or model; for the policy planner, a personality outside the model's trained ranges or more obstacles of danger above 0 than the model takes (`/obstacles`; the optimiser plans both)", body = Problem, content_type = "application/problem+json",
            example = json!({
                "type": "urn:pedplan:problem:validation",
                "title": "The request has invalid fields",
                "status": 422,
                "detail": "/obstacles/3/radius: must be between 0.5 and 2 (metres); got 3",
                "errors": [{"pointer": "/obstacles/3/radius", "message": "must be between 0.5 and 2 (metres); got 3"}]
            })),
        (status = 503, description = "A policy request while no policy model is loaded (use `planner: optimizer`), or the request took longer than the request timeout", body = Problem, content_type = "application/problem+json"),
        (status = 500, description = "A server fault; its cause is logged under the request's x-request-id", body = Problem, content_type = "application/problem+json"),
    )
)]
pub async fn plan(
    State(state): State<AppState>,
    ApiJson(request): ApiJson<PlanRequest>,
) -> Result<Response, ApiError> {
    let query = PlanQuery::try_from(&request)?;
    let query_sfm = query.sfm;
    let planner = state.planner();
    let label = planner_label(&query);
    let started = Instant::now();
    let response = if let (PlannerKind::Policy, false, Some(batcher)) =
        (query.planner, query.sfm, state.batcher.as_ref())
    {
        // Lone policy plans share ONNX Runtime calls (see `batcher`).
        batcher
            .plan(query)
            .await
            .map_err(|_| ApiError::Internal("the policy batching thread is gone".into()))??
    } else if query.planner == PlannerKind::Policy {
        // One inference on a pooled session plus scoring (and the SFM when
        // asked) takes microseconds: the hop to the blocking pool and back
        // would cost more than the work, so it runs here.
        plan_one(&query, planner.as_deref())?
    } else {
        blocking(move || plan_one(&query, planner.as_deref())).await??
    };
    metrics::record_planner("plan", label, started.elapsed());
    // A plan without the SFM serialises to about 1.2 kB: one allocation
    // instead of the doublings from axum's 128-byte start.
    Ok(json_response(
        &response,
        if query_sfm { 4096 } else { 2048 },
    ))
}

/// `value` as an `application/json` response, serialised into a buffer of
/// `capacity` bytes to start with.
fn json_response<T: Serialize>(value: &T, capacity: usize) -> Response {
    let mut body = Vec::with_capacity(capacity);
    match serde_json::to_writer(&mut body, value) {
        Ok(()) => ([(header::CONTENT_TYPE, "application/json")], body).into_response(),
        Err(e) => ApiError::Internal(format!("cannot serialise the response: {e}")).into_response(),
    }
}

/// Plan many walkers' paths at once, all or nothing.
///
/// Policy queries run as one batched ONNX call per model. If any query is
/// invalid, nothing is planned and the 422 lists every bad field as
/// `/queries/<index>/...`.
#[utoipa::path(
    post,
    path = "/v1/plan/batch",
    tag = "planning",
    request_body(
        content = BatchRequest,
        description = "Up to the batch limit (10 000 by default) plan requests.",
        example = json!({"queries": [
            {"start": {"x": -1.0}, "goal": {"x": -2.0}},
            {"start": {"x": -1.0}, "goal": {"x": -2.0}, "obstacle": {"x": -1.2, "y": 0.0, "radius": 1.0, "danger": 0.8}},
            {"start": {"x": -1.0}, "goal": {"x": -2.0}, "obstacles": [
                {"x": -1.2, "y": -4.0, "radius": 1.0, "danger": 0.8},
                {"x": 1.5, "y": 3.0, "radius": 1.2, "danger": 0.4}
            ]}
        ]})
    ),
    responses(
        (status = 200, description = "One result per query, in order", body = BatchResponse),
        (status = 400, description = "The body is not valid JSON", body = Problem, content_type = "application/problem+json"),
        (status = 413, description = "The body is larger than the batch body limit", body = Problem, content_type = "application/problem+json"),
        (status = 415, description = "The body is not sent as application/json", body = Problem, content_type = "application/problem+json"),
        (status = 422, description = "Invalid queries (each listed with its index), or more queries than the batch limit", body = Problem, content_type = "application/problem+json",
            example = json!({
                "type": "urn:pedplan:problem:validation",
                "title": "The request has invalid fields",
                "status": 422,
                "detail": "2 fields are invalid; fix each one listed under `errors`",
                "errors": [
                    {"pointer": "/queries/1/start/x", "message": "must be between -5 and 5 (metres across the corridor); got 9"},
                    {"pointer": "/queries/4/obstacles/2/danger", "message": "must be between 0 and 1 (danger level); got 1.5"}
                ]
            })),
        (status = 503, description = "Policy queries while no policy model is loaded, or the batch took longer than the request timeout", body = Problem, content_type = "application/problem+json"),
        (status = 500, description = "A server fault", body = Problem, content_type = "application/problem+json"),
    )
)]
pub async fn plan_batch_route(
    State(state): State<AppState>,
    body: JsonBytes,
) -> Result<Response, ApiError> {
    // A batch is up to megabytes of JSON each way: parsing, planning and
    // serialising all run on the blocking pool.
    let planner = state.planner();
    let limit = state.batch_limit;
    let json = blocking(move || -> Result<Vec<u8>, ApiError> {
        let request: BatchRequest = body.parse()?;
        let queries = parse_batch(&request, limit)?;
        drop(request);
        metrics::record_batch_size(queries.len());
        let started = Instant::now();
        let results = plan_batch(&queries, planner.as_deref(), true)?;
        metrics::record_planner("batch", "batch", started.elapsed());
        batch_json(&results).map_err(|e| ApiError::Internal(format!("serialising the batch: {e}")))
    })
    .await??;
    Ok(([(header::CONTENT_TYPE, "application/json")], json).into_response())
}

/// Fewest results per thread when serialising a batch in parallel.
const RESULTS_PER_THREAD: usize = 256;

/// The JSON of `BatchResponse { results }`, byte for byte what serde_json
/// writes, serialised in chunks on all cores: a batch of 1 000 plans is
/// about a megabyte of numbers, which one core takes milliseconds to format.
pub fn batch_json(results: &[PlanResponse]) -> serde_json::Result<Vec<u8>> {
    let threads = crate::plan::cpu_count()
        .min(results.len() / RESULTS_PER_THREAD)
        .max(1);
    let chunk = results.len().div_ceil(threads).max(1);
    let write_chunk = |items: &[PlanResponse]| -> serde_json::Result<Vec<u8>> {
        let mut out = Vec::with_capacity(items.len() * 1200);
        for (i, item) in items.iter().enumerate() {
            if i > 0 {
                out.push(b',');
            }
            serde_json::to_writer(&mut out, item)?;
        }
        Ok(out)
    };
    let parts: Vec<serde_json::Result<Vec<u8>>> = if threads == 1 {
        vec![write_chunk(results)]
    } else {
        std::thread::scope(|scope| {
            let handles: Vec<_> = results
                .chunks(chunk)
                .map(|items| scope.spawn(move || write_chunk(items)))
                .collect();
            handles
                .into_iter()
                .map(|h| h.join().expect("serialising a chunk does not panic"))
                .collect()
        })
    };
    let mut out = Vec::with_capacity(
        parts
            .iter()
            .map(|p| p.as_ref().map_or(0, Vec::len))
            .sum::<usize>()
            + 16,
    );
    out.extend_from_slice(br#"{"results":["#);
    for (i, part) in parts.into_iter().enumerate() {
        let part = part?;
        if i > 0 && !part.is_empty() {
            out.push(b',');
        }
        out.extend_from_slice(&part);
    }
    out.extend_from_slice(b"]}");
    Ok(out)
}

/// Score a given path: the reward breakdown and metrics of any 12-point path.
#[utoipa::path(
    post,
    path = "/v1/evaluate",
    tag = "planning",
    request_body(
        content = EvaluateRequest,
        description = "The scene, the personality and the path to score (12 points: start, one on each node line y = -10, -8, …, 8, goal).",
        example = json!({
            "start": {"x": -1.0},
            "goal": {"x": -2.0},
            "obstacles": [
                {"x": -1.2, "y": 0.0, "radius": 1.0, "danger": 0.8},
                {"x": 1.0, "y": 6.0, "radius": 0.8, "danger": 0.4}
            ],
            "path": [
                {"x": -1.0, "y": -12.0}, {"x": -1.0, "y": -10.0}, {"x": -1.0, "y": -8.0}, {"x": -1.5, "y": -6.0},
                {"x": -2.5, "y": -4.0}, {"x": -3.0, "y": -2.0}, {"x": -3.0, "y": 0.0}, {"x": -3.0, "y": 2.0},
                {"x": -2.5, "y": 4.0}, {"x": -2.0, "y": 6.0}, {"x": -2.0, "y": 8.0}, {"x": -2.0, "y": 10.0}
            ]
        })
    ),
    responses(
        (status = 200, description = "The path with its times, its reward breakdown and metrics", body = EvaluateResponse),
        (status = 400, description = "The body is not valid JSON", body = Problem, content_type = "application/problem+json"),
        (status = 413, description = "The body is larger than the body limit", body = Problem, content_type = "application/problem+json"),
        (status = 415, description = "The body is not sent as application/json", body = Problem, content_type = "application/problem+json"),
        (status = 422, description = "Invalid fields, each named by its JSON pointer: a path point off its node line or outside the corridor, and the scene's problems as for `POST /v1/plan` (an obstacle entry as `/obstacles/3/radius`, more than 16 obstacles, both obstacle forms, a start or goal inside an obstacle)", body = Problem, content_type = "application/problem+json"),
    )
)]
pub async fn evaluate_route(
    ApiJson(request): ApiJson<EvaluateRequest>,
) -> Result<Json<EvaluateResponse>, ApiError> {
    let q = EvaluateQuery::try_from(&request)?;
    Ok(Json(evaluate_response(&q)))
}

/// The personality presets with their weights, bias and walking side.
#[utoipa::path(
    get,
    path = "/v1/personalities",
    tag = "reference",
    responses((status = 200, description = "Every preset a request may name", body = PersonalitiesResponse))
)]
pub async fn personalities() -> Json<PersonalitiesResponse> {
    Json(PersonalitiesResponse::all())
}

/// The loaded policy models with their model cards.
#[utoipa::path(
    get,
    path = "/v1/models",
    tag = "reference",
    responses((status = 200, description = "The loaded models and the default one", body = ModelsResponse))
)]
pub async fn models(State(state): State<AppState>) -> Json<ModelsResponse> {
    Json(ModelsResponse::clone(&state.policy.listing))
}

/// Liveness: the process is up and answering.
#[utoipa::path(
    get,
    path = "/healthz",
    tag = "operations",
    responses((status = 200, description = "Alive", body = Health))
)]
pub async fn healthz() -> Json<Health> {
    Json(Health {
        status: "ok".to_string(),
    })
}

/// Readiness: at least one policy model is loaded.
#[utoipa::path(
    get,
    path = "/readyz",
    tag = "operations",
    responses(
        (status = 200, description = "Ready to serve policy requests", body = Readiness),
        (status = 503, description = "No policy model is loaded", body = Problem, content_type = "application/problem+json"),
    )
)]
pub async fn readyz(State(state): State<AppState>) -> Result<Json<Readiness>, ApiError> {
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
#[utoipa::path(
    get,
    path = "/metrics",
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::api::timed_path;
    use crate::path::Path;
    use crate::reward::evaluate;
    use crate::scene::Scene;

    #[test]
    fn a_batch_serialised_in_parallel_is_byte_for_byte_what_serde_writes() {
        let results: Vec<PlanResponse> = (0..700)
            .map(|i| {
                let x = -4.0 + 8.0 * i as f64 / 699.0;
                let scene = Scene::new(x, -x, &[]).unwrap();
                let path = Path::from_free_nodes(&scene, &[x * 0.5; 10]).unwrap();
                let eval = evaluate(&scene, &Default::default(), &path);
                PlanResponse {
                    planner: PlannerKind::Policy,
                    model: None,
                    path: timed_path(&path, 1.34, None),
                    reward: eval.reward,
                    metrics: eval.metrics,
                    sfm: None,
                }
            })
            .collect();
        for n in [0, 1, 255, 256, 513, 700] {
            let want = serde_json::to_vec(&BatchResponse {
                results: results[..n].to_vec(),
            })
            .unwrap();
            assert_eq!(batch_json(&results[..n]).unwrap(), want, "{n} results");
        }
    }
}
