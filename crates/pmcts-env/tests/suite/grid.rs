//! `GridField`: construction, geometry, bilinear interpolation, crop, down-sampling,
//! normalisation, row flips and rasterisation.

use approx::assert_relative_eq;
use pmcts_env::{ErrorKind, Extent, Field, GaussianSource, GaussianSources, GridField, RowOrder};
use proptest::prelude::*;

const NAN: f64 = f64::NAN;

fn grid(rows: usize, cols: usize, values: &[f64]) -> GridField {
    GridField::new(rows, cols, values.to_vec()).unwrap()
}

fn extent(x_min: f64, x_max: f64, y_min: f64, y_max: f64) -> Extent {
    Extent::new(x_min, x_max, y_min, y_max).unwrap()
}

fn bounds(extent: Extent) -> (f64, f64, f64, f64) {
    (extent.x_min, extent.x_max, extent.y_min, extent.y_max)
}

#[test]
fn construction_checks_shape_emptiness_and_mask() {
    let cases: [(usize, usize, Vec<f64>); 5] = [
        (0, 3, vec![]),
        (2, 0, vec![]),
        (2, 2, vec![1.0; 3]),
        (2, 2, vec![NAN, f64::INFINITY, f64::NEG_INFINITY, NAN]),
        (usize::MAX, 2, vec![1.0]),
    ];
    let errors: Vec<ErrorKind> = cases
        .into_iter()
        .map(|(rows, cols, values)| GridField::new(rows, cols, values).unwrap_err().into_kind())
        .collect();
    assert!(matches!(
        errors[0],
        ErrorKind::EmptyGrid { rows: 0, cols: 3 }
    ));
    assert!(matches!(
        errors[1],
        ErrorKind::EmptyGrid { rows: 2, cols: 0 }
    ));
    assert!(matches!(
        errors[2],
        ErrorKind::ShapeMismatch {
            rows: 2,
            cols: 2,
            len: 3
        }
    ));
    assert!(matches!(
        errors[3],
        ErrorKind::AllMasked { rows: 2, cols: 2 }
    ));
    assert!(matches!(errors[4], ErrorKind::ShapeMismatch { len: 1, .. }));

    let g = grid(2, 2, &[1.0, f64::INFINITY, NAN, 4.0]);
    assert_eq!(g.n_masked(), 2);
    assert_eq!(g.n_observable(), 2);
    assert_eq!(g.get(0, 1), None);
    assert!(g.values()[1].is_nan(), "infinite input is stored as NaN");
    assert_eq!(g.get(1, 1), Some(4.0));
    assert_eq!(g.get(2, 0), None);
}

#[test]
fn extents_are_validated() {
    let bad = [
        (0.0, 0.0, 0.0, 1.0),
        (1.0, 0.0, 0.0, 1.0),
        (0.0, 1.0, 2.0, 1.0),
        (NAN, 1.0, 0.0, 1.0),
        (0.0, f64::INFINITY, 0.0, 1.0),
        (-f64::MAX, f64::MAX, 0.0, 1.0),
    ];
    let mut g = grid(1, 2, &[1.0, 2.0]);
    for (x_min, x_max, y_min, y_max) in bad {
        let error = Extent::new(x_min, x_max, y_min, y_max).unwrap_err();
        assert!(
            matches!(error.kind(), ErrorKind::InvalidExtent { .. }),
            "{error}"
        );
        let unchecked = Extent {
            x_min,
            x_max,
            y_min,
            y_max,
        };
        assert!(g.set_extent(unchecked).is_err());
        assert_eq!(bounds(g.extent()), (0.0, 2.0, 0.0, 1.0), "unchanged");
    }
    g.set_extent(Extent::PAPER).unwrap();
    assert_eq!(bounds(g.extent()), (0.0, 10_000.0, 0.0, 10_000.0));
}

#[test]
fn cell_geometry_follows_the_row_order() {
    // 2 rows x 4 columns over x 0..8, y 0..4: cells are 2 x 2.
    let mut g = grid(2, 4, &[0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0])
        .with_extent(extent(0.0, 8.0, 0.0, 4.0))
        .unwrap();
    assert_eq!(g.cell_size(), (2.0, 2.0));
    assert_eq!(g.cell_centre(0, 0), Some((1.0, 3.0)));
    assert_eq!(g.cell_centre(1, 3), Some((7.0, 1.0)));
    assert_eq!(g.cell_centre(2, 0), None);
    assert_eq!(g.cell_at(0.1, 3.9), Some((0, 0)));
    assert_eq!(g.cell_at(8.0, 0.0), Some((1, 3)));
    assert_eq!(g.cell_at(8.1, 0.0), None);
    assert_eq!(g.cell_at(NAN, 0.0), None);
    assert_eq!(
        g.cell_centres(),
        vec![
            1.0, 3.0, 3.0, 3.0, 5.0, 3.0, 7.0, 3.0, 1.0, 1.0, 3.0, 1.0, 5.0, 1.0, 7.0, 1.0
        ]
    );
    g.set_row_order(RowOrder::BottomToTop);
    assert_eq!(g.cell_centre(0, 0), Some((1.0, 1.0)));
    assert_eq!(g.cell_at(0.1, 3.9), Some((1, 0)));
    assert_eq!(g.value(1.0, 1.0), 0.0);
    assert_eq!(g.value(7.0, 3.0), 7.0);
}

#[test]
fn bilinear_interpolation_matches_hand_computed_values() {
    // [[0, 1], [2, 3]] over [0, 2] x [0, 2]: centres (0.5, 1.5) = 0, (1.5, 1.5) = 1,
    // (0.5, 0.5) = 2, (1.5, 0.5) = 3, so inside the centres f = (x - 0.5) + 2 (1.5 - y).
    let g = grid(2, 2, &[0.0, 1.0, 2.0, 3.0])
        .with_extent(extent(0.0, 2.0, 0.0, 2.0))
        .unwrap();
    let cases = [
        (0.5, 1.5, 0.0),
        (1.5, 0.5, 3.0),
        (1.0, 1.0, 1.5),
        (0.75, 1.25, 0.75),
        (1.2, 0.9, 1.9),
        // Outer half cells hold the edge values.
        (0.0, 2.0, 0.0),
        (0.2, 1.8, 0.0),
        (2.0, 0.0, 3.0),
        (1.0, 2.0, 0.5),
        (0.0, 1.0, 1.0),
    ];
    for (x, y, expected) in cases {
        assert_relative_eq!(g.value(x, y), expected, epsilon = 1e-12);
        assert!(g.is_observable(x, y));
    }
    for (x, y) in [(-0.01, 1.0), (1.0, 2.01), (NAN, 1.0), (1.0, f64::INFINITY)] {
        assert!(g.value(x, y).is_nan());
        assert!(!g.is_observable(x, y));
    }
}

#[test]
fn masked_corners_are_left_out_and_the_mask_follows_cell_edges() {
    // [[0, NaN], [2, 3]] over [0, 2] x [0, 2].
    let g = grid(2, 2, &[0.0, NAN, 2.0, 3.0])
        .with_extent(extent(0.0, 2.0, 0.0, 2.0))
        .unwrap();
    // At (0.75, 1.25) the weights are 0.5625 (0), 0.1875 (masked), 0.1875 (2), 0.0625 (3).
    let expected = (0.1875 * 2.0 + 0.0625 * 3.0) / (0.5625 + 0.1875 + 0.0625);
    assert_relative_eq!(g.value(0.75, 1.25), expected, epsilon = 1e-12);
    // Anywhere in the masked cell (x > 1, y > 1) is unobservable.
    for (x, y) in [(1.25, 1.25), (1.5, 1.5), (2.0, 2.0), (1.01, 1.99)] {
        assert!(g.value(x, y).is_nan(), "({x}, {y})");
        assert!(!g.is_observable(x, y));
    }
    assert_relative_eq!(g.value(1.5, 0.5), 3.0, epsilon = 1e-12);
}

#[test]
fn batch_values_equal_single_values() {
    let g = grid(3, 3, &[1.0, 2.0, NAN, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0]);
    let xy = [0.1, 0.1, 1.5, 1.5, 2.9, 2.9, 2.2, 0.7, -1.0, 0.0, 0.5, 2.5];
    let mut out = [0.0; 6];
    // The inherent `GridField::values()` (the stored slice) shadows the trait's batch method.
    Field::values(&g, &xy, &mut out);
    for (point, value) in xy.chunks(2).zip(out) {
        let single = g.value(point[0], point[1]);
        assert!(single == value || (single.is_nan() && value.is_nan()));
    }
    // Through a trait object too.
    let boxed: Box<dyn Field> = Box::new(g.clone());
    let mut boxed_out = [0.0; 6];
    boxed.values(&xy, &mut boxed_out);
    assert_eq!(format!("{out:?}"), format!("{boxed_out:?}"));
}

#[test]
fn index_crop_keeps_values_and_georeferencing() {
    let values: Vec<f64> = (0..12).map(f64::from).collect();
    let mut g = grid(3, 4, &values)
        .with_extent(extent(100.0, 108.0, 50.0, 56.0))
        .unwrap();
    let crop = g.crop(1..3, 1..3).unwrap();
    assert_eq!(crop.values(), &[5.0, 6.0, 9.0, 10.0]);
    // Rows 1..3 of a top-to-bottom grid are the southern two rows.
    assert_eq!(bounds(crop.extent()), (102.0, 106.0, 50.0, 54.0));
    assert_eq!(crop.value(103.0, 53.0), 5.0);
    g.set_row_order(RowOrder::BottomToTop);
    let crop = g.crop(1..3, 1..3).unwrap();
    assert_eq!(bounds(crop.extent()), (102.0, 106.0, 52.0, 56.0));
    assert_eq!(crop.row_order(), RowOrder::BottomToTop);
    assert_eq!(crop.value(103.0, 53.0), 5.0);

    let reversed = std::ops::Range { start: 2, end: 1 };
    for (rows, cols) in [(0..0, 0..2), (1..4, 0..2), (0..2, 3..5), (reversed, 0..1)] {
        let error = g.crop(rows.clone(), cols.clone()).unwrap_err();
        match error.kind() {
            ErrorKind::InvalidWindow {
                row_range,
                col_range,
                rows: 3,
                cols: 4,
            } => assert_eq!((row_range, col_range), (&rows, &cols)),
            other => panic!("{other:?}"),
        }
    }
    let masked = grid(2, 2, &[NAN, NAN, 1.0, 2.0]);
    assert!(matches!(
        masked.crop(0..1, 0..2).unwrap_err().kind(),
        ErrorKind::AllMasked { rows: 1, cols: 2 }
    ));
}

#[test]
fn coordinate_crop_keeps_the_cells_whose_centres_are_inside() {
    let values: Vec<f64> = (0..20).map(f64::from).collect();
    // 4 rows x 5 cols over x 0..5, y 0..4, top to bottom: centre of (r, c) = (c + .5, 3.5 - r).
    let g = grid(4, 5, &values);
    let crop = g.crop_to(&extent(1.2, 3.6, 0.4, 2.6)).unwrap();
    // Columns with centres 1.5, 2.5, 3.5; rows with centres 2.5, 1.5, 0.5 (rows 1..4).
    assert_eq!((crop.rows(), crop.cols()), (3, 3));
    assert_eq!(
        crop.values(),
        &[6.0, 7.0, 8.0, 11.0, 12.0, 13.0, 16.0, 17.0, 18.0]
    );
    assert_eq!(bounds(crop.extent()), (1.0, 4.0, 0.0, 3.0));
    let error = g.crop_to(&extent(1.6, 2.4, 0.0, 4.0)).unwrap_err();
    assert!(matches!(error.kind(), ErrorKind::EmptyWindow { .. }));
    let error = g
        .crop_to(&Extent {
            x_min: NAN,
            x_max: 1.0,
            y_min: 0.0,
            y_max: 1.0,
        })
        .unwrap_err();
    assert!(matches!(error.kind(), ErrorKind::InvalidExtent { .. }));
}

#[test]
fn downsampling_takes_block_means_of_observable_cells() {
    #[rustfmt::skip]
    let values = [
        1.0, 2.0,   NAN, NAN,   5.0,
        3.0, NAN,   NAN, NAN,   6.0,
        7.0, 8.0,   9.0, 10.0,  0.0,
        NAN, 4.0,   11.0, 12.0, 0.0,
        99.0, 99.0, 99.0, 99.0, 99.0,
    ];
    let g = grid(5, 5, &values)
        .with_extent(extent(0.0, 10.0, 0.0, 10.0))
        .unwrap();
    let coarse = g.downsample(2, 2).unwrap();
    assert_eq!((coarse.rows(), coarse.cols()), (2, 2));
    assert_eq!(coarse.get(0, 0), Some(2.0)); // (1 + 2 + 3) / 3
    assert_eq!(coarse.get(0, 1), None); // no observable cell
    assert_eq!(coarse.get(1, 0), Some(19.0 / 3.0)); // (7 + 8 + 4) / 3
    assert_eq!(coarse.get(1, 1), Some(10.5));
    // The fifth row and column do not fill a block and are dropped: the extent loses the
    // last column (x 8..10) and the last row, which is the southern one (y 0..2).
    assert_eq!(bounds(coarse.extent()), (0.0, 8.0, 2.0, 10.0));
    assert_eq!(coarse.cell_size(), (4.0, 4.0));

    let identity = g.downsample(1, 1).unwrap();
    assert_eq!(
        format!("{:?}", identity.values()),
        format!("{:?}", g.values())
    );
    let rows_only = g.downsample(5, 1).unwrap();
    assert_eq!((rows_only.rows(), rows_only.cols()), (1, 5));
    assert_relative_eq!(rows_only.get(0, 0).unwrap(), (1.0 + 3.0 + 7.0 + 99.0) / 4.0);

    for (block_rows, block_cols) in [(0, 1), (1, 0), (6, 1), (1, 6)] {
        assert!(matches!(
            g.downsample(block_rows, block_cols).unwrap_err().kind(),
            ErrorKind::InvalidBlock {
                rows: 5,
                cols: 5,
                ..
            }
        ));
    }
    let half_masked = grid(4, 1, &[NAN, NAN, 1.0, 3.0]).downsample(4, 1).unwrap();
    assert_eq!(half_masked.values(), &[2.0]);
    let mostly_masked = grid(3, 1, &[NAN, NAN, 1.0]);
    assert!(matches!(
        mostly_masked.downsample(2, 1).unwrap_err().kind(),
        ErrorKind::AllMasked { rows: 1, cols: 1 }
    ));
}

#[test]
fn paper_down_sampling_300_to_30() {
    let values: Vec<f64> = (0..300 * 300)
        .map(|i| {
            let (row, col) = (i / 300, i % 300);
            if row < 40 && col < 40 {
                NAN // a land corner
            } else {
                (row * 1000 + col) as f64
            }
        })
        .collect();
    let g = GridField::new(300, 300, values).unwrap();
    let coarse = g.downsample(10, 10).unwrap();
    assert_eq!((coarse.rows(), coarse.cols()), (30, 30));
    assert_eq!(coarse.n_masked(), 16);
    // Block (r, c) averages rows 10r..10r+9 and cols 10c..10c+9: mean row 10r + 4.5.
    assert_relative_eq!(coarse.get(7, 12).unwrap(), 74.5 * 1000.0 + 124.5);
}

#[test]
fn normalisation_maps_observable_values() {
    let mut g = grid(2, 3, &[2.0, 4.0, NAN, 6.0, 10.0, 8.0]);
    let map = g.normalise_min_max();
    assert_eq!((map.offset, map.scale), (2.0, 8.0));
    assert_eq!(g.value_range(), (0.0, 1.0));
    assert_eq!(g.get(0, 1), Some(0.25));
    assert_eq!(g.get(0, 2), None);
    assert_eq!(map.invert(g.get(1, 2).unwrap()), 8.0);

    let mut g = grid(2, 3, &[2.0, 4.0, NAN, 6.0, 10.0, 8.0]);
    let map = g.normalise_z_score();
    // Values 2, 4, 6, 8, 10: mean 6, population variance 8.
    assert_relative_eq!(map.offset, 6.0);
    assert_relative_eq!(map.scale, 8.0_f64.sqrt());
    assert_relative_eq!(g.mean(), 0.0, epsilon = 1e-15);
    let second_moment: f64 = g
        .values()
        .iter()
        .filter(|v| v.is_finite())
        .map(|v| v * v)
        .sum();
    assert_relative_eq!(second_moment / 5.0, 1.0, epsilon = 1e-12);
    assert_relative_eq!(map.apply(10.0), g.get(1, 1).unwrap());
    assert_eq!(g.n_masked(), 1);

    for normalise in [GridField::normalise_min_max, GridField::normalise_z_score] {
        let mut constant = grid(1, 3, &[5.0, NAN, 5.0]);
        let map = normalise(&mut constant);
        assert_eq!((map.offset, map.scale), (5.0, 1.0));
        assert_eq!(constant.get(0, 0), Some(0.0));
        assert_eq!(constant.get(0, 1), None);
    }
}

#[test]
fn flipping_rows_mirrors_the_stored_array() {
    let mut g = grid(3, 2, &[1.0, 2.0, 3.0, NAN, 5.0, 6.0]);
    let before = g.extent();
    g.flip_rows();
    assert_eq!(
        format!("{:?}", g.values()),
        "[5.0, 6.0, 3.0, NaN, 1.0, 2.0]"
    );
    assert_eq!(g.extent(), before);
    assert_eq!(g.row_order(), RowOrder::TopToBottom);
    assert_eq!(g.n_masked(), 1);
    let mut even = grid(2, 1, &[1.0, 2.0]);
    even.flip_rows();
    assert_eq!(even.values(), &[2.0, 1.0]);
    let mut single = grid(1, 3, &[1.0, 2.0, 3.0]);
    single.flip_rows();
    assert_eq!(single.values(), &[1.0, 2.0, 3.0]);
}

#[test]
fn rasterising_samples_cell_centres() {
    let world = GaussianSources::new(
        Extent::PAPER,
        vec![GaussianSource::isotropic(2500.0, 7500.0, 2.0, 1000.0)],
    )
    .unwrap();
    let g = GridField::rasterise(&world, 4, 4).unwrap();
    assert_eq!(bounds(g.extent()), bounds(Extent::PAPER));
    assert_eq!(g.row_order(), RowOrder::TopToBottom);
    // Centres are at 1250, 3750, 6250, 8750 m; cell (1, 1) is at (3750, 6250), 1250 m east
    // and 1250 m south of the source.
    let expected = 2.0 * (-(1250.0_f64.powi(2) * 2.0) / (2.0 * 1000.0_f64.powi(2))).exp();
    assert_relative_eq!(g.get(1, 1).unwrap(), expected, max_relative = 1e-12);
    for row in 0..4 {
        for col in 0..4 {
            let (x, y) = g.cell_centre(row, col).unwrap();
            assert_relative_eq!(
                g.get(row, col).unwrap(),
                world.value(x, y),
                max_relative = 1e-12
            );
            assert_relative_eq!(g.value(x, y), world.value(x, y), max_relative = 1e-12);
        }
    }
    let within =
        GridField::rasterise_within(&world, extent(0.0, 5000.0, 5000.0, 10_000.0), 2, 2).unwrap();
    assert_relative_eq!(within.get(0, 0).unwrap(), world.value(1250.0, 8750.0));

    assert!(matches!(
        GridField::rasterise(&world, 0, 3).unwrap_err().kind(),
        ErrorKind::EmptyGrid { rows: 0, cols: 3 }
    ));
    assert!(matches!(
        GridField::rasterise(&world, usize::MAX, 3)
            .unwrap_err()
            .kind(),
        ErrorKind::InvalidParameter {
            name: "rows * cols",
            ..
        }
    ));
    // A window entirely outside the world's extent sees only NaN.
    assert!(matches!(
        GridField::rasterise_within(&world, extent(20_000.0, 21_000.0, 0.0, 1.0), 2, 2)
            .unwrap_err()
            .kind(),
        ErrorKind::AllMasked { rows: 2, cols: 2 }
    ));
}

/// A random grid: shape, values with some masked cells, and an extent.
fn arbitrary_grid() -> impl Strategy<Value = GridField> {
    (1_usize..8, 1_usize..8, any::<bool>()).prop_flat_map(|(rows, cols, bottom_to_top)| {
        (
            proptest::collection::vec(
                prop_oneof![4 => -100.0..100.0_f64, 1 => Just(NAN)],
                rows * cols,
            ),
            -1e3..1e3_f64,
            1e-2..1e3_f64,
            -1e3..1e3_f64,
            1e-2..1e3_f64,
        )
            .prop_filter_map(
                "needs an observable cell",
                move |(mut values, x0, w, y0, h)| {
                    if values[0].is_nan() {
                        values[0] = 1.0;
                    }
                    let mut g = GridField::new(rows, cols, values).ok()?;
                    g.set_extent(Extent::new(x0, x0 + w, y0, y0 + h).ok()?)
                        .ok()?;
                    if bottom_to_top {
                        g.set_row_order(RowOrder::BottomToTop);
                    }
                    Some(g)
                },
            )
    })
}

proptest! {
    #[test]
    fn interpolation_is_exact_at_centres_and_bounded_elsewhere(
        g in arbitrary_grid(),
        fx in 0.0..=1.0_f64,
        fy in 0.0..=1.0_f64,
    ) {
        for row in 0..g.rows() {
            for col in 0..g.cols() {
                let (x, y) = g.cell_centre(row, col).unwrap();
                match g.get(row, col) {
                    Some(v) => prop_assert!((g.value(x, y) - v).abs() <= 1e-9 * (1.0 + v.abs())),
                    None => prop_assert!(g.value(x, y).is_nan()),
                }
            }
        }
        let e = g.extent();
        let x = (e.x_min + fx * e.width()).min(e.x_max);
        let y = (e.y_min + fy * e.height()).min(e.y_max);
        let value = g.value(x, y);
        prop_assert_eq!(value.is_finite(), g.is_observable(x, y));
        let (row, col) = g.cell_at(x, y).unwrap();
        prop_assert_eq!(g.is_observable(x, y), g.get(row, col).is_some());
        if value.is_finite() {
            let (lo, hi) = g.value_range();
            prop_assert!(value >= lo - 1e-9 && value <= hi + 1e-9);
        }
    }

    #[test]
    fn crop_and_downsample_preserve_cells(
        g in arbitrary_grid(),
        r0 in 0_usize..8, c0 in 0_usize..8,
        block_rows in 1_usize..4, block_cols in 1_usize..4,
    ) {
        let (r0, c0) = (r0 % g.rows(), c0 % g.cols());
        if let Ok(crop) = g.crop(r0..g.rows(), c0..g.cols()) {
            for row in 0..crop.rows() {
                for col in 0..crop.cols() {
                    prop_assert_eq!(crop.get(row, col), g.get(r0 + row, c0 + col));
                    // The same cell sits at the same place in the world.
                    let (x, y) = crop.cell_centre(row, col).unwrap();
                    let (gx, gy) = g.cell_centre(r0 + row, c0 + col).unwrap();
                    prop_assert!((x - gx).abs() < 1e-9 * (1.0 + gx.abs()));
                    prop_assert!((y - gy).abs() < 1e-9 * (1.0 + gy.abs()));
                }
            }
        }
        if let Ok(coarse) = g.downsample(block_rows, block_cols) {
            prop_assert_eq!(coarse.rows(), g.rows() / block_rows);
            prop_assert_eq!(coarse.cols(), g.cols() / block_cols);
            for row in 0..coarse.rows() {
                for col in 0..coarse.cols() {
                    let block: Vec<f64> = (0..block_rows)
                        .flat_map(|r| (0..block_cols).map(move |c| (r, c)))
                        .filter_map(|(r, c)| g.get(row * block_rows + r, col * block_cols + c))
                        .collect();
                    match coarse.get(row, col) {
                        Some(mean) => {
                            let expected = block.iter().sum::<f64>() / block.len() as f64;
                            prop_assert!((mean - expected).abs() < 1e-9);
                        }
                        None => prop_assert!(block.is_empty()),
                    }
                }
            }
        }
    }

    #[test]
    fn flipping_twice_is_the_identity(g in arbitrary_grid()) {
        let mut flipped = g.clone();
        flipped.flip_rows();
        for row in 0..g.rows() {
            for col in 0..g.cols() {
                prop_assert_eq!(flipped.get(row, col), g.get(g.rows() - 1 - row, col));
            }
        }
        flipped.flip_rows();
        prop_assert_eq!(format!("{:?}", flipped.values()), format!("{:?}", g.values()));
    }

    #[test]
    fn min_max_normalisation_spans_the_unit_interval(g in arbitrary_grid()) {
        let mut normalised = g.clone();
        let map = normalised.normalise_min_max();
        let (lo, hi) = normalised.value_range();
        prop_assert_eq!(lo, 0.0);
        let (raw_lo, raw_hi) = g.value_range();
        prop_assert_eq!(hi, if raw_hi > raw_lo { 1.0 } else { 0.0 });
        prop_assert_eq!(normalised.n_masked(), g.n_masked());
        for (raw, scaled) in g.values().iter().zip(normalised.values()) {
            if raw.is_finite() {
                prop_assert!((map.invert(*scaled) - raw).abs() < 1e-9);
            } else {
                prop_assert!(scaled.is_nan());
            }
        }
    }
}
