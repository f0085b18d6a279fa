//! The stage timers' clock: [`std::time::Instant`], except on `wasm32-unknown-unknown`,
//! where `Instant::now` traps (that target has no clock without JavaScript). There every
//! reading is zero, so [`StepStats::stage_time`](crate::StepStats::stage_time) and the
//! accuracy scenes' costs read zero; the simulation is unchanged.

use std::time::Duration;

/// A started timer.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Stopwatch {
    #[cfg(not(all(target_arch = "wasm32", target_os = "unknown")))]
    start: std::time::Instant,
}

impl Stopwatch {
    /// Starts a timer.
    #[inline]
    pub(crate) fn start() -> Self {
        Self {
            #[cfg(not(all(target_arch = "wasm32", target_os = "unknown")))]
            start: std::time::Instant::now(),
        }
    }

    /// The time since [`start`](Self::start) (zero without a clock).
    #[inline]
    pub(crate) fn elapsed(&self) -> Duration {
        #[cfg(not(all(target_arch = "wasm32", target_os = "unknown")))]
        return self.start.elapsed();
        #[cfg(all(target_arch = "wasm32", target_os = "unknown"))]
        return Duration::ZERO;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_native_stopwatch_advances() {
        let w = Stopwatch::start();
        std::thread::sleep(Duration::from_millis(2));
        assert!(w.elapsed() >= Duration::from_millis(2));
    }
}
