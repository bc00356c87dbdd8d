//! Grid posterior and sequential conditioning against refit-and-subtract.

use pmcts_gp::{
    ConditionerSegment, ExactGp, FitOptions, GpError, GridPosterior, Kernel, KernelKind,
    PredictiveVariance, SequentialConditioner,
};

use super::{KINDS, fitted, grid, max_abs_diff, smooth_data};

fn grid_predictions(gp: &ExactGp, grid: &[f64]) -> (Vec<f64>, Vec<f64>) {
    let m = grid.len() / 2;
    let (mut mean, mut variance) = (vec![0.0; m], vec![0.0; m]);
    gp.predict(grid, &mut mean, &mut variance, PredictiveVariance::Latent)
        .unwrap();
    (mean, variance)
}

#[test]
fn grid_posterior_matches_the_gp_and_tracks_observations_like_a_refit() {
    for (case, kind) in KINDS.into_iter().enumerate() {
        for normalize_output in [false, true] {
            let options = FitOptions {
                normalize_output,
                ..FitOptions::default()
            };
            let (x, y) = smooth_data(30 + case as u64, 40);
            let kernel = Kernel::isotropic(kind, 0.8, 1.7).unwrap();
            let gp = ExactGp::fit(kernel.clone(), 0.01, &x, 2, &y, options).unwrap();
            let points = grid(9);
            let mut posterior = GridPosterior::new(&gp, &points).unwrap();
            let m = posterior.n_points();
            let (mean, variance) = grid_predictions(&gp, &points);
            let (mut got_mean, mut got_variance) = (vec![0.0; m], vec![0.0; m]);
            posterior.means(&mut got_mean);
            posterior.variances(&mut got_variance);
            assert!(max_abs_diff(&mean, &got_mean) < 1e-10);
            assert!(max_abs_diff(&variance, &got_variance) < 1e-10);
            // Samples snapped to grid cells (one repeated) and one off-grid sample.
            let mut x_all = x.clone();
            let mut y_all = y.clone();
            for (cell, value) in [(10usize, 0.3), (40, -0.2), (10, 0.35), (77, 1.1)] {
                posterior.observe_grid(cell, value).unwrap();
                x_all.extend_from_slice(&points[2 * cell..2 * cell + 2]);
                y_all.push(value);
            }
            posterior.observe_point(&[3.3, 7.1], 0.4).unwrap();
            x_all.extend_from_slice(&[3.3, 7.1]);
            y_all.push(0.4);
            assert_eq!(posterior.n_conditioning(), 45);
            // The refit keeps the first fit's standardisation only if normalisation is off;
            // with it on, the refit standardises differently, so compare against the GP
            // conditioned in the same standardised space.
            let refit = if normalize_output {
                let (offset, scale) = gp.output_transform();
                let standardised: Vec<f64> = y_all.iter().map(|v| (v - offset) / scale).collect();
                let plain = ExactGp::fit(
                    kernel.clone(),
                    0.01,
                    &x_all,
                    2,
                    &standardised,
                    FitOptions::default(),
                )
                .unwrap();
                let (mean, variance) = grid_predictions(&plain, &points);
                (
                    mean.iter().map(|v| offset + scale * v).collect::<Vec<_>>(),
                    variance
                        .iter()
                        .map(|v| v * scale * scale)
                        .collect::<Vec<_>>(),
                )
            } else {
                let refit = ExactGp::fit(kernel.clone(), 0.01, &x_all, 2, &y_all, options).unwrap();
                grid_predictions(&refit, &points)
            };
            posterior.means(&mut got_mean);
            posterior.variances(&mut got_variance);
            assert!(
                max_abs_diff(&refit.0, &got_mean) < 1e-9,
                "mean {}",
                max_abs_diff(&refit.0, &got_mean)
            );
            assert!(
                max_abs_diff(&refit.1, &got_variance) < 1e-9,
                "variance {}",
                max_abs_diff(&refit.1, &got_variance)
            );
            let mut column = vec![0.0; m];
            posterior.covariance_column(10, &mut column).unwrap();
            assert!((column[10] - posterior.variance(10)).abs() < 1e-15);
        }
    }
}

/// Sum over the grid of the variance removed by observing `extra` (refit-and-subtract).
fn refit_reduction(gp: &ExactGp, points: &[f64], extra: &[f64]) -> f64 {
    let (_, before) = grid_predictions(gp, points);
    let mut x = gp.inputs().to_vec();
    x.extend_from_slice(extra);
    let mut y = gp.targets().to_vec();
    y.extend(std::iter::repeat_n(0.0, extra.len() / 2));
    let refit = ExactGp::fit(
        gp.kernel().clone(),
        gp.noise_variance(),
        &x,
        2,
        &y,
        *gp.options(),
    )
    .unwrap();
    let (_, after) = grid_predictions(&refit, points);
    before.iter().zip(&after).map(|(b, a)| b - a).sum()
}

#[test]
fn sequential_reductions_sum_to_refit_and_subtract() {
    let points = grid(12);
    for kind in KINDS {
        let gp = fitted(kind, 40, 50, 0.02);
        let posterior = GridPosterior::new(&gp, &points).unwrap();
        let mut scratch = SequentialConditioner::with_capacity(&posterior, 8);
        // Grid cells along a path, a repeated cell, and off-grid points; more than the
        // initial capacity.
        enum Step {
            Cell(usize),
            Point([f64; 2]),
        }
        let plan = [
            Step::Cell(13),
            Step::Cell(14),
            Step::Point([2.5, 1.7]),
            Step::Cell(14),
            Step::Cell(27),
            Step::Point([2.5, 1.7]),
            Step::Cell(100),
            Step::Point([9.0, 9.5]),
            Step::Cell(143),
            Step::Cell(0),
        ];
        for _repeat in 0..2 {
            scratch.reset();
            assert!(scratch.is_empty());
            let mut sum = 0.0;
            let mut extra = Vec::new();
            let mut previous_variance = posterior.variance(27);
            for step in &plan {
                let gain = match step {
                    Step::Cell(cell) => {
                        extra.extend_from_slice(&points[2 * cell..2 * cell + 2]);
                        scratch.add_grid_point(*cell).unwrap()
                    }
                    Step::Point(p) => {
                        extra.extend_from_slice(p);
                        scratch.add_point(p).unwrap()
                    }
                };
                assert!(gain >= 0.0);
                sum += gain;
                let expected = refit_reduction(&gp, &points, &extra);
                assert!(
                    (sum - expected).abs() < 1e-9 * expected.max(1.0),
                    "{kind:?}: after {} candidates: {sum} vs refit {expected}",
                    extra.len() / 2
                );
                let variance = scratch.conditional_variance(27).unwrap();
                assert!(variance <= previous_variance + 1e-15);
                previous_variance = variance;
            }
            assert_eq!(scratch.len(), plan.len());
            assert!((scratch.total_reduction() - sum).abs() < 1e-12);
        }
        let cells = [5, 6, 7, 19, 31];
        let total = scratch.reduction_of_grid_points(&cells).unwrap();
        let extra: Vec<f64> = cells
            .iter()
            .flat_map(|&c| [points[2 * c], points[2 * c + 1]])
            .collect();
        assert!((total - refit_reduction(&gp, &points, &extra)).abs() < 1e-9);
    }
}

#[test]
fn conditioner_follows_the_posterior_after_observations() {
    let points = grid(8);
    let gp = fitted(KernelKind::Matern52, 41, 20, 0.01);
    let mut posterior = GridPosterior::new(&gp, &points).unwrap();
    posterior.observe_grid(3, 0.2).unwrap();
    posterior.observe_point(&[5.0, 5.0], -0.1).unwrap();
    let mut conditioned = gp.clone();
    conditioned
        .add_samples(&[points[6], points[7], 5.0, 5.0], &[0.2, -0.1])
        .unwrap();
    let mut scratch = SequentialConditioner::with_capacity(&posterior, 4);
    let total = scratch.add_grid_point(20).unwrap() + scratch.add_point(&[1.0, 8.0]).unwrap();
    let expected = refit_reduction(&conditioned, &points, &[points[40], points[41], 1.0, 8.0]);
    assert!((total - expected).abs() < 1e-9, "{total} vs {expected}");
}

#[test]
fn grid_errors_are_typed() {
    let points = grid(4);
    let gp = fitted(KernelKind::Rbf, 42, 10, 0.01);
    let mut posterior = GridPosterior::new(&gp, &points).unwrap();
    assert_eq!(
        posterior.observe_grid(16, 0.0),
        Err(GpError::IndexOutOfRange { index: 16, len: 16 })
    );
    assert_eq!(
        posterior.observe_point(&[1.0], 0.0),
        Err(GpError::DimensionMismatch {
            expected: 2,
            found: 1
        })
    );
    assert_eq!(
        posterior.observe_point(&[1.0, f64::NAN], 0.0),
        Err(GpError::NonFiniteInput { index: 0 })
    );
    assert_eq!(
        posterior.try_variance(99),
        Err(GpError::IndexOutOfRange { index: 99, len: 16 })
    );
    let mut scratch = SequentialConditioner::with_capacity(&posterior, 4);
    assert_eq!(
        scratch.add_grid_point(16),
        Err(GpError::IndexOutOfRange { index: 16, len: 16 })
    );
    // Noise-free repeated candidates make the block singular: a typed error, not a NaN.
    scratch.set_noise_variance(0.0).unwrap();
    scratch.add_grid_point(5).unwrap();
    assert!(matches!(
        scratch.add_grid_point(5),
        Err(GpError::NotPositiveDefinite { pivot: 1 })
    ));
    assert_eq!(scratch.len(), 1);
    assert!(scratch.set_noise_variance(-1.0).is_err());
    assert!(GridPosterior::new(&gp, &[0.0, 1.0, 2.0]).is_err());
}

#[test]
fn empty_gp_grid_posterior_is_the_prior() {
    let kernel = Kernel::isotropic(KernelKind::Matern32, 2.0, 1.0).unwrap();
    let gp = ExactGp::prior(kernel, 0.1, 2, FitOptions::default()).unwrap();
    let points = grid(3);
    let mut posterior = GridPosterior::new(&gp, &points).unwrap();
    assert!((posterior.total_variance() - 18.0).abs() < 1e-12);
    posterior.observe_grid(4, 1.0).unwrap();
    let mut conditioned = gp.clone();
    conditioned.add_samples(&points[8..10], &[1.0]).unwrap();
    let (mean, variance) = grid_predictions(&conditioned, &points);
    let (mut got_mean, mut got_variance) = (vec![0.0; 9], vec![0.0; 9]);
    posterior.means(&mut got_mean);
    posterior.variances(&mut got_variance);
    assert!(max_abs_diff(&mean, &got_mean) < 1e-12);
    assert!(max_abs_diff(&variance, &got_variance) < 1e-12);
}

/// One candidate of a replay test: a grid cell with a noise variance, or an arbitrary point.
#[derive(Clone, Copy)]
enum Pick {
    Grid(usize, f64),
    Point([f64; 2]),
}

fn add(scratch: &mut SequentialConditioner<'_>, pick: Pick) -> f64 {
    match pick {
        Pick::Grid(cell, noise) => {
            scratch.set_noise_variance(noise).unwrap();
            scratch.add_grid_point(cell).unwrap()
        }
        Pick::Point(x) => {
            scratch.set_noise_variance(0.01).unwrap();
            scratch.add_point(&x).unwrap()
        }
    }
}

fn bits(values: &[f64]) -> Vec<u64> {
    values.iter().map(|v| v.to_bits()).collect()
}

/// Truncating and replaying saved segments gives bit for bit the gains of adding the same
/// candidates again, so a tree search that caches per-edge segments returns the same numbers.
#[test]
fn truncation_and_segments_replay_bit_for_bit() {
    let points = grid(8);
    let gp = fitted(KernelKind::Matern52, 43, 25, 0.02);
    let posterior = GridPosterior::new(&gp, &points).unwrap();
    let noise = posterior.noise_variance();
    let picks = [
        Pick::Grid(3, noise),
        Pick::Grid(11, noise / 2.0),
        Pick::Point([2.5, 3.25]),
        Pick::Grid(3, noise),
        Pick::Grid(40, noise / 3.0),
        Pick::Point([6.0, 1.5]),
        Pick::Grid(63, noise),
    ];
    let mut reference = SequentialConditioner::with_capacity(&posterior, 8);
    let gains: Vec<f64> = picks.iter().map(|&p| add(&mut reference, p)).collect();
    for split in 0..=picks.len() {
        // Truncate, then add the rest again.
        let mut scratch = reference.clone();
        scratch.truncate(split);
        assert_eq!(scratch.len(), split);
        let expected_total = gains[..split].iter().fold(0.0, |t, g| t + g);
        assert_eq!(
            scratch.total_reduction().to_bits(),
            expected_total.to_bits()
        );
        let again: Vec<f64> = picks[split..]
            .iter()
            .map(|&p| add(&mut scratch, p))
            .collect();
        assert_eq!(bits(&again), bits(&gains[split..]), "split {split}");
        assert_eq!(
            scratch.total_reduction().to_bits(),
            reference.total_reduction().to_bits()
        );
        // Save the tail as a segment and replay it on a fresh prefix.
        let segment: ConditionerSegment = reference.segment_from(split);
        assert_eq!(
            (segment.start(), segment.len()),
            (split, picks.len() - split)
        );
        let tail: f64 = gains[split..].iter().sum();
        assert!((segment.reduction() - tail).abs() < 1e-12);
        assert!(segment.heap_bytes() >= segment.len() * posterior.n_points() * 8);
        let mut replayed = SequentialConditioner::with_capacity(&posterior, 8);
        for &pick in &picks[..split] {
            add(&mut replayed, pick);
        }
        replayed.extend_from_segment(&segment).unwrap();
        assert_eq!(replayed.len(), picks.len());
        assert_eq!(
            replayed.total_reduction().to_bits(),
            reference.total_reduction().to_bits()
        );
        for cell in [0, 3, 17, 63] {
            assert_eq!(
                replayed.conditional_variance(cell).unwrap().to_bits(),
                reference.conditional_variance(cell).unwrap().to_bits()
            );
        }
        // The replayed state conditions further exactly as the original does.
        let (mut a, mut b) = (reference.clone(), replayed);
        for pick in [Pick::Grid(20, noise), Pick::Point([4.0, 4.0])] {
            assert_eq!(add(&mut a, pick).to_bits(), add(&mut b, pick).to_bits());
        }
    }
}

#[test]
fn a_segment_replays_only_on_its_own_prefix() {
    let points = grid(5);
    let gp = fitted(KernelKind::Rbf, 44, 12, 0.01);
    let posterior = GridPosterior::new(&gp, &points).unwrap();
    let mut scratch = SequentialConditioner::with_capacity(&posterior, 4);
    scratch.add_grid_point(2).unwrap();
    scratch.add_grid_point(7).unwrap();
    let segment = scratch.segment_from(1);
    // Wrong prefix length.
    let mut empty = SequentialConditioner::with_capacity(&posterior, 4);
    assert_eq!(
        empty.extend_from_segment(&segment),
        Err(GpError::DimensionMismatch {
            expected: 1,
            found: 0
        })
    );
    assert!(empty.is_empty());
    // Right length, other candidate: the running total tells.
    empty.add_grid_point(9).unwrap();
    assert!(empty.extend_from_segment(&segment).is_err());
    assert_eq!(empty.len(), 1);
    // Another grid size.
    let other_points = grid(4);
    let other = GridPosterior::new(&gp, &other_points).unwrap();
    let mut foreign = SequentialConditioner::with_capacity(&other, 4);
    foreign.add_grid_point(2).unwrap();
    assert!(foreign.extend_from_segment(&segment).is_err());
    // Truncating past the end is a no-op; to zero is a reset.
    scratch.truncate(5);
    assert_eq!(scratch.len(), 2);
    scratch.truncate(0);
    assert!(scratch.is_empty());
    assert_eq!(scratch.total_reduction(), 0.0);
}

/// `add_grid_points` gives the gains, running total, state and work of the same candidates
/// added one at a time, bit for bit: after an arbitrary point, in batches of 1 to 9 cells
/// (chunks of two rows), with repeated cells, and with a cell whose pivot is not
/// positive (NaN, left out). Bad input adds nothing.
#[test]
fn batches_of_grid_points_are_bit_for_bit_one_at_a_time() {
    let points = grid(8);
    let gp = fitted(KernelKind::Matern52, 43, 25, 0.02);
    let posterior = GridPosterior::new(&gp, &points).unwrap();
    let noise = posterior.noise_variance();
    let batches: [&[(usize, f64)]; 4] = [
        &[(5, noise)],
        &[
            (12, noise / 2.0),
            (13, noise),
            (20, noise / 3.0),
            (12, noise),
        ],
        &[
            (1, noise),
            (60, noise / 4.0),
            (33, noise),
            (34, noise / 2.0),
            (35, noise),
            (36, noise),
            (44, noise / 5.0),
            (45, noise),
            (2, noise),
        ],
        &[(7, noise), (7, 1e-300), (9, noise)],
    ];
    let mut one = SequentialConditioner::with_capacity(&posterior, 4);
    let mut many = SequentialConditioner::with_capacity(&posterior, 4);
    for scratch in [&mut one, &mut many] {
        add(scratch, Pick::Point([2.5, 3.25]));
    }
    for batch in batches {
        let expected: Vec<f64> = batch
            .iter()
            .map(|&(cell, noise)| {
                one.set_noise_variance(noise).unwrap();
                one.add_grid_point(cell).unwrap_or(f64::NAN)
            })
            .collect();
        let mut gains = vec![0.0; batch.len()];
        let (len_before, reads_before) = (many.len(), many.work().shared_row_reads);
        many.add_grid_points(batch, &mut gains).unwrap();
        assert_eq!(bits(&gains), bits(&expected));
        assert_eq!(many.len(), one.len());
        assert_eq!(
            many.total_reduction().to_bits(),
            one.total_reduction().to_bits()
        );
        let (work, alone) = (many.work(), one.work());
        assert_eq!(work.candidates, alone.candidates);
        assert_eq!(work.row_multiply_adds, alone.row_multiply_adds);
        // The batch must read the earlier rows once; one at a time reads them per candidate.
        assert_eq!(
            work.shared_row_reads - reads_before,
            (len_before * posterior.n_points()) as u64
        );
        assert_eq!(alone.shared_row_reads, alone.row_multiply_adds);
        for cell in [0, 12, 33, 63] {
            assert_eq!(
                many.conditional_variance(cell).unwrap().to_bits(),
                one.conditional_variance(cell).unwrap().to_bits()
            );
        }
    }
    // The repeated cell with almost no noise has no positive pivot: NaN, and left out.
    let mut gains = vec![0.0; 3];
    let before = many.len();
    many.add_grid_points(batches[3], &mut gains).unwrap();
    assert!(gains[1].is_nan() && gains[0].is_finite() && gains[2].is_finite());
    assert_eq!(many.len(), before + 2);
    // Bad input: nothing is added.
    let len = many.len();
    let mut two = vec![0.0; 2];
    assert!(matches!(
        many.add_grid_points(&[(0, noise), (64, noise)], &mut two),
        Err(GpError::IndexOutOfRange { .. })
    ));
    assert!(matches!(
        many.add_grid_points(&[(0, noise), (1, -1.0)], &mut two),
        Err(GpError::InvalidHyperparameter { .. })
    ));
    assert!(matches!(
        many.add_grid_points(&[(0, noise)], &mut two),
        Err(GpError::DimensionMismatch { .. })
    ));
    assert_eq!(many.len(), len);
}
