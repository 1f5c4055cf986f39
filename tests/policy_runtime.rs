//! The ONNX side of the policy end to end: export → ONNX Runtime → plan.
//!
//! Needs the ONNX Runtime library (`make ort` puts it in `.ort/`, which
//! `resolve_ort_library` finds from the crate root, the tests' working
//! directory).

use std::path::{Path, PathBuf};
use std::process::Command;

use prost::Message;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use pedplan::api::{PlanQuery, PlannerKind};
use pedplan::personality::{Personality, Preset, WalkingSide};
use pedplan::plan::{PlanError, PolicyError, PolicyPlanner, plan_batch};
use pedplan::policy::card::ModelCard;
use pedplan::policy::graph::PolicyGraph;
use pedplan::policy::observation::OBS_DIM;
use pedplan::policy::onnx::{graph_to_model_proto, graph_to_onnx, sha256_hex, write_model};
use pedplan::policy::runtime::{
    PolicyRuntime, RuntimeConfig, RuntimeError, init_ort, resolve_ort_library,
};
use pedplan::policy::testing::{
    fixture_card, random_candidate_graph, random_graph, random_mixture_graph, random_observations,
    write_random_model,
};
use pedplan::scene::{Obstacle, Scene};

fn ort_library() -> PathBuf {
    resolve_ort_library(None).unwrap_or_else(|e| panic!("{e}"))
}

fn config(dir: &Path) -> RuntimeConfig {
    RuntimeConfig {
        models_dir: dir.to_path_buf(),
        ort_library: Some(ort_library()),
        default_model: None,
        sessions: 2,
    }
}

fn load_err(dir: &Path) -> String {
    PolicyRuntime::load(&config(dir)).unwrap_err().to_string()
}

/// Seeded random valid scenes (with an obstacle in about 3 of 4).
fn random_scenes(seed: u64, n: usize) -> Vec<Scene> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut out = Vec::with_capacity(n);
    while out.len() < n {
        let obstacle = rng.random_bool(0.75).then(|| {
            Obstacle::new(
                rng.random_range(-5.0..5.0),
                rng.random_range(-12.0..10.0),
                rng.random_range(0.5..2.0),
                rng.random_range(0.0..1.0),
            )
            .unwrap()
        });
        if let Ok(s) = Scene::new(
            rng.random_range(-5.0..5.0),
            rng.random_range(-5.0..5.0),
            obstacle.as_slice(),
        ) {
            out.push(s);
        }
    }
    out
}

#[test]
fn onnx_runtime_reproduces_the_plain_rust_forward_pass_within_1e_5() {
    let dir = tempfile::tempdir().unwrap();
    let graph = random_graph(11, OBS_DIM, &[64, 64], 5.0);
    write_model(dir.path(), "parity", &graph, &fixture_card()).unwrap();
    let rt = PolicyRuntime::load(&config(dir.path())).unwrap();
    let n = 1000;
    let obs = random_observations(12, n, OBS_DIM);
    let out = rt.infer(Some("parity"), &obs, n).unwrap();
    assert_eq!(out.len(), n * 10);
    let mut worst = 0f32;
    let mut clipped = 0;
    for (row, got) in obs.chunks_exact(OBS_DIM).zip(out.chunks_exact(10)) {
        let want = graph.forward(row);
        for (g, w) in got.iter().zip(&want) {
            worst = worst.max((g - w).abs());
            clipped += usize::from(w.abs() == 5.0);
        }
    }
    assert!(worst <= 1e-5, "largest difference {worst}");
    // The test covers the Clip too: some outputs hit the walls, most do not.
    assert!(clipped > 0 && clipped < n * 10 / 2, "{clipped} clipped");
    // A batch of one gives the same row as inside the batch of 1000.
    let one = rt.infer(None, &obs[..OBS_DIM], 1).unwrap();
    for (a, b) in one.iter().zip(&out[..10]) {
        assert!((a - b).abs() <= 1e-6);
    }
}

#[test]
fn every_candidate_path_of_onnx_runtime_matches_the_plain_rust_forward_pass() {
    let dir = tempfile::tempdir().unwrap();
    let graph = random_candidate_graph(13, OBS_DIM, &[64, 64], 5.0, 4);
    write_model(dir.path(), "four", &graph, &fixture_card()).unwrap();
    let rt = PolicyRuntime::load(&config(dir.path())).unwrap();
    let n = 500;
    let obs = random_observations(14, n, OBS_DIM);
    let out = rt.infer(Some("four"), &obs, n).unwrap();
    assert_eq!(out.len(), n * 4 * 10);
    let mut worst = 0f32;
    for (row, got) in obs.chunks_exact(OBS_DIM).zip(out.chunks_exact(40)) {
        let want = graph.forward(row);
        assert_eq!(want.len(), 40);
        for (g, w) in got.iter().zip(&want) {
            worst = worst.max((g - w).abs());
        }
    }
    assert!(worst <= 1e-5, "largest difference {worst}");
    // The candidates differ: each has its own mean.
    assert!(out[..10] != out[10..20] && out[10..20] != out[30..40]);
}

#[test]
fn a_two_mode_policy_picks_the_same_component_in_onnx_runtime_and_in_rust() {
    let dir = tempfile::tempdir().unwrap();
    let graph = random_mixture_graph(21, OBS_DIM, &[32, 32], 5.0);
    let alt = graph.alternative.clone().unwrap();
    write_model(dir.path(), "mixture", &graph, &fixture_card()).unwrap();
    let rt = PolicyRuntime::load(&config(dir.path())).unwrap();
    let n = 1000;
    let obs = random_observations(22, n, OBS_DIM);
    let out = rt.infer(Some("mixture"), &obs, n).unwrap();
    // The single-mode graph with the second mean in place of the first: the
    // rows where the gate picks the second component must match it.
    let second = PolicyGraph {
        layers: {
            let mut l = graph.layers.clone();
            *l.last_mut().unwrap() = alt.mean.clone();
            l
        },
        alternative: None,
        ..graph.clone()
    };
    let first = PolicyGraph {
        alternative: None,
        ..graph.clone()
    };
    let (mut worst, mut picked_second) = (0f32, 0);
    for (row, got) in obs.chunks_exact(OBS_DIM).zip(out.chunks_exact(10)) {
        let want = graph.forward(row);
        for (g, w) in got.iter().zip(&want) {
            worst = worst.max((g - w).abs());
        }
        let (a, b) = (first.forward(row), second.forward(row));
        if want == b && want != a {
            picked_second += 1;
        } else {
            assert_eq!(want, a);
        }
    }
    assert!(worst <= 1e-5, "largest difference {worst}");
    // Both components are used on these observations.
    assert!(
        picked_second > n / 10 && picked_second < n * 9 / 10,
        "{picked_second} of {n} rows took the second component"
    );
}

/// A Python with the `onnx` package: `PEDPLAN_PYTHON`, else `.venv/bin/python`
/// (made by `make venv`), else `python3`.
fn python_with_onnx() -> Option<PathBuf> {
    let candidates: Vec<PathBuf> = match std::env::var_os("PEDPLAN_PYTHON") {
        Some(p) => vec![p.into()],
        None => vec![".venv/bin/python".into(), "python3".into()],
    };
    candidates.into_iter().find(|py| {
        Command::new(py)
            .args(["-c", "import onnx"])
            .output()
            .is_ok_and(|o| o.status.success())
    })
}

#[test]
fn the_exported_model_passes_the_onnx_checker() {
    let Some(python) = python_with_onnx() else {
        let msg = "python package `onnx` not found (run `make venv` or set PEDPLAN_PYTHON)";
        if std::env::var_os("PEDPLAN_REQUIRE_ONNX_CHECKER").is_some() {
            panic!("{msg}, and PEDPLAN_REQUIRE_ONNX_CHECKER is set");
        }
        eprintln!("SKIPPED the_exported_model_passes_the_onnx_checker: {msg}");
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let script = "import sys, onnx\n\
                  m = onnx.load(sys.argv[1])\n\
                  onnx.checker.check_model(m, full_check=True)\n\
                  i = onnx.shape_inference.infer_shapes(m, strict_mode=True)\n\
                  d = i.graph.output[0].type.tensor_type.shape.dim\n\
                  print([x.dim_param or x.dim_value for x in d])\n";
    // One path, and the bundled model's layout: four candidates stacked.
    for (name, graph, shape) in [
        (
            "one",
            random_graph(5, OBS_DIM, &[16, 16], 5.0),
            "['batch', 10]",
        ),
        (
            "four",
            random_candidate_graph(6, OBS_DIM, &[16, 16], 5.0, 4),
            "['batch', 4, 10]",
        ),
    ] {
        let path = dir.path().join(format!("{name}.onnx"));
        std::fs::write(&path, graph_to_onnx(&graph)).unwrap();
        let out = Command::new(&python)
            .args(["-c", script])
            .arg(&path)
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "onnx.checker refused the model {name}:\n{}",
            String::from_utf8_lossy(&out.stderr)
        );
        assert_eq!(String::from_utf8_lossy(&out.stdout).trim(), shape);
    }
}

#[test]
fn a_model_without_its_card_is_refused_naming_the_file() {
    let dir = tempfile::tempdir().unwrap();
    write_random_model(dir.path(), "lonely", 1).unwrap();
    std::fs::remove_file(dir.path().join("lonely.json")).unwrap();
    let err = load_err(dir.path());
    assert!(
        err.contains("lonely.onnx") && err.contains("lonely.json"),
        "{err}"
    );
    assert!(err.contains("missing"), "{err}");
}

#[test]
fn a_model_whose_hash_differs_from_its_card_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    write_random_model(dir.path(), "changed", 1).unwrap();
    // Another model's bytes under the same card.
    let other = graph_to_onnx(&random_graph(2, OBS_DIM, &[32, 32], 5.0));
    std::fs::write(dir.path().join("changed.onnx"), &other).unwrap();
    let err = load_err(dir.path());
    assert!(err.contains("changed.onnx"), "{err}");
    assert!(err.contains(&sha256_hex(&other)), "{err}");
}

#[test]
fn a_model_with_an_unknown_observation_version_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let mut card = fixture_card();
    card.observation.version = "pedplan-obs-v9".into();
    write_model(
        dir.path(),
        "future",
        &random_graph(1, OBS_DIM, &[8], 5.0),
        &card,
    )
    .unwrap();
    let err = load_err(dir.path());
    assert!(
        err.contains("future.onnx") && err.contains("pedplan-obs-v9"),
        "{err}"
    );
}

#[test]
fn a_graph_whose_input_does_not_fit_is_refused() {
    // Input renamed.
    let dir = tempfile::tempdir().unwrap();
    let mut m = graph_to_model_proto(&random_graph(1, OBS_DIM, &[8], 5.0));
    let g = m.graph.as_mut().unwrap();
    g.input[0].name = "x".into();
    for n in &mut g.node {
        for i in &mut n.input {
            if i == "obs" {
                *i = "x".into();
            }
        }
    }
    let bytes = m.encode_to_vec();
    std::fs::write(dir.path().join("renamed.onnx"), &bytes).unwrap();
    let mut card = fixture_card();
    card.id = "renamed".into();
    card.onnx_sha256 = sha256_hex(&bytes);
    std::fs::write(
        dir.path().join("renamed.json"),
        serde_json::to_vec(&card).unwrap(),
    )
    .unwrap();
    let err = load_err(dir.path());
    assert!(
        err.contains("renamed.onnx") && err.contains("\"x\""),
        "{err}"
    );

    // A graph one narrower than the card's observation width.
    let dir = tempfile::tempdir().unwrap();
    write_model(
        dir.path(),
        "narrow",
        &random_graph(1, OBS_DIM - 1, &[8], 5.0),
        &fixture_card(),
    )
    .unwrap();
    let err = load_err(dir.path());
    assert!(
        err.contains("narrow.onnx") && err.contains(&OBS_DIM.to_string()),
        "{err}"
    );
}

#[test]
fn an_empty_models_folder_gives_a_runtime_without_models() {
    let dir = tempfile::tempdir().unwrap();
    let rt = PolicyRuntime::load(&config(dir.path())).unwrap();
    assert!(rt.is_empty() && rt.default_model().is_none());
    assert_eq!(
        rt.check(
            None,
            &Scene::new(0.0, 0.0, &[]).unwrap(),
            &Personality::default()
        ),
        Err(PolicyError::NoModel)
    );
    let missing = dir.path().join("nope");
    let err = PolicyRuntime::load(&config(&missing)).unwrap_err();
    assert!(matches!(err, RuntimeError::ModelsDir { .. }));
    assert!(err.to_string().contains("nope"));
}

#[test]
fn the_default_model_is_the_configured_one_else_default_else_the_first() {
    let dir = tempfile::tempdir().unwrap();
    for (id, seed) in [("b", 1), ("a", 2)] {
        write_random_model(dir.path(), id, seed).unwrap();
    }
    let rt = PolicyRuntime::load(&config(dir.path())).unwrap();
    assert_eq!(rt.default_model(), Some("a"));
    let ids: Vec<String> = rt.models().into_iter().map(|m| m.id).collect();
    assert_eq!(ids, ["a", "b"]);
    write_random_model(dir.path(), "default", 3).unwrap();
    let rt = PolicyRuntime::load(&config(dir.path())).unwrap();
    assert_eq!(rt.default_model(), Some("default"));
    let mut c = config(dir.path());
    c.default_model = Some("b".into());
    assert_eq!(PolicyRuntime::load(&c).unwrap().default_model(), Some("b"));
    c.default_model = Some("zzz".into());
    let err = PolicyRuntime::load(&c).unwrap_err().to_string();
    assert!(err.contains("zzz") && err.contains("default"), "{err}");
    // Every loaded model's sha256 is that of its file.
    let rt = PolicyRuntime::load(&config(dir.path())).unwrap();
    for m in rt.models() {
        let bytes = std::fs::read(dir.path().join(format!("{}.onnx", m.id))).unwrap();
        assert_eq!(m.sha256, sha256_hex(&bytes));
        assert_eq!(m.card.onnx_sha256, m.sha256);
    }
}

#[test]
fn ort_is_initialised_once_and_refuses_to_switch_libraries() {
    let lib = ort_library();
    assert_eq!(init_ort(Some(&lib)).unwrap(), lib);
    assert_eq!(init_ort(None).unwrap(), lib);
    let copy_dir = tempfile::tempdir().unwrap();
    let copy = copy_dir.path().join("libonnxruntime.so.1.31.1");
    std::fs::write(&copy, b"not really a library").unwrap();
    let err = init_ort(Some(&copy)).unwrap_err();
    assert!(matches!(err, RuntimeError::LibraryConflict { .. }), "{err}");
    let err = resolve_ort_library(Some(Path::new("/no/such/libonnxruntime.so"))).unwrap_err();
    let msg = err.to_string();
    assert!(
        msg.contains("/no/such") && msg.contains("make ort"),
        "{msg}"
    );
}

fn policy_query(scene: Scene, personality: Personality, model: Option<&str>) -> PlanQuery {
    PlanQuery {
        model: model.map(str::to_string),
        ..PlanQuery::policy(scene, personality)
    }
}

#[test]
fn the_runtime_plans_batches_as_a_policy_planner() {
    let dir = tempfile::tempdir().unwrap();
    let card = write_random_model(dir.path(), "default", 21).unwrap();
    write_random_model(dir.path(), "other", 22).unwrap();
    let rt = PolicyRuntime::load(&config(dir.path())).unwrap();
    let scenes = random_scenes(3, 64);
    let left = Preset::Default.personality();
    let right = left.with_side(WalkingSide::Right);

    let queries: Vec<PlanQuery> = scenes
        .iter()
        .map(|s| policy_query(*s, left, None))
        .collect();
    let answers = plan_batch(&queries, Some(&rt), true).unwrap();
    for (q, a) in queries.iter().zip(&answers) {
        let m = a.model.as_ref().unwrap();
        assert_eq!((&*m.id, &*m.sha256), ("default", card.onnx_sha256.as_str()));
        assert_eq!(a.path.len(), 12);
        assert_eq!(a.path[0].x, q.scene.start().x);
        assert!(a.path.iter().all(|p| p.x.abs() <= 5.0));
    }

    // Keep-right is the mirror image of keep-left on the mirrored scene.
    let mirrored: Vec<(Scene, Personality)> = scenes.iter().map(|s| (s.mirrored(), left)).collect();
    let as_right: Vec<(Scene, Personality)> = scenes.iter().map(|s| (*s, right)).collect();
    let (_, ml) = rt.plan(None, &mirrored).unwrap();
    let (_, r) = rt.plan(None, &as_right).unwrap();
    for (a, b) in ml.iter().zip(&r) {
        for k in 0..10 {
            assert_eq!(-a[k], b[k]);
        }
    }

    // One batched plan equals planning each query alone.
    let batch: Vec<(Scene, Personality)> = scenes.iter().map(|s| (*s, left)).collect();
    let (_, all) = rt.plan(Some("other"), &batch).unwrap();
    for (q, u) in batch.iter().zip(&all) {
        let (_, one) = rt.plan(Some("other"), std::slice::from_ref(q)).unwrap();
        for k in 0..10 {
            assert!((one[0][k] - u[k]).abs() < 1e-5);
        }
    }
    assert_ne!(
        all,
        rt.plan(None, &batch).unwrap().1,
        "two models, two answers"
    );
}

#[test]
fn out_of_range_personalities_and_unknown_models_are_client_errors() {
    let dir = tempfile::tempdir().unwrap();
    write_random_model(dir.path(), "default", 31).unwrap();
    let rt = PolicyRuntime::load(&config(dir.path())).unwrap();
    let scene = random_scenes(4, 1)[0];
    let mut p = Personality::default();
    p.weights.obstacle *= 10.0; // ρ = 10, fixture range is [0.25, 4]
    let queries = [
        policy_query(scene, Personality::default(), None),
        policy_query(scene, p, None),
        policy_query(scene, Personality::default(), Some("missing")),
    ];
    let Err(PlanError::Invalid(v)) = plan_batch(&queries, Some(&rt), true) else {
        panic!("expected a validation error");
    };
    let pointers: Vec<&str> = v.errors.iter().map(|e| e.pointer.as_str()).collect();
    assert_eq!(
        pointers,
        [
            "/queries/1/personality/weights/obstacle",
            "/queries/2/model"
        ]
    );
    assert!(v.errors[0].message.contains("optimizer"));
    assert!(
        v.errors[1].message.contains("default"),
        "lists the loaded ids"
    );
    assert!(matches!(
        rt.check(None, &Scene::new(0.0, 0.0, &[]).unwrap(), &p),
        Err(PolicyError::OutOfRange(e)) if e.errors[0].pointer == "/personality/weights/obstacle"
    ));
    // The optimiser may still plan that personality (without a policy seed).
    let mut q = policy_query(scene, p, None);
    q.planner = PlannerKind::Optimizer;
    assert!(plan_batch(&[q], Some(&rt), false).is_ok());
}

#[test]
fn concurrent_planning_gives_the_sequential_answers() {
    let dir = tempfile::tempdir().unwrap();
    write_random_model(dir.path(), "default", 41).unwrap();
    let rt = PolicyRuntime::load(&config(dir.path())).unwrap();
    let batches: Vec<Vec<(Scene, Personality)>> = (0..8)
        .map(|i| {
            let side = if i % 2 == 0 {
                WalkingSide::Left
            } else {
                WalkingSide::Right
            };
            random_scenes(100 + i, 1 + 17 * i as usize)
                .into_iter()
                .map(|s| (s, Personality::default().with_side(side)))
                .collect()
        })
        .collect();
    let sequential: Vec<_> = batches
        .iter()
        .map(|b| rt.plan(None, b).unwrap().1)
        .collect();
    std::thread::scope(|s| {
        let handles: Vec<_> = (0..6)
            .map(|t| {
                let (rt, batches) = (&rt, &batches);
                s.spawn(move || {
                    (0..40)
                        .map(|k| {
                            let i = (t + k) % batches.len();
                            (i, rt.plan(None, &batches[i]).unwrap().1)
                        })
                        .collect::<Vec<_>>()
                })
            })
            .collect();
        for h in handles {
            for (i, got) in h.join().unwrap() {
                assert_eq!(got, sequential[i]);
            }
        }
    });
}

#[test]
fn a_card_can_be_read_back_from_the_folder() {
    let dir = tempfile::tempdir().unwrap();
    let written = write_random_model(dir.path(), "m1", 5).unwrap();
    let read = ModelCard::read(&dir.path().join("m1.json")).unwrap();
    assert_eq!(read, written);
    assert_eq!(read.observation.dim, OBS_DIM);
}
