//! The one error type of the crate.

use std::fmt;

/// What is wrong with a grid, the gas properties, the solver parameters, the boundary conditions
/// or the fields handed to [`GasSolver::step`](crate::GasSolver::step).
///
/// The message names the offending quantity, so that a caller can map it to its own input key.
#[derive(Clone, Debug, PartialEq)]
pub enum GasError {
    /// The grid is malformed (no cells, an empty or inverted box, spacing that does not match).
    Grid(String),
    /// Gas density or viscosity is not positive and finite.
    Props(String),
    /// A numerical parameter of the SOLA method is out of range.
    Params(String),
    /// A face boundary condition is inconsistent.
    Boundary(String),
    /// Tuyere number `index` (its position in [`BoundaryConditions::tuyeres`](crate::BoundaryConditions::tuyeres)) is invalid.
    Tuyere {
        /// Position in the tuyere list.
        index: usize,
        /// What is wrong.
        message: String,
    },
    /// A field passed to a step is of the wrong shape or holds an invalid value.
    Input(String),
}

impl fmt::Display for GasError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            GasError::Grid(m) => write!(f, "gas grid: {m}"),
            GasError::Props(m) => write!(f, "gas properties: {m}"),
            GasError::Params(m) => write!(f, "SOLA parameters: {m}"),
            GasError::Boundary(m) => write!(f, "gas boundary: {m}"),
            GasError::Tuyere { index, message } => write!(f, "tuyere {index}: {message}"),
            GasError::Input(m) => write!(f, "gas step input: {m}"),
        }
    }
}

impl std::error::Error for GasError {}

impl From<crate::bc::BcFault> for GasError {
    fn from(fault: crate::bc::BcFault) -> Self {
        match fault {
            crate::bc::BcFault::Tuyere { index, message } => GasError::Tuyere { index, message },
            other => GasError::Boundary(other.to_string()),
        }
    }
}
