//! The policy planner through ONNX Runtime: models, readiness, picking a
//! model, range checks, batches, and startup refusals (docs/model.md §7, §9).

use std::time::{Duration, Instant};

use pedplan::server::config::ServeArgs;
use serde_json::{Value, json};
use sha2::{Digest, Sha256};

use common::{
    assert_problem, build_app, cli, models_dir, pointers, spawn_app, spawn_app_with_models,
};

#[tokio::test]
async fn readyz_is_ready_once_a_model_is_loaded() {
    let app = spawn_app().await;
    let r = app.get("/readyz").await;
    assert_eq!(r.status(), 200);
    assert_eq!(
        r.json::<Value>().await.unwrap(),
        json!({"status": "ready", "models": 1, "default_model": "default"})
    );
    app.stop().await;
}

#[tokio::test]
async fn models_lists_each_loaded_model_with_its_card_and_the_hash_of_its_file() {
    let app = spawn_app().await;
    let v: Value = app.get("/v1/models").await.json().await.unwrap();
    assert_eq!(v["default_model"], "default");
    let models = v["models"].as_array().unwrap();
    assert_eq!(models.len(), 1);
    let bytes = std::fs::read(app.models_dir().join("default.onnx")).unwrap();
    let sha = hex::encode(Sha256::digest(&bytes));
    assert_eq!(models[0]["id"], "default");
    assert_eq!(models[0]["sha256"], sha);
    assert_eq!(models[0]["card"]["onnx_sha256"], sha);
    assert!(models[0]["card"]["weight_ranges"].is_object());
    app.stop().await;
}

#[tokio::test]
async fn a_policy_plan_names_the_model_and_returns_a_path_in_the_corridor() {
    let app = spawn_app().await;
    let r = app
        .post_json(
            "/v1/plan",
            &json!({"start": {"x": -1.0}, "goal": {"x": -2.0},
                    "obstacle": {"x": -1.2, "y": 0.0, "radius": 1.0, "danger": 0.8}}),
        )
        .await;
    assert_eq!(r.status(), 200);
    let v: Value = r.json().await.unwrap();
    assert_eq!(v["planner"], "policy");
    assert_eq!(v["model"]["id"], "default");
    assert_eq!(v["model"]["sha256"].as_str().unwrap().len(), 64);
    let path = v["path"].as_array().unwrap();
    assert_eq!(path.len(), 12);
    for (k, p) in path.iter().enumerate() {
        let x = p["x"].as_f64().unwrap();
        assert!((-5.0..=5.0).contains(&x), "node {k} at x = {x}");
        let want_y = if k == 11 {
            10.0
        } else {
            -12.0 + 2.0 * k as f64
        };
        assert_eq!(p["y"].as_f64().unwrap(), want_y);
    }
    assert!(v.get("sfm").is_none());
    app.stop().await;
}

#[tokio::test]
async fn a_request_may_pick_a_model_by_id() {
    let app = spawn_app_with_models(&[("default", 7), ("other", 8)]).await;
    let q = |model: Option<&str>| {
        let mut q = json!({"start": {"x": 1.0}, "goal": {"x": -1.0}});
        if let Some(m) = model {
            q["model"] = json!(m);
        }
        q
    };
    let implicit: Value = app
        .post_json("/v1/plan", &q(None))
        .await
        .json()
        .await
        .unwrap();
    let default: Value = app
        .post_json("/v1/plan", &q(Some("default")))
        .await
        .json()
        .await
        .unwrap();
    let other: Value = app
        .post_json("/v1/plan", &q(Some("other")))
        .await
        .json()
        .await
        .unwrap();
    assert_eq!(implicit, default);
    assert_eq!(other["model"]["id"], "other");
    assert_ne!(
        other["path"], default["path"],
        "two random models plan differently"
    );
    app.stop().await;
}

#[tokio::test]
async fn an_unknown_model_is_a_422_on_the_model_field_listing_the_loaded_ones() {
    let app = spawn_app().await;
    let r = app
        .post_json(
            "/v1/plan",
            &json!({"start": {"x": 0.0}, "goal": {"x": 0.0}, "model": "v9"}),
        )
        .await;
    let p = assert_problem(r, 422).await;
    assert_eq!(pointers(&p), ["/model"]);
    assert!(
        p["errors"][0]["message"]
            .as_str()
            .unwrap()
            .contains("default"),
        "{p}"
    );
    app.stop().await;
}

#[tokio::test]
async fn a_personality_outside_the_models_ranges_is_a_422_pointing_at_the_optimizer() {
    let app = spawn_app().await;
    let body = json!({"start": {"x": 0.0}, "goal": {"x": 0.0}, "personality": {"weights": {"obstacle": 100.0}}});
    let p = assert_problem(app.post_json("/v1/plan", &body).await, 422).await;
    assert!(
        pointers(&p).iter().any(|g| g.starts_with("/personality")),
        "{p}"
    );
    assert!(p.to_string().contains("optimizer"), "{p}");
    // The optimiser serves it.
    let mut body = body;
    body["planner"] = json!("optimizer");
    assert_eq!(app.post_json("/v1/plan", &body).await.status(), 200);
    app.stop().await;
}

#[tokio::test]
async fn a_batch_of_a_thousand_policy_queries_answers_each_as_a_single_plan_would() {
    let app = spawn_app().await;
    let queries: Vec<Value> = (0..1000)
        .map(|i| {
            let t = i as f64 / 999.0;
            json!({"start": {"x": -4.0 + 8.0 * t}, "goal": {"x": 3.0 - 6.0 * t},
                   "obstacle": {"x": 2.0 - 4.0 * t, "y": -2.0 + 4.0 * t, "radius": 0.5 + t, "danger": t},
                   "personality": {"walking_side": if i % 2 == 0 { "left" } else { "right" }}})
        })
        .collect();
    let r = app
        .post_json("/v1/plan/batch", &json!({"queries": queries}))
        .await;
    assert_eq!(r.status(), 200);
    let v: Value = r.json().await.unwrap();
    let results = v["results"].as_array().unwrap();
    assert_eq!(results.len(), 1000);
    for i in [0, 1, 333, 998, 999] {
        let single: Value = app
            .post_json("/v1/plan", &queries[i])
            .await
            .json()
            .await
            .unwrap();
        assert_eq!(results[i], single, "query {i}");
    }
    app.stop().await;
}

#[tokio::test]
async fn startup_fails_naming_the_file_when_a_models_hash_differs_from_its_card() {
    let dir = models_dir(&[("default", 7)]);
    let card = dir.path().join("default.json");
    let text = std::fs::read_to_string(&card).unwrap();
    let mut v: Value = serde_json::from_str(&text).unwrap();
    v["onnx_sha256"] = json!("0".repeat(64));
    std::fs::write(&card, v.to_string()).unwrap();
    let err = build_app(&ServeArgs::for_tests(dir.path()))
        .await
        .err()
        .expect("refused");
    let msg = format!("{err:#}");
    assert!(
        msg.contains("default.onnx") || msg.contains("default.json"),
        "{msg}"
    );
}

#[tokio::test]
async fn startup_fails_naming_the_file_when_a_model_card_is_missing() {
    let dir = models_dir(&[("lonely", 7)]);
    std::fs::remove_file(dir.path().join("lonely.json")).unwrap();
    let err = build_app(&ServeArgs::for_tests(dir.path()))
        .await
        .err()
        .expect("refused");
    let msg = format!("{err:#}");
    assert!(msg.contains("lonely"), "{msg}");
}

#[test]
fn serve_exits_at_once_naming_the_fix_when_onnx_runtime_cannot_be_found() {
    // In a fresh process: this one already has ONNX Runtime loaded.
    let dir = models_dir(&[("default", 7)]);
    let started = Instant::now();
    let run = cli!()
        .args(["serve", "--addr", "127.0.0.1:0", "--models"])
        .arg(dir.path())
        .env("ORT_DYLIB_PATH", "/nonexistent/libonnxruntime.so.1.31.1")
        .run();
    assert!(!run.success());
    assert!(started.elapsed() < Duration::from_secs(20));
    let err = run.stderr;
    assert!(
        err.contains("/nonexistent/libonnxruntime.so.1.31.1"),
        "{err}"
    );
    assert!(err.contains("make ort"), "{err}");
}

#[tokio::test]
async fn startup_fails_when_the_default_model_is_not_in_the_folder() {
    let dir = models_dir(&[("default", 7)]);
    let mut args = ServeArgs::for_tests(dir.path());
    args.default_model = Some("v2".into());
    let err = build_app(&args).await.err().expect("refused");
    assert!(format!("{err:#}").contains("v2"), "{err:#}");
}

#[tokio::test]
async fn startup_fails_naming_the_folder_when_it_does_not_exist() {
    let args = ServeArgs::for_tests("/nonexistent/models");
    let err = build_app(&args).await.err().expect("refused");
    assert!(
        format!("{err:#}").contains("/nonexistent/models"),
        "{err:#}"
    );
}

#[tokio::test]
async fn concurrent_single_plans_share_inferences_yet_each_gets_its_own_answer() {
    // Lone policy plans are micro-batched (server::batcher); a batch that
    // holds a bad query must still answer every other query as if alone.
    let app = spawn_app().await;
    let bodies: Vec<Value> = (0..48)
        .map(|i| {
            let t = i as f64 / 47.0;
            match i % 8 {
                3 => json!({"start": {"x": 0.0}, "goal": {"x": 0.0}, "personality": {"weights": {"obstacle": 100.0}}}),
                5 => json!({"start": {"x": 1.0}, "goal": {"x": 1.0}, "model": "nope"}),
                _ => json!({"start": {"x": -4.0 + 8.0 * t}, "goal": {"x": 3.0 - 6.0 * t},
                            "obstacle": {"x": 2.0 - 4.0 * t, "y": -2.0 + 4.0 * t, "radius": 0.5 + t, "danger": t},
                            "personality": {"walking_side": if i % 2 == 0 { "left" } else { "right" }}}),
            }
        })
        .collect();
    let mut alone = Vec::new();
    for b in &bodies {
        let r = app.post_json("/v1/plan", b).await;
        alone.push((r.status().as_u16(), r.json::<Value>().await.unwrap()));
    }
    let client = reqwest::Client::new();
    for _round in 0..3 {
        let tasks: Vec<_> = bodies
            .iter()
            .map(|b| {
                let (client, url, b) = (client.clone(), app.url("/v1/plan"), b.clone());
                tokio::spawn(async move {
                    let r = client.post(url).json(&b).send().await.unwrap();
                    (r.status().as_u16(), r.json::<Value>().await.unwrap())
                })
            })
            .collect();
        for (i, t) in tasks.into_iter().enumerate() {
            let got = t.await.unwrap();
            assert_eq!(got, alone[i], "request {i}");
        }
    }
    assert_eq!(alone[3].0, 422);
    assert_eq!(alone[5].0, 422);
    assert_eq!(alone[0].0, 200);
    app.stop().await;
}
