//! Full-resolution maps: the GP's posterior mean (and, on request, standard deviation) on a
//! grid of any size, blocked and in parallel.
//!
//! The planner keeps the GP's covariance over the small planning grid only; the map a user
//! looks at, and every metric, lives on the estimation grid, which may hold the field's full
//! resolution (129,600 cells for a 360 x 360 grid). A map costs `O(n)` per cell for the exact
//! GP (a kernel expansion over its `n` samples) and `O(M)` for the sparse one (over its `M`
//! inducing points); the standard deviation costs `O(n^2)` / `O(M^2)` per cell. The cells are
//! split into fixed blocks of [`BLOCK`] cells, each evaluated with one kernel block and one
//! matrix product, and the blocks run on the rayon thread pool (with the default feature
//! `parallel`; one after the other without it). Block boundaries do not depend on the number of
//! threads, so a map is the same, bit for bit, at any thread count and with either build.
//!
//! ```
//! use pmcts_gp::{ExactGp, FitOptions, GridPosterior, Kernel, KernelKind};
//! use pmcts_sim::GridSpec;
//! use pmcts_sim::map::posterior_map;
//!
//! let kernel = Kernel::isotropic(KernelKind::Rbf, 1.0, 300.0).unwrap();
//! let gp = ExactGp::fit(kernel, 0.01, &[500.0, 500.0], 2, &[0.8], FitOptions::default()).unwrap();
//! let planning = GridSpec::over(10, 10, 1000.0, 1000.0);
//! let posterior = GridPosterior::new(&gp, &planning.centres()).unwrap();
//! // A map at ten times the planning grid's resolution.
//! let fine = GridSpec::over(100, 100, 1000.0, 1000.0);
//! let (mut mean, mut std) = (vec![0.0; fine.len()], vec![0.0; fine.len()]);
//! posterior_map(&posterior, &fine.centres(), &mut mean, Some(&mut std)).unwrap();
//! let centre = fine.cell_of(500.0, 500.0);
//! assert!(mean[centre] > 0.7 && std[centre] < 0.2);
//! ```

use pmcts_gp::{GpError, GridPosterior};
#[cfg(feature = "parallel")]
use rayon::prelude::*;

use crate::SimError;
use crate::world::World;

/// Cells per block of a map.
pub const BLOCK: usize = 512;

/// The posterior mean of `posterior` at `points` (row-major `[x, y]` pairs) into `mean`, and
/// the latent standard deviation into `std_dev` when given, in parallel blocks.
///
/// # Errors
/// [`GpError`] for a non-finite point or mismatched lengths.
pub fn posterior_map(
    posterior: &GridPosterior,
    points: &[f64],
    mean: &mut [f64],
    std_dev: Option<&mut [f64]>,
) -> Result<(), GpError> {
    let n = points.len() / 2;
    if !points.len().is_multiple_of(2) || mean.len() != n {
        return Err(GpError::DimensionMismatch {
            expected: 2 * mean.len(),
            found: points.len(),
        });
    }
    let predictor = posterior.predictor();
    if let Some(std_dev) = &std_dev
        && std_dev.len() != n
    {
        return Err(GpError::DimensionMismatch {
            expected: n,
            found: std_dev.len(),
        });
    }
    let block = |(points, mean, std_dev): (&[f64], &mut [f64], Option<&mut [f64]>)| match std_dev {
        None => predictor.mean(points, mean),
        Some(std_dev) => {
            predictor.mean_and_variance(points, mean, std_dev)?;
            for value in std_dev.iter_mut() {
                *value = value.max(0.0).sqrt();
            }
            Ok(())
        }
    };
    #[cfg(feature = "parallel")]
    {
        let point_blocks = points.par_chunks(2 * BLOCK);
        match std_dev {
            None => point_blocks
                .zip(mean.par_chunks_mut(BLOCK))
                .try_for_each(|(points, mean)| block((points, mean, None))),
            Some(std_dev) => point_blocks
                .zip(mean.par_chunks_mut(BLOCK))
                .zip(std_dev.par_chunks_mut(BLOCK))
                .try_for_each(|((points, mean), std_dev)| block((points, mean, Some(std_dev)))),
        }
    }
    #[cfg(not(feature = "parallel"))]
    {
        let point_blocks = points.chunks(2 * BLOCK);
        match std_dev {
            None => point_blocks
                .zip(mean.chunks_mut(BLOCK))
                .try_for_each(|(points, mean)| block((points, mean, None))),
            Some(std_dev) => point_blocks
                .zip(mean.chunks_mut(BLOCK))
                .zip(std_dev.chunks_mut(BLOCK))
                .try_for_each(|((points, mean), std_dev)| block((points, mean, Some(std_dev)))),
        }
    }
}

/// The map a mission scores: the GP mean on its world's estimation grid.
///
/// When the estimation grid is the planning grid, the mean is the planning posterior's own
/// (`O(m)`, the same numbers the planner sees); otherwise it is a [`posterior_map`] over the
/// estimation grid's cell centres.
#[derive(Debug)]
pub(crate) struct EstimationMap {
    /// Cell centres of the estimation grid; `None` when it is the planning grid.
    centres: Option<Vec<f64>>,
    mean: Vec<f64>,
}

impl EstimationMap {
    pub(crate) fn new(world: &World) -> EstimationMap {
        let grid = world.grid();
        EstimationMap {
            centres: (grid != world.planning_grid()).then(|| grid.centres()),
            mean: vec![0.0; grid.len()],
        }
    }

    /// Recomputes the map from `posterior` (over the planning grid).
    pub(crate) fn update(&mut self, posterior: &GridPosterior) -> Result<(), SimError> {
        match &self.centres {
            None => posterior.means(&mut self.mean),
            Some(centres) => posterior_map(posterior, centres, &mut self.mean, None)?,
        }
        Ok(())
    }

    pub(crate) fn mean(&self) -> &[f64] {
        &self.mean
    }

    pub(crate) fn into_mean(self) -> Vec<f64> {
        self.mean
    }
}
