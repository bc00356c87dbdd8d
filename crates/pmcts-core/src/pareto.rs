//! Dominance relations, non-dominated sets and exact hypervolume, for maximisation.
//!
//! Points are stored row-major in one slice: point `i` is `points[i * D..(i + 1) * D]` where `D` is
//! the number of objectives. Every objective is maximised.
//!
//! - [`dominates`]: `a ≻ b` iff `a_d >= b_d` for every `d` and `a_d > b_d` for at least one `d`.
//! - [`weakly_dominates`]: `a ⪰ b` iff `a_d >= b_d` for every `d`.
//! - [`incomparable`]: `a || b` iff `a` is better in one objective and worse in another.
//! - [`non_dominated`]: the indices of the points no other point dominates. Exact duplicates are
//!   all kept (a point does not dominate its copy).
//! - [`hypervolume`]: the exact volume dominated by a set and bounded below by a reference point,
//!   for one, two or three objectives.
//!
//! A comparison involving NaN is false, so a point with a NaN coordinate never dominates and is
//! never dominated; callers that can produce NaN should filter first.

use alloc::vec::Vec;
use core::cmp::Ordering;
use core::fmt;

/// Why a Pareto computation could not be carried out.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum ParetoError {
    /// The number of objectives was zero.
    ZeroObjectives,
    /// `points.len()` is not a multiple of the number of objectives.
    RaggedPoints {
        /// Length of the point slice.
        len: usize,
        /// The number of objectives given.
        n_objectives: usize,
    },
    /// The reference point has the wrong number of coordinates.
    ReferenceDimension {
        /// The number of objectives of the points.
        expected: usize,
        /// The number of coordinates of the reference point.
        found: usize,
    },
    /// The operation is not implemented for this many objectives.
    UnsupportedDimension {
        /// The number of objectives given.
        n_objectives: usize,
    },
    /// A coordinate (of a point, or of the reference point if `point` is `None`) is NaN or infinite.
    NonFinite {
        /// Index of the offending point, or `None` for the reference point.
        point: Option<usize>,
    },
}

impl fmt::Display for ParetoError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            Self::ZeroObjectives => write!(f, "the number of objectives must be at least 1"),
            Self::RaggedPoints { len, n_objectives } => write!(
                f,
                "{len} coordinates do not split into points of {n_objectives} objectives"
            ),
            Self::ReferenceDimension { expected, found } => write!(
                f,
                "the reference point has {found} coordinates, expected {expected}"
            ),
            Self::UnsupportedDimension { n_objectives } => write!(
                f,
                "exact hypervolume is implemented for 1, 2 and 3 objectives, not {n_objectives}"
            ),
            Self::NonFinite { point: Some(index) } => {
                write!(f, "point {index} has a NaN or infinite coordinate")
            }
            Self::NonFinite { point: None } => {
                write!(f, "the reference point has a NaN or infinite coordinate")
            }
        }
    }
}

#[cfg(feature = "std")]
impl std::error::Error for ParetoError {}

/// `a ≻ b`: `a` is at least as good as `b` in every objective and strictly better in one.
///
/// Both slices must have the same length (the number of objectives); extra coordinates of the
/// longer one are ignored.
///
/// ```
/// use pmcts_core::pareto::dominates;
/// assert!(dominates(&[2.0, 1.0], &[1.0, 1.0]));
/// assert!(!dominates(&[1.0, 1.0], &[1.0, 1.0]));
/// assert!(!dominates(&[2.0, 0.0], &[1.0, 1.0]));
/// ```
#[inline]
pub fn dominates(a: &[f64], b: &[f64]) -> bool {
    let mut strictly_better = false;
    for (&a_d, &b_d) in a.iter().zip(b) {
        match a_d.partial_cmp(&b_d) {
            Some(Ordering::Greater) => strictly_better = true,
            Some(Ordering::Equal) => {}
            Some(Ordering::Less) | None => return false,
        }
    }
    strictly_better
}

/// `a ⪰ b`: `a` is at least as good as `b` in every objective.
///
/// ```
/// use pmcts_core::pareto::weakly_dominates;
/// assert!(weakly_dominates(&[1.0, 1.0], &[1.0, 1.0]));
/// assert!(!weakly_dominates(&[1.0, 0.5], &[1.0, 1.0]));
/// ```
#[inline]
pub fn weakly_dominates(a: &[f64], b: &[f64]) -> bool {
    a.iter().zip(b).all(|(&a_d, &b_d)| a_d >= b_d)
}

/// `a || b`: `a` is strictly better than `b` in one objective and strictly worse in another.
///
/// ```
/// use pmcts_core::pareto::incomparable;
/// assert!(incomparable(&[2.0, 0.0], &[1.0, 1.0]));
/// assert!(!incomparable(&[2.0, 1.0], &[1.0, 1.0]));
/// ```
#[inline]
pub fn incomparable(a: &[f64], b: &[f64]) -> bool {
    let mut better = false;
    let mut worse = false;
    for (&a_d, &b_d) in a.iter().zip(b) {
        better |= a_d > b_d;
        worse |= a_d < b_d;
    }
    better && worse
}

/// The ascending indices of the points that no other point dominates.
///
/// `points` is row-major, `n_objectives` values per point. Exact duplicates are all kept.
/// For two objectives and more than 64 points this uses an `O(n log n)` sweep; otherwise the
/// `O(n^2 D)` pairwise test ([`non_dominated_pairwise`]). Both give identical results.
///
/// # Panics
///
/// If `n_objectives` is zero or `points.len()` is not a multiple of it (a programming error, like
/// indexing out of bounds); [`try_non_dominated`] returns an error instead.
///
/// ```
/// use pmcts_core::pareto::non_dominated;
/// let points = [1.0, 5.0, /**/ 2.0, 2.0, /**/ 1.0, 1.0, /**/ 3.0, 1.0];
/// assert_eq!(non_dominated(&points, 2), vec![0, 1, 3]);
/// ```
pub fn non_dominated(points: &[f64], n_objectives: usize) -> Vec<usize> {
    match try_non_dominated(points, n_objectives) {
        Ok(indices) => indices,
        Err(error) => panic!("non_dominated: {error}"),
    }
}

/// [`non_dominated`] that reports malformed input as an error instead of panicking.
pub fn try_non_dominated(points: &[f64], n_objectives: usize) -> Result<Vec<usize>, ParetoError> {
    check_shape(points, n_objectives)?;
    let mut out = Vec::new();
    non_dominated_into(points, n_objectives, &mut out);
    Ok(out)
}

/// Writes the ascending non-dominated indices into `out` (cleared first), allocating only if `out`
/// must grow. Used on the search's hot path: up to 64 points it keeps the dominated ones as the
/// bits of a `u64`, and two objectives are compared without a loop over the coordinates.
///
/// # Panics
///
/// As [`non_dominated`].
#[inline]
pub fn non_dominated_into(points: &[f64], n_objectives: usize, out: &mut Vec<usize>) {
    assert_shape(points, n_objectives);
    if n_objectives == 2 && points.len() <= 2 * MASK_BITS {
        let pairs = points.as_chunks::<2>().0;
        push_kept(dominated_mask_2d(pairs), pairs.len(), out);
    } else {
        non_dominated_large_into(points, n_objectives, out);
    }
}

/// [`non_dominated_into`] past the case of at most [`MASK_BITS`] points of two objectives.
fn non_dominated_large_into(points: &[f64], n_objectives: usize, out: &mut Vec<usize>) {
    if n_objectives == 2 && points.iter().all(|v| !v.is_nan()) {
        non_dominated_sweep_2d_into(points, out);
    } else {
        non_dominated_pairwise_into(points, n_objectives, out);
    }
}

/// Panics as [`non_dominated`] does if `points` do not split into points of `n_objectives`.
#[inline]
fn assert_shape(points: &[f64], n_objectives: usize) {
    if n_objectives == 0 || !points.len().is_multiple_of(n_objectives) {
        shape_panic(points.len(), n_objectives);
    }
}

#[cold]
#[inline(never)]
fn shape_panic(len: usize, n_objectives: usize) -> ! {
    panic!("non_dominated: {len} coordinates do not split into points of {n_objectives} objectives")
}

/// Up to this many points the pairwise test keeps the dominated ones as the bits of a `u64`; for
/// two objectives it beats the sweep's sorting up to there (measured in `benches/`).
const MASK_BITS: usize = 64;

/// The `O(n^2 D)` pairwise test behind [`non_dominated`], for any number of objectives.
///
/// # Panics
///
/// As [`non_dominated`].
pub fn non_dominated_pairwise(points: &[f64], n_objectives: usize) -> Vec<usize> {
    assert_shape(points, n_objectives);
    let mut out = Vec::new();
    non_dominated_pairwise_into(points, n_objectives, &mut out);
    out
}

fn non_dominated_pairwise_into(points: &[f64], n_objectives: usize, out: &mut Vec<usize>) {
    let n_points = points.len() / n_objectives;
    if n_points <= MASK_BITS {
        let dominated = if n_objectives == 2 {
            dominated_mask_2d(points.as_chunks::<2>().0)
        } else {
            dominated_mask(points, n_objectives)
        };
        push_kept(dominated, n_points, out);
        return;
    }
    out.clear();
    let point = |i: usize| &points[i * n_objectives..(i + 1) * n_objectives];
    'candidates: for i in 0..n_points {
        let candidate = point(i);
        for j in 0..n_points {
            if j != i && dominates(point(j), candidate) {
                continue 'candidates;
            }
        }
        out.push(i);
    }
}

/// Writes into `out` (cleared first) the ascending indices below `n_points` (at most
/// [`MASK_BITS`]) whose bit in `dominated` is clear, without a branch per index.
#[inline]
fn push_kept(dominated: u64, n_points: usize, out: &mut Vec<usize>) {
    out.clear();
    out.extend(0..n_points);
    let mut n_kept = 0;
    for index in 0..n_points {
        out[n_kept] = index;
        n_kept += usize::from(dominated & (1 << index) == 0);
    }
    out.truncate(n_kept);
}

/// Bit `i` set iff point `i` of at most [`MASK_BITS`] points is dominated by another.
///
/// Each pair is compared at most once, in both directions. A point found dominated is compared
/// no further: whatever it dominates, the non-dominated point at the end of its chain of
/// dominators dominates too (dominance is transitive), and that point's comparisons are all made.
fn dominated_mask(points: &[f64], n_objectives: usize) -> u64 {
    let n_points = points.len() / n_objectives;
    let point = |i: usize| &points[i * n_objectives..(i + 1) * n_objectives];
    let mut dominated = 0u64;
    for i in 0..n_points {
        if dominated & (1 << i) != 0 {
            continue;
        }
        let a = point(i);
        for j in i + 1..n_points {
            let (a_at_least, b_at_least) = at_least_both_ways(a, point(j));
            if b_at_least & !a_at_least {
                dominated |= 1 << i;
                break;
            }
            dominated |= u64::from(a_at_least & !b_at_least) << j;
        }
    }
    dominated
}

/// [`dominated_mask`] for two objectives, with the coordinates compared directly. Below
/// [`ALL_PAIRS_BELOW`] points every pair is compared, without a branch on the outcome; from there
/// on the comparisons stop early as in [`dominated_mask`].
#[inline]
fn dominated_mask_2d(points: &[[f64; 2]]) -> u64 {
    if points.len() < ALL_PAIRS_BELOW {
        return dominated_mask_2d_all_pairs(points);
    }
    let mut dominated = 0u64;
    for i in 0..points.len() {
        if dominated & (1 << i) != 0 {
            continue;
        }
        let [a_0, a_1] = points[i];
        for (j, &[b_0, b_1]) in (i + 1..).zip(&points[i + 1..]) {
            // `a ⪰ b` and `b ⪰ a`; both mean equal, and a NaN coordinate makes both false.
            let a_at_least = (a_0 >= b_0) & (a_1 >= b_1);
            let b_at_least = (b_0 >= a_0) & (b_1 >= a_1);
            if b_at_least & !a_at_least {
                dominated |= 1 << i;
                break;
            }
            dominated |= u64::from(a_at_least & !b_at_least) << j;
        }
    }
    dominated
}

/// Below this many points of two objectives, comparing every pair without branching on the
/// outcomes beats stopping early, whose branches the processor cannot predict (measured on the
/// UCB vectors of the hotspot benchmark's selections and on random sets).
const ALL_PAIRS_BELOW: usize = 9;

/// [`dominated_mask_2d`] comparing every pair once, in both directions, for fewer than
/// [`ALL_PAIRS_BELOW`] points: one kernel per number of points, so that the compiler unrolls
/// every comparison.
#[inline]
fn dominated_mask_2d_all_pairs(points: &[[f64; 2]]) -> u64 {
    match points.len() {
        2 => all_pairs_of::<2>(points),
        3 => all_pairs_of::<3>(points),
        4 => all_pairs_of::<4>(points),
        5 => all_pairs_of::<5>(points),
        6 => all_pairs_of::<6>(points),
        7 => all_pairs_of::<7>(points),
        8 => all_pairs_of::<8>(points),
        // No pairs (fewer than 2 points), or too many for this kernel (not called so).
        _ => 0,
    }
}

/// [`dominated_mask_2d_all_pairs`] of the first `N` points.
#[inline(never)]
fn all_pairs_of<const N: usize>(points: &[[f64; 2]]) -> u64 {
    let Some(points) = points.first_chunk::<N>() else {
        return 0;
    };
    let mut dominated = 0u64;
    for (i, &[a_0, a_1]) in points.iter().enumerate() {
        for (j, &[b_0, b_1]) in points.iter().enumerate().skip(i + 1) {
            let a_at_least = (a_0 >= b_0) & (a_1 >= b_1);
            let b_at_least = (b_0 >= a_0) & (b_1 >= a_1);
            dominated |= u64::from(a_at_least & !b_at_least) << j;
            dominated |= u64::from(b_at_least & !a_at_least) << i;
        }
    }
    dominated
}

/// `(a ⪰ b, b ⪰ a)` in one pass over the objectives; `a ≻ b` is `a ⪰ b` without `b ⪰ a`.
#[inline]
fn at_least_both_ways(a: &[f64], b: &[f64]) -> (bool, bool) {
    let (mut a_at_least, mut b_at_least) = (true, true);
    for (&a_d, &b_d) in a.iter().zip(b) {
        a_at_least &= a_d >= b_d;
        b_at_least &= b_d >= a_d;
    }
    (a_at_least, b_at_least)
}

/// The `O(n log n)` sweep for two objectives and NaN-free points: sort by the first objective
/// descending (ties by the second descending), then a point survives iff it is the best of its
/// group of equal first objective and strictly beats every point with a larger first objective in
/// the second.
///
/// # Panics
///
/// If `points.len()` is odd.
pub fn non_dominated_sweep_2d(points: &[f64]) -> Vec<usize> {
    assert!(points.len().is_multiple_of(2));
    let mut out = Vec::new();
    non_dominated_sweep_2d_into(points, &mut out);
    out
}

fn non_dominated_sweep_2d_into(points: &[f64], out: &mut Vec<usize>) {
    out.clear();
    let n_points = points.len() / 2;
    let mut order: Vec<usize> = (0..n_points).collect();
    order.sort_unstable_by(|&a, &b| {
        descending(points[2 * a], points[2 * b])
            .then_with(|| descending(points[2 * a + 1], points[2 * b + 1]))
    });
    // The best second objective among points with a strictly larger first objective.
    let mut best_second_so_far: Option<f64> = None;
    let mut group_start = 0;
    while group_start < n_points {
        let first = points[2 * order[group_start]];
        let mut group_end = group_start + 1;
        while group_end < n_points && points[2 * order[group_end]] == first {
            group_end += 1;
        }
        // Sorted by the second objective descending within the group: the first is the maximum.
        let group_best = points[2 * order[group_start] + 1];
        if best_second_so_far.is_none_or(|best| group_best > best) {
            for &index in &order[group_start..group_end] {
                if points[2 * index + 1] == group_best {
                    out.push(index);
                }
            }
            best_second_so_far = Some(group_best);
        }
        group_start = group_end;
    }
    out.sort_unstable();
}

fn descending(a: f64, b: f64) -> Ordering {
    b.partial_cmp(&a).unwrap_or(Ordering::Equal)
}

fn check_shape(points: &[f64], n_objectives: usize) -> Result<(), ParetoError> {
    if n_objectives == 0 {
        return Err(ParetoError::ZeroObjectives);
    }
    if !points.len().is_multiple_of(n_objectives) {
        return Err(ParetoError::RaggedPoints {
            len: points.len(),
            n_objectives,
        });
    }
    Ok(())
}

/// The exact hypervolume of `points` with respect to `reference`, for maximisation: the volume
/// (length, area) of the region that some point weakly dominates and that weakly dominates
/// `reference`.
///
/// Points that do not strictly beat the reference in every objective contribute nothing.
/// Implemented for 1, 2 (sorted sweep, `O(n log n)`) and 3 objectives (slicing, `O(n^2 log n)`).
///
/// ```
/// use pmcts_core::pareto::hypervolume;
/// // Two boxes of area 2 x 1 and 1 x 2 that overlap in a 1 x 1 square.
/// let area = hypervolume(&[2.0, 1.0, 1.0, 2.0], 2, &[0.0, 0.0]).unwrap();
/// assert_eq!(area, 3.0);
/// ```
pub fn hypervolume(
    points: &[f64],
    n_objectives: usize,
    reference: &[f64],
) -> Result<f64, ParetoError> {
    check_shape(points, n_objectives)?;
    if reference.len() != n_objectives {
        return Err(ParetoError::ReferenceDimension {
            expected: n_objectives,
            found: reference.len(),
        });
    }
    if reference.iter().any(|v| !v.is_finite()) {
        return Err(ParetoError::NonFinite { point: None });
    }
    if let Some(index) = points
        .chunks_exact(n_objectives)
        .position(|point| point.iter().any(|v| !v.is_finite()))
    {
        return Err(ParetoError::NonFinite { point: Some(index) });
    }
    // Keep only the points that strictly beat the reference in every objective.
    let mut kept: Vec<f64> = Vec::with_capacity(points.len());
    for point in points.chunks_exact(n_objectives) {
        if point.iter().zip(reference).all(|(&p, &r)| p > r) {
            kept.extend_from_slice(point);
        }
    }
    match n_objectives {
        1 => Ok(kept
            .iter()
            .fold(0.0_f64, |best, &v| best.max(v - reference[0]))),
        2 => Ok(area_2d(&mut pairs(&kept), reference[0], reference[1])),
        3 => Ok(volume_3d(&kept, reference)),
        _ => Err(ParetoError::UnsupportedDimension { n_objectives }),
    }
}

fn pairs(points: &[f64]) -> Vec<(f64, f64)> {
    points.chunks_exact(2).map(|p| (p[0], p[1])).collect()
}

/// Area dominated by `points` above `(reference_x, reference_y)`; every point beats the reference.
fn area_2d(points: &mut [(f64, f64)], reference_x: f64, reference_y: f64) -> f64 {
    // Sweep by x descending: each point adds the strip between the best y so far and its own y.
    points.sort_unstable_by(|a, b| descending(a.0, b.0).then_with(|| descending(a.1, b.1)));
    let mut area = 0.0;
    let mut best_y = reference_y;
    for &(x, y) in points.iter() {
        if y > best_y {
            area += (x - reference_x) * (y - best_y);
            best_y = y;
        }
    }
    area
}

fn volume_3d(points: &[f64], reference: &[f64]) -> f64 {
    let mut by_z: Vec<[f64; 3]> = points.chunks_exact(3).map(|p| [p[0], p[1], p[2]]).collect();
    by_z.sort_unstable_by(|a, b| descending(a[2], b[2]));
    // Slice between consecutive z levels: the slab's cross-section is the 2-D area of every
    // point at least that high.
    let mut volume = 0.0;
    let mut slab: Vec<(f64, f64)> = Vec::with_capacity(by_z.len());
    for (index, point) in by_z.iter().enumerate() {
        slab.push((point[0], point[1]));
        let next_z = by_z.get(index + 1).map_or(reference[2], |next| next[2]);
        let height = point[2] - next_z;
        if height > 0.0 {
            volume += height * area_2d(&mut slab, reference[0], reference[1]);
        }
    }
    volume
}

#[cfg(test)]
mod tests {
    use super::*;
    use alloc::vec;

    #[test]
    fn dominance_table() {
        // (a, b, a dominates b, a weakly dominates b, incomparable)
        type Case<'a> = (&'a [f64], &'a [f64], bool, bool, bool);
        let cases: &[Case<'_>] = &[
            (&[1.0, 1.0], &[1.0, 1.0], false, true, false),
            (&[2.0, 1.0], &[1.0, 1.0], true, true, false),
            (&[1.0, 2.0], &[1.0, 1.0], true, true, false),
            (&[0.0, 2.0], &[1.0, 1.0], false, false, true),
            (&[0.0, 0.0], &[1.0, 1.0], false, false, false),
            (&[3.0, 3.0, 3.0], &[3.0, 3.0, 2.0], true, true, false),
            (&[f64::NAN, 3.0], &[1.0, 1.0], false, false, false),
            (&[5.0], &[4.0], true, true, false),
        ];
        for &(a, b, strict, weak, incomp) in cases {
            assert_eq!(dominates(a, b), strict, "dominates({a:?}, {b:?})");
            assert_eq!(
                weakly_dominates(a, b),
                weak,
                "weakly_dominates({a:?}, {b:?})"
            );
            assert_eq!(incomparable(a, b), incomp, "incomparable({a:?}, {b:?})");
        }
    }

    /// The indices no other point dominates, straight from the definition.
    fn by_definition(points: &[f64], n_objectives: usize) -> Vec<usize> {
        let point = |i: usize| &points[i * n_objectives..(i + 1) * n_objectives];
        let n_points = points.len() / n_objectives;
        (0..n_points)
            .filter(|&i| (0..n_points).all(|j| !dominates(point(j), point(i))))
            .collect()
    }

    #[test]
    fn every_size_and_dimension_agrees_with_the_definition() {
        // Coordinates on a coarse lattice (ties everywhere), with a NaN now and then, for every
        // number of points up to past the mask and every kernel's dimension.
        let mut state = 0x9e37_79b9_7f4a_7c15_u64;
        let mut next = move || {
            state = state
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1);
            (state >> 33) as u32
        };
        for n_objectives in 1..=4 {
            for n_points in 0..=70 {
                for _ in 0..20 {
                    let points: Vec<f64> = (0..n_points * n_objectives)
                        .map(|_| match next() % 40 {
                            0 => f64::NAN,
                            value => f64::from(value % 4),
                        })
                        .collect();
                    let expected = by_definition(&points, n_objectives);
                    assert_eq!(non_dominated(&points, n_objectives), expected, "{points:?}");
                    assert_eq!(non_dominated_pairwise(&points, n_objectives), expected);
                }
            }
        }
    }

    #[test]
    fn duplicates_are_all_kept() {
        let points = [1.0, 1.0, 1.0, 1.0, 0.5, 0.5];
        assert_eq!(non_dominated(&points, 2), vec![0, 1]);
        assert_eq!(non_dominated_sweep_2d(&points), vec![0, 1]);
    }

    #[test]
    fn sweep_handles_ties_in_either_objective() {
        // Equal first objective: only the larger second survives; equal second with larger first
        // dominates.
        let points = [1.0, 3.0, 1.0, 2.0, 2.0, 3.0, 0.0, 4.0, 2.0, 3.0];
        assert_eq!(non_dominated_pairwise(&points, 2), vec![2, 3, 4]);
        assert_eq!(non_dominated_sweep_2d(&points), vec![2, 3, 4]);
    }

    #[test]
    fn malformed_input_is_an_error() {
        assert_eq!(
            try_non_dominated(&[1.0], 0),
            Err(ParetoError::ZeroObjectives)
        );
        assert_eq!(
            try_non_dominated(&[1.0, 2.0, 3.0], 2),
            Err(ParetoError::RaggedPoints {
                len: 3,
                n_objectives: 2
            })
        );
        assert_eq!(
            hypervolume(&[1.0, 2.0], 2, &[0.0]),
            Err(ParetoError::ReferenceDimension {
                expected: 2,
                found: 1
            })
        );
        assert_eq!(
            hypervolume(&[1.0; 4], 4, &[0.0; 4]),
            Err(ParetoError::UnsupportedDimension { n_objectives: 4 })
        );
        assert_eq!(
            hypervolume(&[1.0, 2.0, f64::NAN, 1.0], 2, &[0.0, 0.0]),
            Err(ParetoError::NonFinite { point: Some(1) })
        );
        assert_eq!(
            hypervolume(&[1.0, 2.0], 2, &[f64::INFINITY, 0.0]),
            Err(ParetoError::NonFinite { point: None })
        );
    }

    #[test]
    fn hypervolume_by_hand() {
        // One point: a box.
        assert_eq!(hypervolume(&[3.0, 2.0], 2, &[1.0, 0.0]).unwrap(), 4.0);
        // A dominated point adds nothing.
        assert_eq!(
            hypervolume(&[3.0, 2.0, 2.0, 1.0], 2, &[1.0, 0.0]).unwrap(),
            4.0
        );
        // Points not beating the reference add nothing.
        assert_eq!(hypervolume(&[0.5, 9.0], 2, &[1.0, 0.0]).unwrap(), 0.0);
        assert_eq!(hypervolume(&[], 2, &[1.0, 0.0]).unwrap(), 0.0);
        // 3-D: two unit-overlapping boxes 2x1x1 and 1x1x2 from the origin: 2 + 2 - 1.
        let volume = hypervolume(&[2.0, 1.0, 1.0, 1.0, 1.0, 2.0], 3, &[0.0; 3]).unwrap();
        assert_eq!(volume, 3.0);
        // 1-D: the best point's distance from the reference.
        assert_eq!(hypervolume(&[2.0, 5.0, 3.0], 1, &[1.0]).unwrap(), 4.0);
    }
}
