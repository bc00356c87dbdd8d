//! Every real grid in the shared data folder loads with the right shape and values.
//!
//! Expected numbers were computed with NumPy 2.4 from the same files, e.g.
//! `python3 -c "import numpy as np; a = np.load('helens.npy'); print(repr(a[0, 0]), a.mean())"`;
//! the command for each group is quoted next to it. The two NetCDF files are tested in
//! `tests/suite/netcdf.rs`.

use std::path::Path;

use crate::support::shared_data;
use approx::assert_relative_eq;
use pmcts_env::{Field, Georeferencing, GridField, RowOrder, load_grid};

fn load(dir: &Path, name: &str, array: Option<&str>) -> GridField {
    load_grid(&dir.join(name), array).unwrap_or_else(|error| panic!("{error}"))
}

#[test]
fn topobathy_npz_topo_is_91_by_120_float32_with_lat_lon_extent() {
    let Some(dir) = shared_data() else { return };
    // np.load('topobathy.npz')['topo']: shape (91, 120) float32;
    // a[0,0] = -1405, a[45,60] = 299, a[90,119] = 1015, a[10,100] = -1,
    // a.astype(float64).mean() = 273.64734432234434, min -1437, max 2205.
    for array in [Some("topo"), None] {
        let grid = load(&dir, "topobathy.npz", array);
        assert_eq!((grid.rows(), grid.cols()), (91, 120));
        assert_eq!(grid.n_masked(), 0);
        assert_eq!(grid.get(0, 0), Some(-1405.0));
        assert_eq!(grid.get(45, 60), Some(299.0));
        assert_eq!(grid.get(90, 119), Some(1015.0));
        assert_eq!(grid.get(10, 100), Some(-1.0));
        assert_relative_eq!(grid.mean(), 273.64734432234434, max_relative = 1e-12);
        assert_eq!(grid.value_range(), (-1437.0, 2205.0));
        // longitude 234.0167..237.9834 and latitude 48.0164..49.9842 (ascending) are cell
        // centres; half a step beyond them (NumPy, float64 of the float32 arrays):
        // x 234.00002628614922..238.00006526658515, y 48.00543657938639..49.99511273701986.
        let extent = grid.extent();
        assert_relative_eq!(extent.x_min, 234.00002628614922, max_relative = 1e-12);
        assert_relative_eq!(extent.x_max, 238.00006526658515, max_relative = 1e-12);
        assert_relative_eq!(extent.y_min, 48.00543657938639, max_relative = 1e-12);
        assert_relative_eq!(extent.y_max, 49.99511273701986, max_relative = 1e-12);
        assert_eq!(grid.row_order(), RowOrder::BottomToTop);
        assert_eq!(
            grid.georeferencing(),
            &Georeferencing::Coordinates {
                x: "longitude".to_owned(),
                y: "latitude".to_owned()
            }
        );
        // Row 0 is the southern row: the south-west corner holds a[0, 0].
        assert_eq!(grid.value(234.01, 48.01), -1405.0);
    }
    // The coordinate arrays themselves are 1-D.
    let error = load_grid(&dir.join("topobathy.npz"), Some("latitude")).unwrap_err();
    assert!(error.to_string().contains("(91,)") || error.to_string().contains("[91]"));
}

#[test]
fn jacksboro_elevation_is_344_by_403_int16() {
    let Some(dir) = shared_data() else { return };
    // np.load('jacksboro_fault_dem.npz')['elevation']: shape (344, 403) int16;
    // a[0,0] = 483, a[100,200] = 522, a[343,402] = 272, a[171,0] = 689,
    // a.astype(float64).mean() = 531.0311688499048, min 236, max 1076,
    // a[100:150, 200:260].mean() = 502.71.
    for array in [Some("elevation"), None] {
        let grid = load(&dir, "jacksboro_fault_dem.npz", array);
        assert_eq!((grid.rows(), grid.cols()), (344, 403));
        assert_eq!(grid.get(0, 0), Some(483.0));
        assert_eq!(grid.get(100, 200), Some(522.0));
        assert_eq!(grid.get(343, 402), Some(272.0));
        assert_eq!(grid.get(171, 0), Some(689.0));
        assert_relative_eq!(grid.mean(), 531.0311688499048, max_relative = 1e-12);
        assert_eq!(grid.value_range(), (236.0, 1076.0));
        let window = grid.crop(100..150, 200..260).unwrap();
        assert_relative_eq!(window.mean(), 502.71, max_relative = 1e-12);
    }
}

#[test]
fn npy_previews_load_with_numpy_values() {
    let Some(dir) = shared_data() else { return };
    // For each file: a = np.load(f); r, c = a.shape;
    // (a[0,0], a[r//2, c//3], a[r-1, c-1], a.mean(), a.min(), a.max()).
    let cases: [(&str, usize, [f64; 6]); 3] = [
        (
            "helens.npy",
            100,
            [
                3438.3001916806247,
                6859.972698141842,
                2834.876002739006,
                4747.050787324631,
                2739.853325470962,
                8246.70956373062,
            ],
        ),
        (
            "srtm_N17E073.npy",
            360,
            [
                1.9999999999999996,
                28.77285841475543,
                104.12683218803517,
                66.09226273071083,
                1.8927827743131558,
                254.9299873207624,
            ],
        ),
        (
            "srtm_N45W123.npy",
            360,
            [
                55.63608443504448,
                5.186101313385439,
                159.3996779291408,
                56.02817647028723,
                3.945051587358665,
                254.07637942031397,
            ],
        ),
    ];
    for (name, side, [first, middle, last, mean, min, max]) in cases {
        let grid = load(&dir, name, None);
        assert_eq!((grid.rows(), grid.cols()), (side, side), "{name}");
        assert_eq!(grid.n_masked(), 0, "{name}");
        assert_eq!(grid.georeferencing(), &Georeferencing::Index, "{name}");
        assert_eq!(grid.get(0, 0), Some(first), "{name}");
        assert_eq!(grid.get(side / 2, side / 3), Some(middle), "{name}");
        assert_eq!(grid.get(side - 1, side - 1), Some(last), "{name}");
        assert_relative_eq!(grid.mean(), mean, max_relative = 1e-12);
        assert_eq!(grid.value_range(), (min, max), "{name}");
    }
}

#[test]
fn down_sampling_real_grids_matches_numpy_block_means() {
    let Some(dir) = shared_data() else { return };
    // helens: a[30:40, 70:80].mean() = 6320.9469490193715 (block (3, 7) of 10 x 10 blocks).
    let helens = load(&dir, "helens.npy", None).downsample(10, 10).unwrap();
    assert_eq!((helens.rows(), helens.cols()), (10, 10));
    assert_relative_eq!(
        helens.get(3, 7).unwrap(),
        6320.9469490193715,
        max_relative = 1e-12
    );
    // srtm_N45W123: the paper's 300 x 300 -> 30 x 30 on a[:300, :300];
    // m = a[:300, :300].reshape(30, 10, 30, 10).mean(axis=(1, 3)):
    // m[12, 25] = 63.70243027193416, m.mean() = 36.26137573783549.
    let srtm = load(&dir, "srtm_N45W123.npy", None);
    let paper_sized = srtm
        .crop(0..300, 0..300)
        .unwrap()
        .downsample(10, 10)
        .unwrap();
    assert_eq!((paper_sized.rows(), paper_sized.cols()), (30, 30));
    assert_relative_eq!(
        paper_sized.get(12, 25).unwrap(),
        63.70243027193416,
        max_relative = 1e-12
    );
    assert_relative_eq!(paper_sized.mean(), 36.26137573783549, max_relative = 1e-12);
    // topo 91 x 120 in 10 x 10 blocks: 9 x 12, trailing row dropped;
    // t[80:90, 110:120].mean() = 1281.96.
    let topo = load(&dir, "topobathy.npz", Some("topo"))
        .downsample(10, 10)
        .unwrap();
    assert_eq!((topo.rows(), topo.cols()), (9, 12));
    assert_relative_eq!(topo.get(8, 11).unwrap(), 1281.96, max_relative = 1e-12);
}
