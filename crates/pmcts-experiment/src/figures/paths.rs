//! A planner's path-and-estimate figure: the path over the ground truth (left), the samples over
//! the final estimate (right), and the colour bar of the field scale they share.

use crate::figures::backend::{DrawResult, PngBackend, draw_png, font};
use crate::figures::colours::field_colour;
use plotters::coord::Shift;
use plotters::prelude::*;
use pmcts_sim::record::MissionOutcome;
use std::error::Error;
use std::path::Path;

/// Draws the path-and-estimate figure of `outcome` (the trial of seed `seed_index`) to `path`,
/// its start marker and end arrow in the planner's `colour`.
pub(crate) fn draw_paths(
    path: &Path,
    outcome: &MissionOutcome,
    colour: RGBColor,
    seed_index: u64,
) -> DrawResult {
    draw_png(path, (1200, 560), |root| {
        root.fill(&WHITE)?;
        let root = root.titled(
            &format!(
                "{} (seed {seed_index}, {} samples)",
                outcome.planner,
                outcome.samples.len()
            ),
            font(24),
        )?;
        let (panels, scale_area) = root.split_horizontally(1080);
        let (left, right) = panels.split_horizontally(540);
        let finite = outcome
            .ground_truth
            .iter()
            .copied()
            .filter(|value| value.is_finite());
        let (low, high) = finite.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
            (lo.min(v), hi.max(v))
        });
        let (low, high) = if low <= high { (low, high) } else { (0.0, 1.0) };

        let mut truth = field_chart(&left, outcome.grid, "ground truth and path")?;
        draw_field(&mut truth, outcome, &outcome.ground_truth, low, high)?;
        let track: Vec<(f64, f64)> = outcome
            .path
            .iter()
            .map(|pose| (pose[0] / 1000.0, pose[1] / 1000.0))
            .collect();
        truth.draw_series(LineSeries::new(
            track.iter().copied(),
            BLACK.stroke_width(2),
        ))?;
        if let Some(start) = track.first() {
            truth.draw_series(std::iter::once(Circle::new(*start, 6, colour.filled())))?;
        }
        if let Some(end) = outcome.path.last() {
            let extent = ((outcome.grid.x_max - outcome.grid.x_min) / 1000.0).abs();
            truth.draw_series(std::iter::once(arrow(*end, 0.035 * extent, colour)))?;
        }

        let mut estimate = field_chart(&right, outcome.grid, "samples and final estimate")?;
        draw_field(&mut estimate, outcome, &outcome.final_mean, low, high)?;
        estimate.draw_series(
            outcome
                .samples
                .iter()
                .map(|sample| Cross::new((sample.x / 1000.0, sample.y / 1000.0), 3, BLACK)),
        )?;

        draw_colour_bar(&scale_area, low, high)?;
        Ok(())
    })
}

pub(crate) type FieldChart<'a> = ChartContext<
    'a,
    PngBackend,
    Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
>;

/// A chart over `grid`'s extent in km, captioned, with its axes.
pub(crate) fn field_chart<'a>(
    area: &'a DrawingArea<PngBackend, Shift>,
    grid: pmcts_sim::GridSpec,
    caption: &str,
) -> Result<FieldChart<'a>, Box<dyn Error>> {
    let mut chart = ChartBuilder::on(area)
        .caption(caption, font(19))
        .margin(12)
        .x_label_area_size(42)
        .y_label_area_size(50)
        .build_cartesian_2d(
            grid.x_min / 1000.0..grid.x_max / 1000.0,
            grid.y_min / 1000.0..grid.y_max / 1000.0,
        )?;
    chart
        .configure_mesh()
        .disable_mesh()
        .x_desc("x (km)")
        .y_desc("y (km)")
        .label_style(font(14))
        .axis_desc_style(font(16))
        .draw()?;
    Ok(chart)
}

fn draw_field(
    chart: &mut FieldChart<'_>,
    outcome: &MissionOutcome,
    values: &[f64],
    low: f64,
    high: f64,
) -> DrawResult {
    let grid = outcome.grid;
    let cell_width = (grid.x_max - grid.x_min) / grid.cols.max(1) as f64 / 1000.0;
    let cell_height = (grid.y_max - grid.y_min) / grid.rows.max(1) as f64 / 1000.0;
    let (x0, y0) = (grid.x_min / 1000.0, grid.y_min / 1000.0);
    chart.draw_series((0..grid.rows).flat_map(|row| {
        (0..grid.cols).map(move |col| {
            let cell = row * grid.cols + col;
            // Masked cells of the ground truth are grey in both panels: no metric uses them.
            let masked = outcome
                .ground_truth
                .get(cell)
                .is_none_or(|truth| truth.is_nan());
            let value = if masked {
                f64::NAN
            } else {
                values.get(cell).copied().unwrap_or(f64::NAN)
            };
            let corner = (x0 + col as f64 * cell_width, y0 + row as f64 * cell_height);
            let opposite = (corner.0 + cell_width, corner.1 + cell_height);
            Rectangle::new([corner, opposite], field_colour(value, low, high).filled())
        })
    }))?;
    Ok(())
}

/// A filled triangle at `pose` (`[x, y, theta]` in metres) pointing along the heading.
fn arrow(pose: [f64; 3], size: f64, colour: RGBColor) -> Polygon<(f64, f64)> {
    let (x, y, theta) = (pose[0] / 1000.0, pose[1] / 1000.0, pose[2]);
    let point = |along: f64, across: f64| {
        (
            x + along * theta.cos() - across * theta.sin(),
            y + along * theta.sin() + across * theta.cos(),
        )
    };
    let tip = point(size, 0.0);
    let left = point(-0.6 * size, 0.55 * size);
    let right = point(-0.6 * size, -0.55 * size);
    Polygon::new(vec![tip, left, right], colour.filled())
}

fn draw_colour_bar(area: &DrawingArea<PngBackend, Shift>, low: f64, high: f64) -> DrawResult {
    let (low, high) = if high > low {
        (low, high)
    } else {
        (low - 0.5, low + 0.5)
    };
    let mut chart = ChartBuilder::on(area)
        .margin_top(42)
        .margin_bottom(52)
        .margin_right(10)
        .y_label_area_size(64)
        .build_cartesian_2d(0.0..1.0, low..high)?;
    chart
        .configure_mesh()
        .disable_mesh()
        .disable_x_axis()
        .y_labels(6)
        .label_style(font(13))
        .draw()?;
    let steps = 100;
    chart.draw_series((0..steps).map(|step| {
        let from = low + (high - low) * f64::from(step) / f64::from(steps);
        let to = low + (high - low) * f64::from(step + 1) / f64::from(steps);
        Rectangle::new(
            [(0.0, from), (1.0, to)],
            field_colour(0.5 * (from + to), low, high).filled(),
        )
    }))?;
    Ok(())
}
