//! Loader tests: a round trip per format and element type, and one test per error kind.

use std::path::Path;

use crate::support::{self, NpzEntry, TempDir, npz_entry, write_npy, write_npz};
use npyz::Order;
use pmcts_env::{Error, ErrorKind, Field, GridField, GridFormat, LoadOptions, RowOrder, load_grid};
use proptest::prelude::*;

/// Loads a file that must fail (its single grid, or the array `array` of an `.npz`), and
/// checks that the error names the file ([`support::load_error`]).
fn load_error(path: &Path, array: Option<&str>) -> Error {
    let mut options = LoadOptions::new();
    options.array = array.map(str::to_owned);
    support::load_error(path, &options)
}

/// The stored values as `Option`s, row by row.
fn cells(grid: &GridField) -> Vec<Vec<Option<f64>>> {
    (0..grid.rows())
        .map(|row| (0..grid.cols()).map(|col| grid.get(row, col)).collect())
        .collect()
}

/// A hand-written `.npy` file: version 1.0 header with `descr`, then `data` verbatim.
fn raw_npy(descr: &str, fortran: bool, shape: &str, data: &[u8]) -> Vec<u8> {
    let mut header = format!(
        "{{'descr': '{descr}', 'fortran_order': {}, 'shape': {shape}, }}",
        if fortran { "True" } else { "False" }
    );
    while (10 + header.len() + 1) % 64 != 0 {
        header.push(' ');
    }
    header.push('\n');
    let mut bytes = b"\x93NUMPY\x01\x00".to_vec();
    bytes.extend_from_slice(&(header.len() as u16).to_le_bytes());
    bytes.extend_from_slice(header.as_bytes());
    bytes.extend_from_slice(data);
    bytes
}

// ---------------------------------------------------------------- .npy round trips

#[test]
fn npy_f64_round_trip_keeps_values_and_masks_non_finite() {
    let dir = TempDir::new("npy-f64");
    let path = dir.path("grid.npy");
    let data = [
        1.5,
        -2.25,
        f64::NAN,
        4.0,
        5.0,
        f64::INFINITY,
        7.125,
        8.0,
        1e300,
        -0.0,
        11.0,
        12.0,
    ];
    write_npy(&path, &[3, 4], &data, Order::C, None);
    let grid = load_grid(&path, None).unwrap();
    assert_eq!((grid.rows(), grid.cols()), (3, 4));
    assert_eq!(grid.n_masked(), 2);
    for (index, &value) in data.iter().enumerate() {
        let expected = value.is_finite().then_some(value);
        assert_eq!(grid.get(index / 4, index % 4), expected, "cell {index}");
    }
    assert_eq!(grid.get(3, 0), None);
    assert_eq!(grid.get(0, 4), None);
    assert_eq!(grid.row_order(), RowOrder::TopToBottom);
    let extent = grid.extent();
    assert_eq!(
        (extent.x_min, extent.x_max, extent.y_min, extent.y_max),
        (0.0, 4.0, 0.0, 3.0)
    );
}

/// Every supported element type, in native byte order, round-trips exactly.
#[test]
fn npy_every_element_type_round_trips() {
    let dir = TempDir::new("npy-types");
    let shape = [2, 3];
    macro_rules! check {
        ($ty:ty, $values:expr) => {{
            let values: [$ty; 6] = $values;
            let path = dir.path(concat!(stringify!($ty), ".npy"));
            write_npy(&path, &shape, &values, Order::C, None);
            let grid = load_grid(&path, None).unwrap();
            let expected: Vec<f64> = values.iter().map(|&v| v as f64).collect();
            assert_eq!(grid.values(), &expected[..], stringify!($ty));
        }};
    }
    check!(f32, [0.5, -1.25, 3.0e30, 7.0, -0.0, 1.0e-30]);
    check!(f64, [0.5, -1.25, 3.0e300, 7.0, -0.0, 1.0e-300]);
    check!(i8, [i8::MIN, -1, 0, 1, 2, i8::MAX]);
    check!(i16, [i16::MIN, -300, 0, 236, 1076, i16::MAX]);
    check!(i32, [i32::MIN, -70_000, 0, 1, 2, i32::MAX]);
    check!(i64, [-(1_i64 << 53), -1, 0, 1, 2, 1_i64 << 53]);
    check!(u8, [0, 1, 2, 3, 254, u8::MAX]);
    check!(u16, [0, 1, 2, 3, 60_000, u16::MAX]);
    check!(u32, [0, 1, 2, 3, 4_000_000_000, u32::MAX]);
    check!(u64, [0, 1, 2, 3, 4, 1_u64 << 53]);

    let path = dir.path("bool.npy");
    write_npy(
        &path,
        &shape,
        &[true, false, true, true, false, false],
        Order::C,
        None,
    );
    let grid = load_grid(&path, None).unwrap();
    assert_eq!(grid.values(), &[1.0, 0.0, 1.0, 1.0, 0.0, 0.0]);
}

#[test]
fn npy_big_endian_round_trips() {
    let dir = TempDir::new("npy-be");
    let path = dir.path("be_f8.npy");
    write_npy(
        &path,
        &[1, 3],
        &[1.5_f64, -2.0, 1e-5],
        Order::C,
        Some(">f8"),
    );
    assert_eq!(load_grid(&path, None).unwrap().values(), &[1.5, -2.0, 1e-5]);
    let path = dir.path("be_i2.npy");
    write_npy(
        &path,
        &[3, 1],
        &[-300_i16, 7, 32_000],
        Order::C,
        Some(">i2"),
    );
    let grid = load_grid(&path, None).unwrap();
    assert_eq!((grid.rows(), grid.cols()), (3, 1));
    assert_eq!(grid.values(), &[-300.0, 7.0, 32_000.0]);
}

#[test]
fn npy_fortran_order_is_read_row_major() {
    let dir = TempDir::new("npy-fortran");
    let path = dir.path("fortran.npy");
    // The 2 x 3 matrix [[1, 2, 3], [4, 5, 6]] stored column by column.
    write_npy(
        &path,
        &[2, 3],
        &[1.0_f32, 4.0, 2.0, 5.0, 3.0, 6.0],
        Order::Fortran,
        None,
    );
    let grid = load_grid(&path, None).unwrap();
    assert_eq!(
        cells(&grid),
        vec![
            vec![Some(1.0), Some(2.0), Some(3.0)],
            vec![Some(4.0), Some(5.0), Some(6.0)]
        ]
    );
}

#[test]
fn npy_hand_written_header_is_read() {
    let dir = TempDir::new("npy-raw");
    let path = dir.path("raw.npy");
    let data: Vec<u8> = [1_i16, -2, 3, -4]
        .iter()
        .flat_map(|v| v.to_le_bytes())
        .collect();
    std::fs::write(&path, raw_npy("<i2", true, "(2, 2)", &data)).unwrap();
    let grid = load_grid(&path, None).unwrap();
    // Fortran order: column 0 is (1, -2), column 1 is (3, -4).
    assert_eq!(grid.values(), &[1.0, 3.0, -2.0, -4.0]);
}

/// Writes `bytes` as `name` in `dir` and checks that loading it is a format error whose message
/// mentions `expected`.
fn format_error_mentions(dir: &TempDir, name: &str, bytes: &[u8], expected: &str) {
    let path = dir.path(name);
    std::fs::write(&path, bytes).unwrap();
    let error = load_error(&path, None);
    assert!(
        matches!(error.kind(), ErrorKind::Format { message, .. } if message.contains(expected)),
        "{error}"
    );
}

/// Found by `cargo xtask fuzz load_npy`: a version-3 header claiming 4 GiB made npyz allocate
/// that much before reading. Headers above 64 KiB are now an error, in `.npy` and in `.npz`.
#[test]
fn oversized_and_deeply_nested_headers_are_errors() {
    let dir = TempDir::new("npy-huge-header");
    let mut bytes = b"\x93NUMPY\x03\x00".to_vec();
    bytes.extend_from_slice(&0xffff_ff76_u32.to_le_bytes());
    bytes.extend_from_slice(&[0xff; 72]);
    bytes.extend_from_slice(b"{'descr': '<f8', 'fortran_order': False, 'shape': (100, 100), }\n");
    format_error_mentions(&dir, "huge-header.npy", &bytes, "4294967158");
    let path = dir.path("huge-header.npz");
    let entries = [NpzEntry {
        name: "grid".to_owned(),
        bytes,
    }];
    for deflated in [true, false] {
        write_npz(&path, &entries, deflated);
        let error = load_error(&path, Some("grid"));
        assert!(matches!(error.kind(), ErrorKind::Format { .. }), "{error}");
    }
    // Found by the same target: brackets nested 120 deep made npyz's header parser backtrack
    // for more than 20 s on a 265-byte file.
    let mut bytes = b"\x93NUMPY\x01\x00".to_vec();
    let header = format!("{}'descr': '<f8', 'shape': (2, 2), }}\n", "{".repeat(120));
    bytes.extend_from_slice(&(header.len() as u16).to_le_bytes());
    bytes.extend_from_slice(header.as_bytes());
    format_error_mentions(&dir, "nested-header.npy", &bytes, "121 deep");
    // Found by the same target in the check itself: a version-1 header shorter than the
    // 12 bytes read ahead (here 0 bytes, in a 17-byte file) overflowed a subtraction.
    let path = dir.path("short-header.npy");
    std::fs::write(
        &path,
        b"\x93NUMPY\x01\x7b\x00\x00\x10\xa6\x83\x55\x25\xe7\x40",
    )
    .unwrap();
    assert!(matches!(
        load_error(&path, None).kind(),
        ErrorKind::Format { .. }
    ));
    // A version-1 header of an ordinary size still loads.
    let path = dir.path("ordinary.npy");
    std::fs::write(&path, raw_npy("<f8", false, "(1, 2)", &[0; 16])).unwrap();
    assert_eq!(load_grid(&path, None).unwrap().values(), &[0.0, 0.0]);
}

// ---------------------------------------------------------------- .npz round trips

#[test]
fn npz_selects_arrays_by_name_deflated_and_stored() {
    let dir = TempDir::new("npz-select");
    for deflated in [true, false] {
        let path = dir.path(&format!("select-{deflated}.npz"));
        let entries = [
            npz_entry("elevation", &[2, 2], &[1_i16, 2, 3, 4]),
            npz_entry("temperature", &[1, 3], &[0.5_f32, 1.5, 2.5]),
            npz_entry("dx", &[], &[0.25_f64]),
        ];
        write_npz(&path, &entries, deflated);
        let elevation = load_grid(&path, Some("elevation")).unwrap();
        assert_eq!(elevation.values(), &[1.0, 2.0, 3.0, 4.0]);
        let temperature = load_grid(&path, Some("temperature")).unwrap();
        assert_eq!((temperature.rows(), temperature.cols()), (1, 3));
        assert_eq!(temperature.values(), &[0.5, 1.5, 2.5]);
    }
}

#[test]
fn npz_without_a_name_picks_the_single_2d_array() {
    let dir = TempDir::new("npz-single");
    let path = dir.path("single.npz");
    let entries = [
        npz_entry("xmin", &[], &[0.0_f64]),
        npz_entry("profile", &[4], &[1.0_f64, 2.0, 3.0, 4.0]),
        npz_entry("grid", &[2, 3], &[6_u8, 5, 4, 3, 2, 1]),
    ];
    write_npz(&path, &entries, true);
    let grid = load_grid(&path, None).unwrap();
    assert_eq!(grid.values(), &[6.0, 5.0, 4.0, 3.0, 2.0, 1.0]);
}

#[test]
fn npz_lat_lon_arrays_georeference_the_grid() {
    let dir = TempDir::new("npz-latlon");
    let path = dir.path("georeferenced.npz");
    // Cell centres 0.5 degrees apart; latitude ascending, so row 0 is the southern row.
    let entries = [
        npz_entry("topo", &[2, 3], &[1.0_f32, 2.0, 3.0, 4.0, 5.0, 6.0]),
        npz_entry("longitude", &[3], &[10.25_f32, 10.75, 11.25]),
        npz_entry("latitude", &[2], &[40.25_f32, 40.75]),
    ];
    write_npz(&path, &entries, true);
    let grid = load_grid(&path, None).unwrap();
    let extent = grid.extent();
    assert_eq!(
        (extent.x_min, extent.x_max, extent.y_min, extent.y_max),
        (10.0, 11.5, 40.0, 41.0)
    );
    assert_eq!(grid.row_order(), RowOrder::BottomToTop);
    // Row 0 (value 1 at its first column) is the southern row.
    assert_eq!(grid.cell_at(10.1, 40.1), Some((0, 0)));
    assert_eq!(grid.value(10.25, 40.25), 1.0);
    assert_eq!(grid.value(11.25, 40.75), 6.0);
}

// ---------------------------------------------------------------- CSV round trips

#[test]
fn csv_variants_load_with_masked_cells() {
    let dir = TempDir::new("csv");
    let expected = vec![
        vec![Some(1.0), None, Some(3.5)],
        vec![Some(-4.0), Some(5e3), None],
        vec![None, Some(8.0), Some(9.0)],
    ];
    let cases = [
        ("plain.csv", "1,,3.5\n-4,5e3,nan\nNA,8,9\n"),
        ("header.csv", "a,b,c\n1,,3.5\n-4,5e3,NaN\nn/a,8,9\n"),
        (
            "quoted-header.csv",
            "\"x 1\",\"x 2\",\"x 3\"\n1,,3.5\n-4,5e3,null\n,8,9\n",
        ),
        ("crlf.csv", "1, ,3.5\r\n-4,5e3,nan\r\n\r\nNA,8,9\r\n"),
        ("bom.csv", "\u{feff}1,,3.5\n-4,5e3,nan\nNA,8,9\n"),
        (
            "comments.csv",
            "# exported grid\n1,,3.5\n# middle\n-4,5e3,nan\nNA,8,9\n",
        ),
        ("semicolon.csv", "1;;3.5\n-4;5e3;nan\nNA;8;9\n"),
        ("tabs.tsv", "1\t\t3.5\n-4\t5e3\tnan\nNA\t8\t9\n"),
        (
            "spaces.txt",
            "# np.savetxt style\n1  nan 3.5\n -4 5e3  nan\nNA 8 9\n",
        ),
    ];
    for (name, text) in cases {
        let path = dir.path(name);
        std::fs::write(&path, text).unwrap();
        let grid = load_grid(&path, None).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert_eq!(cells(&grid), expected, "{name}");
        assert_eq!(grid.n_masked(), 3, "{name}");
    }
}

#[test]
fn csv_round_trip_of_a_written_grid() {
    let dir = TempDir::new("csv-round-trip");
    let path = dir.path("written.csv");
    let rows = 7;
    let cols = 5;
    let values: Vec<f64> = (0..rows * cols)
        .map(|i| {
            if i % 6 == 0 {
                f64::NAN
            } else {
                (i as f64).sin() * 1e3
            }
        })
        .collect();
    let mut text = String::from("c0,c1,c2,c3,c4\n");
    for row in values.chunks(cols) {
        let fields: Vec<String> = row
            .iter()
            .map(|v| {
                if v.is_nan() {
                    String::new()
                } else {
                    format!("{v:?}")
                }
            })
            .collect();
        text.push_str(&fields.join(","));
        text.push('\n');
    }
    std::fs::write(&path, text).unwrap();
    let grid = load_grid(&path, None).unwrap();
    assert_eq!((grid.rows(), grid.cols()), (rows, cols));
    for (index, value) in values.iter().enumerate() {
        assert_eq!(
            grid.get(index / cols, index % cols),
            value.is_finite().then_some(*value)
        );
    }
}

// ---------------------------------------------------------------- errors, one per kind

#[test]
fn missing_file_is_not_found() {
    let dir = TempDir::new("missing");
    for name in [
        "absent.npy",
        "absent.npz",
        "absent.csv",
        "absent.nc",
        "absent.tif",
    ] {
        let path = dir.path(name);
        let error = load_error(&path, None);
        assert!(
            matches!(error.kind(), ErrorKind::NotFound),
            "{name}: {error}"
        );
        assert!(error.to_string().contains("not found"));
    }
}

#[test]
fn unknown_extension_is_reported_with_the_extension() {
    let dir = TempDir::new("extension");
    for (name, expected) in [("grid.tif", "tif"), ("grid", ""), ("grid.json", "json")] {
        let path = dir.path(name);
        std::fs::write(&path, "1,2\n").unwrap();
        let error = load_error(&path, None);
        match error.kind() {
            ErrorKind::UnknownExtension { extension } => assert_eq!(extension, expected),
            other => panic!("{name}: {other:?}"),
        }
    }
}

#[test]
fn formats_come_from_the_extension() {
    let cases = [
        ("a.npy", Some(GridFormat::Npy)),
        ("a.NPZ", Some(GridFormat::Npz)),
        ("a.csv", Some(GridFormat::Csv)),
        ("a.tsv", Some(GridFormat::Csv)),
        ("a.txt", Some(GridFormat::Csv)),
        ("a.nc", Some(GridFormat::Netcdf)),
        ("a.nc4", Some(GridFormat::Netcdf)),
        ("a.netcdf", Some(GridFormat::Netcdf)),
        ("a.npy.gz", None),
        ("npy", None),
    ];
    for (name, expected) in cases {
        let found = GridFormat::from_path(Path::new(name));
        match (found, expected) {
            (Ok(format), Some(expected)) => assert_eq!(format, expected, "{name}"),
            (Err(error), None) => {
                assert_eq!(error.path(), Some(Path::new(name)));
                assert!(matches!(error.kind(), ErrorKind::UnknownExtension { .. }));
            }
            (found, expected) => panic!("{name}: {found:?}, expected {expected:?}"),
        }
    }
}

/// Without the feature `netcdf` a NetCDF file is a format error that says why (the file itself
/// is fine: it loads with the feature, in `tests/suite/netcdf.rs`).
#[cfg(not(feature = "netcdf"))]
#[test]
fn without_the_netcdf_feature_a_netcdf_file_is_an_error_that_says_so() {
    let path = support::fixture("curvilinear.nc");
    let error = load_error(&path, None);
    assert!(
        matches!(
            error.kind(),
            ErrorKind::Format { format: "NetCDF", message }
                if message.contains("feature `netcdf` is off")
        ),
        "{error}"
    );
}

#[test]
fn a_directory_is_an_io_error() {
    let dir = TempDir::new("directory");
    let path = dir.path("folder.npy");
    std::fs::create_dir(&path).unwrap();
    let error = load_error(&path, None);
    assert!(matches!(error.kind(), ErrorKind::Io { .. }), "{error}");
}

#[test]
fn corrupt_files_are_format_errors() {
    let dir = TempDir::new("corrupt");
    let good_header_short_data = raw_npy("<f8", false, "(4, 4)", &[0_u8; 24]);
    let cases: [(&str, Vec<u8>); 6] = [
        ("garbage.npy", b"this is not numpy".to_vec()),
        ("empty-file.npy", Vec::new()),
        ("truncated.npy", good_header_short_data),
        ("not-a-zip.npz", b"PK but not really a zip archive".to_vec()),
        ("binary.csv", vec![0xff, 0xfe, 0x00, 0x31]),
        (
            "bad-header.npy",
            raw_npy("<f8", false, "(2, 'x')", &[0_u8; 32]),
        ),
    ];
    for (name, bytes) in cases {
        let path = dir.path(name);
        std::fs::write(&path, bytes).unwrap();
        let error = load_error(&path, None);
        assert!(
            matches!(error.kind(), ErrorKind::Format { .. }),
            "{name}: {error:?}"
        );
    }
    // A zip holding an entry that is not an array.
    let path = dir.path("bad-entry.npz");
    write_npz(
        &path,
        &[NpzEntry {
            name: "grid".to_owned(),
            bytes: b"not numpy".to_vec(),
        }],
        true,
    );
    let error = load_error(&path, Some("grid"));
    assert!(
        matches!(error.kind(), ErrorKind::Format { .. }),
        "{error:?}"
    );
}

#[test]
fn an_array_name_for_a_single_grid_format_is_rejected() {
    let dir = TempDir::new("unexpected-name");
    let npy = dir.path("grid.npy");
    write_npy(&npy, &[1, 2], &[1.0_f64, 2.0], Order::C, None);
    let csv = dir.path("grid.csv");
    std::fs::write(&csv, "1,2\n").unwrap();
    for path in [npy, csv] {
        let error = load_error(&path, Some("topo"));
        match error.kind() {
            ErrorKind::UnexpectedArrayName { name, .. } => assert_eq!(name, "topo"),
            other => panic!("{other:?}"),
        }
    }
}

#[test]
fn unknown_array_name_lists_the_available_arrays() {
    let dir = TempDir::new("unknown-array");
    let path = dir.path("arrays.npz");
    let entries = [
        npz_entry("topo", &[1, 2], &[1.0_f64, 2.0]),
        npz_entry("latitude", &[1], &[48.0_f64]),
    ];
    write_npz(&path, &entries, true);
    let error = load_error(&path, Some("elevation"));
    match error.kind() {
        ErrorKind::UnknownArray { name, available } => {
            assert_eq!(name, "elevation");
            assert_eq!(available, &["topo".to_owned(), "latitude".to_owned()]);
        }
        other => panic!("{other:?}"),
    }
    let message = error.to_string();
    assert!(message.contains("\"elevation\"") && message.contains("topo, latitude"));
}

#[test]
fn several_2d_arrays_without_a_name_is_ambiguous() {
    let dir = TempDir::new("ambiguous");
    let path = dir.path("two.npz");
    let entries = [
        npz_entry("a", &[2, 2], &[1.0_f64, 2.0, 3.0, 4.0]),
        npz_entry("line", &[2], &[1.0_f64, 2.0]),
        npz_entry("b", &[1, 2], &[1.0_f32, 2.0]),
    ];
    write_npz(&path, &entries, false);
    let error = load_error(&path, None);
    match error.kind() {
        ErrorKind::AmbiguousArray { candidates } => {
            assert_eq!(candidates, &["a".to_owned(), "b".to_owned()]);
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn no_2d_array_without_a_name_lists_what_there_is() {
    let dir = TempDir::new("no-grid");
    let path = dir.path("lines.npz");
    let entries = [
        npz_entry("x", &[3], &[1.0_f64, 2.0, 3.0]),
        npz_entry("cube", &[1, 1, 2], &[1.0_f64, 2.0]),
    ];
    write_npz(&path, &entries, true);
    let error = load_error(&path, None);
    match error.kind() {
        ErrorKind::NoGridArray { available } => {
            assert_eq!(available, &["x".to_owned(), "cube".to_owned()]);
        }
        other => panic!("{other:?}"),
    }
    let empty = dir.path("empty.npz");
    write_npz(&empty, &[], true);
    assert!(matches!(
        load_error(&empty, None).kind(),
        ErrorKind::NoGridArray { available } if available.is_empty()
    ));
}

#[test]
fn arrays_that_are_not_2d_are_rank_errors_with_their_shape() {
    let dir = TempDir::new("rank");
    let cases: [(&str, Vec<u64>); 4] = [
        ("line.npy", vec![6]),
        ("cube.npy", vec![1, 2, 3]),
        ("deep.npy", vec![2, 1, 1, 3]),
        ("scalar.npy", vec![]),
    ];
    for (name, shape) in cases {
        let path = dir.path(name);
        let len = shape.iter().product::<u64>() as usize;
        write_npy(&path, &shape, &vec![1.0_f64; len], Order::C, None);
        let error = load_error(&path, None);
        match error.kind() {
            ErrorKind::Rank { shape: found, .. } => {
                let expected: Vec<usize> = shape.iter().map(|&n| n as usize).collect();
                assert_eq!(found, &expected, "{name}");
            }
            other => panic!("{name}: {other:?}"),
        }
        assert!(error.to_string().contains("must be 2-D"));
    }
    let path = dir.path("cube.npz");
    write_npz(&path, &[npz_entry("cube", &[2, 2, 2], &[0_i16; 8])], true);
    assert!(matches!(
        load_error(&path, Some("cube")).kind(),
        ErrorKind::Rank { shape, .. } if shape == &[2, 2, 2]
    ));
}

#[test]
fn unsupported_element_types_are_named() {
    let dir = TempDir::new("dtype");
    let cases = [
        ("complex.npy", "<c16", 16),
        ("half.npy", "<f2", 2),
        ("text.npy", "<U3", 12),
        ("dates.npy", "<M8[s]", 8),
    ];
    for (name, descr, size) in cases {
        let path = dir.path(name);
        std::fs::write(
            &path,
            raw_npy(descr, false, "(1, 2)", &vec![0_u8; 2 * size]),
        )
        .unwrap();
        let error = load_error(&path, None);
        match error.kind() {
            ErrorKind::UnsupportedDtype { dtype, .. } => assert_eq!(dtype, descr, "{name}"),
            other => panic!("{name}: {other:?}"),
        }
    }
}

#[test]
fn empty_grids_are_rejected() {
    let dir = TempDir::new("empty");
    let path = dir.path("no-rows.npy");
    write_npy::<f64>(&path, &[0, 3], &[], Order::C, None);
    assert!(matches!(
        load_error(&path, None).kind(),
        ErrorKind::EmptyGrid { rows: 0, cols: 3 }
    ));
    for (name, text) in [
        ("header-only.csv", "a,b,c\n"),
        ("blank.csv", "\n\n"),
        ("comments.csv", "# nothing\n"),
    ] {
        let path = dir.path(name);
        std::fs::write(&path, text).unwrap();
        assert!(
            matches!(
                load_error(&path, None).kind(),
                ErrorKind::EmptyGrid { rows: 0, .. }
            ),
            "{name}"
        );
    }
}

#[test]
fn all_masked_grids_are_rejected() {
    let dir = TempDir::new("all-masked");
    let path = dir.path("nan.npy");
    write_npy(&path, &[2, 2], &[f64::NAN; 4], Order::C, None);
    assert!(matches!(
        load_error(&path, None).kind(),
        ErrorKind::AllMasked { rows: 2, cols: 2 }
    ));
    let path = dir.path("empty-cells.csv");
    std::fs::write(&path, ",\nnan,NA\n").unwrap();
    assert!(matches!(
        load_error(&path, None).kind(),
        ErrorKind::AllMasked { rows: 2, cols: 2 }
    ));
}

#[test]
fn bad_coordinates_are_rejected() {
    let dir = TempDir::new("coordinates");
    let grid = || npz_entry("topo", &[2, 3], &[1.0_f32; 6]);
    let path = dir.path("nan-lat.npz");
    write_npz(
        &path,
        &[
            grid(),
            npz_entry("lon", &[3], &[0.0_f64, 1.0, 2.0]),
            npz_entry("lat", &[2], &[f64::NAN, 1.0]),
        ],
        true,
    );
    match load_error(&path, None).kind() {
        ErrorKind::NonFiniteCoordinates { name, index, value } => {
            assert_eq!((name.as_str(), *index), ("lat", 0));
            assert!(value.is_nan());
        }
        other => panic!("{other:?}"),
    }
    let path = dir.path("inf-lon.npz");
    write_npz(
        &path,
        &[
            grid(),
            npz_entry("longitude", &[3], &[0.0_f64, f64::INFINITY, 2.0]),
            npz_entry("latitude", &[2], &[0.0_f64, 1.0]),
        ],
        true,
    );
    assert!(matches!(
        load_error(&path, None).kind(),
        ErrorKind::NonFiniteCoordinates { index: 1, value, .. } if *value == f64::INFINITY
    ));
    let path = dir.path("backwards-lon.npz");
    write_npz(
        &path,
        &[
            grid(),
            npz_entry("lon", &[3], &[2.0_f64, 1.0, 0.0]),
            npz_entry("lat", &[2], &[0.0_f64, 1.0]),
        ],
        true,
    );
    assert!(matches!(
        load_error(&path, None).kind(),
        ErrorKind::NonMonotonicCoordinates {
            index: 1,
            expected: "increasing",
            ..
        }
    ));
    let path = dir.path("zigzag-lat.npz");
    write_npz(
        &path,
        &[
            npz_entry("topo", &[3, 2], &[1.0_f32; 6]),
            npz_entry("lon", &[2], &[0.0_f64, 1.0]),
            npz_entry("lat", &[3], &[0.0_f64, 1.0, 0.5]),
        ],
        true,
    );
    assert!(matches!(
        load_error(&path, None).kind(),
        ErrorKind::NonMonotonicCoordinates {
            index: 2,
            expected: "monotonic",
            ..
        }
    ));
}

#[test]
fn csv_problems_name_the_line_and_column() {
    let dir = TempDir::new("csv-errors");
    let path = dir.path("word.csv");
    std::fs::write(&path, "x,y\n1,2\n3,four\n").unwrap();
    match load_error(&path, None).kind() {
        ErrorKind::InvalidNumber { line, column, text } => {
            assert_eq!((*line, *column, text.as_str()), (3, 2, "four"));
        }
        other => panic!("{other:?}"),
    }
    let path = dir.path("ragged.csv");
    std::fs::write(&path, "1,2,3\n4,5,6\n7,8\n").unwrap();
    assert!(matches!(
        load_error(&path, None).kind(),
        ErrorKind::RaggedRow {
            line: 3,
            expected: 3,
            found: 2
        }
    ));
    let path = dir.path("ragged.txt");
    std::fs::write(&path, "1 2 3\n\n4 5 6 7\n").unwrap();
    assert!(matches!(
        load_error(&path, None).kind(),
        ErrorKind::RaggedRow {
            line: 3,
            expected: 3,
            found: 4
        }
    ));
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]

    /// No byte sequence makes a loader panic; a successful load upholds the grid invariants.
    #[test]
    fn arbitrary_bytes_never_panic(
        bytes in proptest::collection::vec(any::<u8>(), 0..300),
        extension in prop::sample::select(vec!["npy", "npz", "csv", "nc"]),
        numpy_magic in any::<bool>(),
    ) {
        let dir = TempDir::new("fuzz");
        let path = dir.path(&format!("fuzz.{extension}"));
        let mut contents = if numpy_magic { b"\x93NUMPY\x01\x00".to_vec() } else { Vec::new() };
        contents.extend_from_slice(&bytes);
        std::fs::write(&path, &contents).unwrap();
        match load_grid(&path, None) {
            Ok(grid) => {
                prop_assert!(grid.rows() > 0 && grid.cols() > 0);
                prop_assert!(grid.n_observable() > 0);
            }
            Err(error) => prop_assert_eq!(error.path(), Some(path.as_path())),
        }
    }

    /// Any finite f32 grid survives the `.npy` round trip exactly, in either storage order.
    #[test]
    fn npy_round_trip_of_random_grids(
        rows in 1_usize..7,
        cols in 1_usize..7,
        seed_values in proptest::collection::vec(-1e6_f32..1e6, 36),
        fortran in any::<bool>(),
    ) {
        let dir = TempDir::new("npy-prop");
        let path = dir.path("grid.npy");
        let row_major: Vec<f32> = seed_values[..rows * cols].to_vec();
        let (stored, order) = if fortran {
            let mut column_major = Vec::with_capacity(rows * cols);
            for col in 0..cols {
                for row in 0..rows {
                    column_major.push(row_major[row * cols + col]);
                }
            }
            (column_major, Order::Fortran)
        } else {
            (row_major.clone(), Order::C)
        };
        write_npy(&path, &[rows as u64, cols as u64], &stored, order, None);
        let grid = load_grid(&path, None).unwrap();
        let expected: Vec<f64> = row_major.iter().map(|&v| f64::from(v)).collect();
        prop_assert_eq!(grid.values(), &expected[..]);
    }
}
