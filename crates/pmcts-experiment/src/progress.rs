//! Progress bars: one for the whole experiment and one per running trial.
//!
//! Bars draw on standard error only when it is a terminal (indicatif hides them otherwise), so
//! logs of batch jobs stay clean; they can also be switched off altogether.

use indicatif::{MultiProgress, ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::time::Duration;

/// The bars of one experiment run.
#[derive(Debug)]
pub(crate) struct Progress {
    bars: MultiProgress,
    overall: ProgressBar,
    sample_budget: u64,
}

impl Progress {
    /// Bars for `trials` trials of `sample_budget` samples each; hidden unless `show` and
    /// standard error is a terminal.
    pub(crate) fn new(show: bool, trials: usize, sample_budget: usize) -> Self {
        let target = if show {
            ProgressDrawTarget::stderr()
        } else {
            ProgressDrawTarget::hidden()
        };
        let bars = MultiProgress::with_draw_target(target);
        let overall = bars.add(ProgressBar::new(trials as u64));
        overall.set_style(
            ProgressStyle::with_template(
                "{prefix:>26} [{bar:30}] {pos}/{len} trials, {elapsed} elapsed, eta {eta}",
            )
            .unwrap_or_else(|_| ProgressStyle::default_bar())
            .progress_chars("=> "),
        );
        overall.set_prefix("experiment");
        Self {
            bars,
            overall,
            sample_budget: sample_budget as u64,
        }
    }

    /// A bar for one trial, labelled `label`.
    pub(crate) fn start_trial(&self, label: &str) -> TrialProgress {
        let bar = self.bars.add(ProgressBar::new(self.sample_budget));
        bar.set_style(
            ProgressStyle::with_template("{prefix:>26} [{bar:30}] {pos}/{len} samples, {elapsed}")
                .unwrap_or_else(|_| ProgressStyle::default_bar())
                .progress_chars("=> "),
        );
        bar.set_prefix(label.to_owned());
        bar.enable_steady_tick(Duration::from_millis(500));
        TrialProgress { bar }
    }

    /// Marks one trial finished.
    pub(crate) fn finish_trial(&self, trial: TrialProgress) {
        trial.bar.finish_and_clear();
        self.bars.remove(&trial.bar);
        self.overall.inc(1);
    }

    /// Removes every bar.
    pub(crate) fn finish(&self) {
        self.overall.finish_and_clear();
    }
}

/// The progress bar of one running trial; the trial reports its sample count to it.
#[derive(Debug)]
pub struct TrialProgress {
    bar: ProgressBar,
}

impl TrialProgress {
    /// A bar that is never drawn (for callers that run trials outside an experiment).
    #[must_use]
    pub fn hidden() -> Self {
        Self {
            bar: ProgressBar::hidden(),
        }
    }

    /// Reports that the trial has taken `samples` samples so far.
    pub fn set_samples(&self, samples: usize) {
        self.bar.set_position(samples as u64);
    }
}
