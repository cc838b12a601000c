//! The simulation around the engines: the scenario schema, initial conditions, the run loop with
//! its output schedules, and the output writers.

pub mod build;
pub mod checkpoint;
pub mod coupling;
pub mod derived;
pub mod efficiency;
pub mod fill;
pub mod memory;
pub mod model;
pub mod output;
pub mod raceway;
pub mod run;
pub mod scenario;
pub mod sources;
