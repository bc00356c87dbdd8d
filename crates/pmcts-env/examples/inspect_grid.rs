//! Loads a grid file and prints its shape, extent, value range and mask: a quick data check.
//!
//! ```text
//! cargo run -p pmcts-env --example inspect_grid -- FILE [ARRAY] [--select DIM=K]... [--downsample N]
//! cargo run -p pmcts-env --example inspect_grid -- ../shared/data/ostia_sst_monthly.nc --select time=3
//! ```

use std::path::PathBuf;
use std::process::ExitCode;

use pmcts_env::{Georeferencing, GridField, LoadOptions, load_grid_with, parse_selection};

const USAGE: &str = "usage: inspect_grid FILE [ARRAY] [--select DIM=K]... [--downsample N]\n\
    FILE: .npy, .npz, .csv/.tsv/.txt or .nc; ARRAY: the array (npz) or variable (NetCDF);\n\
    --select DIM=K: index K of the leading dimension DIM of a NetCDF variable (e.g. time=0)";

struct Args {
    path: PathBuf,
    options: LoadOptions,
    block: Option<usize>,
}

fn parse_args() -> Result<Args, String> {
    let mut positional = Vec::new();
    let mut block = None;
    let mut options = LoadOptions::new();
    let mut args = std::env::args().skip(1);
    while let Some(arg) = args.next() {
        match arg.as_str() {
            "-h" | "--help" => return Err(USAGE.to_owned()),
            "--select" => {
                let value = args.next().ok_or("--select needs DIM=K")?;
                let (dimension, index) =
                    parse_selection(&value).map_err(|error| format!("--select: {error}"))?;
                options = options.select(dimension, index);
            }
            "--downsample" => {
                let value = args.next().ok_or("--downsample needs a block size")?;
                let n = value
                    .parse::<usize>()
                    .map_err(|_| format!("--downsample: {value:?} is not a whole number"))?;
                block = Some(n);
            }
            _ => positional.push(arg),
        }
    }
    let mut positional = positional.into_iter();
    let path = positional.next().ok_or(USAGE)?.into();
    if let Some(array) = positional.next() {
        options = options.array(array);
    }
    if let Some(extra) = positional.next() {
        return Err(format!("unexpected argument {extra:?}\n{USAGE}"));
    }
    Ok(Args {
        path,
        options,
        block,
    })
}

fn describe(grid: &GridField) {
    let extent = grid.extent();
    let (min, max) = grid.value_range();
    let cells = grid.rows() * grid.cols();
    println!("shape     {} rows x {} cols", grid.rows(), grid.cols());
    println!(
        "extent    x {} .. {}, y {} .. {} ({:?})",
        extent.x_min,
        extent.x_max,
        extent.y_min,
        extent.y_max,
        grid.row_order()
    );
    match grid.georeferencing() {
        Georeferencing::Coordinates { x, y } => println!("georef    coordinates x = {x}, y = {y}"),
        Georeferencing::Curvilinear { lat, lon } => {
            println!("georef    curvilinear (index grid), lat = {lat}, lon = {lon}");
        }
        _ => println!("georef    none (index grid)"),
    }
    println!("range     {min} .. {max}, mean {}", grid.mean());
    println!(
        "masked    {} of {cells} cells ({:.1}%)",
        grid.n_masked(),
        100.0 * grid.n_masked() as f64 / cells as f64
    );
}

fn main() -> ExitCode {
    let args = match parse_args() {
        Ok(args) => args,
        Err(message) => {
            eprintln!("{message}");
            return ExitCode::from(2);
        }
    };
    let grid = match load_grid_with(&args.path, &args.options) {
        Ok(grid) => grid,
        Err(error) => {
            eprintln!("error: {error}");
            return ExitCode::FAILURE;
        }
    };
    println!("file      {}", args.path.display());
    describe(&grid);
    if let Some(block) = args.block {
        match grid.downsample(block, block) {
            Ok(coarse) => {
                println!("-- down-sampled in {block} x {block} blocks");
                describe(&coarse);
            }
            Err(error) => {
                eprintln!("error: {error}");
                return ExitCode::FAILURE;
            }
        }
    }
    ExitCode::SUCCESS
}
