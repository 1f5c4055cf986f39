//! `POST /v1/plan/batch`: results in order, all or nothing.

use serde_json::json;

use common::{assert_problem, pointers, spawn_app};

#[tokio::test]
async fn a_batch_answers_each_query_in_order_as_a_single_plan_would() {
    let app = spawn_app().await;
    let queries: Vec<_> = [-3.0, 0.5, 2.0]
        .iter()
        .map(|&x| {
            json!({"start": {"x": x}, "goal": {"x": -x / 2.0}, "planner": "optimizer",
                         "obstacle": {"x": 0.0, "y": 0.0, "radius": 0.8, "danger": 0.6}})
        })
        .collect();
    let r = app
        .post_json("/v1/plan/batch", &json!({"queries": queries}))
        .await;
    assert_eq!(r.status(), 200);
    let v: serde_json::Value = r.json().await.unwrap();
    let results = v["results"].as_array().unwrap();
    assert_eq!(results.len(), 3);
    for (q, got) in queries.iter().zip(results) {
        let single: serde_json::Value = app.post_json("/v1/plan", q).await.json().await.unwrap();
        assert_eq!(got, &single);
    }
    app.stop().await;
}

#[tokio::test]
async fn a_batch_with_invalid_queries_is_refused_whole_listing_each_bad_index() {
    let app = spawn_app().await;
    let good = json!({"start": {"x": 0.0}, "goal": {"x": 0.0}, "planner": "optimizer"});
    let body = json!({"queries": [
        good,
        {"start": {"x": 9.0}, "goal": {"x": 0.0}, "planner": "optimizer"},
        good,
        {"start": {"x": 0.0}, "goal": {"x": 0.0}, "personality": {"preset": "brave"}, "planner": "optimizer"},
        {"start": {"x": 0.0}, "goal": {"x": 0.0}, "obstacle": {"x": 0.0, "y": 0.0, "radius": 0.1, "danger": 2.0}},
    ]});
    let p = assert_problem(app.post_json("/v1/plan/batch", &body).await, 422).await;
    let got = pointers(&p);
    for want in [
        "/queries/1/start/x",
        "/queries/3/personality/preset",
        "/queries/4/obstacle/radius",
        "/queries/4/obstacle/danger",
    ] {
        assert!(got.iter().any(|g| g == want), "missing {want} in {got:?}");
    }
    assert!(
        !got.iter()
            .any(|g| g.starts_with("/queries/0") || g.starts_with("/queries/2"))
    );
    app.stop().await;
}

#[tokio::test]
async fn a_type_error_deep_in_a_batch_names_its_query() {
    let app = spawn_app().await;
    let body =
        r#"{"queries":[{"start":{"x":0},"goal":{"x":0}},{"start":{"x":0},"goal":{"x":[]}}]}"#;
    let p = assert_problem(
        app.post_raw("/v1/plan/batch", body, Some("application/json"))
            .await,
        422,
    )
    .await;
    assert_eq!(pointers(&p), ["/queries/1/goal/x"]);
    app.stop().await;
}

#[tokio::test]
async fn an_empty_batch_is_a_422_on_the_queries() {
    let app = spawn_app().await;
    let p = assert_problem(
        app.post_json("/v1/plan/batch", &json!({"queries": []}))
            .await,
        422,
    )
    .await;
    assert_eq!(pointers(&p), ["/queries"]);
    app.stop().await;
}
