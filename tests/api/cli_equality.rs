//! The CLI and the server give the same JSON for the same request, errors included.

use common::{Cli, Run, TestApp, cli, path_json, spawn_app, spawn_app_without_models};
use serde_json::{Value, json};

/// `pedplan <args>` on the models of `app` (the server's own folder).
fn pedplan(app: &TestApp, args: &[&str]) -> Cli {
    cli!().args(args).env("PEDPLAN_MODELS", app.models_dir())
}

/// Runs the CLI subcommand `args` on `request` and posts the same request to
/// `route`; asserts the CLI succeeded and both gave the same JSON, and returns it.
async fn assert_cli_matches_server(
    app: &TestApp,
    args: &[&str],
    route: &str,
    request: &Value,
) -> Value {
    let run = pedplan(app, args).stdin(request.to_string()).run();
    assert_eq!(run.code, 0, "{}", run.stderr);
    let cli: Value = serde_json::from_str(&run.stdout).unwrap();
    let server: Value = app.post_json(route, request).await.json().await.unwrap();
    assert_eq!(cli, server);
    cli
}

#[tokio::test]
async fn a_policy_plan_gives_the_same_json_from_the_cli_and_the_server() {
    let app = spawn_app().await;
    let request = json!({
        "start": {"x": -1.0}, "goal": {"x": -2.0},
        "obstacle": {"x": -1.2, "y": 0.0, "radius": 1.0, "danger": 0.8},
        "sfm": true
    });
    let run = pedplan(&app, &["plan", "-", "--compact"])
        .stdin(request.to_string())
        .run();
    assert_eq!(run.code, 0, "{}", run.stderr);
    let cli: Value = serde_json::from_str(&run.stdout).unwrap();
    let server: Value = app
        .post_json("/v1/plan", &request)
        .await
        .json()
        .await
        .unwrap();
    assert_eq!(cli["planner"], "policy");
    assert_eq!(cli["model"]["id"], "default");
    assert_eq!(cli, server);
    app.stop().await;
}

#[tokio::test]
async fn an_optimizer_plan_without_models_gives_the_same_json_from_the_cli_and_the_server() {
    let app = spawn_app_without_models().await;
    let request = json!({
        "start": {"x": -1.0}, "goal": {"x": -2.0},
        "obstacle": {"x": -1.2, "y": 0.0, "radius": 1.0, "danger": 0.8},
        "personality": {"preset": "cautious", "weights": {"obstacle": 0.2}},
        "planner": "optimizer", "sfm": true
    });
    assert_cli_matches_server(&app, &["plan", "-", "--compact"], "/v1/plan", &request).await;
    app.stop().await;
}

#[tokio::test]
async fn an_optimizer_plan_seeded_by_the_policy_gives_the_same_json_from_the_cli_and_the_server() {
    let app = spawn_app().await;
    let request = json!({"start": {"x": 2.0}, "goal": {"x": -1.0}, "planner": "optimizer",
                         "obstacle": {"x": 0.0, "y": 0.0, "radius": 1.5, "danger": 0.3}});
    let cli =
        assert_cli_matches_server(&app, &["plan", "-", "--compact"], "/v1/plan", &request).await;
    assert_eq!(
        cli["model"]["id"], "default",
        "the policy seeded the optimiser"
    );
    app.stop().await;
}

#[tokio::test]
async fn evaluate_gives_the_same_json_from_the_cli_and_the_server() {
    let app = spawn_app().await;
    let request = json!({
        "start": {"x": 1.0}, "goal": {"x": 2.0},
        "obstacle": {"x": 1.0, "y": 0.0, "radius": 1.0, "danger": 0.5},
        "path": path_json(1.0, [1.0, 1.5, 2.0, 2.5, 3.0, 3.0, 2.5, 2.0, 2.0, 2.0], 2.0),
    });
    assert_cli_matches_server(&app, &["evaluate", "-"], "/v1/evaluate", &request).await;
    app.stop().await;
}

#[tokio::test]
async fn a_bad_request_gives_the_same_problem_from_the_cli_and_the_server() {
    let app = spawn_app().await;
    for body in [
        r#"{"start":{"x":-7},"goal":{"x":0},"obstacle":{"x":0,"y":0,"radius":3,"danger":1},"planner":"optimizer"}"#,
        r#"{"start":{"x":"left"},"goal":{"x":0}}"#,
        r#"{"start":{"x":1e999},"goal":{"x":0}}"#,
        r#"{"start":{"x":0}"#,
        // Planning errors too: an unknown model, a personality outside the
        // model's trained ranges (once a 503 no-model from the CLI).
        r#"{"start":{"x":0},"goal":{"x":0},"model":"no-such-model"}"#,
        r#"{"start":{"x":0},"goal":{"x":0},"personality":{"weights":{"obstacle":50}}}"#,
    ] {
        let Run {
            code, stderr: err, ..
        } = pedplan(&app, &["plan", "-"]).stdin(body).run();
        assert_ne!(code, 0);
        let cli: Value = serde_json::from_str(&err).unwrap_or_else(|e| panic!("{e}: {err}"));
        let r = app
            .post_raw("/v1/plan", body, Some("application/json"))
            .await;
        assert_eq!(
            r.status().as_u16() as u64,
            cli["status"].as_u64().unwrap(),
            "{body}"
        );
        let server: Value = r.json().await.unwrap();
        assert_eq!(cli, server, "{body}");
    }
    app.stop().await;
}

/// Three obstacles, listed out of their order along the corridor.
fn three_obstacles() -> Value {
    json!([
        {"x": 3.5, "y": -6.0, "radius": 0.8, "danger": 0.4},
        {"x": -1.0, "y": 0.0, "radius": 1.0, "danger": 0.9},
        {"x": -3.0, "y": 5.0, "radius": 1.5, "danger": 0.6},
    ])
}

#[tokio::test]
async fn plans_with_several_obstacles_give_the_same_json_from_the_cli_and_the_server() {
    let app = spawn_app().await;
    for extra in [
        json!({"sfm": true}),
        json!({"planner": "optimizer", "sfm": true}),
        json!({"personality": {"preset": "keep_right"}}),
    ] {
        let mut request =
            json!({"start": {"x": -1.0}, "goal": {"x": -0.5}, "obstacles": three_obstacles()});
        for (k, v) in extra.as_object().unwrap() {
            request[k] = v.clone();
        }
        let cli =
            assert_cli_matches_server(&app, &["plan", "-", "--compact"], "/v1/plan", &request)
                .await;
        assert_eq!(
            cli["metrics"]["obstacle_clearances_m"]
                .as_array()
                .unwrap()
                .len(),
            3,
            "{cli}"
        );
    }
    app.stop().await;
}

#[tokio::test]
async fn evaluate_with_several_obstacles_gives_the_same_json_from_the_cli_and_the_server() {
    let app = spawn_app().await;
    let request = json!({
        "start": {"x": -1.0}, "goal": {"x": -0.5},
        "obstacles": three_obstacles(),
        "path": path_json(-1.0, [-1.0, -1.2, -1.4, -1.2, -1.0, -1.0, -1.3, -1.6, -1.0, -0.5], -0.5),
    });
    let v = assert_cli_matches_server(&app, &["evaluate", "-"], "/v1/evaluate", &request).await;
    assert_eq!(
        v["metrics"]["obstacle_clearances_m"]
            .as_array()
            .unwrap()
            .len(),
        3
    );
    app.stop().await;
}

#[tokio::test]
async fn bad_several_obstacle_requests_give_the_same_problem_from_the_cli_and_the_server() {
    let app = spawn_app().await;
    let seventeen = vec![r#"{"x":4,"y":0,"radius":0.5,"danger":0.5}"#; 17].join(",");
    let five = [r#"{"x":4,"y":0,"radius":0.5,"danger":0.5}"#; 5].join(",");
    for (route, args, body) in [
        // Both forms.
        (
            "/v1/plan",
            &["plan", "-"][..],
            r#"{"start":{"x":0},"goal":{"x":0},"obstacle":{"x":1,"y":0,"radius":1,"danger":0.5},"obstacles":[]}"#.to_string(),
        ),
        // 17 obstacles.
        (
            "/v1/plan",
            &["plan", "-"][..],
            format!(r#"{{"start":{{"x":0}},"goal":{{"x":0}},"obstacles":[{seventeen}]}}"#),
        ),
        // More counting obstacles than the model takes.
        (
            "/v1/plan",
            &["plan", "-"][..],
            format!(r#"{{"start":{{"x":0}},"goal":{{"x":0}},"obstacles":[{five}]}}"#),
        ),
        // A bad entry, a non-object entry, a wrong type in an entry.
        (
            "/v1/plan",
            &["plan", "-"][..],
            r#"{"start":{"x":0},"goal":{"x":0},"obstacles":[{"x":1,"y":0,"radius":1,"danger":0.5},{"x":1,"y":0,"radius":1,"danger":0.5},{"x":1,"y":0,"radius":1,"danger":0.5},{"x":1,"y":0,"radius":3,"danger":0.5}]}"#.to_string(),
        ),
        (
            "/v1/plan",
            &["plan", "-"][..],
            r#"{"start":{"x":0},"goal":{"x":0},"obstacles":[{"x":1,"y":0,"radius":1,"danger":0.5},7]}"#.to_string(),
        ),
        (
            "/v1/evaluate",
            &["evaluate", "-"][..],
            r#"{"start":{"x":0},"goal":{"x":0},"obstacles":[{"x":1,"y":0,"radius":"big","danger":0.5}],"path":[]}"#.to_string(),
        ),
        // The start inside the third obstacle.
        (
            "/v1/plan",
            &["plan", "-"][..],
            r#"{"start":{"x":0},"goal":{"x":0},"obstacles":[{"x":4,"y":0,"radius":0.5,"danger":0.5},{"x":4,"y":0,"radius":0.5,"danger":0.5},{"x":0,"y":-11.5,"radius":1,"danger":0.5}]}"#.to_string(),
        ),
    ] {
        let Run {
            code, stderr: err, ..
        } = pedplan(&app, args).stdin(&body).run();
        assert_eq!(code, 2, "{body}: {err}");
        let cli: Value = serde_json::from_str(&err).unwrap_or_else(|e| panic!("{e}: {err}"));
        let r = app.post_raw(route, body.clone(), Some("application/json")).await;
        assert_eq!(r.status().as_u16(), 422, "{body}");
        let server: Value = r.json().await.unwrap();
        assert_eq!(cli, server, "{body}");
    }
    app.stop().await;
}
