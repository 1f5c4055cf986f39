//! The document's problem examples: each request that provokes a problem
//! and the document the server's own code makes for it.

use serde_json::{Value, json};
use utoipa::Modify;
use utoipa::openapi::RefOr;

use crate::api::{
    BatchRequest, EvaluateQuery, EvaluateRequest, PlanQuery, PlanRequest, from_json_slice,
    parse_batch,
};
use crate::server::problem::{ApiError, Problem, Unauthorized};

/// One documented problem: the request that provokes it and the document
/// the server's own code makes for it.
#[derive(Debug, Clone)]
pub struct ProblemExample {
    /// The operation's path, e.g. `/v1/plan`.
    pub path: &'static str,
    pub status: u16,
    /// The body sent (raw bytes: malformed JSON is an example too).
    pub body: Vec<u8>,
    /// Its content type.
    pub content_type: &'static str,
    /// Whether the server must be started with access keys (and none is sent).
    pub needs_keys: bool,
    /// Whether the server must have no policy model.
    pub needs_no_model: bool,
    pub problem: Problem,
}

fn plan_problem(body: &Value) -> Problem {
    let request: PlanRequest = serde_json::from_value(body.clone()).expect("a plan request");
    ApiError::from(PlanQuery::try_from(&request).expect_err("an invalid plan request")).problem()
}

/// Every problem example of the document, each made by the code that
/// answers it (a test sends each request and compares).
pub fn problem_examples() -> Vec<ProblemExample> {
    let json_bytes = |v: &Value| serde_json::to_vec(v).expect("JSON");
    let mut out = Vec::new();
    // /v1/plan: a radius out of range; malformed JSON; no model loaded.
    let bad_radius = json!({"start": {"x": -1.0}, "goal": {"x": -2.0},
                            "obstacle": {"x": -1.2, "y": 0.0, "radius": 3.0, "danger": 0.8}});
    out.push(ProblemExample {
        path: "/v1/plan",
        status: 422,
        body: json_bytes(&bad_radius),
        content_type: "application/json",
        needs_keys: false,
        needs_no_model: false,
        problem: plan_problem(&bad_radius),
    });
    let malformed = br#"{"start": {"x": -1.0}, "goal": "#.to_vec();
    out.push(ProblemExample {
        path: "/v1/plan",
        status: 400,
        problem: ApiError::Json(from_json_slice::<PlanRequest>(&malformed).expect_err("malformed"))
            .problem(),
        body: malformed,
        content_type: "application/json",
        needs_keys: false,
        needs_no_model: false,
    });
    out.push(ProblemExample {
        path: "/v1/plan",
        status: 415,
        body: b"start=-1".to_vec(),
        content_type: "application/x-www-form-urlencoded",
        needs_keys: false,
        needs_no_model: false,
        problem: ApiError::UnsupportedMediaType {
            got: Some("application/x-www-form-urlencoded".into()),
        }
        .problem(),
    });
    out.push(ProblemExample {
        path: "/v1/plan",
        status: 503,
        body: json_bytes(&json!({"start": {"x": -1.0}, "goal": {"x": -2.0}})),
        content_type: "application/json",
        needs_keys: false,
        needs_no_model: true,
        problem: ApiError::NoModel.problem(),
    });
    // /v1/plan/batch: two bad queries.
    let batch = json!({"queries": [
        {"start": {"x": -1.0}, "goal": {"x": -2.0}},
        {"start": {"x": 9.0}, "goal": {"x": -2.0}},
        {"start": {"x": -1.0}, "goal": {"x": -2.0}, "personality": {"preset": "brave"}}
    ]});
    let request: BatchRequest = serde_json::from_value(batch.clone()).expect("a batch");
    out.push(ProblemExample {
        path: "/v1/plan/batch",
        status: 422,
        body: json_bytes(&batch),
        content_type: "application/json",
        needs_keys: false,
        needs_no_model: false,
        problem: ApiError::from(
            parse_batch(&request, crate::api::DEFAULT_BATCH_LIMIT).expect_err("invalid queries"),
        )
        .problem(),
    });
    // /v1/evaluate: a path point off its node line.
    let mut path: Vec<Value> = (0..12)
        .map(|k| json!({"x": -1.0, "y": if k == 11 { 10.0 } else { -12.0 + 2.0 * k as f64 }}))
        .collect();
    path[3]["y"] = json!(-5.0);
    let evaluate = json!({"start": {"x": -1.0}, "goal": {"x": -1.0}, "path": path});
    let request: EvaluateRequest =
        serde_json::from_value(evaluate.clone()).expect("an evaluate request");
    out.push(ProblemExample {
        path: "/v1/evaluate",
        status: 422,
        body: json_bytes(&evaluate),
        content_type: "application/json",
        needs_keys: false,
        needs_no_model: false,
        problem: ApiError::from(
            EvaluateQuery::try_from(&request).expect_err("a point off its line"),
        )
        .problem(),
    });
    // Any /v1 route of a server with keys, asked without one.
    out.push(ProblemExample {
        path: "/v1/plan",
        status: 401,
        body: json_bytes(&json!({"start": {"x": -1.0}, "goal": {"x": -2.0}})),
        content_type: "application/json",
        needs_keys: true,
        needs_no_model: false,
        problem: ApiError::Unauthorized(Unauthorized::Missing).problem(),
    });
    out
}

/// Puts each [`problem_examples`] document into its operation's response,
/// so the document shows what the server really sends.
pub(super) struct ProblemExamples;

impl Modify for ProblemExamples {
    fn modify(&self, doc: &mut utoipa::openapi::OpenApi) {
        for example in problem_examples() {
            if example.needs_keys {
                continue; // the 401 of every /v1 operation is set by `AccessKeys`
            }
            let Some(item) = doc.paths.paths.get_mut(example.path) else {
                continue;
            };
            for op in [&mut item.get, &mut item.post].into_iter().flatten() {
                if let Some(RefOr::T(response)) =
                    op.responses.responses.get_mut(&example.status.to_string())
                    && let Some(content) = response
                        .content
                        .get_mut(crate::server::problem::PROBLEM_JSON)
                {
                    content.example =
                        Some(serde_json::to_value(&example.problem).expect("a problem serialises"));
                }
            }
        }
    }
}
