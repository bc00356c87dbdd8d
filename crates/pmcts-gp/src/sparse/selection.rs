//! Choosing the inducing points of a [`SparseGp`](crate::SparseGp) among the training inputs:
//! greedy conditional variance (a pivoted Cholesky) or k-means++ seeding with Lloyd steps,
//! both seeded by the caller's RNG.

use alloc::vec;
use alloc::vec::Vec;

use rand_core::RngCore;

use crate::error::GpError;
use crate::exact::check_points;
use crate::kernel::Kernel;
use crate::math;

/// How inducing points are chosen from the training inputs (seeded by the caller's RNG).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum InducingSelection {
    /// Greedy: repeatedly take the input with the largest prior variance conditional on the
    /// inputs already chosen (a pivoted Cholesky of `K(X, X)`), starting from a random input.
    /// `O(n M^2)` time and `O(n M)` memory.
    GreedyVariance,
    /// k-means++ seeding in the kernel's scaled coordinates, followed by
    /// `lloyd_iterations` Lloyd steps (0 keeps the centres on data points). `O(n M)` per step.
    KMeansPlusPlus {
        /// Lloyd iterations after seeding.
        lloyd_iterations: usize,
    },
}

/// Chooses `n_inducing` inducing points among the inputs `x` (row-major, dimension `dim`);
/// returns them row-major. With `n_inducing >= n` every input is used, in order.
pub fn select_inducing_points<R: RngCore + ?Sized>(
    kernel: &Kernel,
    x: &[f64],
    dim: usize,
    n_inducing: usize,
    selection: InducingSelection,
    rng: &mut R,
) -> Result<Vec<f64>, GpError> {
    kernel.validate()?;
    kernel.check_dim(dim)?;
    let n = check_points(x, dim)?;
    if n_inducing == 0 {
        return Err(GpError::InvalidConfig {
            setting: "n_inducing",
            value: 0.0,
        });
    }
    if n_inducing >= n {
        return Ok(x.to_vec());
    }
    let chosen = match selection {
        InducingSelection::GreedyVariance => greedy_variance(kernel, x, dim, n_inducing, rng),
        InducingSelection::KMeansPlusPlus { lloyd_iterations } => {
            return Ok(kmeans_plus_plus(
                kernel,
                x,
                dim,
                n_inducing,
                lloyd_iterations,
                rng,
            ));
        }
    };
    let mut out = Vec::with_capacity(n_inducing * dim);
    for &i in &chosen {
        out.extend_from_slice(&x[i * dim..(i + 1) * dim]);
    }
    Ok(out)
}

/// A uniformly random index below `n`.
fn random_index<R: RngCore + ?Sized>(rng: &mut R, n: usize) -> usize {
    ((math::uniform01(rng) * n as f64) as usize).min(n - 1)
}

/// Greedy conditional variance: `count` indices of `x`, each the input with the largest
/// prior variance given those before it (a pivoted Cholesky of `K(X, X)`), the first random.
fn greedy_variance<R: RngCore + ?Sized>(
    kernel: &Kernel,
    x: &[f64],
    dim: usize,
    count: usize,
    rng: &mut R,
) -> Vec<usize> {
    let n = x.len() / dim;
    let mut residual = vec![kernel.signal_variance(); n];
    let mut columns = vec![0.0; n * count];
    let mut chosen = Vec::with_capacity(count);
    let mut pivot = random_index(rng, n);
    for j in 0..count {
        chosen.push(pivot);
        let pivot_value = math::sqrt(residual[pivot].max(1e-300));
        let x_p = &x[pivot * dim..(pivot + 1) * dim];
        let (done, rest) = columns.split_at_mut(j * n);
        let column = &mut rest[..n];
        for (i, c) in column.iter_mut().enumerate() {
            *c = kernel.evaluate(&x[i * dim..(i + 1) * dim], x_p);
        }
        for l in 0..j {
            let previous = &done[l * n..(l + 1) * n];
            let factor = previous[pivot];
            for (c, &p) in column.iter_mut().zip(previous) {
                *c -= factor * p;
            }
        }
        let inverse = 1.0 / pivot_value;
        let mut best = (f64::NEG_INFINITY, 0);
        for (i, c) in column.iter_mut().enumerate() {
            *c *= inverse;
            residual[i] -= *c * *c;
            if residual[i] > best.0 && !chosen.contains(&i) {
                best = (residual[i], i);
            }
        }
        residual[pivot] = 0.0;
        pivot = best.1;
    }
    chosen
}

/// k-means++ in the kernel's scaled coordinates: `count` centres seeded on data points, then
/// `lloyd_iterations` Lloyd steps; returns the centres row-major in input coordinates.
fn kmeans_plus_plus<R: RngCore + ?Sized>(
    kernel: &Kernel,
    x: &[f64],
    dim: usize,
    count: usize,
    lloyd_iterations: usize,
    rng: &mut R,
) -> Vec<f64> {
    let n = x.len() / dim;
    let scaled = kernel.scaled_columns(x, dim);
    let points = ScaledPoints {
        values: &scaled,
        n,
        dim,
    };
    let (mut centres, mut assignment) = seed_centres(points, count, rng);
    for _ in 0..lloyd_iterations {
        move_centres_to_means(points, &assignment, count, &mut centres);
        assign_to_nearest(points, &centres, count, &mut assignment);
    }
    unscale_centres(kernel, &mut centres, count, dim);
    centres
}

/// `n` points in the kernel's scaled coordinates, stored as columns (coordinate `d` of point
/// `i` at `d * n + i`, as [`Kernel::scaled_columns`] writes them).
#[derive(Clone, Copy)]
struct ScaledPoints<'a> {
    values: &'a [f64],
    n: usize,
    dim: usize,
}

impl ScaledPoints<'_> {
    /// Coordinate `d` of point `i`.
    #[inline]
    fn get(&self, i: usize, d: usize) -> f64 {
        self.values[d * self.n + i]
    }

    /// Squared distance from point `i` to centre `c` of the row-major `centres`.
    #[inline]
    fn distance2(&self, i: usize, centres: &[f64], c: usize) -> f64 {
        let mut d2 = 0.0;
        for d in 0..self.dim {
            let u = self.get(i, d) - centres[c * self.dim + d];
            d2 += u * u;
        }
        d2
    }
}

/// k-means++ seeding: the first centre a uniformly random point, each next one a point drawn
/// with probability proportional to its squared distance to the nearest centre so far.
/// Returns the centres (row-major, scaled coordinates) and each point's nearest centre.
fn seed_centres<R: RngCore + ?Sized>(
    points: ScaledPoints<'_>,
    count: usize,
    rng: &mut R,
) -> (Vec<f64>, Vec<usize>) {
    let (n, dim) = (points.n, points.dim);
    let mut centres: Vec<f64> = Vec::with_capacity(count * dim);
    let mut nearest = vec![f64::INFINITY; n];
    let mut assignment = vec![0usize; n];
    let mut next = random_index(rng, n);
    for c in 0..count {
        for d in 0..dim {
            centres.push(points.get(next, d));
        }
        let mut total = 0.0;
        for i in 0..n {
            let d2 = points.distance2(i, &centres, c);
            if d2 < nearest[i] {
                nearest[i] = d2;
                assignment[i] = c;
            }
            total += nearest[i];
        }
        if c + 1 == count {
            break;
        }
        next = draw_proportional(&nearest, total, rng);
    }
    (centres, assignment)
}

/// An index drawn with probability proportional to `weights` (which sum to `total`); the
/// last index when rounding leaves the draw past the end.
fn draw_proportional<R: RngCore + ?Sized>(weights: &[f64], total: f64, rng: &mut R) -> usize {
    let mut target = math::uniform01(rng) * total;
    for (i, &weight) in weights.iter().enumerate() {
        if target < weight {
            return i;
        }
        target -= weight;
    }
    weights.len() - 1
}

/// Lloyd's update: every centre with points assigned moves to their mean.
fn move_centres_to_means(
    points: ScaledPoints<'_>,
    assignment: &[usize],
    count: usize,
    centres: &mut [f64],
) {
    let dim = points.dim;
    let mut sums = vec![0.0; count * dim];
    let mut counts = vec![0usize; count];
    for (i, &c) in assignment.iter().enumerate() {
        counts[c] += 1;
        for d in 0..dim {
            sums[c * dim + d] += points.get(i, d);
        }
    }
    for c in 0..count {
        if counts[c] > 0 {
            for d in 0..dim {
                centres[c * dim + d] = sums[c * dim + d] / counts[c] as f64;
            }
        }
    }
}

/// Lloyd's assignment: every point to its nearest centre (the first on ties).
fn assign_to_nearest(
    points: ScaledPoints<'_>,
    centres: &[f64],
    count: usize,
    assignment: &mut [usize],
) {
    for (i, assigned) in assignment.iter_mut().enumerate() {
        let mut best = (f64::INFINITY, 0);
        for c in 0..count {
            let d2 = points.distance2(i, centres, c);
            if d2 < best.0 {
                best = (d2, c);
            }
        }
        *assigned = best.1;
    }
}

/// Back from the kernel's scaled coordinates to input coordinates.
fn unscale_centres(kernel: &Kernel, centres: &mut [f64], count: usize, dim: usize) {
    let lengths = kernel.length_scales();
    for c in 0..count {
        for d in 0..dim {
            let l = if lengths.len() == 1 {
                lengths[0]
            } else {
                lengths[d]
            };
            centres[c * dim + d] *= l;
        }
    }
}
