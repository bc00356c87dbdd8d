//! The world a mission runs in: the ground-truth field, its two grids and the hotspot mask.
//!
//! A [`World`] is built once per trial from a [`WorldConfig`] and a seed, and then shared,
//! read-only, by every planner of that trial, so that the planners of one seed face the same
//! field. Two kinds of field exist:
//!
//! * **Synthetic**: random Gaussian sources over `[0, width] x [0, height]`
//!   ([`pmcts_env::GaussianSourcesConfig::sample`]), drawn from the world seed;
//! * **Grid**: a real grid loaded through [`pmcts_env::load_grid`], optionally cropped,
//!   down-sampled by whole blocks to (about) an explicit estimation grid's size (kept at its
//!   own resolution with `estimation_grid = "native"`), normalised to `[0, 1]` and stretched
//!   over the world's extent. The robot then measures the bilinear interpolation of that grid.
//!
//! Both grids ([`GridSpec`]: row 0 in the south) cover the world's extent. The **planning
//! grid** is where the planner scores variance reduction; the **estimation grid**
//! ([`World::grid`]) is where the map and the metrics are computed: the ground truth is the
//! field at its cell centres. NaN marks a masked cell; it is never a hotspot and is left out of
//! every metric.

use pmcts_env::{
    Extent, Field, GaussianSource, GaussianSources, GaussianSourcesConfig, GridField, LoadOptions,
    SourceShape,
};
use pmcts_eval::GroundTruth;
use rand_chacha::ChaCha8Rng;
use rand_core::SeedableRng;

use crate::SimError;
use crate::config::{EstimationGrid, FieldConfig, GridConfig, SourceShapeKind, WorldConfig};
use crate::record::GridSpec;

/// The ChaCha stream the world is drawn from (the mission uses other streams of the same seed).
pub(crate) const WORLD_STREAM: u64 = 0;

impl GridSpec {
    /// The grid of `rows x cols` cells over `[0, width] x [0, height]`.
    pub fn over(rows: usize, cols: usize, width: f64, height: f64) -> GridSpec {
        GridSpec {
            rows,
            cols,
            x_min: 0.0,
            x_max: width,
            y_min: 0.0,
            y_max: height,
        }
    }

    /// Number of cells, `rows * cols`.
    pub fn len(&self) -> usize {
        self.rows * self.cols
    }

    /// Whether the grid has no cell.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// An error naming `key` unless the grid has cells and a positive extent.
    pub(crate) fn check_cells(&self, key: &str) -> Result<(), SimError> {
        if self.is_empty() || !(self.x_min < self.x_max && self.y_min < self.y_max) {
            return Err(SimError::config(
                key,
                format!(
                    "must have cells and a positive extent, got {} x {} over [{}, {}] x [{}, {}]",
                    self.rows, self.cols, self.x_min, self.x_max, self.y_min, self.y_max
                ),
            ));
        }
        Ok(())
    }

    /// Cell width and height `(dx, dy)`.
    pub fn cell_size(&self) -> (f64, f64) {
        (
            (self.x_max - self.x_min) / self.cols as f64,
            (self.y_max - self.y_min) / self.rows as f64,
        )
    }

    /// The centre `(x, y)` of the cell with row-major index `cell`.
    pub fn centre(&self, cell: usize) -> (f64, f64) {
        let (dx, dy) = self.cell_size();
        let (row, col) = (cell / self.cols, cell % self.cols);
        (
            self.x_min + (col as f64 + 0.5) * dx,
            self.y_min + (row as f64 + 0.5) * dy,
        )
    }

    /// Every cell centre, row-major, interleaved `x0, y0, x1, y1, ...`.
    pub fn centres(&self) -> Vec<f64> {
        (0..self.len())
            .flat_map(|cell| {
                let (x, y) = self.centre(cell);
                [x, y]
            })
            .collect()
    }

    /// The row-major index of the cell containing `(x, y)`; points outside the grid go to the
    /// nearest edge cell (NaN coordinates to cell 0).
    #[inline]
    pub fn cell_of(&self, x: f64, y: f64) -> usize {
        let (dx, dy) = self.cell_size();
        let col = clamp_index((x - self.x_min) / dx, self.cols);
        let row = clamp_index((y - self.y_min) / dy, self.rows);
        row * self.cols + col
    }
}

#[inline]
fn clamp_index(along: f64, n: usize) -> usize {
    // `as` saturates and maps NaN to 0.
    (along.max(0.0) as usize).min(n - 1)
}

#[derive(Clone, Debug)]
enum WorldField {
    Sources(GaussianSources),
    Grid(GridField),
}

/// The ground truth of one trial: the field, the planning and estimation grids, the truth on
/// the estimation grid and its hotspot mask (cells strictly above the median of the observable
/// truth).
#[derive(Clone, Debug)]
pub struct World {
    field: WorldField,
    grid: GridSpec,
    planning: GridSpec,
    truth: GroundTruth,
}

impl World {
    /// Builds the world of `config` for a trial seed. Synthetic sources are drawn from
    /// `seed` (ChaCha8, stream 0); a grid world does not depend on the seed.
    ///
    /// # Errors
    /// [`SimError::InvalidConfig`] for a value out of range, an estimation grid finer than the
    /// grid field, or a field without hotspots on the estimation grid (constant),
    /// [`SimError::LoadGrid`] when the grid file cannot be read, [`SimError::Field`] when
    /// cropping or down-sampling fails.
    pub fn build(config: &WorldConfig, seed: u64) -> Result<World, SimError> {
        config.validate()?;
        let extent = Extent {
            x_min: 0.0,
            x_max: config.width,
            y_min: 0.0,
            y_max: config.height,
        };
        let field = match &config.field {
            FieldConfig::Synthetic(synthetic) => {
                let sources_config = GaussianSourcesConfig {
                    n_sources: synthetic.n_sources,
                    extent,
                    amplitude_range: (synthetic.amplitude[0], synthetic.amplitude[1]),
                    spread_range: (synthetic.spread[0], synthetic.spread[1]),
                    margin: synthetic.margin,
                    shape: match synthetic.shape {
                        SourceShapeKind::Isotropic => SourceShape::Isotropic,
                        SourceShapeKind::Anisotropic => SourceShape::Anisotropic {
                            aspect_range: (synthetic.aspect[0], synthetic.aspect[1]),
                        },
                    },
                };
                let mut rng = ChaCha8Rng::seed_from_u64(seed);
                rng.set_stream(WORLD_STREAM);
                let sources =
                    sources_config
                        .sample(&mut rng)
                        .map_err(|source| SimError::Field {
                            key: "world.field".into(),
                            source,
                        })?;
                WorldField::Sources(sources)
            }
            FieldConfig::Grid(grid) => WorldField::Grid(load_world_grid(grid, config, extent)?),
        };
        let planning = GridSpec::over(
            config.planning_rows,
            config.planning_cols,
            config.width,
            config.height,
        );
        let grid = match (config.estimation_grid, &field) {
            (EstimationGrid::Cells { rows, cols }, _) => {
                GridSpec::over(rows, cols, config.width, config.height)
            }
            (EstimationGrid::Native, WorldField::Grid(grid)) => {
                GridSpec::over(grid.rows(), grid.cols(), config.width, config.height)
            }
            (EstimationGrid::Native, WorldField::Sources(_)) => planning,
        };
        World::from_field(field, grid, planning, "world.field")
    }

    /// A world over an explicit set of Gaussian sources (for tests and examples), with a
    /// `rows x cols` grid over the sources' extent as both its planning and estimation grid.
    ///
    /// # Errors
    /// [`SimError::InvalidConfig`] for fewer than 2 rows or columns, or a field with no
    /// hotspot on the grid (constant values).
    pub fn from_sources(
        sources: GaussianSources,
        rows: usize,
        cols: usize,
    ) -> Result<World, SimError> {
        if rows < 2 || cols < 2 {
            return Err(SimError::config(
                "world.planning_rows",
                format!("and world.planning_cols must be >= 2, got {rows} x {cols}"),
            ));
        }
        let extent = sources.extent();
        let grid = GridSpec {
            rows,
            cols,
            x_min: extent.x_min,
            x_max: extent.x_max,
            y_min: extent.y_min,
            y_max: extent.y_max,
        };
        World::from_field(WorldField::Sources(sources), grid, grid, "world.field")
    }

    fn from_field(
        field: WorldField,
        grid: GridSpec,
        planning: GridSpec,
        key: &str,
    ) -> Result<World, SimError> {
        let centres = grid.centres();
        let mut ground_truth = vec![0.0; grid.len()];
        match &field {
            WorldField::Sources(sources) => sources.values(&centres, &mut ground_truth),
            WorldField::Grid(grid_field) => Field::values(grid_field, &centres, &mut ground_truth),
        }
        let truth = GroundTruth::new(&ground_truth).map_err(|error| {
            SimError::config(
                key,
                format!(
                    "gives a ground truth that cannot be scored on the estimation grid: {error}"
                ),
            )
        })?;
        Ok(World {
            field,
            grid,
            planning,
            truth,
        })
    }

    /// The field the robot measures.
    pub fn field(&self) -> &dyn Field {
        match &self.field {
            WorldField::Sources(sources) => sources,
            WorldField::Grid(grid) => grid,
        }
    }

    /// The Gaussian sources of a synthetic world, `None` for a grid world.
    pub fn sources(&self) -> Option<&[GaussianSource]> {
        match &self.field {
            WorldField::Sources(sources) => Some(sources.sources()),
            WorldField::Grid(_) => None,
        }
    }

    /// The estimation grid: where the map and the metrics are computed.
    pub fn grid(&self) -> GridSpec {
        self.grid
    }

    /// The planning grid: where the planner scores variance reduction.
    pub fn planning_grid(&self) -> GridSpec {
        self.planning
    }

    /// The ground truth at the estimation grid's cell centres, row-major; NaN = masked.
    pub fn ground_truth(&self) -> &[f64] {
        self.truth.values()
    }

    /// Hotspot cells of the estimation grid (ground truth strictly above its median).
    pub fn hotspots(&self) -> &[bool] {
        self.truth.hotspot_mask()
    }

    /// The ground truth with its median and hotspot mask, for scoring estimates.
    pub fn scorer(&self) -> &GroundTruth {
        &self.truth
    }

    /// Whether a sensor at `(x, y)` gets a reading.
    pub fn is_observable(&self, x: f64, y: f64) -> bool {
        self.field().is_observable(x, y)
    }

    /// The grid of the field's own cells, on which its mask is constant (the estimation grid
    /// for a synthetic world, which has no mask).
    pub fn mask_cells(&self) -> GridSpec {
        match &self.field {
            WorldField::Sources(_) => self.grid,
            WorldField::Grid(grid) => {
                let extent = grid.extent();
                GridSpec {
                    rows: grid.rows(),
                    cols: grid.cols(),
                    x_min: extent.x_min,
                    x_max: extent.x_max,
                    y_min: extent.y_min,
                    y_max: extent.y_max,
                }
            }
        }
    }

    /// Whether the world has masked points (a grid with masked cells).
    pub fn has_mask(&self) -> bool {
        match &self.field {
            WorldField::Sources(_) => false,
            WorldField::Grid(grid) => grid.n_masked() > 0,
        }
    }
}

fn load_world_grid(
    config: &GridConfig,
    world: &WorldConfig,
    extent: Extent,
) -> Result<GridField, SimError> {
    let field_error = |key: &str| {
        let key = key.to_owned();
        move |source| SimError::Field { key, source }
    };
    let mut options = LoadOptions::new();
    options.array.clone_from(&config.array);
    options.select.clone_from(&config.select);
    let mut grid =
        pmcts_env::load_grid_with(&config.path, &options).map_err(|source| SimError::LoadGrid {
            path: config.path.clone(),
            source,
        })?;
    if let Some(crop) = &config.crop {
        grid = grid
            .crop(
                crop.row..crop.row + crop.rows,
                crop.col..crop.col + crop.cols,
            )
            .map_err(field_error("world.field.crop"))?;
    }
    if config.flip_rows {
        grid.flip_rows();
    }
    if let EstimationGrid::Cells { rows, cols } = world.estimation_grid {
        if rows > grid.rows() || cols > grid.cols() {
            return Err(SimError::config(
                "world.estimation_grid",
                format!(
                    "must not be finer than the field {} ({} x {} cells after any crop), got \
                     {rows} x {cols}",
                    config.path.display(),
                    grid.rows(),
                    grid.cols()
                ),
            ));
        }
        let block_rows = (grid.rows() / rows).max(1);
        let block_cols = (grid.cols() / cols).max(1);
        if block_rows > 1 || block_cols > 1 {
            grid = grid
                .downsample(block_rows, block_cols)
                .map_err(field_error("world.field"))?;
        }
    } else if grid.rows() * grid.cols() > crate::config::MAX_ESTIMATION_CELLS {
        return Err(SimError::config(
            "world.estimation_grid",
            format!(
                "\"native\" gives {} x {} cells from {}, over the {} allowed; give \
                 {{ rows, cols }} to down-sample",
                grid.rows(),
                grid.cols(),
                config.path.display(),
                crate::config::MAX_ESTIMATION_CELLS
            ),
        ));
    }
    if config.normalise {
        grid.normalise_min_max();
    }
    grid.set_extent(extent)
        .map_err(field_error("world.width"))?;
    Ok(grid)
}
