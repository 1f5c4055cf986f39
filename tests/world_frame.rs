//! docs/model.md §10's promise as a property: for a random pose of the corridor in the
//! world, planning in that frame gives the corridor-frame answer mapped into
//! the world (1e-9 m relative) — for the policy (a random-weights ONNX model
//! through ONNX Runtime), the optimiser and the SFM, with the same times,
//! rewards and metrics. Requests go through the API's parsing, as a client's
//! would.

use std::sync::OnceLock;

use pedplan::api::{PlanQuery, PlanRequest, PlanResponse, TimedPoint};
use pedplan::frame::{Frame, round_to_nm};
use pedplan::plan::plan_one;
use pedplan::policy::runtime::{PolicyRuntime, RuntimeConfig, resolve_ort_library};
use pedplan::policy::testing::write_random_model;
use proptest::prelude::*;
use serde_json::{Value, json};

fn runtime() -> &'static PolicyRuntime {
    static RT: OnceLock<(tempfile::TempDir, PolicyRuntime)> = OnceLock::new();
    &RT.get_or_init(|| {
        let dir = tempfile::tempdir().unwrap();
        write_random_model(dir.path(), "default", 7).unwrap();
        let rt = PolicyRuntime::load(&RuntimeConfig {
            models_dir: dir.path().to_path_buf(),
            ort_library: Some(resolve_ort_library(None).unwrap_or_else(|e| panic!("{e}"))),
            default_model: None,
            sessions: 1,
        })
        .unwrap();
        (dir, rt)
    })
    .1
}

/// A corridor scene (coordinates on the 1e-9 m grid the mapping rounds to).
#[derive(Debug, Clone)]
struct Case {
    start_x: f64,
    goal_x: f64,
    obstacles: Vec<(f64, f64, f64, f64)>,
    preset: &'static str,
    frame: (f64, f64, f64),
}

fn case_strategy() -> impl Strategy<Value = Case> {
    let nm = |r: std::ops::RangeInclusive<f64>| r.prop_map(round_to_nm);
    (
        nm(-5.0..=5.0),
        nm(-5.0..=5.0),
        proptest::collection::vec(
            (nm(-5.0..=5.0), nm(-9.0..=7.0), 0.5..=2.0f64, 0.0..=1.0f64),
            0..=3,
        ),
        prop::sample::select(vec!["default", "hurried", "cautious", "keep_right"]),
        (-1e5..=1e5f64, -1e5..=1e5f64, -360.0..=360.0f64),
    )
        .prop_map(|(start_x, goal_x, obstacles, preset, frame)| Case {
            start_x,
            goal_x,
            obstacles,
            preset,
            frame,
        })
        .prop_filter("ends clear of the obstacles", |c| {
            c.obstacles.iter().all(|&(x, y, r, _)| {
                (c.start_x - x).hypot(-12.0 - y) >= r && (c.goal_x - x).hypot(10.0 - y) >= r
            })
        })
}

fn request(c: &Case, planner: &str, frame: Option<&Frame>) -> PlanRequest {
    let map = |x: f64, y: f64| frame.map_or((x, y), |f| f.to_world(x, y));
    let point = |x: f64, y: f64| {
        let (x, y) = map(x, y);
        json!({"x": x, "y": y})
    };
    let obstacles: Vec<Value> = c
        .obstacles
        .iter()
        .map(|&(x, y, r, d)| {
            let (x, y) = map(x, y);
            json!({"x": x, "y": y, "radius": r, "danger": d})
        })
        .collect();
    let mut q = json!({
        "start": point(c.start_x, -12.0), "goal": point(c.goal_x, 10.0),
        "obstacles": obstacles, "personality": {"preset": c.preset},
        "planner": planner, "sfm": true,
    });
    if let Some(f) = frame {
        q["frame"] = json!({"origin": {"x": f.origin().0, "y": f.origin().1}, "heading_deg": f.heading_deg()});
    }
    serde_json::from_value(q).unwrap()
}

fn plan(r: &PlanRequest) -> PlanResponse {
    let q = PlanQuery::try_from(r).unwrap_or_else(|e| panic!("{e:?}"));
    plan_one(&q, Some(runtime())).unwrap()
}

fn assert_mapped(got: &[TimedPoint], want: &[TimedPoint], f: &Frame, what: &str) {
    assert_eq!(got.len(), want.len(), "{what}");
    for (i, (g, w)) in got.iter().zip(want).enumerate() {
        let (wx, wy) = f.to_world(w.x, w.y);
        let tol = 1e-9 * wx.abs().max(wy.abs()).max(1.0);
        assert!(
            (g.x - wx).abs() <= tol && (g.y - wy).abs() <= tol,
            "{what} point {i}: got ({}, {}), want ({wx}, {wy})",
            g.x,
            g.y
        );
        assert_eq!(g.t, w.t, "{what} time {i}");
    }
}

fn check(c: &Case, planner: &str) {
    let frame = Frame::new(c.frame.0, c.frame.1, c.frame.2).unwrap();
    let corridor = plan(&request(c, planner, None));
    let world = plan(&request(c, planner, Some(&frame)));
    assert_mapped(&world.path, &corridor.path, &frame, planner);
    let (ws, cs) = (world.sfm.unwrap(), corridor.sfm.unwrap());
    assert_mapped(&ws.path, &cs.path, &frame, "sfm path");
    assert_mapped(&ws.trajectory, &cs.trajectory, &frame, "sfm trajectory");
    assert_eq!(world.reward, corridor.reward);
    assert_eq!(world.metrics, corridor.metrics);
    assert_eq!(ws.reward, cs.reward);
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    #[test]
    fn a_policy_plan_in_a_frame_is_the_corridor_plan_mapped_into_the_world(c in case_strategy()) {
        check(&c, "policy");
    }
}

proptest! {
    // The optimiser takes tens of milliseconds a query in the test profile.
    #![proptest_config(ProptestConfig::with_cases(12))]

    #[test]
    fn an_optimizer_plan_in_a_frame_is_the_corridor_plan_mapped_into_the_world(c in case_strategy()) {
        check(&c, "optimizer");
    }
}
