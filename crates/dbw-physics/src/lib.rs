//! The physics of damp-by-wire (Guglielmino et al., "Damp-by-wire: magnetorheological vs.
//! friction dampers", IFAC 2005): a quarter car on a random road, damped by a
//! magnetorheological or a friction damper, each driven through its actuator by a
//! fuzzified variable-structure controller.
//!
//! This crate knows nothing of ROS. The graph's nodes are thin adapters around its blocks
//! ([`schedule::StepBlock`]s: the road, the plant with its sensors, the controller, the
//! damper or an idealised actuator), and [`schedule::Schedule`] steps the same blocks in
//! process, in the one order of a step that [`schedule`] writes down.
#![warn(missing_docs)]

pub mod bouc_wen;
pub mod characteristics;
pub mod controller;
pub mod damper;
pub mod drives;
pub mod effects;
pub mod hydraulics;
pub mod idealised;
pub mod indices;
pub mod iso2631;
pub mod linear;
pub mod measurement;
pub mod numerics;
pub mod params;
pub mod progress;
pub mod quarter_car;
pub mod road;
pub mod runner;
pub mod schedule;
pub mod sensor_set;
pub mod signals;
pub mod spectral;
pub mod stroke;
pub mod trace;
