//! Property tests of the non-dominated set and the hypervolume.

use pmcts_core::pareto::{
    dominates, hypervolume, non_dominated, non_dominated_pairwise, non_dominated_sweep_2d,
    weakly_dominates,
};
use proptest::prelude::*;

/// Points on a small integer lattice, so ties and duplicates are common.
fn lattice_points(n_objectives: usize) -> impl Strategy<Value = Vec<f64>> {
    prop::collection::vec(0i32..6, 0..=24 * n_objectives).prop_map(move |mut values| {
        values.truncate(values.len() / n_objectives * n_objectives);
        values.into_iter().map(f64::from).collect()
    })
}

fn point(points: &[f64], d: usize, i: usize) -> &[f64] {
    &points[i * d..(i + 1) * d]
}

proptest! {
    #[test]
    fn front_is_mutually_non_dominated_and_covers_the_rest(
        (d, points) in (1usize..=4).prop_flat_map(|d| (Just(d), lattice_points(d)))
    ) {
        let front = non_dominated(&points, d);
        let n = points.len() / d;
        for &i in &front {
            for &j in &front {
                prop_assert!(!dominates(point(&points, d, j), point(&points, d, i)));
            }
        }
        for i in (0..n).filter(|i| !front.contains(i)) {
            prop_assert!(front.iter().any(|&j| dominates(point(&points, d, j), point(&points, d, i))),
                "excluded point {} is dominated by a member", i);
        }
        prop_assert!(front.windows(2).all(|w| w[0] < w[1]), "ascending");
    }

    #[test]
    fn sweep_equals_pairwise_in_2d(points in lattice_points(2)) {
        prop_assert_eq!(non_dominated_sweep_2d(&points), non_dominated_pairwise(&points, 2));
        prop_assert_eq!(non_dominated(&points, 2), non_dominated_pairwise(&points, 2));
    }

    #[test]
    fn sweep_equals_pairwise_on_large_continuous_sets(
        points in prop::collection::vec(-1e3f64..1e3, 0..400).prop_map(|mut v| { v.truncate(v.len() / 2 * 2); v })
    ) {
        prop_assert_eq!(non_dominated(&points, 2), non_dominated_pairwise(&points, 2));
    }

    #[test]
    fn front_is_invariant_to_input_order(points in lattice_points(3), rotation in 0usize..24) {
        let d = 3;
        let n = points.len() / d;
        prop_assume!(n > 0);
        let shift = rotation % n;
        // Rotate the points by `shift` and map the front back to the original indices.
        let rotated: Vec<f64> = (0..n).flat_map(|i| point(&points, d, (i + shift) % n).to_vec()).collect();
        let mut mapped: Vec<usize> = non_dominated(&rotated, d).into_iter().map(|i| (i + shift) % n).collect();
        mapped.sort_unstable();
        prop_assert_eq!(mapped, non_dominated(&points, d));
    }

    #[test]
    fn hypervolume_matches_brute_force_counting(points in lattice_points(2), points3 in lattice_points(3)) {
        // On an integer lattice with reference 0, the hypervolume is the number of unit cells
        // (lower corner c, c_d in 0..5) whose upper corner some point weakly dominates.
        let count_2d = (0..5).flat_map(|x| (0..5).map(move |y| [f64::from(x + 1), f64::from(y + 1)]))
            .filter(|corner| points.chunks_exact(2).any(|p| weakly_dominates(p, corner)))
            .count();
        prop_assert_eq!(hypervolume(&points, 2, &[0.0, 0.0]).unwrap(), count_2d as f64);
        let count_3d = (0..5).flat_map(|x| (0..5).flat_map(move |y| (0..5).map(move |z| [f64::from(x + 1), f64::from(y + 1), f64::from(z + 1)])))
            .filter(|corner| points3.chunks_exact(3).any(|p| weakly_dominates(p, corner)))
            .count();
        prop_assert_eq!(hypervolume(&points3, 3, &[0.0; 3]).unwrap(), count_3d as f64);
    }

    #[test]
    fn hypervolume_of_the_front_equals_that_of_the_set(points in lattice_points(3)) {
        let front = non_dominated(&points, 3);
        let front_points: Vec<f64> = front.iter().flat_map(|&i| point(&points, 3, i).to_vec()).collect();
        prop_assert_eq!(hypervolume(&front_points, 3, &[0.0; 3]).unwrap(), hypervolume(&points, 3, &[0.0; 3]).unwrap());
    }
}
