//! What the analysis takes from a run's `summary.json`: the first tuyere's numbers, when full
//! blast was reached, and the run's own efficiency; and the scales derived from them, Nomura's
//! raceway depth and the default cutoff frequency.

use crate::error::AnalysisError;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// The tuyere numbers that `raceway run` writes into `summary.json` (`derived.tuyeres`).
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Tuyere {
    pub face: String,
    pub center: [f64; 3],
    pub diameter: f64,
    pub blast_volume: f64,
    pub velocity: f64,
    pub raceway_factor: Option<f64>,
    pub raceway_factor_drag: Option<f64>,
    pub dem_diameter: f64,
    pub drag_diameter: f64,
    /// The blast temperature, K (absent from summaries written before it was kept there).
    #[serde(default)]
    pub temperature: Option<f64>,
    /// The exit velocity's Mach number at that temperature (filled in on reading).
    #[serde(default)]
    pub mach: Option<f64>,
}

impl Tuyere {
    /// The caveat of an exit above Mach 1: the jet, and so the raceway, are the incompressible
    /// model's, not a rig's, whose tuyere would choke.
    pub fn supersonic(&self) -> Option<String> {
        let (mach, k) = (self.mach?, self.temperature?);
        (mach > 1.0).then(|| {
            format!(
                "the tuyere's exit velocity, {:.0} m/s, is Mach {mach:.2} at the blast's {k} K: a \
                 real tuyere chokes at Mach 1 and cannot pass this blast at ambient pressure, and \
                 the gas model is incompressible, so the jet and the raceway here are the model's \
                 answer to a blast that no rig delivers this way",
                self.velocity
            )
        })
    }
}

/// What `summary.json` says that the analysis needs.
#[derive(Debug, Clone, Default)]
pub struct RunInfo {
    /// The first tuyere (the one `series.csv`'s raceway columns follow).
    pub tuyere: Option<Tuyere>,
    /// Full blast, s, and the settling margin after it, s.
    pub full_blast: Option<f64>,
    pub margin: f64,
    /// η of the run's own efficiency window (`summary.json`'s `efficiency`).
    pub efficiency: Option<f64>,
    pub efficiency_window: Option<[f64; 2]>,
    /// |g|, m/s².
    pub gravity: f64,
    /// `output.series_interval`, s: what the rows of `series.csv` were written at.
    pub series_interval: Option<f64>,
    /// The scenario's name.
    pub name: Option<String>,
    /// The whole summary, for the report's table of the scenario's numbers.
    pub summary: Option<serde_json::Value>,
}

impl RunInfo {
    /// Reads `path` if it exists. A summary that does not parse, or whose tuyere numbers are
    /// malformed, is an error; one written before the tuyere numbers existed gives a `RunInfo`
    /// without a tuyere.
    pub fn read(path: &Path) -> Result<Option<RunInfo>, AnalysisError> {
        let text = match std::fs::read_to_string(path) {
            Ok(t) => t,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
            Err(e) => {
                return Err(AnalysisError::Io {
                    path: path.to_owned(),
                    source: e,
                })
            }
        };
        let v: serde_json::Value = serde_json::from_str(&text)
            .map_err(|e| AnalysisError::input(path, format!("not valid JSON: {e}")))?;
        let derived = &v["derived"];
        let tuyere = match derived["tuyeres"].get(0) {
            Some(t) => {
                let mut t: Tuyere = serde_json::from_value(t.clone())
                    .map_err(|e| AnalysisError::input(path, format!("derived.tuyeres[0]: {e}")))?;
                t.mach = t.temperature.map(|k| gas::exit_mach(t.velocity, k));
                Some(t)
            }
            None => None,
        };
        let gravity = v["scenario"]["domain"]["gravity"]
            .as_array()
            .map(|g| {
                g.iter()
                    .filter_map(|x| x.as_f64())
                    .map(|x| x * x)
                    .sum::<f64>()
                    .sqrt()
            })
            .unwrap_or(9.81);
        let window = v["efficiency_window"]
            .as_array()
            .and_then(|w| Some([w.first()?.as_f64()?, w.get(1)?.as_f64()?]));
        Ok(Some(RunInfo {
            tuyere,
            full_blast: derived["full_blast"].as_f64(),
            margin: derived["efficiency_margin"].as_f64().unwrap_or(0.0),
            efficiency: v["efficiency"].as_f64(),
            efficiency_window: window,
            gravity,
            series_interval: v["scenario"]["output"]["series_interval"]
                .as_f64()
                .filter(|i| i.is_finite() && *i > 0.0),
            name: v["scenario"]["name"].as_str().map(str::to_owned),
            summary: Some(v),
        }))
    }
}

/// Nomura's raceway depth, D_R = 0.315·RF^0.587·D_T (S. Nomura, Trans. ISIJ 26, 1986; the
/// correlation of cold-model raceways that the paper's size discussion leans on).
pub fn nomura_depth(raceway_factor: f64, tuyere_diameter: f64) -> f64 {
    0.315 * raceway_factor.powf(0.587) * tuyere_diameter
}

/// Nomura's depth with either particle diameter in the raceway factor.
#[derive(Debug, Clone, Serialize)]
pub struct Nomura {
    /// RF and D_R with the DEM diameter: the particles the model moves, whose weight the blast's
    /// dynamic pressure works against. `depth_over_nomura` uses this one.
    pub raceway_factor_dem: f64,
    pub depth_dem: f64,
    /// RF and D_R with the drag diameter: the real particles' size.
    pub raceway_factor_drag: f64,
    pub depth_drag: f64,
    pub dem_diameter: f64,
    pub drag_diameter: f64,
}

impl Nomura {
    pub fn of(t: &Tuyere) -> Option<Nomura> {
        let (dem, drag) = (t.raceway_factor?, t.raceway_factor_drag?);
        Some(Nomura {
            raceway_factor_dem: dem,
            depth_dem: nomura_depth(dem, t.diameter),
            raceway_factor_drag: drag,
            depth_drag: nomura_depth(drag, t.diameter),
            dem_diameter: t.dem_diameter,
            drag_diameter: t.drag_diameter,
        })
    }
}

/// The default cutoff between long-term and short-term fluctuation, Hz: the inverse of the time
/// a particle takes to fall from rest through eight tuyere diameters, f_c = ¼·√(g/D_T)
/// (t = √(2·8·D_T/g) = 4·√(D_T/g)). Eight diameters is about the height of the raceway and of
/// the roof region that feeds it, so fluctuations slower than this are refills and slips of the
/// burden, faster ones the particles circulating in the cavity. It gives 8.8 Hz for the 8 mm
/// laboratory tuyere and 2.5 Hz for a 100 mm furnace tuyere.
pub fn default_cutoff(tuyere_diameter: f64, gravity: f64) -> f64 {
    0.25 * (gravity / tuyere_diameter).sqrt()
}

/// The cutoff without a tuyere: twenty cycles in the window, Hz.
pub fn fallback_cutoff(window_length: f64) -> f64 {
    20.0 / window_length
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The 8 mm laboratory tuyere at RF = 1650 (DEM diameter): D_R = 0.315·1650^0.587·0.008
    /// = 0.315·77.39·0.008 = 0.1950 m.
    #[test]
    fn nomura_by_hand() {
        let d = nomura_depth(1650.0, 0.008);
        assert!((d - 0.1950).abs() < 2e-4, "{d}");
    }

    /// The furnace's 80 mm tuyere at 2.2 Nm³/s and 293.15 K: 2.2·293.15/273.15/(π·0.04²) =
    /// 469.7 m/s, Mach 469.7/343.23 = 1.369, which gets the caveat; the 100 mm one, 300.6 m/s
    /// (Mach 0.876), does not; nor does a summary without the temperature.
    #[test]
    fn a_supersonic_exit_is_read_and_caveated() {
        let dir = std::env::temp_dir().join(format!("raceway-mach-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let summary = |d: f64, t: &str| {
            let u = 2.2 * 293.15 / 273.15 / (std::f64::consts::PI * d * d / 4.0);
            format!(
                r#"{{"derived": {{"tuyeres": [{{"face": "x-", "center": [0, 0, 0],
                "diameter": {d}, "blast_volume": 2.2, "velocity": {u}, "raceway_factor": 1.0,
                "raceway_factor_drag": 1.0, "dem_diameter": 0.04, "drag_diameter": 0.04{t}}}]}}}}"#
            )
        };
        let read = |text: String| {
            let path = dir.join("summary.json");
            std::fs::write(&path, text).unwrap();
            RunInfo::read(&path).unwrap().unwrap().tuyere.unwrap()
        };
        let t = read(summary(0.08, r#", "temperature": 293.15"#));
        assert!((t.mach.unwrap() - 1.369).abs() < 1e-3, "{:?}", t.mach);
        let caveat = t.supersonic().unwrap();
        assert!(
            caveat.contains("470 m/s, is Mach 1.37 at the blast's 293.15 K"),
            "{caveat}"
        );
        let t = read(summary(0.1, r#", "temperature": 293.15"#));
        assert!((t.mach.unwrap() - 0.876).abs() < 1e-3, "{:?}", t.mach);
        assert_eq!(t.supersonic(), None);
        let t = read(summary(0.08, ""));
        assert_eq!((t.mach, t.supersonic()), (None, None));
        std::fs::remove_dir_all(&dir).unwrap();
    }

    /// ¼·√(9.81/0.008) = 8.754 Hz; ¼·√(9.81/0.1) = 2.476 Hz.
    #[test]
    fn cutoff_by_hand() {
        assert!((default_cutoff(0.008, 9.81) - 8.754).abs() < 1e-3);
        assert!((default_cutoff(0.1, 9.81) - 2.476).abs() < 1e-3);
    }
}
