//! Coastal worlds: random crops of real ocean fields with land, to test and measure how
//! planners behave near coasts.
//!
//! [`coastal_crops`] draws crops of the NEMO (`nemo_sst_2015_01.nc`, 30 x 30 cells of its
//! 330 x 360 grid) and OSTIA (`ostia_sst_monthly.nc`, 18 x 18 cells of one month of its
//! 18 x 432 grid) sea-surface temperature fields whose land fraction lies in a given range,
//! each stretched over the paper's 10 km x 10 km world like `experiments/ocean.toml`.
//! [`start_on_water`] draws a start pose on water, and [`off_water`] counts the points of a
//! driven path that are not. The property test `coast.rs` and the example `coastal_crops`
//! (the measurement behind docs/experiments.md's coastal table) use them.

use std::collections::BTreeMap;
use std::collections::btree_map::Entry;
use std::ops::RangeInclusive;
use std::path::Path;

use pmcts_sim::World;
use pmcts_sim::config::{ParetoChooser, PlannerConfig, WorldConfig};
use rand_chacha::ChaCha8Rng;
use rand_core::{RngCore, SeedableRng};

use crate::ExperimentError;

/// One coastal crop and its world configuration.
#[derive(Clone, Debug)]
pub struct CoastalCrop {
    /// A short name: file, month (OSTIA) and first row and column, e.g. `ostia[t=12] 0,301`.
    pub name: String,
    /// Fraction of the crop's cells that are land.
    pub land_fraction: f64,
    /// The world of the crop (10 km x 10 km, 30 x 30 planning grid, the crop's own cells as
    /// estimation grid, normalised to `[0, 1]`).
    pub world: WorldConfig,
}

/// The two ocean fields: file, variable, crop size, and the months to draw from.
const SOURCES: [(&str, &str, usize, Option<usize>); 2] = [
    ("nemo_sst_2015_01.nc", "tos", 30, None),
    ("ostia_sst_monthly.nc", "surface_temperature", 18, Some(54)),
];

/// A whole field at its own resolution: the truth per cell (NaN = land), rows and columns.
struct WholeField {
    truth: Vec<f64>,
    rows: usize,
    cols: usize,
}

fn uniform_below(rng: &mut ChaCha8Rng, n: usize) -> usize {
    // `n` is small: the modulo bias is below 1e-15.
    (rng.next_u64() % n.max(1) as u64) as usize
}

fn world_toml(
    path: &Path,
    variable: &str,
    month: Option<usize>,
    crop: Option<(usize, usize, usize)>,
) -> String {
    let mut text =
        String::from("width = 10000.0\nheight = 10000.0\nplanning_rows = 30\nplanning_cols = 30\n");
    match crop {
        Some((_, _, size)) => {
            text.push_str(&format!(
                "estimation_grid = {{ rows = {size}, cols = {size} }}\n"
            ));
        }
        None => text.push_str("estimation_grid = \"native\"\n"),
    }
    text.push_str(&format!(
        "[field]\nkind = \"grid\"\npath = {:?}\narray = \"{variable}\"\nnormalise = true\n",
        path.display().to_string()
    ));
    if let Some(month) = month {
        text.push_str(&format!("select = {{ time = {month} }}\n"));
    }
    if let Some((row, col, size)) = crop {
        text.push_str(&format!(
            "crop = {{ row = {row}, col = {col}, rows = {size}, cols = {size} }}\n"
        ));
    }
    text
}

fn parse_world(text: &str) -> Result<WorldConfig, ExperimentError> {
    toml::from_str(text).map_err(|error| ExperimentError::ConfigSyntax {
        origin: "coastal crop".to_owned(),
        message: error.to_string(),
    })
}

/// `count` crops, alternately of NEMO and OSTIA, whose land fraction lies in `land`, drawn
/// from `seed` (ChaCha8). `data` is the folder holding the two files (`../shared/data`).
///
/// # Errors
/// [`SimError::LoadGrid`](pmcts_sim::SimError::LoadGrid) (as [`ExperimentError::Sim`]) when a
/// file cannot be read; [`SimError::InvalidConfig`](pmcts_sim::SimError::InvalidConfig) (key
/// `land`, likewise) when 10,000 draws find no crop in the range.
pub fn coastal_crops(
    data: &Path,
    count: usize,
    seed: u64,
    land: RangeInclusive<f64>,
) -> Result<Vec<CoastalCrop>, ExperimentError> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    // The whole field of each (file, month), at its own resolution.
    let mut fields: BTreeMap<(usize, Option<usize>), WholeField> = BTreeMap::new();
    let mut crops = Vec::with_capacity(count);
    for index in 0..count {
        let source = index % SOURCES.len();
        let (file, variable, size, months) = SOURCES[source];
        let path = data.join(file);
        let mut found = None;
        for _ in 0..10_000 {
            let month = months.map(|n| uniform_below(&mut rng, n));
            let key = (source, month);
            let field = match fields.entry(key) {
                Entry::Occupied(entry) => entry.into_mut(),
                Entry::Vacant(entry) => {
                    let config = parse_world(&world_toml(&path, variable, month, None))?;
                    let world = World::build(&config.validate()?, 0)?;
                    let grid = world.grid();
                    entry.insert(WholeField {
                        truth: world.ground_truth().to_vec(),
                        rows: grid.rows,
                        cols: grid.cols,
                    })
                }
            };
            let (truth, rows, cols) = (&field.truth, field.rows, field.cols);
            let row = uniform_below(&mut rng, rows - size + 1);
            let col = uniform_below(&mut rng, cols - size + 1);
            let masked = (row..row + size)
                .flat_map(|r| (col..col + size).map(move |c| r * cols + c))
                .filter(|&cell| !truth[cell].is_finite())
                .count();
            let fraction = masked as f64 / (size * size) as f64;
            if land.contains(&fraction) {
                found = Some((month, row, col, fraction));
                break;
            }
        }
        let Some((month, row, col, fraction)) = found else {
            return Err(ExperimentError::config(
                "land",
                format!("no crop of {file} has a land fraction in {land:?}"),
            ));
        };
        let stem = file.split('_').next().unwrap_or(file);
        let name = match month {
            Some(month) => format!("{stem}[t={month}] {row},{col}"),
            None => format!("{stem} {row},{col}"),
        };
        crops.push(CoastalCrop {
            name,
            land_fraction: fraction,
            world: parse_world(&world_toml(&path, variable, month, Some((row, col, size))))?,
        });
    }
    Ok(crops)
}

/// The planners of a masked world's measurements: Information, UCB and Pareto MCTS (the most
/// informative Pareto-optimal action for the first `informative_first` samples, as in
/// `experiments/ocean.toml`), and the lawnmower (lanes 1 km apart).
pub fn coastal_planners(informative_first: usize) -> [PlannerConfig; 4] {
    [
        PlannerConfig::InformationMcts { name: None },
        PlannerConfig::UcbMcts {
            name: None,
            delta: 0.1,
            beta_scale: 1.0,
        },
        PlannerConfig::ParetoMcts {
            name: None,
            chooser: ParetoChooser::MostInformativeFirst(informative_first),
        },
        PlannerConfig::Lawnmower {
            name: None,
            spacing: 1_000.0,
        },
    ]
}

/// A start `(x, y, heading)` drawn uniformly over the world's water (heading uniform too).
pub fn start_on_water(world: &World, rng: &mut ChaCha8Rng) -> (f64, f64, f64) {
    let grid = world.grid();
    let mut unit = || (rng.next_u64() >> 11) as f64 / (1u64 << 53) as f64;
    loop {
        let x = grid.x_min + unit() * (grid.x_max - grid.x_min);
        let y = grid.y_min + unit() * (grid.y_max - grid.y_min);
        let theta = (unit() * 2.0 - 1.0) * std::f64::consts::PI;
        if world.is_observable(x, y) {
            return (x, y, theta);
        }
    }
}

/// How many of `points` are not on the world's water (land, no data, or outside it).
pub fn off_water(world: &World, points: impl IntoIterator<Item = (f64, f64)>) -> usize {
    points
        .into_iter()
        .filter(|&(x, y)| !world.is_observable(x, y))
        .count()
}
