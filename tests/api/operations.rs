//! Operations: concurrency, graceful shutdown, request timeout, CORS.

use std::time::{Duration, Instant};

use serde_json::{Value, json};
use tokio::task::JoinSet;

use common::{assert_problem, path_json, spawn_app, spawn_app_with};

/// A mix of requests with distinct answers: policy and optimiser plans, evaluations.
fn mixed_requests(n: usize) -> Vec<(&'static str, Value)> {
    (0..n)
        .map(|i| {
            let x = -4.0 + 8.0 * (i % 16) as f64 / 15.0;
            if i % 3 == 2 {
                (
                    "/v1/plan",
                    json!({"start": {"x": x}, "goal": {"x": x / 2.0}, "sfm": i % 4 == 0,
                           "obstacle": {"x": -x / 2.0, "y": -1.0, "radius": 0.7, "danger": (i % 7) as f64 / 6.0}}),
                )
            } else if i % 3 == 0 {
                (
                    "/v1/plan",
                    json!({"start": {"x": x}, "goal": {"x": -x / 3.0}, "planner": "optimizer",
                           "obstacle": {"x": 0.5, "y": 1.0, "radius": 1.0, "danger": (i % 5) as f64 / 4.0}}),
                )
            } else {
                let preset = ["default", "cautious", "hurried", "law_abiding"][i % 4];
                let nodes = [x * 0.9, x * 0.8, x * 0.7, x * 0.6, x * 0.5, x * 0.4, x * 0.3, x * 0.2, x * 0.1, 0.0];
                (
                    "/v1/evaluate",
                    json!({"start": {"x": x}, "goal": {"x": 0.0}, "path": path_json(x, nodes, 0.0),
                           "personality": {"preset": preset}}),
                )
            }
        })
        .collect()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn sixty_four_parallel_requests_get_the_same_answers_as_sequential_ones() {
    let app = spawn_app().await;
    let requests = mixed_requests(64);
    let mut sequential = Vec::new();
    for (path, body) in &requests {
        let r = app.post_json(path, body).await;
        assert_eq!(r.status(), 200);
        sequential.push(r.json::<Value>().await.unwrap());
    }
    let mut set = JoinSet::new();
    for (i, (path, body)) in requests.iter().cloned().enumerate() {
        let client = app.client.clone();
        let url = app.url(path);
        set.spawn(async move {
            let r = client.post(url).json(&body).send().await.unwrap();
            (i, r.status().as_u16(), r.json::<Value>().await.unwrap())
        });
    }
    let mut answered = 0;
    while let Some(joined) = set.join_next().await {
        let (i, status, body) = joined.unwrap();
        assert_eq!(status, 200);
        assert_eq!(body, sequential[i], "request {i}");
        answered += 1;
    }
    assert_eq!(answered, 64);
    app.stop().await;
}

/// A batch of optimiser queries that keeps the server busy for a while.
fn slow_batch(queries: usize) -> Value {
    let q: Vec<Value> = (0..queries)
        .map(|i| {
            json!({"start": {"x": -2.0 + 0.1 * i as f64}, "goal": {"x": 1.0}, "planner": "optimizer", "sfm": true,
                   "obstacle": {"x": 0.0, "y": 0.0, "radius": 1.5, "danger": 0.9}})
        })
        .collect();
    json!({"queries": q})
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn shutdown_finishes_every_request_in_flight_then_stops_accepting() {
    let mut app = spawn_app().await;
    let mut set = JoinSet::new();
    for _ in 0..4 {
        let client = app.client.clone();
        let url = app.url("/v1/plan/batch");
        let body = slow_batch(12);
        set.spawn(async move {
            let r = client.post(url).json(&body).send().await.unwrap();
            let status = r.status().as_u16();
            let results = r.json::<Value>().await.unwrap()["results"]
                .as_array()
                .map_or(0, |a| a.len());
            (status, results, Instant::now())
        });
    }
    tokio::time::sleep(Duration::from_millis(150)).await;
    let shutdown_at = Instant::now();
    app.trigger_shutdown();
    let mut finished = 0;
    while let Some(joined) = set.join_next().await {
        let (status, results, done_at) = joined.unwrap();
        assert_eq!(status, 200);
        assert_eq!(results, 12);
        assert!(
            done_at > shutdown_at,
            "the request was still in flight at shutdown"
        );
        finished += 1;
    }
    assert_eq!(finished, 4);
    app.wait_stopped().await;
    let refused = reqwest::Client::new()
        .get(app.url("/healthz"))
        .timeout(Duration::from_secs(2))
        .send()
        .await;
    assert!(refused.is_err(), "the server no longer accepts connections");
}

#[tokio::test]
async fn a_request_slower_than_the_timeout_is_a_503_problem() {
    let app = spawn_app_with(|a| a.request_timeout = Duration::from_millis(20)).await;
    let p = assert_problem(app.post_json("/v1/plan/batch", &slow_batch(40)).await, 503).await;
    assert_eq!(p["type"], "/problems/timeout");
    // Fast requests still pass.
    assert_eq!(app.get("/healthz").await.status(), 200);
    app.stop().await;
}

#[tokio::test]
async fn cors_allows_the_configured_origins_only() {
    let app = spawn_app_with(|a| a.cors_origins = vec!["https://viewer.example".into()]).await;
    let preflight = |origin: &'static str| {
        app.client
            .request(reqwest::Method::OPTIONS, app.url("/v1/plan"))
            .header("origin", origin)
            .header("access-control-request-method", "POST")
            .header("access-control-request-headers", "content-type")
            .send()
    };
    let r = preflight("https://viewer.example").await.unwrap();
    assert_eq!(r.status(), 200);
    assert_eq!(
        r.headers()["access-control-allow-origin"],
        "https://viewer.example"
    );
    let r = preflight("https://elsewhere.example").await.unwrap();
    assert!(r.headers().get("access-control-allow-origin").is_none());
    app.stop().await;

    let app = spawn_app().await;
    let r = app
        .client
        .get(app.url("/healthz"))
        .header("origin", "https://viewer.example")
        .send()
        .await
        .unwrap();
    assert!(
        r.headers().get("access-control-allow-origin").is_none(),
        "no CORS unless configured"
    );
    app.stop().await;
}
