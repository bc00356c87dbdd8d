//! The metrics recorder and the hypervolume wrappers.

use pmcts_eval::{EvalError, Metric, Metrics, Recorder, hypervolume, hypervolume_of_vectors};

fn metrics(seed: f64) -> Metrics {
    Metrics {
        rmse: seed,
        mae: seed / 2.0,
        hotspot_rmse: seed * 3.0,
        hotspot_mae: seed + 1.0,
        hotspot_fraction: seed / 10.0,
        peak_rmse: seed * 5.0,
        peak_mae: seed + 2.0,
        peak_fraction: seed / 20.0,
    }
}

#[test]
fn recorder_keeps_a_time_series_by_column() {
    let mut recorder = Recorder::with_capacity(4);
    assert!(recorder.is_empty() && recorder.last().is_none() && recorder.at_samples(100).is_none());
    for (n_samples, seed) in [(10, 1.0), (20, 2.0), (20, 2.5), (40, 4.0)] {
        recorder.record(n_samples, metrics(seed)).unwrap();
    }
    assert_eq!(recorder.len(), 4);
    assert_eq!(recorder.n_samples(), [10, 20, 20, 40]);
    assert_eq!(recorder.rmse(), [1.0, 2.0, 2.5, 4.0]);
    assert_eq!(recorder.mae(), [0.5, 1.0, 1.25, 2.0]);
    assert_eq!(recorder.hotspot_rmse(), [3.0, 6.0, 7.5, 12.0]);
    assert_eq!(recorder.hotspot_mae(), [2.0, 3.0, 3.5, 5.0]);
    assert_eq!(recorder.hotspot_fraction(), [0.1, 0.2, 0.25, 0.4]);
    for metric in Metric::ALL {
        let expected: Vec<f64> = recorder.iter().map(|(_, m)| m.get(metric)).collect();
        assert_eq!(recorder.column(metric), &expected[..], "{metric}");
    }
    assert_eq!(recorder.get(1), Some((20, metrics(2.0))));
    assert_eq!(recorder.get(4), None);
    assert_eq!(recorder.last(), Some((40, metrics(4.0))));
    assert_eq!(recorder.iter().len(), 4);
    // (query, expected record): the latest record taken with at most that many samples.
    let lookups = [
        (5, None),
        (10, Some(10)),
        (19, Some(10)),
        (20, Some(20)),
        (39, Some(20)),
        (1000, Some(40)),
    ];
    for (query, expected) in lookups {
        assert_eq!(
            recorder.at_samples(query).map(|(n, _)| n),
            expected,
            "at_samples({query})"
        );
    }
    // At 20 samples the later of the two records wins.
    assert_eq!(recorder.at_samples(25).unwrap().1, metrics(2.5));
    // Counts may not go down; a refused record leaves the recorder unchanged.
    assert_eq!(
        recorder.record(39, metrics(9.0)),
        Err(EvalError::SamplesDecreased {
            previous: 40,
            given: 39
        })
    );
    assert_eq!(recorder.len(), 4);
    recorder.clear();
    assert!(
        recorder.is_empty() && recorder.rmse().is_empty() && recorder.hotspot_fraction().is_empty()
    );
    recorder.record(1, metrics(1.0)).unwrap();
    assert_eq!(recorder, {
        let mut fresh = Recorder::new();
        fresh.record(1, metrics(1.0)).unwrap();
        fresh
    });
}

#[test]
fn metric_names_match_the_summary_header() {
    let names: Vec<&str> = Metric::ALL.iter().map(|metric| metric.name()).collect();
    assert_eq!(
        names.join(","),
        "rmse,mae,hotspot_rmse,hotspot_mae,hotspot_fraction,peak_rmse,peak_mae,peak_fraction"
    );
    assert_eq!(Metric::HotspotMae.to_string(), "hotspot_mae");
}

#[test]
fn hypervolume_of_hand_computed_fronts() {
    // (points row-major, objectives, reference, expected)
    let cases: [(&[f64], usize, &[f64], f64); 5] = [
        // Staircase of three boxes: 3x1 + 2x2 + 1x3 minus overlaps = 1*3 + 1*2 + 1*1 = 6.
        (&[3.0, 1.0, 2.0, 2.0, 1.0, 3.0], 2, &[0.0, 0.0], 6.0),
        // A dominated point adds nothing.
        (&[3.0, 3.0, 1.0, 1.0], 2, &[0.0, 0.0], 9.0),
        // A point not beating the reference adds nothing; the reference shifts the boxes.
        (&[4.0, 2.0, 0.5, 9.0], 2, &[1.0, 1.0], 3.0),
        // One 3-D box 2 x 3 x 4, and the union with a 1 x 1 x 5 column: 24 + 1.
        (&[2.0, 3.0, 4.0, 1.0, 1.0, 5.0], 3, &[0.0, 0.0, 0.0], 25.0),
        // No points.
        (&[], 2, &[0.0, 0.0], 0.0),
    ];
    for (points, n_objectives, reference, expected) in cases {
        let volume = hypervolume(points, n_objectives, reference).unwrap();
        assert!(
            (volume - expected).abs() < 1e-12,
            "{points:?}: {volume} vs {expected}"
        );
        let vectors: Vec<&[f64]> = points.chunks(n_objectives).collect();
        assert_eq!(hypervolume_of_vectors(&vectors, reference).unwrap(), volume);
    }
}

#[test]
fn hypervolume_reports_bad_input() {
    assert!(matches!(
        hypervolume(&[1.0, f64::NAN], 2, &[0.0, 0.0]),
        Err(EvalError::Pareto(_))
    ));
    assert!(matches!(
        hypervolume(&[1.0, 2.0, 3.0], 2, &[0.0, 0.0]),
        Err(EvalError::Pareto(_))
    ));
    assert!(matches!(
        hypervolume(&[1.0, 2.0], 2, &[0.0]),
        Err(EvalError::Pareto(_))
    ));
    assert_eq!(
        hypervolume_of_vectors(&[vec![1.0, 2.0], vec![1.0]], &[0.0, 0.0]),
        Err(EvalError::VectorDimension {
            index: 1,
            len: 1,
            expected: 2
        })
    );
    let message = hypervolume(&[1.0, f64::NAN], 2, &[0.0, 0.0])
        .unwrap_err()
        .to_string();
    assert!(message.starts_with("hypervolume:"), "{message}");
}

#[cfg(feature = "serde")]
#[test]
fn recorder_round_trips_through_json_and_is_validated() {
    let mut recorder = Recorder::new();
    recorder.record(5, metrics(1.0)).unwrap();
    recorder.record(9, metrics(2.0)).unwrap();
    let json = serde_json::to_string(&recorder).unwrap();
    assert!(json.contains("\"n_samples\":[5,9]"), "{json}");
    assert_eq!(serde_json::from_str::<Recorder>(&json).unwrap(), recorder);
    let ragged = r#"{"n_samples":[1,2],"rmse":[1.0],"mae":[1.0,1.0],"hotspot_rmse":[1.0,1.0],"hotspot_mae":[1.0,1.0],"hotspot_fraction":[0.0,0.0],"peak_rmse":[1.0,1.0],"peak_mae":[1.0,1.0],"peak_fraction":[0.0,0.0]}"#;
    let error = serde_json::from_str::<Recorder>(ragged)
        .unwrap_err()
        .to_string();
    assert!(
        error.contains("rmse") && error.contains("1 entries"),
        "{error}"
    );
    let decreasing = r#"{"n_samples":[3,2],"rmse":[1.0,1.0],"mae":[1.0,1.0],"hotspot_rmse":[1.0,1.0],"hotspot_mae":[1.0,1.0],"hotspot_fraction":[0.0,0.0],"peak_rmse":[1.0,1.0],"peak_mae":[1.0,1.0],"peak_fraction":[0.0,0.0]}"#;
    assert!(
        serde_json::from_str::<Recorder>(decreasing)
            .unwrap_err()
            .to_string()
            .contains("must not decrease")
    );
    let metrics_json = serde_json::to_string(&metrics(1.0)).unwrap();
    assert_eq!(
        serde_json::from_str::<Metrics>(&metrics_json).unwrap(),
        metrics(1.0)
    );
    assert_eq!(
        serde_json::to_string(&Metric::HotspotRmse).unwrap(),
        "\"hotspot_rmse\""
    );
}
