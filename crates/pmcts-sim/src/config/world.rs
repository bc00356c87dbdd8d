//! The world's configuration: its extent, its two grids and the field the robot measures.

use std::collections::BTreeMap;
use std::path::PathBuf;

use serde::{Deserialize, Serialize};

use super::{at_least, non_negative, positive, range};
use crate::SimError;

// ---------------------------------------------------------------------------------------------
// World
// ---------------------------------------------------------------------------------------------

/// The world: its extent, the two grids, and the field the robot measures.
///
/// Two grids cover the world's extent. The **planning grid** is where the planner scores
/// variance reduction: the mission keeps the GP's full covariance over it (`8 m^2` bytes for `m`
/// cells), so it stays small. The **estimation grid** is where the map and every metric are
/// computed (the posterior mean at each cell against the ground truth); it may be as large as
/// the field itself, since only the mean is evaluated there, at the metric points of the mission
/// ([`MissionConfig::metrics_every`](super::MissionConfig::metrics_every)).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct WorldConfig {
    /// Extent along x (metres); the world is `[0, width] x [0, height]`. Paper: 10 km.
    pub width: f64,
    /// Extent along y (metres). Paper: 10 km.
    pub height: f64,
    /// Rows (along y) of the planning grid. 30 is the paper's grid for its real-data run
    /// (Section V-B); for the synthetic world the paper gives none, and using the same grid is
    /// this project's choice.
    pub planning_rows: usize,
    /// Columns (along x) of the planning grid.
    pub planning_cols: usize,
    /// Largest planning covariance (`8 rows^2 cols^2` bytes), in MiB. Default 1024 (a planning
    /// grid of up to 11,585 cells, e.g. 100 x 100); project's choice, to fail before a mission
    /// starts rather than run out of memory in one.
    pub planning_memory_limit_mb: usize,
    /// The estimation grid: `"native"` (default: a grid field's own cells, after any crop; a
    /// synthetic field, which has no resolution of its own, is estimated on the planning grid)
    /// or `{ rows = R, cols = C }`, onto which a grid field is down-sampled by whole blocks (the
    /// paper's real-data run: 30 x 30).
    pub estimation_grid: EstimationGrid,
    /// The ground-truth field.
    pub field: FieldConfig,
}

impl Default for WorldConfig {
    fn default() -> Self {
        WorldConfig {
            width: 10_000.0,
            height: 10_000.0,
            planning_rows: 30,
            planning_cols: 30,
            planning_memory_limit_mb: 1024,
            estimation_grid: EstimationGrid::Native,
            field: FieldConfig::default(),
        }
    }
}

/// The estimation grid of a world (see [`WorldConfig::estimation_grid`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum EstimationGrid {
    /// A grid field's own cells; the planning grid for a synthetic field.
    #[default]
    Native,
    /// `rows x cols` cells over the world's extent.
    Cells {
        /// Rows (along y).
        rows: usize,
        /// Columns (along x).
        cols: usize,
    },
}

impl Serialize for EstimationGrid {
    fn serialize<S: serde::Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeStruct;
        match self {
            EstimationGrid::Native => serializer.serialize_str("native"),
            EstimationGrid::Cells { rows, cols } => {
                let mut table = serializer.serialize_struct("EstimationGrid", 2)?;
                table.serialize_field("rows", rows)?;
                table.serialize_field("cols", cols)?;
                table.end()
            }
        }
    }
}

impl<'de> Deserialize<'de> for EstimationGrid {
    fn deserialize<D: serde::Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        struct Visitor;
        const EXPECTED: &str = "\"native\" or a table { rows = R, cols = C }";
        impl<'de> serde::de::Visitor<'de> for Visitor {
            type Value = EstimationGrid;
            fn expecting(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                f.write_str(EXPECTED)
            }
            fn visit_str<E: serde::de::Error>(self, value: &str) -> Result<EstimationGrid, E> {
                if value == "native" {
                    Ok(EstimationGrid::Native)
                } else {
                    Err(E::invalid_value(
                        serde::de::Unexpected::Str(value),
                        &EXPECTED,
                    ))
                }
            }
            fn visit_map<A: serde::de::MapAccess<'de>>(
                self,
                mut map: A,
            ) -> Result<EstimationGrid, A::Error> {
                let (mut rows, mut cols) = (None, None);
                while let Some(key) = map.next_key::<String>()? {
                    match key.as_str() {
                        "rows" => rows = Some(map.next_value::<usize>()?),
                        "cols" => cols = Some(map.next_value::<usize>()?),
                        other => {
                            return Err(serde::de::Error::unknown_field(other, &["rows", "cols"]));
                        }
                    }
                }
                match (rows, cols) {
                    (Some(rows), Some(cols)) => Ok(EstimationGrid::Cells { rows, cols }),
                    (None, _) => Err(serde::de::Error::missing_field("rows")),
                    (_, None) => Err(serde::de::Error::missing_field("cols")),
                }
            }
        }
        deserializer.deserialize_any(Visitor)
    }
}

/// Where the ground truth comes from.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum FieldConfig {
    /// Random Gaussian sources (the paper's synthetic world), drawn from the world seed.
    Synthetic(SyntheticConfig),
    /// A real grid from a file, cropped, down-sampled to the estimation grid if one is given, and
    /// stretched over the world's extent.
    Grid(GridConfig),
}

impl Default for FieldConfig {
    fn default() -> Self {
        FieldConfig::Synthetic(SyntheticConfig::default())
    }
}

/// Random Gaussian sources: `f(p) = sum_i a_i exp(-(p - c_i)^T S_i^-1 (p - c_i) / 2)`, with
/// `S_i = s_i^2 I` for isotropic sources (`pmcts_env::GaussianSource`).
///
/// The paper states only "three Gaussian sources with random placement and parameters"; the
/// ranges below are this project's choice: amplitudes of the same order so that no source is
/// invisible, spreads from a tenth to a fifth of the world's side so that the sources are
/// hotspots rather than a trend, and a margin that keeps each source's core inside the world.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SyntheticConfig {
    /// Number of sources. Paper: 3.
    pub n_sources: usize,
    /// Range `[min, max]` of the peak amplitudes `a_i`, drawn uniformly. Project's choice.
    pub amplitude: [f64; 2],
    /// Range `[min, max]` of the spreads `s_i` (metres), drawn uniformly; for anisotropic
    /// sources the geometric mean of the two standard deviations. Project's choice.
    pub spread: [f64; 2],
    /// Distance (metres) between a source centre and the world's edge, at least. Project's
    /// choice.
    pub margin: f64,
    /// `"isotropic"` (round sources) or `"anisotropic"` (elliptical sources with a random
    /// orientation, as in the authors' public demo). Default: isotropic, the plain reading of
    /// the paper.
    pub shape: SourceShapeKind,
    /// Range `[min, max]` of the ratio of the major to the minor standard deviation of an
    /// anisotropic source (unused for isotropic ones). Project's choice, `[1.5, 3]`: it holds
    /// the demo's covariance `[[100, 70], [70, 100]]`, whose ratio is 2.4.
    pub aspect: [f64; 2],
}

/// The shape of synthetic sources.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SourceShapeKind {
    /// Round sources.
    #[default]
    Isotropic,
    /// Elliptical sources, aspect drawn from `aspect`, orientation uniform.
    Anisotropic,
}

impl Default for SyntheticConfig {
    fn default() -> Self {
        SyntheticConfig {
            n_sources: 3,
            amplitude: [0.5, 1.0],
            spread: [800.0, 2_000.0],
            margin: 1_000.0,
            shape: SourceShapeKind::Isotropic,
            aspect: [1.5, 3.0],
        }
    }
}

/// A real grid read by `pmcts_env::load_grid` (format from the extension).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GridConfig {
    /// The file: `.npy`, `.npz`, `.csv` or `.nc` (NetCDF classic or netCDF-4).
    pub path: PathBuf,
    /// The array of an `.npz` or the variable of a NetCDF file.
    #[serde(default)]
    pub array: Option<String>,
    /// For a NetCDF variable with leading dimensions (time, depth, ...): the index to load of
    /// each, by dimension name, e.g. `select = { time = 3 }`. Leading dimensions of length 1
    /// need no entry.
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub select: BTreeMap<String, usize>,
    /// Optional crop before down-sampling.
    #[serde(default)]
    pub crop: Option<CropConfig>,
    /// Scale the cropped values to `[0, 1]` (masked cells stay masked). Default: true.
    #[serde(default = "default_true")]
    pub normalise: bool,
    /// Flip the rows so that row 0 of the stored array becomes the north edge. Default: false
    /// (row 0 of the stored array is the south edge, as in the world's grids).
    #[serde(default)]
    pub flip_rows: bool,
}

/// A rectangle of cells of a stored grid: rows `row..row + rows`, columns `col..col + cols`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CropConfig {
    /// First row kept.
    pub row: usize,
    /// First column kept.
    pub col: usize,
    /// Number of rows kept.
    pub rows: usize,
    /// Number of columns kept.
    pub cols: usize,
}

/// The most cells an estimation grid may have (4096 x 4096).
pub const MAX_ESTIMATION_CELLS: usize = 1 << 24;

fn default_true() -> bool {
    true
}

impl WorldConfig {
    /// Check every value; keys are reported under `world.`.
    pub fn validate(&self) -> Result<(), SimError> {
        self.validate_at("world")
    }

    /// Check every value; keys are reported under `prefix.`.
    pub fn validate_at(&self, prefix: &str) -> Result<(), SimError> {
        positive(prefix, "width", self.width)?;
        positive(prefix, "height", self.height)?;
        at_least(prefix, "planning_rows", self.planning_rows, 2)?;
        at_least(prefix, "planning_cols", self.planning_cols, 2)?;
        at_least(
            prefix,
            "planning_memory_limit_mb",
            self.planning_memory_limit_mb,
            1,
        )?;
        let cells = self.planning_rows.saturating_mul(self.planning_cols);
        let bytes = cells.saturating_mul(cells).saturating_mul(8);
        let limit = self.planning_memory_limit_mb.saturating_mul(1 << 20);
        if bytes > limit {
            return Err(SimError::config(
                format!("{prefix}.planning_rows"),
                format!(
                    "times {prefix}.planning_cols gives a planning covariance of {} MiB ({} x {} \
                     cells, 8 bytes per cell pair), over {prefix}.planning_memory_limit_mb = {}",
                    bytes.div_ceil(1 << 20),
                    self.planning_rows,
                    self.planning_cols,
                    self.planning_memory_limit_mb
                ),
            ));
        }
        if let EstimationGrid::Cells { rows, cols } = self.estimation_grid {
            let key = format!("{prefix}.estimation_grid");
            at_least(&key, "rows", rows, 2)?;
            at_least(&key, "cols", cols, 2)?;
            if rows.saturating_mul(cols) > MAX_ESTIMATION_CELLS {
                return Err(SimError::config(
                    key,
                    format!("must have at most {MAX_ESTIMATION_CELLS} cells, got {rows} x {cols}"),
                ));
            }
        }
        match &self.field {
            FieldConfig::Synthetic(synthetic) => {
                let prefix = format!("{prefix}.field");
                at_least(&prefix, "n_sources", synthetic.n_sources, 1)?;
                range(&prefix, "amplitude", synthetic.amplitude, false)?;
                range(&prefix, "spread", synthetic.spread, true)?;
                if synthetic.shape == SourceShapeKind::Anisotropic {
                    range(&prefix, "aspect", synthetic.aspect, true)?;
                    if synthetic.aspect[0] < 1.0 {
                        return Err(SimError::config(
                            format!("{prefix}.aspect"),
                            format!(
                                "must be >= 1 (major over minor), got {:?}",
                                synthetic.aspect
                            ),
                        ));
                    }
                }
                non_negative(&prefix, "margin", synthetic.margin)?;
                let smallest = self.width.min(self.height);
                if 2.0 * synthetic.margin >= smallest {
                    return Err(SimError::config(
                        format!("{prefix}.margin"),
                        format!(
                            "must be < half the smaller world extent ({}), got {}",
                            smallest / 2.0,
                            synthetic.margin
                        ),
                    ));
                }
            }
            FieldConfig::Grid(grid) => {
                let prefix = format!("{prefix}.field");
                if grid.path.as_os_str().is_empty() {
                    return Err(SimError::config(
                        format!("{prefix}.path"),
                        "must name a file, got an empty path",
                    ));
                }
                if let Some(crop) = &grid.crop {
                    let prefix = format!("{prefix}.crop");
                    at_least(&prefix, "rows", crop.rows, 2)?;
                    at_least(&prefix, "cols", crop.cols, 2)?;
                }
            }
        }
        Ok(())
    }
}
