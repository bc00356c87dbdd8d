//! The study's text outputs: `report.md`, `conditions.csv`, `comparisons.csv` and
//! `world_diagnostics.csv`, from the conditions' results and the paired comparisons.
//!
//! Every compared quantity is a [`Measure`](crate::study::results::Measure): a metric together
//! with the model whose map it scores (the planner's own fit, or common hyperparameters) and, for
//! the hotspot metrics, the rule that defines the hotspot cells (`median`: above the truth's
//! median; `peak`: above the midpoint of its range). The CSV tables carry both as columns, the
//! report as words.

use crate::markdown::{Align, MarkdownTable};
use crate::report::{p_value, significant};
use crate::stats::Spread;
use crate::study::config::{StudyConfig, condition_label};
use crate::study::diagnostics::{WorldDiagnostic, diagnostic_properties, pearson, spearman};
use crate::study::figures::{DIAGNOSTICS_FIGURE, DIFFERENCES_FIGURE};
use crate::study::results::{ComparisonRow, ConditionResults, MEASURES, OWN_RMSE, interval};
use std::fmt::Write as _;

/// A sample count, or `never`.
fn samples_text(value: Option<usize>) -> String {
    value.map_or_else(|| "never".to_owned(), |s| s.to_string())
}

/// `conditions.csv`: per condition and planner, each measure's final mean and 95% interval,
/// and the mean samples per decision.
pub(crate) fn conditions_csv(config: &StudyConfig, results: &[ConditionResults<'_>]) -> String {
    let mut text = String::from(
        "condition,factor,level,registered,planner,metric,seeds,mean,ci95_low,ci95_high,model,hotspot_rule\n",
    );
    for (result, (_, experiment)) in results.iter().zip(&config.conditions) {
        let c = result.condition;
        let mut row = |planner: &str, name: &str, values: &[f64], model: &str, rule: &str| {
            let spread = Spread::of(values);
            let (low, high) = interval(&spread);
            let _ = writeln!(
                text,
                "{},{},\"{}\",{},{planner},{name},{},{},{low},{high},{model},{rule}",
                c.name, c.factor, c.level, c.registered, spread.count, spread.mean,
            );
        };
        for planner in experiment.planner_labels() {
            for measure in MEASURES {
                row(
                    &planner,
                    measure.metric.name(),
                    &result.measure_finals(&planner, measure),
                    measure.model_name(),
                    measure.rule(),
                );
            }
            let values = result.samples_per_decision(&planner);
            row(&planner, "samples_per_decision", &values, "none", "none");
        }
    }
    text
}

/// `comparisons.csv`: one row per condition, baseline and measure.
pub(crate) fn comparisons_csv(config: &StudyConfig, rows: &[ComparisonRow]) -> String {
    let mut text = String::from(
        "condition,baseline,metric,pairs,mean_difference,ci95_low,ci95_high,t,t_p,focus_greater,focus_less,sign_p,rmse_first_below,rmse_below_from,model,hotspot_rule\n",
    );
    for row in rows {
        let d = &row.comparison;
        let (low, high) = interval(&d.difference);
        let _ = writeln!(
            text,
            "{},{},{},{},{},{low},{high},{},{},{},{},{},{},{},{},{}",
            config.conditions[row.condition].0.name,
            row.baseline,
            row.measure.metric.name(),
            d.pairs,
            d.difference.mean,
            d.t_statistic,
            d.t_p_value,
            d.b_greater,
            d.b_less,
            d.sign_p_value,
            samples_text(row.first_below),
            samples_text(row.stays_below),
            row.measure.model_name(),
            row.measure.rule(),
        );
    }
    text
}

/// `world_diagnostics.csv`.
pub(crate) fn diagnostics_csv(diagnostics: &[WorldDiagnostic]) -> String {
    let mut text =
        String::from("seed,rmse_difference,hotspot_area_fraction,source_separation,field_range\n");
    for row in diagnostics {
        let _ = writeln!(
            text,
            "{},{},{},{},{}",
            row.seed_index,
            row.rmse_difference,
            row.hotspot_area_fraction,
            row.source_separation,
            row.field_range
        );
    }
    text
}

/// `report.md`.
pub(crate) fn render(
    config: &StudyConfig,
    results: &[ConditionResults<'_>],
    rows: &[ComparisonRow],
    diagnostics: &[WorldDiagnostic],
) -> String {
    let mut text = String::new();
    introduction(&mut text, config);
    conditions_table(&mut text, config);
    final_metrics_table(&mut text, config, results);
    for baseline in &config.study.baselines {
        baseline_section(&mut text, config, rows, baseline);
    }
    let _ = writeln!(
        text,
        "\n![final RMSE differences per condition](figures/{DIFFERENCES_FIGURE})\n"
    );
    diagnostics_section(&mut text, config, diagnostics);
    text
}

/// The title, the description, and how to read the tables.
fn introduction(text: &mut String, config: &StudyConfig) {
    let focus = &config.study.focus;
    let seeds = config
        .conditions
        .first()
        .map_or(0, |(_, e)| e.experiment.seeds);
    let _ = writeln!(text, "# Study `{}`\n", config.study.name);
    if !config.study.description.is_empty() {
        let _ = writeln!(text, "{}\n", config.study.description.trim());
    }
    let _ = writeln!(
        text,
        "{} conditions, {seeds} seeds each; every condition is reported, favourable or not. \
         Intervals are 95% Student-t intervals of the mean across seeds; differences are paired \
         seed by seed (`{focus}` minus the baseline), with the paired t test and the exact sign \
         test. Final values are at the end of the mission; \"samples per decision\" is the mean \
         length, in samples, of the primitives a planner chose.\n",
        config.conditions.len()
    );
    let _ = writeln!(
        text,
        "Two models: **own fit** scores each planner's own final map, whose GP hyperparameters its \
         mission refitted on its own samples; **common hyperparameters** scores the map rebuilt \
         from the same samples with one set of hyperparameters per world, fitted on the union of \
         all planners' samples there (`<condition>/rescored.csv`, \
         `<condition>/common_hyperparameters.csv`), so that a difference there comes from where \
         the planners sampled alone. Two hotspot rules: **median** (cells whose ground truth is \
         above its median: always half of the cells) and **peak** (above the midpoint of its \
         range: the sources themselves). The sample fractions depend on the samples only.\n"
    );
}

/// The table of conditions.
fn conditions_table(text: &mut String, config: &StudyConfig) {
    let _ = writeln!(text, "## Conditions\n");
    let mut table = MarkdownTable::header([
        ("condition", Align::Left),
        ("factor", Align::Left),
        ("level", Align::Left),
        ("pre-registered", Align::Left),
    ]);
    for (condition, _) in &config.conditions {
        let registered = if condition.registered {
            "yes"
        } else {
            "no, added later"
        };
        table.row([
            condition.name.as_str(),
            condition.factor.as_str(),
            condition.level.as_str(),
            registered,
        ]);
    }
    table.write_to(text);
}

/// A mean with its 95% interval.
fn mean_and_interval(values: &[f64]) -> String {
    let spread = Spread::of(values);
    let (low, high) = interval(&spread);
    format!(
        "{} [{}, {}]",
        significant(spread.mean),
        significant(low),
        significant(high)
    )
}

/// "Final metrics per planner": every measure and the samples per decision.
fn final_metrics_table(text: &mut String, config: &StudyConfig, results: &[ConditionResults<'_>]) {
    let _ = writeln!(text, "\n## Final metrics per planner\n");
    let mut columns = vec![
        ("condition".to_owned(), Align::Left),
        ("planner".to_owned(), Align::Left),
    ];
    columns.extend(
        MEASURES
            .iter()
            .map(|measure| (measure.title(), Align::Left)),
    );
    columns.push(("samples per decision".to_owned(), Align::Left));
    let mut table = MarkdownTable::header(columns);
    for (result, (_, experiment)) in results.iter().zip(&config.conditions) {
        for planner in experiment.planner_labels() {
            let mut cells = vec![condition_label(result.condition), planner.clone()];
            cells.extend(
                MEASURES
                    .iter()
                    .map(|&measure| mean_and_interval(&result.measure_finals(&planner, measure))),
            );
            cells.push(mean_and_interval(&result.samples_per_decision(&planner)));
            table.row(cells);
        }
    }
    table.write_to(text);
}

/// "`focus` minus `baseline`": every measure of every condition against one baseline.
fn baseline_section(
    text: &mut String,
    config: &StudyConfig,
    rows: &[ComparisonRow],
    baseline: &str,
) {
    let focus = &config.study.focus;
    let _ = writeln!(text, "\n## `{focus}` minus `{baseline}`\n");
    let _ = writeln!(
        text,
        "Negative error differences favour `{focus}`; positive sample-fraction differences do. \
         \"RMSE first below\" is the first sample count at which `{focus}`'s mean RMSE (own fit) \
         is below `{baseline}`'s, \"below from\" the count from which it stays below to the end.\n"
    );
    let mut table = MarkdownTable::header(
        [
            "condition",
            "metric",
            "model",
            "hotspot rule",
            "difference [95% interval]",
            "t p",
            "wins / losses",
            "sign p",
            "RMSE first below",
            "below from",
        ]
        .map(|title| (title, Align::Left)),
    );
    for row in rows.iter().filter(|r| r.baseline == baseline) {
        // The crossings are of the own-fit RMSE curves: shown on that row only.
        let crossing = |samples: Option<usize>| {
            if row.measure == OWN_RMSE {
                samples_text(samples)
            } else {
                String::new()
            }
        };
        let d = &row.comparison;
        let (low, high) = interval(&d.difference);
        let (wins, losses) = if row.measure.metric.higher_is_better() {
            (d.b_greater, d.b_less)
        } else {
            (d.b_less, d.b_greater)
        };
        table.row([
            condition_label(&config.conditions[row.condition].0),
            row.measure.metric.name().to_owned(),
            row.measure.model_title().to_owned(),
            row.measure.rule().to_owned(),
            format!(
                "{} [{}, {}]",
                significant(d.difference.mean),
                significant(low),
                significant(high)
            ),
            p_value(d.t_p_value),
            format!("{wins} / {losses}"),
            p_value(d.sign_p_value),
            crossing(row.first_below),
            crossing(row.stays_below),
        ]);
    }
    table.write_to(text);
}

/// "Which worlds favour `focus`": the reference condition's per-world correlations.
fn diagnostics_section(text: &mut String, config: &StudyConfig, diagnostics: &[WorldDiagnostic]) {
    let focus = &config.study.focus;
    let _ = writeln!(text, "## Which worlds favour `{focus}`\n");
    let baseline = config.study.baselines.first().map_or("", String::as_str);
    let _ = writeln!(
        text,
        "Condition `{}`: per seed, `{focus}` minus `{baseline}` final RMSE (own fit) against \
         properties of the world. Hotspot area fraction: the share of estimation cells above the \
         midpoint of the field's range; source separation: the smallest distance between two \
         source centres; field range: largest minus smallest value on the grid.\n",
        config.study.reference
    );
    let mut table = MarkdownTable::header(
        ["property", "Pearson r (p)", "Spearman rho (p)", "worlds"]
            .map(|title| (title, Align::Left)),
    );
    let difference: Vec<f64> = diagnostics.iter().map(|d| d.rmse_difference).collect();
    for (name, values) in diagnostic_properties(diagnostics) {
        let (r, rp, n) = pearson(&values, &difference);
        let (rho, rhop, _) = spearman(&values, &difference);
        table.row([
            name.to_owned(),
            format!("{} ({})", significant(r), p_value(rp)),
            format!("{} ({})", significant(rho), p_value(rhop)),
            n.to_string(),
        ]);
    }
    table.write_to(text);
    let favoured = difference.iter().filter(|d| **d < 0.0).count();
    let _ = writeln!(
        text,
        "\n`{focus}` has the lower final RMSE on {favoured} of {} worlds.\n",
        difference.len()
    );
    let _ = writeln!(
        text,
        "![per-world diagnostics](figures/{DIAGNOSTICS_FIGURE})"
    );
}
