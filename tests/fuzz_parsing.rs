//! Property tests of the request edge: arbitrary JSON (and arbitrary bytes)
//! through `from_json_slice` and the `TryFrom` parsers never panics, and every
//! error names a field with a JSON pointer.

use pedplan::api::{
    BatchRequest, EvaluateQuery, EvaluateRequest, PlanQuery, PlanRequest, from_json_slice,
    parse_batch,
};
use pedplan::error::{JsonError, ValidationError};
use proptest::prelude::*;
use serde_json::{Value, json};

/// Any JSON value, biased towards the shapes and numbers of the API.
fn any_json() -> impl Strategy<Value = Value> {
    let leaf = prop_oneof![
        Just(Value::Null),
        any::<bool>().prop_map(Value::from),
        (-20.0f64..20.0).prop_map(Value::from),
        any::<f64>()
            .prop_map(|x| serde_json::Number::from_f64(x).map_or(Value::Null, Value::Number)),
        any::<i64>().prop_map(Value::from),
        prop_oneof![
            Just("default"),
            Just("cautious"),
            Just("policy"),
            Just("optimizer"),
            Just("left"),
            Just("right"),
            Just("x"),
            Just("")
        ]
        .prop_map(Value::from),
        ".{0,8}".prop_map(Value::from),
    ];
    let keys = prop_oneof![
        Just("start"),
        Just("goal"),
        Just("obstacle"),
        Just("personality"),
        Just("planner"),
        Just("sfm"),
        Just("model"),
        Just("x"),
        Just("y"),
        Just("radius"),
        Just("danger"),
        Just("preset"),
        Just("weights"),
        Just("bias"),
        Just("walking_side"),
        Just("obstacles"),
        Just("path"),
        Just("queries"),
        Just("shortest_path"),
        Just("zzz")
    ];
    leaf.prop_recursive(4, 48, 8, move |inner| {
        prop_oneof![
            prop::collection::vec(inner.clone(), 0..13).prop_map(Value::Array),
            prop::collection::btree_map(keys.clone().prop_map(String::from), inner, 0..8)
                .prop_map(|m| Value::Object(m.into_iter().collect())),
        ]
    })
}

/// An obstacle entry with values around (and beyond) the valid ranges.
fn near_valid_obstacle() -> impl Strategy<Value = Value> {
    (-7.0f64..7.0, -14.0f64..12.0, 0.0f64..2.5, -0.5f64..1.5)
        .prop_map(|(x, y, r, d)| json!({"x": x, "y": y, "radius": r, "danger": d}))
}

/// Near-valid scenes in every form: no obstacles, the one-element form, a
/// list of 0–20 (the limit is 16), `null`, or both forms at once.
fn near_valid_obstacles() -> impl Strategy<Value = Value> {
    prop_oneof![
        Just(json!({})),
        near_valid_obstacle().prop_map(|o| json!({"obstacle": o})),
        prop::collection::vec(near_valid_obstacle(), 0..=20).prop_map(|l| json!({"obstacles": l})),
        Just(json!({"obstacles": null})),
        (
            near_valid_obstacle(),
            prop::collection::vec(near_valid_obstacle(), 0..4)
        )
            .prop_map(|(o, l)| json!({"obstacle": o, "obstacles": l})),
    ]
}

/// A plan request with every field present and values around (and beyond) the valid ranges.
fn near_valid_plan() -> impl Strategy<Value = Value> {
    (
        -6.0f64..6.0,
        -6.0f64..6.0,
        -7.0f64..7.0,
        -14.0f64..12.0,
        0.0f64..2.5,
        -0.5f64..1.5,
        prop_oneof![Just("default"), Just("hurried"), Just("nope")],
        -1.0f64..2.0,
        any::<bool>(),
        prop_oneof![Just("policy"), Just("optimizer"), Just("other")],
    )
        .prop_map(|(sx, gx, ox, oy, r, d, preset, w, sfm, planner)| {
            json!({"start": {"x": sx}, "goal": {"x": gx},
                   "obstacle": {"x": ox, "y": oy, "radius": r, "danger": d},
                   "personality": {"preset": preset, "weights": {"obstacle": w}},
                   "sfm": sfm, "planner": planner})
        })
}

fn assert_pointers(e: &ValidationError) {
    assert!(!e.errors.is_empty(), "an error lists at least one field");
    for f in &e.errors {
        assert!(
            f.pointer.starts_with('/'),
            "pointer {:?} is a JSON pointer",
            f.pointer
        );
        assert!(!f.message.is_empty(), "{} has a message", f.pointer);
    }
}

fn check_json_error(e: &JsonError) {
    match e {
        JsonError::Syntax(msg) => assert!(!msg.is_empty()),
        JsonError::Field(v) => assert_pointers(v),
    }
}

fn plan_roundtrip(bytes: &[u8]) {
    match from_json_slice::<PlanRequest>(bytes) {
        Ok(r) => {
            if let Err(e) = PlanQuery::try_from(&r) {
                assert_pointers(&e);
            }
        }
        Err(e) => check_json_error(&e),
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 512, ..ProptestConfig::default() })]

    #[test]
    fn arbitrary_json_never_panics_the_plan_parser(v in any_json()) {
        plan_roundtrip(&serde_json::to_vec(&v).unwrap());
    }

    #[test]
    fn arbitrary_json_never_panics_the_evaluate_parser(v in any_json()) {
        match from_json_slice::<EvaluateRequest>(&serde_json::to_vec(&v).unwrap()) {
            Ok(r) => if let Err(e) = EvaluateQuery::try_from(&r) { assert_pointers(&e) },
            Err(e) => check_json_error(&e),
        }
    }

    #[test]
    fn arbitrary_json_never_panics_the_batch_parser(v in prop::collection::vec(any_json(), 0..6)) {
        match from_json_slice::<BatchRequest>(&serde_json::to_vec(&json!({"queries": v})).unwrap()) {
            Ok(r) => if let Err(e) = parse_batch(&r, 4) {
                assert_pointers(&e);
                for f in &e.errors {
                    prop_assert!(f.pointer.starts_with("/queries"), "{}", f.pointer);
                }
            },
            Err(e) => check_json_error(&e),
        }
    }

    #[test]
    fn arbitrary_bytes_never_panic_the_parsers(bytes in prop::collection::vec(any::<u8>(), 0..64)) {
        plan_roundtrip(&bytes);
        if let Err(e) = from_json_slice::<EvaluateRequest>(&bytes) { check_json_error(&e) }
        if let Err(e) = from_json_slice::<BatchRequest>(&bytes) { check_json_error(&e) }
    }

    #[test]
    fn near_valid_plan_requests_parse_or_name_each_bad_field(v in near_valid_plan()) {
        let bytes = serde_json::to_vec(&v).unwrap();
        match from_json_slice::<PlanRequest>(&bytes) {
            Ok(r) => match PlanQuery::try_from(&r) {
                Ok(q) => {
                    prop_assert!(q.scene.start().x.abs() <= 5.0 && q.scene.goal().x.abs() <= 5.0);
                }
                Err(e) => assert_pointers(&e),
            },
            // Only `planner: other` is a type error, and it names /planner.
            Err(JsonError::Field(e)) => prop_assert_eq!(e.errors[0].pointer.as_str(), "/planner"),
            Err(e) => prop_assert!(false, "valid JSON read as a syntax error: {e:?}"),
        }
    }

    #[test]
    fn arrays_never_stand_in_for_objects(x in -5.0f64..5.0) {
        for body in [
            json!({"start": [x], "goal": {"x": 0}}),
            json!({"start": {"x": x}, "goal": {"x": 0}, "personality": {"weights": [x]}}),
            json!({"start": {"x": x}, "goal": {"x": 0}, "obstacle": [x, 0, 1, 0.5]}),
            json!({"start": {"x": x}, "goal": {"x": 0}, "obstacles": [[x, 0, 1, 0.5]]}),
            json!({"start": {"x": x}, "goal": {"x": 0}, "obstacles": [{"x": x, "y": 0, "radius": 1, "danger": 0.5}, [x, 0, 1, 0.5]]}),
            json!([{"x": x}, {"x": 0}]),
        ] {
            let e = from_json_slice::<PlanRequest>(&serde_json::to_vec(&body).unwrap()).unwrap_err();
            let JsonError::Field(v) = e else { panic!("{body}: {e:?}") };
            prop_assert!(v.errors[0].message.contains("JSON object"), "{}", v);
        }
    }
}

/// The pointers a scene's obstacle problem may name.
fn is_scene_pointer(p: &str) -> bool {
    let in_list = p
        .strip_prefix("/obstacles/")
        .and_then(|rest| {
            let (i, field) = rest.split_once('/')?;
            let i: usize = i.parse().ok()?;
            Some(i < 16 && matches!(field, "x" | "y" | "radius" | "danger"))
        })
        .unwrap_or(false);
    in_list
        || matches!(
            p,
            "/obstacles"
                | "/obstacle"
                | "/obstacle/x"
                | "/obstacle/y"
                | "/obstacle/radius"
                | "/obstacle/danger"
                | "/start"
                | "/goal"
                | "/start/x"
                | "/goal/x"
        )
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 512, ..ProptestConfig::default() })]

    #[test]
    fn near_valid_obstacle_lists_parse_in_order_or_name_each_bad_entry(
        sx in -6.0f64..6.0, gx in -6.0f64..6.0, scene in near_valid_obstacles(),
    ) {
        let mut body = json!({"start": {"x": sx}, "goal": {"x": gx}, "planner": "optimizer"});
        for (k, v) in scene.as_object().unwrap() {
            body[k] = v.clone();
        }
        let r: PlanRequest = from_json_slice(&serde_json::to_vec(&body).unwrap())
            .expect("well-typed");
        let listed: Vec<Value> = match (&scene["obstacle"], &scene["obstacles"]) {
            (Value::Null, Value::Array(l)) => l.clone(),
            (o @ Value::Object(_), Value::Null) => vec![o.clone()],
            _ => vec![],
        };
        let both = scene["obstacle"].is_object() && scene["obstacles"].is_array();
        match PlanQuery::try_from(&r) {
            Ok(q) => {
                prop_assert!(!both, "both forms accepted: {}", body);
                prop_assert!(listed.len() <= 16);
                let got = q.scene.obstacles();
                prop_assert_eq!(got.len(), listed.len());
                // To the last bit or so: serde_json's float parsing may round
                // a printed number one ulp off.
                let near = |a: f64, b: &Value| (a - b.as_f64().unwrap()).abs() <= 1e-12;
                for (o, want) in got.iter().zip(&listed) {
                    prop_assert!(near(o.center.x, &want["x"]) && near(o.center.y, &want["y"]));
                    prop_assert!(near(o.radius_m, &want["radius"]) && near(o.danger, &want["danger"]));
                }
            }
            Err(e) => {
                assert_pointers(&e);
                for f in &e.errors {
                    prop_assert!(is_scene_pointer(&f.pointer), "{} in {}", f.pointer, body);
                    // The ends name the obstacle they lie in by its own pointer.
                    if f.pointer == "/start" || f.pointer == "/goal" {
                        let names_one = (0..16)
                            .any(|i| f.message.contains(&format!("/obstacles/{i} ")))
                            || f.message.contains("/obstacle ");
                        prop_assert!(names_one, "{}", f.message);
                    }
                }
                let pointers: Vec<&str> = e.errors.iter().map(|f| f.pointer.as_str()).collect();
                if both {
                    prop_assert!(pointers.contains(&"/obstacle"), "{:?}", pointers);
                }
                if listed.len() > 16 {
                    prop_assert!(pointers.contains(&"/obstacles"), "{:?}", pointers);
                }
                if !both && listed.len() <= 16 {
                    // Each entry out of range is named under its own index.
                    for (i, o) in listed.iter().enumerate() {
                        let r = o["radius"].as_f64().unwrap();
                        if !(0.5..=2.0).contains(&r) {
                            let want = if scene["obstacle"].is_object() {
                                "/obstacle/radius".to_string()
                            } else {
                                format!("/obstacles/{i}/radius")
                            };
                            prop_assert!(pointers.contains(&want.as_str()), "{} in {:?}", want, pointers);
                        }
                    }
                }
            }
        }
    }

    #[test]
    fn obstacle_entries_of_any_json_never_panic_and_are_named_by_index(
        entries in prop::collection::vec(any_json(), 0..20)
    ) {
        let n = entries.len();
        let body = json!({"start": {"x": 0}, "goal": {"x": 0}, "obstacles": entries});
        let bytes = serde_json::to_vec(&body).unwrap();
        for (name, result) in [
            ("plan", from_json_slice::<PlanRequest>(&bytes).map(|r| PlanQuery::try_from(&r).map(|_| ()))),
            ("batch", from_json_slice::<BatchRequest>(&serde_json::to_vec(&json!({"queries": [body]})).unwrap())
                .map(|r| parse_batch(&r, 4).map(|_| ()))),
        ] {
            match result {
                Ok(Ok(())) => {}
                Ok(Err(e)) => assert_pointers(&e),
                Err(JsonError::Field(e)) => {
                    let p = &e.errors[0].pointer;
                    let ok = if name == "plan" {
                        p.starts_with("/obstacles")
                    } else {
                        p.starts_with("/queries/0/obstacles")
                    };
                    prop_assert!(ok, "{}: {} of {} entries", name, p, n);
                }
                Err(e) => prop_assert!(false, "valid JSON read as a syntax error: {e:?}"),
            }
        }
    }
}
