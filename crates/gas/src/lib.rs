//! gas (docs to come)

pub mod bc;
pub mod drag;
mod error;
pub mod grid;
mod solver;

pub use bc::{
    raceway_factor, tuyere_flow, BoundaryConditions, BoxFace, FaceBc, Ramp, Tuyere, TuyereFlow,
    NORMAL_PRESSURE, NORMAL_TEMPERATURE,
};
pub use error::GasError;
pub use grid::{Cell, CellField, FaceField, FaceFields, Field, Grid, Location, X, Y, Z};
pub use solver::{GasProps, GasSolver, SolaParams, StepReport};
