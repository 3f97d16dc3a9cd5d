//! The paper's Table 2 (Guglielmino et al., IFAC 2005) as a library, for the CLI's
//! `table2` and `report` and for any tool that needs its optimisation:
//!
//! - [`table`]: every cell (passive, MRD, FD; 50 and 90 km/h; poor road B and good road A)
//!   optimised on training seeds and measured on held-out seeds, beside the paper's
//!   numbers, with the checks of the issues; the search ([`table::Config`] says what to
//!   run) uses the optimisers of [`dbw_ident::optim`];
//! - [`ladder`]: from an ideal force actuator running eq 10 to the paper's system, one
//!   change per rung, and the classic semi-active laws beside it;
//! - [`capacity`]: the comfort ratio against the damper's force capacity.
//!
//! No file is written here: the CLI writes the tables, the JSON, the plots and the cells'
//! parameter files.

pub mod capacity;
pub mod ladder;
pub mod table;

pub use table::{
    Car, Cell, CellLaw, CellTask, Check, Config, ConstantInput, Index, LawSummary, PAPER, Road,
    Settings, System, Table2, TableSettings, assemble, cell_scenario, collect_cells, compute,
    compute_cell, parameter_file, render,
};

/// Why a table could not be computed.
#[derive(Debug, thiserror::Error)]
pub enum Table2Error {
    /// The parameters did not load, or a scenario does not fit together.
    #[error(transparent)]
    Sim(Box<dbw_physics::runner::SimError>),
    /// A run that must succeed failed (a reference run, a held-out run).
    #[error("{what} failed: {source}")]
    Run {
        /// Which run.
        what: String,
        /// Why.
        #[source]
        source: Box<dbw_physics::runner::SimError>,
    },
    /// The law's setting as loaded fails, so no optimum can be trusted: the model's
    /// failure, not the optimiser's.
    #[error("{cell}: the nominal setting fails: {failure}")]
    NominalFails {
        /// The cell or row.
        cell: String,
        /// The first failed run.
        failure: String,
    },
    /// Something the computation needs was not there (a paper cell, a result).
    #[error("{0}")]
    Missing(String),
}

impl From<dbw_physics::runner::SimError> for Table2Error {
    fn from(e: dbw_physics::runner::SimError) -> Self {
        Table2Error::Sim(Box::new(e))
    }
}

/// `Option` → [`Table2Error::Missing`] with what was looked for.
pub(crate) trait OrMissing<T> {
    fn or_missing(self, what: impl Into<String>) -> Result<T, Table2Error>;
}

impl<T> OrMissing<T> for Option<T> {
    fn or_missing(self, what: impl Into<String>) -> Result<T, Table2Error> {
        self.ok_or_else(|| Table2Error::Missing(what.into()))
    }
}
