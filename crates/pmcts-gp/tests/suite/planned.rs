//! A posterior's covariance conditioned on planned observations (places known, values not)
//! against the posterior that observed them, and sequential conditioning over it.

use pmcts_gp::{
    ConditionedCovariance, FitOptions, GpError, GridPosterior, SequentialConditioner, SparseGp,
};

use super::{KINDS, fitted, grid, max_abs_diff, smooth_data};

/// Cells a teammate plans to sample (one twice), and a trajectory of the planning robot.
const PLANNED: [usize; 5] = [12, 13, 22, 13, 40];
const TRAJECTORY: [usize; 4] = [30, 31, 22, 60];

#[test]
fn planned_observations_condition_the_variance_as_observing_them_would_and_leave_the_mean() {
    for (case, kind) in KINDS.into_iter().enumerate() {
        let gp = fitted(kind, 70 + case as u64, 30, 0.02);
        let points = grid(9);
        let posterior = GridPosterior::new(&gp, &points).unwrap();
        let m = posterior.n_points();
        let noise = posterior.noise_variance();
        let mut planned = ConditionedCovariance::default();
        posterior
            .condition_covariance(&PLANNED, noise, &mut planned)
            .unwrap();
        assert_eq!(planned.cells(), PLANNED);
        // The posterior that observed the planned cells, whatever was read there.
        for values in [[0.0; 5], [3.0, -1.0, 0.5, 2.0, -4.0]] {
            let mut observed = posterior.clone();
            for (&cell, &value) in PLANNED.iter().zip(&values) {
                observed.observe_grid(cell, value).unwrap();
            }
            let (mut want, mut got) = (vec![0.0; m], vec![0.0; m]);
            observed.variances(&mut want);
            for (i, g) in got.iter_mut().enumerate() {
                *g = planned.variance(i);
            }
            assert!(max_abs_diff(&want, &got) < 1e-12, "{kind:?}");
        }
        assert!(planned.total_variance() < posterior.total_variance());
        // A trajectory's gains over the planned covariance are its gains after the planned
        // cells in one sequence.
        let mut over = SequentialConditioner::over_planned(&posterior, &planned, 8).unwrap();
        let mut after = SequentialConditioner::with_capacity(&posterior, 16);
        for &cell in &PLANNED {
            after.add_grid_point(cell).unwrap();
        }
        for &cell in &TRAJECTORY {
            let want = after.add_grid_point(cell).unwrap();
            let got = over.add_grid_point(cell).unwrap();
            assert!((want - got).abs() < 1e-12 * want.abs().max(1.0), "{kind:?}");
            let index = cell + 1;
            let conditional = over.conditional_variance(index).unwrap();
            let reference = after.conditional_variance(index).unwrap();
            assert!((conditional - reference).abs() < 1e-12);
        }
        // A planned cell's own sample is worth less once a teammate will sample it.
        let mut alone = SequentialConditioner::with_capacity(&posterior, 1);
        let mut shared = SequentialConditioner::over_planned(&posterior, &planned, 1).unwrap();
        assert!(shared.add_grid_point(22).unwrap() < 0.5 * alone.add_grid_point(22).unwrap());
    }
}

#[test]
fn no_planned_cell_is_the_posterior_itself_bit_for_bit() {
    let gp = fitted(KINDS[0], 5, 25, 0.01);
    let posterior = GridPosterior::new(&gp, &grid(8)).unwrap();
    let mut planned = ConditionedCovariance::default();
    posterior
        .condition_covariance(&[], posterior.noise_variance(), &mut planned)
        .unwrap();
    let mut plain = SequentialConditioner::with_capacity(&posterior, 4);
    let mut over = SequentialConditioner::over_planned(&posterior, &planned, 4).unwrap();
    for cell in [3, 9, 9, 40] {
        let (a, b) = (
            plain.add_grid_point(cell).unwrap(),
            over.add_grid_point(cell).unwrap(),
        );
        assert_eq!(a.to_bits(), b.to_bits());
    }
    for i in 0..posterior.n_points() {
        assert_eq!(
            planned.variance(i).to_bits(),
            posterior.variance(i).to_bits()
        );
    }
}

#[test]
fn the_sparse_posterior_is_conditioned_the_same_way() {
    let (x, y) = smooth_data(11, 120);
    let kernel = pmcts_gp::Kernel::isotropic(KINDS[3], 0.8, 1.7).unwrap();
    let inducing: Vec<f64> = grid(5);
    let sparse = SparseGp::with_inducing(kernel, 0.02, &x, 2, &y, &inducing, FitOptions::default());
    let posterior = GridPosterior::from_sparse(&sparse.unwrap(), &grid(9)).unwrap();
    let mut planned = ConditionedCovariance::default();
    posterior
        .condition_covariance(&PLANNED, posterior.noise_variance(), &mut planned)
        .unwrap();
    let mut after = SequentialConditioner::with_capacity(&posterior, 8);
    for &cell in &PLANNED {
        after.add_grid_point(cell).unwrap();
    }
    for i in 0..posterior.n_points() {
        let want = after.conditional_variance(i).unwrap();
        assert!((planned.variance(i) - want).abs() < 1e-12, "cell {i}");
    }
}

#[test]
fn bad_planned_observations_are_errors_and_change_nothing() {
    let gp = fitted(KINDS[1], 9, 20, 0.01);
    let posterior = GridPosterior::new(&gp, &grid(6)).unwrap();
    let mut planned = ConditionedCovariance::default();
    posterior
        .condition_covariance(&[1, 2], posterior.noise_variance(), &mut planned)
        .unwrap();
    let before = (planned.cells().to_vec(), planned.total_variance());
    let m = posterior.n_points();
    assert!(matches!(
        posterior.condition_covariance(&[1, m], 0.01, &mut planned),
        Err(GpError::IndexOutOfRange { .. })
    ));
    for noise in [-1.0, f64::NAN, f64::INFINITY] {
        assert!(
            posterior
                .condition_covariance(&[1], noise, &mut planned)
                .is_err()
        );
    }
    // Without noise, a cell planned twice cannot be factorised.
    assert!(matches!(
        posterior.condition_covariance(&[3, 3], 0.0, &mut planned),
        Err(GpError::NotPositiveDefinite { .. })
    ));
    assert_eq!((planned.cells().to_vec(), planned.total_variance()), before);
    // A conditioner over planned observations has no covariance off the grid.
    let mut over = SequentialConditioner::over_planned(&posterior, &planned, 2).unwrap();
    assert!(matches!(
        over.add_point(&[1.0, 1.0]),
        Err(GpError::InvalidConfig {
            setting: "planned",
            ..
        })
    ));
    let other = GridPosterior::new(&gp, &grid(5)).unwrap();
    assert!(SequentialConditioner::over_planned(&other, &planned, 2).is_err());
}
