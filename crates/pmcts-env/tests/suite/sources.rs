//! The synthetic Gaussian-source world and the noisy sensor.

use approx::assert_relative_eq;
use pmcts_env::{
    ErrorKind, Extent, Field, GaussianSource, GaussianSources, GaussianSourcesConfig, GridField,
    Sensor, SourceShape,
};
use proptest::prelude::*;
use rand_chacha::ChaCha8Rng;
use rand_chacha::rand_core::SeedableRng;

fn source(centre_x: f64, centre_y: f64, amplitude: f64, spread: f64) -> GaussianSource {
    GaussianSource::isotropic(centre_x, centre_y, amplitude, spread)
}

#[test]
fn the_default_config_is_the_papers_world() {
    let config = GaussianSourcesConfig::default();
    assert_eq!(config.n_sources, 3);
    assert_eq!(config.extent, Extent::PAPER);
    assert_eq!(config.extent.width(), 10_000.0);
    assert!(config.validate().is_ok());
}

#[test]
fn invalid_configs_name_the_field() {
    let base = GaussianSourcesConfig::default();
    let cases: Vec<(GaussianSourcesConfig, &str)> = vec![
        (
            GaussianSourcesConfig {
                n_sources: 0,
                ..base
            },
            "n_sources",
        ),
        (
            GaussianSourcesConfig {
                amplitude_range: (f64::NAN, 1.0),
                ..base
            },
            "amplitude_range.0",
        ),
        (
            GaussianSourcesConfig {
                amplitude_range: (1.0, 0.5),
                ..base
            },
            "amplitude_range.1",
        ),
        (
            GaussianSourcesConfig {
                amplitude_range: (-f64::MAX, f64::MAX),
                ..base
            },
            "amplitude_range.1",
        ),
        (
            GaussianSourcesConfig {
                spread_range: (0.0, 10.0),
                ..base
            },
            "spread_range.0",
        ),
        (
            GaussianSourcesConfig {
                spread_range: (10.0, f64::INFINITY),
                ..base
            },
            "spread_range.1",
        ),
        (
            GaussianSourcesConfig {
                margin: -1.0,
                ..base
            },
            "margin",
        ),
        (
            GaussianSourcesConfig {
                shape: SourceShape::Anisotropic {
                    aspect_range: (0.5, 2.0),
                },
                ..base
            },
            "aspect_range.0",
        ),
        (
            GaussianSourcesConfig {
                shape: SourceShape::Anisotropic {
                    aspect_range: (2.0, 1.5),
                },
                ..base
            },
            "aspect_range.1",
        ),
        (
            GaussianSourcesConfig {
                margin: 5000.0,
                ..base
            },
            "margin",
        ),
    ];
    for (config, field) in cases {
        let error = config.validate().unwrap_err();
        match error.kind() {
            ErrorKind::InvalidParameter { name, .. } => assert_eq!(*name, field),
            other => panic!("{field}: {other:?}"),
        }
        assert!(error.to_string().contains(field));
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        assert!(config.sample(&mut rng).is_err());
    }
    let bad_extent = GaussianSourcesConfig {
        extent: Extent {
            x_min: 0.0,
            x_max: f64::NAN,
            y_min: 0.0,
            y_max: 1.0,
        },
        ..base
    };
    assert!(matches!(
        bad_extent.validate().unwrap_err().kind(),
        ErrorKind::InvalidExtent { .. }
    ));
}

#[test]
fn sampling_is_seeded_and_respects_the_ranges() {
    let config = GaussianSourcesConfig {
        n_sources: 5,
        ..GaussianSourcesConfig::default()
    };
    let world = config.sample(&mut ChaCha8Rng::seed_from_u64(42)).unwrap();
    let again = config.sample(&mut ChaCha8Rng::seed_from_u64(42)).unwrap();
    let other = config.sample(&mut ChaCha8Rng::seed_from_u64(43)).unwrap();
    assert_eq!(world, again);
    assert_ne!(world, other);
    assert_eq!(world.sources().len(), 5);
    assert_eq!(world.extent(), Extent::PAPER);
    for s in world.sources() {
        assert!((1000.0..=9000.0).contains(&s.centre_x), "{s:?}");
        assert!((1000.0..=9000.0).contains(&s.centre_y), "{s:?}");
        assert!((0.5..=1.0).contains(&s.amplitude), "{s:?}");
        assert!((800.0..=2000.0).contains(&s.spread), "{s:?}");
    }
    // A degenerate range is allowed and is hit exactly.
    let fixed = GaussianSourcesConfig {
        amplitude_range: (2.0, 2.0),
        spread_range: (500.0, 500.0),
        ..config
    }
    .sample(&mut ChaCha8Rng::seed_from_u64(0))
    .unwrap();
    assert!(
        fixed
            .sources()
            .iter()
            .all(|s| s.amplitude == 2.0 && s.spread == 500.0)
    );
}

#[test]
fn the_field_is_a_sum_of_gaussians_inside_its_extent() {
    let world = GaussianSources::new(
        Extent::PAPER,
        vec![
            source(3000.0, 3000.0, 1.0, 1000.0),
            source(7000.0, 6000.0, 0.5, 500.0),
        ],
    )
    .unwrap();
    let at = |x: f64, y: f64| {
        (-((x - 3000.0_f64).powi(2) + (y - 3000.0_f64).powi(2)) / 2e6).exp()
            + 0.5 * (-((x - 7000.0_f64).powi(2) + (y - 6000.0_f64).powi(2)) / 5e5).exp()
    };
    for (x, y) in [
        (3000.0, 3000.0),
        (4000.0, 3000.0),
        (7000.0, 6500.0),
        (0.0, 0.0),
        (10_000.0, 10_000.0),
    ] {
        assert_relative_eq!(world.value(x, y), at(x, y), max_relative = 1e-14);
        assert!(world.is_observable(x, y));
    }
    // One spread from the first source (and far from the second): exp(-1/2).
    assert_relative_eq!(
        world.value(3000.0, 2000.0),
        (-0.5_f64).exp(),
        max_relative = 1e-6
    );
    for (x, y) in [(-1.0, 10.0), (10.0, 10_000.5), (f64::NAN, 1.0)] {
        assert!(world.value(x, y).is_nan());
        assert!(!world.is_observable(x, y));
    }
    let xy = [3000.0, 3000.0, -5.0, 0.0, 7000.0, 6000.0];
    let mut out = [0.0; 3];
    world.values(&xy, &mut out);
    assert_eq!(out[0], world.value(3000.0, 3000.0));
    assert!(out[1].is_nan());
    assert_eq!(out[2], world.value(7000.0, 6000.0));
}

#[test]
fn hand_made_worlds_are_validated() {
    let cases = [
        (source(f64::NAN, 0.0, 1.0, 1.0), "centre_x"),
        (source(0.0, f64::INFINITY, 1.0, 1.0), "centre_y"),
        (source(0.0, 0.0, f64::NAN, 1.0), "amplitude"),
        (source(0.0, 0.0, 1.0, 0.0), "spread"),
        (source(0.0, 0.0, 1.0, -3.0), "spread"),
    ];
    for (bad, field) in cases {
        let error = GaussianSources::new(Extent::PAPER, vec![bad]).unwrap_err();
        assert!(
            matches!(error.kind(), ErrorKind::InvalidParameter { name, .. } if *name == field),
            "{error}"
        );
    }
    let no_extent = Extent {
        x_min: 1.0,
        x_max: 0.0,
        y_min: 0.0,
        y_max: 1.0,
    };
    assert!(GaussianSources::new(no_extent, vec![]).is_err());
}

#[test]
fn an_exact_sensor_reads_the_field() {
    let world = GaussianSourcesConfig::default()
        .sample(&mut ChaCha8Rng::seed_from_u64(3))
        .unwrap();
    let sensor = Sensor::new(0.0).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(9);
    assert_eq!(
        sensor.measure(&world, 5000.0, 5000.0, &mut rng),
        world.value(5000.0, 5000.0)
    );
    assert!(sensor.measure(&world, -1.0, 0.0, &mut rng).is_nan());
}

#[test]
fn invalid_noise_is_rejected() {
    for noise_std in [-0.1, f64::NAN, f64::INFINITY] {
        assert!(matches!(
            Sensor::new(noise_std).unwrap_err().kind(),
            ErrorKind::InvalidParameter {
                name: "noise_std",
                ..
            }
        ));
    }
}

#[test]
fn sensor_noise_has_the_requested_spread() {
    let grid = GridField::new(1, 1, vec![2.0]).unwrap();
    let sensor = Sensor::new(0.3).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(2024);
    let n = 40_000;
    let readings: Vec<f64> = (0..n)
        .map(|_| sensor.measure(&grid, 0.5, 0.5, &mut rng))
        .collect();
    let mean = readings.iter().sum::<f64>() / n as f64;
    let variance = readings.iter().map(|r| (r - mean).powi(2)).sum::<f64>() / (n - 1) as f64;
    // Standard error of the mean: 0.3 / 200 = 0.0015; of the std: about 0.3 / 283 = 0.001.
    assert!((mean - 2.0).abs() < 0.006, "mean {mean}");
    assert!(
        (variance.sqrt() - 0.3).abs() < 0.005,
        "std {}",
        variance.sqrt()
    );
}

#[test]
fn batch_readings_match_single_readings_for_the_same_stream() {
    let world = GaussianSourcesConfig::default()
        .sample(&mut ChaCha8Rng::seed_from_u64(5))
        .unwrap();
    let sensor = Sensor::new(0.1).unwrap();
    let xy = [100.0, 200.0, 5000.0, 5000.0, -1.0, 3.0, 9999.0, 1.0];
    let mut batch = [0.0; 4];
    sensor.measure_many(&world, &xy, &mut ChaCha8Rng::seed_from_u64(77), &mut batch);
    let mut rng = ChaCha8Rng::seed_from_u64(77);
    for (point, reading) in xy.chunks(2).zip(batch) {
        let single = sensor.measure(&world, point[0], point[1], &mut rng);
        assert!(single == reading || (single.is_nan() && reading.is_nan()));
    }
}

#[cfg(feature = "serde")]
#[test]
fn serde_round_trips_and_validates() {
    let config = GaussianSourcesConfig::default();
    let json = serde_json::to_string(&config).unwrap();
    assert_eq!(
        serde_json::from_str::<GaussianSourcesConfig>(&json).unwrap(),
        config
    );
    let world = config.sample(&mut ChaCha8Rng::seed_from_u64(8)).unwrap();
    let json = serde_json::to_string(&world).unwrap();
    assert_eq!(
        serde_json::from_str::<GaussianSources>(&json).unwrap(),
        world
    );
    let sensor = Sensor::new(0.25).unwrap();
    let json = serde_json::to_string(&sensor).unwrap();
    assert_eq!(json, r#"{"noise_std":0.25}"#);
    assert_eq!(serde_json::from_str::<Sensor>(&json).unwrap(), sensor);
    let error = serde_json::from_str::<Sensor>(r#"{"noise_std":-1.0}"#).unwrap_err();
    assert!(error.to_string().contains("noise_std"), "{error}");
    let bad_world = r#"{"extent":{"x_min":0.0,"x_max":1.0,"y_min":0.0,"y_max":1.0},
        "sources":[{"centre_x":0.5,"centre_y":0.5,"amplitude":1.0,"spread":0.0}]}"#;
    assert!(serde_json::from_str::<GaussianSources>(bad_world).is_err());
}

proptest! {
    /// The field never exceeds the sum of the amplitudes and is positive for positive sources.
    #[test]
    fn sampled_worlds_are_bounded(seed in any::<u64>(), fx in 0.0..=1.0_f64, fy in 0.0..=1.0_f64) {
        let world = GaussianSourcesConfig::default()
            .sample(&mut ChaCha8Rng::seed_from_u64(seed))
            .unwrap();
        let value = world.value(fx * 10_000.0, fy * 10_000.0);
        let total: f64 = world.sources().iter().map(|s| s.amplitude).sum();
        prop_assert!(value >= 0.0 && value <= total);
        let peak = world.sources()[0];
        prop_assert!(world.value(peak.centre_x, peak.centre_y) >= peak.amplitude);
    }
}

#[test]
fn an_anisotropic_source_is_the_gaussian_of_its_covariance() {
    // The demo's covariance [[100, 70], [70, 100]] (in its units): eigenvalues 170 and 30, major
    // axis at 45 degrees. spread = (170 * 30)^(1/4), aspect = sqrt(170 / 30).
    let spread = (170.0_f64 * 30.0).powf(0.25);
    let aspect = (170.0_f64 / 30.0).sqrt();
    let source = GaussianSource {
        orientation: std::f64::consts::FRAC_PI_4,
        aspect,
        ..GaussianSource::isotropic(50.0, 40.0, 2.0, spread)
    };
    let [[xx, xy], [yx, yy]] = source.covariance();
    assert_relative_eq!(xx, 100.0, max_relative = 1e-12);
    assert_relative_eq!(yy, 100.0, max_relative = 1e-12);
    assert_relative_eq!(xy, 70.0, max_relative = 1e-12);
    assert_eq!(xy, yx);
    // Against the quadratic form with the inverse covariance, written out independently.
    let det = 100.0 * 100.0 - 70.0 * 70.0;
    for (x, y) in [(50.0, 40.0), (55.0, 45.0), (45.0, 46.0), (70.0, 20.0)] {
        let (dx, dy) = (x - 50.0, y - 40.0);
        let form = (100.0 * dx * dx - 2.0 * 70.0 * dx * dy + 100.0 * dy * dy) / det;
        assert_relative_eq!(
            source.value(x, y),
            2.0 * (-0.5 * form).exp(),
            max_relative = 1e-12
        );
    }
    // Along the major axis the bump falls more slowly than across it.
    assert!(source.value(60.0, 50.0) > source.value(60.0, 30.0));
    // An isotropic source is the round bump of its spread.
    let round = GaussianSource::isotropic(0.0, 0.0, 1.0, 10.0);
    assert_eq!(round.covariance(), [[100.0, 0.0], [0.0, 100.0]]);
    assert_relative_eq!(
        round.value(10.0, 0.0),
        (-0.5_f64).exp(),
        max_relative = 1e-15
    );
}

#[test]
fn anisotropic_worlds_draw_aspect_and_orientation_after_the_isotropic_parameters() {
    let isotropic = GaussianSourcesConfig::default();
    let anisotropic = GaussianSourcesConfig {
        shape: SourceShape::Anisotropic {
            aspect_range: (1.5, 3.0),
        },
        ..isotropic
    };
    let round = isotropic.sample(&mut ChaCha8Rng::seed_from_u64(7)).unwrap();
    let elliptic = anisotropic
        .sample(&mut ChaCha8Rng::seed_from_u64(7))
        .unwrap();
    // The first source has the same centre, amplitude and spread; the others differ because
    // each source draws two more numbers.
    let (a, b) = (round.sources()[0], elliptic.sources()[0]);
    assert_eq!(
        (a.centre_x, a.centre_y, a.amplitude, a.spread),
        (b.centre_x, b.centre_y, b.amplitude, b.spread)
    );
    for s in round.sources() {
        assert_eq!((s.aspect, s.orientation), (1.0, 0.0));
    }
    for s in elliptic.sources() {
        assert!((1.5..=3.0).contains(&s.aspect), "{s:?}");
        assert!(
            (0.0..std::f64::consts::PI).contains(&s.orientation),
            "{s:?}"
        );
    }
    assert_eq!(
        elliptic,
        anisotropic
            .sample(&mut ChaCha8Rng::seed_from_u64(7))
            .unwrap()
    );
    // A bad hand-made source is rejected.
    let bad = GaussianSource {
        aspect: 0.5,
        ..GaussianSource::isotropic(0.0, 0.0, 1.0, 1.0)
    };
    assert!(GaussianSources::new(Extent::PAPER, vec![bad]).is_err());
}
