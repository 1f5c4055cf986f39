//! Where a policy loses reward against the optimiser on the held-out set:
//! regret and collisions by scene kind and personality.
//!
//! `cargo run --release --example regret_breakdown -- models/default.onnx [queries]`
//! (`PROBE_SEED=<n>` draws the held-out queries with another seed;
//! `PROBE_MOVING=1` takes the held-out set with moving obstacles).
use pedplan::eval::{HELD_OUT_SEED, held_out_moving_set, held_out_set, optimum_paths};
use pedplan::path::{Path, straight_free_nodes};
use pedplan::plan::PolicyPlanner;
use pedplan::reward::{evaluate, total_reward};

fn main() -> anyhow::Result<()> {
    let args: Vec<String> = std::env::args().collect();
    let model = std::path::PathBuf::from(args.get(1).map_or("models/default.onnx", |s| s));
    let n: usize = args.get(2).map_or(Ok(1000), |s| s.parse())?;
    let (runtime, id, card) = pedplan::eval::load_model(&model, None)?;
    let seed = std::env::var("PROBE_SEED")
        .ok()
        .map_or(HELD_OUT_SEED, |s| s.parse().unwrap());
    let queries = if std::env::var_os("PROBE_MOVING").is_some() {
        held_out_moving_set(n, seed, &card.weight_ranges)
    } else {
        held_out_set(n, seed, &card.weight_ranges)
    };
    let pol = runtime.plan(Some(&id), &queries)?.1;
    let opt = optimum_paths(&queries, &pol);
    // group -> (count, sum regret, sum best gain, collisions, dangerous)
    let mut groups: std::collections::BTreeMap<String, (usize, f64, f64, usize, usize)> =
        Default::default();
    let mut worst = Vec::new();
    for (i, ((s, p), (u, o))) in queries.iter().zip(pol.iter().zip(&opt)).enumerate() {
        let r = total_reward(s, p, u);
        let ro = total_reward(s, p, o);
        let rs = total_reward(s, p, &straight_free_nodes(s));
        let m = evaluate(s, p, &Path::from_free_nodes(s, u).unwrap()).metrics;
        let mo = evaluate(s, p, &Path::from_free_nodes(s, o).unwrap()).metrics;
        // Collisions as docs/model.md §8.3 counts them: with an obstacle of
        // danger >= 0.3 that the optimum stays clear of.
        let avoidable: Vec<usize> = (0..s.obstacles().len())
            .filter(|&k| s.obstacles()[k].danger >= 0.3 && mo.obstacle_clearances_m[k] >= 0.0)
            .collect();
        let dang = !avoidable.is_empty();
        let coll = avoidable.iter().any(|&k| m.obstacle_clearances_m[k] < 0.0);
        if coll {
            let rho = pedplan::policy::observation::weight_ratios(&p.weights).unwrap();
            let round = |v: &[f64]| {
                v.iter()
                    .map(|x| (x * 100.0).round() / 100.0)
                    .collect::<Vec<_>>()
            };
            println!(
                "COLL #{i} clearances {:?} opt clearances {:?} dangers {:?} speeds {:?} rho_obs {:.2} regret {:.4}",
                round(&m.obstacle_clearances_m),
                round(&mo.obstacle_clearances_m),
                s.obstacles().iter().map(|o| o.danger).collect::<Vec<_>>(),
                round(
                    &s.obstacles()
                        .iter()
                        .map(|o| o.velocity.norm())
                        .collect::<Vec<_>>()
                ),
                rho[4],
                ro - r
            );
        }
        let kind = format!("{} obstacles", s.obstacles().len());
        let pers = if i % 2 == 0 { "preset" } else { "random" };
        let rho = pedplan::policy::observation::weight_ratios(&p.weights).unwrap();
        let rho_obs = format!("rho_obstacle {:.0}-", rho[4].floor());
        let rho_b = format!("rho_boundary {:.0}-", rho[3].floor());
        for g in [
            kind.clone(),
            pers.to_string(),
            format!("{kind} / {pers}"),
            rho_obs,
            rho_b,
            "all".into(),
        ] {
            let e = groups.entry(g).or_default();
            e.0 += 1;
            e.1 += ro - r;
            e.2 += ro - rs;
            e.3 += coll as usize;
            e.4 += dang as usize;
        }
        worst.push((ro - r, i, coll, kind, rho, *u, *o));
    }
    let total_gain = groups["all"].2;
    println!(
        "{:<40} {:>5} {:>10} {:>10} {:>10} {:>6}",
        "group", "n", "regret", "share_lost", "gain", "coll"
    );
    for (g, (c, reg, gain, coll, dang)) in &groups {
        println!(
            "{g:<40} {c:>5} {:>10.4} {:>9.2}% {:>10.3} {coll}/{dang}",
            reg / *c as f64,
            100.0 * reg / total_gain,
            gain
        );
    }
    worst.sort_by(|a, b| b.0.total_cmp(&a.0));
    for (reg, i, coll, kind, rho, u, o) in worst.iter().take(15) {
        let (s, _) = &queries[*i];
        println!(
            "#{i} regret {reg:.4} coll {coll} {kind} rho {:?} start {:.2} goal {:.2} obs {:?}",
            rho.map(|v| (v * 100.0).round() / 100.0),
            s.start().x,
            s.goal().x,
            s.obstacles()
                .iter()
                .map(|o| (o.center.x, o.center.y, o.radius_m, o.danger))
                .collect::<Vec<_>>()
        );
        println!(
            "   pol {:?}\n   opt {:?}",
            u.map(|v| (v * 100.0).round() / 100.0),
            o.map(|v| (v * 100.0).round() / 100.0)
        );
    }
    Ok(())
}
