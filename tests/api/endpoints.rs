//! Every endpoint answers as docs/model.md §11 says.

use serde_json::{Value, json};

use common::{assert_problem, cli, path_json, spawn_app, spawn_app_without_models};

#[tokio::test]
async fn healthz_answers_200_with_a_generated_request_id() {
    let app = spawn_app().await;
    let r = app.get("/healthz").await;
    assert_eq!(r.status(), 200);
    let id = r.headers()["x-request-id"].to_str().unwrap().to_string();
    assert!(uuid::Uuid::parse_str(&id).is_ok(), "{id}");
    assert_eq!(r.json::<Value>().await.unwrap(), json!({"status": "ok"}));
    app.stop().await;
}

#[tokio::test]
async fn a_request_id_sent_by_the_client_is_echoed_back() {
    let app = spawn_app().await;
    let r = app
        .client
        .get(app.url("/healthz"))
        .header("x-request-id", "trace-me-42")
        .send()
        .await
        .unwrap();
    assert_eq!(r.headers()["x-request-id"], "trace-me-42");
    // Errors carry it too.
    let r = app
        .client
        .get(app.url("/nowhere"))
        .header("x-request-id", "trace-me-43")
        .send()
        .await
        .unwrap();
    assert_eq!(r.headers()["x-request-id"], "trace-me-43");
    app.stop().await;
}

#[tokio::test]
async fn readyz_is_a_503_problem_while_no_model_is_loaded() {
    let app = spawn_app_without_models().await;
    let p = assert_problem(app.get("/readyz").await, 503).await;
    assert!(p["detail"].as_str().unwrap().contains("optimizer"), "{p}");
    app.stop().await;
}

#[tokio::test]
async fn models_lists_no_model_when_the_folder_is_empty() {
    let app = spawn_app_without_models().await;
    let r = app.get("/v1/models").await;
    assert_eq!(r.status(), 200);
    assert_eq!(
        r.json::<Value>().await.unwrap(),
        json!({"default_model": null, "models": []})
    );
    app.stop().await;
}

#[tokio::test]
async fn personalities_lists_every_preset_with_the_default_weights_bias_and_walking_side() {
    let app = spawn_app().await;
    let v: Value = app.get("/v1/personalities").await.json().await.unwrap();
    let presets = v["presets"].as_array().unwrap();
    let names: Vec<&str> = presets
        .iter()
        .map(|p| p["name"].as_str().unwrap())
        .collect();
    for want in ["default", "law_abiding", "cautious", "hurried"] {
        assert!(names.contains(&want), "{names:?}");
    }
    let default = presets.iter().find(|p| p["name"] == "default").unwrap();
    assert_eq!(
        default["weights"],
        json!({"shortest_path": 0.004, "direction_change": 0.03, "parallel": 0.01,
               "walking_side": 0.002, "boundary": 0.0005, "obstacle": 0.1})
    );
    assert_eq!(default["bias"], 40.0);
    assert_eq!(default["walking_side"], "left");
    app.stop().await;
}

#[tokio::test]
async fn plan_with_the_optimizer_and_sfm_goes_around_a_dangerous_obstacle() {
    let app = spawn_app().await;
    let r = app
        .post_json(
            "/v1/plan",
            &json!({
                "start": {"x": -1.0, "y": -12.0}, "goal": {"x": -1.0},
                "obstacle": {"x": -1.0, "y": 0.0, "radius": 1.0, "danger": 1.0},
                "planner": "optimizer", "sfm": true
            }),
        )
        .await;
    assert_eq!(r.status(), 200);
    let v: Value = r.json().await.unwrap();
    assert_eq!(v["planner"], "optimizer");
    let path = v["path"].as_array().unwrap();
    assert_eq!(path.len(), 12);
    assert_eq!(path[0], json!({"x": -1.0, "y": -12.0, "t": 0.0}));
    assert_eq!(
        (path[11]["x"].clone(), path[11]["y"].clone()),
        (json!(-1.0), json!(10.0))
    );
    assert!(
        v["metrics"]["min_clearance_m"].as_f64().unwrap() > 0.0,
        "{v}"
    );
    let c = &v["reward"]["components"];
    let sum: f64 = [
        "shortest_path",
        "direction_change",
        "parallel",
        "walking_side",
        "boundary",
        "obstacle",
    ]
    .iter()
    .map(|k| c[k]["weighted"].as_f64().unwrap())
    .sum();
    assert!((sum - v["reward"]["total"].as_f64().unwrap()).abs() < 1e-9);
    let sfm = &v["sfm"];
    assert_eq!(sfm["path"].as_array().unwrap().len(), 12);
    assert_eq!(sfm["reached_goal"], true);
    assert!(sfm["trajectory"].as_array().unwrap().len() > 100);
    app.stop().await;
}

#[tokio::test]
async fn evaluate_gives_a_straight_centre_line_its_hand_computed_rewards_and_metrics() {
    let app = spawn_app().await;
    let r = app
        .post_json(
            "/v1/evaluate",
            &json!({"start": {"x": 0.0}, "goal": {"x": 0.0}, "path": path_json(0.0, [0.0; 10], 0.0)}),
        )
        .await;
    assert_eq!(r.status(), 200);
    let v: Value = r.json().await.unwrap();
    // R1 = -11 segments of length² 4 + b = -44 + 40; every one of 221 samples sits on x = 0.
    assert_eq!(v["reward"]["components"]["shortest_path"]["raw"], -4.0);
    assert_eq!(v["reward"]["components"]["walking_side"]["raw"], -221.0);
    assert_eq!(v["metrics"]["wrong_side_samples"], 221);
    assert_eq!(v["metrics"]["min_clearance_m"], Value::Null);
    assert_eq!(v["metrics"]["length_m"], 22.0);
    app.stop().await;
}

#[tokio::test]
async fn a_policy_request_without_a_model_is_a_503_problem_pointing_at_the_optimizer() {
    let app = spawn_app_without_models().await;
    let r = app
        .post_json(
            "/v1/plan",
            &json!({"start": {"x": -1.0}, "goal": {"x": -2.0}}),
        )
        .await;
    let p = assert_problem(r, 503).await;
    assert_eq!(p["type"], "/problems/no-model");
    assert!(p["detail"].as_str().unwrap().contains("optimizer"), "{p}");
    app.stop().await;
}

#[tokio::test]
async fn metrics_count_requests_per_route_and_status_in_prometheus_text() {
    let app = spawn_app().await;
    app.get("/healthz").await;
    app.get("/no/such/route").await;
    let r = app.get("/metrics").await;
    assert_eq!(r.status(), 200);
    assert!(
        r.headers()["content-type"]
            .to_str()
            .unwrap()
            .starts_with("text/plain")
    );
    let text = r.text().await.unwrap();
    assert!(
        text.contains(r#"http_requests_total{method="GET",route="/healthz",status="200"}"#),
        "{text}"
    );
    assert!(text.contains(r#"route="unmatched",status="404""#), "{text}");
    assert!(
        text.contains("# TYPE http_request_duration_seconds histogram"),
        "{text}"
    );
    assert!(
        text.contains("http_request_duration_seconds_bucket{"),
        "{text}"
    );
    assert!(text.contains("pedplan_models_loaded"), "{text}");
    app.stop().await;
}

#[tokio::test]
async fn docs_serve_the_swagger_ui_and_openapi_json_the_document() {
    let app = spawn_app().await;
    let r = app.get("/docs/").await;
    assert_eq!(r.status(), 200);
    assert!(r.text().await.unwrap().contains("swagger"));
    let r = app.get("/docs").await; // redirects to /docs/
    assert_eq!(r.status(), 200);
    let doc: Value = app.get("/openapi.json").await.json().await.unwrap();
    assert!(doc["openapi"].as_str().unwrap().starts_with("3.1"));
    assert!(doc["paths"]["/v1/plan"]["post"].is_object());
    app.stop().await;
}

#[tokio::test]
async fn pedplan_healthcheck_succeeds_against_a_running_server_and_fails_without_one() {
    let app = spawn_app().await;
    let addr = app.address.trim_start_matches("http://").to_string();
    let healthcheck = |addr: String| {
        tokio::task::spawn_blocking(move || cli!().args(["healthcheck", "--addr", &addr]).run())
    };
    let ok = healthcheck(addr.clone()).await.unwrap();
    assert!(ok.success(), "{}", ok.stderr);
    app.stop().await;
    let down = healthcheck(addr).await.unwrap();
    assert!(!down.success());
    assert!(down.stderr.contains("cannot connect"));
}
