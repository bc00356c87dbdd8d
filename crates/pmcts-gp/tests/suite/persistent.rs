//! Persistent inducing points: [`update_inducing_points`] keeps the points where nothing new
//! was sampled, moves a few to where the samples went, and never more than it may.

use pmcts_gp::{FitOptions, GpError, Kernel, KernelKind, update_inducing_points};

use super::KINDS;

/// Squared distance from `p` to the nearest of `points` (row-major, 2-D).
fn nearest2(points: &[f64], p: &[f64]) -> f64 {
    points
        .chunks_exact(2)
        .map(|q| (q[0] - p[0]).powi(2) + (q[1] - p[1]).powi(2))
        .fold(f64::INFINITY, f64::min)
}

/// The mean Nyström residual `k(c, c) - k(c, Z) K(Z, Z)^-1 k(Z, c)` over the candidates,
/// by an exact GP's latent predictive variance with tiny noise on the inducing points.
fn mean_residual(kernel: &Kernel, inducing: &[f64], candidates: &[f64]) -> f64 {
    let zeros = vec![0.0; inducing.len() / 2];
    let gp = pmcts_gp::ExactGp::fit(
        kernel.clone(),
        1e-10,
        inducing,
        2,
        &zeros,
        FitOptions::default(),
    )
    .unwrap();
    let t = candidates.len() / 2;
    let (mut mean, mut variance) = (vec![0.0; t], vec![0.0; t]);
    gp.predict(
        candidates,
        &mut mean,
        &mut variance,
        pmcts_gp::PredictiveVariance::Latent,
    )
    .unwrap();
    variance.iter().sum::<f64>() / t as f64
}

/// A 6 x 6 lattice of inducing points over `[0, 5]^2` (spacing 1).
fn lattice() -> Vec<f64> {
    (0..36)
        .flat_map(|i| [(i % 6) as f64, (i / 6) as f64])
        .collect()
}

#[test]
fn points_move_to_a_new_region_and_nowhere_else() {
    for kind in KINDS {
        let kernel = Kernel::isotropic(kind, 1.0, 1.0).unwrap();
        let mut inducing = lattice();
        // Two near-duplicates in the lattice's corner: the most redundant pair.
        inducing.extend([0.02, 0.0]);
        // The robot went east, beyond the lattice.
        let candidates: Vec<f64> = (0..20)
            .flat_map(|i| [8.0 + 0.25 * (i % 5) as f64, 1.0 + (i / 5) as f64])
            .collect();
        let before = mean_residual(&kernel, &inducing, &candidates);
        let update = update_inducing_points(
            &kernel,
            &inducing,
            &candidates,
            2,
            4,
            0.01,
            &FitOptions::default(),
        )
        .unwrap();
        assert!(!update.moves.is_empty(), "{kind:?}: nothing moved");
        assert!(update.moves.len() <= 4);
        let moved: Vec<usize> = update.moves.iter().map(|m| m.0).collect();
        for (j, (old, new)) in inducing
            .chunks_exact(2)
            .zip(update.points.chunks_exact(2))
            .enumerate()
        {
            if moved.contains(&j) {
                // A moved point lands on a candidate.
                assert!(nearest2(&candidates, new) == 0.0, "{kind:?}: {new:?}");
            } else {
                assert_eq!(old, new, "{kind:?}: point {j} changed without a move");
            }
        }
        // Of the near-duplicates (indices 0 and 36) at most one goes.
        assert!(
            !(moved.contains(&0) && moved.contains(&36)),
            "{kind:?}: {moved:?}"
        );
        let after = mean_residual(&kernel, &update.points, &candidates);
        assert!(after < 0.8 * before, "{kind:?}: {before} -> {after}");
    }
}

#[test]
fn samples_where_the_points_already_are_move_nothing() {
    let kernel = Kernel::isotropic(KernelKind::Rbf, 1.0, 1.5).unwrap();
    let inducing = lattice();
    // Candidates inside the lattice, at most half a spacing from a point.
    let candidates: Vec<f64> = (0..25)
        .flat_map(|i| [0.5 + (i % 5) as f64, 0.5 + (i / 5) as f64])
        .collect();
    let update = update_inducing_points(
        &kernel,
        &inducing,
        &candidates,
        2,
        10,
        0.01,
        &FitOptions::default(),
    )
    .unwrap();
    assert!(update.moves.is_empty(), "{:?}", update.moves);
    assert_eq!(update.points, inducing);
}

#[test]
fn no_moves_allowed_or_no_candidates_change_nothing_and_bad_input_is_an_error() {
    let kernel = Kernel::isotropic(KernelKind::Matern32, 1.0, 1.0).unwrap();
    let inducing = lattice();
    let far = [20.0, 20.0, 21.0, 20.0];
    let options = FitOptions::default();
    for (candidates, moves) in [(&far[..], 0), (&[][..], 5)] {
        let update =
            update_inducing_points(&kernel, &inducing, candidates, 2, moves, 0.0, &options)
                .unwrap();
        assert!(update.moves.is_empty());
        assert_eq!(update.points, inducing);
    }
    assert!(matches!(
        update_inducing_points(&kernel, &[], &far, 2, 1, 0.0, &options),
        Err(GpError::InvalidConfig { .. })
    ));
    assert!(matches!(
        update_inducing_points(&kernel, &inducing, &[1.0, f64::NAN], 2, 1, 0.0, &options),
        Err(GpError::NonFiniteInput { .. })
    ));
    assert!(update_inducing_points(&kernel, &inducing, &far[..3], 2, 1, 0.0, &options).is_err());
    assert!(matches!(
        update_inducing_points(&kernel, &inducing, &far, 2, 1, -1.0, &options),
        Err(GpError::InvalidConfig { .. })
    ));
}
