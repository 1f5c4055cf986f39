//! The document's examples of requests and answers. Each request is planned,
//! scored or listed by the server's own code when the document is made, so
//! every `200` example is what a server answers to the request shown (the
//! planning examples ask the optimiser and the SFM, which are deterministic,
//! of a server without a policy model; the listings are those of a server on
//! the bundled model). Every component schema's example is a part of one of
//! them, so that a generated client's docs show real values.

use std::slice;

use serde_json::{Value, json};
use utoipa::Modify;
use utoipa::openapi::schema::Schema;
use utoipa::openapi::{OpenApi, RefOr};

use super::problems::problem_examples;
use crate::api::json::plan_response_json;
use crate::api::{
    BatchRequest, EvaluateQuery, EvaluateRequest, PersonalitiesResponse, PlanQuery, PlanRequest,
    parse_batch,
};
use crate::plan::{Cancel, evaluate_response, prepare};
use crate::policy::card::ModelCard;
use crate::policy::runtime::LoadedModel;
use crate::server::routes::{Health, Readiness};
use crate::server::state::ModelsResponse;

/// The bundled model's card, as `GET /v1/models` lists it on `make run`.
const BUNDLED_CARD: &str = include_str!("../../../models/default.json");

/// One operation's example: the request sent (for a `POST`) and the `200`
/// answer the server's code makes for it.
#[derive(Debug, Clone)]
pub struct AnswerExample {
    /// `get` or `post`.
    pub method: &'static str,
    pub path: &'static str,
    pub request: Option<Value>,
    pub answer: Value,
    /// Whether the answer is that of a server on the bundled model (else of
    /// one without a policy model).
    pub bundled_model: bool,
}

/// The planning request of `POST /v1/plan`'s example: three obstacles, a
/// personality with overrides, the optimiser and the SFM beside it.
fn plan_request() -> Value {
    json!({
        "start": {"x": -1.0, "y": -12.0},
        "goal": {"x": -2.0, "y": 10.0},
        "obstacles": [
            {"x": 2.5, "y": -6.0, "radius": 0.8, "danger": 0.3},
            {"x": -1.2, "y": 0.0, "radius": 1.0, "danger": 0.8},
            {"x": -3.5, "y": 5.0, "radius": 1.5, "danger": 0.5}
        ],
        "personality": {"preset": "default", "weights": {"obstacle": 0.2}, "bias": 40.0, "walking_side": "left"},
        "planner": "optimizer",
        "sfm": true,
        "sfm_trajectory": false
    })
}

/// `POST /v1/plan/batch`'s example: no obstacle, two, a query in a world
/// frame (heading 0: the walker goes along the world's `+x`), and a walker
/// leaving at clock 30 s whom a cyclist crosses at 4 m/s, its centre on the
/// straight line when the walker gets to y = 0.
fn batch_request() -> Value {
    json!({"queries": [
        {"start": {"x": -1.0}, "goal": {"x": -2.0}, "planner": "optimizer"},
        {"start": {"x": -1.0}, "goal": {"x": -2.0}, "planner": "optimizer", "obstacles": [
            {"x": -1.2, "y": -4.0, "radius": 1.0, "danger": 0.8},
            {"x": 1.5, "y": 3.0, "radius": 1.2, "danger": 0.4}
        ]},
        {"frame": {"origin": {"x": 120.0, "y": 45.0}, "heading_deg": 0.0},
         "start": {"x": 120.0, "y": 46.0}, "goal": {"x": 142.0, "y": 47.0}, "planner": "optimizer",
         "obstacles": [{"x": 132.0, "y": 46.2, "radius": 1.0, "danger": 0.8}]},
        {"start": {"x": -1.0}, "goal": {"x": -2.0}, "planner": "optimizer", "depart_s": 30.0,
         "obstacles": [{"x": 154.3, "y": 0.0, "radius": 1.0, "danger": 0.9, "velocity": {"x": -4.0, "y": 0.0}}]}
    ]})
}

/// `POST /v1/evaluate`'s example: a hand-drawn path around two obstacles.
fn evaluate_request() -> Value {
    json!({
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
}

/// The answers to `queries` without a policy model, as JSON values.
fn planned(queries: &[PlanQuery], batch: bool) -> Vec<Value> {
    let prepared = prepare(queries, None, batch).expect("the example queries are valid");
    let answers = prepared
        .answer(0..queries.len(), &Cancel::new())
        .expect("the example queries are planned");
    answers
        .iter()
        .map(|a| serde_json::from_slice(&plan_response_json(a)).expect("a plan is JSON"))
        .collect()
}

fn plan_answer(request: &Value) -> Value {
    let request: PlanRequest = serde_json::from_value(request.clone()).expect("a plan request");
    let query = PlanQuery::try_from(&request).expect("a valid plan request");
    planned(slice::from_ref(&query), false).remove(0)
}

fn batch_answer(request: &Value) -> Value {
    let request: BatchRequest = serde_json::from_value(request.clone()).expect("a batch request");
    let queries = parse_batch(&request, usize::MAX).expect("a valid batch");
    json!({"results": planned(&queries, true)})
}

fn evaluate_answer(request: &Value) -> Value {
    let request: EvaluateRequest =
        serde_json::from_value(request.clone()).expect("an evaluate request");
    let query = EvaluateQuery::try_from(&request).expect("a valid evaluate request");
    serde_json::to_value(evaluate_response(&query)).expect("an evaluation is JSON")
}

/// `GET /v1/models` of a server on the bundled model.
pub fn bundled_models() -> ModelsResponse {
    let card: ModelCard = serde_json::from_str(BUNDLED_CARD).expect("the bundled card");
    ModelsResponse {
        default_model: Some(card.id.clone()),
        models: vec![LoadedModel {
            id: card.id.clone(),
            sha256: card.onnx_sha256.clone(),
            card,
        }],
    }
}

fn to_json<T: serde::Serialize>(value: &T) -> Value {
    serde_json::to_value(value).expect("an answer is JSON")
}

/// Every operation's example but the metrics' text and the viewer's page.
pub fn answer_examples() -> Vec<AnswerExample> {
    let post = |path, request: Value, answer: fn(&Value) -> Value| AnswerExample {
        method: "post",
        path,
        answer: answer(&request),
        request: Some(request),
        bundled_model: false,
    };
    let get = |path, answer: Value, bundled_model| AnswerExample {
        method: "get",
        path,
        request: None,
        answer,
        bundled_model,
    };
    let models = bundled_models();
    let readiness = Readiness {
        status: "ready".into(),
        models: models.models.len(),
        default_model: models.default_model.clone(),
    };
    vec![
        post("/v1/plan", plan_request(), plan_answer),
        post("/v1/plan/batch", batch_request(), batch_answer),
        post("/v1/evaluate", evaluate_request(), evaluate_answer),
        get(
            "/v1/personalities",
            to_json(&PersonalitiesResponse::all()),
            false,
        ),
        get("/v1/models", to_json(&models), true),
        get(
            "/healthz",
            to_json(&Health {
                status: "ok".into(),
            }),
            false,
        ),
        get("/readyz", to_json(&readiness), true),
    ]
}

/// Where each component schema's example is taken from: the answer or the
/// request of an operation's example (`path`, `request?`), at a JSON pointer.
const SCHEMA_EXAMPLES: &[(&str, &str, bool, &str)] = &[
    ("PlanRequest", "/v1/plan", true, ""),
    ("Start", "/v1/plan", true, "/start"),
    ("Goal", "/v1/plan", true, "/goal"),
    ("Obstacle", "/v1/plan", true, "/obstacles/1"),
    ("Personality", "/v1/plan", true, "/personality"),
    ("WeightsPatch", "/v1/plan", true, "/personality/weights"),
    ("WalkingSide", "/v1/plan", true, "/personality/walking_side"),
    ("PlannerKind", "/v1/plan", true, "/planner"),
    ("PlanResponse", "/v1/plan", false, ""),
    ("TimedPoint", "/v1/plan", false, "/path/1"),
    ("Reward", "/v1/plan", false, "/reward"),
    ("Components", "/v1/plan", false, "/reward/components"),
    (
        "Component",
        "/v1/plan",
        false,
        "/reward/components/obstacle",
    ),
    ("Metrics", "/v1/plan", false, "/metrics"),
    ("SfmResult", "/v1/plan", false, "/sfm"),
    ("BatchRequest", "/v1/plan/batch", true, ""),
    ("Frame", "/v1/plan/batch", true, "/queries/2/frame"),
    (
        "WorldPoint",
        "/v1/plan/batch",
        true,
        "/queries/2/frame/origin",
    ),
    (
        "Velocity",
        "/v1/plan/batch",
        true,
        "/queries/3/obstacles/0/velocity",
    ),
    ("BatchResponse", "/v1/plan/batch", false, ""),
    ("EvaluateRequest", "/v1/evaluate", true, ""),
    ("Point", "/v1/evaluate", true, "/path/3"),
    ("EvaluateResponse", "/v1/evaluate", false, ""),
    ("PersonalitiesResponse", "/v1/personalities", false, ""),
    ("Preset", "/v1/personalities", false, "/presets/0"),
    ("Weights", "/v1/personalities", false, "/presets/0/weights"),
    ("ModelsResponse", "/v1/models", false, ""),
    ("LoadedModel", "/v1/models", false, "/models/0"),
    ("ModelCard", "/v1/models", false, "/models/0/card"),
    (
        "ObservationSpec",
        "/v1/models",
        false,
        "/models/0/card/observation",
    ),
    ("ActionSpec", "/v1/models", false, "/models/0/card/action"),
    (
        "WeightRanges",
        "/v1/models",
        false,
        "/models/0/card/weight_ranges",
    ),
    (
        "RatioRange",
        "/v1/models",
        false,
        "/models/0/card/weight_ranges/obstacle",
    ),
    (
        "TrainingInfo",
        "/v1/models",
        false,
        "/models/0/card/training",
    ),
    (
        "TrainingConfig",
        "/v1/models",
        false,
        "/models/0/card/training/config",
    ),
    (
        "RewardCurve",
        "/v1/models",
        false,
        "/models/0/card/reward_curve",
    ),
    (
        "RewardPoint",
        "/v1/models",
        false,
        "/models/0/card/reward_curve/points/0",
    ),
    ("Health", "/healthz", false, ""),
    ("Readiness", "/readyz", false, ""),
];

/// The example of every component schema, by name, from `examples` (and the
/// problem examples for `Problem`, `FieldError`; a policy answer's model for
/// `ModelRef`).
fn schema_examples(examples: &[AnswerExample]) -> Vec<(&'static str, Value)> {
    let mut out: Vec<(&'static str, Value)> = SCHEMA_EXAMPLES
        .iter()
        .map(|&(schema, path, request, pointer)| {
            let example = examples
                .iter()
                .find(|e| e.path == path)
                .expect("an operation example");
            let value = if request {
                example.request.as_ref().expect("a request")
            } else {
                &example.answer
            };
            let part = value
                .pointer(pointer)
                .unwrap_or_else(|| panic!("{schema}: no {pointer} in {path}'s example"));
            (schema, part.clone())
        })
        .collect();
    let models = bundled_models();
    let model = &models.models[0];
    out.push(("ModelRef", json!({"id": model.id, "sha256": model.sha256})));
    let problem = problem_examples()
        .into_iter()
        .find(|p| p.path == "/v1/plan" && p.status == 422)
        .expect("the plan's 422 example");
    let problem = to_json(&problem.problem);
    out.push(("FieldError", problem["errors"][0].clone()));
    out.push(("Problem", problem));
    out
}

/// Puts each [`answer_examples`] request and answer into its operation, and
/// each component schema's example into the schema.
pub(super) struct AnswerExamples;

impl Modify for AnswerExamples {
    fn modify(&self, doc: &mut OpenApi) {
        let examples = answer_examples();
        for example in &examples {
            set_operation_examples(doc, example);
        }
        let schemas = &mut doc
            .components
            .as_mut()
            .expect("the document has components")
            .schemas;
        for (name, value) in schema_examples(&examples) {
            match schemas.get_mut(name) {
                Some(RefOr::T(Schema::Object(object))) => object.examples = vec![value],
                _ => panic!("the component schema {name} is not an object schema"),
            }
        }
    }
}

fn set_operation_examples(doc: &mut OpenApi, example: &AnswerExample) {
    let item = doc
        .paths
        .paths
        .get_mut(example.path)
        .unwrap_or_else(|| panic!("no path {}", example.path));
    let op = match example.method {
        "get" => item.get.as_mut(),
        _ => item.post.as_mut(),
    }
    .unwrap_or_else(|| panic!("no {} {}", example.method, example.path));
    if let (Some(request), Some(body)) = (&example.request, op.request_body.as_mut()) {
        for content in body.content.values_mut() {
            content.example = Some(request.clone());
        }
    }
    if let Some(RefOr::T(ok)) = op.responses.responses.get_mut("200") {
        for content in ok.content.values_mut() {
            content.example = Some(example.answer.clone());
        }
    }
}
