//! `GridField`: a georeferenced raster with masked cells, bilinear interpolation, crop,
//! down-sampling, normalisation and rasterisation of any `Field`.

use std::fmt;
use std::ops::Range;

use crate::error::{Error, ErrorKind};
use crate::field::{Extent, Field};

/// How the rows of a grid map to the y axis.
///
/// Columns always run west to east: column 0 is at `x_min`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum RowOrder {
    /// Row 0 is the top (north) row, at `y_max`; y decreases with the row index. This is how
    /// images, most DEM and terrain arrays, and a printed matrix read.
    #[default]
    TopToBottom,
    /// Row 0 is the bottom (south) row, at `y_min`; y increases with the row index. This is how
    /// CF NetCDF files with an ascending latitude store their data.
    BottomToTop,
}

/// Where a grid's geometry came from: how the loader placed it (see
/// [`GridField::georeferencing`]).
///
/// It records the file's georeferencing and travels with the grid through
/// [`GridField::crop`], [`GridField::downsample`], normalisation and
/// [`GridField::set_extent`]: a grid laid over [`Extent::PAPER`] still says which file
/// coordinates it was read with.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[non_exhaustive]
pub enum Georeferencing {
    /// No coordinates: the index extent `[0, cols] x [0, rows]`, one unit per cell (`.npy`, CSV,
    /// an npz or NetCDF grid without coordinates, a grid built in memory).
    #[default]
    Index,
    /// A regular grid: 1-D cell-centre coordinates of the columns (`x`, e.g. `lon`) and of the
    /// rows (`y`, e.g. `lat`) set the extent; the names are those of the coordinate arrays or
    /// variables.
    Coordinates {
        /// The column coordinate (longitude).
        x: String,
        /// The row coordinate (latitude).
        y: String,
    },
    /// A curvilinear grid (as ocean models write): 2-D latitude and longitude variables give
    /// each cell its position, which no extent can express, so the grid keeps the index extent
    /// `[0, cols] x [0, rows]`; the names are those of the 2-D variables.
    Curvilinear {
        /// The 2-D latitude variable (e.g. `nav_lat`).
        lat: String,
        /// The 2-D longitude variable (e.g. `nav_lon`).
        lon: String,
    },
}

/// The affine map a normalisation applied: `normalised = (raw - offset) / scale`.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct AffineMap {
    /// Subtracted first (the minimum, or the mean).
    pub offset: f64,
    /// Divided by next (the range, or the standard deviation); never zero.
    pub scale: f64,
}

impl AffineMap {
    /// Maps a raw value to the normalised scale.
    pub fn apply(&self, raw: f64) -> f64 {
        (raw - self.offset) / self.scale
    }

    /// Maps a normalised value back to the raw scale.
    pub fn invert(&self, normalised: f64) -> f64 {
        normalised * self.scale + self.offset
    }
}

/// A regular grid of values over a georeferenced [`Extent`], with masked cells.
///
/// * Storage is row-major; [`GridField::get`]`(row, col)` reads the stored array as it was in
///   the file (row 0 is the first stored row), whatever the geometry says.
/// * Geometry: the extent is split into `rows x cols` equal cells; cell `(row, col)` has its
///   centre at `x = x_min + (col + 0.5) dx` and, with the default [`RowOrder::TopToBottom`],
///   `y = y_max - (row + 0.5) dy` (with [`RowOrder::BottomToTop`], `y = y_min + (row + 0.5) dy`),
///   where `dx = width / cols`, `dy = height / rows`. Without georeferencing the extent is
///   `[0, cols] x [0, rows]` (one unit per cell); [`GridField::set_extent`] changes it, e.g. to
///   [`Extent::PAPER`] to lay a real grid over the paper's 10 km x 10 km workspace.
/// * [`GridField::georeferencing`] records where the geometry came from (1-D coordinates, the
///   index grid of a curvilinear file, or none); loaders set it, derived grids keep it.
/// * Masked cells hold NaN; any non-finite input value becomes a masked cell.
/// * Invariant: at least one row, one column and one observable cell.
///
/// [`Field::value`] interpolates bilinearly between cell centres and holds the edge value in
/// the outer half cell. Masked corners are left out and the remaining weights renormalised; a
/// point is observable exactly when the cell containing it is, so the mask follows cell edges.
#[derive(Clone)]
pub struct GridField {
    rows: usize,
    cols: usize,
    values: Vec<f64>,
    extent: Extent,
    row_order: RowOrder,
    n_masked: usize,
    georeferencing: Georeferencing,
}

impl fmt::Debug for GridField {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("GridField")
            .field("rows", &self.rows)
            .field("cols", &self.cols)
            .field("extent", &self.extent)
            .field("row_order", &self.row_order)
            .field("n_masked", &self.n_masked)
            .field("georeferencing", &self.georeferencing)
            .finish_non_exhaustive()
    }
}

impl GridField {
    /// A grid from row-major `values` (`values[row * cols + col]`), with the index extent
    /// `[0, cols] x [0, rows]` and [`RowOrder::TopToBottom`]. Non-finite values become masked.
    ///
    /// # Errors
    /// [`ErrorKind::EmptyGrid`] for zero rows or columns, [`ErrorKind::ShapeMismatch`] when
    /// `values.len() != rows * cols`, [`ErrorKind::AllMasked`] when no value is finite.
    pub fn new(rows: usize, cols: usize, values: Vec<f64>) -> Result<Self, Error> {
        let extent = index_extent(rows, cols);
        Self::from_parts(rows, cols, values, extent, RowOrder::TopToBottom)
    }

    pub(crate) fn from_parts(
        rows: usize,
        cols: usize,
        mut values: Vec<f64>,
        extent: Extent,
        row_order: RowOrder,
    ) -> Result<Self, Error> {
        if rows == 0 || cols == 0 {
            return Err(ErrorKind::EmptyGrid { rows, cols }.into());
        }
        if rows.checked_mul(cols) != Some(values.len()) {
            return Err(ErrorKind::ShapeMismatch {
                rows,
                cols,
                len: values.len(),
            }
            .into());
        }
        extent.validate()?;
        let mut n_masked = 0;
        for value in &mut values {
            if !value.is_finite() {
                *value = f64::NAN;
                n_masked += 1;
            }
        }
        if n_masked == values.len() {
            return Err(ErrorKind::AllMasked { rows, cols }.into());
        }
        Ok(Self {
            rows,
            cols,
            values,
            extent,
            row_order,
            n_masked,
            georeferencing: Georeferencing::Index,
        })
    }

    /// Samples `field` at the cell centres of a `rows x cols` grid over the field's own extent
    /// (the evaluation grid of an experiment). The result has [`RowOrder::TopToBottom`], and its
    /// [`Field::value`] at a cell centre equals `field.value` there.
    ///
    /// # Errors
    /// As [`GridField::rasterise_within`].
    pub fn rasterise<F: Field + ?Sized>(
        field: &F,
        rows: usize,
        cols: usize,
    ) -> Result<Self, Error> {
        Self::rasterise_within(field, field.extent(), rows, cols)
    }

    /// Samples `field` at the cell centres of a `rows x cols` grid laid over `extent`.
    ///
    /// # Errors
    /// [`ErrorKind::InvalidExtent`], [`ErrorKind::EmptyGrid`] for zero rows or columns,
    /// [`ErrorKind::InvalidParameter`] when `rows * cols` overflows, [`ErrorKind::AllMasked`]
    /// when the field is masked at every centre.
    pub fn rasterise_within<F: Field + ?Sized>(
        field: &F,
        extent: Extent,
        rows: usize,
        cols: usize,
    ) -> Result<Self, Error> {
        extent.validate()?;
        if rows == 0 || cols == 0 {
            return Err(ErrorKind::EmptyGrid { rows, cols }.into());
        }
        let n_cells = rows
            .checked_mul(cols)
            .filter(|n| n.checked_mul(2).is_some())
            .ok_or(ErrorKind::InvalidParameter {
                name: "rows * cols",
                value: rows as f64 * cols as f64,
                expected: "a cell count that fits in memory",
            })?;
        // The geometry of the result, filled with the field's values at its cell centres.
        let mut grid = Self {
            rows,
            cols,
            values: vec![0.0; n_cells],
            extent,
            row_order: RowOrder::TopToBottom,
            n_masked: 0,
            georeferencing: Georeferencing::Index,
        };
        let centres = grid.cell_centres();
        field.values(&centres, &mut grid.values);
        Self::from_parts(rows, cols, grid.values, extent, RowOrder::TopToBottom)
    }

    /// Number of rows.
    pub fn rows(&self) -> usize {
        self.rows
    }

    /// Number of columns.
    pub fn cols(&self) -> usize {
        self.cols
    }

    /// The stored value at `(row, col)`; `None` for a masked cell or an index out of range.
    /// Row 0 is the first row of the stored array.
    pub fn get(&self, row: usize, col: usize) -> Option<f64> {
        if row >= self.rows || col >= self.cols {
            return None;
        }
        let value = self.values[row * self.cols + col];
        value.is_finite().then_some(value)
    }

    /// All stored values, row-major, NaN for masked cells.
    ///
    /// This inherent method shadows the batch query [`Field::values`]; call that one as
    /// `Field::values(&grid, xy, out)`.
    pub fn values(&self) -> &[f64] {
        &self.values
    }

    /// Number of masked cells.
    pub fn n_masked(&self) -> usize {
        self.n_masked
    }

    /// Number of observable cells (at least one).
    pub fn n_observable(&self) -> usize {
        self.values.len() - self.n_masked
    }

    /// The georeferenced extent.
    pub fn extent(&self) -> Extent {
        self.extent
    }

    /// Lays the grid over `extent` (the values stay as they are).
    ///
    /// # Errors
    /// [`ErrorKind::InvalidExtent`] for non-finite or empty bounds; the grid is unchanged.
    pub fn set_extent(&mut self, extent: Extent) -> Result<(), Error> {
        extent.validate()?;
        self.extent = extent;
        Ok(())
    }

    /// [`GridField::set_extent`] in builder form.
    ///
    /// # Errors
    /// As [`GridField::set_extent`].
    pub fn with_extent(mut self, extent: Extent) -> Result<Self, Error> {
        self.set_extent(extent)?;
        Ok(self)
    }

    /// How rows map to y.
    pub fn row_order(&self) -> RowOrder {
        self.row_order
    }

    /// Reinterprets which way rows run (the values stay as they are). To reorder the values
    /// instead, use [`GridField::flip_rows`].
    pub fn set_row_order(&mut self, row_order: RowOrder) {
        self.row_order = row_order;
    }

    /// How the loader georeferenced the grid: from 1-D coordinates, on the index grid of a
    /// curvilinear file, or not at all ([`Georeferencing::Index`], also for grids built in
    /// memory).
    pub fn georeferencing(&self) -> &Georeferencing {
        &self.georeferencing
    }

    /// Records how the grid was georeferenced (the values and the extent stay as they are).
    pub fn set_georeferencing(&mut self, georeferencing: Georeferencing) {
        self.georeferencing = georeferencing;
    }

    /// [`GridField::set_georeferencing`] in builder form.
    #[must_use]
    pub fn with_georeferencing(mut self, georeferencing: Georeferencing) -> Self {
        self.set_georeferencing(georeferencing);
        self
    }

    /// `(dx, dy)`: the width and height of one cell.
    pub fn cell_size(&self) -> (f64, f64) {
        (
            self.extent.width() / self.cols as f64,
            self.extent.height() / self.rows as f64,
        )
    }

    /// The centre `(x, y)` of cell `(row, col)`, or `None` out of range.
    pub fn cell_centre(&self, row: usize, col: usize) -> Option<(f64, f64)> {
        (row < self.rows && col < self.cols).then(|| (self.centre_x(col), self.centre_y(row)))
    }

    /// Every cell centre, row-major like [`GridField::values`], interleaved `x0, y0, x1, y1, ...`
    /// (the layout [`Field::values`] takes).
    pub fn cell_centres(&self) -> Vec<f64> {
        let mut xy = Vec::with_capacity(2 * self.rows * self.cols);
        for row in 0..self.rows {
            let y = self.centre_y(row);
            for col in 0..self.cols {
                xy.push(self.centre_x(col));
                xy.push(y);
            }
        }
        xy
    }

    /// The `(row, col)` of the cell containing `(x, y)`, or `None` outside the extent. A point
    /// on an edge shared by two cells belongs to the one with the larger x (columns) and, for
    /// rows, the one further along the row order; the outer edges belong to the edge cells.
    pub fn cell_at(&self, x: f64, y: f64) -> Option<(usize, usize)> {
        if !self.extent.contains(x, y) {
            return None;
        }
        let (dx, dy) = self.cell_size();
        let col = ((x - self.extent.x_min) / dx).floor();
        let along = match self.row_order {
            RowOrder::TopToBottom => (self.extent.y_max - y) / dy,
            RowOrder::BottomToTop => (y - self.extent.y_min) / dy,
        };
        let row = along.floor();
        Some((clamp_index(row, self.rows), clamp_index(col, self.cols)))
    }

    /// `(min, max)` over the observable cells.
    pub fn value_range(&self) -> (f64, f64) {
        self.observable()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
                (lo.min(v), hi.max(v))
            })
    }

    /// Mean over the observable cells.
    pub fn mean(&self) -> f64 {
        self.observable().sum::<f64>() / self.n_observable() as f64
    }

    /// The sub-grid of rows `row_range` and columns `col_range` (index window), with the extent
    /// of those cells and the same row order.
    ///
    /// # Errors
    /// [`ErrorKind::InvalidWindow`] for an empty window or one that reaches past the grid,
    /// [`ErrorKind::AllMasked`] when every cell in the window is masked.
    pub fn crop(&self, row_range: Range<usize>, col_range: Range<usize>) -> Result<Self, Error> {
        let fits = row_range.start < row_range.end
            && row_range.end <= self.rows
            && col_range.start < col_range.end
            && col_range.end <= self.cols;
        if !fits {
            return Err(ErrorKind::InvalidWindow {
                row_range,
                col_range,
                rows: self.rows,
                cols: self.cols,
            }
            .into());
        }
        let mut values = Vec::with_capacity(row_range.len() * col_range.len());
        for row in row_range.clone() {
            let start = row * self.cols;
            values.extend_from_slice(&self.values[start + col_range.start..start + col_range.end]);
        }
        let extent = self.sub_extent(&row_range, &col_range);
        Self::from_parts(
            row_range.len(),
            col_range.len(),
            values,
            extent,
            self.row_order,
        )
        .map(|grid| grid.with_georeferencing(self.georeferencing.clone()))
    }

    /// The sub-grid of the cells whose centres lie in `window` (coordinate window, closed).
    ///
    /// # Errors
    /// [`ErrorKind::InvalidExtent`] for a bad window, [`ErrorKind::EmptyWindow`] when it holds
    /// no cell centre, [`ErrorKind::AllMasked`] when every cell in it is masked.
    pub fn crop_to(&self, window: &Extent) -> Result<Self, Error> {
        window.validate()?;
        let col_range = matching_range(self.cols, |col| {
            let x = self.centre_x(col);
            x >= window.x_min && x <= window.x_max
        });
        let row_range = matching_range(self.rows, |row| {
            let y = self.centre_y(row);
            y >= window.y_min && y <= window.y_max
        });
        match (row_range, col_range) {
            (Some(row_range), Some(col_range)) => self.crop(row_range, col_range),
            _ => Err(ErrorKind::EmptyWindow {
                x_min: window.x_min,
                x_max: window.x_max,
                y_min: window.y_min,
                y_max: window.y_max,
            }
            .into()),
        }
    }

    /// Block means: each output cell is the mean of the observable cells of a
    /// `block_rows x block_cols` block (masked cells are ignored; a block with no observable
    /// cell is masked). `downsample(10, 10)` turns the paper's 300 x 300 CDOM grid into 30 x 30.
    ///
    /// Sizes that are not multiples of the block: the trailing rows and columns (the highest
    /// indices) that do not fill a whole block are dropped, and the extent shrinks to the cells
    /// kept, so the result is still a regular grid with exact georeferencing.
    ///
    /// # Errors
    /// [`ErrorKind::InvalidBlock`] for a zero block or one larger than the grid,
    /// [`ErrorKind::AllMasked`] when every block is masked.
    pub fn downsample(&self, block_rows: usize, block_cols: usize) -> Result<Self, Error> {
        if block_rows == 0 || block_cols == 0 || block_rows > self.rows || block_cols > self.cols {
            return Err(ErrorKind::InvalidBlock {
                block_rows,
                block_cols,
                rows: self.rows,
                cols: self.cols,
            }
            .into());
        }
        let out_rows = self.rows / block_rows;
        let out_cols = self.cols / block_cols;
        let mut values = Vec::with_capacity(out_rows * out_cols);
        for out_row in 0..out_rows {
            for out_col in 0..out_cols {
                let mut sum = 0.0;
                let mut count = 0_usize;
                for row in out_row * block_rows..(out_row + 1) * block_rows {
                    let start = row * self.cols + out_col * block_cols;
                    for &value in &self.values[start..start + block_cols] {
                        if value.is_finite() {
                            sum += value;
                            count += 1;
                        }
                    }
                }
                values.push(if count == 0 {
                    f64::NAN
                } else {
                    sum / count as f64
                });
            }
        }
        let extent = self.sub_extent(&(0..out_rows * block_rows), &(0..out_cols * block_cols));
        Self::from_parts(out_rows, out_cols, values, extent, self.row_order)
            .map(|grid| grid.with_georeferencing(self.georeferencing.clone()))
    }

    /// Rescales the observable values to `[0, 1]` (min to 0, max to 1) and returns the map
    /// applied. A constant grid becomes all zeros (scale 1).
    pub fn normalise_min_max(&mut self) -> AffineMap {
        let (min, max) = self.value_range();
        let range = max - min;
        let map = AffineMap {
            offset: min,
            scale: if range > 0.0 && range.is_finite() {
                range
            } else {
                1.0
            },
        };
        self.apply_map(map);
        map
    }

    /// Rescales the observable values to mean 0 and (population) standard deviation 1 and
    /// returns the map applied. A constant grid becomes all zeros (scale 1).
    pub fn normalise_z_score(&mut self) -> AffineMap {
        let mean = self.mean();
        let variance =
            self.observable().map(|v| (v - mean).powi(2)).sum::<f64>() / self.n_observable() as f64;
        let std_dev = variance.sqrt();
        let map = AffineMap {
            offset: mean,
            scale: if std_dev > 0.0 && std_dev.is_finite() {
                std_dev
            } else {
                1.0
            },
        };
        self.apply_map(map);
        map
    }

    /// Reverses the order of the stored rows (row `r` becomes row `rows - 1 - r`), keeping the
    /// extent and row order: the picture is mirrored north-south. Use it to bring data stored
    /// south-up (first row = southernmost) into the default [`RowOrder::TopToBottom`]; to keep
    /// the values and change only the geometry, use [`GridField::set_row_order`].
    pub fn flip_rows(&mut self) {
        for row in 0..self.rows / 2 {
            let other = self.rows - 1 - row;
            let (head, tail) = self.values.split_at_mut(other * self.cols);
            head[row * self.cols..(row + 1) * self.cols].swap_with_slice(&mut tail[..self.cols]);
        }
    }

    fn apply_map(&mut self, map: AffineMap) {
        for value in &mut self.values {
            if value.is_finite() {
                *value = map.apply(*value);
                if !value.is_finite() {
                    // Cannot happen for a finite offset and a non-zero scale of finite values,
                    // but an overflow must not silently unmask or mis-count a cell.
                    *value = 0.0;
                }
            }
        }
    }

    fn observable(&self) -> impl Iterator<Item = f64> + '_ {
        self.values.iter().copied().filter(|v| v.is_finite())
    }

    fn centre_x(&self, col: usize) -> f64 {
        let (dx, _) = self.cell_size();
        self.extent.x_min + (col as f64 + 0.5) * dx
    }

    fn centre_y(&self, row: usize) -> f64 {
        let (_, dy) = self.cell_size();
        match self.row_order {
            RowOrder::TopToBottom => self.extent.y_max - (row as f64 + 0.5) * dy,
            RowOrder::BottomToTop => self.extent.y_min + (row as f64 + 0.5) * dy,
        }
    }

    /// The extent covered by the cells of a row and column window.
    fn sub_extent(&self, row_range: &Range<usize>, col_range: &Range<usize>) -> Extent {
        let e = &self.extent;
        let x_min = edge(e.x_min, e.x_max, col_range.start, self.cols);
        let x_max = edge(e.x_min, e.x_max, col_range.end, self.cols);
        let (y_min, y_max) = match self.row_order {
            RowOrder::TopToBottom => (
                edge(e.y_max, e.y_min, row_range.end, self.rows),
                edge(e.y_max, e.y_min, row_range.start, self.rows),
            ),
            RowOrder::BottomToTop => (
                edge(e.y_min, e.y_max, row_range.start, self.rows),
                edge(e.y_min, e.y_max, row_range.end, self.rows),
            ),
        };
        Extent {
            x_min,
            x_max,
            y_min,
            y_max,
        }
    }

    /// Bilinear interpolation between cell centres (see the type's documentation).
    fn interpolate(&self, x: f64, y: f64) -> f64 {
        let Some((row, col)) = self.cell_at(x, y) else {
            return f64::NAN;
        };
        if !self.values[row * self.cols + col].is_finite() {
            return f64::NAN;
        }
        let (dx, dy) = self.cell_size();
        let along_x = (x - self.extent.x_min) / dx - 0.5;
        let along_rows = match self.row_order {
            RowOrder::TopToBottom => (self.extent.y_max - y) / dy - 0.5,
            RowOrder::BottomToTop => (y - self.extent.y_min) / dy - 0.5,
        };
        let (col0, col1, t_col) = bracket(along_x, self.cols);
        let (row0, row1, t_row) = bracket(along_rows, self.rows);
        let corners = [
            (row0, col0, (1.0 - t_row) * (1.0 - t_col)),
            (row0, col1, (1.0 - t_row) * t_col),
            (row1, col0, t_row * (1.0 - t_col)),
            (row1, col1, t_row * t_col),
        ];
        let mut weighted_sum = 0.0;
        let mut weight_sum = 0.0;
        let mut any_masked = false;
        for (r, c, weight) in corners {
            let value = self.values[r * self.cols + c];
            if value.is_finite() {
                weighted_sum += weight * value;
                weight_sum += weight;
            } else if weight > 0.0 {
                any_masked = true;
            }
        }
        if any_masked {
            weighted_sum / weight_sum
        } else {
            weighted_sum
        }
    }
}

impl Field for GridField {
    fn value(&self, x: f64, y: f64) -> f64 {
        self.interpolate(x, y)
    }

    fn extent(&self) -> Extent {
        self.extent
    }

    fn is_observable(&self, x: f64, y: f64) -> bool {
        self.cell_at(x, y)
            .is_some_and(|(row, col)| self.values[row * self.cols + col].is_finite())
    }
}

/// `[0, cols] x [0, rows]`.
pub(crate) fn index_extent(rows: usize, cols: usize) -> Extent {
    Extent {
        x_min: 0.0,
        x_max: cols.max(1) as f64,
        y_min: 0.0,
        y_max: rows.max(1) as f64,
    }
}

/// The coordinate of edge `index` of `n` equal cells from `from` to `to`, exact at both ends.
fn edge(from: f64, to: f64, index: usize, n: usize) -> f64 {
    if index == 0 {
        from
    } else if index == n {
        to
    } else {
        from + (to - from) * (index as f64 / n as f64)
    }
}

/// Index of the cell at continuous position `along` (cells of unit size), clamped to `0..n`.
fn clamp_index(along: f64, n: usize) -> usize {
    if along <= 0.0 {
        0
    } else {
        (along as usize).min(n - 1)
    }
}

/// The two centres around continuous centre coordinate `along` and the weight of the second.
fn bracket(along: f64, n: usize) -> (usize, usize, f64) {
    let clamped = along.clamp(0.0, (n - 1) as f64);
    let first = (clamped.floor() as usize).min(n - 1);
    let second = (first + 1).min(n - 1);
    (first, second, clamped - first as f64)
}

/// The contiguous range of indices in `0..n` that satisfy `inside` (which must hold on one run).
fn matching_range(n: usize, inside: impl Fn(usize) -> bool) -> Option<Range<usize>> {
    let start = (0..n).find(|&i| inside(i))?;
    let end = (start..n).find(|&i| !inside(i)).unwrap_or(n);
    Some(start..end)
}
