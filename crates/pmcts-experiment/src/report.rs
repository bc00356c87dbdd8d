//! `report.md`: final metrics per planner (mean ± std across seeds), the metrics along the
//! mission, paired comparisons across seeds, and the figures.
//!
//! The report is a function of the stored trials and the deterministic parts of the manifest
//! only (no timestamps), so it is byte-identical across reruns and thread counts.

use crate::curves::Metric;
use crate::figures::{ERRORS_FIGURE, HOTSPOT_FIGURE, paths_figure};
use crate::markdown::{Align, MarkdownTable};
use crate::rescore::Rescoring;
use crate::spread::{REPORT_BLOCKS, sample_spread};
use crate::stats::{PairedComparison, Spread};
use crate::tables::record_at;
use crate::trials::TrialRecord;
use std::collections::BTreeMap;
use std::fmt::Write as _;

/// What the report needs besides the trials.
#[derive(Clone, Copy, Debug)]
pub struct ReportContext<'a> {
    /// The experiment's name.
    pub experiment: &'a str,
    /// A sentence or two on what the experiment is (may be empty).
    pub description: &'a str,
    /// Planner labels in configuration order.
    pub planners: &'a [String],
    /// The base seed of the experiment.
    pub base_seed: u64,
    /// Hash of the configuration.
    pub config_hash: &'a str,
    /// The recorded sample counts (rows of `summary.csv`).
    pub summary_samples: &'a [usize],
    /// The seed index drawn in the path figures.
    pub figure_seed: u64,
    /// The missions' sample budget and sampling interval (metres), when known: their product
    /// is the least distance a mission drives.
    pub budget_and_interval: Option<(usize, f64)>,
    /// The trials re-scored under common hyperparameters, when the experiment asks for it.
    pub rescoring: Option<&'a Rescoring>,
}

/// Formats `value` with four significant digits (`n/a` when not finite).
#[must_use]
pub fn significant(value: f64) -> String {
    if !value.is_finite() {
        return "n/a".to_owned();
    }
    if value == 0.0 {
        return "0".to_owned();
    }
    let magnitude = value.abs().log10().floor() as i32;
    let decimals = (3 - magnitude).clamp(0, 12) as usize;
    format!("{value:.decimals$}")
}

pub(crate) fn p_value(value: f64) -> String {
    if !value.is_finite() {
        "n/a".to_owned()
    } else if value < 1e-4 {
        "< 0.0001".to_owned()
    } else {
        format!("{value:.4}")
    }
}

fn mean_std(spread: &Spread) -> String {
    if spread.std_dev.is_finite() {
        format!(
            "{} ± {}",
            significant(spread.mean),
            significant(spread.std_dev)
        )
    } else {
        significant(spread.mean)
    }
}

/// A quantity of a finished trial compared across planners.
#[derive(Clone, Copy, Debug)]
enum Final {
    /// A metric after the last decision.
    Metric(Metric),
    /// Coverage of the samples ([`sample_spread`]).
    Coverage,
    /// Spread entropy of the samples ([`sample_spread`]).
    Entropy,
}

impl Final {
    const ALL: [Final; 7] = [
        Final::Metric(Metric::Rmse),
        Final::Metric(Metric::Mae),
        Final::Metric(Metric::HotspotRmse),
        Final::Metric(Metric::HotspotMae),
        Final::Metric(Metric::HotspotFraction),
        Final::Coverage,
        Final::Entropy,
    ];

    fn title(self) -> &'static str {
        match self {
            Final::Metric(metric) => metric.title(),
            Final::Coverage => "sample coverage",
            Final::Entropy => "spread entropy",
        }
    }

    fn of(self, record: &TrialRecord) -> Option<f64> {
        let outcome = &record.outcome;
        match self {
            Final::Metric(metric) => outcome.decisions.last().map(|last| last.metric(metric)),
            Final::Coverage => {
                Some(sample_spread(&outcome.samples, &outcome.grid, REPORT_BLOCKS).coverage)
            }
            Final::Entropy => {
                Some(sample_spread(&outcome.samples, &outcome.grid, REPORT_BLOCKS).entropy)
            }
        }
    }
}

/// One planner's final values of a quantity, indexed by seed index.
fn final_values(records: &[&TrialRecord], quantity: Final) -> BTreeMap<u64, f64> {
    records
        .iter()
        .filter_map(|record| Some((record.spec.seed_index, quantity.of(record)?)))
        .collect()
}

/// The "Driving" section: how the missions ended, the readings they dropped and the distance
/// they drove.
fn driving_section(
    text: &mut String,
    context: &ReportContext<'_>,
    by_planner: &[(&String, Vec<&TrialRecord>)],
) {
    let _ = writeln!(text, "\n## Driving\n");
    let least = match context.budget_and_interval {
        Some((budget, interval)) => format!(
            " At least {} km: the budget of {budget} samples times the {interval} m interval.",
            significant(budget as f64 * interval / 1e3)
        ),
        None => String::new(),
    };
    let _ = writeln!(
        text,
        "How the missions ended (`budget`: the sample budget was spent; `stuck`: no motion \
         from the robot's pose stayed on water; `cap`: 10 x the budget in decisions), the \
         readings dropped as not finite (0 when the robot stays on water, summed over the \
         seeds) and the distance driven (mean ± std, km).{least}\n"
    );
    let mut table = MarkdownTable::header([
        ("planner", Align::Left),
        ("budget", Align::Right),
        ("stuck", Align::Right),
        ("cap", Align::Right),
        ("dropped readings", Align::Right),
        ("distance (km)", Align::Right),
    ]);
    for (planner, own) in by_planner {
        let count = |label: &str| {
            own.iter()
                .filter(|record| record.outcome.end.label() == label)
                .count()
        };
        let dropped: usize = own.iter().map(|r| r.outcome.dropped_samples).sum();
        let distances: Vec<f64> = own.iter().map(|r| r.outcome.distance / 1e3).collect();
        table.row([
            planner.to_string(),
            count("budget").to_string(),
            count("stuck").to_string(),
            count("decision_cap").to_string(),
            dropped.to_string(),
            mean_std(&Spread::of(&distances)),
        ]);
    }
    table.write_to(text);
}

/// The trials of each planner, in configuration order.
type ByPlanner<'r> = Vec<(&'r String, Vec<&'r TrialRecord>)>;

/// Renders the report.
#[must_use]
pub fn render(context: &ReportContext<'_>, records: &[TrialRecord]) -> String {
    let mut text = String::new();
    let by_planner: ByPlanner<'_> = context
        .planners
        .iter()
        .map(|planner| {
            (
                planner,
                records
                    .iter()
                    .filter(|record| &record.spec.planner == planner)
                    .collect(),
            )
        })
        .collect();
    header_section(&mut text, context, records);
    final_metrics_section(&mut text, &by_planner);
    crate::evaluation::report_section(&mut text, records);
    driving_section(&mut text, context, &by_planner);
    spread_section(&mut text, &by_planner);
    if let Some(rescoring) = context.rescoring {
        rescore_section(&mut text, context, rescoring);
    }
    along_the_mission_section(&mut text, context, &by_planner);
    comparisons_section(&mut text, &by_planner);
    figures_section(&mut text, context, &by_planner);
    text
}

/// The title, the description and what was run.
fn header_section(text: &mut String, context: &ReportContext<'_>, records: &[TrialRecord]) {
    let mut seeds: Vec<u64> = records
        .iter()
        .map(|record| record.spec.seed_index)
        .collect();
    seeds.sort_unstable();
    seeds.dedup();
    let _ = writeln!(text, "# Experiment `{}`\n", context.experiment);
    if !context.description.trim().is_empty() {
        let _ = writeln!(text, "{}\n", context.description.trim());
    }
    let seed_range = match (seeds.first(), seeds.last()) {
        (Some(first), Some(last)) if seeds.len() == (last - first + 1) as usize => {
            format!("{first}-{last}")
        }
        _ => seeds
            .iter()
            .map(u64::to_string)
            .collect::<Vec<_>>()
            .join(", "),
    };
    let _ = writeln!(
        text,
        "- Trials: {} planners x {} seeds (seed indices {seed_range}), base seed {}.",
        context.planners.len(),
        seeds.len(),
        context.base_seed
    );
    let _ = writeln!(
        text,
        "- Configuration hash `{}`; the code revision, machine and time are in `manifest.json`.\n",
        context.config_hash
    );
}

/// A table of the `leading` columns and then one (right-aligned) per metric.
fn metric_table(leading: &[(&str, Align)]) -> MarkdownTable {
    let metrics = Metric::ALL
        .iter()
        .map(|metric| (metric.title(), Align::Right));
    MarkdownTable::header(leading.iter().copied().chain(metrics))
}

/// "Final metrics": every metric after the last decision, per planner.
fn final_metrics_section(text: &mut String, by_planner: &ByPlanner<'_>) {
    let _ = writeln!(text, "## Final metrics\n");
    let _ = writeln!(
        text,
        "Mean ± standard deviation across seeds of the metrics after the last decision of each \
         mission (samples: the mean final sample count). Errors: lower is better; hotspot-sample fraction: higher means more samples in \
         the hotspots (cells above the ground truth's median).\n"
    );
    let mut table = metric_table(&[
        ("planner", Align::Left),
        ("seeds", Align::Right),
        ("samples", Align::Right),
    ]);
    for (planner, own) in by_planner {
        let samples: Vec<f64> = own
            .iter()
            .filter_map(|record| {
                record
                    .outcome
                    .decisions
                    .last()
                    .map(|last| last.samples as f64)
            })
            .collect();
        let mean_samples = Spread::of(&samples).mean;
        let mean_samples = if mean_samples.is_finite() {
            format!("{mean_samples:.0}")
        } else {
            "n/a".to_owned()
        };
        let mut cells = vec![planner.to_string(), own.len().to_string(), mean_samples];
        for metric in Metric::ALL {
            let values: Vec<f64> = final_values(own, Final::Metric(metric))
                .into_values()
                .collect();
            cells.push(mean_std(&Spread::of(&values)));
        }
        table.row(cells);
    }
    table.write_to(text);
}

/// "Sample spread": coverage and spread entropy per planner.
fn spread_section(text: &mut String, by_planner: &ByPlanner<'_>) {
    let _ = writeln!(text, "\n## Sample spread\n");
    let _ = writeln!(
        text,
        "How evenly the samples cover the world, over {REPORT_BLOCKS} x {REPORT_BLOCKS} equal \
         rectangles of its extent (mean ± std across seeds): coverage is the fraction of \
         rectangles with at least one sample; spread entropy is the entropy of the samples over \
         the rectangles divided by its maximum (1: perfectly even, 0: all in one rectangle).\n"
    );
    let mut table = MarkdownTable::header([
        ("planner", Align::Left),
        ("sample coverage", Align::Right),
        ("spread entropy", Align::Right),
    ]);
    for (planner, own) in by_planner {
        let coverage: Vec<f64> = final_values(own, Final::Coverage).into_values().collect();
        let entropy: Vec<f64> = final_values(own, Final::Entropy).into_values().collect();
        table.row([
            planner.to_string(),
            mean_std(&Spread::of(&coverage)),
            mean_std(&Spread::of(&entropy)),
        ]);
    }
    table.write_to(text);
}

/// "Under common hyperparameters": the final metrics of the maps re-scored with one fit per
/// seed ([`crate::rescore`]), the fits, and the trials that were not re-scored.
fn rescore_section(text: &mut String, context: &ReportContext<'_>, rescoring: &Rescoring) {
    let _ = writeln!(text, "\n## Under common hyperparameters\n");
    let _ = writeln!(
        text,
        "Every metric point re-scored with the exact GP on the planner's own samples and one set \
         of hyperparameters per seed, fitted on the union of all planners' final samples of that \
         seed (`rescored.csv`, `common_hyperparameters.csv`): differences here come from where \
         the planners sampled, not from what their own refits learned. Mean ± standard \
         deviation across seeds of the last metric point of each trial.\n"
    );
    let mut table = metric_table(&[("planner", Align::Left), ("seeds", Align::Right)]);
    for planner in context.planners {
        let seeds: Vec<u64> = rescoring
            .fits
            .iter()
            .map(|fit| fit.seed_index)
            .filter(|&seed| rescoring.final_value(planner, seed, Metric::Rmse).is_some())
            .collect();
        let mut cells = vec![planner.clone(), seeds.len().to_string()];
        for metric in Metric::ALL {
            let values: Vec<f64> = seeds
                .iter()
                .filter_map(|&seed| rescoring.final_value(planner, seed, metric))
                .collect();
            cells.push(mean_std(&Spread::of(&values)));
        }
        table.row(cells);
    }
    table.write_to(text);
    text.push('\n');
    let mut fits = MarkdownTable::header([
        ("seed", Align::Right),
        ("signal variance", Align::Right),
        ("length scale (m)", Align::Right),
        ("noise variance", Align::Right),
        ("union samples", Align::Right),
        ("fit", Align::Left),
    ]);
    for fit in &rescoring.fits {
        let h = fit.hyperparameters;
        let status = fit.failure.as_deref().map_or_else(
            || "ok".to_owned(),
            |failure| format!("**failed, initial values used**: {failure}"),
        );
        fits.row([
            fit.seed_index.to_string(),
            significant(h.signal_variance),
            significant(h.length_scale),
            significant(h.noise_variance),
            fit.union_samples.to_string(),
            status,
        ]);
    }
    fits.write_to(text);
    for skipped in &rescoring.skipped {
        let _ = writeln!(
            text,
            "\nNot re-scored: {}, seed {}: {}.",
            skipped.planner, skipped.seed_index, skipped.reason
        );
    }
}

/// "Along the mission": three metrics at every recorded sample count.
fn along_the_mission_section(
    text: &mut String,
    context: &ReportContext<'_>,
    by_planner: &ByPlanner<'_>,
) {
    let _ = writeln!(text, "\n## Along the mission\n");
    let _ = writeln!(
        text,
        "Mean across seeds at each recorded sample count (the rows of `summary.csv`: the state \
         after the first decision that reached the count).\n"
    );
    for metric in [Metric::Rmse, Metric::HotspotRmse, Metric::HotspotFraction] {
        let _ = writeln!(text, "{}:\n", metric.title());
        let planners = by_planner
            .iter()
            .map(|(planner, _)| (planner.as_str(), Align::Right));
        let mut table =
            MarkdownTable::header([("samples", Align::Right)].into_iter().chain(planners));
        for &count in context.summary_samples {
            let mut cells = vec![count.to_string()];
            for (_, own) in by_planner {
                let values: Vec<f64> = own
                    .iter()
                    .filter_map(|record| {
                        record_at(&record.outcome.decisions, count).map(|d| d.metric(metric))
                    })
                    .collect();
                cells.push(significant(Spread::of(&values).mean));
            }
            table.row(cells);
        }
        table.write_to(text);
        text.push('\n');
    }
}

/// "Paired comparisons across seeds": every later planner against every earlier one.
fn comparisons_section(text: &mut String, by_planner: &ByPlanner<'_>) {
    let _ = writeln!(text, "## Paired comparisons across seeds\n");
    let _ = writeln!(
        text,
        "For each pair of planners A, B (B listed after A in the configuration) and each final \
         metric and spread measure: the mean of the seed-by-seed differences B − A (both planners face the same \
         world on a seed), its 95% Student-t interval, the paired t test, and the sign test \
         (seeds with B > A and B < A, exact two-sided binomial p; ties dropped).\n"
    );
    for (a_index, (a_name, a_records)) in by_planner.iter().enumerate() {
        for (b_name, b_records) in by_planner.iter().skip(a_index + 1) {
            let _ = writeln!(text, "### {b_name} − {a_name}\n");
            let mut table = MarkdownTable::header([
                ("metric", Align::Left),
                ("pairs", Align::Right),
                ("mean B − A", Align::Right),
                ("95% interval", Align::Left),
                ("t", Align::Right),
                ("p (t)", Align::Right),
                ("B > A", Align::Right),
                ("B < A", Align::Right),
                ("p (sign)", Align::Right),
            ]);
            for quantity in Final::ALL {
                table.row(comparison_cells(quantity, a_records, b_records));
            }
            table.write_to(text);
            text.push('\n');
        }
    }
}

/// The cells of one row of a paired comparison: `quantity` of B minus A, seed by seed.
fn comparison_cells(
    quantity: Final,
    a_records: &[&TrialRecord],
    b_records: &[&TrialRecord],
) -> [String; 9] {
    let a_values = final_values(a_records, quantity);
    let b_values = final_values(b_records, quantity);
    let (a, b): (Vec<f64>, Vec<f64>) = a_values
        .iter()
        .filter_map(|(seed, a)| b_values.get(seed).map(|b| (*a, *b)))
        .unzip();
    let comparison = PairedComparison::of(&a, &b);
    let spread = comparison.difference;
    let interval = if spread.ci95_half_width.is_finite() {
        format!(
            "[{}, {}]",
            significant(spread.mean - spread.ci95_half_width),
            significant(spread.mean + spread.ci95_half_width)
        )
    } else {
        "n/a".to_owned()
    };
    let t = if comparison.t_statistic.is_finite() {
        format!("{:.3}", comparison.t_statistic)
    } else {
        "n/a".to_owned()
    };
    [
        quantity.title().to_owned(),
        comparison.pairs.to_string(),
        significant(spread.mean),
        interval,
        t,
        p_value(comparison.t_p_value),
        comparison.b_greater.to_string(),
        comparison.b_less.to_string(),
        p_value(comparison.sign_p_value),
    ]
}

/// "Figures": the error and hotspot curves, and each planner's path figure.
fn figures_section(text: &mut String, context: &ReportContext<'_>, by_planner: &ByPlanner<'_>) {
    let _ = writeln!(text, "## Figures\n");
    let _ = writeln!(
        text,
        "Error curves on a logarithmic axis (mean and 95% interval of the mean across seeds):\n"
    );
    let _ = writeln!(text, "![Error curves](figures/{ERRORS_FIGURE})\n");
    let _ = writeln!(text, "Fraction of the samples taken in hotspots:\n");
    let _ = writeln!(
        text,
        "![Hotspot-sample fraction](figures/{HOTSPOT_FIGURE})\n"
    );
    for (planner, own) in by_planner {
        let shown = own
            .iter()
            .map(|record| record.spec.seed_index)
            .find(|seed| *seed == context.figure_seed)
            .or_else(|| own.iter().map(|record| record.spec.seed_index).min());
        if let Some(seed) = shown {
            let _ = writeln!(
                text,
                "{planner}, seed {seed}: path over the ground truth (left), samples over the final \
                 estimate (right):\n"
            );
            let _ = writeln!(
                text,
                "![{planner} path and estimate](figures/{})\n",
                paths_figure(planner)
            );
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_support::{decision, synthetic_outcome};
    use crate::trials::TrialSpec;

    #[test]
    fn significant_digits_adapt_to_magnitude() {
        let table = [
            (0.0, "0"),
            (0.012_345_6, "0.01235"),
            (1.5, "1.500"),
            (1234.56, "1235"),
            (123_456.0, "123456"),
            (-0.25, "-0.2500"),
            (f64::NAN, "n/a"),
        ];
        for (value, expected) in table {
            assert_eq!(significant(value), expected, "{value}");
        }
    }

    fn record(
        planner: &str,
        planner_index: usize,
        seed_index: u64,
        final_rmse: f64,
    ) -> TrialRecord {
        let mut outcome = synthetic_outcome(planner, seed_index, 30, 10, 2);
        let last = outcome.decisions.len() - 1;
        outcome.decisions[last] = decision(last, 30, final_rmse);
        TrialRecord {
            experiment: "e".to_owned(),
            config_hash: "cafe".to_owned(),
            spec: TrialSpec {
                trial_index: seed_index * 2 + planner_index as u64,
                planner_index,
                planner: planner.to_owned(),
                seed_index,
                world_seed: 0,
                trial_seed: 0,
            },
            outcome,
        }
    }

    #[test]
    fn report_tabulates_final_metrics_and_paired_differences() {
        let planners = vec!["info".to_owned(), "pareto".to_owned()];
        let mut records = Vec::new();
        for seed in 0..4 {
            records.push(record("info", 0, seed, 1.0 + seed as f64));
            records.push(record(
                "pareto",
                1,
                seed,
                0.5 + seed as f64 + 0.1 * (seed % 2) as f64,
            ));
        }
        // One pareto mission got stuck after dropping two readings and driving 3 km.
        let stuck = &mut records[3].outcome;
        stuck.end = pmcts_sim::record::MissionEnd::Stuck {
            decision: 4,
            pose: [1.0, 2.0, 0.0],
            reason: "boxed in".to_owned(),
        };
        stuck.dropped_samples = 2;
        stuck.distance = 3_000.0;
        let context = ReportContext {
            experiment: "synthetic",
            description: "Gaussian sources.",
            planners: &planners,
            base_seed: 7,
            config_hash: "cafe",
            summary_samples: &[10, 30],
            figure_seed: 0,
            budget_and_interval: Some((40, 200.0)),
            rescoring: None,
        };
        let text = render(&context, &records);
        assert!(text.starts_with("# Experiment `synthetic`\n\nGaussian sources.\n"));
        assert!(text.contains("2 planners x 4 seeds (seed indices 0-3), base seed 7"));
        // info final RMSE 1, 2, 3, 4: mean 2.5, std 1.291.
        let info_row = text
            .lines()
            .find(|line| line.starts_with("| info | 4 | 30 |"))
            .unwrap();
        assert!(info_row.contains("| 2.500 ± 1.291 |"), "{info_row}");
        // Driving: ends counted, dropped readings summed, distances in km.
        let driving = text.split("## Driving").nth(1).unwrap();
        assert!(driving.contains("At least 8.000 km"), "{driving}");
        let info_driving = driving.lines().find(|l| l.starts_with("| info |")).unwrap();
        assert!(
            info_driving.starts_with("| info | 4 | 0 | 0 | 0 | 6.000 ± 0 |"),
            "{info_driving}"
        );
        let pareto_driving = driving
            .lines()
            .find(|l| l.starts_with("| pareto |"))
            .unwrap();
        assert!(
            pareto_driving.starts_with("| pareto | 3 | 1 | 0 | 2 |"),
            "{pareto_driving}"
        );
        // pareto - info differences -0.5, -0.4, -0.5, -0.4: all four seeds lower.
        let section = text.split("### pareto − info").nth(1).unwrap();
        let rmse_row = section
            .lines()
            .find(|line| line.starts_with("| RMSE |"))
            .unwrap();
        let cells: Vec<&str> = rmse_row.split('|').map(str::trim).collect();
        assert_eq!(cells[2], "4");
        assert_eq!(cells[3], "-0.4500");
        assert_eq!((cells[7], cells[8]), ("0", "4"));
        assert_eq!(cells[9], "0.1250");
        // Spread measures: their own table and rows in every paired comparison.
        let spread_section = text.split("## Sample spread").nth(1).unwrap();
        let info_spread = spread_section
            .lines()
            .find(|line| line.starts_with("| info |"))
            .unwrap();
        let expected = sample_spread(
            &records[0].outcome.samples,
            &records[0].outcome.grid,
            REPORT_BLOCKS,
        );
        assert!(expected.coverage > 0.0 && expected.entropy > 0.0);
        assert_eq!(info_spread.split('|').count(), 5, "{info_spread}");
        assert_eq!(
            section
                .lines()
                .filter(|line| line.starts_with("| spread entropy |"))
                .count(),
            1
        );
        assert!(text.contains("![Error curves](figures/errors.png)"));
        assert!(text.contains("![pareto path and estimate](figures/paths_pareto.png)"));
        // The same records give the same text.
        assert_eq!(render(&context, &records), text);
    }
}
