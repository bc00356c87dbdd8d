//! What the exact back end of a [`GridPosterior`] keeps to take back the samples of a batch
//! ([`GridPosterior::observe_points_with_noise`]) when a later one of them fails, so that the
//! batch is all or nothing.
//!
//! A sample of the exact back end can fail only after earlier samples of its batch have been
//! absorbed (its predictive variance plus noise not positive, which depends on them). The
//! covariance, the one large matrix that is not only appended to, is downdated after every
//! sample has passed; until then a sample appends to the factor, the whitened cross-covariance
//! `W^T` and the points, and rewrites only `O(n + m)` values (the grid mean, the whitened
//! targets, the sample-mean state). Those are copied here, the appended parts cut back: `O(n
//! + m)` per batch against the batch's `O(k (n^2 + n m + m^2))`.

use alloc::vec::Vec;

use crate::grid::offset::SampleMeanOffset;
use crate::grid::{Conditioning, GridPosterior};

/// The exact back end's state before a batch, in the parts a sample rewrites (see the
/// module docs).
pub(super) struct ExactRollback {
    /// Conditioning samples before the batch.
    n_conditioning: usize,
    /// Length of the storage of `W^T` before the batch (it may grow by whole columns).
    cross_len: usize,
    mean: Vec<f64>,
    whitened: Vec<f64>,
    y_offset: f64,
    sample_mean: Option<SampleMeanOffset>,
}

impl ExactRollback {
    /// The state of `posterior`, an exact back end, before a batch.
    pub(super) fn new(posterior: &GridPosterior) -> ExactRollback {
        let Conditioning::Exact {
            cross, whitened, ..
        } = &posterior.conditioning
        else {
            unreachable!("only the exact back end rolls back");
        };
        ExactRollback {
            n_conditioning: whitened.len(),
            cross_len: cross.len(),
            mean: posterior.mean.clone(),
            whitened: whitened.clone(),
            y_offset: posterior.y_offset,
            sample_mean: posterior.sample_mean.clone(),
        }
    }

    /// Puts `posterior` back as it was when this was taken: the rewritten parts copied back,
    /// the appended rows and columns of the factor and of `W^T` zeroed and cut off (the
    /// covariance was not touched).
    pub(super) fn restore(self, posterior: &mut GridPosterior) {
        let (dim, m) = (posterior.dim, posterior.m);
        let Conditioning::Exact {
            points,
            factor,
            cross,
            whitened,
        } = &mut posterior.conditioning
        else {
            unreachable!("only the exact back end rolls back");
        };
        let n = self.n_conditioning;
        factor.truncate(n);
        cross[n * m..].fill(0.0);
        cross.truncate(self.cross_len);
        points.truncate(n * dim);
        *whitened = self.whitened;
        posterior.mean = self.mean;
        posterior.y_offset = self.y_offset;
        posterior.sample_mean = self.sample_mean;
    }
}
