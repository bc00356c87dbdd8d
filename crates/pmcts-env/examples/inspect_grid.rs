//! Loads a grid file and prints its shape, extent, value range and mask: a quick data check.
//!
//! ```text
//! cargo run -p pmcts-env --example inspect_grid -- FILE [ARRAY] [--downsample N]
//! cargo run -p pmcts-env --features netcdf --example inspect_grid -- cdom.nc cdom
//! ```

use std::path::PathBuf;
use std::process::ExitCode;

use pmcts_env::{GridField, load_grid};

const USAGE: &str = "usage: inspect_grid FILE [ARRAY] [--downsample N]\n\
    FILE: .npy, .npz, .csv/.tsv/.txt or .nc; ARRAY: the array (npz) or variable (NetCDF)";

struct Args {
    path: PathBuf,
    array: Option<String>,
    block: Option<usize>,
}

fn parse_args() -> Result<Args, String> {
    let mut positional = Vec::new();
    let mut block = None;
    let mut args = std::env::args().skip(1);
    while let Some(arg) = args.next() {
        match arg.as_str() {
            "-h" | "--help" => return Err(USAGE.to_owned()),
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
    let array = positional.next();
    if let Some(extra) = positional.next() {
        return Err(format!("unexpected argument {extra:?}\n{USAGE}"));
    }
    Ok(Args { path, array, block })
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
    let grid = match load_grid(&args.path, args.array.as_deref()) {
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
