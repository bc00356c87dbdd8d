//! Metric values on small grids against hand and NumPy computations, and every error case.

use pmcts_eval::{
    EvalError, GroundTruth, Metric, finite_median, hotspot_fraction, hotspot_mae, hotspot_mask,
    hotspot_rmse, mae, rmse, try_hotspot_fraction, try_hotspot_fraction_by, try_hotspot_mae,
    try_hotspot_rmse, try_mae, try_rmse,
};

const NAN: f64 = f64::NAN;

/// One grid: truth, estimate, sample cells and the expected values.
struct Case {
    name: &'static str,
    truth: &'static [f64],
    estimate: &'static [f64],
    samples: &'static [usize],
    median: f64,
    hotspots: &'static [usize],
    rmse: f64,
    mae: f64,
    hotspot_rmse: f64,
    hotspot_mae: f64,
    hotspot_fraction: f64,
}

/// The NumPy cases were computed with NumPy 2.4 as
/// `valid = np.isfinite(t); med = np.median(t[valid]); hot = valid & (t > med)`,
/// `err = e[valid] - t[valid]`, `rmse = np.sqrt(np.mean(err**2))`, `mae = np.mean(np.abs(err))`,
/// the same on `e[hot] - t[hot]`, and `frac = np.mean(hot[samples])`, printed with `repr`.
const CASES: &[Case] = &[
    // By hand: errors 0.5, 0, -1, 1; median 2.5; hotspots 3 and 4 (errors -1, 1).
    Case {
        name: "hand_1x4",
        truth: &[1.0, 2.0, 3.0, 4.0],
        estimate: &[1.5, 2.0, 2.0, 5.0],
        samples: &[3, 0],
        median: 2.5,
        hotspots: &[2, 3],
        rmse: 0.75,
        mae: 0.625,
        hotspot_rmse: 1.0,
        hotspot_mae: 1.0,
        hotspot_fraction: 0.5,
    },
    // By hand: even count with two values tied at the median 2.5, which are not hotspots.
    Case {
        name: "hand_even_tie",
        truth: &[1.0, 2.0, 3.0, 4.0, 2.5, 2.5],
        estimate: &[1.0, 2.0, 4.0, 4.0, 2.5, 0.5],
        samples: &[4, 5, 2],
        median: 2.5,
        hotspots: &[2, 3],
        // Errors 0, 0, 1, 0, 0, -2: squares sum to 5 over 6 cells.
        rmse: 0.912_870_929_175_276_8,
        mae: 0.5,
        hotspot_rmse: std::f64::consts::FRAC_1_SQRT_2,
        hotspot_mae: 0.5,
        hotspot_fraction: 1.0 / 3.0,
    },
    // NumPy: 3 x 3, two masked cells (their estimates 5.0 and 0.0 are ignored), odd count.
    Case {
        name: "numpy_masked_3x3",
        truth: &[0.3, NAN, 1.7, 2.2, 0.9, NAN, 1.1, 3.4, 0.5],
        estimate: &[0.1, 5.0, 1.9, 2.0, 1.4, 0.0, 1.0, 2.6, 0.8],
        samples: &[0, 2, 3, 7, 7, 8],
        median: 1.1,
        hotspots: &[2, 3, 7],
        rmse: 0.398_210_281_850_467_2,
        mae: 0.328_571_428_571_428_57,
        hotspot_rmse: 0.489_897_948_556_635_54,
        hotspot_mae: 0.399_999_999_999_999_97,
        hotspot_fraction: 0.666_666_666_666_666_6,
    },
    // NumPy: 4 x 4 with many values tied at the median 2 (none of them hotspots).
    Case {
        name: "numpy_ties_4x4",
        truth: &[
            1.0, 2.0, 2.0, 3.0, 2.0, 2.0, 5.0, 1.0, 0.0, 2.0, 4.0, 2.0, 2.0, 6.0, 2.0, 1.0,
        ],
        estimate: &[
            1.2, 2.1, 1.8, 3.5, 2.0, 2.4, 4.1, 0.7, 0.3, 2.2, 4.4, 1.9, 2.6, 5.1, 2.0, 1.3,
        ],
        samples: &[6, 13, 1, 10, 0],
        median: 2.0,
        hotspots: &[3, 6, 10, 13],
        rmse: 0.430_116_263_352_131_5,
        mae: 0.337_500_000_000_000_13,
        hotspot_rmse: 0.712_390_342_438_750_7,
        hotspot_mae: 0.675_000_000_000_000_3,
        hotspot_fraction: 0.6,
    },
    // NumPy: 3 x 4, two masked cells, an even count of finite values whose middle two tie at 4,
    // and a sample (cell 2) in a masked cell, which counts as not in a hotspot.
    Case {
        name: "numpy_even_masked_3x4",
        truth: &[4.0, 4.0, NAN, 7.5, -1.0, 2.5, 4.0, NAN, 9.0, 0.0, 4.0, 6.0],
        estimate: &[3.0, 4.5, 1.0, 8.0, -0.5, 2.0, 3.5, 2.0, 7.0, 0.5, 4.0, 6.5],
        samples: &[3, 8, 0, 11, 2, 5, 5],
        median: 4.0,
        hotspots: &[3, 8, 11],
        rmse: 0.821_583_836_257_749_2,
        mae: 0.65,
        hotspot_rmse: 1.224_744_871_391_589,
        hotspot_mae: 1.0,
        hotspot_fraction: 0.428_571_428_571_428_55,
    },
];

fn assert_close(got: f64, expected: f64, what: &str) {
    assert!(
        (got - expected).abs() <= 1e-12 * (1.0 + expected.abs()),
        "{what}: got {got}, expected {expected}"
    );
}

#[test]
fn metrics_match_hand_and_numpy_values() {
    for case in CASES {
        let name = case.name;
        assert_close(finite_median(case.truth).unwrap(), case.median, name);
        let mask = hotspot_mask(case.truth);
        let hot: Vec<usize> = (0..mask.len()).filter(|&i| mask[i]).collect();
        assert_eq!(hot, case.hotspots, "{name}: hotspot cells");
        assert_close(rmse(case.truth, case.estimate), case.rmse, name);
        assert_close(mae(case.truth, case.estimate), case.mae, name);
        assert_close(
            hotspot_rmse(case.truth, case.estimate),
            case.hotspot_rmse,
            name,
        );
        assert_close(
            hotspot_mae(case.truth, case.estimate),
            case.hotspot_mae,
            name,
        );
        assert_close(
            hotspot_fraction(&mask, case.samples),
            case.hotspot_fraction,
            name,
        );
        assert_close(
            try_rmse(case.truth, case.estimate).unwrap(),
            case.rmse,
            name,
        );
        assert_close(try_mae(case.truth, case.estimate).unwrap(), case.mae, name);
        assert_close(
            try_hotspot_rmse(case.truth, case.estimate).unwrap(),
            case.hotspot_rmse,
            name,
        );
        assert_close(
            try_hotspot_mae(case.truth, case.estimate).unwrap(),
            case.hotspot_mae,
            name,
        );

        // The precomputed ground truth gives the same numbers in one pass.
        let ground_truth = GroundTruth::new(case.truth).unwrap();
        assert_eq!(ground_truth.hotspot_mask(), &mask[..]);
        assert_eq!(ground_truth.n_hotspots(), case.hotspots.len());
        assert_eq!(
            ground_truth.n_valid(),
            case.truth.iter().filter(|v| v.is_finite()).count()
        );
        assert_close(ground_truth.median(), case.median, name);
        let metrics = ground_truth.metrics(case.estimate, case.samples).unwrap();
        let expected = [
            case.rmse,
            case.mae,
            case.hotspot_rmse,
            case.hotspot_mae,
            case.hotspot_fraction,
        ];
        for (metric, value) in Metric::ALL.into_iter().zip(expected) {
            assert_close(metrics.get(metric), value, &format!("{name} {metric}"));
        }
        // The lookup-closure form of the fraction agrees.
        let by_lookup =
            try_hotspot_fraction_by(case.samples.iter(), |&cell| ground_truth.is_hotspot(cell))
                .unwrap();
        assert_close(by_lookup, case.hotspot_fraction, name);
        let peak_by_lookup =
            try_hotspot_fraction_by(case.samples.iter(), |&cell| ground_truth.peak_mask()[cell])
                .unwrap();
        let with_fraction = ground_truth
            .metrics_with_fractions(case.estimate, by_lookup, peak_by_lookup)
            .unwrap();
        assert_eq!(with_fraction, metrics);
    }
}

#[test]
fn perfect_estimate_scores_zero() {
    let truth = [0.5, NAN, 2.0, 7.0, 3.0];
    let estimate = [0.5, NAN, 2.0, 7.0, 3.0];
    assert_eq!(rmse(&truth, &estimate), 0.0);
    assert_eq!(mae(&truth, &estimate), 0.0);
    assert_eq!(hotspot_rmse(&truth, &estimate), 0.0);
    assert_eq!(hotspot_mae(&truth, &estimate), 0.0);
}

#[test]
fn median_and_mask_edge_cases() {
    // (values, median, hotspot mask)
    let cases: [(&[f64], Option<f64>, &[bool]); 7] = [
        (&[], None, &[]),
        (&[NAN, NAN], None, &[false, false]),
        (&[5.0], Some(5.0), &[false]),
        (
            &[5.0, 5.0, 5.0, 5.0],
            Some(5.0),
            &[false, false, false, false],
        ),
        (&[3.0, 1.0], Some(2.0), &[true, false]),
        // Infinite values are masked like NaN: median of 1, 2, 3 is 2.
        (
            &[f64::INFINITY, 1.0, 3.0, f64::NEG_INFINITY, 2.0],
            Some(2.0),
            &[false, false, true, false, false],
        ),
        // -0.0 and 0.0 tie at the median.
        (&[-0.0, 0.0, 1.0], Some(0.0), &[false, false, true]),
    ];
    for (values, median, mask) in cases {
        assert_eq!(finite_median(values), median, "{values:?}");
        assert_eq!(hotspot_mask(values), mask, "{values:?}");
    }
}

#[test]
fn undefined_metrics_are_nan_and_errors_say_why() {
    let truth = [1.0, 2.0, 3.0];
    // Different lengths.
    assert!(rmse(&truth, &[1.0, 2.0]).is_nan());
    assert!(mae(&truth, &[1.0, 2.0]).is_nan());
    assert!(hotspot_rmse(&truth, &[1.0]).is_nan());
    assert_eq!(
        try_rmse(&truth, &[1.0, 2.0]),
        Err(EvalError::LengthMismatch {
            truth: 3,
            estimate: 2
        })
    );
    assert_eq!(
        try_hotspot_mae(&truth, &[]),
        Err(EvalError::LengthMismatch {
            truth: 3,
            estimate: 0
        })
    );
    // No unmasked cell.
    assert!(rmse(&[NAN, NAN], &[1.0, 2.0]).is_nan());
    assert_eq!(
        try_mae(&[NAN, NAN], &[1.0, 2.0]),
        Err(EvalError::NoValidCells { n_cells: 2 })
    );
    assert_eq!(
        try_rmse(&[], &[]),
        Err(EvalError::NoValidCells { n_cells: 0 })
    );
    assert_eq!(
        try_hotspot_rmse(&[NAN], &[1.0]),
        Err(EvalError::NoValidCells { n_cells: 1 })
    );
    // No hotspot: a constant field.
    assert!(hotspot_mae(&[2.0, 2.0, NAN], &[1.0, 2.0, 3.0]).is_nan());
    assert_eq!(
        try_hotspot_rmse(&[2.0, 2.0, NAN], &[1.0, 2.0, 3.0]),
        Err(EvalError::NoHotspots {
            median: 2.0,
            n_valid: 2
        })
    );
    assert!(try_rmse(&[2.0, 2.0, NAN], &[1.0, 2.0, 3.0]).is_ok());
    // A non-finite estimate where the truth is known; at a masked cell it is ignored.
    assert!(rmse(&truth, &[1.0, NAN, 3.0]).is_nan());
    assert_eq!(
        try_rmse(&truth, &[1.0, f64::INFINITY, 3.0]),
        Err(EvalError::NonFiniteEstimate {
            index: 1,
            value: f64::INFINITY
        })
    );
    assert!(matches!(
        try_hotspot_mae(&truth, &[1.0, 2.0, NAN]),
        Err(EvalError::NonFiniteEstimate { index: 2, .. })
    ));
    assert_eq!(rmse(&[1.0, NAN], &[1.0, NAN]), 0.0);
    // Fractions.
    let mask = [false, true];
    assert!(hotspot_fraction(&mask, &[]).is_nan());
    assert_eq!(try_hotspot_fraction(&mask, &[]), Err(EvalError::NoSamples));
    assert!(hotspot_fraction(&mask, &[1, 2]).is_nan());
    assert_eq!(
        try_hotspot_fraction(&mask, &[1, 2]),
        Err(EvalError::SampleCellOutOfRange {
            sample: 1,
            cell: 2,
            n_cells: 2
        })
    );
    assert_eq!(
        try_hotspot_fraction_by(std::iter::empty::<usize>(), |_| true),
        Err(EvalError::NoSamples)
    );
    let message = EvalError::SampleCellOutOfRange {
        sample: 1,
        cell: 2,
        n_cells: 2,
    }
    .to_string();
    assert!(
        message.contains("cell 2") && message.contains("2 cells"),
        "{message}"
    );
}

#[test]
fn ground_truth_rejects_unusable_grids_and_estimates() {
    assert_eq!(
        GroundTruth::new(&[]),
        Err(EvalError::NoValidCells { n_cells: 0 })
    );
    assert_eq!(
        GroundTruth::new(&[NAN, NAN, NAN]),
        Err(EvalError::NoValidCells { n_cells: 3 })
    );
    assert_eq!(
        GroundTruth::new(&[1.0, NAN, 1.0]),
        Err(EvalError::NoHotspots {
            median: 1.0,
            n_valid: 2
        })
    );
    let ground_truth = GroundTruth::new(&[1.0, NAN, 3.0, 2.0]).unwrap();
    assert_eq!(ground_truth.len(), 4);
    assert!(!ground_truth.is_empty());
    assert_eq!(ground_truth.values()[3], 2.0);
    assert!(
        ground_truth.is_hotspot(2) && !ground_truth.is_hotspot(1) && !ground_truth.is_hotspot(99)
    );
    let estimate = [1.0, 0.0, 3.0, 2.0];
    assert_eq!(
        ground_truth.metrics(&estimate[..3], &[0]),
        Err(EvalError::LengthMismatch {
            truth: 4,
            estimate: 3
        })
    );
    assert_eq!(
        ground_truth.metrics(&estimate, &[]),
        Err(EvalError::NoSamples)
    );
    assert_eq!(
        ground_truth.metrics(&estimate, &[4]),
        Err(EvalError::SampleCellOutOfRange {
            sample: 0,
            cell: 4,
            n_cells: 4
        })
    );
    assert!(matches!(
        ground_truth.metrics(&[1.0, 0.0, NAN, 2.0], &[0]),
        Err(EvalError::NonFiniteEstimate { index: 2, .. })
    ));
    for fraction in [-0.1, 1.5, NAN] {
        assert!(matches!(
            ground_truth.metrics_with_fractions(&estimate, fraction, 0.5),
            Err(EvalError::FractionOutOfRange { .. })
        ));
        assert!(matches!(
            ground_truth.metrics_with_fractions(&estimate, 0.5, fraction),
            Err(EvalError::FractionOutOfRange { .. })
        ));
    }
    // Errors 1, 0, 0 on the unmasked cells (the masked cell's 5.0 is ignored); the only hotspot
    // (above the median 2) is cell 2, estimated exactly.
    let metrics = ground_truth
        .metrics(&[2.0, 5.0, 3.0, 2.0], &[2, 0])
        .unwrap();
    assert_close(metrics.rmse, (1.0f64 / 3.0).sqrt(), "rmse");
    assert_close(metrics.mae, 1.0 / 3.0, "mae");
    assert_eq!(
        (
            metrics.hotspot_rmse,
            metrics.hotspot_mae,
            metrics.hotspot_fraction
        ),
        (0.0, 0.0, 0.5)
    );
}

#[test]
fn peaks_are_the_cells_above_the_midpoint_of_the_range() {
    // Range [0, 10] over the finite cells: the midpoint is 5; 5 itself is not a peak, and the
    // masked cell never is.
    let truth = [0.0, 5.0, 6.0, NAN, 10.0, 1.0, 1.0, 1.0];
    assert_eq!(
        pmcts_eval::peak_mask(&truth),
        [false, false, true, false, true, false, false, false]
    );
    // The median rule marks half of the finite cells (above 1), the peak rule only two: on a
    // flat background with a few sources they differ.
    assert_eq!(hotspot_mask(&truth).iter().filter(|&&h| h).count(), 3);
    assert!(pmcts_eval::peak_mask(&[2.0, 2.0, 2.0]).iter().all(|&p| !p));
    let ground_truth = GroundTruth::new(&truth).unwrap();
    assert_eq!(ground_truth.peak_mask(), pmcts_eval::peak_mask(&truth));
    // Errors of 1 on the two peaks only: peak RMSE and MAE 1, global RMSE sqrt(2 / 7).
    let estimate = [0.0, 5.0, 7.0, NAN, 9.0, 1.0, 1.0, 1.0];
    let metrics = ground_truth.metrics(&estimate, &[2, 4, 0, 1]).unwrap();
    assert_close(metrics.peak_rmse, 1.0, "peak rmse");
    assert_close(metrics.peak_mae, 1.0, "peak mae");
    assert_close(metrics.peak_fraction, 0.5, "peak fraction");
    assert_close(metrics.rmse, (2.0f64 / 7.0).sqrt(), "rmse");
    assert_eq!(metrics.get(Metric::PeakRmse), metrics.peak_rmse);
}

#[test]
fn a_tally_gives_the_metrics_of_the_cells_it_counted_at_every_prefix() {
    use pmcts_eval::SampleTally;
    // A masked cell, a spread of values, samples revisiting cells in a fixed pseudo-random order.
    let truth_values = [0.1, NAN, 0.9, 0.4, 0.7, 0.2, 1.0, 0.55, 0.3];
    let truth = GroundTruth::new(&truth_values).unwrap();
    let estimate = [0.2, 0.0, 0.8, 0.4, 0.6, 0.3, 0.9, 0.5, 0.3];
    let cells: Vec<usize> = (0..40).map(|i| (i * 7 + i / 3) % 9).collect();
    let mut tally = SampleTally::default();
    assert!(matches!(
        truth.metrics_from_tally(&estimate, &tally),
        Err(EvalError::NoSamples)
    ));
    for (n, &cell) in cells.iter().enumerate() {
        tally.add(&truth, cell).unwrap();
        assert_eq!(tally.samples(), n + 1);
        assert_eq!(
            truth.metrics_from_tally(&estimate, &tally).unwrap(),
            truth.metrics(&estimate, &cells[..=n]).unwrap(),
            "after {} samples",
            n + 1
        );
    }
    let before = tally;
    assert!(matches!(
        tally.add(&truth, 9),
        Err(EvalError::SampleCellOutOfRange {
            cell: 9,
            n_cells: 9,
            ..
        })
    ));
    assert_eq!(tally, before, "a rejected cell is not counted");
}
