//! Several obstacles through the HTTP API (docs/model.md §1.4, §5, §7.1,
//! §11.2, §11.5): `obstacles` on plan, evaluate and batch, the order kept in
//! `metrics.obstacle_clearances_m`, the one-element `obstacle` form, and every
//! bad input naming its pointer.

use serde_json::{Value, json};

use common::{TestApp, assert_problem, path_json, pointers, spawn_app, spawn_app_without_models};

fn o(x: f64, y: f64, radius: f64, danger: f64) -> Value {
    json!({"x": x, "y": y, "radius": radius, "danger": danger})
}

/// Three obstacles whose clearances from most paths differ and are not
/// sorted: a far one first, the one on the straight line second.
fn three() -> Value {
    json!([
        o(3.5, -6.0, 0.8, 0.4),
        o(-1.0, 0.0, 1.0, 0.9),
        o(-3.0, 5.0, 1.5, 0.6)
    ])
}

/// A path that runs through the centre of the second of [`three`] and clear
/// of the other two.
const NODES: [f64; 10] = [-1.0, -1.2, -1.4, -1.2, -1.0, -1.0, -1.3, -1.6, -1.0, -0.5];

async fn ok_json(app: &TestApp, route: &str, body: &Value) -> Value {
    let r = app.post_json(route, body).await;
    let status = r.status().as_u16();
    let v: Value = r.json().await.unwrap();
    assert_eq!(status, 200, "{body} → {v}");
    v
}

async fn refused(app: &TestApp, route: &str, body: &Value) -> Value {
    assert_problem(app.post_json(route, body).await, 422).await
}

/// The message of the error at `pointer`.
fn message<'a>(problem: &'a Value, pointer: &str) -> &'a str {
    problem["errors"]
        .as_array()
        .unwrap()
        .iter()
        .find(|e| e["pointer"] == pointer)
        .unwrap_or_else(|| panic!("no error at {pointer}: {problem}"))["message"]
        .as_str()
        .unwrap()
}

fn clearances(metrics: &Value) -> Vec<f64> {
    metrics["obstacle_clearances_m"]
        .as_array()
        .unwrap_or_else(|| panic!("no obstacle_clearances_m in {metrics}"))
        .iter()
        .map(|c| c.as_f64().unwrap())
        .collect()
}

fn min_of(c: &[f64]) -> f64 {
    c.iter().copied().fold(f64::INFINITY, f64::min)
}

#[tokio::test]
async fn evaluate_scores_several_obstacles_as_the_sum_of_each_alone_in_request_order() {
    let app = spawn_app_without_models().await;
    let path = path_json(-1.0, NODES, -0.5);
    let body =
        json!({"start": {"x": -1.0}, "goal": {"x": -0.5}, "obstacles": three(), "path": path});
    let all = ok_json(&app, "/v1/evaluate", &body).await;
    let c = clearances(&all["metrics"]);
    assert_eq!(c.len(), 3);
    assert_eq!(
        all["metrics"]["min_clearance_m"].as_f64().unwrap(),
        min_of(&c)
    );
    // Each obstacle alone, in the one-element form: its clearance is the
    // listed one, and R6 is the sum of the three.
    let mut r6 = 0.0;
    for (k, obstacle) in three().as_array().unwrap().iter().enumerate() {
        let alone = ok_json(
            &app,
            "/v1/evaluate",
            &json!({"start": {"x": -1.0}, "goal": {"x": -0.5}, "obstacle": obstacle, "path": path}),
        )
        .await;
        assert_eq!(clearances(&alone["metrics"]), [c[k]], "obstacle {k}");
        assert_eq!(alone["metrics"]["min_clearance_m"].as_f64(), Some(c[k]));
        r6 += alone["reward"]["components"]["obstacle"]["raw"]
            .as_f64()
            .unwrap();
        // Nothing but R6 depends on the obstacles.
        for key in [
            "shortest_path",
            "direction_change",
            "parallel",
            "walking_side",
            "boundary",
        ] {
            assert_eq!(
                alone["reward"]["components"][key],
                all["reward"]["components"][key]
            );
        }
    }
    let got = all["reward"]["components"]["obstacle"]["raw"]
        .as_f64()
        .unwrap();
    assert!((got - r6).abs() <= 1e-12, "{got} vs {r6}");
    // The path crosses the second obstacle only.
    assert!(c[1] < 0.0 && c[0] > 0.0 && c[2] > 0.0, "{c:?}");
    // Reversed list, reversed clearances.
    let mut reversed = three();
    reversed.as_array_mut().unwrap().reverse();
    let back = ok_json(
        &app,
        "/v1/evaluate",
        &json!({"start": {"x": -1.0}, "goal": {"x": -0.5}, "obstacles": reversed, "path": path}),
    )
    .await;
    let mut rc = clearances(&back["metrics"]);
    rc.reverse();
    assert_eq!(rc, c);
    app.stop().await;
}

#[tokio::test]
async fn an_optimizer_plan_with_several_obstacles_keeps_their_order_in_every_answer() {
    let app = spawn_app_without_models().await;
    let body = json!({"start": {"x": -1.0}, "goal": {"x": -0.5}, "obstacles": three(),
                      "planner": "optimizer", "sfm": true});
    let v = ok_json(&app, "/v1/plan", &body).await;
    let c = clearances(&v["metrics"]);
    assert_eq!(c.len(), 3);
    assert_eq!(
        v["metrics"]["min_clearance_m"].as_f64().unwrap(),
        min_of(&c)
    );
    // The optimiser goes around the dangerous disc on the line (grazing its
    // edge: a sample a hair inside costs next to nothing).
    assert!(c[1] >= -1e-3, "{c:?}");
    let sfm = clearances(&v["sfm"]["metrics"]);
    assert_eq!(sfm.len(), 3);
    assert!(
        sfm.iter().all(|&c| c >= 0.0),
        "the SFM enters a disc: {sfm:?}"
    );
    // The planned path, evaluated, gives the same numbers in the same order.
    let e = ok_json(
        &app,
        "/v1/evaluate",
        &json!({"start": {"x": -1.0}, "goal": {"x": -0.5}, "obstacles": three(), "path": v["path"]}),
    )
    .await;
    // JSON numbers read back may differ in the last bit, so within 1e-9.
    assert_close(&e["metrics"], &v["metrics"]);
    assert_close(&e["reward"], &v["reward"]);
    app.stop().await;
}

#[tokio::test]
async fn a_policy_plan_takes_up_to_its_models_max_obstacles_and_refuses_more_pointing_at_the_optimizer()
 {
    let app = spawn_app().await;
    let v: Value = app.get("/v1/models").await.json().await.unwrap();
    let max = v["models"][0]["card"]["max_obstacles"]
        .as_u64()
        .expect("the card declares max_obstacles") as usize;
    assert!(max >= 1, "{v}");
    let list = |n: usize, danger: f64| -> Value {
        (0..n)
            .map(|i| {
                // Spread along the corridor whatever the model takes.
                o(
                    -4.0 + 1.6 * (i % 6) as f64,
                    -9.0 + 18.0 * i as f64 / n as f64,
                    0.6,
                    danger,
                )
            })
            .collect()
    };
    // As many counting obstacles as the model takes: planned.
    let ok = ok_json(
        &app,
        "/v1/plan",
        &json!({"start": {"x": 0.0}, "goal": {"x": 0.0}, "obstacles": list(max, 0.5)}),
    )
    .await;
    assert_eq!(ok["planner"], "policy");
    assert_eq!(clearances(&ok["metrics"]).len(), max);
    // One more: a 422 naming /obstacles, pointing at the optimiser.
    let too_many =
        json!({"start": {"x": 0.0}, "goal": {"x": 0.0}, "obstacles": list(max + 1, 0.5)});
    let p = refused(&app, "/v1/plan", &too_many).await;
    assert_eq!(pointers(&p), ["/obstacles"], "{p}");
    let m = message(&p, "/obstacles");
    assert!(m.contains("optimizer"), "{m}");
    assert!(m.contains(&max.to_string()), "{m}");
    // The optimiser plans it.
    let mut opt = too_many.clone();
    opt["planner"] = json!("optimizer");
    let planned = ok_json(&app, "/v1/plan", &opt).await;
    assert_eq!(clearances(&planned["metrics"]).len(), max + 1);
    // Obstacles of danger 0 cannot change the reward and do not count.
    let mut mixed = list(max, 0.5).as_array().unwrap().clone();
    mixed.extend(list(3, 0.0).as_array().unwrap().iter().map(|v| {
        let mut v = v.clone();
        v["x"] = json!(4.5);
        v
    }));
    let with_free = ok_json(
        &app,
        "/v1/plan",
        &json!({"start": {"x": 0.0}, "goal": {"x": 0.0}, "obstacles": mixed}),
    )
    .await;
    assert_eq!(clearances(&with_free["metrics"]).len(), max + 3);
    // ... and leave the policy's path as without them.
    assert_eq!(with_free["path"], ok["path"]);
    // In a batch, the refused query is named by its index.
    let b = json!({"queries": [{"start": {"x": 0.0}, "goal": {"x": 0.0}}, too_many]});
    let p = refused(&app, "/v1/plan/batch", &b).await;
    assert_eq!(pointers(&p), ["/queries/1/obstacles"], "{p}");
    assert!(p.to_string().contains("optimizer"), "{p}");
    app.stop().await;
}

#[tokio::test]
async fn a_batch_with_several_obstacles_answers_each_query_as_alone_in_order() {
    let app = spawn_app().await;
    let mut reversed = three();
    reversed.as_array_mut().unwrap().reverse();
    let queries = vec![
        json!({"start": {"x": -1.0}, "goal": {"x": -0.5}, "obstacles": three()}),
        json!({"start": {"x": -1.0}, "goal": {"x": -0.5}, "obstacles": reversed}),
        json!({"start": {"x": -1.0}, "goal": {"x": -0.5}, "obstacles": three(), "planner": "optimizer"}),
        json!({"start": {"x": 2.0}, "goal": {"x": 1.0}, "obstacle": o(1.5, 0.0, 1.0, 0.8)}),
        json!({"start": {"x": 2.0}, "goal": {"x": 1.0}, "obstacles": []}),
        json!({"start": {"x": 2.0}, "goal": {"x": 1.0}, "obstacles": null, "sfm": true}),
    ];
    let v = ok_json(&app, "/v1/plan/batch", &json!({"queries": queries})).await;
    let results = v["results"].as_array().unwrap();
    assert_eq!(results.len(), queries.len());
    for (i, (q, got)) in queries.iter().zip(results).enumerate() {
        let single = ok_json(&app, "/v1/plan", q).await;
        assert_eq!(got, &single, "query {i}");
    }
    let lens: Vec<usize> = results
        .iter()
        .map(|r| clearances(&r["metrics"]).len())
        .collect();
    assert_eq!(lens, [3, 3, 3, 1, 0, 0]);
    // The same obstacles in reverse: the policy sees them by position along
    // the corridor, so the path is the same and only the list is reversed.
    assert_eq!(results[0]["path"], results[1]["path"]);
    let mut c1 = clearances(&results[1]["metrics"]);
    c1.reverse();
    assert_eq!(c1, clearances(&results[0]["metrics"]));
    for r in &results[4..] {
        assert!(r["metrics"]["min_clearance_m"].is_null(), "{r}");
    }
    assert_eq!(clearances(&results[5]["sfm"]["metrics"]).len(), 0);
    app.stop().await;
}

#[tokio::test]
async fn the_one_element_form_and_a_list_of_one_give_the_same_answers() {
    let app = spawn_app().await;
    let one = o(-1.2, 0.0, 1.0, 0.8);
    let base = json!({"start": {"x": -1.0}, "goal": {"x": -2.0}});
    let with = |key: &str, v: Value, extra: &[(&str, Value)]| {
        let mut b = base.clone();
        b[key] = v;
        for (k, x) in extra {
            b[*k] = x.clone();
        }
        b
    };
    for extra in [
        vec![],
        vec![("sfm", json!(true))],
        vec![("planner", json!("optimizer"))],
    ] {
        let a = ok_json(&app, "/v1/plan", &with("obstacle", one.clone(), &extra)).await;
        let b = ok_json(&app, "/v1/plan", &with("obstacles", json!([one]), &extra)).await;
        assert_eq!(a, b, "{extra:?}");
        assert_eq!(clearances(&a["metrics"]).len(), 1);
    }
    let path = json!(path_json(-1.0, NODES, -2.0));
    let a = ok_json(
        &app,
        "/v1/evaluate",
        &with("obstacle", one.clone(), &[("path", path.clone())]),
    )
    .await;
    let b = ok_json(
        &app,
        "/v1/evaluate",
        &with("obstacles", json!([one]), &[("path", path)]),
    )
    .await;
    assert_eq!(a, b);
    app.stop().await;
}

#[tokio::test]
async fn obstacles_null_or_empty_is_a_scene_without_obstacles() {
    let app = spawn_app().await;
    for route in ["/v1/plan", "/v1/evaluate"] {
        let mut none = json!({"start": {"x": 1.0}, "goal": {"x": 2.0}});
        if route == "/v1/evaluate" {
            none["path"] = path_json(1.0, [1.5; 10], 2.0);
        }
        let bare = ok_json(&app, route, &none).await;
        assert_eq!(bare["metrics"]["obstacle_clearances_m"], json!([]));
        assert!(bare["metrics"]["min_clearance_m"].is_null());
        assert_eq!(bare["reward"]["components"]["obstacle"]["raw"], 0.0);
        for list in [Value::Null, json!([])] {
            let mut b = none.clone();
            b["obstacles"] = list;
            assert_eq!(ok_json(&app, route, &b).await, bare, "{b}");
        }
        // null is no list at all, so the one-element form stands alone.
        let mut b = none.clone();
        b["obstacles"] = Value::Null;
        b["obstacle"] = o(-3.0, 0.0, 1.0, 0.5);
        let v = ok_json(&app, route, &b).await;
        assert_eq!(clearances(&v["metrics"]).len(), 1);
    }
    app.stop().await;
}

/// Every route that takes a scene, with `scene` merged into a valid request;
/// for the batch, the scene goes into the second query and pointers gain
/// `/queries/1`.
fn on_every_route(scene: &Value) -> Vec<(&'static str, Value, &'static str)> {
    let merge = |mut b: Value| {
        for (k, v) in scene.as_object().unwrap() {
            b[k] = v.clone();
        }
        b
    };
    let plan = json!({"start": {"x": 0.0}, "goal": {"x": 0.0}, "planner": "optimizer"});
    let eval =
        json!({"start": {"x": 0.0}, "goal": {"x": 0.0}, "path": path_json(0.0, [0.0; 10], 0.0)});
    vec![
        ("/v1/plan", merge(plan.clone()), ""),
        ("/v1/evaluate", merge(eval), ""),
        (
            "/v1/plan/batch",
            json!({"queries": [plan.clone(), merge(plan)]}),
            "/queries/1",
        ),
    ]
}

/// Posts `scene` on every route and checks that the 422 names `pointer` (and
/// nothing of a query that was valid); returns the problems.
async fn refused_everywhere(app: &TestApp, scene: Value, pointer: &str) -> Vec<Value> {
    let mut out = Vec::new();
    for (route, body, prefix) in on_every_route(&scene) {
        let p = refused(app, route, &body).await;
        let want = format!("{prefix}{pointer}");
        let got = pointers(&p);
        assert!(
            got.contains(&want),
            "{route}: {scene} should name {want}: {p}"
        );
        assert!(
            got.iter().all(|g| !g.starts_with("/queries/0")),
            "{route}: {p}"
        );
        out.push(p);
    }
    out
}

#[tokio::test]
async fn both_forms_at_once_are_a_422_naming_obstacle_on_every_route() {
    let app = spawn_app().await;
    for list in [json!([]), json!([o(3.0, 0.0, 1.0, 0.5)]), three()] {
        let scene = json!({"obstacle": o(-3.0, 0.0, 1.0, 0.5), "obstacles": list});
        for p in refused_everywhere(&app, scene, "/obstacle").await {
            let m = p["errors"][0]["message"].as_str().unwrap();
            assert!(m.contains("obstacles"), "the message says what to do: {m}");
        }
    }
    app.stop().await;
}

#[tokio::test]
async fn seventeen_obstacles_are_a_422_naming_obstacles_and_sixteen_are_planned() {
    let app = spawn_app().await;
    let list = |n: usize| -> Value {
        (0..n)
            .map(|i| o(4.0, -10.0 + 1.1 * i as f64, 0.5, 0.3))
            .collect()
    };
    for p in refused_everywhere(&app, json!({"obstacles": list(17)}), "/obstacles").await {
        assert!(p.to_string().contains("16"), "{p}");
        assert!(p.to_string().contains("17"), "{p}");
    }
    // A bad entry among the 17 is not listed as well: the count is the fix.
    let mut bad = list(17);
    bad[3]["radius"] = json!(9.0);
    let p = refused(
        &app,
        "/v1/plan",
        &json!({"start": {"x": 0.0}, "goal": {"x": 0.0}, "obstacles": bad}),
    )
    .await;
    assert!(pointers(&p).contains(&"/obstacles".to_string()), "{p}");
    for (route, body, _) in on_every_route(&json!({"obstacles": list(16)})) {
        let v = ok_json(&app, route, &body).await;
        let metrics = if route == "/v1/plan/batch" {
            &v["results"][1]["metrics"]
        } else {
            &v["metrics"]
        };
        assert_eq!(clearances(metrics).len(), 16, "{route}");
    }
    app.stop().await;
}

#[tokio::test]
async fn a_bad_entry_is_a_422_naming_its_field_by_index() {
    let app = spawn_app().await;
    let list = |k: usize, field: &str, value: Value| -> Value {
        let mut l = json!([
            o(3.0, -8.0, 0.5, 0.5),
            o(3.0, -4.0, 0.5, 0.5),
            o(3.0, 0.0, 0.5, 0.5),
            o(3.0, 4.0, 0.5, 0.5)
        ]);
        l[k][field] = value;
        l
    };
    for (k, field, value, want) in [
        (3, "radius", json!(3.0), "/obstacles/3/radius"),
        (3, "radius", json!(0.4), "/obstacles/3/radius"),
        (0, "x", json!(5.5), "/obstacles/0/x"),
        (1, "y", json!(-12.5), "/obstacles/1/y"),
        (2, "danger", json!(1.01), "/obstacles/2/danger"),
        (2, "danger", json!(-0.1), "/obstacles/2/danger"),
        // Wrong types, read by the parser.
        (1, "radius", json!("big"), "/obstacles/1/radius"),
        (0, "danger", json!(null), "/obstacles/0/danger"),
        (3, "x", json!([1.0]), "/obstacles/3/x"),
        // An unknown field.
        (2, "size", json!(1.0), "/obstacles/2/size"),
    ] {
        let scene = json!({"obstacles": list(k, field, value)});
        for p in refused_everywhere(&app, scene, want).await {
            let pointer = pointers(&p)
                .into_iter()
                .find(|g| g.ends_with(want))
                .unwrap();
            assert!(!message(&p, &pointer).is_empty(), "{p}");
        }
    }
    // Every bad field of every entry is listed at once.
    let mut l = list(1, "radius", json!(2.5));
    l[3]["danger"] = json!(7.0);
    let p = refused(
        &app,
        "/v1/plan",
        &json!({"start": {"x": 0.0}, "goal": {"x": 0.0}, "obstacles": l}),
    )
    .await;
    let got = pointers(&p);
    assert!(got.contains(&"/obstacles/1/radius".to_string()), "{p}");
    assert!(got.contains(&"/obstacles/3/danger".to_string()), "{p}");
    assert!(
        message(&p, "/obstacles/1/radius").contains("2.5"),
        "the message quotes the value: {p}"
    );
    // A missing field names its entry.
    let mut l = list(0, "x", json!(0.0));
    l[2].as_object_mut().unwrap().remove("radius");
    let p = refused(
        &app,
        "/v1/plan",
        &json!({"start": {"x": 0.0}, "goal": {"x": 0.0}, "obstacles": l}),
    )
    .await;
    assert!(
        pointers(&p).iter().any(|g| g.starts_with("/obstacles/2")),
        "{p}"
    );
    assert!(p.to_string().contains("radius"), "{p}");
    app.stop().await;
}

#[tokio::test]
async fn non_finite_numbers_in_an_entry_are_a_4xx_naming_it() {
    let app = spawn_app().await;
    for (body, pointer) in [
        (
            r#"{"start":{"x":0},"goal":{"x":0},"obstacles":[{"x":3,"y":0,"radius":1,"danger":0.5},{"x":1e999,"y":0,"radius":1,"danger":0.5}]}"#,
            "/obstacles/1/x",
        ),
        (
            r#"{"start":{"x":0},"goal":{"x":0},"obstacles":[{"x":3,"y":0,"radius":-1e400,"danger":0.5}]}"#,
            "/obstacles/0/radius",
        ),
    ] {
        let p = assert_problem(
            app.post_raw("/v1/plan", body, Some("application/json"))
                .await,
            422,
        )
        .await;
        assert!(pointers(&p).contains(&pointer.to_string()), "{body}: {p}");
        assert!(p.to_string().contains("finite"), "{p}");
    }
    let p = assert_problem(
        app.post_raw(
            "/v1/plan",
            r#"{"start":{"x":0},"goal":{"x":0},"obstacles":[{"x":NaN,"y":0,"radius":1,"danger":0.5}]}"#,
            Some("application/json"),
        )
        .await,
        400,
    )
    .await;
    assert_eq!(p["type"], "/problems/malformed-json", "{p}");
    app.stop().await;
}

#[tokio::test]
async fn entries_that_are_not_objects_and_a_list_that_is_not_a_list_are_a_422() {
    let app = spawn_app().await;
    let good = o(3.0, 0.0, 1.0, 0.5);
    for (list, want) in [
        (json!([good, 1.5]), "/obstacles/1"),
        (json!([good, good, [3.0, 0.0, 1.0, 0.5]]), "/obstacles/2"),
        (json!([null]), "/obstacles/0"),
        (json!(["wall"]), "/obstacles/0"),
        (json!([good, true]), "/obstacles/1"),
        (json!([[]]), "/obstacles/0"),
        (good.clone(), "/obstacles"),
        (json!(3), "/obstacles"),
        (json!("[]"), "/obstacles"),
    ] {
        let ps = refused_everywhere(&app, json!({"obstacles": list}), want).await;
        for p in ps {
            let m = p.to_string();
            assert!(
                m.contains("JSON object") || m.contains("array"),
                "{list}: the message names the expected shape: {p}"
            );
        }
    }
    // The one-element form takes an object only, not a list.
    refused_everywhere(&app, json!({"obstacle": [good]}), "/obstacle").await;
    app.stop().await;
}

#[tokio::test]
async fn a_start_or_goal_inside_a_listed_obstacle_names_the_end_and_the_obstacle() {
    let app = spawn_app().await;
    let far = o(4.0, 0.0, 0.5, 0.5);
    // Start inside the third obstacle.
    let scene = json!({"obstacles": [far, far, o(0.0, -11.5, 1.0, 0.5)]});
    for p in refused_everywhere(&app, scene, "/start").await {
        let pointer = pointers(&p)
            .into_iter()
            .find(|g| g.ends_with("/start"))
            .unwrap();
        let m = message(&p, &pointer);
        assert!(m.contains("/obstacles/2"), "{m}");
        assert!(
            !m.contains("/obstacles/0") && !m.contains("/obstacles/1"),
            "{m}"
        );
    }
    // Goal inside the second one; the danger does not matter.
    let scene = json!({"obstacles": [far, o(0.3, 9.0, 1.5, 0.0)]});
    for p in refused_everywhere(&app, scene, "/goal").await {
        let pointer = pointers(&p)
            .into_iter()
            .find(|g| g.ends_with("/goal"))
            .unwrap();
        assert!(message(&p, &pointer).contains("/obstacles/1"), "{p}");
    }
    // Both ends, each inside its own obstacle: both named.
    let p = refused(
        &app,
        "/v1/plan",
        &json!({"start": {"x": 0.0}, "goal": {"x": 0.0},
                "obstacles": [o(0.0, 9.5, 1.0, 0.5), far, o(0.0, -11.0, 1.5, 0.5)]}),
    )
    .await;
    assert!(message(&p, "/start").contains("/obstacles/2"), "{p}");
    assert!(message(&p, "/goal").contains("/obstacles/0"), "{p}");
    // The one-element form names /obstacle, without an index.
    let scene = json!({"obstacle": o(0.0, -11.5, 1.0, 0.5)});
    for p in refused_everywhere(&app, scene, "/start").await {
        let pointer = pointers(&p)
            .into_iter()
            .find(|g| g.ends_with("/start"))
            .unwrap();
        let m = message(&p, &pointer);
        assert!(m.contains("/obstacle ") && !m.contains("/obstacles"), "{m}");
    }
    // On the circle is not inside.
    let edge = json!({"start": {"x": 0.0}, "goal": {"x": 0.0}, "planner": "optimizer",
                      "obstacles": [far, o(1.0, -12.0, 1.0, 0.5)]});
    ok_json(&app, "/v1/plan", &edge).await;
    app.stop().await;
}

/// Every number of `a` within 1e-9 (relative) of `b`'s, everything else equal.
fn assert_close(a: &Value, b: &Value) {
    match (a, b) {
        (Value::Number(x), Value::Number(y)) => {
            let (x, y) = (x.as_f64().unwrap(), y.as_f64().unwrap());
            assert!((x - y).abs() <= 1e-9 * y.abs().max(1.0), "{x} vs {y}");
        }
        (Value::Array(x), Value::Array(y)) => {
            assert_eq!(x.len(), y.len());
            x.iter().zip(y).for_each(|(x, y)| assert_close(x, y));
        }
        (Value::Object(x), Value::Object(y)) => {
            assert_eq!(x.len(), y.len(), "{a} vs {b}");
            for (k, v) in x {
                assert_close(v, &y[k]);
            }
        }
        _ => assert_eq!(a, b),
    }
}
