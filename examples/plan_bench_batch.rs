//! Plans the policy benchmark's batch once with the bundled model (1 000
//! queries with four obstacles, still or moving, as `benches/policy.rs`
//! draws them) and prints a hash of the answers' bits: for instruction
//! counts that do not drift with the host, and for comparing two builds'
//! answers bit for bit.
//!
//! `valgrind --tool=callgrind target/release/examples/plan_bench_batch [moving]`
//! (after `cargo build --release --example plan_bench_batch`; needs `make ort`).

use pedplan::distribution::four_obstacle_scenes;
use pedplan::eval::load_model;
use pedplan::plan::PolicyPlanner;

fn main() -> anyhow::Result<()> {
    let models = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("models/default.onnx");
    let (runtime, id, _) = load_model(&models, None)?;
    let moving = std::env::args().nth(1).as_deref() == Some("moving");
    let queries = four_obstacle_scenes(1000, 7, moving);
    let (_, answers) = runtime.plan(Some(&id), &queries)?;
    // FNV-1a over the bits of every free node.
    let mut hash: u64 = 0xcbf2_9ce4_8422_2325;
    for x in answers.iter().flatten() {
        hash = (hash ^ x.to_bits()).wrapping_mul(0x0100_0000_01b3);
    }
    println!("{} answers, hash {hash:016x}", answers.len());
    Ok(())
}
