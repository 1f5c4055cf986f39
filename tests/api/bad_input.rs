//! Each class of bad input (docs/model.md §11.5) is a 4xx problem+json that
//! names the field; several obstacles' own cases are in `obstacles.rs`.

use serde_json::{Value, json};

use common::{
    TestApp, assert_problem, path_json, pointers, spawn_app, spawn_app_with,
    spawn_app_without_models,
};

const JSON: Option<&str> = Some("application/json");

/// Posts `body` to `path` and checks the problem's status and first pointer.
async fn refused(
    app: &TestApp,
    path: &str,
    body: &str,
    status: u16,
    pointer: Option<&str>,
) -> Value {
    let p = assert_problem(app.post_raw(path, body.to_string(), JSON).await, status).await;
    if let Some(want) = pointer {
        assert!(
            pointers(&p).iter().any(|got| got == want),
            "{body} should name {want}: {p}"
        );
    }
    p
}

#[tokio::test]
async fn malformed_json_is_a_400_problem() {
    let app = spawn_app().await;
    for body in [
        r#"{"start": {"x": -1}, "goal": "#,
        "{'start': 1}",
        "",
        r#"{"start":{"x":0},"goal":{"x":0}} x"#,
    ] {
        let p = refused(&app, "/v1/plan", body, 400, None).await;
        assert_eq!(p["type"], "/problems/malformed-json", "{body}: {p}");
    }
    app.stop().await;
}

#[tokio::test]
async fn nan_is_not_json_and_is_a_400_problem() {
    let app = spawn_app().await;
    refused(
        &app,
        "/v1/plan",
        r#"{"start":{"x":NaN},"goal":{"x":0}}"#,
        400,
        None,
    )
    .await;
    app.stop().await;
}

#[tokio::test]
async fn a_wrong_type_is_a_422_naming_the_field() {
    let app = spawn_app().await;
    refused(
        &app,
        "/v1/plan",
        r#"{"start":{"x":"left"},"goal":{"x":0}}"#,
        422,
        Some("/start/x"),
    )
    .await;
    refused(
        &app,
        "/v1/plan",
        r#"{"start":{"x":0},"goal":{"x":0},"sfm":"yes"}"#,
        422,
        Some("/sfm"),
    )
    .await;
    refused(
        &app,
        "/v1/plan",
        r#"{"start":{"x":0},"goal":{"x":0},"planner":"genius"}"#,
        422,
        Some("/planner"),
    )
    .await;
    refused(&app, "/v1/plan", "[1, 2]", 422, None).await;
    app.stop().await;
}

#[tokio::test]
async fn an_infinite_number_is_a_4xx_naming_the_field() {
    let app = spawn_app().await;
    for (body, pointer) in [
        (r#"{"start":{"x":1e999},"goal":{"x":0}}"#, "/start/x"),
        (
            r#"{"start":{"x":0},"goal":{"x":0},"obstacle":{"x":0,"y":0,"radius":-1e400,"danger":1}}"#,
            "/obstacle/radius",
        ),
    ] {
        let p = refused(&app, "/v1/plan", body, 422, Some(pointer)).await;
        assert!(p.to_string().contains("finite"), "{p}");
    }
    app.stop().await;
}

#[tokio::test]
async fn out_of_range_values_are_a_422_listing_every_bad_field() {
    let app = spawn_app().await;
    let body = json!({
        "start": {"x": -7.0}, "goal": {"x": 0.0, "y": 3.0},
        "obstacle": {"x": 0.0, "y": 0.0, "radius": 9.0, "danger": 1.5},
        "personality": {"weights": {"obstacle": -1.0}}
    });
    let p = refused(&app, "/v1/plan", &body.to_string(), 422, Some("/start/x")).await;
    let got = pointers(&p);
    for want in [
        "/goal/y",
        "/obstacle/radius",
        "/obstacle/danger",
        "/personality/weights/obstacle",
    ] {
        assert!(got.iter().any(|g| g == want), "missing {want} in {got:?}");
    }
    app.stop().await;
}

#[tokio::test]
async fn a_start_or_goal_inside_the_obstacle_is_a_422_naming_it() {
    let app = spawn_app().await;
    let body = json!({"start": {"x": 0.0}, "goal": {"x": 0.0}, "obstacle": {"x": 0.0, "y": -11.5, "radius": 1.0, "danger": 0.5}});
    let p = refused(&app, "/v1/plan", &body.to_string(), 422, None).await;
    assert!(pointers(&p).iter().any(|g| g.starts_with("/start")), "{p}");
    let body = json!({"start": {"x": 0.0}, "goal": {"x": 4.0}, "obstacle": {"x": 4.0, "y": 9.5, "radius": 1.0, "danger": 0.5}});
    let p = refused(&app, "/v1/plan", &body.to_string(), 422, None).await;
    assert!(pointers(&p).iter().any(|g| g.starts_with("/goal")), "{p}");
    app.stop().await;
}

#[tokio::test]
async fn an_unknown_preset_is_a_422_listing_the_presets() {
    let app = spawn_app().await;
    let p = refused(
        &app,
        "/v1/plan",
        r#"{"start":{"x":0},"goal":{"x":0},"personality":{"preset":"brave"}}"#,
        422,
        Some("/personality/preset"),
    )
    .await;
    assert!(p.to_string().contains("cautious"), "{p}");
    app.stop().await;
}

#[tokio::test]
async fn a_model_named_while_none_is_loaded_is_a_422_on_the_model_field() {
    let app = spawn_app_without_models().await;
    refused(
        &app,
        "/v1/plan",
        r#"{"start":{"x":0},"goal":{"x":0},"planner":"optimizer","model":"nope"}"#,
        422,
        Some("/model"),
    )
    .await;
    refused(
        &app,
        "/v1/plan",
        r#"{"start":{"x":0},"goal":{"x":0},"model":""}"#,
        422,
        Some("/model"),
    )
    .await;
    app.stop().await;
}

#[tokio::test]
async fn unknown_and_missing_fields_are_a_422_naming_them() {
    let app = spawn_app().await;
    refused(
        &app,
        "/v1/plan",
        r#"{"start":{"x":0},"goal":{"x":0},"obstacls":[]}"#,
        422,
        Some("/obstacls"),
    )
    .await;
    refused(
        &app,
        "/v1/plan",
        r#"{"start":{"x":0,"z":1},"goal":{"x":0}}"#,
        422,
        Some("/start/z"),
    )
    .await;
    refused(&app, "/v1/plan", r#"{"start":{"x":0}}"#, 422, Some("/goal")).await;
    refused(
        &app,
        "/v1/evaluate",
        r#"{"start":{"x":0},"goal":{"x":0}}"#,
        422,
        Some("/path"),
    )
    .await;
    app.stop().await;
}

#[tokio::test]
async fn a_path_point_off_its_node_line_is_a_422_naming_the_point() {
    let app = spawn_app().await;
    let mut path = path_json(0.0, [0.0; 10], 0.0);
    path[3]["y"] = json!(-5.0);
    let body = json!({"start": {"x": 0.0}, "goal": {"x": 0.0}, "path": path});
    let p = refused(&app, "/v1/evaluate", &body.to_string(), 422, None).await;
    assert!(pointers(&p).iter().any(|g| g.starts_with("/path/3")), "{p}");
    let body = json!({"start": {"x": 0.0}, "goal": {"x": 0.0}, "path": [{"x": 0.0, "y": -12.0}]});
    refused(&app, "/v1/evaluate", &body.to_string(), 422, Some("/path")).await;
    app.stop().await;
}

#[tokio::test]
async fn an_oversize_body_is_a_413_problem() {
    let app = spawn_app_with(|a| a.body_limit = 4096).await;
    let padding = " ".repeat(5000);
    let body = format!(r#"{{"start":{{"x":0}},{padding}"goal":{{"x":0}}}}"#);
    let p = refused(&app, "/v1/plan", &body, 413, None).await;
    assert!(p["detail"].as_str().unwrap().contains("4096"), "{p}");
    // The same body fits the batch route's own, larger limit.
    let batch = format!(
        r#"{{"queries":[{{"start":{{"x":0}},{padding}"goal":{{"x":0}},"planner":"optimizer"}}]}}"#
    );
    let r = app.post_raw("/v1/plan/batch", batch, JSON).await;
    assert_eq!(r.status(), 200);
    app.stop().await;
}

#[tokio::test]
async fn an_oversize_batch_is_a_422_naming_the_queries_and_the_limit() {
    let app = spawn_app_with(|a| a.batch_limit = 3).await;
    let q = json!({"start": {"x": 0.0}, "goal": {"x": 0.0}, "planner": "optimizer"});
    let body = json!({"queries": [q, q, q, q]});
    let p = refused(
        &app,
        "/v1/plan/batch",
        &body.to_string(),
        422,
        Some("/queries"),
    )
    .await;
    assert!(p.to_string().contains("at most 3"), "{p}");
    app.stop().await;
}

#[tokio::test]
async fn a_body_not_sent_as_json_is_a_415_problem() {
    let app = spawn_app().await;
    let body = r#"{"start":{"x":0},"goal":{"x":0}}"#;
    for ct in [
        Some("text/plain"),
        Some("application/x-www-form-urlencoded"),
        None,
    ] {
        let p = assert_problem(app.post_raw("/v1/plan", body, ct).await, 415).await;
        assert!(
            p["detail"].as_str().unwrap().contains("application/json"),
            "{p}"
        );
    }
    let r = app
        .post_raw("/v1/plan", body, Some("application/json; charset=utf-8"))
        .await;
    assert_eq!(
        r.status(),
        200,
        "a JSON content type with parameters is accepted"
    );
    app.stop().await;
}

#[tokio::test]
async fn a_compressed_body_is_a_415_problem_naming_the_coding_not_malformed_json() {
    let app = spawn_app().await;
    let body = r#"{"start":{"x":0},"goal":{"x":0}}"#;
    // The bytes of `body` gzipped (what a client that compresses would send).
    let gzipped: &[u8] = &[
        0x1f, 0x8b, 0x08, 0x00, 0x00, 0x00, 0x00, 0x00, 0x02, 0x03, 0xab, 0x56, 0x2a, 0x2e, 0x49,
        0x2c, 0x2a, 0x51, 0xb2, 0xaa, 0x56, 0xaa, 0x50, 0xb2, 0x32, 0xa8, 0xd5, 0x51, 0x4a, 0xcf,
        0x4f, 0xcc, 0x81, 0x73, 0x6b, 0x01, 0xad, 0xa5, 0x3a, 0x94, 0x20, 0x00, 0x00, 0x00,
    ];
    for (route, coding) in [
        ("/v1/plan", "gzip"),
        ("/v1/evaluate", "br"),
        ("/v1/plan/batch", "identity, gzip"),
    ] {
        let r = app
            .client
            .post(app.url(route))
            .header("content-type", "application/json")
            .header("content-encoding", coding)
            .body(gzipped.to_vec())
            .send()
            .await
            .unwrap();
        assert_eq!(r.headers()["accept-encoding"], "identity");
        let p = assert_problem(r, 415).await;
        let detail = p["detail"].as_str().unwrap();
        assert!(
            detail.contains(&format!("Content-Encoding: {coding}")),
            "{p}"
        );
        assert!(detail.contains("uncompressed"), "{p}");
    }
    let r = app
        .client
        .post(app.url("/v1/plan"))
        .header("content-type", "application/json")
        .header("content-encoding", "identity")
        .body(body)
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), 200, "identity is no compression");
    app.stop().await;
}

#[tokio::test]
async fn an_unknown_route_is_a_404_problem() {
    let app = spawn_app().await;
    let p = assert_problem(app.get("/v2/plan").await, 404).await;
    assert!(p["detail"].as_str().unwrap().contains("/v2/plan"), "{p}");
    assert_problem(app.post_raw("/v1/plans", "{}", JSON).await, 404).await;
    app.stop().await;
}

#[tokio::test]
async fn a_wrong_method_is_a_405_problem_with_the_allowed_methods() {
    let app = spawn_app().await;
    let r = app.get("/v1/plan").await;
    assert_eq!(r.headers()["allow"], "POST");
    assert_problem(r, 405).await;
    let r = app.client.delete(app.url("/healthz")).send().await.unwrap();
    assert!(r.headers()["allow"].to_str().unwrap().contains("GET"));
    assert_problem(r, 405).await;
    app.stop().await;
}
