//! Numbers derived from a scenario for the user to read: the time step against the contact time,
//! the gas grid, and what each tuyere delivers at full blast. `raceway check` prints them and
//! `summary.json` keeps them.

use crate::scenario::{GasSetup, Scenario};
use serde::Serialize;

/// Numbers derived from a scenario, printed by `raceway check` and kept in `summary.json`.
#[derive(Debug, Clone, Serialize, serde::Deserialize)]
pub struct Derived {
    pub particles: usize,
    /// Shortest contact duration t_c, particle–particle or particle–wall, s.
    pub contact_time: f64,
    pub dt: f64,
    pub dt_over_contact_time: f64,
    pub steps: u64,
    pub skin: f64,
    pub solid_volume: f64,
    pub total_mass: f64,
    /// Gas cells along x, y, z and their size, m (with `[gas]`).
    pub gas_cells: Option<[usize; 3]>,
    pub gas_cell_size: Option<[f64; 3]>,
    /// The voidage of each `[[fixed_bed]]`, `"initial"` resolved.
    #[serde(default)]
    pub fixed_bed_voidage: Vec<f64>,
    /// What each tuyere delivers at full blast, in the gas crate's tuyere order.
    #[serde(default)]
    pub tuyeres: Vec<TuyereNumbers>,
    /// When every inlet is at full blast (the latest `start + ramp`), s; `None` without gas.
    #[serde(default)]
    pub full_blast: Option<f64>,
    /// The settling margin after full blast before the default efficiency and analysis windows
    /// open, s (`output.efficiency_margin` with its default).
    #[serde(default)]
    pub efficiency_margin: f64,
}

/// The blast numbers of `sc`: each tuyere's, when all inlets are at full blast, and the margin
/// after it.
pub(crate) fn blast_numbers(
    sc: &Scenario,
    setup: Option<&GasSetup>,
) -> (Vec<TuyereNumbers>, Option<f64>, f64) {
    let tuyeres = setup.map_or_else(Vec::new, |g| tuyere_numbers(sc, g));
    let full_blast = sc.full_blast();
    let margin = sc.output.margin();
    (tuyeres, full_blast, margin)
}

/// A tuyere's numbers at full blast: the flow, the velocity and the raceway factor
/// RF = ρ_g u_g²/(ρ_p g d_p) with each of the two particle diameters.
#[derive(Debug, Clone, Serialize, serde::Deserialize)]
pub struct TuyereNumbers {
    pub face: String,
    pub center: [f64; 3],
    /// D_T, m.
    pub diameter: f64,
    /// Nm³/s.
    pub blast_volume: f64,
    /// K.
    pub temperature: f64,
    /// m³/s at the blast temperature.
    pub actual_volume_flow: f64,
    /// u_g, m/s.
    pub velocity: f64,
    /// RF with the DEM diameter (what `raceway check` prints); `None` without gravity.
    pub raceway_factor: Option<f64>,
    /// RF with the drag diameter, the real particles' size; `None` without gravity.
    pub raceway_factor_drag: Option<f64>,
    /// The DEM and drag diameters that went into the two, m.
    pub dem_diameter: f64,
    pub drag_diameter: f64,
    /// When this tuyere is at full blast, s.
    pub full_blast: f64,
    /// How many cells of its wall the opening overlaps, and their face area, m²: the grid
    /// carries the jet over that area, which sets how the cavity's depth depends on the grid
    /// (docs/scenario.md, "Choosing the gas grid"). Absent from summaries written before.
    #[serde(default)]
    pub open_cells: usize,
    #[serde(default)]
    pub open_cell_area: f64,
}

/// The numbers of each tuyere of `g`.
fn tuyere_numbers(sc: &Scenario, g: &GasSetup) -> Vec<TuyereNumbers> {
    let g_abs = sc.domain.gravity.iter().map(|x| x * x).sum::<f64>().sqrt();
    let rf = |u: f64, d: f64| {
        (g_abs > 0.0)
            .then(|| gas::raceway_factor(g.props.density, u, sc.particles.density, g_abs, d))
    };
    g.bcs
        .tuyeres
        .iter()
        .map(|t| {
            let flow = t.flow();
            let a = t.face.axis();
            let face_of_cell: f64 = (0..3).filter(|&d| d != a).map(|d| g.grid.dx[d]).product();
            let open_cells = t.open_cells(&g.grid).len();
            TuyereNumbers {
                face: t.face.to_string(),
                center: t.center,
                diameter: t.diameter,
                blast_volume: t.blast_volume,
                temperature: t.temperature,
                actual_volume_flow: flow.actual_volume_flow,
                velocity: flow.velocity,
                raceway_factor: rf(flow.velocity, sc.particles.diameter),
                raceway_factor_drag: rf(flow.velocity, g.drag_diameter),
                dem_diameter: sc.particles.diameter,
                drag_diameter: g.drag_diameter,
                full_blast: t.ramp.first_full(),
                open_cells,
                open_cell_area: open_cells as f64 * face_of_cell,
            }
        })
        .collect()
}
