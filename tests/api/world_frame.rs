//! docs/model.md §10 over HTTP: queries in a world frame, times along every path, the
//! personality's walking speed, and the 422s of bad frames and off-line points.

use serde_json::{Value, json};

use common::{TestApp, assert_problem, pointers, spawn_app};

/// The corridor placed at 30° with the centre of its start line at (100, 50).
const ORIGIN: (f64, f64) = (100.0, 50.0);
const HEADING_DEG: f64 = 30.0;

fn frame() -> Value {
    json!({"origin": {"x": ORIGIN.0, "y": ORIGIN.1}, "heading_deg": HEADING_DEG})
}

/// A corridor point in the world of [`frame`].
fn world(x: f64, y: f64) -> (f64, f64) {
    let (s, c) = HEADING_DEG.to_radians().sin_cos();
    let along = y + 12.0;
    (ORIGIN.0 + x * s + along * c, ORIGIN.1 - x * c + along * s)
}

fn wp(x: f64, y: f64) -> Value {
    let (wx, wy) = world(x, y);
    json!({"x": wx, "y": wy})
}

/// The scene of the README in the corridor frame, and the same in the world.
fn corridor_query(planner: &str) -> Value {
    json!({
        "start": {"x": -1.0}, "goal": {"x": -2.0},
        "obstacles": [{"x": -1.2, "y": 0.0, "radius": 1.0, "danger": 0.8},
                      {"x": 2.5, "y": -6.0, "radius": 0.7, "danger": 0.3}],
        "planner": planner, "sfm": true
    })
}

fn world_query(planner: &str) -> Value {
    json!({
        "frame": frame(),
        "start": wp(-1.0, -12.0), "goal": wp(-2.0, 10.0),
        "obstacles": [{"x": world(-1.2, 0.0).0, "y": world(-1.2, 0.0).1, "radius": 1.0, "danger": 0.8},
                      {"x": world(2.5, -6.0).0, "y": world(2.5, -6.0).1, "radius": 0.7, "danger": 0.3}],
        "planner": planner, "sfm": true
    })
}

async fn ok(app: &TestApp, path: &str, body: &Value) -> Value {
    let r = app.post_json(path, body).await;
    assert_eq!(r.status(), 200, "{body}");
    r.json().await.unwrap()
}

/// Every point of `got` is the world image of the point of `want` (1e-9 m
/// relative), with the same time.
fn assert_mapped(got: &Value, want: &Value, what: &str) {
    let (g, w) = (got.as_array().unwrap(), want.as_array().unwrap());
    assert_eq!(g.len(), w.len(), "{what}");
    for (i, (g, w)) in g.iter().zip(w).enumerate() {
        let (wx, wy) = world(w["x"].as_f64().unwrap(), w["y"].as_f64().unwrap());
        let (gx, gy) = (g["x"].as_f64().unwrap(), g["y"].as_f64().unwrap());
        let tol = 1e-9 * wx.abs().max(wy.abs()).max(1.0);
        assert!(
            (gx - wx).abs() <= tol && (gy - wy).abs() <= tol,
            "{what} point {i}: got ({gx}, {gy}), want ({wx}, {wy})"
        );
        let (gt, wt) = (g["t"].as_f64().unwrap(), w["t"].as_f64().unwrap());
        assert!((gt - wt).abs() <= 1e-9 * wt.max(1.0), "{what} t {i}");
    }
}

#[tokio::test]
async fn a_plan_in_a_world_frame_is_the_corridor_plan_mapped_into_the_world() {
    let app = spawn_app().await;
    for planner in ["policy", "optimizer"] {
        let c = ok(&app, "/v1/plan", &corridor_query(planner)).await;
        let w = ok(&app, "/v1/plan", &world_query(planner)).await;
        assert_mapped(&w["path"], &c["path"], planner);
        assert_mapped(&w["sfm"]["path"], &c["sfm"]["path"], "sfm path");
        assert_mapped(
            &w["sfm"]["trajectory"],
            &c["sfm"]["trajectory"],
            "sfm trajectory",
        );
        assert_eq!(
            w["reward"], c["reward"],
            "{planner}: rewards are frame-free"
        );
        assert_eq!(
            w["metrics"], c["metrics"],
            "{planner}: metrics are frame-free"
        );
    }
    // A batch mixes frames query by query.
    let b = ok(
        &app,
        "/v1/plan/batch",
        &json!({"queries": [corridor_query("policy"), world_query("policy")]}),
    )
    .await;
    assert_mapped(&b["results"][1]["path"], &b["results"][0]["path"], "batch");
    app.stop().await;
}

#[tokio::test]
async fn every_path_point_carries_the_time_the_walker_reaches_it_at_its_speed() {
    let app = spawn_app().await;
    let times = |v: &Value| -> Vec<f64> {
        v.as_array()
            .unwrap()
            .iter()
            .map(|p| p["t"].as_f64().unwrap())
            .collect()
    };
    let mut q = corridor_query("policy");
    let d = ok(&app, "/v1/plan", &q).await;
    let pts = d["path"].as_array().unwrap();
    let mut t = 0.0;
    for (i, p) in pts.iter().enumerate() {
        if i > 0 {
            let (a, b) = (&pts[i - 1], p);
            let len = ((b["x"].as_f64().unwrap() - a["x"].as_f64().unwrap()).powi(2)
                + (b["y"].as_f64().unwrap() - a["y"].as_f64().unwrap()).powi(2))
            .sqrt();
            t += len / 1.34;
        }
        assert!((p["t"].as_f64().unwrap() - t).abs() < 1e-9, "point {i}");
    }
    let length = d["metrics"]["length_m"].as_f64().unwrap();
    assert!((times(&d["path"])[11] - length / 1.34).abs() < 1e-9);

    // A preset's own speed, and an override.
    q["personality"] = json!({"preset": "hurried"});
    let h = ok(&app, "/v1/plan", &q).await;
    let h_len = h["metrics"]["length_m"].as_f64().unwrap();
    assert!((times(&h["path"])[11] - h_len / 1.6).abs() < 1e-9);
    q["personality"] = json!({"preset": "hurried", "speed_mps": 2.0});
    let f = ok(&app, "/v1/plan", &q).await;
    assert!((times(&f["path"])[11] - h_len / 2.0).abs() < 1e-9);

    // The SFM's 12-point path: 0 at the start, rising, the walk's end at the goal.
    let sfm = times(&d["sfm"]["path"]);
    assert_eq!(sfm[0], 0.0);
    assert!(sfm.windows(2).all(|w| w[0] < w[1]), "{sfm:?}");
    let traj = d["sfm"]["trajectory"].as_array().unwrap();
    assert_eq!(sfm[11], traj.last().unwrap()["t"].as_f64().unwrap());
    // The SFM keeps its own v0: the personality's speed does not change it.
    assert_eq!(f["sfm"]["path"], h["sfm"]["path"]);
    app.stop().await;
}

#[tokio::test]
async fn a_plans_path_posted_back_as_it_came_scores_the_same_and_gets_its_times_again() {
    let app = spawn_app().await;
    for (plan_q, frame) in [
        (corridor_query("optimizer"), None),
        (world_query("optimizer"), Some(frame())),
    ] {
        let plan = ok(&app, "/v1/plan", &plan_q).await;
        let mut eval_q = json!({
            "start": plan_q["start"], "goal": plan_q["goal"],
            "obstacles": plan_q["obstacles"],
            "path": plan["path"],
        });
        if let Some(f) = frame {
            eval_q["frame"] = f;
        }
        let e = ok(&app, "/v1/evaluate", &eval_q).await;
        let (et, pt) = (
            e["reward"]["total"].as_f64().unwrap(),
            plan["reward"]["total"].as_f64().unwrap(),
        );
        assert!((et - pt).abs() < 1e-9 * pt.abs().max(1.0), "{et} vs {pt}");
        let (ep, pp) = (
            e["path"].as_array().unwrap(),
            plan["path"].as_array().unwrap(),
        );
        for (a, b) in ep.iter().zip(pp) {
            for k in ["x", "y", "t"] {
                let (a, b) = (a[k].as_f64().unwrap(), b[k].as_f64().unwrap());
                assert!((a - b).abs() <= 1e-8 * a.abs().max(1.0), "{k}: {a} vs {b}");
            }
        }
    }
    app.stop().await;
}

#[tokio::test]
async fn personalities_show_each_presets_walking_speed_beside_its_bias() {
    let app = spawn_app().await;
    let p: Value = app.get("/v1/personalities").await.json().await.unwrap();
    let speed = |name: &str| {
        p["presets"]
            .as_array()
            .unwrap()
            .iter()
            .find(|x| x["name"] == name)
            .unwrap()["speed_mps"]
            .as_f64()
            .unwrap()
    };
    assert_eq!(speed("default"), 1.34);
    assert!(speed("hurried") > 1.34 && speed("cautious") < 1.34);
    app.stop().await;
}

#[tokio::test]
async fn a_point_within_a_millimetre_of_its_line_is_put_on_it_and_farther_is_refused() {
    let app = spawn_app().await;
    // 0.4 mm short of the start line: put on it.
    let mut q = world_query("policy");
    q["start"] = wp(-1.0, -12.0004);
    let d = ok(&app, "/v1/plan", &q).await;
    let c = ok(&app, "/v1/plan", &corridor_query("policy")).await;
    assert_mapped(&d["path"], &c["path"], "snapped start");
    // 2 cm short: refused, saying how far.
    q["start"] = wp(-1.0, -12.02);
    let p = assert_problem(app.post_json("/v1/plan", &q).await, 422).await;
    assert_eq!(pointers(&p), ["/start"], "{p}");
    let msg = p["errors"][0]["message"].as_str().unwrap();
    assert!(msg.contains("0.020000 m short of the start line"), "{msg}");
    app.stop().await;
}

#[tokio::test]
async fn bad_frames_and_points_are_422s_naming_the_field() {
    let app = spawn_app().await;
    let base = world_query("policy");
    let with = |patch: &dyn Fn(&mut Value)| {
        let mut q = base.clone();
        patch(&mut q);
        q
    };
    let cases: Vec<(Value, &str)> = vec![
        (
            with(&|q| q["frame"] = json!({"origin": {"x": 1, "y": 2}})),
            "/frame/heading_deg",
        ),
        (
            with(&|q| q["frame"]["heading_deg"] = json!(400)),
            "/frame/heading_deg",
        ),
        (
            with(&|q| q["frame"]["heading_deg"] = json!(-360.5)),
            "/frame/heading_deg",
        ),
        (
            with(&|q| q["frame"]["heading_deg"] = json!(null)),
            "/frame/heading_deg",
        ),
        (
            with(&|q| q["frame"]["origin"]["x"] = json!("NaN")),
            "/frame/origin/x",
        ),
        (
            with(&|q| q["frame"]["origin"]["y"] = json!(2e7)),
            "/frame/origin/y",
        ),
        (
            with(&|q| q["frame"]["origin"] = json!({"x": 1})),
            "/frame/origin/y",
        ),
        (with(&|q| q["frame"]["up"] = json!(1)), "/frame/up"),
        (
            with(&|q| {
                let x = q["goal"]["x"].clone();
                q["goal"] = json!({ "x": x });
            }),
            "/goal/y",
        ),
        (with(&|q| q["goal"] = wp(-2.0, 10.5)), "/goal"),
        (with(&|q| q["start"] = wp(-5.5, -12.0)), "/start"),
        (
            with(&|q| {
                q["obstacles"][1] = {
                    let (x, y) = world(0.0, 11.0);
                    json!({"x": x, "y": y, "radius": 1.0, "danger": 0.5})
                }
            }),
            "/obstacles/1",
        ),
        (
            with(&|q| q["personality"] = json!({"speed_mps": 0})),
            "/personality/speed_mps",
        ),
        (
            with(&|q| q["personality"] = json!({"speed_mps": 3.5})),
            "/personality/speed_mps",
        ),
        // Just above zero every time would be infinite (found by schemathesis).
        (
            with(&|q| q["personality"] = json!({"speed_mps": 5e-324})),
            "/personality/speed_mps",
        ),
        (
            with(&|q| q["personality"] = json!({"speed_mps": 0.009})),
            "/personality/speed_mps",
        ),
    ];
    for (body, pointer) in cases {
        let p = assert_problem(app.post_json("/v1/plan", &body).await, 422).await;
        assert!(
            pointers(&p).iter().any(|x| x == pointer),
            "{body} should name {pointer}: {p}"
        );
    }
    // An obstacle mapped outside the corridor is named with the corridor value.
    let p = assert_problem(
        app.post_json("/v1/plan", &with(&|q| q["start"] = wp(-5.5, -12.0)))
            .await,
        422,
    )
    .await;
    let msg = p["errors"][0]["message"].as_str().unwrap();
    assert!(
        msg.contains("corridor frame") && msg.contains("-5.5"),
        "{msg}"
    );

    // An evaluated path point off its node line, and a bad frame in a batch.
    let mut e = json!({"frame": frame(), "start": wp(-1.0, -12.0), "goal": wp(-2.0, 10.0)});
    e["path"] = (0..12)
        .map(|k| {
            let y = if k == 11 {
                10.0
            } else {
                -12.0 + 2.0 * k as f64
            };
            let x = if k == 0 {
                -1.0
            } else if k == 11 {
                -2.0
            } else {
                -1.5
            };
            wp(x, if k == 3 { y + 0.5 } else { y })
        })
        .collect();
    let p = assert_problem(app.post_json("/v1/evaluate", &e).await, 422).await;
    assert_eq!(pointers(&p), ["/path/3"], "{p}");
    let b = json!({"queries": [world_query("policy"), with(&|q| q["frame"]["heading_deg"] = json!(1e3))]});
    let p = assert_problem(app.post_json("/v1/plan/batch", &b).await, 422).await;
    assert_eq!(pointers(&p), ["/queries/1/frame/heading_deg"], "{p}");
    app.stop().await;
}
