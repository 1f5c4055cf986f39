//! Moving obstacles and the departure time over HTTP: validation of every new
//! field, clock times, the world frame's rotation of velocities, and the
//! policy's refusal when its model does not read motion.

use serde_json::{Value, json};

use common::{assert_problem, pointers, spawn_app};

/// A cyclist crossing y = 0 from the right at 4 m/s whose centre is on the
/// straight line x = -1.5 when a 1.34 m/s walker leaving at `depart` gets to
/// y = 0 (12 m along).
fn cyclist(depart: f64) -> Value {
    let meet = depart + 12.0 / 1.34;
    json!({"x": -1.5 + 4.0 * meet, "y": 0.0, "radius": 1.0, "danger": 0.9,
           "velocity": {"x": -4.0, "y": 0.0}})
}

#[tokio::test]
async fn every_bad_motion_field_is_a_422_naming_it() {
    let app = spawn_app().await;
    let fast = json!({"start": {"x": -1.0}, "goal": {"x": -2.0}, "planner": "optimizer", "obstacles": [
        {"x": 3.0, "y": 0.0, "radius": 1.0, "danger": 0.5},
        {"x": 3.0, "y": 4.0, "radius": 1.0, "danger": 0.5},
        {"x": 50.0, "y": 0.0, "radius": 1.0, "danger": 0.5, "velocity": {"x": -12.0, "y": 10.0}}]});
    let p = assert_problem(app.post_json("/v1/plan", &fast).await, 422).await;
    assert_eq!(pointers(&p), ["/obstacles/2/velocity"]);
    assert!(p["detail"].as_str().unwrap().contains("15 m/s"), "{p}");

    let no_y = json!({"start": {"x": -1.0}, "goal": {"x": -2.0},
                      "obstacle": {"x": 50.0, "y": 0.0, "radius": 1.0, "danger": 0.5, "velocity": {"x": -2.0}}});
    let p = assert_problem(app.post_json("/v1/plan", &no_y).await, 422).await;
    assert!(pointers(&p)[0].starts_with("/obstacle/velocity"), "{p}");
    assert!(p["detail"].as_str().unwrap().contains('y'), "{p}");

    for depart in [-1.0, 86_400.5] {
        let late = json!({"start": {"x": -1.0}, "goal": {"x": -2.0}, "depart_s": depart});
        let p = assert_problem(app.post_json("/v1/plan", &late).await, 422).await;
        assert_eq!(pointers(&p), ["/depart_s"], "{p}");
    }
    // A moving centre may lie far away, but not beyond 100 km; a still one
    // keeps the corridor's bounds.
    let far = json!({"start": {"x": -1.0}, "goal": {"x": -2.0}, "planner": "optimizer",
                     "obstacle": {"x": 200_000.0, "y": 0.0, "radius": 1.0, "danger": 0.5, "velocity": {"x": -2.0, "y": 0.0}}});
    let p = assert_problem(app.post_json("/v1/plan", &far).await, 422).await;
    assert_eq!(pointers(&p), ["/obstacle/x"]);
    let still = json!({"start": {"x": -1.0}, "goal": {"x": -2.0},
                       "obstacle": {"x": 6.0, "y": 0.0, "radius": 1.0, "danger": 0.5, "velocity": {"x": 0.0, "y": 0.0}}});
    let p = assert_problem(app.post_json("/v1/plan", &still).await, 422).await;
    assert_eq!(pointers(&p), ["/obstacle/x"]);
    let ok = json!({"start": {"x": -1.0}, "goal": {"x": -2.0}, "planner": "optimizer",
                    "obstacle": {"x": 90_000.0, "y": 0.0, "radius": 1.0, "danger": 0.5, "velocity": {"x": -2.0, "y": 0.0}}});
    assert_eq!(app.post_json("/v1/plan", &ok).await.status(), 200);
    app.stop().await;
}

#[tokio::test]
async fn the_start_is_checked_where_obstacles_are_at_the_departure_the_goal_against_still_ones() {
    let app = spawn_app().await;
    // At clock 10 the obstacle's centre is on the start (x = -1, y = -12).
    let on_start = json!({"x": -1.0 - 20.0, "y": -12.0, "radius": 1.0, "danger": 0.5, "velocity": {"x": 2.0, "y": 0.0}});
    let body = json!({"start": {"x": -1.0}, "goal": {"x": -2.0}, "depart_s": 10.0, "planner": "optimizer",
                      "obstacles": [{"x": 4.0, "y": 0.0, "radius": 0.5, "danger": 0.2}, on_start]});
    let p = assert_problem(app.post_json("/v1/plan", &body).await, 422).await;
    assert_eq!(pointers(&p), ["/start"]);
    assert!(
        p["detail"].as_str().unwrap().contains("/obstacles/1"),
        "{p}"
    );
    // Leaving at clock 0 the same obstacle is 20 m away.
    let mut early = body.clone();
    early["depart_s"] = json!(0.0);
    assert_eq!(app.post_json("/v1/plan", &early).await.status(), 200);
    // The goal inside a moving obstacle's clock-0 position is valid.
    let on_goal = json!({"start": {"x": -1.0}, "goal": {"x": -2.0}, "planner": "optimizer",
                         "obstacle": {"x": -2.0, "y": 10.0, "radius": 1.0, "danger": 0.5, "velocity": {"x": 3.0, "y": 0.0}}});
    assert_eq!(app.post_json("/v1/plan", &on_goal).await.status(), 200);
    app.stop().await;
}

#[tokio::test]
async fn times_are_clock_times_from_the_departure_and_zero_velocity_is_a_still_obstacle() {
    let app = spawn_app().await;
    let base = json!({"start": {"x": -1.0}, "goal": {"x": -2.0}, "planner": "optimizer", "sfm": true,
                      "obstacle": {"x": -1.2, "y": 0.0, "radius": 1.0, "danger": 0.8}});
    let a: Value = app.post_json("/v1/plan", &base).await.json().await.unwrap();
    let mut later = base.clone();
    later["depart_s"] = json!(3_600.0);
    later["obstacle"]["velocity"] = json!({"x": 0.0, "y": 0.0});
    let b: Value = app
        .post_json("/v1/plan", &later)
        .await
        .json()
        .await
        .unwrap();
    assert_eq!(a["reward"], b["reward"]);
    assert_eq!(a["metrics"], b["metrics"]);
    for k in 0..12 {
        let (ta, tb) = (
            a["path"][k]["t"].as_f64().unwrap(),
            b["path"][k]["t"].as_f64().unwrap(),
        );
        assert!((tb - (ta + 3_600.0)).abs() < 1e-9, "node {k}: {ta} vs {tb}");
        assert_eq!(a["path"][k]["x"], b["path"][k]["x"]);
    }
    assert_eq!(b["path"][0]["t"], 3_600.0);
    assert_eq!(b["sfm"]["path"][0]["t"], 3_600.0);
    app.stop().await;
}

#[tokio::test]
async fn a_moving_obstacle_is_scored_where_it_is_when_the_walker_gets_there() {
    let app = spawn_app().await;
    // The straight path, evaluated: the cyclist crosses it exactly when the
    // walker is there, so the path enters it; leaving 5 s later, it does not.
    let straight: Vec<Value> = (0..12)
        .map(|k| json!({"x": -1.0 - k as f64 / 11.0, "y": -12.0 + 2.0 * k as f64}))
        .collect();
    let score = |depart: f64| {
        json!({"start": {"x": -1.0}, "goal": {"x": -2.0}, "obstacle": cyclist(0.0),
               "depart_s": depart, "path": straight.clone()})
    };
    let now: Value = app
        .post_json("/v1/evaluate", &score(0.0))
        .await
        .json()
        .await
        .unwrap();
    let late: Value = app
        .post_json("/v1/evaluate", &score(5.0))
        .await
        .json()
        .await
        .unwrap();
    assert!(
        now["metrics"]["min_clearance_m"].as_f64().unwrap() < -0.5,
        "{now}"
    );
    assert!(
        late["metrics"]["min_clearance_m"].as_f64().unwrap() > 5.0,
        "{late}"
    );
    // The optimiser goes around it in space and time.
    let plan = json!({"start": {"x": -1.0}, "goal": {"x": -2.0}, "planner": "optimizer", "obstacle": cyclist(0.0)});
    let r: Value = app.post_json("/v1/plan", &plan).await.json().await.unwrap();
    assert!(
        r["metrics"]["min_clearance_m"].as_f64().unwrap() >= 0.0,
        "{r}"
    );
    assert!(r["reward"]["total"].as_f64().unwrap() > now["reward"]["total"].as_f64().unwrap());
    app.stop().await;
}

#[tokio::test]
async fn with_a_frame_velocities_turn_with_the_corridor() {
    let app = spawn_app().await;
    // The corridor at heading 90 from (0, -12): world = corridor; at
    // heading 180 the corridor's +x (right) is the world's +y and its +y
    // (forward) the world's -x.
    let corridor = json!({"start": {"x": -1.0}, "goal": {"x": -2.0}, "planner": "optimizer", "obstacle": cyclist(0.0)});
    let c = cyclist(0.0);
    let (cx, cy) = (c["x"].as_f64().unwrap(), c["y"].as_f64().unwrap());
    let world = json!({"frame": {"origin": {"x": 0.0, "y": 0.0}, "heading_deg": 180.0},
        "start": {"x": 0.0, "y": -1.0}, "goal": {"x": -22.0, "y": -2.0}, "planner": "optimizer",
        "obstacle": {"x": -(cy + 12.0), "y": cx, "radius": 1.0, "danger": 0.9,
                     "velocity": {"x": 0.0, "y": -4.0}}});
    let a: Value = app
        .post_json("/v1/plan", &corridor)
        .await
        .json()
        .await
        .unwrap();
    let b: Value = app
        .post_json("/v1/plan", &world)
        .await
        .json()
        .await
        .unwrap();
    let (ta, tb) = (
        a["reward"]["total"].as_f64().unwrap(),
        b["reward"]["total"].as_f64().unwrap(),
    );
    assert!((ta - tb).abs() < 1e-9, "{ta} vs {tb}");
    app.stop().await;
}

#[tokio::test]
async fn a_model_that_does_not_read_motion_refuses_a_moving_obstacle_in_the_way() {
    let app = spawn_app().await;
    let models: Value = app.get("/v1/models").await.json().await.unwrap();
    assert_eq!(models["models"][0]["card"]["moving_obstacles"], false);
    let one = json!({"start": {"x": -1.0}, "goal": {"x": -2.0}, "obstacle": cyclist(0.0)});
    let p = assert_problem(app.post_json("/v1/plan", &one).await, 422).await;
    assert_eq!(pointers(&p), ["/obstacle/velocity"]);
    assert!(
        p["detail"]
            .as_str()
            .unwrap()
            .contains("\"planner\": \"optimizer\""),
        "{p}"
    );
    let list = json!({"start": {"x": -1.0}, "goal": {"x": -2.0},
                      "obstacles": [{"x": 3.0, "y": 5.0, "radius": 1.0, "danger": 0.5}, cyclist(0.0)]});
    let p = assert_problem(app.post_json("/v1/plan", &list).await, 422).await;
    assert_eq!(pointers(&p), ["/obstacles/1/velocity"]);
    let batch = json!({"queries": [{"start": {"x": 0.0}, "goal": {"x": 0.0}}, list]});
    let p = assert_problem(app.post_json("/v1/plan/batch", &batch).await, 422).await;
    assert_eq!(pointers(&p), ["/queries/1/obstacles/1/velocity"]);
    // A moving obstacle that cannot reach the corridor while the walker is
    // in it does not count: the policy answers, with the path it plans
    // without that obstacle.
    let gone = json!({"x": 5_000.0, "y": 0.0, "radius": 1.0, "danger": 0.9, "velocity": {"x": -4.0, "y": 0.0}});
    let with_gone = json!({"start": {"x": -1.0}, "goal": {"x": -2.0},
                           "obstacles": [{"x": -1.2, "y": 0.0, "radius": 1.0, "danger": 0.8}, gone]});
    let without = json!({"start": {"x": -1.0}, "goal": {"x": -2.0},
                         "obstacles": [{"x": -1.2, "y": 0.0, "radius": 1.0, "danger": 0.8}]});
    let a: Value = app
        .post_json("/v1/plan", &with_gone)
        .await
        .json()
        .await
        .unwrap();
    let b: Value = app
        .post_json("/v1/plan", &without)
        .await
        .json()
        .await
        .unwrap();
    assert_eq!(a["path"], b["path"], "{a}");
    // The optimiser plans the moving obstacle the policy refused.
    let mut opt = one.clone();
    opt["planner"] = json!("optimizer");
    assert_eq!(app.post_json("/v1/plan", &opt).await.status(), 200);
    app.stop().await;
}
