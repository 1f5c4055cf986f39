//! The reward curve of a training run as an image (the paper's Figure 3).

use std::path::Path as FsPath;

use anyhow::{Result, anyhow};
use plotters::prelude::*;

use super::ppo::LogRow;

/// Draws mean reward (stochastic rollouts and deterministic action) against
/// environment steps, PNG or SVG by the file's extension.
pub fn draw_reward_curve(path: &FsPath, log: &[LogRow], title: &str) -> Result<()> {
    let svg = path.extension().is_some_and(|e| e == "svg");
    if svg {
        let root = SVGBackend::new(path, (900, 540)).into_drawing_area();
        draw(root, log, title)
    } else {
        let root = BitMapBackend::new(path, (900, 540)).into_drawing_area();
        draw(root, log, title)
    }
}

fn draw<DB: DrawingBackend>(
    root: DrawingArea<DB, plotters::coord::Shift>,
    log: &[LogRow],
    title: &str,
) -> Result<()>
where
    DB::ErrorType: 'static,
{
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| anyhow!("drawing the reward curve: {e}");
    root.fill(&WHITE).map_err(err)?;
    let x_max = log.last().map_or(1, |r| r.global_step) as f64 / 1e6;
    let ys = log
        .iter()
        .flat_map(|r| [r.mean_reward, r.deterministic_reward])
        .filter(|y| y.is_finite());
    let (lo, hi) = ys.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), y| {
        (a.min(y), b.max(y))
    });
    let (lo, hi) = if lo.is_finite() {
        (lo, hi)
    } else {
        (-1.0, 0.0)
    };
    let pad = ((hi - lo) * 0.05).max(1e-3);
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 22))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(60)
        .build_cartesian_2d(0.0..x_max.max(1e-6), (lo - pad)..(hi + pad))
        .map_err(err)?;
    chart
        .configure_mesh()
        .x_desc("environment steps (millions)")
        .y_desc("mean cumulative reward")
        .draw()
        .map_err(err)?;
    chart
        .draw_series(LineSeries::new(
            log.iter()
                .map(|r| (r.global_step as f64 / 1e6, r.mean_reward)),
            BLUE.stroke_width(2),
        ))
        .map_err(err)?
        .label("rollout mean (stochastic policy)")
        .legend(|(x, y)| PathElement::new([(x, y), (x + 20, y)], BLUE.stroke_width(2)));
    chart
        .draw_series(LineSeries::new(
            log.iter()
                .map(|r| (r.global_step as f64 / 1e6, r.deterministic_reward)),
            RED.stroke_width(2),
        ))
        .map_err(err)?
        .label("deterministic action")
        .legend(|(x, y)| PathElement::new([(x, y), (x + 20, y)], RED.stroke_width(2)));
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::LowerRight)
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .draw()
        .map_err(err)?;
    root.present().map_err(err)?;
    Ok(())
}
