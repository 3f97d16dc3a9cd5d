//! How a long computation reports its progress to whatever shows it, without knowing what
//! that is (a terminal's progress bar, a log, nothing): a trait whose methods all default
//! to doing nothing, so that a library takes `&dyn Progress` and a caller that does not
//! care passes [`Quiet`].

/// Progress of a computation in stages; every method may be called from any thread.
pub trait Progress: Sync {
    /// A new stage named `what` with `total` steps (0 when the count is not known).
    fn stage(&self, _what: &str, _total: u64) {}
    /// `steps` more steps of the current stage are done.
    fn advance(&self, _steps: u64) {}
}

/// Reports nothing.
#[derive(Debug, Clone, Copy, Default)]
pub struct Quiet;

impl Progress for Quiet {}
