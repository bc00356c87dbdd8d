//! Invariants of Dubins paths checked with proptest, plus table tests of edge cases and errors.

use std::f64::consts::{PI, TAU};

use pmcts_motion::{DubinsPath, MotionError, Pose2, Word, dubins};
use proptest::prelude::*;
use proptest::test_runner::FileFailurePersistence;

fn angle_gap(a: f64, b: f64) -> f64 {
    let gap = (a - b).rem_euclid(TAU);
    gap.min(TAU - gap)
}

fn assert_pose_near(got: Pose2, expected: Pose2, tolerance: f64, what: &str) {
    assert!(
        (got.x - expected.x).abs() <= tolerance
            && (got.y - expected.y).abs() <= tolerance
            && angle_gap(got.theta, expected.theta) <= tolerance,
        "{what}: {got:?} vs {expected:?}"
    );
}

fn pose() -> impl Strategy<Value = Pose2> {
    (-50.0..50.0f64, -50.0..50.0f64, -TAU..TAU).prop_map(|(x, y, theta)| Pose2::new(x, y, theta))
}

/// A start, a goal (half of the time within three radii of the start, where CCC words exist)
/// and a radius.
fn query() -> impl Strategy<Value = (Pose2, Pose2, f64)> {
    (
        pose(),
        pose(),
        0.2..10.0f64,
        any::<bool>(),
        0.0..3.0f64,
        -PI..PI,
    )
        .prop_map(|(from, far_goal, radius, near, distance, direction)| {
            let to = if near {
                Pose2::new(
                    from.x + distance * radius * direction.cos(),
                    from.y + distance * radius * direction.sin(),
                    far_goal.theta,
                )
            } else {
                far_goal
            };
            (from, to, radius)
        })
}

/// Chord of a circular arc of length `arc` and radius `radius` (for `arc <= pi radius`).
fn arc_chord(arc: f64, radius: f64) -> f64 {
    2.0 * radius * (arc / (2.0 * radius)).sin()
}

proptest! {
    #![proptest_config(ProptestConfig {
        cases: 512,
        failure_persistence: Some(Box::new(FileFailurePersistence::WithSource("proptest-regressions"))),
        ..ProptestConfig::default()
    })]

    #[test]
    fn every_word_joins_the_requested_poses((from, to, radius) in query()) {
        let scale = 1e-9 * (1.0 + radius);
        let paths = dubins::all_paths(from, to, radius);
        prop_assert!(paths[Word::LSL.index()].is_some() && paths[Word::RSR.index()].is_some());
        for (word, path) in Word::ALL.iter().zip(paths) {
            let Some(path) = path else { continue };
            prop_assert_eq!(path.word(), *word);
            prop_assert_eq!(path.start(), from);
            assert_pose_near(path.sample(0.0), from, scale, "start");
            assert_pose_near(path.end(), to, scale, "end");
            let lengths = path.segment_lengths();
            for (length, segment) in lengths.iter().zip(word.segments()) {
                prop_assert!(*length >= 0.0);
                if segment != dubins::Segment::Straight {
                    prop_assert!(*length < TAU * radius, "arc of {length} at radius {radius}");
                }
            }
            prop_assert!((lengths.iter().sum::<f64>() - path.length()).abs() <= scale);
        }
    }

    #[test]
    fn shortest_is_no_longer_than_any_word((from, to, radius) in query()) {
        let shortest = dubins::shortest(from, to, radius).expect("valid query");
        assert_pose_near(shortest.end(), to, 1e-9 * (1.0 + radius), "end");
        // Never shorter than the straight line between the positions.
        prop_assert!(shortest.length() >= from.distance(to) - 1e-9);
        for path in dubins::all_paths(from, to, radius).into_iter().flatten() {
            prop_assert!(
                shortest.length() <= path.length() + 1e-9,
                "{} {} longer than {} {}", shortest.word(), shortest.length(), path.word(), path.length()
            );
        }
        let same_word = dubins::path(from, to, radius, shortest.word()).expect("its word exists");
        prop_assert!((same_word.length() - shortest.length()).abs() <= 1e-12 * (1.0 + shortest.length()));
    }

    #[test]
    fn samples_are_a_step_apart_and_respect_the_turning_radius(
        (from, to, radius) in query(),
        step_in_radii in 0.05..3.0f64,
    ) {
        let path = dubins::shortest(from, to, radius).expect("valid query");
        let step = step_in_radii * radius;
        let mut samples = Vec::new();
        let count = path.sample_every(step, &mut samples).expect("valid step");
        prop_assert_eq!(count, samples.len());
        prop_assert_eq!(count, path.sample_count(step).unwrap());
        // Regular samples then the end point: count - 1 gaps, the last one at most a step.
        let expected_gaps = (path.length() / step - 1e-9).ceil().max(0.0) as usize;
        prop_assert_eq!(count, expected_gaps + 1);
        assert_pose_near(samples[0], from, 1e-9 * (1.0 + radius), "first sample");
        assert_pose_near(*samples.last().unwrap(), to, 1e-9 * (1.0 + radius), "last sample");
        let tolerance = 1e-9 * (1.0 + radius);
        for (index, pair) in samples.windows(2).enumerate() {
            let chord = pair[0].distance(pair[1]);
            let heading_change = angle_gap(pair[0].theta, pair[1].theta);
            let is_last = index + 2 == samples.len();
            let arc = if is_last { path.length() - index as f64 * step } else { step };
            prop_assert!(arc <= step + tolerance && arc >= 0.0);
            // A curve of arc length `arc` is at least as long as its chord ...
            prop_assert!(chord <= arc + tolerance, "chord {chord} > arc {arc}");
            // ... and, with curvature at most 1 / radius, its chord is at least that of a circle of
            // that radius (Schur's comparison theorem), so the samples are exactly `arc` apart
            // along a path that never turns tighter than the radius.
            if arc <= PI * radius {
                prop_assert!(chord >= arc_chord(arc, radius) - tolerance, "chord {chord} too short for arc {arc}");
            }
            // Heading changes by at most arc / radius between samples.
            prop_assert!(heading_change <= arc / radius + tolerance);
            prop_assert!((0.0..TAU).contains(&pair[1].theta));
        }
    }

    #[test]
    fn sampling_into_a_buffer_matches_sampling_into_a_vec(
        (from, to, radius) in query(),
        step_in_radii in 0.1..3.0f64,
    ) {
        let path = dubins::shortest(from, to, radius).expect("valid query");
        let step = step_in_radii * radius;
        let mut samples = Vec::new();
        path.sample_every(step, &mut samples).unwrap();
        let mut buffer = vec![Pose2::default(); samples.len() + 2];
        let written = path.sample_every_into(step, &mut buffer).unwrap();
        prop_assert_eq!(&buffer[..written], &samples[..]);
        let arc_lengths: Vec<f64> = (0..samples.len() - 1).map(|i| i as f64 * step).chain([path.length()]).collect();
        let mut many = vec![Pose2::default(); arc_lengths.len()];
        path.sample_many(&arc_lengths, &mut many).unwrap();
        for (one, other) in many.iter().zip(&samples) {
            assert_pose_near(*one, *other, 1e-12 * (1.0 + radius), "sample_many");
        }
        for (&s, other) in arc_lengths.iter().zip(&samples) {
            assert_pose_near(path.sample(s), *other, 1e-12 * (1.0 + radius), "sample");
        }
    }

    #[test]
    fn sub_paths_follow_the_original((from, to, radius) in query(), a in 0.0..1.0f64, b in 0.0..1.0f64, u in 0.0..1.0f64) {
        let path = dubins::shortest(from, to, radius).expect("valid query");
        let (s0, s1) = (a.min(b) * path.length(), a.max(b) * path.length());
        let sub = path.sub_path(s0, s1).expect("ordered window");
        let tolerance = 1e-9 * (1.0 + radius);
        prop_assert_eq!(sub.word(), path.word());
        prop_assert!((sub.length() - (s1 - s0)).abs() <= tolerance);
        assert_pose_near(sub.start(), path.sample(s0), tolerance, "sub start");
        assert_pose_near(sub.end(), path.sample(s1), tolerance, "sub end");
        let s = u * sub.length();
        assert_pose_near(sub.sample(s), path.sample(s0 + s), tolerance, "sub interior");
        let head = path.truncate(s1).expect("non-negative");
        prop_assert!((head.length() - s1).abs() <= tolerance);
        assert_pose_near(head.end(), path.sample(s1), tolerance, "truncated end");
    }
}

#[test]
fn invalid_queries_give_none() {
    let origin = Pose2::new(0.0, 0.0, 0.0);
    let goal = Pose2::new(5.0, 1.0, 1.0);
    let cases = [
        (origin, goal, 0.0),
        (origin, goal, -1.0),
        (origin, goal, f64::NAN),
        (origin, goal, f64::INFINITY),
        (Pose2::new(f64::NAN, 0.0, 0.0), goal, 1.0),
        (origin, Pose2::new(0.0, f64::INFINITY, 0.0), 1.0),
        (origin, Pose2::new(0.0, 0.0, f64::NAN), 1.0),
        // The distance in turning radii overflows.
        (
            Pose2::new(-1e300, 0.0, 0.0),
            Pose2::new(1e300, 0.0, 0.0),
            1e-300,
        ),
    ];
    for (from, to, radius) in cases {
        assert!(
            dubins::shortest(from, to, radius).is_none(),
            "{from:?} {to:?} {radius}"
        );
        assert!(dubins::path(from, to, radius, Word::LSL).is_none());
        assert!(
            dubins::all_paths(from, to, radius)
                .iter()
                .all(Option::is_none)
        );
    }
}

#[test]
fn hand_computed_paths() {
    let r = 2.0;
    // (from, to, expected length, expected word or None when several words tie)
    let cases = [
        // Straight ahead: every CSC word degenerates to the straight line.
        (
            Pose2::new(0.0, 0.0, 0.0),
            Pose2::new(7.0, 0.0, 0.0),
            7.0,
            None,
        ),
        // A quarter circle to the left ends exactly on the turning circle.
        (
            Pose2::new(0.0, 0.0, 0.0),
            Pose2::new(r, r, PI / 2.0),
            PI / 2.0 * r,
            None,
        ),
        // A half circle to the right.
        (
            Pose2::new(0.0, 0.0, 0.0),
            Pose2::new(0.0, -2.0 * r, PI),
            PI * r,
            None,
        ),
        // U-turn with a straight part: quarter, 6, quarter.
        (
            Pose2::new(0.0, 0.0, 0.0),
            Pose2::new(0.0, 2.0 * r + 6.0, PI),
            PI * r + 6.0,
            Some(Word::LSL),
        ),
        // Same pose: zero length.
        (
            Pose2::new(3.0, 4.0, 1.0),
            Pose2::new(3.0, 4.0, 1.0 + TAU),
            0.0,
            None,
        ),
        // Turning on the spot is impossible: a full circle is needed to turn around in place.
        (
            Pose2::new(0.0, 0.0, 0.0),
            Pose2::new(0.0, 0.0, PI),
            f64::NAN,
            None,
        ),
    ];
    for (from, to, length, word) in cases {
        let path = dubins::shortest(from, to, r).unwrap();
        if length.is_nan() {
            // Turning around in place: more than a half circle and the end is still reached.
            assert!(path.length() > PI * r);
        } else {
            assert!(
                (path.length() - length).abs() < 1e-9,
                "{from:?} -> {to:?}: {} {}",
                path.word(),
                path.length()
            );
        }
        if let Some(word) = word {
            assert_eq!(path.word(), word);
        }
        assert_pose_near(path.end(), to, 1e-9, "end");
    }
}

#[test]
fn sampling_counts_and_errors() {
    let path =
        DubinsPath::new(Pose2::new(0.0, 0.0, 0.0), 1.0, Word::LSL, [0.0, 10.0, 0.0]).unwrap();
    // (step, expected arc lengths)
    let cases: [(f64, &[f64]); 4] = [
        (2.5, &[0.0, 2.5, 5.0, 7.5, 10.0]),
        (3.0, &[0.0, 3.0, 6.0, 9.0, 10.0]),
        (10.0, &[0.0, 10.0]),
        (20.0, &[0.0, 10.0]),
    ];
    for (step, expected) in cases {
        let mut samples = Vec::new();
        assert_eq!(
            path.sample_every(step, &mut samples).unwrap(),
            expected.len()
        );
        let xs: Vec<f64> = samples.iter().map(|pose| pose.x).collect();
        for (x, e) in xs.iter().zip(expected) {
            assert!((x - e).abs() < 1e-12, "step {step}: {xs:?}");
        }
    }
    let mut samples = Vec::new();
    assert_eq!(path.sample_from(3.0, 3.0, &mut samples).unwrap(), 3);
    assert_eq!(path.sample_from(12.0, 3.0, &mut samples).unwrap(), 0);
    assert_eq!(path.sample_from(0.5, 2.5, &mut samples).unwrap(), 4);
    assert!((samples.last().unwrap().x - 8.0).abs() < 1e-12);
    for step in [0.0, -1.0, f64::NAN, f64::INFINITY] {
        match path.sample_every(step, &mut samples) {
            Err(MotionError::NotPositive {
                name: "step",
                value,
            }) => {
                assert!(value == step || (value.is_nan() && step.is_nan()));
            }
            other => panic!("step {step}: {other:?}"),
        }
        assert!(path.sample_count(step).is_err());
        assert!(!path.all_samples(step, |_| true));
    }
    assert_eq!(
        path.sample_from(-1.0, 1.0, &mut samples),
        Err(MotionError::Negative {
            name: "first",
            value: -1.0
        })
    );
    let mut small = [Pose2::default(); 3];
    assert_eq!(
        path.sample_every_into(2.5, &mut small),
        Err(MotionError::BufferTooSmall {
            needed: 5,
            available: 3
        })
    );
    assert_eq!(
        path.sample_many(&[1.0, 2.0], &mut small),
        Err(MotionError::LengthMismatch {
            inputs: 2,
            outputs: 3
        })
    );
    // Zero-length path: one sample.
    let point = DubinsPath::new(Pose2::new(1.0, 2.0, 3.0), 1.0, Word::RLR, [0.0; 3]).unwrap();
    samples.clear();
    assert_eq!(point.sample_every(0.5, &mut samples).unwrap(), 1);
    assert_pose_near(samples[0], Pose2::new(1.0, 2.0, 3.0), 1e-12, "zero-length");
    // Out-of-range arc lengths clamp; NaN propagates.
    assert_pose_near(
        path.sample(-5.0),
        Pose2::new(0.0, 0.0, 0.0),
        1e-12,
        "clamped low",
    );
    assert_pose_near(
        path.sample(50.0),
        Pose2::new(10.0, 0.0, 0.0),
        1e-12,
        "clamped high",
    );
    assert!(path.sample(f64::NAN).x.is_nan());
    assert!(path.sub_path(5.0, 4.0).is_none());
    assert!(path.sub_path(f64::NAN, 4.0).is_none());
    assert!(path.truncate(-1.0).is_none());
}

#[test]
fn path_constructor_validates() {
    let start = Pose2::new(0.0, 0.0, 0.0);
    assert_eq!(
        DubinsPath::new(start, 0.0, Word::LSL, [1.0; 3]),
        Err(MotionError::NotPositive {
            name: "radius",
            value: 0.0
        })
    );
    assert_eq!(
        DubinsPath::new(start, 1.0, Word::LSL, [1.0, -1.0, 1.0]),
        Err(MotionError::Negative {
            name: "segment length",
            value: -1.0
        })
    );
    assert!(matches!(
        DubinsPath::new(Pose2::new(f64::NAN, 0.0, 0.0), 1.0, Word::LSL, [1.0; 3]),
        Err(MotionError::NonFinitePose { .. })
    ));
    // A right arc of a quarter turn at radius 3 ends at (3, -3) heading -pi/2.
    let arc = DubinsPath::new(start, 3.0, Word::RSR, [1.5 * PI, 0.0, 0.0]).unwrap();
    assert_pose_near(
        arc.end(),
        Pose2::new(3.0, -3.0, 1.5 * PI),
        1e-12,
        "right arc",
    );
}

#[test]
fn words_display_and_parse() {
    for word in Word::ALL {
        let text = word.to_string();
        assert_eq!(text.len(), 3);
        assert_eq!(text.parse::<Word>().unwrap(), word);
        assert_eq!(Word::ALL[word.index()], word);
        let letters: String = word
            .segments()
            .iter()
            .map(|segment| match segment {
                dubins::Segment::Left => 'L',
                dubins::Segment::Straight => 'S',
                dubins::Segment::Right => 'R',
            })
            .collect();
        assert_eq!(letters, text);
    }
    let error = "LLL".parse::<Word>().unwrap_err();
    assert_eq!(
        error,
        MotionError::UnknownWord {
            text: "LLL".to_string()
        }
    );
    assert!(error.to_string().contains("LLL"));
}
