//! The report's images: Figure 4's panels (a)–(d), policy beside SFM, and
//! the several-obstacle panels, policy, optimiser and SFM each alone with its
//! reward in the legend.

use super::planners::{PlanFn, optimum_paths};
use super::scenes::{FigureScenes, multi_obstacle_scenes};
use crate::path::{FREE_NODES, Path};
use crate::personality::{Personality, Preset};
use crate::plot::{OPTIMIZER_COLOR, POLICY_COLOR, PlotPath, SFM_COLOR, draw_scene};
use crate::reward::evaluate;
use crate::scene::Scene;
use crate::sfm::{SfmParams, simulate};

/// One planner's 12-point path in `scene`, drawn alone into `fig_dir/file`
/// and labelled with its reward.
#[allow(clippy::too_many_arguments)]
fn draw_planned(
    fig_dir: &std::path::Path,
    file: &str,
    scene: &Scene,
    p: &Personality,
    who: &str,
    color: plotters::style::RGBColor,
    u: &[f64; FREE_NODES],
    title: &str,
) -> anyhow::Result<()> {
    let path = Path::from_free_nodes_unchecked(scene, u);
    let r = evaluate(scene, p, &path).reward.total;
    draw_scene(
        &fig_dir.join(file),
        scene,
        &[PlotPath {
            label: format!("{who} (R = {r:.3})"),
            color,
            points: path.nodes().iter().map(|q| (q.x, q.y)).collect(),
            dashed: false,
            markers: true,
        }],
        &format!("{title}: {who}"),
    )?;
    Ok(())
}

/// The SFM's trajectory in `scene`, drawn alone into `fig_dir/file` and
/// labelled with its reward.
fn draw_sfm(
    fig_dir: &std::path::Path,
    file: &str,
    scene: &Scene,
    p: &Personality,
    title: &str,
) -> anyhow::Result<()> {
    let sfm = simulate(scene, p.walking_side, &SfmParams::default());
    let rs = evaluate(scene, p, &sfm.path).reward.total;
    draw_scene(
        &fig_dir.join(file),
        scene,
        &[PlotPath {
            label: format!("SFM (R = {rs:.3})"),
            color: SFM_COLOR,
            points: sfm.trajectory.iter().map(|(q, _)| (q.x, q.y)).collect(),
            dashed: false,
            markers: false,
        }],
        &format!("{title}: SFM"),
    )?;
    Ok(())
}

/// Draws the Figure 4 panels (a)–(d) into `fig_dir`, two images a panel
/// (policy, SFM); returns `(panel, policy image, SFM image)` file names.
pub fn draw_figure4(
    fig_dir: &std::path::Path,
    policy: &PlanFn,
) -> anyhow::Result<Vec<(&'static str, String, String)>> {
    std::fs::create_dir_all(fig_dir)?;
    let p = Preset::Default.personality();
    let a_u = policy(&[(FigureScenes::scene_a(), p)])?[0];
    let fig = FigureScenes::new(&a_u);
    let panels = [
        ("a", "(a) no obstacle", fig.a),
        ("b", "(b) obstacle away from the path", fig.b),
        ("c", "(c) obstacle on the path, danger 0.1", fig.c),
        ("d", "(d) same obstacle, danger 1", fig.d),
    ];
    let scenes: Vec<(Scene, Personality)> = panels.iter().map(|(_, _, s)| (*s, p)).collect();
    let us = policy(&scenes)?;
    let mut out = Vec::new();
    for ((key, title, scene), u) in panels.iter().zip(&us) {
        let policy_file = format!("fig4{key}_policy.png");
        draw_planned(
            fig_dir,
            &policy_file,
            scene,
            &p,
            "policy",
            POLICY_COLOR,
            u,
            title,
        )?;
        let sfm_file = format!("fig4{key}_sfm.png");
        draw_sfm(fig_dir, &sfm_file, scene, &p, title)?;
        out.push((*title, policy_file, sfm_file));
    }
    Ok(out)
}

/// Draws the several-obstacle panels into `fig_dir`, three images a panel
/// (policy, optimiser, SFM), those with moving obstacles only for a policy
/// that reads `motion`; returns `(title, [files])`.
pub fn draw_multi_panels(
    fig_dir: &std::path::Path,
    policy: &PlanFn,
    motion: bool,
) -> anyhow::Result<Vec<(&'static str, [String; 3])>> {
    std::fs::create_dir_all(fig_dir)?;
    let p = Preset::Default.personality();
    let panels: Vec<_> = multi_obstacle_scenes()
        .into_iter()
        .filter(|(_, _, s)| motion || !s.has_moving_obstacles())
        .collect();
    let queries: Vec<(Scene, Personality)> = panels.iter().map(|(_, _, s)| (*s, p)).collect();
    let pol = policy(&queries)?;
    let opt = optimum_paths(&queries, &pol);
    let mut out = Vec::new();
    for (((key, title, scene), pu), ou) in panels.iter().zip(&pol).zip(&opt) {
        let mut files = Vec::new();
        for (who, u, color) in [
            ("policy", pu, POLICY_COLOR),
            ("optimizer", ou, OPTIMIZER_COLOR),
        ] {
            let file = format!("multi_{key}_{who}.png");
            draw_planned(fig_dir, &file, scene, &p, who, color, u, title)?;
            files.push(file);
        }
        let file = format!("multi_{key}_sfm.png");
        draw_sfm(fig_dir, &file, scene, &p, title)?;
        files.push(file);
        out.push((*title, files.try_into().expect("three images")));
    }
    Ok(out)
}
