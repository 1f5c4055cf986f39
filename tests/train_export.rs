//! The trainer end to end on a small budget: training improves the mean
//! reward, the exported model loads in ONNX Runtime, and ONNX Runtime and the
//! trainer's own forward pass agree within 1e-5 on the same observations.
//!
//! Needs the ONNX Runtime library (`make ort`).

use pedplan::eval::held_out_set;
use pedplan::policy::observation::{OBS_DIM, encode};
use pedplan::policy::runtime::{PolicyRuntime, RuntimeConfig, resolve_ort_library};
use pedplan::train::{PpoConfig, TrainJob, run};

/// A budget that trains in seconds in the debug profile.
fn small_config() -> PpoConfig {
    PpoConfig {
        seed: 7,
        total_timesteps: 20 * 4096,
        learning_rate: 3e-3,
        anneal_lr: false,
        num_envs: 64,
        samples_per_scene: 8,
        buffer_size: 4096,
        minibatch_size: 1024,
        update_epochs: 4,
        hidden: vec![32, 32],
        critic_hidden: vec![32, 32],
        threads: 2,
        ..PpoConfig::default_config()
    }
}

#[test]
fn a_short_training_run_improves_and_exports_a_model_that_matches_the_trainer() {
    let dir = tempfile::tempdir().unwrap();
    let job = TrainJob {
        config: small_config(),
        out_dir: dir.path().to_path_buf(),
        id: "ci".into(),
        progress: false,
        eval_queries: 0,
    };
    let trained = run(&job).unwrap();

    // The mean reward clearly improves: the last three updates against the first.
    let first = trained.log[0].mean_reward;
    let last: f64 = trained.log[trained.log.len() - 3..]
        .iter()
        .map(|r| r.mean_reward)
        .sum::<f64>()
        / 3.0;
    assert!(
        last > first + 0.15,
        "mean reward went from {first:.4} to {last:.4}"
    );
    for f in ["ci.onnx", "ci.json", "ci.curve.csv", "ci.curve.png"] {
        assert!(dir.path().join(f).is_file(), "{f} missing");
    }

    // The exported model loads, and ONNX Runtime agrees with the trainer.
    let runtime = PolicyRuntime::load(&RuntimeConfig {
        models_dir: dir.path().to_path_buf(),
        ort_library: Some(resolve_ort_library(None).unwrap_or_else(|e| panic!("{e}"))),
        default_model: None,
        sessions: 1,
    })
    .unwrap();
    assert_eq!(runtime.ids(), ["ci"]);
    let obs: Vec<[f32; OBS_DIM]> = held_out_set(500, 11, &job.config.weight_ranges)
        .iter()
        .map(|(s, p)| encode(s, p).unwrap().obs)
        .collect();
    let flat: Vec<f32> = obs.iter().flatten().copied().collect();
    let onnx = runtime.infer(Some("ci"), &flat, obs.len()).unwrap();
    let ours = trained.model.deterministic_action(&obs).unwrap();
    let graph = trained.model.to_graph().unwrap();
    let width = graph.candidate_count() * 10;
    assert_eq!(onnx.len(), obs.len() * width);
    let mut worst = 0f32;
    for (i, row) in ours.iter().enumerate() {
        let plain = graph.forward(&obs[i]);
        assert_eq!(row.len(), width);
        for k in 0..width {
            worst = worst
                .max((onnx[i * width + k] - row[k]).abs())
                .max((plain[k] - row[k]).abs());
        }
    }
    assert!(worst <= 1e-5, "largest difference {worst:e}");
}

#[test]
fn the_same_seed_trains_the_same_policy() {
    let config = PpoConfig {
        total_timesteps: 2 * 4096,
        ..small_config()
    };
    let a = pedplan::train::train(&config, |_| {}).unwrap();
    let b = pedplan::train::train(&config, |_| {}).unwrap();
    assert_eq!(a.model.to_graph().unwrap(), b.model.to_graph().unwrap());
    assert_eq!(a.log[1].mean_reward, b.log[1].mean_reward);
}
