//! Deep Sea Treasure: Pareto MCTS against linearly scalarised UCT in a plan-act loop.
//!
//! At every step the submarine plans with a fresh search budget from its current state, takes
//! the most visited root action, and replans, until it reaches a treasure or runs out of time.
//! Pareto MCTS runs over many seeds; weighted-sum UCT runs over a sweep of weights
//! `(w, 1 - w)` on (treasure, -time). The report lists which treasures each method reaches and
//! the hypervolume of what it reaches.
//!
//! ```text
//! cargo run --release -p pmcts-core --example deep_sea_treasure -- [SEEDS] [ITERATIONS]
//! ```

use pmcts_core::pareto::{hypervolume, non_dominated};
use pmcts_core::scalarize::Scalarized;
use pmcts_core::search::{Budget, Problem, Search, SearchConfig};
use pmcts_core::testbeds::{DEEP_SEA_TREASURE_FRONT, DeepSeaTreasure, SubmarineState};
use rand_chacha::ChaCha8Rng;
use rand_core::SeedableRng;
use std::collections::BTreeMap;

/// The hypervolume reference point (treasure 0, 25 moves).
const REFERENCE: [f64; 2] = [0.0, -25.0];
const WEIGHT_STEPS: u32 = 20;

fn main() {
    let mut args = std::env::args().skip(1);
    let seeds = parse_arg(args.next(), "SEEDS", 20);
    let iterations = parse_arg(args.next(), "ITERATIONS", 5000);
    let config = SearchConfig {
        budget: Budget::iterations(iterations),
        rollout_depth: 30,
        ..SearchConfig::default()
    };
    print_introduction(&config, iterations);
    report_pareto_mcts(config, seeds);
    report_weighted_sum(config, seeds);
}

/// Prints the title, the setting and the true front with its convex-hull points.
fn print_introduction(config: &SearchConfig, iterations: u64) {
    println!("# Deep Sea Treasure: Pareto MCTS vs weighted-sum UCT\n");
    println!(
        "Plan-act loop, {iterations} iterations per decision, rollout depth {}, exploration {}, \
         min/max normalisation. Outcome = (treasure value, -moves); reference point for the \
         hypervolume {REFERENCE:?}.\n",
        config.rollout_depth, config.exploration
    );
    let true_front: Vec<f64> = DEEP_SEA_TREASURE_FRONT
        .iter()
        .flat_map(|&(v, t)| [v, t])
        .collect();
    println!(
        "The true front has 10 points; its hypervolume is {:.1}. Points on its convex hull \
         (the only ones any weighted sum can prefer): {:?}.\n",
        hypervolume(&true_front, 2, &REFERENCE).unwrap(),
        convex_hull_treasures()
    );
}

/// Runs Pareto MCTS over `seeds` seeds with each decision rule and reports each rule's outcomes.
fn report_pareto_mcts(config: SearchConfig, seeds: u64) {
    let rules = [
        (
            Decision::MostVisited,
            "Pareto MCTS, most visited root action",
        ),
        (
            Decision::FrontBestIn(0),
            "Pareto MCTS, the root Pareto set's most valuable action",
        ),
        (
            Decision::FrontBestIn(1),
            "Pareto MCTS, the root Pareto set's quickest action",
        ),
    ];
    for (decision, name) in rules {
        let outcomes: Vec<(f64, f64)> = (0..seeds)
            .map(|seed| plan_act(&mut DeepSeaTreasure::new(), config, 2, decision, seed))
            .collect();
        report(name, &format!("{seeds} seeds"), &outcomes);
    }
}

/// Runs weighted-sum UCT over the sweep of weights (a quarter of the seeds each) and reports its
/// outcomes, then the treasures each weight reached.
fn report_weighted_sum(config: SearchConfig, seeds: u64) {
    let runs = seeds.div_ceil(4);
    let mut per_weight = Vec::new();
    for step in 0..=WEIGHT_STEPS {
        let w = f64::from(step) / f64::from(WEIGHT_STEPS);
        for seed in 0..runs {
            let mut problem = Scalarized::new(DeepSeaTreasure::new(), &[w, 1.0 - w]).unwrap();
            let outcome = plan_act(&mut problem, config, 1, Decision::MostVisited, seed);
            per_weight.push((w, outcome));
        }
    }
    let scalar_outcomes: Vec<(f64, f64)> = per_weight.iter().map(|&(_, outcome)| outcome).collect();
    report(
        "Weighted-sum UCT",
        &format!("{} weights x {runs} seeds", WEIGHT_STEPS + 1),
        &scalar_outcomes,
    );
    print_treasures_by_weight(&per_weight);
}

/// Prints a table of the treasure values reached by each weight `w` (one per seed).
fn print_treasures_by_weight(per_weight: &[(f64, (f64, f64))]) {
    println!("Treasure reached by weight w on treasure (1 - w on -time):\n");
    println!("| w | treasures (per seed) |\n|---|---|");
    let mut by_weight: BTreeMap<u32, Vec<String>> = BTreeMap::new();
    for &(w, (value, _)) in per_weight {
        by_weight
            .entry((w * f64::from(WEIGHT_STEPS)).round() as u32)
            .or_default()
            .push(format!("{value}"));
    }
    for (step, values) in by_weight {
        println!(
            "| {:.2} | {} |",
            f64::from(step) / f64::from(WEIGHT_STEPS),
            values.join(", ")
        );
    }
}

/// How the plan-act loop turns a search result into the action it takes.
#[derive(Clone, Copy, Debug)]
enum Decision {
    /// The paper's rule: the most visited root child.
    MostVisited,
    /// A preference applied after the search: the member of the root's Pareto set (by mean
    /// return) that is best in this objective.
    FrontBestIn(usize),
}

/// A whole-number command-line argument, or `default` when absent; exits with a message when
/// it is not a whole number.
fn parse_arg(arg: Option<String>, name: &str, default: u64) -> u64 {
    match arg.map(|text| text.parse::<u64>().map_err(|_| text)) {
        None => default,
        Some(Ok(value)) if value > 0 => value,
        Some(Ok(_)) => exit_usage(&format!("{name} must be at least 1")),
        Some(Err(text)) => exit_usage(&format!("{name} must be a whole number, got {text:?}")),
    }
}

/// Prints `message` and the usage line, and exits with status 2.
fn exit_usage(message: &str) -> ! {
    eprintln!("deep_sea_treasure: {message}\nusage: deep_sea_treasure [SEEDS] [ITERATIONS]");
    std::process::exit(2)
}

/// Runs one episode and returns (treasure value, -moves).
fn plan_act<P>(
    problem: &mut P,
    config: SearchConfig,
    n_objectives: usize,
    decision: Decision,
    seed: u64,
) -> (f64, f64)
where
    P: Problem<State = SubmarineState, Action = pmcts_core::testbeds::Move>,
{
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    // The submarine's moves and rewards depend on its state and the move alone, so the search
    // keeps its tree nodes' states and steps only into new nodes: the results of `Search::new`,
    // with fewer steps.
    let mut search = Search::closed_loop(config, n_objectives).expect("valid configuration");
    let mut state = DeepSeaTreasure::start();
    let mut reward = vec![0.0; n_objectives];
    while !problem.is_terminal(&state) {
        search.reset();
        let result = search.run(problem, &state, &mut rng);
        let chosen = match decision {
            Decision::MostVisited => result.best,
            Decision::FrontBestIn(objective) => result.best_in_front_by(objective),
        };
        let Some(index) = chosen else { break };
        let action = result.children[index].action;
        problem.begin_trajectory(&state);
        state = problem.step(&state, &action, &mut reward);
    }
    let value = state.treasure.map_or(0.0, |col| {
        DeepSeaTreasure::treasure_values()[usize::from(col)]
    });
    (value, -f64::from(state.time))
}

/// Prints the episodes per outcome of one method, how many were Pareto-optimal and the
/// hypervolume of what it reached.
fn report(name: &str, runs: &str, outcomes: &[(f64, f64)]) {
    let mut counts: BTreeMap<(i64, i64), usize> = BTreeMap::new();
    for &(value, time) in outcomes {
        *counts.entry((value as i64, time as i64)).or_default() += 1;
    }
    let points: Vec<f64> = outcomes.iter().flat_map(|&(v, t)| [v, t]).collect();
    let front: Vec<(i64, i64)> = non_dominated(&points, 2)
        .into_iter()
        .map(|i| (outcomes[i].0 as i64, outcomes[i].1 as i64))
        .collect::<std::collections::BTreeSet<_>>()
        .into_iter()
        .collect();
    let optimal = outcomes
        .iter()
        .filter(|o| DEEP_SEA_TREASURE_FRONT.contains(o))
        .count();
    let distinct_optimal = counts
        .keys()
        .filter(|&&(v, t)| DEEP_SEA_TREASURE_FRONT.contains(&(v as f64, t as f64)))
        .count();
    println!("## {name} ({runs})\n");
    println!("| outcome (treasure, -moves) | episodes |\n|---|---|");
    for ((value, time), count) in &counts {
        println!("| ({value}, {time}) | {count} |");
    }
    println!(
        "\n{optimal} of {} episodes ended on a Pareto-optimal outcome; {distinct_optimal} distinct \
         optimal outcomes reached; hypervolume of all outcomes reached: {:.1}; their non-dominated \
         set: {front:?}.\n",
        outcomes.len(),
        hypervolume(&points, 2, &REFERENCE).unwrap()
    );
}

/// The treasures of the true front that maximise `w v - (1 - w) t` for some `w` in `[0, 1]`.
fn convex_hull_treasures() -> Vec<f64> {
    let mut supported = std::collections::BTreeSet::new();
    for step in 0..=10_000 {
        let w = f64::from(step) / 10_000.0;
        let best = DEEP_SEA_TREASURE_FRONT
            .iter()
            .max_by(|a, b| (w * a.0 + (1.0 - w) * a.1).total_cmp(&(w * b.0 + (1.0 - w) * b.1)))
            .unwrap();
        supported.insert(best.0 as i64);
    }
    supported.into_iter().map(|v| v as f64).collect()
}
