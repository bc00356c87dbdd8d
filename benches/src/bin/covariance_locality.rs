//! How local the covariance the informative decision conditions on is: for a threshold on the
//! covariance columns (conditioning only on the cells whose covariance with the candidate is
//! above a tolerance), how many of a column's cells it would keep.
//!
//! ```text
//! cargo run --release -p pmcts-benches --bin covariance_locality
//! ```
//!
//! The decision benchmark's fixture (`pmcts_benches::decision`: the default world, 30 x 30
//! planning grid, the default kernel with its 1000 m length scale, a GP of `n` samples spread
//! uniformly over the 10 km x 10 km workspace), for `n` = 10, 100 and 1000 (the benchmark's):
//! for each cell `c`, the cells `g` with `|Sigma(g, c)| > tol Sigma(c, c)`, counted over the
//! grid's column of `c` and averaged over all columns, for tolerances from 1e-2 to 1e-9.

use pmcts_benches::decision::fixture;

const TOLERANCES: [f64; 4] = [1e-2, 1e-4, 1e-6, 1e-9];

fn main() {
    println!("cells kept per covariance column, mean over the columns, by tolerance");
    println!(
        "samples | cells | {}",
        TOLERANCES.map(|t| format!("{t:.0e}")).join(" | ")
    );
    for n_samples in [10, 100, 1000] {
        let posterior = fixture(n_samples).posterior;
        let m = posterior.n_points();
        let mut column = vec![0.0; m];
        let mut kept = [0usize; TOLERANCES.len()];
        for cell in 0..m {
            posterior
                .covariance_column(cell, &mut column)
                .expect("a grid cell");
            let variance = column[cell];
            for (count, tolerance) in kept.iter_mut().zip(TOLERANCES) {
                *count += column
                    .iter()
                    .filter(|value| value.abs() > tolerance * variance)
                    .count();
            }
        }
        let means = kept.map(|count| format!("{:.0}", count as f64 / m as f64));
        println!("{n_samples} | {m} | {}", means.join(" | "));
    }
}
