//! Figures as PNG (plotters, bitmap backend): per planner the path over the ground truth and the
//! samples over the final estimate (the paper's Fig. 6 and 9), the error curves with a 95% band
//! across seeds (Fig. 7 and 10), and the hotspot-sample fraction (Fig. 11).
//!
//! Fields are drawn cell by cell on the evaluation grid with a blue (low) to red (high) colour
//! scale fixed by the ground truth's range, so that truth and estimate are comparable; cells
//! masked in the ground truth are grey in both panels. Coordinates are shown in kilometres.

use super::curves::{CurvePoint, Metric, curve_grid, mean_curve};
use super::trials::TrialRecord;
use crate::SimError;
use crate::record::{DecisionRecord, MissionOutcome};
use plotters::coord::Shift;
use plotters::coord::combinators::BindKeyPoints;
use plotters::coord::ranged1d::{AsRangedCoord, ValueFormatter};
use plotters::prelude::*;
use std::error::Error;
use std::path::{Path, PathBuf};

type DrawResult = Result<(), Box<dyn Error>>;

/// File name of the error-curve figure.
pub const ERRORS_FIGURE: &str = "errors.png";
/// File name of the hotspot-fraction figure.
pub const HOTSPOT_FIGURE: &str = "hotspot_fraction.png";

/// File name of a planner's path-and-estimate figure.
#[must_use]
pub fn paths_figure(planner: &str) -> String {
    format!("paths_{planner}.png")
}

/// Line colours of the planners, in configuration order (repeats after eight).
const PALETTE: [RGBColor; 8] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
];

/// The colour of planner number `index`.
fn planner_colour(index: usize) -> RGBColor {
    PALETTE[index % PALETTE.len()]
}

/// Key colours of the field scale, from low (blue) to high (red).
const FIELD_SCALE: [(u8, u8, u8); 9] = [
    (49, 54, 149),
    (69, 117, 180),
    (116, 173, 209),
    (171, 217, 233),
    (255, 255, 191),
    (254, 224, 144),
    (253, 174, 97),
    (244, 109, 67),
    (165, 0, 38),
];

/// The colour of `value` on the field scale over `[low, high]` (clamped; grey for NaN).
#[must_use]
pub fn field_colour(value: f64, low: f64, high: f64) -> RGBColor {
    if !value.is_finite() {
        return RGBColor(190, 190, 190);
    }
    let span = high - low;
    let position = if span > 0.0 {
        ((value - low) / span).clamp(0.0, 1.0)
    } else {
        0.5
    };
    let scaled = position * (FIELD_SCALE.len() - 1) as f64;
    let index = (scaled.floor() as usize).min(FIELD_SCALE.len() - 2);
    let weight = scaled - index as f64;
    let (a, b) = (FIELD_SCALE[index], FIELD_SCALE[index + 1]);
    let blend =
        |x: u8, y: u8| (f64::from(x) + weight * (f64::from(y) - f64::from(x))).round() as u8;
    RGBColor(blend(a.0, b.0), blend(a.1, b.1), blend(a.2, b.2))
}

fn figure_error(path: &Path, error: &dyn Error) -> SimError {
    SimError::Figure {
        path: path.to_path_buf(),
        message: error.to_string(),
    }
}

/// Draws every figure into `dir` and returns the files written, in order.
///
/// `planners` gives the planner order; `figure_seed` chooses the trial drawn in the path
/// figures (the lowest seed index present when `figure_seed` has no trial).
///
/// # Errors
/// [`SimError::Figure`] naming the PNG that could not be drawn (e.g. no font found).
pub fn draw_all(
    dir: &Path,
    planners: &[String],
    records: &[TrialRecord],
    figure_seed: u64,
) -> Result<Vec<PathBuf>, SimError> {
    std::fs::create_dir_all(dir).map_err(|source| SimError::io(dir, source))?;
    let mut written = Vec::new();
    for (planner_index, planner) in planners.iter().enumerate() {
        let mut own: Vec<&TrialRecord> = records
            .iter()
            .filter(|record| &record.spec.planner == planner)
            .collect();
        own.sort_by_key(|record| record.spec.seed_index);
        let chosen = own
            .iter()
            .find(|record| record.spec.seed_index == figure_seed)
            .or_else(|| own.first());
        if let Some(record) = chosen {
            let path = dir.join(paths_figure(planner));
            draw_paths(
                &path,
                &record.outcome,
                planner_colour(planner_index),
                record.spec.seed_index,
            )
            .map_err(|error| figure_error(&path, error.as_ref()))?;
            written.push(path);
        }
    }
    let grouped = group_by_planner(planners, records);
    let path = dir.join(ERRORS_FIGURE);
    draw_curves(&path, &grouped, &Metric::ERRORS, (1200, 860))
        .map_err(|error| figure_error(&path, error.as_ref()))?;
    written.push(path);
    let path = dir.join(HOTSPOT_FIGURE);
    draw_curves(&path, &grouped, &[Metric::HotspotFraction], (900, 460))
        .map_err(|error| figure_error(&path, error.as_ref()))?;
    written.push(path);
    Ok(written)
}

/// The decision lists of each planner's trials, in seed order.
fn group_by_planner<'a>(
    planners: &'a [String],
    records: &'a [TrialRecord],
) -> Vec<(&'a str, Vec<&'a [DecisionRecord]>)> {
    planners
        .iter()
        .map(|planner| {
            let mut own: Vec<&TrialRecord> = records
                .iter()
                .filter(|record| &record.spec.planner == planner)
                .collect();
            own.sort_by_key(|record| record.spec.seed_index);
            (
                planner.as_str(),
                own.iter()
                    .map(|record| record.outcome.decisions.as_slice())
                    .collect(),
            )
        })
        .collect()
}

fn font(size: u32) -> TextStyle<'static> {
    // The bitmap backend resolves `sans-serif` through fontconfig (plotters' `ttf` feature).
    TextStyle::from(("sans-serif", size).into_font())
}

fn draw_paths(
    path: &Path,
    outcome: &MissionOutcome,
    colour: RGBColor,
    seed_index: u64,
) -> DrawResult {
    let root = BitMapBackend::new(path, (1200, 560)).into_drawing_area();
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

    let mut truth = field_chart(&left, outcome, "ground truth and path")?;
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

    let mut estimate = field_chart(&right, outcome, "samples and final estimate")?;
    draw_field(&mut estimate, outcome, &outcome.final_mean, low, high)?;
    estimate.draw_series(
        outcome
            .samples
            .iter()
            .map(|sample| Cross::new((sample.x / 1000.0, sample.y / 1000.0), 3, BLACK)),
    )?;

    draw_colour_bar(&scale_area, low, high)?;
    root.present()?;
    Ok(())
}

type FieldChart<'a, 'b> = ChartContext<
    'a,
    BitMapBackend<'b>,
    Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
>;

fn field_chart<'a, 'b>(
    area: &'a DrawingArea<BitMapBackend<'b>, Shift>,
    outcome: &MissionOutcome,
    caption: &str,
) -> Result<FieldChart<'a, 'b>, Box<dyn Error>> {
    let grid = outcome.grid;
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
    chart: &mut FieldChart<'_, '_>,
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

fn draw_colour_bar(
    area: &DrawingArea<BitMapBackend<'_>, Shift>,
    low: f64,
    high: f64,
) -> DrawResult {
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

fn draw_curves(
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
    let root = BitMapBackend::new(path, size).into_drawing_area();
    root.fill(&WHITE)?;
    let seeds = grouped
        .iter()
        .map(|(_, trials)| trials.len())
        .max()
        .unwrap_or(0);
    let title = if metrics.len() == 1 {
        format!(
            "{} (mean and 95% interval of the mean over {seeds} seeds)",
            metrics[0].title()
        )
    } else {
        format!(
            "errors on the evaluation grid, log scale (mean and 95% interval of the mean over {seeds} seeds)"
        )
    };
    let root = root.titled(&title, font(21))?;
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
            .map(|(index, (planner, trials))| (index, *planner, mean_curve(trials, *metric, &grid)))
            .collect();
        let finite = |value: &f64| value.is_finite();
        let highest = curves
            .iter()
            .flat_map(|(_, _, curve)| curve.iter().map(|point| point.high))
            .filter(finite)
            .fold(0.0_f64, f64::max);
        let caption = (metrics.len() > 1).then(|| metric.title());
        if metric.higher_is_better() {
            // A fraction: a linear axis over [0, 1].
            let panel = Panel {
                caption,
                metric: *metric,
                right,
                legend: SeriesLabelPosition::LowerRight,
            };
            panel.draw(area, 0.0..highest.max(1.0), &curves)?;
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
                metric: *metric,
                right,
                legend: SeriesLabelPosition::UpperRight,
            };
            panel.draw(
                area,
                (bottom..top)
                    .log_scale()
                    .with_key_points(log_ticks(bottom, top)),
                &curves,
            )?;
        }
    }
    root.present()?;
    Ok(())
}

/// One panel of a curve figure.
struct Panel<'a> {
    caption: Option<&'a str>,
    metric: Metric,
    right: f64,
    legend: SeriesLabelPosition,
}

impl Panel<'_> {
    fn draw<Y>(
        self,
        area: &DrawingArea<BitMapBackend<'_>, Shift>,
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
            chart
                .draw_series(LineSeries::new(
                    curve
                        .iter()
                        .map(|point| (point.samples as f64, clip(point.mean))),
                    colour.stroke_width(3),
                ))?
                .label(*planner)
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 24, y)], colour.stroke_width(3))
                });
        }
        chart
            .configure_series_labels()
            .position(self.legend)
            .label_font(font(14))
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .draw()?;
        Ok(())
    }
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
fn significant_label(value: f64) -> String {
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
    use crate::experiment::test_support::{synthetic_outcome, temporary_dir};
    use crate::experiment::trials::TrialSpec;

    #[test]
    fn field_colours_run_from_blue_to_red_and_grey_for_nan() {
        assert_eq!(field_colour(0.0, 0.0, 1.0), RGBColor(49, 54, 149));
        assert_eq!(field_colour(1.0, 0.0, 1.0), RGBColor(165, 0, 38));
        assert_eq!(field_colour(-5.0, 0.0, 1.0), field_colour(0.0, 0.0, 1.0));
        assert_eq!(field_colour(0.5, 0.0, 1.0), RGBColor(255, 255, 191));
        assert_eq!(field_colour(f64::NAN, 0.0, 1.0), RGBColor(190, 190, 190));
        // Halfway between the first two key colours.
        assert_eq!(field_colour(1.0 / 16.0, 0.0, 1.0), RGBColor(59, 86, 165));
    }

    #[test]
    fn log_ticks_are_one_two_five_decades_inside_the_range() {
        assert_eq!(log_ticks(0.015, 0.6), [0.02, 0.05, 0.1, 0.2, 0.5]);
        assert_eq!(log_ticks(1.0, 10.0), [1.0, 2.0, 5.0, 10.0]);
        assert_eq!(significant_label(0.05), "0.05");
        assert_eq!(significant_label(0.125), "0.125");
        assert_eq!(significant_label(200.0), "200");
    }

    fn png_size(path: &Path) -> (u32, u32) {
        let bytes = std::fs::read(path).unwrap();
        assert_eq!(
            &bytes[..8],
            b"\x89PNG\r\n\x1a\n",
            "{} is not a PNG",
            path.display()
        );
        let width = u32::from_be_bytes(bytes[16..20].try_into().unwrap());
        let height = u32::from_be_bytes(bytes[20..24].try_into().unwrap());
        (width, height)
    }

    #[test]
    fn every_figure_is_drawn_as_a_png_of_the_declared_size() {
        let dir = temporary_dir("figures");
        let planners = vec!["information_mcts".to_owned(), "pareto_mcts".to_owned()];
        let mut records = Vec::new();
        for (planner_index, planner) in planners.iter().enumerate() {
            for seed_index in 0..3 {
                let mut outcome = synthetic_outcome(planner, seed_index, 60, 6, 6);
                outcome.ground_truth[0] = f64::NAN;
                records.push(TrialRecord {
                    experiment: "e".to_owned(),
                    config_hash: "h".to_owned(),
                    spec: TrialSpec {
                        trial_index: seed_index * 2 + planner_index as u64,
                        planner_index,
                        planner: planner.clone(),
                        seed_index,
                        world_seed: 0,
                        trial_seed: 0,
                    },
                    outcome,
                });
            }
        }
        let written = draw_all(&dir, &planners, &records, 1).unwrap();
        let names: Vec<String> = written
            .iter()
            .map(|path| path.file_name().unwrap().to_string_lossy().into_owned())
            .collect();
        assert_eq!(
            names,
            [
                "paths_information_mcts.png",
                "paths_pareto_mcts.png",
                "errors.png",
                "hotspot_fraction.png"
            ]
        );
        assert_eq!(png_size(&written[0]), (1200, 560));
        assert_eq!(png_size(&written[2]), (1200, 860));
        assert_eq!(png_size(&written[3]), (900, 460));
        // Drawing is deterministic: the same records give the same bytes.
        let first: Vec<Vec<u8>> = written
            .iter()
            .map(|path| std::fs::read(path).unwrap())
            .collect();
        let again = draw_all(&dir, &planners, &records, 1).unwrap();
        let second: Vec<Vec<u8>> = again
            .iter()
            .map(|path| std::fs::read(path).unwrap())
            .collect();
        assert!(
            first == second,
            "figures differ between two draws of the same records"
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
