//! The world's configuration: its extent, its two grids and the field the robot measures.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use super::{at_least, finite, non_negative, positive, range};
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
    /// The estimation grid: `"native"` (default: a grid field's own cells, after any crop, so a
    /// grid-crops field's crop; a synthetic field, which has no resolution of its own, is
    /// estimated on the planning grid)
    /// or `{ rows = R, cols = C }`, onto which a grid field is down-sampled by whole blocks (the
    /// paper's real-data run: 30 x 30).
    pub estimation_grid: EstimationGrid,
    /// Points at which the map is scored as a probabilistic prediction as well
    /// ([`pmcts_eval::PredictiveMetrics`]: RMSE, MAE, SMSE, MSLL and NLPD of the GP's mean and
    /// standard deviation), at the same metric points as the estimation grid's metrics. Absent
    /// (default): none, and a mission computes no standard deviation. See
    /// [`EvaluationPoints`].
    #[serde(skip_serializing_if = "Option::is_none")]
    pub evaluation_points: Option<EvaluationPoints>,
    /// The ground-truth field.
    pub field: FieldConfig,
}

/// A lattice of evaluation points (see [`WorldConfig::evaluation_points`]):
/// `{ rows = R, cols = C, margin = d }` gives `C` evenly spaced x from `d` to `width - d` and
/// `R` evenly spaced y from `d` to `height - d`, both ends included, in row-major order (y
/// outer, from the south; x inner, from the west), as `numpy.meshgrid(linspace(..),
/// linspace(..))` lays them out. The truth there is the field's value at the point.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EvaluationPoints {
    /// Points along y (at least 2).
    pub rows: usize,
    /// Points along x (at least 2).
    pub cols: usize,
    /// Distance (metres) of the outermost points from the world's edges: at least 0 and less
    /// than half the smaller extent. Default 0.
    #[serde(default)]
    pub margin: f64,
}

impl EvaluationPoints {
    /// The points (row-major `[x, y]` pairs) over a `width x height` world.
    pub fn points(&self, width: f64, height: f64) -> Vec<f64> {
        let along = |n: usize, extent: f64| -> Vec<f64> {
            let (start, end) = (self.margin, extent - self.margin);
            (0..n)
                .map(|i| start + (end - start) * i as f64 / (n - 1) as f64)
                .collect()
        };
        let (xs, ys) = (along(self.cols, width), along(self.rows, height));
        ys.iter()
            .flat_map(|&y| xs.iter().flat_map(move |&x| [x, y]))
            .collect()
    }

    /// Checks the keys under `key` (`world.evaluation_points`) for a `width x height` world.
    fn check_at(&self, key: &str, width: f64, height: f64) -> Result<(), SimError> {
        at_least(key, "rows", self.rows, 2)?;
        at_least(key, "cols", self.cols, 2)?;
        if self.rows.saturating_mul(self.cols) > MAX_ESTIMATION_CELLS {
            return Err(SimError::config(
                key,
                format!(
                    "must have at most {MAX_ESTIMATION_CELLS} points, got {} x {}",
                    self.rows, self.cols
                ),
            ));
        }
        non_negative(key, "margin", self.margin)?;
        let smallest = width.min(height);
        if 2.0 * self.margin >= smallest {
            return Err(SimError::config(
                format!("{key}.margin"),
                format!(
                    "must be < half the smaller world extent ({}), got {}",
                    smallest / 2.0,
                    self.margin
                ),
            ));
        }
        Ok(())
    }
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
            evaluation_points: None,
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
    /// One crop of one of several real grids, drawn from the world seed (source, time step and
    /// position), then built as a [`FieldConfig::Grid`] with that crop would be.
    GridCrops(GridCropsConfig),
}

impl FieldConfig {
    /// Every data file the field reads, in the order of the configuration (none for a
    /// synthetic field).
    pub fn data_paths(&self) -> Vec<&Path> {
        match self {
            FieldConfig::Synthetic(_) => Vec::new(),
            FieldConfig::Grid(grid) => vec![grid.path.as_path()],
            FieldConfig::GridCrops(crops) => crops
                .sources
                .iter()
                .map(|source| source.path.as_path())
                .collect(),
        }
    }

    /// Makes every relative data path absolute against `base` (e.g. the project root).
    pub fn resolve_paths(&mut self, base: &Path) {
        let paths: Vec<&mut PathBuf> = match self {
            FieldConfig::Synthetic(_) => Vec::new(),
            FieldConfig::Grid(grid) => vec![&mut grid.path],
            FieldConfig::GridCrops(crops) => crops
                .sources
                .iter_mut()
                .map(|source| &mut source.path)
                .collect(),
        };
        for path in paths {
            if path.is_relative() {
                *path = base.join(&*path);
            }
        }
    }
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
    /// A smooth background added to the sources, e.g. `background = { offset = 0.2, trend =
    /// 0.3, bump = 0.15, bump_spread = [2500.0, 4000.0] }`. Default: none (every amplitude 0),
    /// and then the world is the sources alone, bit for bit. Left out of the serialized
    /// configuration while it is the default, so configurations without one keep their form.
    #[serde(skip_serializing_if = "BackgroundConfig::is_default")]
    pub background: BackgroundConfig,
}

/// A smooth background of a synthetic world (`pmcts_env::SmoothBackground`): `offset + trend *
/// t(p) + bump * exp(-|p - b|^2 / (2 s^2))`.
///
/// `t(p) = ((p - c) . u) / D + 1/2` is a planar trend along a random unit vector `u` (direction
/// uniform in `[0, 2 pi)`), with `c` the world's centre and `D = width |u_x| + height |u_y|` the
/// world's length along `u`: it rises from 0 at one corner to 1 at the opposite one, so the
/// trend spans exactly `[0, trend]` over the world. The bump is one broad isotropic Gaussian of
/// peak `bump`, centre `b` uniform in the world and spread `s` uniform in `bump_spread`.
///
/// The background is drawn from a ChaCha8 stream of its own (the world seed, stream
/// `fnv1a64("background")`), after and apart from the sources: the same world seed gives the
/// same sources with and without a background, so that a paired comparison differs only by the
/// background. The direction, centre and spread are drawn whatever the amplitudes.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct BackgroundConfig {
    /// A constant added everywhere (field units); finite, any sign. Default 0.
    pub offset: f64,
    /// The rise of the planar trend across the world (field units); finite, `>= 0`. Default 0.
    pub trend: f64,
    /// The peak of the broad bump (field units); finite, `>= 0`. Default 0.
    pub bump: f64,
    /// Range `[min, max]` of the bump's spread (metres), drawn uniformly; `0 < min <= max`.
    /// Project's choice, `[2500, 4000]`: a quarter to two fifths of the paper's 10 km side,
    /// broader than the largest source (2 km), so that the bump reads as a large-scale swell
    /// rather than a fourth hotspot.
    pub bump_spread: [f64; 2],
}

impl Default for BackgroundConfig {
    fn default() -> Self {
        BackgroundConfig {
            offset: 0.0,
            trend: 0.0,
            bump: 0.0,
            bump_spread: [2_500.0, 4_000.0],
        }
    }
}

impl BackgroundConfig {
    /// Whether every amplitude is 0: the world then has no background at all.
    pub fn is_zero(&self) -> bool {
        self.offset == 0.0 && self.trend == 0.0 && self.bump == 0.0
    }

    fn is_default(&self) -> bool {
        *self == BackgroundConfig::default()
    }

    fn validate_at(&self, prefix: &str) -> Result<(), SimError> {
        finite(prefix, "offset", self.offset)?;
        non_negative(prefix, "trend", self.trend)?;
        non_negative(prefix, "bump", self.bump)?;
        range(prefix, "bump_spread", self.bump_spread, true)
    }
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
            background: BackgroundConfig::default(),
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

/// Crops of real grids, one per world: `World::build` draws, from the world seed, one of
/// `sources` (uniformly), its time step (uniformly in `0..times`, when given) and the crop's
/// position (uniformly among the positions whose masked fraction lies in `land`, and whose
/// field is observable over `water_disc` when one is given, and whose ground truth has
/// hotspots), then builds what a [`FieldConfig::Grid`] with that path, array, selection, crop
/// and `normalise` builds. A crop whose truth has no cell above its median (a constant crop,
/// or one mostly at its maximum, such as a saturated plateau of an 8-bit terrain preview)
/// could not be scored and is drawn again, as is a crop with no observable cell.
///
/// ```toml
/// [world.field]
/// kind = "grid_crops"
/// crop = { rows = 60, cols = 60 }
/// land = [0.0, 0.5]
/// [[world.field.sources]]
/// path = "../shared/data/srtm_N17E073.npy"
/// [[world.field.sources]]
/// path = "../shared/data/ostia_sst_monthly.nc"
/// array = "surface_temperature"
/// times = 54
/// crop = { rows = 18, cols = 18 }
/// ```
///
/// The draws use a ChaCha8 stream of their own (the world seed, stream `fnv1a64("grid_crops")`);
/// `World::field_description` names what was drawn. The source and time step are drawn once;
/// then the position up to 10,000 times, until one is accepted, else the world is an error
/// naming `world.field.land`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GridCropsConfig {
    /// The grids to draw from (at least one), each equally likely.
    pub sources: Vec<CropSource>,
    /// The size of each crop, in the stored grid's cells; a source's own `crop` replaces it.
    /// Every source needs one or the other.
    #[serde(default)]
    pub crop: Option<CropSize>,
    /// Range `[min, max]` of the crop's masked (NaN: land, no data) fraction of cells, within
    /// `[0, 1]`. Default `[0, 1]`: any crop.
    #[serde(default = "any_land")]
    pub land: [f64; 2],
    /// Optional: a disc of the world (after stretching) that must be observable, e.g. around the
    /// mission's start, so that the robot starts on water with room to turn. Positions whose
    /// field has a masked cell meeting the disc are drawn again.
    #[serde(default)]
    pub water_disc: Option<WaterDisc>,
    /// Scale the cropped values to `[0, 1]` (masked cells stay masked). Default: true.
    #[serde(default = "default_true")]
    pub normalise: bool,
    /// Flip the rows of each crop, as [`GridConfig::flip_rows`]. Default: false.
    #[serde(default)]
    pub flip_rows: bool,
}

/// One grid that [`GridCropsConfig`] draws crops from.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CropSource {
    /// The file, as [`GridConfig::path`].
    pub path: PathBuf,
    /// The array of an `.npz` or the variable of a NetCDF file, as [`GridConfig::array`].
    #[serde(default)]
    pub array: Option<String>,
    /// Fixed indices of leading dimensions, as [`GridConfig::select`].
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub select: BTreeMap<String, usize>,
    /// Draw the index of the leading dimension `time` uniformly from `0..times` (e.g. 54 for
    /// the 54 months of `ostia_sst_monthly.nc`); `select` must then not fix `time`.
    #[serde(default)]
    pub times: Option<usize>,
    /// This source's crop size, replacing [`GridCropsConfig::crop`] (e.g. for a grid smaller
    /// than the others).
    #[serde(default)]
    pub crop: Option<CropSize>,
}

/// The size of a crop, in the stored grid's cells.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CropSize {
    /// Rows (at least 2).
    pub rows: usize,
    /// Columns (at least 2).
    pub cols: usize,
}

/// A disc of the world, in metres: centre `(x, y)`, radius `radius`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WaterDisc {
    /// Centre x (metres, in `[0, width]`).
    pub x: f64,
    /// Centre y (metres, in `[0, height]`).
    pub y: f64,
    /// Radius (metres, `>= 0`; 0 checks the centre's cell only).
    pub radius: f64,
}

fn any_land() -> [f64; 2] {
    [0.0, 1.0]
}

/// The most cells an estimation grid may have (4096 x 4096).
pub const MAX_ESTIMATION_CELLS: usize = 1 << 24;

fn default_true() -> bool {
    true
}

impl WorldConfig {
    /// Checks every value; keys are reported under `prefix.` (see [`WorldConfig::validate`]).
    pub(super) fn check_at(&self, prefix: &str) -> Result<(), SimError> {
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
        if let Some(points) = &self.evaluation_points {
            points.check_at(
                &format!("{prefix}.evaluation_points"),
                self.width,
                self.height,
            )?;
        }
        match &self.field {
            FieldConfig::Synthetic(synthetic) => self.validate_synthetic(synthetic, prefix)?,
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
            FieldConfig::GridCrops(crops) => {
                crops.validate_at(&format!("{prefix}.field"), self.width, self.height)?;
            }
        }
        Ok(())
    }

    /// The synthetic field's keys, under `prefix.field`.
    fn validate_synthetic(
        &self,
        synthetic: &SyntheticConfig,
        prefix: &str,
    ) -> Result<(), SimError> {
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
        synthetic
            .background
            .validate_at(&format!("{prefix}.background"))?;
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

        Ok(())
    }
}

impl GridCropsConfig {
    /// The crop size of source `index` (its own, else the field's); `None` when neither is
    /// given (which validation rejects).
    pub fn crop_of(&self, index: usize) -> Option<CropSize> {
        self.sources
            .get(index)
            .and_then(|source| source.crop.or(self.crop))
    }

    fn validate_at(&self, prefix: &str, width: f64, height: f64) -> Result<(), SimError> {
        if self.sources.is_empty() {
            return Err(SimError::config(
                format!("{prefix}.sources"),
                "must list at least one grid ([[world.field.sources]] with a path), got none",
            ));
        }
        if let Some(crop) = &self.crop {
            crop.validate_at(&format!("{prefix}.crop"))?;
        }
        for (index, source) in self.sources.iter().enumerate() {
            let key = format!("{prefix}.sources[{index}]");
            if source.path.as_os_str().is_empty() {
                return Err(SimError::config(
                    format!("{key}.path"),
                    "must name a file, got an empty path",
                ));
            }
            if let Some(crop) = &source.crop {
                crop.validate_at(&format!("{key}.crop"))?;
            } else if self.crop.is_none() {
                return Err(SimError::config(
                    format!("{prefix}.crop"),
                    format!(
                        "must be given ({{ rows = R, cols = C }}) for {}, which has no crop of \
                         its own",
                        source.path.display()
                    ),
                ));
            }
            if let Some(times) = source.times {
                at_least(&key, "times", times, 1)?;
                if source.select.contains_key("time") {
                    return Err(SimError::config(
                        format!("{key}.times"),
                        "draws the index of `time`, which select also fixes: give one of them",
                    ));
                }
            }
        }
        let [low, high] = self.land;
        if !(low.is_finite() && high.is_finite() && 0.0 <= low && low <= high && high <= 1.0) {
            return Err(SimError::config(
                format!("{prefix}.land"),
                format!("must be [min, max] with 0 <= min <= max <= 1, got [{low}, {high}]"),
            ));
        }
        if let Some(disc) = &self.water_disc {
            let key = format!("{prefix}.water_disc");
            for (name, value, extent) in [("x", disc.x, width), ("y", disc.y, height)] {
                if !(value.is_finite() && (0.0..=extent).contains(&value)) {
                    return Err(SimError::config(
                        format!("{key}.{name}"),
                        format!("must lie in the world [0, {extent}], got {value}"),
                    ));
                }
            }
            non_negative(&key, "radius", disc.radius)?;
        }
        Ok(())
    }
}

impl CropSize {
    fn validate_at(&self, prefix: &str) -> Result<(), SimError> {
        at_least(prefix, "rows", self.rows, 2)?;
        at_least(prefix, "cols", self.cols, 2)
    }
}
