//! The damp-by-wire ROS 2 nodes: thin adapters that parse the ROS command line, load the
//! parameters, wire the topics and hand each exchange step to the blocks of `dbw-physics`.
//!
//! The step protocol (lockstep mode), which any outside node that takes one of these
//! nodes' places must follow, is written down in README.md ("The ROS 2 graph").
#![warn(missing_docs)]
// NodeError carries ParamError, whose variants hold the file, key, value and expectation
// for their messages; they are made at start-up or once at a failure, never per step.
#![allow(clippy::result_large_err)]

pub mod args;
pub mod context;
pub mod controller_node;
pub mod damper_node;
pub mod harness;
pub mod latency;
pub mod lockstep;
pub mod os_shim;
pub mod plant_node;
pub mod player_node;
pub mod recorder_node;
pub mod road_node;
pub mod runtime;
pub mod step_trace;
pub mod topics;
