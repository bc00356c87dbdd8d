//! [`SequentialConditioner`]: the scratch that scores candidate samples against a frozen
//! [`GridPosterior`] one at a time, inside the tree search, and [`ConditionerSegment`], the
//! candidates it saves so that a common prefix can be extended again without recomputing them.

use alloc::vec::Vec;

use crate::error::GpError;
use crate::exact::{check_noise, check_points};
use crate::grid::row_update::{
    MAX_CHUNK, NewRow, RowScratch, condition_row, condition_row_squared_norm,
    condition_rows_squared_norms,
};
use crate::grid::{ConditionedCovariance, GridPosterior};

/// A candidate of a [`SequentialConditioner`]: a grid index, or the slot of an arbitrary point.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Candidate {
    /// Evaluation point `index` of the posterior's grid.
    Grid(usize),
    /// The conditioner's arbitrary point number `slot` (its rows sit at that slot).
    Point(usize),
}

/// Scratch for "how much grid variance would these candidate samples remove?", conditioned
/// one candidate at a time on a frozen [`GridPosterior`].
///
/// After candidates `c_1..c_j`, the grid covariance is
/// `Sigma - Sigma(G, C) (Sigma(C, C) + N)^-1 Sigma(C, G)`. The scratch keeps the Cholesky
/// factor `R` of the noisy `j x j` block and `U = R^-1 Sigma(C, G)` row by row, so adding
/// candidate `j` costs `O(j m)` for a grid index and `O(n^2 + n m + j m)` for an arbitrary
/// point (`O(M^2 + M m + j m)` on a sparse posterior), and returns `||u_j||^2`: the variance
/// it removes, summed over the `m` grid points (target units). The returns of one sequence add
/// up to the total reduction of the set. [`SequentialConditioner::reset`] empties it without
/// freeing memory; repeated candidates are fine while the noise is positive.
///
/// On a sparse posterior the candidates condition the VFE posterior process itself
/// (`Sigma(G, x)` includes the part of `k` the inducing points do not explain), whereas
/// [`GridPosterior::observe_point`] later absorbs the real sample through the inducing
/// variables only; the two agree when the inducing points cover the candidates well.
///
/// ```
/// use pmcts_gp::{ExactGp, FitOptions, GridPosterior, Kernel, KernelKind, SequentialConditioner};
/// let kernel = Kernel::isotropic(KernelKind::Rbf, 1.0, 1.5).unwrap();
/// let gp = ExactGp::fit(kernel, 0.01, &[0.0, 0.0], 2, &[0.1], FitOptions::default()).unwrap();
/// let grid: Vec<f64> = (0..100).flat_map(|i| [(i % 10) as f64, (i / 10) as f64]).collect();
/// let posterior = GridPosterior::new(&gp, &grid).unwrap();
/// let mut scratch = SequentialConditioner::with_capacity(&posterior, 32);
/// for _iteration in 0..3 {
///     scratch.reset();
///     let mut gain = 0.0;
///     for cell in [44, 45, 55, 45] {              // grid cells along a trajectory
///         gain += scratch.add_grid_point(cell).unwrap();
///     }
///     gain += scratch.add_point(&[7.5, 2.5]).unwrap(); // a sample between cells
///     assert!((gain - scratch.total_reduction()).abs() < 1e-12);
/// }
/// ```
#[derive(Clone, Debug)]
pub struct SequentialConditioner<'a> {
    posterior: &'a GridPosterior,
    /// The covariance the candidates are conditioned on, `m x m` column-major: the
    /// posterior's own, or a [`ConditionedCovariance`] of it.
    covariance: &'a [f64],
    /// The covariance is a [`ConditionedCovariance`] (arbitrary points are then refused).
    planned: bool,
    noise_variance: f64,
    candidates: Vec<Candidate>,
    /// Packed lower-triangular `R`: row `j` at `j (j + 1) / 2`.
    factor: Vec<f64>,
    /// Rows `u_j` of `U`, `m` values each: the first `len() m` values are the rows; the buffer
    /// is never shortened, so that a new row is written in place without first being
    /// initialised.
    rows: Vec<f64>,
    /// Per arbitrary point: the row [`GridPosterior::posterior_at`] writes, `L^-1 k(X, x)`
    /// (`n` values, exact) or `[a, L_B^-1 a]` with `a = L_uu^-1 k(Z, x)` (`2 M`, sparse).
    point_whitened: Vec<f64>,
    /// Per arbitrary point: `Sigma(G, x)` (`m` values).
    point_cross: Vec<f64>,
    /// Per arbitrary point: coordinates.
    point_coords: Vec<f64>,
    n_points: usize,
    solve: Vec<f64>,
    /// Scratch of the row update.
    scratch: RowScratch,
    /// Scratch of [`add_grid_points`](Self::add_grid_points): the grid index, pivot and
    /// position in the call of each candidate it adds.
    accepted: Vec<(usize, f64, usize)>,
    total: f64,
    /// `totals[k]`: the total reduction after candidate `k` (so that a truncation restores the
    /// running total bit for bit).
    totals: Vec<f64>,
    /// The grid points whose variance reductions count (`None`: all of them).
    gain_points: Option<&'a [bool]>,
    /// Work since construction (not reset): candidates added, and the `j m` multiply-adds of
    /// their row updates.
    work: ConditionerWork,
}

/// The work a [`SequentialConditioner`] did since it was made, for cost models: the row update
/// of candidate `j` (0-based, after `j` others) over `m` grid points reads `j m` values of the
/// earlier rows and does `j m` fused multiply-adds, the part of its cost that grows with the
/// trajectory (the rest, `O(m + j^2)`, is the column, the scaling, the norm and the solve).
/// Candidates added together ([`SequentialConditioner::add_grid_points`]) can share the reads:
/// the earlier rows are needed once for all of them, and the rows among them need not leave the
/// registers.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct ConditionerWork {
    /// Candidates added (grid indices and arbitrary points), including any whose update failed
    /// after its row was computed.
    pub candidates: u64,
    /// Multiply-adds of the row updates, `sum_j j m`.
    pub row_multiply_adds: u64,
    /// The values of earlier rows the row updates must read at least: `j m` for a candidate
    /// added alone after `j` others, and `j m` once for a call of
    /// [`add_grid_points`](SequentialConditioner::add_grid_points) that starts after `j`
    /// candidates, whatever their number (the lower bound of the loads; the kernel reads the
    /// earlier rows once per two of the call's candidates).
    pub shared_row_reads: u64,
}

/// The candidates a [`SequentialConditioner`] added after a given prefix, saved so that the same
/// prefix can later be extended by them again without recomputing them
/// ([`SequentialConditioner::segment_from`], [`SequentialConditioner::extend_from_segment`]).
///
/// Replaying a segment gives bit for bit the state that adding its candidates again would give:
/// a tree search can keep one segment per tree edge, truncate the conditioner to the common
/// prefix of two paths ([`SequentialConditioner::truncate`]) and replay the rest. Memory: `k m`
/// values for `k` candidates over `m` grid points (plus `n + m` per arbitrary point, or
/// `2 M + m` on a sparse posterior).
#[derive(Clone, Debug, PartialEq)]
pub struct ConditionerSegment {
    /// Candidates before the segment.
    start: usize,
    /// Arbitrary points before the segment.
    points_before: usize,
    /// The running total before the segment.
    total_before: f64,
    m: usize,
    candidates: Vec<Candidate>,
    factor: Vec<f64>,
    rows: Vec<f64>,
    point_whitened: Vec<f64>,
    point_cross: Vec<f64>,
    point_coords: Vec<f64>,
    totals: Vec<f64>,
}

impl ConditionerSegment {
    /// Number of candidates in the segment.
    pub fn len(&self) -> usize {
        self.candidates.len()
    }

    /// True when the segment holds no candidate.
    pub fn is_empty(&self) -> bool {
        self.candidates.is_empty()
    }

    /// Number of candidates of the prefix the segment extends.
    pub fn start(&self) -> usize {
        self.start
    }

    /// The variance the segment's candidates remove given the prefix (target units).
    pub fn reduction(&self) -> f64 {
        self.totals
            .last()
            .map_or(0.0, |total| total - self.total_before)
    }

    /// Bytes the segment holds (its values; not counting the struct itself).
    pub fn heap_bytes(&self) -> usize {
        let values = self.factor.len()
            + self.rows.len()
            + self.point_whitened.len()
            + self.point_cross.len()
            + self.point_coords.len()
            + self.totals.len();
        values * size_of::<f64>() + self.candidates.len() * size_of::<Candidate>()
    }
}

impl<'a> SequentialConditioner<'a> {
    /// A scratch for `posterior` with room for `capacity` candidates before it allocates.
    /// Candidates use the posterior's default noise variance.
    pub fn with_capacity(posterior: &'a GridPosterior, capacity: usize) -> Self {
        let m = posterior.n_points();
        SequentialConditioner {
            posterior,
            covariance: &posterior.covariance,
            planned: false,
            noise_variance: posterior.noise_variance(),
            candidates: Vec::with_capacity(capacity),
            factor: Vec::with_capacity(capacity * (capacity + 1) / 2),
            rows: Vec::with_capacity(capacity * m),
            point_whitened: Vec::new(),
            point_cross: Vec::new(),
            point_coords: Vec::new(),
            n_points: 0,
            solve: Vec::with_capacity(capacity),
            scratch: RowScratch::default(),
            accepted: Vec::new(),
            total: 0.0,
            totals: Vec::with_capacity(capacity),
            gain_points: None,
            work: ConditionerWork::default(),
        }
    }

    /// A scratch for `posterior` whose candidates are conditioned on `planned` as well (the
    /// posterior's covariance conditioned on planned observations,
    /// [`GridPosterior::condition_covariance`]): a candidate's gain is then the variance it
    /// removes given the samples taken and the ones planned. Only grid candidates
    /// ([`add_grid_point`](Self::add_grid_point)) can be added.
    ///
    /// # Errors
    /// [`GpError::DimensionMismatch`] when `planned` was not built over a grid of the
    /// posterior's size.
    pub fn over_planned(
        posterior: &'a GridPosterior,
        planned: &'a ConditionedCovariance,
        capacity: usize,
    ) -> Result<Self, GpError> {
        GpError::check_length(posterior.n_points(), planned.n_points())?;
        let mut scratch = SequentialConditioner::with_capacity(posterior, capacity);
        scratch.covariance = planned.values();
        scratch.planned = true;
        Ok(scratch)
    }

    /// The rows `u_j` of the candidates so far, `m` values each (and stale values after them).
    pub(crate) fn rows(&self) -> &[f64] {
        &self.rows
    }

    /// Counts the variance reduction of the grid points where `points` is true only (`None`:
    /// all points, the default), e.g. the cells of a planning grid a robot may enter, so that
    /// variance removed on land adds nothing. Conditioning itself is unchanged: every grid
    /// point's posterior is still updated, only the sum that a gain reports is restricted.
    /// Empties the scratch, whose totals were counted under the previous rule.
    ///
    /// # Errors
    /// [`GpError::DimensionMismatch`] when `points` does not hold
    /// one entry per grid point; the scratch is then unchanged.
    pub fn set_gain_points(&mut self, points: Option<&'a [bool]>) -> Result<(), GpError> {
        if let Some(points) = points {
            GpError::check_length(self.posterior.n_points(), points.len())?;
        }
        self.reset();
        self.gain_points = points;
        Ok(())
    }

    /// Sets the noise variance of the candidates that follow (GP units).
    pub fn set_noise_variance(&mut self, noise_variance: f64) -> Result<(), GpError> {
        check_noise(noise_variance)?;
        self.noise_variance = noise_variance;
        Ok(())
    }

    /// Empties the scratch (keeps its memory).
    pub fn reset(&mut self) {
        self.candidates.clear();
        self.factor.clear();
        self.point_whitened.clear();
        self.point_cross.clear();
        self.point_coords.clear();
        self.n_points = 0;
        self.total = 0.0;
        self.totals.clear();
    }

    /// Keeps the first `len` candidates and drops the rest (no-op when `len >= self.len()`):
    /// the state is then bit for bit the one after those `len` candidates. `O(1)` work. The
    /// noise variance set for the next candidates ([`set_noise_variance`](Self::set_noise_variance))
    /// is a setting, not part of that state, and stays as it is.
    pub fn truncate(&mut self, len: usize) {
        if len >= self.len() {
            return;
        }
        if len == 0 {
            self.reset();
            return;
        }
        let points = self.candidates[..len]
            .iter()
            .filter(|candidate| matches!(candidate, Candidate::Point(_)))
            .count();
        let (n, m, dim) = (
            self.posterior.point_row_len(),
            self.posterior.n_points(),
            self.posterior.dim(),
        );
        self.candidates.truncate(len);
        self.factor.truncate(len * (len + 1) / 2);
        self.point_whitened.truncate(points * n);
        self.point_cross.truncate(points * m);
        self.point_coords.truncate(points * dim);
        self.n_points = points;
        self.totals.truncate(len);
        self.total = self.totals[len - 1];
    }

    /// Saves the candidates from `start` on (`start <= self.len()`, else the segment is empty)
    /// so that [`extend_from_segment`](Self::extend_from_segment) can replay them on the same
    /// first `start` candidates. Copies `O((len - start) m)` values.
    pub fn segment_from(&self, start: usize) -> ConditionerSegment {
        let (n, m, dim) = (
            self.posterior.point_row_len(),
            self.posterior.n_points(),
            self.posterior.dim(),
        );
        let start = start.min(self.len());
        let points_before = self.candidates[..start]
            .iter()
            .filter(|candidate| matches!(candidate, Candidate::Point(_)))
            .count();
        ConditionerSegment {
            start,
            points_before,
            total_before: if start == 0 {
                0.0
            } else {
                self.totals[start - 1]
            },
            m,
            candidates: self.candidates[start..].to_vec(),
            factor: self.factor[start * (start + 1) / 2..].to_vec(),
            rows: self.rows[start * m..self.len() * m].to_vec(),
            point_whitened: self.point_whitened[points_before * n..].to_vec(),
            point_cross: self.point_cross[points_before * m..].to_vec(),
            point_coords: self.point_coords[points_before * dim..].to_vec(),
            totals: self.totals[start..].to_vec(),
        }
    }

    /// Appends the candidates of `segment`, saved by [`segment_from`](Self::segment_from) on a
    /// conditioner of the same posterior after the same first `segment.start()` candidates;
    /// the state is then bit for bit the one adding those candidates again would give.
    /// Copies `O(len m)` values instead of the `O(len j m)` work of adding them.
    ///
    /// # Errors
    /// [`GpError::DimensionMismatch`] when this conditioner does not hold exactly
    /// `segment.start()` candidates (and as many arbitrary points as the segment's prefix), or
    /// when the segment was saved over a grid of another size. Whether the prefix holds the
    /// same candidates is the caller's to keep; a running total that differs from the
    /// segment's prefix total is reported as a mismatch too.
    pub fn extend_from_segment(&mut self, segment: &ConditionerSegment) -> Result<(), GpError> {
        GpError::check_length(segment.start, self.len())?;
        GpError::check_length(segment.points_before, self.n_points)?;
        GpError::check_length(segment.m, self.posterior.n_points())?;
        if segment.total_before.to_bits() != self.total.to_bits() {
            return Err(GpError::DimensionMismatch {
                expected: segment.start,
                found: self.len(),
            });
        }
        let start = self.len() * segment.m;
        let end = start + segment.rows.len();
        if self.rows.len() < end {
            self.rows.resize(end, 0.0);
        }
        self.rows[start..end].copy_from_slice(&segment.rows);
        self.candidates.extend_from_slice(&segment.candidates);
        self.factor.extend_from_slice(&segment.factor);
        self.point_whitened
            .extend_from_slice(&segment.point_whitened);
        self.point_cross.extend_from_slice(&segment.point_cross);
        self.point_coords.extend_from_slice(&segment.point_coords);
        self.n_points += segment
            .candidates
            .iter()
            .filter(|candidate| matches!(candidate, Candidate::Point(_)))
            .count();
        self.totals.extend_from_slice(&segment.totals);
        if let Some(&total) = segment.totals.last() {
            self.total = total;
        }
        Ok(())
    }

    /// The work done since the scratch was made (kept across resets).
    pub fn work(&self) -> ConditionerWork {
        self.work
    }

    /// Number of candidates added since the last reset.
    pub fn len(&self) -> usize {
        self.candidates.len()
    }

    /// True when no candidate was added since the last reset.
    pub fn is_empty(&self) -> bool {
        self.candidates.is_empty()
    }

    /// Sum of the variance reductions of the candidates added so far (target units).
    pub fn total_reduction(&self) -> f64 {
        self.total
    }

    /// Variance at grid point `index` given the frozen posterior and the candidates so far
    /// (target units), `O(j)`.
    pub fn conditional_variance(&self, index: usize) -> Result<f64, GpError> {
        self.posterior.check_index(index)?;
        let m = self.posterior.n_points();
        let prior = self.covariance[index * (m + 1)].max(0.0) * self.posterior.output_scale2();
        let removed: f64 = (0..self.len())
            .map(|j| self.rows[j * m + index] * self.rows[j * m + index])
            .sum();
        Ok((prior - removed * self.posterior.output_scale2()).max(0.0))
    }

    /// Adds evaluation point `index` as a candidate; returns the grid variance it removes.
    pub fn add_grid_point(&mut self, index: usize) -> Result<f64, GpError> {
        let posterior = self.posterior;
        posterior.check_index(index)?;
        let m = posterior.n_points();
        let j = self.len();
        self.gather_grid_covariances(index);
        let variance = self.covariance[index * (m + 1)];
        self.push(j, variance, Candidate::Grid(index), None)
    }

    /// Adds an arbitrary point `x` (`dim` values) as a candidate; returns the grid variance it
    /// removes. Costs `O(n^2 + n m + j (n + m))` (exact) or `O(M^2 + M m + j (M + m))`
    /// (sparse posterior).
    ///
    /// # Errors
    /// [`GpError::InvalidConfig`] (setting `planned`) on a scratch made
    /// [`over_planned`](Self::over_planned) observations, whose covariance off the grid it does
    /// not have; [`GpError::DimensionMismatch`], [`GpError::NonFiniteInput`] for a bad point.
    pub fn add_point(&mut self, x: &[f64]) -> Result<f64, GpError> {
        if self.planned {
            return Err(GpError::InvalidConfig {
                setting: "planned",
                value: 1.0,
            });
        }
        let posterior = self.posterior;
        let dim = posterior.dim();
        GpError::check_length(dim, x.len())?;
        check_points(x, dim)?;
        // Row length: `n` exact, `2 M` sparse.
        let n = posterior.point_row_len();
        let m = posterior.n_points();
        let slot = self.n_points;
        self.point_whitened.resize((slot + 1) * n, 0.0);
        self.point_cross.resize((slot + 1) * m, 0.0);
        let variance = {
            let (whitened, cross) = (
                &mut self.point_whitened[slot * n..(slot + 1) * n],
                &mut self.point_cross[slot * m..(slot + 1) * m],
            );
            posterior.posterior_at(x, whitened, cross)
        };
        let j = self.len();
        self.solve.clear();
        for candidate in &self.candidates {
            let s = match *candidate {
                Candidate::Grid(g) => self.point_cross[slot * m + g],
                Candidate::Point(other) => posterior.point_covariance(
                    &self.point_coords[other * dim..(other + 1) * dim],
                    &self.point_whitened[other * n..(other + 1) * n],
                    x,
                    &self.point_whitened[slot * n..(slot + 1) * n],
                ),
            };
            self.solve.push(s);
        }
        self.point_coords.extend_from_slice(x);
        let result = self.push(j, variance, Candidate::Point(slot), Some(slot));
        if result.is_err() {
            self.point_coords.truncate(slot * dim);
            self.point_whitened.truncate(slot * n);
            self.point_cross.truncate(slot * m);
        }
        result
    }

    /// `self.solve <- r = R^-1 s` for `s = Sigma(C, c_j)` in `self.solve` (forward
    /// substitution on the packed rows), and the pivot of candidate `j` of prior variance
    /// `variance` under the current noise variance.
    fn pivot(&mut self, j: usize, variance: f64) -> Result<f64, GpError> {
        for i in 0..j {
            let row = &self.factor[i * (i + 1) / 2..i * (i + 1) / 2 + i + 1];
            let mut value = self.solve[i];
            for (k, &r) in row[..i].iter().enumerate() {
                value -= r * self.solve[k];
            }
            self.solve[i] = value / row[i];
        }
        let explained: f64 = self.solve.iter().map(|r| r * r).sum();
        let pivot2 = variance + self.noise_variance - explained;
        if pivot2.is_nan() || pivot2 <= 0.0 {
            return Err(GpError::NotPositiveDefinite { pivot: j });
        }
        Ok(crate::math::sqrt(pivot2))
    }

    /// `self.solve <- Sigma(C, index)` over the candidates so far.
    fn gather_grid_covariances(&mut self, index: usize) {
        let m = self.posterior.n_points();
        self.solve.clear();
        for candidate in &self.candidates {
            let s = match *candidate {
                Candidate::Grid(g) => self.covariance[g + index * m],
                Candidate::Point(slot) => self.point_cross[slot * m + index],
            };
            self.solve.push(s);
        }
    }

    /// Adds evaluation points as candidates, each with its own noise variance (GP units), as
    /// [`set_noise_variance`](Self::set_noise_variance) and
    /// [`add_grid_point`](Self::add_grid_point) for each in turn would, bit for bit, and writes
    /// the grid variance each removes into `gains`: NaN for a candidate whose pivot is not
    /// positive, which is then left out (as `add_grid_point` leaves it out with its error). The
    /// noise variance of the candidates that follow is then the last one's.
    ///
    /// The rows of two candidates at a time are computed in one pass over the earlier rows,
    /// each loaded once for both: a tree search adds a step's cells this way, and the loads
    /// of the earlier rows are the bound of its cost (`docs/performance.md`).
    ///
    /// # Errors
    /// [`GpError::DimensionMismatch`] when `gains` and `points` differ in length,
    /// [`GpError::IndexOutOfRange`] for an index that [`add_grid_point`](Self::add_grid_point)
    /// refuses and [`GpError::InvalidHyperparameter`] for a noise variance that
    /// [`set_noise_variance`](Self::set_noise_variance) refuses; nothing is added then.
    pub fn add_grid_points(
        &mut self,
        points: &[(usize, f64)],
        gains: &mut [f64],
    ) -> Result<(), GpError> {
        GpError::check_length(points.len(), gains.len())?;
        for &(index, noise_variance) in points {
            self.posterior.check_index(index)?;
            check_noise(noise_variance)?;
        }
        if self.gain_points.is_some() {
            // Gains over a subset of the grid: one candidate at a time.
            for (&(index, noise_variance), gain) in points.iter().zip(gains.iter_mut()) {
                self.noise_variance = noise_variance;
                *gain = self.add_grid_point(index).unwrap_or(f64::NAN);
            }
            return Ok(());
        }
        let m = self.posterior.n_points();
        let first = self.len();
        self.work.shared_row_reads += (first * m) as u64;
        self.accepted.clear();
        for (position, &(index, noise_variance)) in points.iter().enumerate() {
            self.noise_variance = noise_variance;
            let j = self.len();
            self.gather_grid_covariances(index);
            match self.pivot(j, self.covariance[index * (m + 1)]) {
                Ok(pivot) => {
                    self.factor.extend_from_slice(&self.solve);
                    self.factor.push(pivot);
                    self.candidates.push(Candidate::Grid(index));
                    self.accepted.push((index, pivot, position));
                }
                Err(_) => gains[position] = f64::NAN,
            }
        }
        let added = self.accepted.len();
        if self.rows.len() < (first + added) * m {
            self.rows.resize((first + added) * m, 0.0);
        }
        let mut norms = [0.0; MAX_CHUNK];
        for (chunk_index, chunk) in self.accepted.chunks(norms.len()).enumerate() {
            let before = first + chunk_index * norms.len();
            let new: [NewRow<'_>; MAX_CHUNK] = core::array::from_fn(|t| {
                let (index, pivot, _) = chunk[t.min(chunk.len() - 1)];
                let j = before + t.min(chunk.len() - 1);
                NewRow {
                    column: &self.covariance[index * m..(index + 1) * m],
                    coefficients: &self.factor[j * (j + 1) / 2..j * (j + 1) / 2 + j],
                    inverse: 1.0 / pivot,
                }
            });
            let size = chunk.len();
            condition_rows_squared_norms(
                &mut self.rows,
                m,
                before,
                &new[..size],
                &mut norms[..size],
                &mut self.scratch,
            );
            for (t, &(_, _, position)) in chunk.iter().enumerate() {
                self.work.candidates += 1;
                self.work.row_multiply_adds += ((before + t) * m) as u64;
                let gain = norms[t] * self.posterior.output_scale2();
                self.total += gain;
                self.totals.push(self.total);
                gains[position] = gain;
            }
        }
        Ok(())
    }

    /// Shared tail of the two adds: `self.solve` holds `Sigma(C, c_j)`.
    fn push(
        &mut self,
        j: usize,
        variance: f64,
        candidate: Candidate,
        slot: Option<usize>,
    ) -> Result<f64, GpError> {
        let posterior = self.posterior;
        let m = posterior.n_points();
        let pivot = self.pivot(j, variance)?;
        let start = j * m;
        if self.rows.len() < start + m {
            self.rows.resize(start + m, 0.0);
        }
        let (previous, rest) = self.rows.split_at_mut(start);
        let new_row = &mut rest[..m];
        let column = match candidate {
            Candidate::Grid(g) => &self.covariance[g * m..(g + 1) * m],
            Candidate::Point(_) => {
                let slot = slot.unwrap_or(0);
                &self.point_cross[slot * m..(slot + 1) * m]
            }
        };
        // u_j = (Sigma(G, c_j) - U^T r) / pivot, with U^T the m x j matrix of earlier rows;
        // the gain is the squared norm of u_j (over the gain points, when they are set), as
        // faer's `squared_norm_l2` sums it.
        let inverse = 1.0 / pivot;
        let norm2 = match self.gain_points {
            None => condition_row_squared_norm(
                column,
                previous,
                &self.solve,
                inverse,
                new_row,
                &mut self.scratch,
            ),
            Some(points) => {
                condition_row(column, previous, &self.solve, inverse, new_row);
                new_row
                    .iter()
                    .zip(points)
                    .filter(|&(_, &counted)| counted)
                    .map(|(u, _)| u * u)
                    .sum()
            }
        };
        self.work.candidates += 1;
        self.work.row_multiply_adds += (j * m) as u64;
        self.work.shared_row_reads += (j * m) as u64;
        self.factor.extend_from_slice(&self.solve);
        self.factor.push(pivot);
        self.candidates.push(candidate);
        if let Candidate::Point(_) = candidate {
            self.n_points += 1;
        }
        let gain = norm2 * posterior.output_scale2();
        self.total += gain;
        self.totals.push(self.total);
        Ok(gain)
    }

    /// Resets, adds the grid points `indices` in order and returns their total variance
    /// reduction (`O(k^2 m)` for `k` indices).
    pub fn reduction_of_grid_points(&mut self, indices: &[usize]) -> Result<f64, GpError> {
        self.reset();
        for &index in indices {
            self.add_grid_point(index)?;
        }
        Ok(self.total)
    }
}
