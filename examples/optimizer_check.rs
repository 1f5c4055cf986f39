//! The optimiser's acceptance check: on seeded random problems, the default
//! (fast) optimiser must come within max(0.5 % of |best|, 1e-4) of the best of
//! many thorough runs with different seeds.
//!
//! `cargo run --release --example optimizer_check -- [problems=200] [runs=20] [threads=2] [max_obstacles=8]`
//!
//! Problem `i` holds `i mod (max_obstacles + 1)` obstacles, so every count
//! from 0 to `max_obstacles` is represented; the report breaks the result
//! down by obstacle count.
//!
//! With `OPTIMIZER_CHECK_CACHE=file`, the reference totals are read from that
//! file when it holds them for the same problems and runs (and written to it
//! otherwise), so that tuning the fast optimiser does not re-run the
//! thorough ones; `OPTIMIZER_CHECK_DUMP=file` writes the fast totals, one a
//! line, to compare answers bit for bit. For tuning, `OPTIMIZER_GRIDS`,
//! `OPTIMIZER_RESTARTS`, `OPTIMIZER_RANDOM_RESTARTS`, `OPTIMIZER_POLISHED_STARTS`,
//! `OPTIMIZER_MOVING_GRIDS`, `OPTIMIZER_FINE_POLISHES` (`moving_fine_polishes`) and,
//! in metres, `OPTIMIZER_GRID_STEP`, `OPTIMIZER_POLISH_MAX_STEP`,
//! `OPTIMIZER_MOVING_GRID_STEP`, `OPTIMIZER_MOVING_EXACT_STEP` and
//! `OPTIMIZER_MOVING_PLAIN_SPACING` override those fields of the fast config
//! (`OPTIMIZER_CHECK_FAST_THOROUGH=seed`: of `thorough(seed)` instead).
//! With `OPTIMIZER_CHECK_MOVING=1` the problems have moving obstacles
//! (problem `i` holds `1 + i mod max_obstacles`, most moving and timed to meet
//! the walker, at varied walking speeds and departures).

use std::time::Instant;

use common::optimizer_cases::{
    moving_obstacle_problems, reference, several_obstacle_problems, tolerance,
};
use pedplan::optimizer::{OptimizerConfig, optimize};

/// The fast config, with the overrides of the environment for tuning:
/// `OPTIMIZER_CHECK_FAST_THOROUGH=seed` starts from `thorough(seed)` instead.
fn fast_config_from_env() -> OptimizerConfig {
    let mut c = std::env::var("OPTIMIZER_CHECK_FAST_THOROUGH")
        .ok()
        .map_or_else(OptimizerConfig::default, |v| {
            OptimizerConfig::thorough(v.parse().expect("OPTIMIZER_CHECK_FAST_THOROUGH"))
        });
    set("OPTIMIZER_GRIDS", &mut c.grids);
    set("OPTIMIZER_RESTARTS", &mut c.restarts);
    set("OPTIMIZER_RANDOM_RESTARTS", &mut c.random_restarts);
    set("OPTIMIZER_POLISHED_STARTS", &mut c.polished_starts);
    set("OPTIMIZER_MOVING_GRIDS", &mut c.moving_grids);
    set("OPTIMIZER_FINE_POLISHES", &mut c.moving_fine_polishes);
    set("OPTIMIZER_GRID_STEP", &mut c.grid_step_m);
    set("OPTIMIZER_POLISH_MAX_STEP", &mut c.polish_max_step_m);
    set("OPTIMIZER_MOVING_GRID_STEP", &mut c.moving_grid_step_m);
    set("OPTIMIZER_MOVING_EXACT_STEP", &mut c.moving_exact_step_m);
    set(
        "OPTIMIZER_MOVING_PLAIN_SPACING",
        &mut c.moving_plain_spacing_m,
    );
    c
}

/// `field` set from the environment variable `name`, when it is set.
fn set<T: std::str::FromStr>(name: &str, field: &mut T)
where
    T::Err: std::fmt::Debug,
{
    if let Ok(v) = std::env::var(name) {
        *field = v.parse().expect(name);
    }
}

fn main() {
    let args: Vec<usize> = std::env::args()
        .skip(1)
        .map(|a| {
            a.parse()
                .expect("numbers: problems runs threads max_obstacles")
        })
        .collect();
    let count = args.first().copied().unwrap_or(200);
    let runs = args.get(1).copied().unwrap_or(20) as u64;
    let threads = args.get(2).copied().unwrap_or(2).max(1);
    let max_obstacles = args.get(3).copied().unwrap_or(8);
    // OPTIMIZER_CHECK_MOVING=1: the problems of tests/optimizer.rs's moving
    // test (1..=max_obstacles obstacles, most moving, timed to meet the walker).
    let problems = if std::env::var_os("OPTIMIZER_CHECK_MOVING").is_some() {
        moving_obstacle_problems(count, 42, max_obstacles.max(1))
    } else {
        several_obstacle_problems(count, 42, max_obstacles)
    };
    let fast_config = fast_config_from_env();
    let cache = std::env::var_os("OPTIMIZER_CHECK_CACHE").map(std::path::PathBuf::from);
    let cache_key = format!("{count} {runs} {max_obstacles}");
    let cached: Option<Vec<f64>> = cache
        .as_ref()
        .and_then(|p| std::fs::read_to_string(p).ok())
        .and_then(|text| {
            let mut lines = text.lines();
            (lines.next() == Some(cache_key.as_str()))
                .then(|| lines.map(|l| l.parse().expect("cached total")).collect())
        });
    let started = Instant::now();
    // (index, fast total, fast ms, reference total)
    let mut rows: Vec<(usize, f64, f64, f64)> = std::thread::scope(|s| {
        let handles: Vec<_> = (0..threads)
            .map(|t| {
                let problems = &problems;
                let cached = cached.as_ref();
                let fast_config = &fast_config;
                s.spawn(move || {
                    let mut rows = Vec::new();
                    for (i, (scene, p)) in problems.iter().enumerate().skip(t).step_by(threads) {
                        let t0 = Instant::now();
                        let fast = optimize(scene, p, &[], fast_config);
                        let ms = t0.elapsed().as_secs_f64() * 1e3;
                        let best = cached.map_or_else(|| reference(scene, p, runs).total, |c| c[i]);
                        rows.push((i, fast.total, ms, best));
                    }
                    rows
                })
            })
            .collect();
        handles
            .into_iter()
            .flat_map(|h| h.join().unwrap())
            .collect()
    });
    rows.sort_by_key(|r| r.0);
    if let Some(path) = std::env::var_os("OPTIMIZER_CHECK_DUMP") {
        let text: String = rows.iter().map(|r| format!("{:e}\n", r.1)).collect();
        std::fs::write(path, text).expect("writing the fast totals");
    }
    if let (Some(path), None) = (&cache, &cached) {
        let mut text = cache_key.clone();
        for r in &rows {
            text.push_str(&format!("\n{:e}", r.3));
        }
        std::fs::write(path, text).expect("writing the reference cache");
    }
    let mut fails = 0;
    let mut better_or_equal = 0;
    let mut worst_rel: f64 = 0.0;
    let mut worst_abs: f64 = 0.0;
    for &(i, fast, _, best) in &rows {
        let gap = best - fast;
        worst_abs = worst_abs.max(gap);
        worst_rel = worst_rel.max(gap / best.abs().max(1e-12));
        if gap <= 1e-12 {
            better_or_equal += 1;
        }
        if gap > tolerance(best) {
            fails += 1;
            let (scene, p) = &problems[i];
            println!(
                "FAIL problem {i}: fast {fast:.6} best {best:.6} gap {gap:.6}  {scene:?} {p:?}"
            );
        }
    }
    println!("obstacles  problems  within  largest gap (% of |best|)  mean ms");
    for k in 0..=max_obstacles {
        let of_k: Vec<_> = rows
            .iter()
            .filter(|r| problems[r.0].0.obstacles().len() == k)
            .collect();
        if of_k.is_empty() {
            continue;
        }
        let within = of_k.iter().filter(|r| r.3 - r.1 <= tolerance(r.3)).count();
        let gap = of_k
            .iter()
            .map(|r| (r.3 - r.1) / r.3.abs().max(1e-12))
            .fold(0.0f64, f64::max);
        let mean = of_k.iter().map(|r| r.2).sum::<f64>() / of_k.len() as f64;
        println!(
            "{k:>9}  {:>8}  {within:>6}  {:>25.4}  {mean:>7.2}",
            of_k.len(),
            100.0 * gap
        );
    }
    let mut ms: Vec<f64> = rows.iter().map(|r| r.2).collect();
    ms.sort_by(f64::total_cmp);
    let mean = ms.iter().sum::<f64>() / ms.len() as f64;
    println!("problems: {count}, thorough runs per problem: {runs}");
    println!("within tolerance: {} / {count}", count - fails);
    println!("fast ≥ best of thorough runs (to 1e-12): {better_or_equal} / {count}");
    println!(
        "largest gap: {worst_abs:.3e} absolute, {:.4} % of |best|",
        100.0 * worst_rel
    );
    println!(
        "fast query time (ms, while the other thread also runs): mean {mean:.2}, median {:.2}, max {:.2}",
        ms[ms.len() / 2],
        ms[ms.len() - 1]
    );
    println!("wall time: {:.1} s", started.elapsed().as_secs_f64());
    if fails > 0 {
        std::process::exit(1);
    }
}
