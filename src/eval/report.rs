//! The written results of an evaluation: the Markdown report
//! (docs/evaluation.md), one function a section, and the plain-text summary
//! for the terminal.

use super::behaviours::Behaviour;
use super::held_out::{
    COLLISION_DANGER, CROWDED_OBSTACLES, HELD_OUT_MAX_OBSTACLES, HELD_OUT_MOVING_PROBABILITY,
    HeldOut, Summary,
};

/// A plain-text report of a comparison and the behaviours (for the terminal).
pub fn summary_text(h: &HeldOut, checks: &[Behaviour]) -> String {
    let mut s = format!(
        "{} held-out queries ({} with an avoidable obstacle of danger >= 0.3)\n{:<10} {:>11} {:>11} {:>11} {:>9} {:>10}\n",
        h.queries,
        h.dangerous_scenes,
        "planner",
        "mean R",
        "mean regret",
        "p95 regret",
        "captured",
        "collisions"
    );
    for (name, x) in [
        ("policy", &h.policy),
        ("optimizer", &h.optimizer),
        ("straight", &h.straight),
        ("sfm", &h.sfm),
    ] {
        let x = &x.all;
        s.push_str(&format!(
            "{name:<10} {:>11.4} {:>11.4} {:>11.4} {:>8.1}% {:>9.2}%\n",
            x.mean_reward,
            x.mean_regret,
            x.p95_regret,
            x.captured_share * 100.0,
            x.collision_rate * 100.0
        ));
    }
    if h.by_motion[1].0 > 0 {
        s.push_str("policy by motion:\n");
        for (name, x, (n, d)) in motion_groups(h) {
            s.push_str(&format!(
                "  {name}: {n:>4} queries, captured {:>5.1}%, mean regret {:.4}, collisions {:.2}% of {d}\n",
                x.captured_share * 100.0,
                x.mean_regret,
                x.collision_rate * 100.0
            ));
        }
    }
    s.push_str("policy by obstacle count:\n");
    for (c, (x, (n, d))) in h.policy.by_count.iter().zip(&h.by_count).enumerate() {
        if *n == 0 {
            continue;
        }
        s.push_str(&format!(
            "  {c} obstacles: {n:>4} queries, captured {:>5.1}%, mean regret {:.4}, collisions {:.2}% of {d}\n",
            x.captured_share * 100.0,
            x.mean_regret,
            x.collision_rate * 100.0
        ));
    }
    s.push_str(&summary_text_checks(checks));
    s
}

/// The behaviours' verdicts, a line each (for the terminal).
pub fn summary_text_checks(checks: &[Behaviour]) -> String {
    let mut s = String::new();
    for c in checks {
        s.push_str(&format!(
            "[{}] {}: {}\n",
            if c.passed { "pass" } else { "FAIL" },
            c.name,
            c.detail
        ));
    }
    s
}

/// What a report is about: the model, the command that wrote it and the
/// held-out set's seed.
pub struct ReportSource<'a> {
    pub model_label: &'a str,
    pub command: &'a str,
    pub seed: u64,
}

/// The policy's summaries of the still scenes and of those with a moving
/// obstacle, with their sizes.
fn motion_groups(h: &HeldOut) -> [(&'static str, &Summary, (usize, usize)); 2] {
    [
        ("still scenes", &h.policy.by_motion[0], h.by_motion[0]),
        (
            "with a moving obstacle",
            &h.policy.by_motion[1],
            h.by_motion[1],
        ),
    ]
}

/// The held-out comparisons of one evaluation.
pub struct HeldOutSets<'a> {
    /// The still scenes.
    pub still: &'a HeldOut,
    /// Scenes where obstacles move, for a model that reads motion.
    pub moving: Option<&'a HeldOut>,
    /// Scenes with more obstacles than the network's slots, for a model
    /// with `obstacle_windows`.
    pub crowded: Option<&'a HeldOut>,
}

/// The Markdown of `docs/evaluation.md`: the held-out sets, the behaviours
/// and the figures.
pub fn report_markdown(
    source: &ReportSource,
    sets: &HeldOutSets,
    checks: &[Behaviour],
    figures: &[(&str, String, String)],
    multi: &[(&str, [String; 3])],
    fig_rel_dir: &str,
) -> String {
    let h = sets.still;
    let mut s = held_out_method(source, h);
    s.push_str(&planner_table(h));
    s.push_str(&by_count_table(h));
    match sets.moving {
        Some(m) => {
            s.push_str(&moving_method(source, m));
            s.push_str(&planner_table(m));
            s.push_str(&by_count_table(m));
            s.push_str(&by_motion_table(m));
        }
        None => s.push_str(
            "\n## Held-out set with moving obstacles\n\nNot evaluated: this model's card does not declare `moving_obstacles`, so the server refuses it every query with a moving obstacle in the walker's way (docs/model.md §10.4).\n",
        ),
    }
    if let Some(c) = sets.crowded {
        s.push_str(&crowded_method(source, c));
        s.push_str(&planner_table(c));
        s.push_str(&by_count_table(c));
        s.push_str(&by_motion_table(c));
    }
    s.push_str(&behaviour_table(checks));
    s.push_str(&figure4_table(figures, fig_rel_dir));
    s.push_str(&multi_table(multi, fig_rel_dir));
    s
}

/// The opening: what was evaluated, by which command, and how the held-out
/// set and the measures are defined.
fn held_out_method(source: &ReportSource, h: &HeldOut) -> String {
    let ReportSource {
        model_label,
        command,
        seed,
    } = source;
    format!(
        "# Evaluation of the policy {model_label}\n\n\
         Written by `{command}` (docs/model.md §8, paper §7 and Figure 4). Re-run it to reproduce\n\
         every number and image on this page.\n\n\
         ## Held-out set\n\n\
         {} queries drawn with seed `{seed:#x}` (start and goal x uniform in [-5, 5]; the\n\
         obstacle count uniform in 0–{HELD_OUT_MAX_OBSTACLES}, each obstacle with centre x in [-5, 5], y in [-10, 8],\n\
         radius in [0.5, 2], danger in [0, 1], drawn independently, so they may overlap). Half the\n\
         personalities are the presets (keep-right included), half are drawn uniformly from the model\n\
         card's weight ranges, either walking side.\n\n\
         The policy is planned as the server plans it, through ONNX Runtime: the best of its\n\
         candidate paths by exact reward, and of their repairs where its card asks for them\n\
         (docs/model.md §7.1).\n\n\
         The optimiser (dynamic programming on grids, box-search polish and CEM restarts, seeded with\n\
         the policy's path, so regret ≥ 0) is the reference. Regret is `R_best − R`, `R_best` the better\n\
         of the optimiser's and the policy's; the captured share is `Σ(R − R_straight) / Σ(R_best − R_straight)`.\n\
         A collision (docs/model.md §8.3) is a sample strictly inside an obstacle of danger ≥ {COLLISION_DANGER}\n\
         that the best known path stays clear of; the rate is over the {} queries that have such an\n\
         obstacle (where every good path must cross one, crossing the least bad one is right).\n\n",
        h.queries, h.dangerous_scenes
    )
}

/// The moving held-out set: how it differs from the still one.
fn moving_method(source: &ReportSource, h: &HeldOut) -> String {
    format!(
        "\n## Held-out set with moving obstacles\n\n\
         {} more queries from another stream of seed `{:#x}`, drawn as above, but each obstacle moves\n\
         with probability {HELD_OUT_MOVING_PROBABILITY} (docs/model.md §13): the walker leaves at a clock time in [0, 60] s\n\
         at 0.6–1.8 m/s, and a moving obstacle is timed to meet it: it crosses a point drawn as a still\n\
         obstacle's centre, in any direction, at a walker's 0.5–1.8 m/s, a cyclist's 2–6 or now and then\n\
         a vehicle's 6–12, when the straight-line walker reaches that height, give or take 3 m along its\n\
         track. Rewards, clearances and collisions are in space and time: each sample against where each\n\
         obstacle is when the walker gets there. {} queries have an avoidable dangerous obstacle.\n\n",
        h.queries, source.seed, h.dangerous_scenes
    )
}

/// The crowded held-out set: how it differs from the moving one.
fn crowded_method(source: &ReportSource, h: &HeldOut) -> String {
    format!(
        "\n## Held-out set with more obstacles than the network's slots\n\n\
         {} more queries from two more streams of seed `{:#x}`, each scene with {}–{} obstacles\n\
         (uniformly): the first half drawn as the still set, the second as the moving set (each\n\
         obstacle moving with probability {HELD_OUT_MOVING_PROBABILITY}). The network sees four; the policy plans such a scene through\n\
         its windows of four consecutive obstacles, fused by the whole scene's exact reward\n\
         (docs/model.md §7.1, \"More obstacles than slots\"). {} queries have an avoidable dangerous obstacle.\n\n",
        h.queries,
        source.seed,
        CROWDED_OBSTACLES.start(),
        CROWDED_OBSTACLES.end(),
        h.dangerous_scenes
    )
}

/// The policy and the SFM on still scenes and on scenes with a moving obstacle.
fn by_motion_table(h: &HeldOut) -> String {
    let mut s = String::from(
        "\n### Still scenes and scenes with a moving obstacle\n\n| scenes | queries | with an avoidable dangerous obstacle | policy captured share | policy mean regret | policy collisions | SFM captured share | SFM collisions |\n|---|---:|---:|---:|---:|---:|---:|---:|\n",
    );
    for (k, (name, p, (n, d))) in motion_groups(h).into_iter().enumerate() {
        let f = &h.sfm.by_motion[k];
        s.push_str(&format!(
            "| {name} | {n} | {d} | {:.1} % | {:.4} | {:.2} % | {:.1} % | {:.2} % |\n",
            p.captured_share * 100.0,
            p.mean_regret,
            p.collision_rate * 100.0,
            f.captured_share * 100.0,
            f.collision_rate * 100.0
        ));
    }
    s
}

/// Every planner over the whole held-out set.
fn planner_table(h: &HeldOut) -> String {
    let mut s = String::from(
        "| planner | mean reward | mean regret | 95th pct regret | captured share | collision rate |\n\
         |---|---:|---:|---:|---:|---:|\n",
    );
    for (name, x) in [
        ("policy", &h.policy),
        ("optimizer", &h.optimizer),
        ("straight line S→G", &h.straight),
        ("SFM", &h.sfm),
    ] {
        let x = &x.all;
        s.push_str(&format!(
            "| {name} | {:.4} | {:.4} | {:.4} | {:.1} % | {:.2} % |\n",
            x.mean_reward,
            x.mean_regret,
            x.p95_regret,
            x.captured_share * 100.0,
            x.collision_rate * 100.0
        ));
    }
    s
}

/// The policy and the SFM by obstacle count.
fn by_count_table(h: &HeldOut) -> String {
    let mut s = String::from(
        "\n### By obstacle count\n\n| obstacles | queries | with an avoidable dangerous obstacle | policy captured share | policy mean regret | policy collisions | SFM captured share | SFM collisions |\n|---:|---:|---:|---:|---:|---:|---:|---:|\n",
    );
    for (c, ((p, f), (n, d))) in h
        .policy
        .by_count
        .iter()
        .zip(&h.sfm.by_count)
        .zip(&h.by_count)
        .enumerate()
    {
        if *n == 0 {
            continue;
        }
        s.push_str(&format!(
            "| {c} | {n} | {d} | {:.1} % | {:.4} | {:.2} % | {:.1} % | {:.2} % |\n",
            p.captured_share * 100.0,
            p.mean_regret,
            p.collision_rate * 100.0,
            f.captured_share * 100.0,
            f.collision_rate * 100.0
        ));
    }
    s
}

/// The behaviours of docs/model.md §8 and their verdicts.
fn behaviour_table(checks: &[Behaviour]) -> String {
    let mut s = String::from(
        "\n## Behaviours of docs/model.md §8 and §13 (default personality, keep-left)\n\n| behaviour | result | numbers |\n|---|---|---|\n",
    );
    for c in checks {
        s.push_str(&format!(
            "| {} | {} | {} |\n",
            c.name,
            if c.passed { "pass" } else { "**FAIL**" },
            c.detail
        ));
    }
    s
}

/// Figure 4's panels, policy beside SFM.
fn figure4_table(figures: &[(&str, String, String)], fig_rel_dir: &str) -> String {
    let mut s = String::from(
        "\n## Figure 4: policy (left) and SFM (right)\n\n| policy | SFM |\n|---|---|\n",
    );
    for (title, pol, sfm) in figures {
        s.push_str(&format!(
            "| ![{title}: policy]({fig_rel_dir}/{pol}) | ![{title}: SFM]({fig_rel_dir}/{sfm}) |\n"
        ));
    }
    s
}

/// The several-obstacle panels, policy, optimiser and SFM; nothing without panels.
fn multi_table(multi: &[(&str, [String; 3])], fig_rel_dir: &str) -> String {
    if multi.is_empty() {
        return String::new();
    }
    let mut s = String::from(
        "\n## Several and moving obstacles: policy, optimiser and SFM\n\nDefault personality, keep-left. A moving obstacle is drawn where it is when the straight-line walker comes nearest to it, its track dotted.\n\n| policy | optimiser | SFM |\n|---|---|---|\n",
    );
    for (title, [pol, opt, sfm]) in multi {
        s.push_str(&format!(
            "| ![{title}: policy]({fig_rel_dir}/{pol}) | ![{title}: optimiser]({fig_rel_dir}/{opt}) | ![{title}: SFM]({fig_rel_dir}/{sfm}) |\n"
        ));
    }
    s
}
