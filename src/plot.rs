//! Drawings of a scene and its paths (SVG or PNG, by the output's extension):
//! the corridor to scale, walls, start and goal lines, the obstacle shaded by
//! its danger, and each path in its own colour with a legend.
//!
//! Used by `pedplan plot` and by the evaluation report's figures.

use std::path::Path as FsPath;

use anyhow::{Context, Result, bail};
use plotters::coord::Shift;
use plotters::prelude::*;

use crate::scene::{GOAL_Y_M, START_Y_M, Scene, WALL_X_M};

/// Colour of the policy's path.
pub const POLICY_COLOR: RGBColor = RGBColor(31, 119, 180);
/// Colour of the optimiser's path.
pub const OPTIMIZER_COLOR: RGBColor = RGBColor(44, 160, 44);
/// Colour of the SFM's trajectory and path.
pub const SFM_COLOR: RGBColor = RGBColor(255, 127, 14);
/// Colour of the straight line S→G.
pub const STRAIGHT_COLOR: RGBColor = RGBColor(150, 150, 150);

/// One polyline to draw.
#[derive(Debug, Clone)]
pub struct PlotPath {
    pub label: String,
    pub color: RGBColor,
    pub points: Vec<(f64, f64)>,
    /// Dashed (for trajectories and references) rather than solid.
    pub dashed: bool,
    /// Mark each point (for 12-point paths).
    pub markers: bool,
}

/// Pixels per metre of the drawing.
const SCALE_PX: f64 = 40.0;

/// Draws `scene` and `paths` to `out` (`.svg` or `.png`).
pub fn draw_scene(out: &FsPath, scene: &Scene, paths: &[PlotPath], title: &str) -> Result<()> {
    let width = ((2.0 * WALL_X_M + 2.0) * SCALE_PX) as u32 + 60 + LEGEND_PX;
    let height = ((GOAL_Y_M - START_Y_M + 2.0) * SCALE_PX) as u32 + 60;
    let ext = out
        .extension()
        .and_then(|e| e.to_str())
        .map(|e| e.to_ascii_lowercase());
    match ext.as_deref() {
        Some("svg") => {
            let root = SVGBackend::new(out, (width, height)).into_drawing_area();
            draw_on(&root, scene, paths, title)?;
            root.present()
                .with_context(|| format!("writing {}", out.display()))?;
        }
        Some("png") => {
            let root = BitMapBackend::new(out, (width, height)).into_drawing_area();
            draw_on(&root, scene, paths, title)?;
            root.present()
                .with_context(|| format!("writing {}", out.display()))?;
        }
        _ => bail!(
            "cannot tell the image format of {}: name the output *.svg or *.png",
            out.display()
        ),
    }
    Ok(())
}

/// Draws onto any plotters drawing area (so callers can tile panels).
pub fn draw_on<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    scene: &Scene,
    paths: &[PlotPath],
    title: &str,
) -> Result<()>
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE).map_err(err)?;
    let (w, _) = root.dim_in_pixel();
    let (area, legend_area) = root.split_horizontally(w.saturating_sub(LEGEND_PX));
    let mut legend: Vec<(String, RGBColor, LegendKind)> = Vec::new();
    let mut chart = ChartBuilder::on(&area)
        .caption(title, ("sans-serif", 18))
        .margin(10)
        .x_label_area_size(30)
        .y_label_area_size(40)
        .right_y_label_area_size(0)
        .build_cartesian_2d(
            -WALL_X_M - 1.0..WALL_X_M + 1.0,
            START_Y_M - 1.0..GOAL_Y_M + 1.0,
        )
        .map_err(err)?;
    chart
        .configure_mesh()
        .x_desc("x (m)")
        .y_desc("y (m)")
        .x_labels(8)
        .y_labels(12)
        .light_line_style(WHITE.mix(0.0))
        .bold_line_style(BLACK.mix(0.06))
        .draw()
        .map_err(err)?;
    // Walls, start and goal lines.
    for x in [-WALL_X_M, WALL_X_M] {
        chart
            .draw_series(LineSeries::new(
                [(x, START_Y_M - 1.0), (x, GOAL_Y_M + 1.0)],
                BLACK.stroke_width(3),
            ))
            .map_err(err)?;
    }
    for (y, label) in [(START_Y_M, "start line"), (GOAL_Y_M, "goal line")] {
        chart
            .draw_series(DashedLineSeries::new(
                [(-WALL_X_M, y), (WALL_X_M, y)],
                6,
                4,
                BLACK.mix(0.5).stroke_width(1),
            ))
            .map_err(err)?;
        chart
            .draw_series(std::iter::once(Text::new(
                label,
                (-WALL_X_M - 0.95, y + 0.45),
                ("sans-serif", 12),
            )))
            .map_err(err)?;
    }
    // Every obstacle, shaded by its danger, labelled with its index.
    let several = scene.obstacles().len() > 1;
    for (i, o) in scene.obstacles().iter().enumerate() {
        let ring: Vec<(f64, f64)> = (0..96)
            .map(|i| {
                let a = i as f64 / 96.0 * std::f64::consts::TAU;
                (
                    o.center.x + o.radius_m * a.cos(),
                    o.center.y + o.radius_m * a.sin(),
                )
            })
            .collect();
        let shade = RGBColor(214, 39, 40).mix(0.1 + 0.75 * o.danger);
        chart
            .draw_series(std::iter::once(Polygon::new(ring.clone(), shade.filled())))
            .map_err(err)?;
        if several {
            chart
                .draw_series(std::iter::once(Text::new(
                    format!("{i}"),
                    (o.center.x - 0.12, o.center.y + 0.25),
                    ("sans-serif", 13),
                )))
                .map_err(err)?;
        }
        legend.push((
            if several {
                format!("obstacle {i}: r={} m, danger={}", o.radius_m, o.danger)
            } else {
                format!("obstacle r={} m, danger={}", o.radius_m, o.danger)
            },
            RGBColor(214, 39, 40),
            LegendKind::Disc(0.1 + 0.75 * o.danger),
        ));
        let mut closed = ring;
        closed.push(closed[0]);
        chart
            .draw_series(LineSeries::new(
                closed,
                RGBColor(214, 39, 40).stroke_width(1),
            ))
            .map_err(err)?;
    }
    // Paths.
    for p in paths {
        let style = p.color.stroke_width(2);
        let color = p.color;
        if p.dashed {
            chart
                .draw_series(DashedLineSeries::new(p.points.clone(), 5, 4, style))
                .map_err(err)?;
            legend.push((p.label.clone(), color, LegendKind::Dashed));
        } else {
            chart
                .draw_series(LineSeries::new(p.points.clone(), style))
                .map_err(err)?;
            legend.push((p.label.clone(), color, LegendKind::Line));
        }
        if p.markers {
            chart
                .draw_series(
                    p.points
                        .iter()
                        .map(|&pt| Circle::new(pt, 3, color.filled())),
                )
                .map_err(err)?;
        }
    }
    // Start and goal.
    let (s, g) = (scene.start(), scene.goal());
    chart
        .draw_series([
            TriangleMarker::new((s.x, s.y), 8, BLACK.filled()),
            TriangleMarker::new((g.x, g.y), 8, RGBColor(214, 39, 40).filled()),
        ])
        .map_err(err)?;
    chart
        .draw_series([
            Text::new("S", (s.x + 0.25, s.y + 0.2), ("sans-serif", 14)),
            Text::new("G", (g.x + 0.25, g.y - 0.6), ("sans-serif", 14)),
        ])
        .map_err(err)?;
    // The legend, beside the corridor.
    for (i, (label, color, kind)) in legend.iter().enumerate() {
        let y = 50 + 24 * i as i32;
        match kind {
            LegendKind::Line => legend_area
                .draw(&PathElement::new([(8, y), (32, y)], color.stroke_width(2)))
                .map_err(err)?,
            LegendKind::Dashed => {
                for x in [8, 20] {
                    legend_area
                        .draw(&PathElement::new(
                            [(x, y), (x + 7, y)],
                            color.stroke_width(2),
                        ))
                        .map_err(err)?;
                }
            }
            LegendKind::Disc(alpha) => legend_area
                .draw(&Circle::new((20, y), 7, color.mix(*alpha).filled()))
                .map_err(err)?,
        }
        legend_area
            .draw(&Text::new(label.clone(), (40, y - 7), ("sans-serif", 13)))
            .map_err(err)?;
    }
    Ok(())
}

/// Width of the legend column, pixels.
const LEGEND_PX: u32 = 260;

/// How a legend entry is drawn.
enum LegendKind {
    Line,
    Dashed,
    Disc(f64),
}

fn err<E: std::error::Error + Send + Sync + 'static>(e: E) -> anyhow::Error {
    anyhow::Error::new(e).context("drawing the plot")
}
