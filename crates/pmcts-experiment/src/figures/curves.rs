//! The curve figures: per metric, each planner's mean across seeds along the mission with the 95%
//! interval of the mean as a band (errors on a logarithmic axis), with a legend sized to its
//! labels.

use crate::curves::{CurvePoint, Metric, curve_grid, mean_curve};
use crate::figures::backend::{DrawResult, PngBackend, draw_png, font};
use crate::figures::colours::planner_colour;
use plotters::coord::Shift;
use plotters::coord::combinators::BindKeyPoints;
use plotters::coord::ranged1d::{AsRangedCoord, ValueFormatter};
use plotters::prelude::*;
use pmcts_sim::record::DecisionRecord;
use std::path::Path;

/// Draws the curves of `metrics` (one panel each, two columns) for the planners' trials in
/// `grouped` to a PNG of `size` pixels at `path`.
pub(crate) fn draw_curves(
    path: &Path,
    grouped: &[(&str, Vec<&[DecisionRecord]>)],
    metrics: &[Metric],
    size: (u32, u32),
) -> DrawResult {
    let max_samples = grouped
        .iter()
        .flat_map(|(_, trials)| trials.iter())
        .filter_map(|decisions| decisions.last().map(|record| record.samples))
        .max()
        .unwrap_or(0);
    let grid = curve_grid(max_samples);
    draw_png(path, size, |root| {
        root.fill(&WHITE)?;
        let seeds = grouped
            .iter()
            .map(|(_, trials)| trials.len())
            .max()
            .unwrap_or(0);
        let root = root.titled(&curves_title(metrics, seeds), font(21))?;
        let panels = if metrics.len() == 1 {
            vec![root.clone()]
        } else {
            let columns = 2;
            root.split_evenly((metrics.len().div_ceil(columns), columns))
        };
        let right = max_samples.max(1) as f64;
        for (metric, area) in metrics.iter().zip(panels.iter()) {
            let curves: Vec<(usize, &str, Vec<CurvePoint>)> = grouped
                .iter()
                .enumerate()
                .map(|(index, (planner, trials))| {
                    (index, *planner, mean_curve(trials, *metric, &grid))
                })
                .collect();
            let caption = (metrics.len() > 1).then(|| metric.title());
            draw_metric_panel(area, *metric, caption, right, &curves)?;
        }
        Ok(())
    })
}

/// The title of a curve figure of `metrics` over `seeds` seeds.
fn curves_title(metrics: &[Metric], seeds: usize) -> String {
    if metrics.len() == 1 {
        format!(
            "{} (mean and 95% interval of the mean over {seeds} seeds)",
            metrics[0].title()
        )
    } else {
        format!(
            "errors on the estimation grid, log scale (mean and 95% interval of the mean over {seeds} seeds)"
        )
    }
}

/// Draws the panel of `metric` in `area`, its x axis from 0 to `right` samples: a fraction on a
/// linear axis with the legend below, an error on a logarithmic axis with the legend above.
fn draw_metric_panel(
    area: &DrawingArea<PngBackend, Shift>,
    metric: Metric,
    caption: Option<&str>,
    right: f64,
    curves: &[(usize, &str, Vec<CurvePoint>)],
) -> DrawResult {
    let finite = |value: &f64| value.is_finite();
    let highest = curves
        .iter()
        .flat_map(|(_, _, curve)| curve.iter().map(|point| point.high))
        .filter(finite)
        .fold(0.0_f64, f64::max);
    if metric.higher_is_better() {
        // A fraction: a linear axis over [0, 1].
        let panel = Panel {
            caption,
            metric,
            right,
            legend_at_top: false,
        };
        panel.draw(area, 0.0..highest.max(1.0), curves)
    } else {
        // Errors fall by orders of magnitude over a mission: a logarithmic axis shows the
        // late-mission differences. The band's lower edge is clipped at the axis' bottom.
        let lowest = curves
            .iter()
            .flat_map(|(_, _, curve)| curve.iter().flat_map(|point| [point.low, point.mean]))
            .filter(|value| value.is_finite() && *value > 0.0)
            .fold(f64::INFINITY, f64::min);
        let (bottom, top) = if lowest.is_finite() && highest > lowest {
            (0.8 * lowest, 1.25 * highest)
        } else {
            (1e-3, 1.0)
        };
        let panel = Panel {
            caption,
            metric,
            right,
            legend_at_top: true,
        };
        panel.draw(
            area,
            (bottom..top)
                .log_scale()
                .with_key_points(log_ticks(bottom, top)),
            curves,
        )
    }
}

/// One panel of a curve figure.
struct Panel<'a> {
    caption: Option<&'a str>,
    metric: Metric,
    right: f64,
    /// Whether the legend sits in the upper (else the lower) right corner.
    legend_at_top: bool,
}

impl Panel<'_> {
    fn draw<Y>(
        self,
        area: &DrawingArea<PngBackend, Shift>,
        y_range: Y,
        curves: &[(usize, &str, Vec<CurvePoint>)],
    ) -> DrawResult
    where
        Y: AsRangedCoord<Value = f64>,
        Y::CoordDescType: ValueFormatter<f64>,
    {
        let mut builder = ChartBuilder::on(area);
        if let Some(caption) = self.caption {
            builder.caption(caption, font(19));
        }
        let mut chart = builder
            .margin(14)
            .margin_right(30)
            .x_label_area_size(42)
            .y_label_area_size(64)
            .build_cartesian_2d(0.0..self.right, y_range)?;
        let (bottom, top) = {
            let range = chart.y_range();
            (range.start, range.end)
        };
        chart
            .configure_mesh()
            .x_label_formatter(&|samples| format!("{samples:.0}"))
            .y_label_formatter(&|value| significant_label(*value))
            .max_light_lines(4)
            .x_desc("samples")
            .y_desc(self.metric.title())
            .label_style(font(14))
            .axis_desc_style(font(16))
            .light_line_style(RGBColor(235, 235, 235))
            .draw()?;
        let clip = |value: f64| value.clamp(bottom, top);
        let mut legend = Vec::new();
        for (index, planner, curve) in curves {
            if curve.is_empty() {
                continue;
            }
            let colour = planner_colour(*index);
            let mut band: Vec<(f64, f64)> = curve
                .iter()
                .map(|point| (point.samples as f64, clip(point.high)))
                .collect();
            band.extend(
                curve
                    .iter()
                    .rev()
                    .map(|point| (point.samples as f64, clip(point.low))),
            );
            chart.draw_series(std::iter::once(Polygon::new(
                band,
                colour.mix(0.2).filled(),
            )))?;
            chart.draw_series(LineSeries::new(
                curve
                    .iter()
                    .map(|point| (point.samples as f64, clip(point.mean))),
                colour.stroke_width(3),
            ))?;
            legend.push((*planner, colour));
        }
        draw_legend(
            &chart.plotting_area().strip_coord_spec(),
            &legend,
            self.legend_at_top,
        )
    }
}

/// The legend of a curve panel: per planner its line and label, on a translucent white box with a
/// black border, in the upper or lower right corner of the plotting `area`. The layout is
/// plotters' series labels' (10-pixel margins, 30 pixels for the line, lines 1.25 font sizes
/// apart, rounded up to whole pixels), but the box is sized by the labels' widths as drawn, so
/// that any label fits it.
fn draw_legend(
    area: &DrawingArea<PngBackend, Shift>,
    entries: &[(&str, RGBColor)],
    at_top: bool,
) -> DrawResult {
    const FONT_SIZE: u32 = 14;
    const MARGIN: i32 = 10;
    const LINE_AREA: i32 = 30;
    if entries.is_empty() {
        return Ok(());
    }
    let style = font(FONT_SIZE);
    let mut text_width = 0;
    let mut text_height = 0;
    for (label, _) in entries {
        let (width, height) = area.estimate_text_size(label, &style)?;
        text_width = text_width.max(width as i32);
        text_height = text_height.max(height as i32);
    }
    // Whole pixels apart, so that the lines are evenly spaced.
    let step = (FONT_SIZE as i32 * 5 + 3) / 4;
    let line_top = |line: usize| line as i32 * step + MARGIN;
    let width = text_width + LINE_AREA + 2 * MARGIN;
    let height = line_top(entries.len() - 1) + text_height + MARGIN;
    let (area_width, area_height) = area.dim_in_pixel();
    let x = area_width as i32 - width - 5;
    let y = if at_top {
        5
    } else {
        area_height as i32 - height - 5
    };
    let corners = [(x, y), (x + width, y + height)];
    area.draw(&Rectangle::new(corners, WHITE.mix(0.85).filled()))?;
    area.draw(&Rectangle::new(corners, BLACK))?;
    for (line, (label, colour)) in entries.iter().enumerate() {
        let top = y + line_top(line);
        let middle = top + text_height / 2;
        area.draw(&PathElement::new(
            vec![(x + MARGIN, middle), (x + MARGIN + 24, middle)],
            colour.stroke_width(3),
        ))?;
        area.draw(&Text::new(
            *label,
            (x + MARGIN + LINE_AREA, top),
            style.clone(),
        ))?;
    }
    Ok(())
}

/// Ticks of a logarithmic axis: 1, 2 and 5 times the powers of ten within `[bottom, top]`.
fn log_ticks(bottom: f64, top: f64) -> Vec<f64> {
    let mut ticks = Vec::new();
    let (first, last) = (bottom.log10().floor() as i32, top.log10().ceil() as i32);
    for exponent in first..=last {
        for mantissa in [1.0, 2.0, 5.0] {
            let tick = mantissa * 10_f64.powi(exponent);
            if (bottom..=top).contains(&tick) {
                ticks.push(tick);
            }
        }
    }
    ticks
}

/// An axis label: up to three significant digits, without trailing zeros.
pub(crate) fn significant_label(value: f64) -> String {
    if value == 0.0 || !value.is_finite() {
        return "0".to_owned();
    }
    let magnitude = value.abs().log10().floor() as i32;
    let decimals = (2 - magnitude).clamp(0, 10) as usize;
    let text = format!("{value:.decimals$}");
    if text.contains('.') {
        text.trim_end_matches('0').trim_end_matches('.').to_owned()
    } else {
        text
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn log_ticks_are_one_two_five_decades_inside_the_range() {
        assert_eq!(log_ticks(0.015, 0.6), [0.02, 0.05, 0.1, 0.2, 0.5]);
        assert_eq!(log_ticks(1.0, 10.0), [1.0, 2.0, 5.0, 10.0]);
        assert_eq!(significant_label(0.05), "0.05");
        assert_eq!(significant_label(0.125), "0.125");
        assert_eq!(significant_label(200.0), "200");
    }
}
