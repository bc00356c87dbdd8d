//! The world a mission runs in: the ground-truth field, its two grids and the hotspot mask.
//!
//! A [`World`] is built once per trial from a validated [`WorldConfig`] ([`ValidWorld`]) and a
//! seed, and then shared, read-only, by every planner of that trial, so that the planners of one
//! seed face the same field. Three kinds of field exist:
//!
//! * **Synthetic**: random Gaussian sources over `[0, width] x [0, height]`
//!   ([`pmcts_env::GaussianSourcesConfig::sample`]), drawn from the world seed, optionally on a
//!   smooth background ([`pmcts_env::SmoothBackground`], drawn from a stream of its own so that
//!   the sources stay the same with and without it);
//! * **Grid**: a real grid loaded through [`pmcts_env::load_grid`], optionally cropped,
//!   down-sampled by whole blocks to (about) an explicit estimation grid's size (kept at its
//!   own resolution with `estimation_grid = "native"`), normalised to `[0, 1]` and stretched
//!   over the world's extent. The robot then measures the bilinear interpolation of that grid.
//! * **Grid crops**: one of several real grids, one of its time steps and a crop's position,
//!   drawn from the world seed, then built exactly as the grid world with that crop.
//!
//! [`World::field_description`] says which field a world holds (for a grid, the file, the
//! selection and the crop's rows and columns).
//!
//! Both grids ([`GridSpec`]: row 0 in the south) cover the world's extent. The **planning
//! grid** is where the planner scores variance reduction; the **estimation grid**
//! ([`World::grid`]) is where the map and the metrics are computed: the ground truth is the
//! field at its cell centres. NaN marks a masked cell; it is never a hotspot and is left out of
//! every metric.

use pmcts_env::{
    Extent, Field, GaussianSource, GaussianSources, GaussianSourcesConfig, GridField, LoadOptions,
    SmoothBackground, SmoothBackgroundConfig, SourceShape,
};
use pmcts_eval::GroundTruth;
use rand_chacha::ChaCha8Rng;
use rand_core::{RngCore, SeedableRng};

use crate::SimError;
use crate::config::{
    CropConfig, EstimationGrid, FieldConfig, GridConfig, SourceShapeKind, SyntheticConfig,
    ValidWorld, WorldConfig,
};
use serde::{Deserialize, Serialize};

/// The ChaCha stream the world is drawn from (the mission uses other streams of the same seed).
pub(crate) const WORLD_STREAM: u64 = 0;

/// The ChaCha stream of a synthetic world's background: `fnv1a64("background")`, far from the
/// small stream numbers of the world and the mission.
const BACKGROUND_STREAM: u64 = fnv1a64(b"background");

/// The ChaCha stream of a grid-crops world's draws: `fnv1a64("grid_crops")`.
const CROPS_STREAM: u64 = fnv1a64(b"grid_crops");

/// Draws of a crop's position before a grid-crops world gives up (as
/// `pmcts_experiment::coast::coastal_crops`).
const MAX_CROP_DRAWS: usize = 10_000;

/// FNV-1a, 64 bit.
const fn fnv1a64(bytes: &[u8]) -> u64 {
    let mut hash = 0xcbf2_9ce4_8422_2325_u64;
    let mut index = 0;
    while index < bytes.len() {
        hash ^= bytes[index] as u64;
        hash = hash.wrapping_mul(0x0000_0100_0000_01b3);
        index += 1;
    }
    hash
}

/// A grid (the planning or the estimation grid): `rows x cols` cell centres over a rectangle, stored row-major with row 0
/// at `y_min` (south) and column 0 at `x_min` (west).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct GridSpec {
    /// Number of rows (along y).
    pub rows: usize,
    /// Number of columns (along x).
    pub cols: usize,
    /// West edge of the grid (metres).
    pub x_min: f64,
    /// East edge of the grid (metres).
    pub x_max: f64,
    /// South edge of the grid (metres).
    pub y_min: f64,
    /// North edge of the grid (metres).
    pub y_max: f64,
}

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
    Sources(SyntheticField),
    Grid(GridField),
}

/// Gaussian sources, plus a smooth background when there is one.
#[derive(Clone, Debug)]
struct SyntheticField {
    sources: GaussianSources,
    background: Option<SmoothBackground>,
}

impl Field for SyntheticField {
    fn value(&self, x: f64, y: f64) -> f64 {
        let value = self.sources.value(x, y);
        match &self.background {
            None => value,
            Some(background) => value + background.value(x, y),
        }
    }

    fn values(&self, xy: &[f64], out: &mut [f64]) {
        self.sources.values(xy, out);
        if let Some(background) = &self.background {
            for (point, value) in xy.chunks_exact(2).zip(out.iter_mut()) {
                *value += background.value(point[0], point[1]);
            }
        }
    }

    fn extent(&self) -> Extent {
        self.sources.extent()
    }
}

/// The ground truth of one trial: the field, the planning and estimation grids, the truth on
/// the estimation grid and its hotspot mask (cells strictly above the median of the observable
/// truth).
#[derive(Clone, Debug)]
pub struct World {
    field: WorldField,
    description: String,
    grid: GridSpec,
    planning: GridSpec,
    truth: GroundTruth,
    /// The evaluation points and the truth there (see [`World::evaluation_points`]).
    evaluation: Option<EvaluationSet>,
}

/// Points at which a map is scored as a probabilistic prediction, with the truth there.
#[derive(Clone, Debug, PartialEq)]
pub struct EvaluationSet {
    /// Row-major `[x, y]` pairs.
    pub points: Vec<f64>,
    /// The field's value at each point; NaN where it is masked.
    pub truth: Vec<f64>,
}

impl World {
    /// Builds the world of `config` for a trial seed. Synthetic sources are drawn from
    /// `seed` (ChaCha8, stream 0) and their background from a stream of its own; a grid world
    /// does not depend on the seed; a grid-crops world draws its source, time step and crop
    /// from a stream of its own (see [`FieldConfig::GridCrops`]).
    ///
    /// # Errors
    /// [`SimError::InvalidConfig`] for an estimation grid finer than the grid field, a crop larger than its grid (`world.field.crop`), no crop in the land range
    /// (`world.field.land`), or a field without hotspots on the estimation grid (constant),
    /// [`SimError::LoadGrid`] when the grid file cannot be read, [`SimError::Field`] when
    /// cropping or down-sampling fails.
    pub fn build(config: &ValidWorld, seed: u64) -> Result<World, SimError> {
        let extent = Extent {
            x_min: 0.0,
            x_max: config.width,
            y_min: 0.0,
            y_max: config.height,
        };
        let (field, description) = match &config.field {
            FieldConfig::Synthetic(synthetic) => {
                let field = synthetic_field(synthetic, extent, seed)?;
                let description = describe_synthetic(&field);
                (WorldField::Sources(field), description)
            }
            FieldConfig::Grid(grid) => {
                let stored = load_stored_grid(grid)?;
                let description = describe_grid(grid, &stored);
                let field = shape_world_grid(&stored, grid, config, extent)?;
                (WorldField::Grid(field), description)
            }
            FieldConfig::GridCrops(_) => {
                let (field, description) = draw_grid_crop(config, extent, seed)?;
                (WorldField::Grid(field), description)
            }
        };
        let planning = GridSpec::over(
            config.planning_rows,
            config.planning_cols,
            config.width,
            config.height,
        );
        let grid = match &field {
            WorldField::Grid(grid) => estimation_grid(config, grid),
            WorldField::Sources(_) => match config.estimation_grid {
                EstimationGrid::Cells { rows, cols } => {
                    GridSpec::over(rows, cols, config.width, config.height)
                }
                EstimationGrid::Native => planning,
            },
        };
        let mut world = World::from_field(field, description, grid, planning, "world.field")?;
        if let Some(lattice) = &config.evaluation_points {
            let points = lattice.points(config.width, config.height);
            let mut truth = vec![0.0; points.len() / 2];
            world.field().values(&points, &mut truth);
            world.evaluation = Some(EvaluationSet { points, truth });
        }
        Ok(world)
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
        let field = SyntheticField {
            sources,
            background: None,
        };
        let description = describe_synthetic(&field);
        World::from_field(
            WorldField::Sources(field),
            description,
            grid,
            grid,
            "world.field",
        )
    }

    fn from_field(
        field: WorldField,
        description: String,
        grid: GridSpec,
        planning: GridSpec,
        key: &str,
    ) -> Result<World, SimError> {
        let centres = grid.centres();
        let mut ground_truth = vec![0.0; grid.len()];
        match &field {
            WorldField::Sources(synthetic) => synthetic.values(&centres, &mut ground_truth),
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
            description,
            grid,
            planning,
            truth,
            evaluation: None,
        })
    }

    /// The field the robot measures.
    pub fn field(&self) -> &dyn Field {
        match &self.field {
            WorldField::Sources(synthetic) => synthetic,
            WorldField::Grid(grid) => grid,
        }
    }

    /// What the field is, in one line, for a record of the trial:
    ///
    /// * a grid or grid-crops world: the file's name, the fixed or drawn indices of its leading
    ///   dimensions in brackets, and the rows and columns of the stored grid it holds, e.g.
    ///   `srtm_N17E073.npy rows 120..210, cols 40..130` or
    ///   `ostia_sst_monthly.nc[time=12] rows 0..18, cols 301..319` (a grid without a crop holds
    ///   every row and column; `, rows flipped` follows when `flip_rows` is set);
    /// * a synthetic world: the number and shape of its sources, e.g. `3 isotropic Gaussian
    ///   sources`, followed, with a background, by its parameters, e.g. `; background: offset
    ///   0.2, trend 0.3 towards 47.1 deg, bump 0.15 at (6012, 2471) m spread 3120 m`.
    pub fn field_description(&self) -> &str {
        &self.description
    }

    /// The Gaussian sources of a synthetic world, `None` for a grid world.
    pub fn sources(&self) -> Option<&[GaussianSource]> {
        match &self.field {
            WorldField::Sources(synthetic) => Some(synthetic.sources.sources()),
            WorldField::Grid(_) => None,
        }
    }

    /// The smooth background of a synthetic world, `None` without one (the default) and for a
    /// grid world.
    pub fn background(&self) -> Option<&SmoothBackground> {
        match &self.field {
            WorldField::Sources(synthetic) => synthetic.background.as_ref(),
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

    /// The evaluation points of `world.evaluation_points` with the truth there, `None`
    /// without them.
    pub fn evaluation_points(&self) -> Option<&EvaluationSet> {
        self.evaluation.as_ref()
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

/// The sources of a synthetic world (ChaCha8, stream 0 of `seed`) and its background, if any
/// (stream [`BACKGROUND_STREAM`] of `seed`).
fn synthetic_field(
    synthetic: &SyntheticConfig,
    extent: Extent,
    seed: u64,
) -> Result<SyntheticField, SimError> {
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
    let sources = sources_config
        .sample(&mut rng)
        .map_err(|source| SimError::Field {
            key: "world.field".into(),
            source,
        })?;
    let background = &synthetic.background;
    let background = if background.is_zero() {
        None
    } else {
        let background_config = SmoothBackgroundConfig {
            extent,
            offset: background.offset,
            trend: background.trend,
            bump: background.bump,
            bump_spread_range: (background.bump_spread[0], background.bump_spread[1]),
        };
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        rng.set_stream(BACKGROUND_STREAM);
        let drawn = background_config
            .sample(&mut rng)
            .map_err(|source| SimError::Field {
                key: "world.field.background".into(),
                source,
            })?;
        Some(drawn)
    };
    Ok(SyntheticField {
        sources,
        background,
    })
}

fn describe_synthetic(field: &SyntheticField) -> String {
    let sources = field.sources.sources();
    let shape = if sources.iter().all(|source| source.aspect == 1.0) {
        "isotropic"
    } else {
        "anisotropic"
    };
    let plural = if sources.len() == 1 { "" } else { "s" };
    let mut text = format!("{} {shape} Gaussian source{plural}", sources.len());
    if let Some(background) = &field.background {
        let bump = background.bump();
        text.push_str(&format!(
            "; background: offset {}, trend {} towards {:.1} deg, bump {} at ({:.0}, {:.0}) m \
             spread {:.0} m",
            background.offset(),
            background.trend(),
            background.direction().to_degrees(),
            bump.amplitude,
            bump.centre_x,
            bump.centre_y,
            bump.spread
        ));
    }
    text
}

/// The stored grid a grid field reads: its file, array and selection (no crop yet).
fn load_stored_grid(config: &GridConfig) -> Result<GridField, SimError> {
    let mut options = LoadOptions::new();
    options.array.clone_from(&config.array);
    options.select.clone_from(&config.select);
    pmcts_env::load_grid_with(&config.path, &options).map_err(|source| SimError::LoadGrid {
        path: config.path.clone(),
        source,
    })
}

/// The one-line description of a grid field (see [`World::field_description`]).
fn describe_grid(config: &GridConfig, stored: &GridField) -> String {
    let name = config.path.file_name().map_or_else(
        || config.path.display().to_string(),
        |name| name.to_string_lossy().into_owned(),
    );
    let selection = if config.select.is_empty() {
        String::new()
    } else {
        let entries: Vec<String> = config
            .select
            .iter()
            .map(|(dimension, index)| format!("{dimension}={index}"))
            .collect();
        format!("[{}]", entries.join(", "))
    };
    let crop = config.crop.unwrap_or(CropConfig {
        row: 0,
        col: 0,
        rows: stored.rows(),
        cols: stored.cols(),
    });
    let flipped = if config.flip_rows {
        ", rows flipped"
    } else {
        ""
    };
    format!(
        "{name}{selection} rows {}..{}, cols {}..{}{flipped}",
        crop.row,
        crop.row + crop.rows,
        crop.col,
        crop.col + crop.cols
    )
}

/// A grid field from its stored grid: cropped, flipped, down-sampled to the estimation grid,
/// normalised and stretched over `extent`, as `config` says.
fn shape_world_grid(
    stored: &GridField,
    config: &GridConfig,
    world: &WorldConfig,
    extent: Extent,
) -> Result<GridField, SimError> {
    let field_error = |key: &str| {
        let key = key.to_owned();
        move |source| SimError::Field { key, source }
    };
    let mut grid = match &config.crop {
        Some(crop) => stored
            .crop(
                crop.row..crop.row + crop.rows,
                crop.col..crop.col + crop.cols,
            )
            .map_err(field_error("world.field.crop"))?,
        None => stored.clone(),
    };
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

/// The grid field of the grid-crops world `world` and its description: the source, time step
/// and position drawn from `seed` (stream [`CROPS_STREAM`]), then the grid path of
/// [`shape_world_grid`] with that crop.
fn draw_grid_crop(
    world: &WorldConfig,
    extent: Extent,
    seed: u64,
) -> Result<(GridField, String), SimError> {
    let FieldConfig::GridCrops(crops) = &world.field else {
        return Err(SimError::config("world.field", "is not a grid_crops field"));
    };
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(CROPS_STREAM);
    let index = uniform_below(&mut rng, crops.sources.len());
    let source = &crops.sources[index];
    let crop_key = if source.crop.is_some() {
        format!("world.field.sources[{index}].crop")
    } else {
        "world.field.crop".to_owned()
    };
    let size = crops.crop_of(index).ok_or_else(|| {
        SimError::config(
            crop_key.as_str(),
            format!("must be given for {}", source.path.display()),
        )
    })?;
    let mut grid_config = GridConfig {
        path: source.path.clone(),
        array: source.array.clone(),
        select: source.select.clone(),
        crop: None,
        normalise: crops.normalise,
        flip_rows: crops.flip_rows,
    };
    if let Some(times) = source.times {
        let time = uniform_below(&mut rng, times);
        grid_config.select.insert("time".to_owned(), time);
    }
    let stored = load_stored_grid(&grid_config)?;
    if size.rows > stored.rows() || size.cols > stored.cols() {
        return Err(SimError::config(
            crop_key,
            format!(
                "{} x {} is larger than {} ({} x {} cells)",
                size.rows,
                size.cols,
                source.path.display(),
                stored.rows(),
                stored.cols()
            ),
        ));
    }
    let draws = CropDraws {
        world,
        extent,
        stored: &stored,
        rows: size.rows,
        cols: size.cols,
        land: crops.land,
        water_disc: crops.water_disc.map(|disc| (disc.x, disc.y, disc.radius)),
    };
    draws.draw(&mut grid_config, &mut rng)
}

/// The position draws of a grid-crops world, once its source and time step are drawn.
struct CropDraws<'a> {
    world: &'a WorldConfig,
    extent: Extent,
    stored: &'a GridField,
    rows: usize,
    cols: usize,
    land: [f64; 2],
    /// `(x, y, radius)`.
    water_disc: Option<(f64, f64, f64)>,
}

impl CropDraws<'_> {
    /// Draws positions until one is accepted: its masked fraction lies in `land` (and is below
    /// 1), its field is observable over the water disc, and its truth has hotspots. Sets
    /// `grid.crop` to it; returns the field and its description.
    fn draw(
        &self,
        grid: &mut GridConfig,
        rng: &mut ChaCha8Rng,
    ) -> Result<(GridField, String), SimError> {
        let [land_min, land_max] = self.land;
        let mut unscorable = 0;
        for _ in 0..MAX_CROP_DRAWS {
            let crop = CropConfig {
                row: uniform_below(rng, self.stored.rows() - self.rows + 1),
                col: uniform_below(rng, self.stored.cols() - self.cols + 1),
                rows: self.rows,
                cols: self.cols,
            };
            let land = masked_fraction(self.stored, crop);
            // A crop with no observable cell cannot be a world, whatever the range allows.
            if !(land_min..=land_max).contains(&land) || land == 1.0 {
                continue;
            }
            grid.crop = Some(crop);
            let field = shape_world_grid(self.stored, grid, self.world, self.extent)?;
            if let Some((x, y, radius)) = self.water_disc
                && !is_disc_observable(&field, x, y, radius)
            {
                continue;
            }
            if !has_hotspots(&field, estimation_grid(self.world, &field)) {
                unscorable += 1;
                continue;
            }
            return Ok((field, describe_grid(grid, self.stored)));
        }
        grid.crop = None;
        Err(self.nothing_accepted(grid, unscorable))
    }

    /// The error naming `world.field.land` when no draw was accepted.
    fn nothing_accepted(&self, grid: &GridConfig, unscorable: usize) -> SimError {
        let [land_min, land_max] = self.land;
        let disc = match self.water_disc {
            Some((x, y, radius)) => format!(" and water over {radius} m around ({x}, {y})"),
            None => String::new(),
        };
        let unscorable = if unscorable > 0 {
            format!(
                " ({unscorable} crops in the range had no hotspot: constant or mostly at their \
                 maximum)"
            )
        } else {
            String::new()
        };
        SimError::config(
            "world.field.land",
            format!(
                "= [{land_min}, {land_max}]: no crop of {} x {} cells of {} has a masked \
                 fraction in that range{disc} and a ground truth with hotspots in \
                 {MAX_CROP_DRAWS} draws{unscorable}",
                self.rows,
                self.cols,
                describe_grid(grid, self.stored)
            ),
        )
    }
}

/// The estimation grid of a world whose field is the grid `field`: an explicit one, else the
/// field's own cells.
fn estimation_grid(world: &WorldConfig, field: &GridField) -> GridSpec {
    let (rows, cols) = match world.estimation_grid {
        EstimationGrid::Cells { rows, cols } => (rows, cols),
        EstimationGrid::Native => (field.rows(), field.cols()),
    };
    GridSpec::over(rows, cols, world.width, world.height)
}

/// Whether the truth of `field` on `grid` can be scored: some observable cell lies strictly
/// above the median (see [`GroundTruth::new`]).
fn has_hotspots(field: &GridField, grid: GridSpec) -> bool {
    let mut truth = vec![0.0; grid.len()];
    Field::values(field, &grid.centres(), &mut truth);
    GroundTruth::new(&truth).is_ok()
}

/// A uniform integer in `0..n` (`n >= 1`), without modulo bias.
fn uniform_below(rng: &mut impl RngCore, n: usize) -> usize {
    let n = n.max(1) as u64;
    // The largest multiple of n that fits: values at or above it are drawn again.
    let zone = u64::MAX - u64::MAX % n;
    loop {
        let value = rng.next_u64();
        if value < zone {
            return (value % n) as usize;
        }
    }
}

/// The fraction of the crop's cells of `stored` that are masked.
fn masked_fraction(stored: &GridField, crop: CropConfig) -> f64 {
    let values = stored.values();
    let cols = stored.cols();
    let masked: usize = (crop.row..crop.row + crop.rows)
        .map(|row| {
            let start = row * cols + crop.col;
            values[start..start + crop.cols]
                .iter()
                .filter(|value| !value.is_finite())
                .count()
        })
        .sum();
    masked as f64 / (crop.rows * crop.cols) as f64
}

/// Whether no masked cell of `grid` meets the closed disc of `radius` around `(x, y)`.
fn is_disc_observable(grid: &GridField, x: f64, y: f64, radius: f64) -> bool {
    let (dx, dy) = grid.cell_size();
    (0..grid.rows()).all(|row| {
        (0..grid.cols()).all(|col| {
            if grid.get(row, col).is_some() {
                return true;
            }
            let Some((centre_x, centre_y)) = grid.cell_centre(row, col) else {
                return true;
            };
            // Distance from the disc's centre to the cell's rectangle.
            let gap_x = ((x - centre_x).abs() - dx / 2.0).max(0.0);
            let gap_y = ((y - centre_y).abs() - dy / 2.0).max(0.0);
            gap_x.hypot(gap_y) > radius
        })
    })
}

/// Points the robot must keep off (land, a no-go zone): a primitive that crosses one is not
/// admissible. A grid [`World`] with masked cells is one; [`CellMask`] is one a robot's operator
/// gives.
///
/// A mask is made of grid cells, each allowed or forbidden whole: [`crate::safety::SafeArea`]
/// reads it once, cell by cell, and checks paths against those cells exactly.
pub trait Mask: Sync + std::fmt::Debug {
    /// Whether the robot may be at, and sample, `(x, y)`.
    fn allows(&self, x: f64, y: f64) -> bool;

    /// The grid on whose cells the mask is constant (points outside it are forbidden to the
    /// robot).
    fn cells(&self) -> GridSpec;
}

impl Mask for World {
    fn allows(&self, x: f64, y: f64) -> bool {
        self.is_observable(x, y)
    }

    fn cells(&self) -> GridSpec {
        self.mask_cells()
    }
}

/// A mask given cell by cell on a grid: `allowed[cell]` for the row-major cells of `grid` (row
/// 0 in the south). [`Mask::allows`] gives a point outside the grid its nearest edge cell; the
/// planner keeps the robot inside the grid ([`crate::safety`]).
#[derive(Clone, Debug, PartialEq)]
pub struct CellMask {
    grid: GridSpec,
    allowed: Vec<bool>,
}

impl CellMask {
    /// The mask of `allowed` (one flag per cell of `grid`, row-major).
    ///
    /// # Errors
    /// [`SimError::InvalidConfig`] (key `mask`) when the lengths differ or no cell is allowed.
    pub fn new(grid: GridSpec, allowed: Vec<bool>) -> Result<CellMask, SimError> {
        if allowed.len() != grid.len() {
            return Err(SimError::config(
                "mask",
                format!(
                    "must hold one flag per cell of its {} x {} grid ({}), got {}",
                    grid.rows,
                    grid.cols,
                    grid.len(),
                    allowed.len()
                ),
            ));
        }
        if !allowed.iter().any(|&a| a) {
            return Err(SimError::config("mask", "allows no cell"));
        }
        Ok(CellMask { grid, allowed })
    }

    /// The grid of the mask.
    pub fn grid(&self) -> GridSpec {
        self.grid
    }
}

impl Mask for CellMask {
    fn allows(&self, x: f64, y: f64) -> bool {
        self.allowed[self.grid.cell_of(x, y)]
    }

    fn cells(&self) -> GridSpec {
        self.grid
    }
}

/// What a decision knows of the robot's surroundings: the planning grid (whose extent is the
/// workspace's) and the points to keep off.
#[derive(Clone, Copy, Debug)]
pub struct Surroundings<'a> {
    /// The planning grid: where variance reduction is scored.
    pub planning: GridSpec,
    /// Points the robot must keep off, if any.
    pub mask: Option<&'a dyn Mask>,
}

impl World {
    /// The planning grid and, for a grid with masked cells, the mask.
    pub fn surroundings(&self) -> Surroundings<'_> {
        Surroundings {
            planning: self.planning_grid(),
            mask: self.has_mask().then_some(self as &dyn Mask),
        }
    }
}
