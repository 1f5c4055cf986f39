//! The `pedplan` binary's JSON subcommands, run as a user runs them.

use common::cli;

#[test]
fn evaluate_prints_the_breakdown_of_a_straight_centre_path() {
    let path: Vec<String> = (0..12)
        .map(|k| {
            format!(
                r#"{{"x":0,"y":{}}}"#,
                if k == 11 { 10 } else { -12 + 2 * k }
            )
        })
        .collect();
    let req = format!(
        r#"{{"start":{{"x":0}},"goal":{{"x":0}},"path":[{}]}}"#,
        path.join(",")
    );
    let run = cli!().args(["evaluate", "-"]).stdin(&req).run();
    assert_eq!(run.code, 0, "{}", run.stderr);
    let v: serde_json::Value = serde_json::from_str(&run.stdout).unwrap();
    assert_eq!(v["reward"]["components"]["walking_side"]["raw"], -221.0);
    assert_eq!(v["reward"]["components"]["shortest_path"]["raw"], -4.0);
    let total = v["reward"]["total"].as_f64().unwrap();
    assert!((total - (0.004 * -4.0 + 0.002 * -221.0)).abs() < 1e-12);
    assert_eq!(v["metrics"]["wrong_side_samples"], 221);
}

#[test]
fn plan_with_the_optimizer_and_sfm_returns_both_paths_around_a_dangerous_obstacle() {
    let req = r#"{"start":{"x":-1},"goal":{"x":-1},"obstacle":{"x":-1,"y":0,"radius":1,"danger":1},"planner":"optimizer","sfm":true}"#;
    let run = cli!().args(["plan", "-", "--compact"]).stdin(req).run();
    assert_eq!(run.code, 0, "{}", run.stderr);
    let v: serde_json::Value = serde_json::from_str(&run.stdout).unwrap();
    assert_eq!(v["planner"], "optimizer");
    assert_eq!(v["path"].as_array().unwrap().len(), 12);
    assert!(v["metrics"]["min_clearance_m"].as_f64().unwrap() >= 0.0);
    assert_eq!(v["sfm"]["path"].as_array().unwrap().len(), 12);
    assert_eq!(v["sfm"]["reached_goal"], true);
    assert!(v["sfm"]["metrics"]["min_clearance_m"].as_f64().unwrap() >= 0.0);
}

#[test]
fn a_bad_request_exits_non_zero_with_a_problem_naming_each_field() {
    let req =
        r#"{"start":{"x":7},"goal":{"x":0},"obstacle":{"x":0,"y":0,"radius":5,"danger":0.5}}"#;
    let run = cli!().args(["plan", "-"]).stdin(req).run();
    assert_eq!(run.code, 2);
    assert!(run.stdout.is_empty());
    let p: serde_json::Value = serde_json::from_str(&run.stderr).unwrap();
    assert_eq!(p["status"], 422);
    let pointers: Vec<&str> = p["errors"]
        .as_array()
        .unwrap()
        .iter()
        .map(|e| e["pointer"].as_str().unwrap())
        .collect();
    assert_eq!(pointers, ["/obstacle/radius", "/start/x"]);
}

#[test]
fn malformed_json_is_a_400_problem() {
    let run = cli!().args(["evaluate", "-"]).stdin("{\"start\":").run();
    assert_eq!(run.code, 2);
    let p: serde_json::Value = serde_json::from_str(&run.stderr).unwrap();
    assert_eq!(p["status"], 400);
}

#[test]
fn plot_draws_an_svg_of_the_scene_and_its_paths() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("plan.svg");
    let req =
        r#"{"start":{"x":2},"goal":{"x":-3},"obstacle":{"x":0,"y":-1,"radius":1.5,"danger":0.7}}"#;
    let run = cli!()
        .args(["plot", "-", "-o", out.to_str().unwrap()])
        .stdin(req)
        .run();
    assert_eq!(run.code, 0, "{}", run.stderr);
    let svg = std::fs::read_to_string(&out).unwrap();
    assert!(svg.starts_with("<svg"));
    assert!(svg.contains("optimiser (R = "));
    assert!(svg.contains("SFM (R = "));
    assert!(svg.contains("danger=0.7"));
}

#[test]
fn plan_with_several_obstacles_lists_a_clearance_for_each_in_order() {
    let req = r#"{"start":{"x":-1},"goal":{"x":-1},"obstacles":[{"x":3.5,"y":-6,"radius":0.8,"danger":0.4},{"x":-1,"y":0,"radius":1,"danger":1},{"x":-3,"y":5,"radius":1.5,"danger":0.6}],"planner":"optimizer","sfm":true}"#;
    let run = cli!().args(["plan", "-", "--compact"]).stdin(req).run();
    assert_eq!(run.code, 0, "{}", run.stderr);
    let v: serde_json::Value = serde_json::from_str(&run.stdout).unwrap();
    let c: Vec<f64> = v["metrics"]["obstacle_clearances_m"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| c.as_f64().unwrap())
        .collect();
    assert_eq!(c.len(), 3);
    // Around the dangerous one on the line, clear of the others.
    assert!(c.iter().all(|&c| c >= 0.0), "{c:?}");
    let min = c.iter().copied().fold(f64::INFINITY, f64::min);
    assert_eq!(v["metrics"]["min_clearance_m"].as_f64(), Some(min));
    assert_eq!(
        v["sfm"]["metrics"]["obstacle_clearances_m"]
            .as_array()
            .unwrap()
            .len(),
        3
    );
}

#[test]
fn a_bad_several_obstacle_request_exits_non_zero_naming_each_field() {
    for (req, want) in [
        (
            r#"{"start":{"x":0},"goal":{"x":0},"obstacle":{"x":1,"y":0,"radius":1,"danger":0.5},"obstacles":[{"x":-1,"y":0,"radius":1,"danger":0.5}]}"#,
            vec!["/obstacle"],
        ),
        (
            r#"{"start":{"x":0},"goal":{"x":0},"obstacles":[{"x":1,"y":0,"radius":1,"danger":0.5},{"x":1,"y":0,"radius":5,"danger":2}]}"#,
            vec!["/obstacles/1/radius", "/obstacles/1/danger"],
        ),
        (
            r#"{"start":{"x":0},"goal":{"x":0},"obstacles":[{"x":1,"y":0,"radius":1,"danger":0.5},"pillar"]}"#,
            vec!["/obstacles/1"],
        ),
    ] {
        let run = cli!().args(["plan", "-"]).stdin(req).run();
        assert_eq!(run.code, 2, "{req}");
        assert!(run.stdout.is_empty());
        let p: serde_json::Value = serde_json::from_str(&run.stderr).unwrap();
        assert_eq!(p["status"], 422);
        let pointers: Vec<&str> = p["errors"]
            .as_array()
            .unwrap()
            .iter()
            .map(|e| e["pointer"].as_str().unwrap())
            .collect();
        assert_eq!(pointers, want, "{req}");
    }
}

#[test]
fn plot_draws_every_obstacle_of_the_scene() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("plan.svg");
    let req = r#"{"start":{"x":2},"goal":{"x":-3},"obstacles":[{"x":0,"y":-1,"radius":1.5,"danger":0.7},{"x":-3,"y":5,"radius":1,"danger":0.35},{"x":3,"y":-7,"radius":0.6,"danger":0.95}]}"#;
    let run = cli!()
        .args(["plot", "-", "-o", out.to_str().unwrap()])
        .stdin(req)
        .run();
    assert_eq!(run.code, 0, "{}", run.stderr);
    let svg = std::fs::read_to_string(&out).unwrap();
    for d in ["danger=0.7", "danger=0.35", "danger=0.95"] {
        assert!(svg.contains(d), "{d} missing from the plot");
    }
}
