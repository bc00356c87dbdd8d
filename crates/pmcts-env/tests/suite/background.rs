//! The smooth background of synthetic worlds: its formula, its draws and its errors.

use pmcts_env::{
    ErrorKind, Extent, Field, GaussianSource, SmoothBackground, SmoothBackgroundConfig,
};
use proptest::prelude::*;
use rand_chacha::ChaCha8Rng;
use rand_chacha::rand_core::SeedableRng;

fn config(offset: f64, trend: f64, bump: f64) -> SmoothBackgroundConfig {
    SmoothBackgroundConfig {
        offset,
        trend,
        bump,
        ..SmoothBackgroundConfig::default()
    }
}

#[test]
fn the_default_is_no_background() {
    let default = SmoothBackgroundConfig::default();
    assert!(default.is_zero());
    assert!(default.validate().is_ok());
    assert_eq!(default.extent, Extent::PAPER);
    let background = default.sample(&mut ChaCha8Rng::seed_from_u64(1)).unwrap();
    for (x, y) in [(0.0, 0.0), (5_000.0, 1_000.0), (10_000.0, 10_000.0)] {
        assert_eq!(background.value(x, y), 0.0);
    }
    assert!(!config(0.0, 0.1, 0.0).is_zero());
}

#[test]
fn invalid_configs_name_the_field() {
    let cases = [
        (config(f64::NAN, 0.0, 0.0), "offset"),
        (config(f64::INFINITY, 0.0, 0.0), "offset"),
        (config(0.0, -0.1, 0.0), "trend"),
        (config(0.0, f64::INFINITY, 0.0), "trend"),
        (config(0.0, 0.0, -1.0), "bump"),
        (config(0.0, 0.0, f64::NAN), "bump"),
        (
            SmoothBackgroundConfig {
                bump_spread_range: (0.0, 10.0),
                ..SmoothBackgroundConfig::default()
            },
            "bump_spread_range.0",
        ),
        (
            SmoothBackgroundConfig {
                bump_spread_range: (20.0, 10.0),
                ..SmoothBackgroundConfig::default()
            },
            "bump_spread_range.1",
        ),
    ];
    for (config, field) in cases {
        let error = config.validate().unwrap_err();
        match error.kind() {
            ErrorKind::InvalidParameter { name, .. } => assert_eq!(*name, field),
            other => panic!("{field}: expected InvalidParameter, got {other:?}"),
        }
        // Nothing is drawn from an invalid configuration.
        assert!(config.sample(&mut ChaCha8Rng::seed_from_u64(0)).is_err());
    }
    let bad_extent = SmoothBackgroundConfig {
        extent: Extent {
            x_min: 1.0,
            x_max: 0.0,
            y_min: 0.0,
            y_max: 1.0,
        },
        ..SmoothBackgroundConfig::default()
    };
    assert!(matches!(
        bad_extent.validate().unwrap_err().kind(),
        ErrorKind::InvalidExtent { .. }
    ));
    let flat = GaussianSource::isotropic(0.0, 0.0, 0.0, 1.0);
    let error = SmoothBackground::new(Extent::PAPER, 0.0, 0.0, f64::NAN, flat).unwrap_err();
    assert!(matches!(
        error.kind(),
        ErrorKind::InvalidParameter {
            name: "direction",
            ..
        }
    ));
}

#[test]
fn a_hand_made_background_follows_its_formula() {
    // A trend rising towards +y on a 4 km x 2 km extent, with a bump at its centre.
    let extent = Extent::new(0.0, 4_000.0, 0.0, 2_000.0).unwrap();
    let bump = GaussianSource::isotropic(2_000.0, 1_000.0, 0.5, 1_000.0);
    let background =
        SmoothBackground::new(extent, -0.1, 0.3, std::f64::consts::FRAC_PI_2, bump).unwrap();
    assert!((background.trend_length() - 2_000.0).abs() < 1e-9);
    let bump_at = |x: f64, y: f64| {
        0.5 * (-((x - 2_000.0_f64).powi(2) + (y - 1_000.0_f64).powi(2)) / 2e6).exp()
    };
    for (x, y, trend) in [
        (0.0, 0.0, 0.0),
        (4_000.0, 0.0, 0.0),
        (1_000.0, 1_000.0, 0.15),
        (3_000.0, 2_000.0, 0.3),
    ] {
        let expected = -0.1 + trend + bump_at(x, y);
        assert!(
            (background.value(x, y) - expected).abs() < 1e-12,
            "({x}, {y}): {} vs {expected}",
            background.value(x, y)
        );
    }
    assert!(background.value(4_000.1, 0.0).is_nan());
    assert!(background.value_anywhere(4_000.1, 0.0).is_finite());
}

#[test]
fn draws_follow_the_rng_and_not_the_amplitudes() {
    let draw = |config: SmoothBackgroundConfig, seed| {
        config.sample(&mut ChaCha8Rng::seed_from_u64(seed)).unwrap()
    };
    let base = config(0.2, 0.3, 0.15);
    assert_eq!(draw(base, 9), draw(base, 9));
    assert_ne!(draw(base, 9).direction(), draw(base, 10).direction());
    let other = draw(config(-1.0, 0.0, 0.0), 9);
    let first = draw(base, 9);
    assert_eq!(other.direction(), first.direction());
    assert_eq!(
        (
            other.bump().centre_x,
            other.bump().centre_y,
            other.bump().spread
        ),
        (
            first.bump().centre_x,
            first.bump().centre_y,
            first.bump().spread
        )
    );
}

proptest! {
    /// Over the extent the trend alone lies in `[0, trend]` and reaches both ends at corners;
    /// every draw lies in its documented range.
    #[test]
    fn the_trend_spans_zero_to_its_amplitude(seed in any::<u64>(), trend in 0.0..5.0_f64) {
        let extent = Extent::new(-3_000.0, 7_000.0, 100.0, 2_100.0).unwrap();
        let config = SmoothBackgroundConfig {
            extent,
            trend,
            bump_spread_range: (200.0, 300.0),
            ..SmoothBackgroundConfig::default()
        };
        let background = config.sample(&mut ChaCha8Rng::seed_from_u64(seed)).unwrap();
        prop_assert!((0.0..std::f64::consts::TAU).contains(&background.direction()));
        let bump = background.bump();
        prop_assert!((200.0..=300.0).contains(&bump.spread));
        prop_assert!(extent.contains(bump.centre_x, bump.centre_y));
        prop_assert_eq!(bump.amplitude, 0.0);
        let mut values = Vec::new();
        for i in 0..=20 {
            for j in 0..=20 {
                let x = extent.x_min + extent.width() * f64::from(i) / 20.0;
                let y = extent.y_min + extent.height() * f64::from(j) / 20.0;
                values.push(background.value(x, y));
            }
        }
        let tolerance = 1e-12 * (1.0 + trend);
        let low = values.iter().copied().fold(f64::INFINITY, f64::min);
        let high = values.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        prop_assert!(low.abs() <= tolerance, "{}", low);
        prop_assert!((high - trend).abs() <= tolerance, "{} vs {}", high, trend);
    }
}

#[cfg(feature = "serde")]
#[test]
fn backgrounds_round_trip_through_serde_and_are_validated() {
    let background = config(0.2, 0.3, 0.15)
        .sample(&mut ChaCha8Rng::seed_from_u64(3))
        .unwrap();
    let json = serde_json::to_string(&background).unwrap();
    assert!(!json.contains("trend_length"), "{json}");
    let back: SmoothBackground = serde_json::from_str(&json).unwrap();
    assert_eq!(back, background);
    let bad = json.replace("\"trend\":0.3", "\"trend\":-0.3");
    assert!(serde_json::from_str::<SmoothBackground>(&bad).is_err());
}
