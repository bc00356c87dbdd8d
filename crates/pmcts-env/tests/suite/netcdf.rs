//! NetCDF loader tests: CF decoding (fill-valued land, packing, valid ranges), coordinate
//! orders, slices of leading dimensions, curvilinear grids, and errors for bad input.
//!
//! Classic files are written by the hand-made CDF-1/CDF-2 writer in `support`; netCDF-4 files
//! are the small committed fixtures of `tests/fixtures/` (made by netCDF-C through
//! netCDF4-python, see `make_fixtures.py`) and the real grids of the shared data folder.
//!
//! All of them need the reader (the default feature `netcdf`); `tests/suite/loaders.rs` checks the
//! error of a build without it.
#![cfg(feature = "netcdf")]

use std::path::Path;

use crate::support;
use crate::support::{
    ClassicNc, NcValues, NcVar, TempDir, assert_not_a_reader_panic, fixture, load_error,
    shared_data,
};
use approx::assert_relative_eq;
use pmcts_env::{
    ErrorKind, Field, Georeferencing, GridField, LoadOptions, RowOrder, load_grid, load_grid_with,
    parse_selection,
};

const FILL: f32 = -999.0;
const LAT_UP: [f64; 3] = [30.0, 30.5, 31.0];
const LON: [f64; 4] = [-90.0, -89.5, -89.0, -88.5];

fn load_ok(path: &Path, options: &LoadOptions) -> GridField {
    load_grid_with(path, options).unwrap_or_else(|error| panic!("{error}"))
}

fn named(array: &str) -> LoadOptions {
    LoadOptions::new().array(array)
}

fn coordinates_of(x: &str, y: &str) -> Georeferencing {
    Georeferencing::Coordinates {
        x: x.to_owned(),
        y: y.to_owned(),
    }
}

/// A 3 x 4 CDOM-like grid whose two westernmost columns of the first two rows are land.
fn cdom_with_land() -> (Vec<f32>, Vec<bool>) {
    let mut data = Vec::new();
    let mut land = Vec::new();
    for row in 0..3 {
        for col in 0..4 {
            let is_land = row < 2 && col < 2;
            land.push(is_land);
            data.push(if is_land {
                FILL
            } else {
                0.125 * (row * 4 + col) as f32 + 0.01
            });
        }
    }
    (data, land)
}

/// A classic file with `cdom(lat, lon)` (fill value -999) and 1-D coordinate variables.
fn cdom_file(version: u8, lat: &[f64], lon: &[f64], data: &[f32]) -> ClassicNc {
    ClassicNc::new(version)
        .dim("lat", lat.len())
        .dim("lon", lon.len())
        .global("Conventions", NcValues::Chars("CF-1.8".to_owned()))
        .var(
            NcVar::new("lat", &["lat"], NcValues::Doubles(lat.to_vec()))
                .text("units", "degrees_north"),
        )
        .var(
            NcVar::new("lon", &["lon"], NcValues::Doubles(lon.to_vec()))
                .text("units", "degrees_east"),
        )
        .var(
            NcVar::new("cdom", &["lat", "lon"], NcValues::Floats(data.to_vec()))
                .attr("_FillValue", NcValues::Floats(vec![FILL]))
                .text("units", "m-1"),
        )
}

// ---------------------------------------------------------------- CF decoding, classic files

#[test]
fn fill_valued_land_is_masked_in_cdf1_and_cdf2_files() {
    let dir = TempDir::new("nc-land");
    let (data, land) = cdom_with_land();
    for version in [1, 2] {
        let path = dir.path(&format!("cdom-cdf{version}.nc"));
        cdom_file(version, &LAT_UP, &LON, &data).write(&path);
        for options in [LoadOptions::new(), named("cdom")] {
            let grid = load_ok(&path, &options);
            assert_eq!((grid.rows(), grid.cols()), (3, 4));
            assert_eq!(grid.n_masked(), 4);
            for (index, (&value, &is_land)) in data.iter().zip(&land).enumerate() {
                let expected = (!is_land).then_some(f64::from(value));
                assert_eq!(grid.get(index / 4, index % 4), expected, "cell {index}");
            }
            // Coordinates are cell centres 0.5 degrees apart; latitude ascends.
            let extent = grid.extent();
            assert_eq!(
                (extent.x_min, extent.x_max, extent.y_min, extent.y_max),
                (-90.25, -88.25, 29.75, 31.25)
            );
            assert_eq!(grid.row_order(), RowOrder::BottomToTop);
            assert_eq!(grid.georeferencing(), &coordinates_of("lon", "lat"));
            // The land cells are not observable at their centres; the sea is.
            assert!(!grid.is_observable(-90.0, 30.0));
            assert!(grid.value(-89.5, 30.5).is_nan());
            assert_eq!(grid.value(-89.0, 30.0), f64::from(data[2]));
            assert_eq!(grid.value(-88.5, 31.0), f64::from(data[11]));
        }
        // The shorthand reads the same grid.
        let grid = load_grid(&path, Some("cdom")).unwrap();
        assert_eq!(grid.n_masked(), 4);
    }
}

#[test]
fn missing_value_nan_and_packing_are_applied() {
    let dir = TempDir::new("nc-packing");
    let path = dir.path("packed.nc");
    let data = [
        1.0,
        -5.0,
        f32::NAN,
        4.0,
        6.0,
        8.0,
        10.0,
        12.0,
        FILL,
        2.0,
        3.0,
        7.0,
    ];
    let mut file = cdom_file(1, &LAT_UP, &LON, &data);
    file.variables[2] = file.variables[2]
        .clone()
        .attr("missing_value", NcValues::Floats(vec![-5.0]))
        .attr("scale_factor", NcValues::Floats(vec![0.5]))
        .attr("add_offset", NcValues::Floats(vec![10.0]));
    file.write(&path);
    let grid = load_ok(&path, &LoadOptions::new());
    let expected: Vec<Option<f64>> = data
        .iter()
        .map(|&v| (v.is_finite() && v != -5.0 && v != FILL).then(|| f64::from(v) * 0.5 + 10.0))
        .collect();
    let found: Vec<Option<f64>> = (0..12).map(|i| grid.get(i / 4, i % 4)).collect();
    assert_eq!(found, expected);
    assert_eq!(grid.n_masked(), 3);
}

#[test]
fn packed_shorts_and_bytes_honour_valid_ranges_and_default_fills() {
    let dir = TempDir::new("nc-shorts");
    let path = dir.path("packed-types.nc");
    // sst: int16 with scale 0.01, offset 20 and valid_range [-1000, 1000].
    let sst: Vec<i16> = vec![-1001, -1000, 0, 1000, 1001, 250, -250, 5, 6, 7, 8, 9];
    // counts: int16 without attributes: the default fill -32767 is masked.
    let counts: Vec<i16> = vec![-32767, -32766, 0, 1, 2, 3, 4, 5, 6, 7, 8, 32767];
    // flag: int8 with valid_max 120; 8-bit types have no default fill, so -127 (NC_FILL_BYTE)
    // is a value.
    let flag: Vec<i8> = vec![-127, -1, 0, 1, 50, 100, 120, 121, 127, 3, 4, 5];
    ClassicNc::new(2)
        .dim("y", 3)
        .dim("x", 4)
        .var(
            NcVar::new("sst", &["y", "x"], NcValues::Shorts(sst.clone()))
                .attr("scale_factor", NcValues::Doubles(vec![0.01]))
                .attr("add_offset", NcValues::Doubles(vec![20.0]))
                .attr("valid_range", NcValues::Shorts(vec![-1000, 1000])),
        )
        .var(NcVar::new(
            "counts",
            &["y", "x"],
            NcValues::Shorts(counts.clone()),
        ))
        .var(
            NcVar::new("flag", &["y", "x"], NcValues::Bytes(flag.clone()))
                .attr("valid_max", NcValues::Bytes(vec![120])),
        )
        .write(&path);
    let cases: [(&str, Vec<Option<f64>>, usize); 3] = [
        (
            "sst",
            sst.iter()
                .map(|&v| {
                    (-1000..=1000)
                        .contains(&v)
                        .then(|| f64::from(v) * 0.01 + 20.0)
                })
                .collect(),
            2,
        ),
        (
            "counts",
            counts
                .iter()
                .map(|&v| (v != -32767).then_some(f64::from(v)))
                .collect(),
            1,
        ),
        (
            "flag",
            flag.iter()
                .map(|&v| (v <= 120).then_some(f64::from(v)))
                .collect(),
            2,
        ),
    ];
    for (name, expected, n_masked) in cases {
        let grid = load_ok(&path, &named(name));
        for (index, expected) in expected.iter().enumerate() {
            assert_eq!(
                grid.get(index / 4, index % 4),
                *expected,
                "{name} cell {index}"
            );
        }
        assert_eq!(grid.n_masked(), n_masked, "{name}");
        assert_eq!(grid.georeferencing(), &Georeferencing::Index);
    }
}

#[test]
fn the_default_fill_marks_unwritten_cells_without_a_fill_attribute() {
    let dir = TempDir::new("nc-default-fill");
    let path = dir.path("default-fill.nc");
    let mut data = vec![1.0_f32; 12];
    data[5] = 9.969_21e36_f32; // NC_FILL_FLOAT
    let mut doubles = vec![2.0_f64; 12];
    doubles[7] = 9.969_209_968_386_869e36; // NC_FILL_DOUBLE
    let file = ClassicNc::new(1)
        .dim("lat", 3)
        .dim("lon", 4)
        .var(NcVar::new("f", &["lat", "lon"], NcValues::Floats(data)))
        .var(NcVar::new("d", &["lat", "lon"], NcValues::Doubles(doubles)));
    file.write(&path);
    let grid = load_ok(&path, &named("f"));
    assert_eq!(grid.get(1, 1), None);
    assert_eq!(grid.n_masked(), 1);
    let grid = load_ok(&path, &named("d"));
    assert_eq!(grid.get(1, 3), None);
    assert_eq!(grid.get(0, 0), Some(2.0));
    assert_eq!(grid.n_masked(), 1);
}

#[test]
fn descending_latitude_means_north_first() {
    let dir = TempDir::new("nc-north-first");
    let path = dir.path("north-first.nc");
    let lat_down = [31.0, 30.5, 30.0];
    let (data, _) = cdom_with_land();
    cdom_file(1, &lat_down, &LON, &data).write(&path);
    let grid = load_ok(&path, &LoadOptions::new());
    assert_eq!(grid.row_order(), RowOrder::TopToBottom);
    let extent = grid.extent();
    assert_eq!((extent.y_min, extent.y_max), (29.75, 31.25));
    // Row 0 is at latitude 31: cell (0, 3) holds data[3].
    assert_eq!(grid.cell_at(-88.5, 31.0), Some((0, 3)));
    assert_eq!(grid.value(-88.5, 31.0), f64::from(data[3]));
}

#[test]
fn non_monotonic_longitude_is_rejected() {
    let dir = TempDir::new("nc-lon-back");
    let path = dir.path("lon-back.nc");
    let (data, _) = cdom_with_land();
    cdom_file(1, &LAT_UP, &[-90.0, -89.5, -89.6, -88.5], &data).write(&path);
    assert!(matches!(
        load_error(&path, &LoadOptions::new()).kind(),
        ErrorKind::NonMonotonicCoordinates { name, index: 2, .. } if name == "lon"
    ));
}

// ---------------------------------------------------------------- leading dimensions

/// `chl(time, depth, y, x)` over a record dimension `time` (3 records) and `depth` (2), with
/// `chl = 100 t + 10 d + cell` and no coordinates; plus `mask(y, x)` and a single-step
/// `once(one, y, x)`.
fn time_depth_file() -> ClassicNc {
    let (times, depths, cells) = (3, 2, 12);
    let mut chl = Vec::new();
    for t in 0..times {
        for d in 0..depths {
            for cell in 0..cells {
                chl.push((100 * t + 10 * d + cell) as f32);
            }
        }
    }
    ClassicNc::new(1)
        .record_dim("time", times)
        .dim("depth", depths)
        .dim("y", 3)
        .dim("x", 4)
        .dim("one", 1)
        .var(NcVar::new(
            "time",
            &["time"],
            NcValues::Doubles(vec![0.0, 31.0, 59.0]),
        ))
        .var(NcVar::new(
            "chl",
            &["time", "depth", "y", "x"],
            NcValues::Floats(chl),
        ))
        .var(NcVar::new(
            "once",
            &["one", "y", "x"],
            NcValues::Floats((0..12).map(|v| v as f32).collect()),
        ))
}

#[test]
fn a_single_step_is_dropped_and_missing_coordinates_keep_the_index_extent() {
    let dir = TempDir::new("nc-time");
    let path = dir.path("time.nc");
    let (data, _) = cdom_with_land();
    ClassicNc::new(1)
        .record_dim("time", 1)
        .dim("y", 3)
        .dim("x", 4)
        .var(
            NcVar::new("cdom", &["time", "y", "x"], NcValues::Floats(data.clone()))
                .attr("_FillValue", NcValues::Floats(vec![FILL])),
        )
        .write(&path);
    for options in [LoadOptions::new(), LoadOptions::new().select("time", 0)] {
        let grid = load_ok(&path, &options);
        assert_eq!((grid.rows(), grid.cols()), (3, 4));
        assert_eq!(grid.get(2, 3), Some(f64::from(data[11])));
        assert_eq!(grid.n_masked(), 4);
        let extent = grid.extent();
        assert_eq!(
            (extent.x_min, extent.x_max, extent.y_min, extent.y_max),
            (0.0, 4.0, 0.0, 3.0)
        );
        assert_eq!(grid.georeferencing(), &Georeferencing::Index);
    }
}

#[test]
fn a_slice_of_the_leading_dimensions_is_selected_by_index() {
    let dir = TempDir::new("nc-select");
    let path = dir.path("time-depth.nc");
    time_depth_file().write(&path);
    for (t, d) in [(0, 0), (0, 1), (1, 0), (2, 1)] {
        let options = named("chl").select("time", t).select("depth", d);
        let grid = load_ok(&path, &options);
        assert_eq!((grid.rows(), grid.cols()), (3, 4));
        let expected: Vec<f64> = (0..12)
            .map(|cell| (100 * t + 10 * d + cell) as f64)
            .collect();
        assert_eq!(grid.values(), &expected[..], "time {t}, depth {d}");
    }
    // A later selection of the same dimension replaces the earlier one.
    let options = named("chl")
        .select("time", 0)
        .select("depth", 1)
        .select("time", 2);
    assert_eq!(load_ok(&path, &options).get(0, 0), Some(210.0));
    // A singleton leading dimension may be selected or not.
    let once = load_ok(&path, &named("once").select("one", 0));
    assert_eq!(once.get(2, 3), Some(11.0));
}

#[test]
fn selection_errors_name_the_dimension_index_and_size() {
    let dir = TempDir::new("nc-select-errors");
    let path = dir.path("time-depth.nc");
    time_depth_file().write(&path);

    // No selection for two non-singleton leading dimensions.
    let error = load_error(&path, &named("chl"));
    match error.kind() {
        ErrorKind::UnselectedDimension {
            variable,
            dimensions,
        } => {
            assert_eq!(variable, "chl");
            assert_eq!(
                dimensions,
                &[("time".to_owned(), 3), ("depth".to_owned(), 2)]
            );
        }
        other => panic!("{other:?}"),
    }
    let message = error.to_string();
    assert!(message.contains("time (3), depth (2)"), "{message}");
    assert!(message.contains("time=0 depth=0"), "{message}");
    // One of the two selected.
    let error = load_error(&path, &named("chl").select("time", 1));
    assert!(
        error.to_string().contains(
            "variable chl has leading dimension depth (2); select one index, e.g. depth=0"
        ),
        "{error}"
    );

    // A dimension the variable does not have.
    let error = load_error(&path, &named("chl").select("level", 0).select("time", 0));
    match error.kind() {
        ErrorKind::UnknownDimension {
            variable,
            dimension,
            available,
        } => {
            assert_eq!((variable.as_str(), dimension.as_str()), ("chl", "level"));
            assert_eq!(available, &["time", "depth", "y", "x"]);
        }
        other => panic!("{other:?}"),
    }
    assert!(error.to_string().contains("time, depth, y, x"), "{error}");

    // An index past the end.
    let error = load_error(&path, &named("chl").select("time", 3).select("depth", 0));
    assert!(matches!(
        error.kind(),
        ErrorKind::SelectionOutOfRange { dimension, index: 3, len: 3 } if dimension == "time"
    ));
    assert!(error.to_string().contains("index 3"), "{error}");

    // A grid dimension.
    let error = load_error(
        &path,
        &named("chl")
            .select("time", 0)
            .select("depth", 0)
            .select("y", 1),
    );
    assert!(matches!(
        error.kind(),
        ErrorKind::GridDimensionSelected { variable, dimension }
            if variable == "chl" && dimension == "y"
    ));
}

#[test]
fn a_variable_without_records_has_no_slice() {
    let dir = TempDir::new("nc-no-records");
    let path = dir.path("no-records.nc");
    ClassicNc::new(1)
        .record_dim("time", 0)
        .dim("y", 2)
        .dim("x", 2)
        .var(NcVar::new(
            "chl",
            &["time", "y", "x"],
            NcValues::Floats(Vec::new()),
        ))
        .write(&path);
    assert!(matches!(
        load_error(&path, &LoadOptions::new()).kind(),
        ErrorKind::EmptyDimension { variable, dimension } if variable == "chl" && dimension == "time"
    ));
    assert!(matches!(
        load_error(&path, &LoadOptions::new().select("time", 0)).kind(),
        ErrorKind::SelectionOutOfRange {
            index: 0,
            len: 0,
            ..
        }
    ));
}

#[test]
fn an_absurd_grid_size_in_a_corrupt_header_is_refused() {
    let dir = TempDir::new("nc-huge");
    let path = dir.path("huge.nc");
    let (data, _) = cdom_with_land();
    let mut bytes = cdom_file(1, &LAT_UP, &LON, &data).to_bytes();
    // The dimension list starts at byte 8: tag, count, then "lat" (length 3, padded name) and
    // its length at byte 24, "lon" and its length at byte 36.
    assert_eq!(&bytes[20..23], b"lat");
    assert_eq!(&bytes[32..35], b"lon");
    bytes[24..28].copy_from_slice(&70_000_u32.to_be_bytes());
    bytes[36..40].copy_from_slice(&70_000_u32.to_be_bytes());
    std::fs::write(&path, &bytes).unwrap();
    let error = load_error(&path, &named("cdom"));
    assert!(
        matches!(
            error.kind(),
            ErrorKind::GridTooLarge { rows: 70_000, cols: 70_000, limit, .. } if *limit == 1 << 28
        ),
        "{error}"
    );
}

#[cfg(feature = "serde")]
#[test]
fn load_options_read_from_a_config() {
    let options: LoadOptions =
        serde_json::from_str(r#"{"array": "sst", "select": {"time": 3}}"#).unwrap();
    assert_eq!(options, LoadOptions::new().array("sst").select("time", 3));
    let options: LoadOptions = serde_json::from_str("{}").unwrap();
    assert_eq!(options, LoadOptions::new());
    assert!(serde_json::from_str::<LoadOptions>(r#"{"slice": {}}"#).is_err());
}

#[test]
fn a_selection_for_a_format_without_dimensions_is_rejected() {
    let dir = TempDir::new("nc-select-other");
    let npy = dir.path("grid.npy");
    support::write_npy(
        &npy,
        &[2, 2],
        &[1.0_f64, 2.0, 3.0, 4.0],
        npyz::Order::C,
        None,
    );
    let npz = dir.path("grid.npz");
    support::write_npz(
        &npz,
        &[support::npz_entry("a", &[2, 2], &[1.0_f64, 2.0, 3.0, 4.0])],
        true,
    );
    let csv = dir.path("grid.csv");
    std::fs::write(&csv, "1,2\n3,4\n").unwrap();
    for path in [&npy, &npz, &csv] {
        let error = load_error(path, &LoadOptions::new().select("time", 3));
        match error.kind() {
            ErrorKind::UnexpectedSelection { dimensions, .. } => {
                assert_eq!(dimensions, &["time=3"]);
            }
            other => panic!("{}: {other:?}", path.display()),
        }
        assert!(error.to_string().contains("time=3"), "{error}");
        // Without the selection the file loads.
        assert_eq!(load_ok(path, &LoadOptions::new()).get(1, 1), Some(4.0));
    }
}

#[test]
fn selections_parse_from_text() {
    assert_eq!(parse_selection("time=3").unwrap(), ("time".to_owned(), 3));
    assert_eq!(
        parse_selection(" time_counter = 0 ").unwrap(),
        ("time_counter".to_owned(), 0)
    );
    for (text, problem) in [
        ("time", "no `=`"),
        ("time=x", "not a non-negative whole number"),
        ("time=-1", "not a non-negative whole number"),
        ("time=1.5", "not a non-negative whole number"),
        ("=3", "dimension name is empty"),
        ("time=", "index is empty"),
        ("time=99999999999999999999999", "too large"),
    ] {
        let error = parse_selection(text).unwrap_err();
        assert_eq!(error.path(), None);
        match error.kind() {
            ErrorKind::InvalidSelection { text: found, .. } => assert_eq!(found, text),
            other => panic!("{text}: {other:?}"),
        }
        let message = error.to_string();
        assert!(message.contains(problem), "{text}: {message}");
        assert!(message.contains("DIM=INDEX"), "{text}: {message}");
    }
    // A parsed selection feeds the options.
    let (dimension, index) = parse_selection("time=2").unwrap();
    let options = LoadOptions::new().select(dimension, index);
    assert_eq!(options.select.get("time"), Some(&2));
}

// ---------------------------------------------------------------- variable choice

/// A file with two data variables, coordinates, a bounds variable, a 3-D series and a char
/// variable.
fn write_busy_file(path: &Path) {
    ClassicNc::new(1)
        .dim("lat", 2)
        .dim("lon", 3)
        .dim("nv", 2)
        .dim("time", 2)
        .dim("strlen", 4)
        .var(
            NcVar::new("lat", &["lat"], NcValues::Doubles(vec![10.0, 11.0]))
                .text("bounds", "lat_bnds"),
        )
        .var(NcVar::new(
            "lon",
            &["lon"],
            NcValues::Doubles(vec![1.0, 2.0, 3.0]),
        ))
        .var(NcVar::new(
            "lat_bnds",
            &["lat", "nv"],
            NcValues::Doubles(vec![9.5, 10.5, 10.5, 11.5]),
        ))
        .var(NcVar::new(
            "chlorophyll",
            &["lat", "lon"],
            NcValues::Floats(vec![1.0, 2.0, 3.0, 4.0, 5.0, 6.0]),
        ))
        .var(NcVar::new(
            "sst",
            &["lat", "lon"],
            NcValues::Shorts(vec![10, 20, 30, 40, 50, 60]),
        ))
        .var(NcVar::new(
            "series",
            &["time", "lat", "lon"],
            NcValues::Doubles((0..12).map(f64::from).collect()),
        ))
        .var(NcVar::new(
            "station",
            &["lat", "lon", "strlen"],
            NcValues::Chars("a".repeat(24)),
        ))
        .write(path);
}

#[test]
fn variables_are_chosen_by_name_or_the_choice_is_explained() {
    let dir = TempDir::new("nc-choice");
    let path = dir.path("busy.nc");
    write_busy_file(&path);

    let sst: GridField = load_ok(&path, &named("sst"));
    assert_eq!(sst.values(), &[10.0, 20.0, 30.0, 40.0, 50.0, 60.0]);
    assert_eq!(sst.extent().x_min, 0.5);
    let series = load_ok(&path, &named("series").select("time", 1));
    assert_eq!(series.get(0, 0), Some(6.0));

    match load_error(&path, &LoadOptions::new()).kind() {
        ErrorKind::AmbiguousArray { candidates } => {
            // Coordinates, the bounds variable and the text are not grids.
            assert_eq!(candidates, &["chlorophyll", "sst", "series"]);
        }
        other => panic!("{other:?}"),
    }
    match load_error(&path, &named("cdom")).kind() {
        ErrorKind::UnknownArray { name, available } => {
            assert_eq!(name, "cdom");
            assert!(available.contains(&"chlorophyll".to_owned()));
            assert!(available.contains(&"lat".to_owned()));
        }
        other => panic!("{other:?}"),
    }
    assert!(matches!(
        load_error(&path, &named("lat")).kind(),
        ErrorKind::Rank { shape, .. } if shape == &[2]
    ));
    assert!(matches!(
        load_error(&path, &named("series")).kind(),
        ErrorKind::UnselectedDimension { dimensions, .. } if dimensions == &[("time".to_owned(), 2)]
    ));
    match load_error(&path, &named("station")).kind() {
        ErrorKind::UnsupportedDtype { name, dtype } => {
            assert_eq!((name.as_str(), dtype.as_str()), ("station", "char"));
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn a_file_of_coordinates_only_has_no_grid() {
    let dir = TempDir::new("nc-no-grid");
    let path = dir.path("coordinates.nc");
    ClassicNc::new(1)
        .dim("lat", 2)
        .var(NcVar::new(
            "lat",
            &["lat"],
            NcValues::Doubles(vec![1.0, 2.0]),
        ))
        .write(&path);
    assert!(matches!(
        load_error(&path, &LoadOptions::new()).kind(),
        ErrorKind::NoGridArray { available } if available == &["lat".to_owned()]
    ));
}

#[test]
fn an_all_land_grid_is_all_masked() {
    let dir = TempDir::new("nc-all-land");
    let path = dir.path("land.nc");
    cdom_file(1, &LAT_UP, &LON, &[FILL; 12]).write(&path);
    assert!(matches!(
        load_error(&path, &LoadOptions::new()).kind(),
        ErrorKind::AllMasked { rows: 3, cols: 4 }
    ));
}

#[test]
fn non_finite_coordinates_are_rejected() {
    let dir = TempDir::new("nc-nan-lon");
    let path = dir.path("nan-lon.nc");
    let (data, _) = cdom_with_land();
    let bad_lon = [-90.0, f64::NAN, -89.0, -88.5];
    cdom_file(1, &LAT_UP, &bad_lon, &data).write(&path);
    match load_error(&path, &LoadOptions::new()).kind() {
        ErrorKind::NonFiniteCoordinates { name, index, value } => {
            assert_eq!((name.as_str(), *index), ("lon", 1));
            assert!(value.is_nan());
        }
        other => panic!("{other:?}"),
    }
}

// ---------------------------------------------------------------- curvilinear grids

/// `tos(y, x)` with 2-D `nav_lat`/`nav_lon`; `north_up` makes latitude grow with the row.
fn curvilinear_file(north_up: bool, with_coordinates_attribute: bool) -> ClassicNc {
    let (rows, cols) = (3, 4);
    let mut lat = Vec::new();
    let mut lon = Vec::new();
    for row in 0..rows {
        for col in 0..cols {
            let along = if north_up { row } else { rows - 1 - row } as f32;
            lat.push(40.0 + along + 0.2 * col as f32);
            lon.push(-70.0 + col as f32 - 0.3 * row as f32);
        }
    }
    let mut tos = NcVar::new(
        "tos",
        &["y", "x"],
        NcValues::Floats((0..12).map(|v| 10.0 + v as f32).collect()),
    );
    if with_coordinates_attribute {
        tos = tos.text("coordinates", "nav_lon nav_lat");
    }
    ClassicNc::new(1)
        .dim("y", rows)
        .dim("x", cols)
        .var(
            NcVar::new("nav_lat", &["y", "x"], NcValues::Floats(lat))
                .text("units", "degrees_north"),
        )
        .var(
            NcVar::new("nav_lon", &["y", "x"], NcValues::Floats(lon))
                .text("standard_name", "longitude"),
        )
        .var(tos)
}

#[test]
fn two_dimensional_coordinates_keep_the_index_grid_and_are_recorded() {
    let dir = TempDir::new("nc-curvilinear");
    for (north_up, attribute, row_order) in [
        (true, true, RowOrder::BottomToTop),
        (true, false, RowOrder::BottomToTop),
        (false, true, RowOrder::TopToBottom),
    ] {
        let path = dir.path(&format!("curvilinear-{north_up}-{attribute}.nc"));
        curvilinear_file(north_up, attribute).write(&path);
        // nav_lat and nav_lon are coordinates (degree units or a coordinates attribute), so
        // tos is the only grid.
        let grid = load_ok(&path, &LoadOptions::new());
        assert_eq!((grid.rows(), grid.cols()), (3, 4));
        assert_eq!(grid.get(1, 2), Some(16.0));
        assert_eq!(
            grid.georeferencing(),
            &Georeferencing::Curvilinear {
                lat: "nav_lat".to_owned(),
                lon: "nav_lon".to_owned()
            }
        );
        let extent = grid.extent();
        assert_eq!(
            (extent.x_min, extent.x_max, extent.y_min, extent.y_max),
            (0.0, 4.0, 0.0, 3.0)
        );
        assert_eq!(grid.row_order(), row_order, "north_up {north_up}");
        // Cropping keeps the record.
        let crop = grid.crop(0..2, 1..3).unwrap();
        assert_eq!(crop.georeferencing(), grid.georeferencing());
    }
}

// ---------------------------------------------------------------- netCDF-4 fixtures

/// `chl` of the fixture at (time t, row r, col c): land (r < 2 and c < 2) is masked.
fn fixture_chl(t: usize, r: usize, c: usize) -> Option<f64> {
    (r >= 2 || c >= 2).then_some(100.0 * t as f64 + 10.0 * r as f64 + c as f64 + 0.25)
}

#[test]
fn netcdf4_deflate_and_shuffle_slices_load_by_time() {
    // tests/fixtures/chl_time_deflate.nc (make_fixtures.py): chl(time 4, lat 5, lon 6)
    // float32, deflate + shuffle, one chunk per time step; lat descends 31 .. 29, lon
    // -90 .. -87.5, both 0.5 degrees apart.
    let path = fixture("chl_time_deflate.nc");
    for t in 0..4 {
        let grid = load_ok(&path, &named("chl").select("time", t));
        assert_eq!((grid.rows(), grid.cols()), (5, 6));
        assert_eq!(grid.n_masked(), 4);
        for r in 0..5 {
            for c in 0..6 {
                assert_eq!(
                    grid.get(r, c),
                    fixture_chl(t, r, c),
                    "time {t} cell ({r}, {c})"
                );
            }
        }
        assert_eq!(grid.row_order(), RowOrder::TopToBottom);
        let extent = grid.extent();
        assert_eq!(
            (extent.x_min, extent.x_max, extent.y_min, extent.y_max),
            (-90.25, -87.25, 28.75, 31.25)
        );
        assert_eq!(grid.georeferencing(), &coordinates_of("lon", "lat"));
        // Row 0 is the northern row (latitude 31).
        assert_eq!(grid.value(-87.5, 31.0), fixture_chl(t, 0, 5).unwrap());
    }
}

#[test]
fn netcdf4_packed_shorts_are_masked_then_unpacked() {
    // sst(time, lat, lon) int16: stored 100 t + 10 r + c - 50, scale_factor 0.01 and
    // add_offset 20 (float32 attributes), valid_min -2000, valid_max 2000; (time 1, row 4,
    // col 5) is stored as 2500 and (time 2, row 0, col 0) as the fill value -32767.
    let path = fixture("chl_time_deflate.nc");
    let scale = f64::from(0.01_f32);
    for t in 0..4 {
        let grid = load_ok(&path, &named("sst").select("time", t));
        for r in 0..5 {
            for c in 0..6 {
                let stored = 100 * t + 10 * r + c;
                let masked = (t == 1 && r == 4 && c == 5) || (t == 2 && r == 0 && c == 0);
                let expected = (!masked).then_some((stored as f64 - 50.0) * scale + 20.0);
                assert_eq!(grid.get(r, c), expected, "time {t} cell ({r}, {c})");
            }
        }
    }
}

#[test]
fn netcdf4_errors_name_the_problem() {
    let path = fixture("chl_time_deflate.nc");
    match load_error(&path, &LoadOptions::new()).kind() {
        ErrorKind::AmbiguousArray { candidates } => assert_eq!(candidates, &["chl", "sst"]),
        other => panic!("{other:?}"),
    }
    let error = load_error(&path, &named("chl"));
    assert!(
        error
            .to_string()
            .contains("variable chl has leading dimension time (4); select one index, e.g. time=0"),
        "{error}"
    );
    assert!(matches!(
        load_error(&path, &named("chl").select("time", 4)).kind(),
        ErrorKind::SelectionOutOfRange { dimension, index: 4, len: 4 } if dimension == "time"
    ));
    assert!(matches!(
        load_error(&path, &named("chl").select("depth", 0)).kind(),
        ErrorKind::UnknownDimension { dimension, available, .. }
            if dimension == "depth" && available == &["time", "lat", "lon"]
    ));
    assert!(matches!(
        load_error(&path, &named("chl").select("lat", 0)).kind(),
        ErrorKind::GridDimensionSelected { dimension, .. } if dimension == "lat"
    ));
    assert!(matches!(
        load_error(&path, &named("cdom")).kind(),
        ErrorKind::UnknownArray { available, .. } if available.contains(&"chl".to_owned())
    ));
    match load_error(&path, &named("station")).kind() {
        ErrorKind::UnsupportedDtype { name, dtype } => {
            assert_eq!((name.as_str(), dtype.as_str()), ("station", "string"));
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn netcdf4_curvilinear_grid_is_on_the_index_grid() {
    // tests/fixtures/curvilinear.nc: tos(time_counter 1, y 4, x 5) float32 = 10 + y + 0.5 x,
    // land (1e20) at (3, 0), (3, 1), (2, 0); nav_lat = 40 + 0.5 y + 0.1 x grows northwards.
    let path = fixture("curvilinear.nc");
    let grid = load_ok(&path, &LoadOptions::new());
    assert_eq!((grid.rows(), grid.cols()), (4, 5));
    assert_eq!(grid.n_masked(), 3);
    for r in 0..4 {
        for c in 0..5 {
            let land = (r == 3 && c < 2) || (r == 2 && c == 0);
            let expected = (!land).then_some(10.0 + r as f64 + 0.5 * c as f64);
            assert_eq!(grid.get(r, c), expected, "cell ({r}, {c})");
        }
    }
    assert_curvilinear_index_grid(&grid, 5.0, 4.0);
}

/// A grid on `nav_lat`/`nav_lon` loaded on its index grid `[0, cols] x [0, rows]`, south first.
fn assert_curvilinear_index_grid(grid: &GridField, cols: f64, rows: f64) {
    assert_eq!(
        grid.georeferencing(),
        &Georeferencing::Curvilinear {
            lat: "nav_lat".to_owned(),
            lon: "nav_lon".to_owned()
        }
    );
    assert_eq!(grid.row_order(), RowOrder::BottomToTop);
    let extent = grid.extent();
    assert_eq!(
        (extent.x_min, extent.x_max, extent.y_min, extent.y_max),
        (0.0, cols, 0.0, rows)
    );
}

// ---------------------------------------------------------------- corrupt and truncated files

#[test]
fn files_that_are_not_netcdf_are_format_errors() {
    let dir = TempDir::new("nc-corrupt");
    for (name, bytes) in [
        ("garbage.nc", b"definitely not netcdf".to_vec()),
        (
            "text.nc",
            b"lat,lon,value\n30.0,-90.0,1.5\n30.5,-89.5,2.5\n".to_vec(),
        ),
        ("truncated.nc", b"CDF\x01\x00\x00".to_vec()),
        ("version3.nc", b"CDF\x03\x00\x00\x00\x00".to_vec()),
        ("hdf5-magic-only.nc", b"\x89HDF\r\n\x1a\n\x00\x00".to_vec()),
        ("empty.nc", Vec::new()),
    ] {
        let path = dir.path(name);
        std::fs::write(&path, bytes).unwrap();
        let error = load_error(&path, &LoadOptions::new());
        assert!(
            matches!(
                error.kind(),
                ErrorKind::Format {
                    format: "NetCDF",
                    ..
                }
            ),
            "{name}: {error}"
        );
    }
}

/// Writes `bytes[..len]` for each length and checks that every load fails with the path.
fn assert_every_truncation_fails(
    dir: &TempDir,
    stem: &str,
    bytes: &[u8],
    options: &LoadOptions,
    lengths: &[usize],
) {
    assert!(load_grid_with(&write_bytes(dir, stem, bytes), options).is_ok());
    for &len in lengths {
        let path = dir.path(&format!("{stem}-{len}.nc"));
        std::fs::write(&path, &bytes[..len]).unwrap();
        let error = load_error(&path, options);
        assert!(
            matches!(error.kind(), ErrorKind::Format { .. }),
            "{stem} cut at {len}: {error}"
        );
        std::fs::remove_file(&path).unwrap();
    }
}

fn write_bytes(dir: &TempDir, stem: &str, bytes: &[u8]) -> std::path::PathBuf {
    let path = dir.path(&format!("{stem}.nc"));
    std::fs::write(&path, bytes).unwrap();
    path
}

#[test]
fn every_truncation_of_a_classic_file_is_an_error() {
    let dir = TempDir::new("nc-truncated");
    let (data, _) = cdom_with_land();
    // The grid variable is stored last, so every cut removes bytes the loader needs.
    for version in [1, 2] {
        let bytes = cdom_file(version, &LAT_UP, &LON, &data).to_bytes();
        let lengths: Vec<usize> = (0..bytes.len()).collect();
        let stem = format!("cdf{version}");
        assert_every_truncation_fails(&dir, &stem, &bytes, &LoadOptions::new(), &lengths);
    }
    // Record variables: the last record of `chl` ends the file.
    let bytes = time_depth_file().to_bytes();
    let options = named("chl").select("time", 2).select("depth", 1);
    let lengths: Vec<usize> = (0..bytes.len()).step_by(7).collect();
    assert_every_truncation_fails(&dir, "records", &bytes, &options, &lengths);
}

#[test]
fn truncated_netcdf4_files_are_errors() {
    let dir = TempDir::new("nc4-truncated");
    for (name, options) in [
        ("chl_time_deflate.nc", named("chl").select("time", 3)),
        ("curvilinear.nc", LoadOptions::new()),
    ] {
        let bytes = std::fs::read(fixture(name)).unwrap();
        let mut lengths: Vec<usize> = (0..bytes.len()).step_by(53).collect();
        lengths.extend(bytes.len() - 16..bytes.len());
        let stem = name.trim_end_matches(".nc");
        assert_every_truncation_fails(&dir, stem, &bytes, &options, &lengths);
    }
}

/// Flips every bit of `bytes[range]` in turn; each load must return (an error naming the file,
/// or a valid grid), never panic, not even inside the reader. Returns the number of errors.
fn flip_bits(
    dir: &TempDir,
    bytes: &[u8],
    options: &LoadOptions,
    range: std::ops::Range<usize>,
    step: usize,
) -> usize {
    let mut n_errors = 0;
    for byte in range.step_by(step) {
        for bit in 0..8 {
            let mut flipped = bytes.to_vec();
            flipped[byte] ^= 1 << bit;
            // A new file each time: rewriting one file in place is slow on some file systems.
            let path = dir.path(&format!("flipped-{byte}-{bit}.nc"));
            std::fs::write(&path, &flipped).unwrap();
            match load_grid_with(&path, options) {
                Ok(grid) => assert!(grid.n_observable() > 0),
                Err(error) => {
                    assert_eq!(error.path(), Some(path.as_path()), "{error}");
                    assert_not_a_reader_panic(&error);
                    n_errors += 1;
                }
            }
            std::fs::remove_file(&path).unwrap();
        }
    }
    n_errors
}

#[test]
fn bit_flipped_headers_are_errors_or_valid_grids() {
    let dir = TempDir::new("nc-flipped");
    let (data, _) = cdom_with_land();
    let bytes = cdom_file(1, &LAT_UP, &LON, &data).to_bytes();
    let header_len = bytes.len() - 4 * data.len() - 8 * (LAT_UP.len() + LON.len());
    let n_errors = flip_bits(&dir, &bytes, &LoadOptions::new(), 0..header_len, 1);
    // Most flips (magic, counts, tags, lengths, offsets) break the file.
    assert!(n_errors > header_len * 8 / 4, "{n_errors} errors");
    // The magic itself.
    let mut broken = bytes.clone();
    broken[0] ^= 0x20;
    let path = dir.path("bad-magic.nc");
    std::fs::write(&path, &broken).unwrap();
    assert!(matches!(
        load_error(&path, &LoadOptions::new()).kind(),
        ErrorKind::Format { message, .. } if message.contains("signature")
    ));
    // netCDF-4: the superblock and the first object headers.
    let bytes = std::fs::read(fixture("curvilinear.nc")).unwrap();
    // Checksums guard the superblock and object headers of these files: every flip is caught.
    let n_flips = 2048_usize.div_ceil(5) * 8;
    assert_eq!(
        flip_bits(&dir, &bytes, &LoadOptions::new(), 0..2048, 5),
        n_flips
    );
}

// ---------------------------------------------------------------- real netCDF-4 files

// Expected values below were read independently with netCDF4-python 1.7.5 (netCDF-C, HDF5)
// and NumPy 2.4, e.g.
// `d = netCDF4.Dataset('nemo_sst_2015_01.nc'); a = d['tos'][0]; a.mask.sum(), a[165, 180]`.

#[test]
fn nemo_sst_is_a_330_by_360_curvilinear_grid_with_masked_land() {
    let Some(dir) = shared_data() else { return };
    let path = dir.join("nemo_sst_2015_01.nc");
    // tos(time_counter 1, y 330, x 360) float32, _FillValue = missing_value = 1e20;
    // 53617 of 118800 cells masked (45.13 %); mean 14.12744399586955,
    // min -2.058408260345459, max 34.45330810546875.
    for options in [
        LoadOptions::new(),
        named("tos"),
        named("tos").select("time_counter", 0),
    ] {
        let grid = load_ok(&path, &options);
        assert_eq!((grid.rows(), grid.cols()), (330, 360));
        assert_eq!(grid.n_masked(), 53617);
        assert_relative_eq!(grid.mean(), 14.12744399586955, max_relative = 1e-9);
        assert_eq!(grid.value_range(), (-2.058408260345459, 34.45330810546875));
        // a[r, c] (float32) for a few cells; (0, 0) and (329, 359) are land.
        assert_eq!(grid.get(0, 0), None);
        assert_eq!(grid.get(329, 359), None);
        assert_eq!(grid.get(165, 180), Some(26.1003475189209));
        assert_eq!(grid.get(200, 100), Some(29.156566619873047));
        assert_eq!(grid.get(250, 300), Some(13.9622163772583));
        assert_eq!(grid.get(100, 50), Some(4.300025939941406));
        assert_eq!(grid.get(160, 0), Some(29.142658233642578));
        // nav_lat(y, x) / nav_lon(y, x) are 2-D: the index grid, south (nav_lat[0, 0] =
        // -84.109) in row 0 and north (nav_lat[329, 180] > 0) in the last row.
        assert_curvilinear_index_grid(&grid, 360.0, 330.0);
    }
}

#[test]
fn nemo_gulf_of_mexico_crop_is_forty_percent_land() {
    let Some(dir) = shared_data() else { return };
    let grid = load_ok(&dir.join("nemo_sst_2015_01.nc"), &LoadOptions::new());
    // a[205:245, 180:220]: the Gulf of Mexico and the western Caribbean (nav_lat 7.4 .. 39.8,
    // nav_lon -106.5 .. -67.5); a.mask.sum() = 659 of 1600 cells (41.19 %).
    let crop = grid.crop(205..245, 180..220).unwrap();
    assert_eq!((crop.rows(), crop.cols()), (40, 40));
    assert_eq!(crop.n_masked(), 659);
    assert_eq!(crop.georeferencing(), grid.georeferencing());
}

#[test]
fn ostia_sst_needs_a_time_index_and_slices_differ() {
    let Some(dir) = shared_data() else { return };
    let path = dir.join("ostia_sst_monthly.nc");
    // surface_temperature(time 54, latitude 18, longitude 432) float32 (K), _FillValue 1e20.
    let error = load_error(&path, &LoadOptions::new());
    match error.kind() {
        ErrorKind::UnselectedDimension {
            variable,
            dimensions,
        } => {
            assert_eq!(variable, "surface_temperature");
            assert_eq!(dimensions, &[("time".to_owned(), 54)]);
        }
        other => panic!("{other:?}"),
    }
    assert!(error.to_string().contains("time (54)"), "{error}");
    assert!(error.to_string().contains("time=0"), "{error}");

    // a = d['surface_temperature'][t]: 2055 masked cells at every t;
    // t = 0: mean 301.41268844084397, min 292.5207214355469, max 303.40936279296875,
    //        a[0, 0] 301.6592712402344, a[9, 216] 300.9391784667969, a[17, 431] 302.58270263671875;
    // t = 3: mean 300.33990357960255, min 293.1501159667969, max 303.3757019042969,
    //        a[0, 0] 297.2629089355469, a[9, 216] 302.3382263183594, a[17, 431] 298.429931640625.
    let cases = [
        (
            0,
            301.41268844084397,
            (292.5207214355469, 303.40936279296875),
            [301.6592712402344, 300.9391784667969, 302.58270263671875],
        ),
        (
            3,
            300.33990357960255,
            (293.1501159667969, 303.3757019042969),
            [297.2629089355469, 302.3382263183594, 298.429931640625],
        ),
    ];
    let mut grids = Vec::new();
    for (t, mean, range, [first, middle, last]) in cases {
        let grid = load_ok(&path, &LoadOptions::new().select("time", t));
        assert_eq!((grid.rows(), grid.cols()), (18, 432));
        assert_eq!(grid.n_masked(), 2055);
        assert_relative_eq!(grid.mean(), mean, max_relative = 1e-9);
        assert_eq!(grid.value_range(), range);
        assert_eq!(grid.get(0, 0), Some(first));
        assert_eq!(grid.get(9, 216), Some(middle));
        assert_eq!(grid.get(17, 431), Some(last));
        // latitude -4.99999 .. 4.44445 ascending (18 values), longitude 0 .. 359.16666 (432):
        // half a step beyond the centres (float64 of the float32 coordinates):
        // x -0.41666665486559235 .. 359.5833231490062, y -5.277770098517923 .. 4.722228106330423.
        let extent = grid.extent();
        assert_relative_eq!(extent.x_min, -0.41666665486559235, max_relative = 1e-12);
        assert_relative_eq!(extent.x_max, 359.5833231490062, max_relative = 1e-12);
        assert_relative_eq!(extent.y_min, -5.277770098517923, max_relative = 1e-12);
        assert_relative_eq!(extent.y_max, 4.722228106330423, max_relative = 1e-12);
        assert_eq!(grid.row_order(), RowOrder::BottomToTop);
        assert_eq!(
            grid.georeferencing(),
            &coordinates_of("longitude", "latitude")
        );
        grids.push(grid);
    }
    assert_ne!(grids[0].values(), grids[1].values());
    // The last month, t = 53: a[0, 0] = 296.7220764160156.
    let last = load_ok(&path, &named("surface_temperature").select("time", 53));
    assert_eq!(last.get(0, 0), Some(296.7220764160156));

    assert!(matches!(
        load_error(&path, &LoadOptions::new().select("time", 54)).kind(),
        ErrorKind::SelectionOutOfRange {
            index: 54,
            len: 54,
            ..
        }
    ));
    assert!(matches!(
        load_error(&path, &LoadOptions::new().select("depth", 0)).kind(),
        ErrorKind::UnknownDimension { available, .. }
            if available == &["time", "latitude", "longitude"]
    ));
}

#[test]
fn truncated_copies_of_the_real_files_are_errors() {
    let Some(dir) = shared_data() else { return };
    let temp = TempDir::new("nc-real-truncated");
    for (name, options) in [
        ("nemo_sst_2015_01.nc", LoadOptions::new()),
        (
            "ostia_sst_monthly.nc",
            LoadOptions::new().select("time", 53),
        ),
    ] {
        let bytes = std::fs::read(dir.join(name)).unwrap();
        let len = bytes.len();
        let mut lengths: Vec<usize> = (0..24).map(|i| i * 61).collect();
        lengths.extend((1..24).map(|i| len * i / 24));
        lengths.extend([len - 1, len - 8]);
        let stem = name.trim_end_matches(".nc");
        assert_every_truncation_fails(&temp, stem, &bytes, &options, &lengths);
    }
}
