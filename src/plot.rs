//! Drawings of a scene and its paths (SVG or PNG, by the output's extension):
//! the corridor to scale, walls, start and goal lines, every obstacle shaded
//! by its danger (numbered by its place in the list when there are several),
//! and each path in its own colour with a legend.
//!
//! Used by `pedplan plot` and by the evaluation report's figures.

use std::path::Path as FsPath;

use anyhow::{Context, Result, bail};
use plotters::coord::Shift;
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use crate::scene::{GOAL_Y_M, Obstacle, START_Y_M, Scene, WALL_X_M};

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
///
/// Back to front: the corridor's axes, walls, start and goal lines, the
/// obstacles, the paths, the start and goal markers, the obstacles' index
/// badges; then the legend beside the corridor.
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
    let mut chart = corridor_chart(&area, title)?;
    draw_walls_and_lines(&mut chart)?;
    // A moving obstacle is drawn where it is when the walker on the straight
    // line comes nearest to it, with its track while the walker may be in
    // the corridor.
    let obstacles: Vec<Obstacle> = scene
        .obstacles()
        .iter()
        .map(|o| Obstacle {
            center: o.center_at(scene.straight_line_conflict_s(o)),
            ..*o
        })
        .collect();
    let obstacles = &obstacles[..];
    draw_tracks(&mut chart, scene)?;
    draw_obstacles(&mut chart, obstacles)?;
    let mut legend = obstacle_legend(scene, obstacles);
    legend.extend(draw_paths(&mut chart, paths)?);
    draw_start_and_goal(&mut chart, scene)?;
    if obstacles.len() > 1 {
        draw_badges(root, &chart, obstacles)?;
    }
    draw_legend(&legend_area, &legend)
}

/// A chart in corridor metres, one metre of margin around walls, start and goal lines.
type CorridorChart<'a, DB> = ChartContext<'a, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

/// One entry of the legend: its label, colour and how it is drawn.
type LegendEntry = (String, RGBColor, LegendKind);

/// The chart of the corridor in `area`, its title fitted, axes and grid drawn.
fn corridor_chart<'a, DB: DrawingBackend>(
    area: &'a DrawingArea<DB, Shift>,
    title: &str,
) -> Result<CorridorChart<'a, DB>>
where
    DB::ErrorType: 'static,
{
    let (title, title_px) = fitted_title(area, title);
    let mut chart = ChartBuilder::on(area)
        .caption(title, ("sans-serif", title_px))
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
    Ok(chart)
}

/// The walls, and the start and goal lines with their labels.
fn draw_walls_and_lines<DB: DrawingBackend>(chart: &mut CorridorChart<DB>) -> Result<()>
where
    DB::ErrorType: 'static,
{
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
    Ok(())
}

/// Every obstacle, shaded by its danger: all the discs first, then all the
/// outlines, so that where discs overlap each one's edge still shows.
fn draw_obstacles<DB: DrawingBackend>(
    chart: &mut CorridorChart<DB>,
    obstacles: &[Obstacle],
) -> Result<()>
where
    DB::ErrorType: 'static,
{
    let rings: Vec<Vec<(f64, f64)>> = obstacles.iter().map(ring).collect();
    for (o, ring) in obstacles.iter().zip(&rings) {
        chart
            .draw_series(std::iter::once(Polygon::new(
                ring.clone(),
                danger_shade(o.danger).filled(),
            )))
            .map_err(err)?;
    }
    for ring in &rings {
        chart
            .draw_series(LineSeries::new(
                ring.iter().copied(),
                OBSTACLE_COLOR.stroke_width(1),
            ))
            .map_err(err)?;
    }
    Ok(())
}

/// Each moving obstacle's track (dotted): its centre from the departure
/// until the longest path would end.
fn draw_tracks<DB: DrawingBackend>(chart: &mut CorridorChart<DB>, scene: &Scene) -> Result<()>
where
    DB::ErrorType: 'static,
{
    let clock = scene.clock();
    let end = clock.depart_s + crate::reward::LONGEST_PATH_M / clock.speed_mps;
    for o in scene.obstacles().iter().filter(|o| o.is_moving()) {
        let (a, b) = (o.center_at(clock.depart_s), o.center_at(end));
        chart
            .draw_series(DashedLineSeries::new(
                [(a.x, a.y), (b.x, b.y)],
                3,
                5,
                OBSTACLE_COLOR.stroke_width(1),
            ))
            .map_err(err)?;
    }
    Ok(())
}

/// An obstacle's outline as a closed polygon of 96 sides.
fn ring(o: &Obstacle) -> Vec<(f64, f64)> {
    (0..=96)
        .map(|k| {
            let a = k as f64 / 96.0 * std::f64::consts::TAU;
            (
                o.center.x + o.radius_m * a.cos(),
                o.center.y + o.radius_m * a.sin(),
            )
        })
        .collect()
}

/// The obstacles' legend entries, numbered by their place in the list when
/// there are several.
fn obstacle_legend(scene: &Scene, obstacles: &[Obstacle]) -> Vec<LegendEntry> {
    let several = obstacles.len() > 1;
    obstacles
        .iter()
        .enumerate()
        .map(|(i, o)| {
            let name = if several {
                format!("obstacle {i}")
            } else {
                "obstacle".to_string()
            };
            (
                if o.is_moving() {
                    // Shorter, to fit the legend: its speed, and the time
                    // it is drawn at.
                    format!(
                        "{name}: r={:.1}, d={:.1}, {:.1} m/s, t={:.1} s",
                        o.radius_m,
                        o.danger,
                        o.velocity.norm(),
                        scene.straight_line_conflict_s(&scene.obstacles()[i])
                    )
                } else if several {
                    format!("{name}: r={:.2} m, danger={:.2}", o.radius_m, o.danger)
                } else {
                    format!("obstacle r={:.2} m, danger={:.2}", o.radius_m, o.danger)
                },
                OBSTACLE_COLOR,
                LegendKind::Disc(danger_shade(o.danger)),
            )
        })
        .collect()
}

/// Each path in its colour, solid or dashed, its points marked if asked;
/// returns their legend entries.
fn draw_paths<DB: DrawingBackend>(
    chart: &mut CorridorChart<DB>,
    paths: &[PlotPath],
) -> Result<Vec<LegendEntry>>
where
    DB::ErrorType: 'static,
{
    let mut legend = Vec::new();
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
    Ok(legend)
}

/// The start and goal markers, labelled S and G.
fn draw_start_and_goal<DB: DrawingBackend>(
    chart: &mut CorridorChart<DB>,
    scene: &Scene,
) -> Result<()>
where
    DB::ErrorType: 'static,
{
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
    Ok(())
}

/// Each obstacle's index (its place in the request's list) on a white
/// badge at its centre, above the paths so that it stays readable.
fn draw_badges<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    chart: &CorridorChart<DB>,
    obstacles: &[Obstacle],
) -> Result<()>
where
    DB::ErrorType: 'static,
{
    for (i, o) in obstacles.iter().enumerate() {
        // Backend pixels, made relative to `root` (a tile of a larger figure, perhaps).
        let (px, py) = chart.backend_coord(&(o.center.x, o.center.y));
        let (bx, by) = root.get_base_pixel();
        draw_badge(root, (px - bx, py - by), i)?;
    }
    Ok(())
}

/// The legend, one entry a row, beside the corridor.
fn draw_legend<DB: DrawingBackend>(
    legend_area: &DrawingArea<DB, Shift>,
    legend: &[LegendEntry],
) -> Result<()>
where
    DB::ErrorType: 'static,
{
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
            LegendKind::Disc(shade) => {
                legend_area
                    .draw(&Circle::new((20, y), 9, shade.filled()))
                    .map_err(err)?;
                legend_area
                    .draw(&Circle::new((20, y), 9, color.stroke_width(1)))
                    .map_err(err)?;
            }
        }
        legend_area
            .draw(&Text::new(label.clone(), (40, y - 7), ("sans-serif", 13)))
            .map_err(err)?;
    }
    Ok(())
}

/// Width of the legend column, pixels.
const LEGEND_PX: u32 = 260;

/// The caption at the largest size from 18 px down to 12 px at which it fits
/// the width of `area` (a scene with many obstacles has a long one), cut
/// short with "…" if it does not fit even at 12 px.
fn fitted_title<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, title: &str) -> (String, u32) {
    let room = area.dim_in_pixel().0.saturating_sub(20);
    let fits = |text: &str, px: u32| {
        area.estimate_text_size(text, &("sans-serif", px).into_text_style(area))
            .map_or(true, |(w, _)| w <= room)
    };
    for px in [18, 16, 14, 12] {
        if fits(title, px) {
            return (title.to_string(), px);
        }
    }
    let mut chars: Vec<char> = title.chars().collect();
    while chars.pop().is_some() {
        let head: String = chars.iter().collect();
        let cut = format!("{}…", head.trim_end_matches([',', ' ']));
        if fits(&cut, 12) {
            return (cut, 12);
        }
    }
    (String::new(), 12)
}

/// How a legend entry is drawn.
enum LegendKind {
    Line,
    Dashed,
    /// An obstacle, by its shade.
    Disc(RGBAColor),
}

/// Outline of the obstacles.
const OBSTACLE_COLOR: RGBColor = RGBColor(139, 0, 0);

/// An obstacle's shade, as in the path viewer: from a faint yellow at
/// danger 0 to a strong red at danger 1 (hue 50° → 0°, opacity 0.2 → 0.8),
/// so that dangers close to each other still look different.
fn danger_shade(danger: f64) -> RGBAColor {
    let d = danger.clamp(0.0, 1.0);
    // HSL(50 − 50·d, 90 %, 50 %) in RGB: red is full, green falls with the hue.
    let (l, s) = (0.5, 0.9);
    let c = (1.0 - (2.0 * l - 1.0_f64).abs()) * s;
    let m = l - c / 2.0;
    let h = (50.0 - 50.0 * d) / 60.0;
    let to_u8 = |v: f64| ((v + m) * 255.0).round() as u8;
    RGBColor(to_u8(c), to_u8(c * h), to_u8(0.0)).mix(0.2 + 0.6 * d)
}

/// An obstacle's index on a small white disc with a dark red rim, centred
/// at pixel `at` of `root`.
fn draw_badge<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    at: (i32, i32),
    index: usize,
) -> Result<()>
where
    DB::ErrorType: 'static,
{
    let r = if index >= 10 { 10 } else { 9 };
    root.draw(&Circle::new(at, r, WHITE.mix(0.9).filled()))
        .map_err(err)?;
    root.draw(&Circle::new(at, r, RGBColor(139, 0, 0).stroke_width(1)))
        .map_err(err)?;
    let style = ("sans-serif", 13)
        .into_font()
        .style(FontStyle::Bold)
        .color(&RGBColor(90, 0, 0))
        .pos(Pos::new(HPos::Center, VPos::Center));
    root.draw(&Text::new(format!("{index}"), at, style))
        .map_err(err)?;
    Ok(())
}

fn err<E: std::error::Error + Send + Sync + 'static>(e: E) -> anyhow::Error {
    anyhow::Error::new(e).context("drawing the plot")
}
