//! Inducing points that persist between refits: the current ones are kept, and at most a few
//! move to where new samples went, each only when it explains more of the prior than the
//! point it replaces ([`update_inducing_points`]).
//!
//! For the current points `Z` and the candidates `X_c` (typically the samples since the last
//! refit), the *residual* of a candidate is its prior variance left unexplained by `Z`,
//! `r_c = k(c, c) - k(c, Z) K(Z, Z)^-1 k(Z, c)` (the Nyström error), and the *redundancy* of
//! an inducing point is its variance given all the others, `d_j = 1 / (K(Z, Z)^-1)_jj`. A move
//! replaces the most redundant point by the candidate with the largest residual while that
//! candidate's residual exceeds both the point's redundancy (so a move never gives up more
//! explained variance than it gains) and a floor, `min_residual` (a mission passes the noise
//! variance: a place whose prior variance the inducing points explain to below the
//! measurement noise gains nothing a sample could show, and points are not shuffled around
//! an area they already cover). After each move the candidates' residuals are
//! conditioned on the new point (one step of a pivoted Cholesky), so two moves do not chase
//! the same place. The redundancies are computed once per update; the removed point's close
//! neighbours (prior correlation at least [`NEIGHBOUR_CORRELATION`]) are then kept, since
//! without it they are no longer redundant: a pair of near-duplicates loses one point, not
//! both. Everything else stays where it was, bit for bit.

use alloc::vec;
use alloc::vec::Vec;

use faer::linalg::triangular_solve::solve_lower_triangular_in_place;
use faer::{Mat, MatMut, Par};

use crate::error::GpError;
use crate::exact::{FitOptions, check_points};
use crate::kernel::Kernel;
use crate::linalg::cholesky_lower_in_place;
use crate::math;

/// A point whose prior correlation with a removed inducing point is at least this is kept for
/// the rest of the update (see the module docs).
pub const NEIGHBOUR_CORRELATION: f64 = 0.5;

/// What [`update_inducing_points`] did.
#[derive(Clone, Debug, PartialEq)]
pub struct InducingUpdate {
    /// The inducing points after the update (row-major, same order; a moved point takes the
    /// place of the one it replaces).
    pub points: Vec<f64>,
    /// `(inducing index, candidate index)` of every move, in the order made.
    pub moves: Vec<(usize, usize)>,
}

/// Moves at most `max_moves` of the inducing points `inducing` (row-major, dimension `dim`)
/// onto candidates (`candidates`, row-major), by the rule of the module docs, under `kernel`,
/// none onto a candidate whose residual is at most `min_residual`.
/// `K(Z, Z)` is factorised with `options`' jitter rule, as [`crate::SparseGp`] does.
/// `O(M^3 + n_c M^2 + max_moves n_c (M + max_moves))` for `n_c` candidates.
///
/// ```
/// use pmcts_gp::{FitOptions, Kernel, KernelKind, update_inducing_points};
/// let kernel = Kernel::isotropic(KernelKind::Rbf, 1.0, 1.0).unwrap();
/// // Two near-duplicates and one lone point; a candidate far from all three.
/// let inducing = [0.0, 0.0, 0.01, 0.0, 3.0, 0.0];
/// let candidates = [10.0, 0.0];
/// let update = update_inducing_points(&kernel, &inducing, &candidates, 2, 1, 0.01,
///                                     &FitOptions::default()).unwrap();
/// assert_eq!(update.moves.len(), 1);
/// assert_eq!(&update.points[4..], &[3.0, 0.0]); // the lone point stays
/// ```
///
/// # Errors
/// As [`crate::SparseGp::with_inducing`] for a bad kernel, dimension or points (no inducing
/// points is an error), [`GpError::InvalidConfig`] for a negative or non-finite
/// `min_residual`, and [`GpError::NotPositiveDefinite`] when `K(Z, Z)` cannot be
/// factorised within the jitter limit.
pub fn update_inducing_points(
    kernel: &Kernel,
    inducing: &[f64],
    candidates: &[f64],
    dim: usize,
    max_moves: usize,
    min_residual: f64,
    options: &FitOptions,
) -> Result<InducingUpdate, GpError> {
    kernel.validate()?;
    kernel.check_dim(dim)?;
    options.validate()?;
    let m = check_points(inducing, dim)?;
    let n_c = check_points(candidates, dim)?;
    if m == 0 {
        return Err(GpError::InvalidConfig {
            setting: "n_inducing",
            value: 0.0,
        });
    }
    if !(min_residual >= 0.0 && min_residual.is_finite()) {
        return Err(GpError::InvalidConfig {
            setting: "min_residual",
            value: min_residual,
        });
    }
    let mut update = InducingUpdate {
        points: inducing.to_vec(),
        moves: Vec::new(),
    };
    if max_moves == 0 || n_c == 0 {
        return Ok(update);
    }
    let factor = factor_with_jitter(kernel, inducing, dim, options)?;
    let mut residuals = Residuals::new(kernel, inducing, candidates, dim, factor.as_ref());
    let redundancy = redundancies(factor);
    let mut kept = vec![false; m];
    for _ in 0..max_moves {
        let Some((candidate, residual)) = residuals.largest() else {
            break;
        };
        let Some(replaced) = (0..m)
            .filter(|&j| !kept[j])
            .min_by(|&a, &b| redundancy[a].total_cmp(&redundancy[b]))
        else {
            break;
        };
        if residual <= redundancy[replaced] || residual <= min_residual {
            break;
        }
        let removed = &inducing[replaced * dim..(replaced + 1) * dim];
        let signal = kernel.signal_variance();
        for (j, keep) in kept.iter_mut().enumerate() {
            let point = &inducing[j * dim..(j + 1) * dim];
            if kernel.evaluate(point, removed) >= NEIGHBOUR_CORRELATION * signal {
                *keep = true;
            }
        }
        kept[replaced] = true;
        update.points[replaced * dim..(replaced + 1) * dim]
            .copy_from_slice(&candidates[candidate * dim..(candidate + 1) * dim]);
        update.moves.push((replaced, candidate));
        residuals.condition_on(candidate);
    }
    Ok(update)
}

/// The lower Cholesky factor of `K(Z, Z) + jitter I`, the jitter escalating as in
/// [`crate::SparseGp`]: none, then `initial_jitter` times the signal variance and ten times
/// more per attempt up to `max_jitter` times it.
fn factor_with_jitter(
    kernel: &Kernel,
    inducing: &[f64],
    dim: usize,
    options: &FitOptions,
) -> Result<Mat<f64>, GpError> {
    let m = inducing.len() / dim;
    let scaled = kernel.scaled_columns(inducing, dim);
    let mut kuu = vec![0.0; m * m];
    kernel.fill_matrix_scaled(&scaled, m, &scaled, m, dim, &mut kuu, m, true);
    let scale = kernel.signal_variance();
    let mut jitter = 0.0;
    loop {
        let mut factor = Mat::from_fn(m, m, |i, j| {
            if i > j {
                kuu[i + j * m]
            } else if i == j {
                kuu[i + j * m] + jitter
            } else {
                0.0
            }
        });
        match cholesky_lower_in_place(factor.as_mut(), options.parallelism.to_par()) {
            Ok(()) => return Ok(factor),
            Err(pivot) => {
                jitter = if jitter == 0.0 {
                    options.initial_jitter * scale
                } else {
                    jitter * 10.0
                };
                if jitter > options.max_jitter * scale * (1.0 + 1e-12) {
                    return Err(GpError::NotPositiveDefinite { pivot });
                }
            }
        }
    }
}

/// `d_j = 1 / (K^-1)_jj` from the factor `L` of `K`: `(K^-1)_jj` is the squared norm of
/// column `j` of `L^-1`. `O(M^3)`.
fn redundancies(factor: Mat<f64>) -> Vec<f64> {
    let m = factor.nrows();
    let mut inverse = Mat::<f64>::zeros(m, m);
    faer::linalg::triangular_inverse::invert_lower_triangular(
        inverse.as_mut(),
        factor.as_ref(),
        Par::Seq,
    );
    (0..m)
        .map(|j| {
            let norm2: f64 = (j..m).map(|i| inverse[(i, j)] * inverse[(i, j)]).sum();
            1.0 / norm2
        })
        .collect()
}

/// The candidates' residual variances, conditioned on the inducing points and on the
/// candidates moved so far (a pivoted Cholesky continued from `Z`).
struct Residuals<'a> {
    kernel: &'a Kernel,
    candidates: &'a [f64],
    dim: usize,
    n_inducing: usize,
    /// `A = L^-1 K(Z, C)`, column-major `M x n_c`.
    whitened: Vec<f64>,
    /// Columns of the pivoted Cholesky over the candidates, one per move (`n_c` values each).
    pivots: Vec<Vec<f64>>,
    /// `r_c`, zero once a candidate is taken.
    residual: Vec<f64>,
    taken: Vec<bool>,
}

impl<'a> Residuals<'a> {
    fn new(
        kernel: &'a Kernel,
        inducing: &[f64],
        candidates: &'a [f64],
        dim: usize,
        factor: faer::MatRef<'_, f64>,
    ) -> Self {
        let m = inducing.len() / dim;
        let n_c = candidates.len() / dim;
        let scaled_z = kernel.scaled_columns(inducing, dim);
        let scaled_c = kernel.scaled_columns(candidates, dim);
        let mut whitened = vec![0.0; m * n_c];
        kernel.fill_matrix_scaled(&scaled_z, m, &scaled_c, n_c, dim, &mut whitened, m, false);
        solve_lower_triangular_in_place(
            factor,
            MatMut::from_column_major_slice_mut(&mut whitened, m, n_c),
            Par::Seq,
        );
        let signal = kernel.signal_variance();
        let residual = whitened
            .chunks_exact(m)
            .map(|column| (signal - math::dot(column, column)).max(0.0))
            .collect();
        Residuals {
            kernel,
            candidates,
            dim,
            n_inducing: m,
            whitened,
            pivots: Vec::new(),
            residual,
            taken: vec![false; n_c],
        }
    }

    /// The untaken candidate with the largest residual (the first on ties).
    fn largest(&self) -> Option<(usize, f64)> {
        let mut best: Option<(usize, f64)> = None;
        for (c, &r) in self.residual.iter().enumerate() {
            if !self.taken[c] && best.is_none_or(|(_, b)| r > b) {
                best = Some((c, r));
            }
        }
        best
    }

    fn point(&self, c: usize) -> &[f64] {
        &self.candidates[c * self.dim..(c + 1) * self.dim]
    }

    fn column(&self, c: usize) -> &[f64] {
        &self.whitened[c * self.n_inducing..(c + 1) * self.n_inducing]
    }

    /// Conditions every residual on candidate `p` becoming an inducing point.
    fn condition_on(&mut self, p: usize) {
        let pivot = math::sqrt(self.residual[p]);
        let n_c = self.residual.len();
        let mut column = vec![0.0; n_c];
        if pivot > 0.0 {
            for (c, value) in column.iter_mut().enumerate() {
                let mut covariance = self.kernel.evaluate(self.point(c), self.point(p))
                    - math::dot(self.column(c), self.column(p));
                for previous in &self.pivots {
                    covariance -= previous[c] * previous[p];
                }
                *value = covariance / pivot;
            }
        }
        for (r, &g) in self.residual.iter_mut().zip(&column) {
            *r = (*r - g * g).max(0.0);
        }
        self.taken[p] = true;
        self.residual[p] = 0.0;
        self.pivots.push(column);
    }
}
