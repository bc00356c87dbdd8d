//! NetCDF loader tests (feature `netcdf`): CF round trips, fill-valued land, packing, errors.
#![cfg(feature = "netcdf")]

mod support;

use std::path::Path;

use pmcts_env::{Error, ErrorKind, Field, GridField, RowOrder, load_grid};
use support::{NetcdfGrid, TempDir, write_netcdf};

const FILL: f32 = -999.0;
const LAT_UP: [f64; 3] = [30.0, 30.5, 31.0];
const LON: [f64; 4] = [-90.0, -89.5, -89.0, -88.5];

fn load_error(path: &Path, array: Option<&str>) -> Error {
    match load_grid(path, array) {
        Ok(grid) => panic!("{} loaded as {grid:?}, expected an error", path.display()),
        Err(error) => {
            assert_eq!(error.path(), Some(path), "{error}");
            assert!(error.to_string().contains(&path.display().to_string()));
            error
        }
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

fn grid_desc<'a>(data: &'a [f32], coordinates: &'a [(&'a str, &'a [f64])]) -> NetcdfGrid<'a> {
    NetcdfGrid {
        variable: "cdom",
        dims: &[("lat", 3), ("lon", 4)],
        coordinates,
        data,
        fill_value: Some(FILL),
        missing_value: None,
        scale_factor: None,
        add_offset: None,
        classic: false,
    }
}

#[test]
fn fill_valued_land_is_masked_in_classic_and_netcdf4_files() {
    let dir = TempDir::new("nc-land");
    let (data, land) = cdom_with_land();
    for classic in [false, true] {
        let path = dir.path(&format!("cdom-classic-{classic}.nc"));
        let coordinates: [(&str, &[f64]); 2] = [("lat", &LAT_UP), ("lon", &LON)];
        let mut desc = grid_desc(&data, &coordinates);
        desc.classic = classic;
        write_netcdf(&path, &desc);
        for array in [None, Some("cdom")] {
            let grid = load_grid(&path, array).unwrap();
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
            // The land cells are not observable at their centres; the sea is.
            assert!(!grid.is_observable(-90.0, 30.0));
            assert!(grid.value(-89.5, 30.5).is_nan());
            assert_eq!(grid.value(-89.0, 30.0), f64::from(data[2]));
            assert_eq!(grid.value(-88.5, 31.0), f64::from(data[11]));
        }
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
    let coordinates: [(&str, &[f64]); 2] = [("lat", &LAT_UP), ("lon", &LON)];
    let mut desc = grid_desc(&data, &coordinates);
    desc.missing_value = Some(-5.0);
    desc.scale_factor = Some(0.5);
    desc.add_offset = Some(10.0);
    write_netcdf(&path, &desc);
    let grid = load_grid(&path, None).unwrap();
    let expected: Vec<Option<f64>> = data
        .iter()
        .map(|&v| (v.is_finite() && v != -5.0 && v != FILL).then(|| f64::from(v) * 0.5 + 10.0))
        .collect();
    let found: Vec<Option<f64>> = (0..12).map(|i| grid.get(i / 4, i % 4)).collect();
    assert_eq!(found, expected);
    assert_eq!(grid.n_masked(), 3);
}

#[test]
fn the_default_fill_marks_unwritten_cells_without_a_fill_attribute() {
    let dir = TempDir::new("nc-default-fill");
    let path = dir.path("default-fill.nc");
    let netcdf_default_fill = 9.969_21e36_f32;
    let mut data = vec![1.0_f32; 12];
    data[5] = netcdf_default_fill;
    let coordinates: [(&str, &[f64]); 2] = [("lat", &LAT_UP), ("lon", &LON)];
    let mut desc = grid_desc(&data, &coordinates);
    desc.fill_value = None;
    write_netcdf(&path, &desc);
    let grid = load_grid(&path, None).unwrap();
    assert_eq!(grid.get(1, 1), None);
    assert_eq!(grid.n_masked(), 1);
}

#[test]
fn descending_latitude_means_north_first() {
    let dir = TempDir::new("nc-north-first");
    let path = dir.path("north-first.nc");
    let lat_down = [31.0, 30.5, 30.0];
    let (data, _) = cdom_with_land();
    let coordinates: [(&str, &[f64]); 2] = [("lat", &lat_down), ("lon", &LON)];
    write_netcdf(&path, &grid_desc(&data, &coordinates));
    let grid = load_grid(&path, None).unwrap();
    assert_eq!(grid.row_order(), RowOrder::TopToBottom);
    let extent = grid.extent();
    assert_eq!((extent.y_min, extent.y_max), (29.75, 31.25));
    // Row 0 is at latitude 31: cell (0, 3) holds data[3].
    assert_eq!(grid.cell_at(-88.5, 31.0), Some((0, 3)));
    assert_eq!(grid.value(-88.5, 31.0), f64::from(data[3]));
}

#[test]
fn a_single_time_step_is_dropped_and_missing_coordinates_keep_the_index_extent() {
    let dir = TempDir::new("nc-time");
    let path = dir.path("time.nc");
    let (data, _) = cdom_with_land();
    let desc = NetcdfGrid {
        dims: &[("time", 1), ("y", 3), ("x", 4)],
        coordinates: &[],
        ..grid_desc(&data, &[])
    };
    write_netcdf(&path, &desc);
    let grid = load_grid(&path, None).unwrap();
    assert_eq!((grid.rows(), grid.cols()), (3, 4));
    assert_eq!(grid.get(2, 3), Some(f64::from(data[11])));
    let extent = grid.extent();
    assert_eq!(
        (extent.x_min, extent.x_max, extent.y_min, extent.y_max),
        (0.0, 4.0, 0.0, 3.0)
    );
}

/// A file with two data variables, coordinates, a bounds variable and a string variable.
fn write_busy_file(path: &Path) {
    let mut file = netcdf::create(path).unwrap();
    file.add_dimension("lat", 2).unwrap();
    file.add_dimension("lon", 3).unwrap();
    file.add_dimension("nv", 2).unwrap();
    file.add_dimension("time", 2).unwrap();
    let mut lat = file.add_variable::<f64>("lat", &["lat"]).unwrap();
    lat.put_attribute("bounds", "lat_bnds").unwrap();
    lat.put_values(&[10.0, 11.0], ..).unwrap();
    let mut lon = file.add_variable::<f64>("lon", &["lon"]).unwrap();
    lon.put_values(&[1.0, 2.0, 3.0], ..).unwrap();
    let mut bounds = file
        .add_variable::<f64>("lat_bnds", &["lat", "nv"])
        .unwrap();
    bounds.put_values(&[9.5, 10.5, 10.5, 11.5], ..).unwrap();
    let mut chl = file
        .add_variable::<f32>("chlorophyll", &["lat", "lon"])
        .unwrap();
    chl.put_values(&[1.0_f32, 2.0, 3.0, 4.0, 5.0, 6.0], ..)
        .unwrap();
    let mut sst = file.add_variable::<i16>("sst", &["lat", "lon"]).unwrap();
    sst.put_values(&[10_i16, 20, 30, 40, 50, 60], ..).unwrap();
    let mut series = file
        .add_variable::<f64>("series", &["time", "lat", "lon"])
        .unwrap();
    series.put_values(&[0.0; 12], ..).unwrap();
    let mut names = file
        .add_string_variable("station", &["lat", "lon"])
        .unwrap();
    names.put_string("a", [0, 0]).unwrap();
    file.close().unwrap();
}

#[test]
fn variables_are_chosen_by_name_or_the_choice_is_explained() {
    let dir = TempDir::new("nc-choice");
    let path = dir.path("busy.nc");
    write_busy_file(&path);

    let sst: GridField = load_grid(&path, Some("sst")).unwrap();
    assert_eq!(sst.values(), &[10.0, 20.0, 30.0, 40.0, 50.0, 60.0]);
    assert_eq!(sst.extent().x_min, 0.5);

    match load_error(&path, None).kind() {
        ErrorKind::AmbiguousArray { candidates } => {
            // Coordinates, the bounds variable, the 3-D series and the strings are not.
            assert_eq!(candidates, &["chlorophyll".to_owned(), "sst".to_owned()]);
        }
        other => panic!("{other:?}"),
    }
    match load_error(&path, Some("cdom")).kind() {
        ErrorKind::UnknownArray { name, available } => {
            assert_eq!(name, "cdom");
            assert!(available.contains(&"chlorophyll".to_owned()));
            assert!(available.contains(&"lat".to_owned()));
        }
        other => panic!("{other:?}"),
    }
    assert!(matches!(
        load_error(&path, Some("lat")).kind(),
        ErrorKind::Rank { shape, .. } if shape == &[2]
    ));
    assert!(matches!(
        load_error(&path, Some("series")).kind(),
        ErrorKind::Rank { shape, .. } if shape == &[2, 2, 3]
    ));
    match load_error(&path, Some("station")).kind() {
        ErrorKind::UnsupportedDtype { name, dtype } => {
            assert_eq!((name.as_str(), dtype.as_str()), ("station", "string"));
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn a_file_of_coordinates_only_has_no_grid() {
    let dir = TempDir::new("nc-no-grid");
    let path = dir.path("coordinates.nc");
    let mut file = netcdf::create(&path).unwrap();
    file.add_dimension("lat", 2).unwrap();
    let mut lat = file.add_variable::<f64>("lat", &["lat"]).unwrap();
    lat.put_values(&[1.0, 2.0], ..).unwrap();
    file.close().unwrap();
    assert!(matches!(
        load_error(&path, None).kind(),
        ErrorKind::NoGridArray { available } if available == &["lat".to_owned()]
    ));
}

#[test]
fn an_all_land_grid_is_all_masked() {
    let dir = TempDir::new("nc-all-land");
    let path = dir.path("land.nc");
    let data = [FILL; 12];
    let coordinates: [(&str, &[f64]); 2] = [("lat", &LAT_UP), ("lon", &LON)];
    write_netcdf(&path, &grid_desc(&data, &coordinates));
    assert!(matches!(
        load_error(&path, None).kind(),
        ErrorKind::AllMasked { rows: 3, cols: 4 }
    ));
}

#[test]
fn non_finite_coordinates_are_rejected() {
    let dir = TempDir::new("nc-nan-lon");
    let path = dir.path("nan-lon.nc");
    let (data, _) = cdom_with_land();
    let bad_lon = [-90.0, f64::NAN, -89.0, -88.5];
    let coordinates: [(&str, &[f64]); 2] = [("lat", &LAT_UP), ("lon", &bad_lon)];
    write_netcdf(&path, &grid_desc(&data, &coordinates));
    match load_error(&path, None).kind() {
        ErrorKind::NonFiniteCoordinates { name, index, value } => {
            assert_eq!((name.as_str(), *index), ("lon", 1));
            assert!(value.is_nan());
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn corrupt_netcdf_is_a_format_error() {
    let dir = TempDir::new("nc-corrupt");
    for (name, bytes) in [
        ("garbage.nc", b"definitely not netcdf".to_vec()),
        ("truncated.nc", b"CDF\x01\x00\x00".to_vec()),
        ("empty.nc", Vec::new()),
    ] {
        let path = dir.path(name);
        std::fs::write(&path, bytes).unwrap();
        assert!(
            matches!(load_error(&path, None).kind(), ErrorKind::Format { .. }),
            "{name}"
        );
    }
}
