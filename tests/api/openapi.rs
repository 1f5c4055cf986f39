//! The committed OpenAPI document is the one the code generates.

use serde_json::Value;

use std::io::Write;
use std::path::PathBuf;

use common::{spawn_app, spawn_app_with, spawn_app_without_models};

const COMMITTED: &str = include_str!("../../openapi/openapi.json");

#[test]
fn the_committed_openapi_json_is_what_pedplan_openapi_prints() {
    assert!(
        COMMITTED == pedplan::server::openapi::document_json(),
        "openapi/openapi.json is stale: run `pedplan openapi > openapi/openapi.json` and commit it"
    );
}

#[tokio::test]
async fn the_served_document_is_the_committed_one() {
    let app = spawn_app().await;
    let served: Value = app.get("/openapi.json").await.json().await.unwrap();
    assert_eq!(served, serde_json::from_str::<Value>(COMMITTED).unwrap());
    app.stop().await;
}

#[test]
fn every_endpoint_is_documented_with_its_error_responses_request_examples_and_schemas() {
    let doc: Value = serde_json::from_str(COMMITTED).unwrap();
    assert!(doc["openapi"].as_str().unwrap().starts_with("3.1"));
    for (path, method) in [
        ("/v1/plan", "post"),
        ("/v1/plan/batch", "post"),
        ("/v1/evaluate", "post"),
        ("/v1/personalities", "get"),
        ("/v1/models", "get"),
        ("/healthz", "get"),
        ("/readyz", "get"),
        ("/metrics", "get"),
        ("/", "get"),
    ] {
        assert!(doc["paths"][path][method].is_object(), "{method} {path}");
    }
    for path in ["/v1/plan", "/v1/plan/batch", "/v1/evaluate"] {
        let responses = &doc["paths"][path]["post"]["responses"];
        for status in ["200", "400", "413", "415", "422"] {
            assert!(responses[status].is_object(), "{path} lacks {status}");
        }
        assert!(
            responses["422"]["content"]["application/problem+json"].is_object(),
            "{path}: errors are problem+json"
        );
        assert!(
            doc["paths"][path]["post"]["requestBody"]["content"]["application/json"]["example"]
                .is_object(),
            "{path} has a request example"
        );
    }
    for schema in [
        "PlanRequest",
        "PlanResponse",
        "BatchRequest",
        "BatchResponse",
        "EvaluateRequest",
        "EvaluateResponse",
        "Frame",
        "Start",
        "Goal",
        "Point",
        "WorldPoint",
        "Obstacle",
        "Personality",
        "Problem",
        "PersonalitiesResponse",
        "ModelsResponse",
    ] {
        assert!(
            doc["components"]["schemas"][schema].is_object(),
            "schema {schema}"
        );
    }
}

#[tokio::test]
async fn every_problem_example_of_the_document_is_what_the_server_answers() {
    let doc: Value = serde_json::from_str(COMMITTED).unwrap();
    let plain = spawn_app().await;
    let bare = spawn_app_without_models().await;
    let mut keys = tempfile::NamedTempFile::new().unwrap();
    writeln!(keys, "a-key").unwrap();
    let keys_path = keys.path().to_path_buf();
    let guarded = spawn_app_with(|a| a.api_keys_file = Some(keys_path)).await;
    let examples = pedplan::server::openapi::problem_examples();
    assert!(examples.len() >= 6);
    for ex in examples {
        let app = if ex.needs_keys {
            &guarded
        } else if ex.needs_no_model {
            &bare
        } else {
            &plain
        };
        let r = app
            .post_raw(ex.path, ex.body.clone(), Some(ex.content_type))
            .await;
        assert_eq!(r.status().as_u16(), ex.status, "{} {}", ex.path, ex.status);
        let real: Value = r.json().await.unwrap();
        let documented = &doc["paths"][ex.path]["post"]["responses"][ex.status.to_string()]["content"]
            ["application/problem+json"]["example"];
        assert_eq!(
            &real, documented,
            "{} {}: the document's example",
            ex.path, ex.status
        );
        assert_eq!(real, serde_json::to_value(&ex.problem).unwrap());
    }
    for app in [plain, bare, guarded] {
        app.stop().await;
    }
}

#[test]
fn the_document_explains_itself_without_citing_a_contract_users_do_not_have() {
    // Its readers (SDK users) have no "SPEC"; descriptions say what a field
    // means instead of pointing elsewhere.
    for needle in ["SPEC", "§"] {
        assert!(
            !COMMITTED.contains(needle),
            "openapi/openapi.json cites {needle:?}: describe the field instead"
        );
    }
}

#[test]
fn the_document_declares_the_bearer_scheme_on_the_v1_operations_only() {
    let doc: Value = serde_json::from_str(COMMITTED).unwrap();
    assert_eq!(
        doc["components"]["securitySchemes"]["bearer"]["scheme"],
        "bearer"
    );
    assert!(doc["paths"]["/v1/plan"]["post"]["security"].is_array());
    assert!(doc["paths"]["/v1/plan"]["post"]["responses"]["401"].is_object());
    assert!(doc["paths"]["/healthz"]["get"]["security"].is_null());
}

#[test]
fn several_obstacles_are_documented_with_their_limit_and_examples() {
    let doc: Value = serde_json::from_str(COMMITTED).unwrap();
    let schemas = &doc["components"]["schemas"];
    for request in ["PlanRequest", "EvaluateRequest"] {
        let props = &schemas[request]["properties"];
        let list = &props["obstacles"];
        let text = list["description"].as_str().unwrap_or_default();
        assert!(text.contains("up to 16"), "{request}: {list}");
        assert!(
            text.contains("order") && text.contains("obstacle_clearances_m"),
            "{request}.obstacles says the order is kept: {text}"
        );
        // An optional `$ref` is a oneOf of null and the reference, which
        // carries the description.
        let one = props["obstacle"]["description"]
            .as_str()
            .or_else(|| {
                props["obstacle"]["oneOf"]
                    .as_array()?
                    .iter()
                    .find_map(|v| v["description"].as_str())
            })
            .unwrap_or_default();
        assert!(one.contains("both"), "{request}.obstacle: {one}");
    }
    let clearances = &schemas["Metrics"]["properties"]["obstacle_clearances_m"];
    assert_eq!(clearances["type"], "array", "{clearances}");
    assert!(
        schemas["Metrics"]["required"]
            .as_array()
            .unwrap()
            .contains(&Value::from("obstacle_clearances_m"))
    );
    for path in ["/v1/plan", "/v1/evaluate", "/v1/plan/batch"] {
        let example =
            &doc["paths"][path]["post"]["requestBody"]["content"]["application/json"]["example"];
        assert!(
            example.to_string().contains("\"obstacles\""),
            "{path}: the example shows a list of obstacles"
        );
    }
    let problem = doc["paths"]["/v1/plan"]["post"]["responses"]["422"].to_string();
    assert!(problem.contains("/obstacles/3/radius"), "{problem}");
}

#[test]
fn every_schema_and_operation_has_a_description_and_an_example() {
    let doc: Value = serde_json::from_str(COMMITTED).unwrap();
    for (name, schema) in doc["components"]["schemas"].as_object().unwrap() {
        assert!(
            schema["description"]
                .as_str()
                .is_some_and(|d| !d.is_empty()),
            "schema {name} has no description"
        );
        assert!(
            !schema["examples"][0].is_null(),
            "schema {name} has no example"
        );
    }
    for (path, item) in doc["paths"].as_object().unwrap() {
        for (method, op) in item.as_object().unwrap() {
            for field in ["operationId", "summary", "description"] {
                assert!(op[field].is_string(), "{method} {path} has no {field}");
            }
            // The metrics' text and the viewer's page vary from run to run.
            if path == "/metrics" || path == "/" {
                continue;
            }
            assert!(
                !op["responses"]["200"]["content"]["application/json"]["example"].is_null(),
                "{method} {path}: the 200 answer has no example"
            );
        }
    }
}

#[test]
fn operations_and_schemas_have_the_public_names_and_no_inline_objects() {
    let doc: Value = serde_json::from_str(COMMITTED).unwrap();
    let mut ids: Vec<&str> = doc["paths"]
        .as_object()
        .unwrap()
        .values()
        .flat_map(|item| item.as_object().unwrap().values())
        .map(|op| op["operationId"].as_str().unwrap())
        .collect();
    ids.sort();
    assert_eq!(
        ids,
        [
            "evaluate",
            "health",
            "list_models",
            "list_personalities",
            "metrics",
            "plan",
            "plan_batch",
            "readiness",
            "viewer"
        ]
    );
    for name in doc["components"]["schemas"].as_object().unwrap().keys() {
        for suffix in ["Dto", "Route"] {
            assert!(!name.ends_with(suffix), "schema {name}");
        }
    }
    // Below a component schema, an object is a `$ref`, never an inline
    // object a generator would have to name for itself.
    fn inline_objects(v: &Value, at: String, out: &mut Vec<String>) {
        match v {
            Value::Object(map) => {
                if map.get("type") == Some(&Value::from("object")) || map.contains_key("properties")
                {
                    out.push(at.clone());
                }
                for (k, child) in map {
                    if k != "examples" && k != "example" {
                        inline_objects(child, format!("{at}/{k}"), out);
                    }
                }
            }
            Value::Array(items) => {
                for (i, child) in items.iter().enumerate() {
                    inline_objects(child, format!("{at}/{i}"), out);
                }
            }
            _ => {}
        }
    }
    let mut found = Vec::new();
    for (name, schema) in doc["components"]["schemas"].as_object().unwrap() {
        for (k, child) in schema.as_object().unwrap() {
            if k != "examples" {
                inline_objects(child, format!("{name}/{k}"), &mut found);
            }
        }
    }
    assert!(found.is_empty(), "inline objects: {found:?}");
    for request in ["PlanRequest", "EvaluateRequest"] {
        let props = &doc["components"]["schemas"][request]["properties"];
        assert_eq!(props["start"]["$ref"], "#/components/schemas/Start");
        assert_eq!(props["goal"]["$ref"], "#/components/schemas/Goal");
    }
}

#[tokio::test]
async fn every_answer_example_of_the_document_is_what_the_server_answers() {
    let doc: Value = serde_json::from_str(COMMITTED).unwrap();
    let bare = spawn_app_without_models().await;
    let bundled = spawn_app_with(|a| {
        a.models = PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/models"));
    })
    .await;
    let examples = pedplan::server::openapi::answer_examples();
    assert_eq!(examples.len(), 7);
    for ex in examples {
        let app = if ex.bundled_model { &bundled } else { &bare };
        let r = match &ex.request {
            Some(body) => app.post_json(ex.path, body).await,
            None => app.get(ex.path).await,
        };
        assert_eq!(r.status(), 200, "{} {}", ex.method, ex.path);
        let real: Value = r.json().await.unwrap();
        let op = &doc["paths"][ex.path][ex.method];
        assert_eq!(
            &real, &op["responses"]["200"]["content"]["application/json"]["example"],
            "{} {}: the document's 200 example",
            ex.method, ex.path
        );
        assert_eq!(real, ex.answer, "{} {}", ex.method, ex.path);
        if let Some(body) = &ex.request {
            assert_eq!(
                body, &op["requestBody"]["content"]["application/json"]["example"],
                "{}: the request example",
                ex.path
            );
        }
    }
    bare.stop().await;
    bundled.stop().await;
}
