//! The gas's physical properties and the SOLA method's numerical parameters, each checked.

use crate::GasError;

/// Physical properties of the gas.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct GasProps {
    /// Density ρ_g, kg/m³ (constant: the gas is incompressible).
    pub density: f64,
    /// Dynamic viscosity μ_g, Pa·s (used only by the drag closures; the flow is inviscid).
    pub viscosity: f64,
}

impl GasProps {
    /// Air at 20 °C (docs/physics.md, "Reference numbers").
    pub const AIR_20C: GasProps = GasProps {
        density: 1.205,
        viscosity: 1.81e-5,
    };

    pub(super) fn validate(&self) -> Result<(), GasError> {
        let positive = |x: f64| x.is_finite() && x > 0.0;
        if !(positive(self.density) && positive(self.viscosity)) {
            return Err(GasError::Props(format!(
                "density = {} and viscosity = {} must be positive and finite",
                self.density, self.viscosity
            )));
        }
        Ok(())
    }
}

/// Numerical parameters of the SOLA method.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SolaParams {
    /// Donor-cell weight α ∈ (0, 1] of SOLA's advection blend: 1 is full donor cell (upwind),
    /// smaller values add centred differencing. Also caps the Courant number (Hirt et al.:
    /// stability needs |u|Δt/Δx < α).
    pub alpha: f64,
    /// Over-relaxation ω ∈ (0, 2) of the pressure iteration.
    pub omega: f64,
    /// Convergence: max|D| ≤ tolerance·U_ref/Δx_min (see [`StepReport::threshold`](super::StepReport::threshold)).
    pub tolerance: f64,
    /// Sweeps after which the iteration gives up and reports `converged = false`.
    pub max_iterations: usize,
    /// Courant number of [`GasSolver::max_stable_dt`](super::GasSolver::max_stable_dt).
    pub courant: f64,
    /// Lower bound of the velocity scale U_ref of the convergence test, m/s.
    pub reference_velocity: f64,
    /// Grids with at least this many cells run their kernels on the rayon pool; smaller ones run
    /// sequentially. Either way the arithmetic, and so the result, is the same bit for bit.
    pub parallel_min_cells: usize,
}

impl Default for SolaParams {
    fn default() -> Self {
        SolaParams {
            alpha: 1.0,
            omega: 1.7,
            tolerance: 1e-4,
            max_iterations: 20_000,
            courant: 0.9,
            reference_velocity: 0.0,
            parallel_min_cells: 10_000,
        }
    }
}

impl SolaParams {
    pub(super) fn validate(&self) -> Result<(), GasError> {
        let bad = |m: String| Err(GasError::Params(m));
        if !(self.alpha > 0.0 && self.alpha <= 1.0) {
            return bad(format!("alpha = {} must be in (0, 1]", self.alpha));
        }
        if !(self.omega > 0.0 && self.omega < 2.0) {
            return bad(format!("omega = {} must be in (0, 2)", self.omega));
        }
        if !(self.tolerance > 0.0 && self.tolerance.is_finite()) {
            return bad(format!("tolerance = {} must be positive", self.tolerance));
        }
        if self.max_iterations == 0 {
            return bad("max_iterations must be at least 1".into());
        }
        if !(self.courant > 0.0 && self.courant <= 1.0) {
            return bad(format!("courant = {} must be in (0, 1]", self.courant));
        }
        if !(self.reference_velocity >= 0.0 && self.reference_velocity.is_finite()) {
            return bad(format!(
                "reference_velocity = {} must be ≥ 0",
                self.reference_velocity
            ));
        }
        Ok(())
    }
}
