//! The study's figures: the final RMSE differences per condition and baseline, and the per-world
//! diagnostics of the reference condition.

use crate::curves::Metric;
use crate::figures::backend::{DrawResult, PngBackend, font};
use crate::report::{p_value, significant};
use crate::study::config::{StudyConfig, condition_label};
use crate::study::diagnostics::{WorldDiagnostic, diagnostic_properties, pearson};
use crate::study::results::{ComparisonRow, Model, interval};
use plotters::prelude::*;
use std::path::Path;

/// File name of the study's difference figure.
pub const DIFFERENCES_FIGURE: &str = "differences.png";
/// File name of the study's per-world diagnostics figure.
pub const DIAGNOSTICS_FIGURE: &str = "world_diagnostics.png";

/// Per condition, the focus planner's final RMSE difference against each baseline with its
/// 95% interval: one panel per baseline, one row per condition, each with the own-fit
/// difference (filled marker, above) and the one under common hyperparameters (open marker,
/// below).
pub(crate) fn draw_differences(
    path: &Path,
    config: &StudyConfig,
    rows: &[ComparisonRow],
) -> DrawResult {
    let n = config.conditions.len();
    let baselines = &config.study.baselines;
    let height = 160 + 44 * n as u32;
    let root = PngBackend::new(path, (520 * baselines.len().max(1) as u32 + 240, height))
        .into_drawing_area();
    root.fill(&WHITE)?;
    let root = root.titled(
        &format!(
            "final RMSE, {} minus baseline (mean and 95% interval over seeds; filled: own fit, \
             open: common hyperparameters)",
            config.study.focus
        ),
        font(17),
    )?;
    let (labels_area, panels_area) = root.split_horizontally(240);
    let panels = panels_area.split_evenly((1, baselines.len().max(1)));
    for (baseline, area) in baselines.iter().zip(panels.iter()) {
        let own: Vec<&ComparisonRow> = rows
            .iter()
            .filter(|r| &r.baseline == baseline && r.measure.metric == Metric::Rmse)
            .collect();
        draw_difference_panel(area, baseline, &own, n)?;
    }
    // Condition names, aligned with the rows of the panels' plotting areas.
    let (_, label_height) = labels_area.dim_in_pixel();
    let top = 12 + 17 + 12;
    let bottom = label_height as i32 - 12 - 44;
    let step = f64::from(bottom - top) / n as f64;
    for (index, (condition, _)) in config.conditions.iter().enumerate() {
        let y = top as f64 + step * (index as f64 + 0.5);
        labels_area.draw(&Text::new(
            condition_label(condition),
            (12, y as i32 - 8),
            font(15),
        ))?;
    }
    root.present()?;
    Ok(())
}

/// One baseline's panel of [`draw_differences`]: `rows` are its RMSE rows (both models) of the
/// `n` conditions.
fn draw_difference_panel(
    area: &DrawingArea<PngBackend, plotters::coord::Shift>,
    baseline: &str,
    rows: &[&ComparisonRow],
    n: usize,
) -> DrawResult {
    let extreme = rows
        .iter()
        .flat_map(|r| {
            let (low, high) = interval(&r.comparison.difference);
            [low.abs(), high.abs(), r.comparison.difference.mean.abs()]
        })
        .filter(|v| v.is_finite())
        .fold(0.0_f64, f64::max)
        .max(1e-6)
        * 1.1;
    let mut chart = ChartBuilder::on(area)
        .caption(format!("vs {baseline}"), font(17))
        .margin(12)
        .x_label_area_size(44)
        .build_cartesian_2d(-extreme..extreme, -0.5..(n as f64 - 0.5))?;
    chart
        .configure_mesh()
        .disable_y_mesh()
        .disable_y_axis()
        .x_labels(6)
        .x_desc("difference in final RMSE (negative: focus planner better)")
        .label_style(font(13))
        .axis_desc_style(font(14))
        .draw()?;
    chart.draw_series(std::iter::once(PathElement::new(
        vec![(0.0, -0.5), (0.0, n as f64 - 0.5)],
        BLACK.mix(0.6),
    )))?;
    for row in rows {
        let common = row.measure.model == Model::Common;
        let y = (n - 1 - row.condition) as f64 + if common { -0.18 } else { 0.18 };
        let d = &row.comparison.difference;
        let (low, high) = interval(d);
        let colour = if high < 0.0 {
            RGBColor(44, 160, 44)
        } else if low > 0.0 {
            RGBColor(214, 39, 40)
        } else {
            RGBColor(90, 90, 90)
        };
        if low.is_finite() && high.is_finite() {
            chart.draw_series(std::iter::once(PathElement::new(
                vec![(low, y), (high, y)],
                colour.stroke_width(if common { 2 } else { 3 }),
            )))?;
        }
        if d.mean.is_finite() {
            let style = if common {
                colour.stroke_width(2)
            } else {
                colour.filled()
            };
            chart.draw_series(std::iter::once(Circle::new((d.mean, y), 6, style)))?;
        }
    }
    Ok(())
}

/// Per world of the reference condition, the RMSE difference against each property.
pub(crate) fn draw_diagnostics(
    path: &Path,
    diagnostics: &[WorldDiagnostic],
    focus: &str,
    baseline: &str,
) -> DrawResult {
    let root = PngBackend::new(path, (1500, 520)).into_drawing_area();
    root.fill(&WHITE)?;
    let root = root.titled(
        &format!("final RMSE, {focus} minus {baseline}, per world"),
        font(19),
    )?;
    let panels = root.split_evenly((1, 3));
    let difference: Vec<f64> = diagnostics.iter().map(|d| d.rmse_difference).collect();
    let extreme = difference
        .iter()
        .filter(|v| v.is_finite())
        .fold(0.0_f64, |m, v| m.max(v.abs()))
        .max(1e-6)
        * 1.1;
    for ((name, values), area) in diagnostic_properties(diagnostics)
        .into_iter()
        .zip(panels.iter())
    {
        let finite: Vec<f64> = values.iter().copied().filter(|v| v.is_finite()).collect();
        let (low, high) = finite
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &v| {
                (lo.min(v), hi.max(v))
            });
        let (low, high) = if low < high {
            let pad = 0.05 * (high - low);
            (low - pad, high + pad)
        } else if low.is_finite() {
            (low - 1.0, low + 1.0)
        } else {
            (0.0, 1.0)
        };
        let (r, p, _) = pearson(&values, &difference);
        let mut chart = ChartBuilder::on(area)
            .caption(
                format!("{name}: r = {}, p = {}", significant(r), p_value(p)),
                font(16),
            )
            .margin(14)
            .x_label_area_size(44)
            .y_label_area_size(64)
            .build_cartesian_2d(low..high, -extreme..extreme)?;
        chart
            .configure_mesh()
            .x_desc(name)
            .y_desc("RMSE difference")
            .x_labels(6)
            .y_labels(7)
            .label_style(font(13))
            .axis_desc_style(font(14))
            .draw()?;
        chart.draw_series(std::iter::once(PathElement::new(
            vec![(low, 0.0), (high, 0.0)],
            BLACK.mix(0.6),
        )))?;
        chart.draw_series(
            values
                .iter()
                .zip(&difference)
                .filter(|(x, y)| x.is_finite() && y.is_finite())
                .map(|(&x, &y)| {
                    let colour = if y < 0.0 {
                        RGBColor(44, 160, 44)
                    } else {
                        RGBColor(214, 39, 40)
                    };
                    Circle::new((x, y), 5, colour.filled())
                }),
        )?;
    }
    root.present()?;
    Ok(())
}
