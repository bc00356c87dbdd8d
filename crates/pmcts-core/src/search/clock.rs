//! Elapsed time for a search's wall-time budget, injected so the core needs no operating system.

use core::time::Duration;

/// A source of elapsed time, injected so the core needs no operating system.
pub trait Clock {
    /// Time since an arbitrary fixed origin; must not decrease.
    fn now(&self) -> Duration;
}

/// A clock that never advances: only the iteration cap limits a search that uses it.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct NoClock;

impl Clock for NoClock {
    fn now(&self) -> Duration {
        Duration::ZERO
    }
}

/// The operating system's monotonic clock.
#[cfg(feature = "std")]
#[derive(Clone, Copy, Debug)]
pub struct StdClock(std::time::Instant);

#[cfg(feature = "std")]
impl Default for StdClock {
    fn default() -> Self {
        Self(std::time::Instant::now())
    }
}

#[cfg(feature = "std")]
impl Clock for StdClock {
    fn now(&self) -> Duration {
        self.0.elapsed()
    }
}
