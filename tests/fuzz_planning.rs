//! Property tests of the planning core on arbitrary valid queries: the
//! optimiser, the SFM baseline and the scoring never panic, and their answers
//! are finite and well-formed (12 points from start to goal, in the corridor).

use pedplan::api::{
    EvaluateQuery, EvaluateRequest, PlanQuery, PlanRequest, PlannerKind, from_json_slice,
};
use pedplan::plan::{plan_one, sfm_result};
use pedplan::reward::evaluate;
use proptest::prelude::*;
use serde_json::json;

/// Valid obstacles over the whole of their ranges.
fn valid_obstacle() -> impl Strategy<Value = serde_json::Value> {
    (-5.0f64..=5.0, -12.0f64..=10.0, 0.5f64..=2.0, 0.0f64..=1.0)
        .prop_map(|(x, y, r, d)| json!({"x": x, "y": y, "radius": r, "danger": d}))
}

/// A scene's obstacles in either form: a list of 0–8, or the one-element
/// `obstacle`, or nothing at all.
fn valid_obstacles() -> impl Strategy<Value = serde_json::Value> {
    prop_oneof![
        3 => prop::collection::vec(valid_obstacle(), 0..=8).prop_map(|l| json!({"obstacles": l})),
        1 => valid_obstacle().prop_map(|o| json!({"obstacle": o})),
        1 => Just(json!({})),
    ]
}

/// Valid scenes and personalities over the whole of their ranges.
fn valid_request() -> impl Strategy<Value = serde_json::Value> {
    (
        -5.0f64..=5.0,
        -5.0f64..=5.0,
        valid_obstacles(),
        prop_oneof![
            Just("default"),
            Just("law_abiding"),
            Just("cautious"),
            Just("hurried"),
            Just("keep_right")
        ],
        prop::option::of(0.0f64..1e3),
        prop::option::of(-1e3f64..1e3),
        any::<bool>(),
    )
        .prop_map(|(sx, gx, obstacles, preset, w, bias, right)| {
            let mut p =
                json!({"preset": preset, "walking_side": if right { "right" } else { "left" }});
            if let Some(w) = w {
                p["weights"] = json!({"obstacle": w, "boundary": w / 10.0});
            }
            if let Some(b) = bias {
                p["bias"] = json!(b);
            }
            let mut q = json!({"start": {"x": sx}, "goal": {"x": gx},
                               "personality": p, "planner": "optimizer", "sfm": true});
            for (k, v) in obstacles.as_object().unwrap() {
                q[k] = v.clone();
            }
            q
        })
}

/// How many obstacles the request lists.
fn listed(v: &serde_json::Value) -> usize {
    match (&v["obstacle"], &v["obstacles"]) {
        (serde_json::Value::Object(_), _) => 1,
        (_, serde_json::Value::Array(l)) => l.len(),
        _ => 0,
    }
}

fn query(v: &serde_json::Value) -> Option<PlanQuery> {
    let r: PlanRequest = from_json_slice(&serde_json::to_vec(v).unwrap()).expect("well-typed");
    // Start or goal inside an obstacle is a validation error, not a plan.
    PlanQuery::try_from(&r).ok()
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, ..ProptestConfig::default() })]

    #[test]
    fn the_optimizer_and_the_sfm_answer_every_valid_query(v in valid_request()) {
        let Some(q) = query(&v) else { return Ok(()) };
        prop_assert_eq!(q.planner, PlannerKind::Optimizer);
        let r = plan_one(&q, None).expect("the optimiser plans without a policy");
        prop_assert_eq!(r.path.len(), 12);
        prop_assert_eq!(r.path[0].x, q.scene.start().x);
        prop_assert_eq!(r.path[11].x, q.scene.goal().x);
        prop_assert!(r.path.iter().all(|p| p.x.abs() <= 5.0 && p.x.is_finite()));
        prop_assert!(r.reward.total.is_finite());
        let n = listed(&v);
        prop_assert_eq!(q.scene.obstacles().len(), n);
        prop_assert_eq!(r.metrics.obstacle_clearances_m.len(), n);
        prop_assert!(r.metrics.obstacle_clearances_m.iter().all(|c| c.is_finite()));
        prop_assert_eq!(r.metrics.min_clearance_m.is_none(), n == 0);
        let sfm = r.sfm.expect("sfm was asked for");
        prop_assert_eq!(sfm.metrics.obstacle_clearances_m.len(), n);
        prop_assert_eq!(sfm.path.len(), 12);
        prop_assert!(sfm.reward.total.is_finite());
        prop_assert!(sfm.trajectory.iter().all(|p| p.x.is_finite() && p.y.is_finite()));
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, ..ProptestConfig::default() })]

    #[test]
    fn any_path_in_the_corridor_is_scored_finitely(
        v in valid_request(),
        xs in prop::collection::vec(-5.0f64..=5.0, 10),
    ) {
        let Some(q) = query(&v) else { return Ok(()) };
        let mut path = vec![json!({"x": q.scene.start().x, "y": -12.0})];
        path.extend(xs.iter().enumerate().map(|(k, x)| json!({"x": x, "y": -10.0 + 2.0 * k as f64})));
        path.push(json!({"x": q.scene.goal().x, "y": 10.0}));
        let mut body = v.clone();
        body.as_object_mut().unwrap().remove("planner");
        body.as_object_mut().unwrap().remove("sfm");
        body["path"] = json!(path);
        let r: EvaluateRequest = from_json_slice(&serde_json::to_vec(&body).unwrap()).unwrap();
        let e = EvaluateQuery::try_from(&r).expect("a path on the node lines in the corridor is valid");
        let eval = evaluate(&e.scene, &e.personality, &e.path);
        prop_assert!(eval.reward.total.is_finite());
        prop_assert_eq!(eval.metrics.obstacle_clearances_m.len(), listed(&v));
        // Each clearance is at least -r (a sample at the centre).
        for (c, o) in eval.metrics.obstacle_clearances_m.iter().zip(e.scene.obstacles()) {
            prop_assert!(*c >= -o.radius_m - 1e-12 && c.is_finite());
        }
        prop_assert!(eval.metrics.length_m >= 22.0 - 1e-9);
    }

    #[test]
    fn the_sfm_reaches_a_finite_end_on_every_valid_scene(v in valid_request()) {
        let Some(q) = query(&v) else { return Ok(()) };
        let s = sfm_result(&q.scene, &q.personality, None);
        prop_assert!(!s.trajectory.is_empty());
        prop_assert_eq!(s.metrics.obstacle_clearances_m.len(), listed(&v));
        prop_assert!(s.path.iter().all(|p| p.x.is_finite()));
    }
}
