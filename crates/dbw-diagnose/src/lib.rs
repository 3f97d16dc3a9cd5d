//! The sim-to-real diagnosis of damp-by-wire.
//!
//! Given a measured run (a bag of the graph's four topics, whoever wrote it) and the model
//! of `params/`, it says where the gap lies (each block replayed open loop on its recorded
//! inputs, against a noise floor), which effect of the library causes it (fitted on one part
//! of the data, judged on another), and how far the gap shrinks once that effect is added;
//! `none` when there is no gap and `unexplained` when no effect of the library explains it.
//!
//! - [`series`]: a trace as channels; [`noise`] and [`floor`]: what a residual is measured
//!   against; [`replay`]: the blocks on recorded inputs; [`hypothesis`]: the model with
//!   effects; [`diagnose`]: the search and the verdict; [`closed_loop`]: the gap in the
//!   signals and the indices.
#![warn(missing_docs)]

pub mod bench;
pub mod benchmark;
pub mod closed_loop;
pub mod diagnose;
pub mod floor;
pub mod hypothesis;
pub mod identity;
pub mod measured;
pub mod noise;
pub mod plot;
pub mod remainder;
pub mod replay;
pub mod report;
pub mod sensors;
pub mod series;
pub mod stats;
pub mod study;
pub mod verdict;

pub use diagnose::{Diagnosis, Options, Parts, diagnose};
pub use verdict::Status;
