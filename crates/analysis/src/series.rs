//! Reading `series.csv`, and putting a window of it onto a uniform time base.

use crate::error::AnalysisError;
use std::path::Path;

/// The columns of a `series.csv`, by name.
#[derive(Debug, Clone)]
pub struct Series {
    pub names: Vec<String>,
    /// One vector per column, each as long as `time`.
    pub columns: Vec<Vec<f64>>,
}

impl Series {
    /// Reads `path`. A missing file, a header without `time`, a row with the wrong number of
    /// fields, a field that is not a number, or times that do not increase are errors that name
    /// the file and the line.
    pub fn read(path: &Path) -> Result<Series, AnalysisError> {
        let text = std::fs::read_to_string(path).map_err(|e| AnalysisError::Io {
            path: path.to_owned(),
            source: e,
        })?;
        Series::parse(&text).map_err(|(line, problem)| AnalysisError::Format {
            path: path.to_owned(),
            line,
            problem,
        })
    }

    /// Parses the text of a `series.csv`; an error is (line number, problem).
    pub fn parse(text: &str) -> Result<Series, (usize, String)> {
        let mut lines = text.lines().enumerate();
        let (_, header) = lines.next().ok_or((1, "the file is empty".to_owned()))?;
        let names: Vec<String> = header.split(',').map(|s| s.trim().to_owned()).collect();
        if names.first().map(String::as_str) != Some("time") {
            return Err((1, "the header does not start with `time`".to_owned()));
        }
        let mut columns = vec![Vec::new(); names.len()];
        for (i, line) in lines {
            if line.trim().is_empty() {
                continue;
            }
            let fields: Vec<&str> = line.split(',').collect();
            if fields.len() != names.len() {
                return Err((
                    i + 1,
                    format!(
                        "{} fields where the header has {} (a truncated row?)",
                        fields.len(),
                        names.len()
                    ),
                ));
            }
            for (c, f) in columns.iter_mut().zip(&fields) {
                let v = f
                    .trim()
                    .parse::<f64>()
                    .map_err(|_| (i + 1, format!("`{}` is not a number", f.trim())))?;
                c.push(v);
            }
            let t = &columns[0];
            if !t[t.len() - 1].is_finite() {
                return Err((i + 1, "the time is not a finite number".to_owned()));
            }
            if t.len() > 1 && t[t.len() - 1] <= t[t.len() - 2] {
                return Err((i + 1, "time does not increase".to_owned()));
            }
        }
        if columns[0].len() < 2 {
            return Err((1, "fewer than two rows of data".to_owned()));
        }
        Ok(Series { names, columns })
    }

    pub fn time(&self) -> &[f64] {
        &self.columns[0]
    }

    pub fn column(&self, name: &str) -> Option<&[f64]> {
        let i = self.names.iter().position(|n| n == name)?;
        Some(&self.columns[i])
    }

    /// The names of the pressure probes, in file order (columns `pressure_<name>`).
    pub fn probes(&self) -> Vec<&str> {
        self.names
            .iter()
            .filter_map(|n| n.strip_prefix("pressure_"))
            .collect()
    }

    /// The mean spacing of the rows but the last, s: the series interval, for a series whose
    /// interval is not known otherwise. A run writes its rows at the first step within half a
    /// step of each multiple of the interval, so single gaps differ from it by up to a step (at
    /// 7.5e-6 s steps and 1 ms rows, two gaps of 0.9975 ms to one of 1.005 ms) while their mean
    /// does not; the median would be one of the two. The last row, at the end of the run, may be
    /// closer than the interval and is left out.
    pub fn interval(&self) -> f64 {
        let t = self.time();
        let last = if t.len() > 2 { t.len() - 2 } else { 1 };
        (t[last] - t[0]) / last as f64
    }
}

/// A column on the uniform time base `t0 + k·dt`, k = 0..n, by linear interpolation between rows.
/// `NaN` rows stay `NaN` where they are used.
pub fn resample(time: &[f64], values: &[f64], t0: f64, dt: f64, n: usize) -> Vec<f64> {
    let mut j = 0;
    (0..n)
        .map(|k| {
            let t = t0 + k as f64 * dt;
            while j + 2 < time.len() && time[j + 1] < t {
                j += 1;
            }
            let (ta, tb) = (time[j], time[j + 1]);
            let s = ((t - ta) / (tb - ta)).clamp(0.0, 1.0);
            if s == 0.0 {
                values[j]
            } else if s == 1.0 {
                values[j + 1]
            } else {
                values[j] + s * (values[j + 1] - values[j])
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_and_finds_columns() {
        let s = Series::parse("time,particles,pressure_tap\n0,3,1.5\n0.001,3,2.5\n").unwrap();
        assert_eq!(s.column("pressure_tap").unwrap(), &[1.5, 2.5]);
        assert_eq!(s.probes(), vec!["tap"]);
        assert_eq!(s.interval(), 0.001);
    }

    #[test]
    fn a_time_that_is_not_finite_names_its_line() {
        let e = Series::parse("time,a\n0,1\nNaN,2\n").unwrap_err();
        assert_eq!((e.0, e.1.as_str()), (3, "the time is not a finite number"));
    }

    /// Rows on the steps of 7.5e-6 s nearest each 1 ms (gaps of 0.9975, 0.9975 and 1.005 ms)
    /// and a last row closer at the end of the run: the interval is the mean gap but the last.
    #[test]
    fn the_interval_is_the_mean_gap_without_the_last_row() {
        let s = Series::parse("time,a\n0,1\n0.0009975,1\n0.001995,1\n0.003,1\n0.0031,1\n").unwrap();
        assert!((s.interval() - 0.001).abs() < 1e-15, "{}", s.interval());
    }

    #[test]
    fn truncated_row_names_its_line() {
        let e = Series::parse("time,a\n0,1\n0.1,2\n0.2").unwrap_err();
        assert_eq!(e.0, 4);
        assert!(e.1.contains("truncated"), "{}", e.1);
    }

    #[test]
    fn bad_number_and_order_are_errors() {
        assert_eq!(Series::parse("time,a\n0,x\n").unwrap_err().0, 2);
        assert!(Series::parse("time,a\n0,1\n0,2\n")
            .unwrap_err()
            .1
            .contains("increase"));
        assert!(Series::parse("").is_err());
        assert!(Series::parse("time,a\n0,1\n").is_err());
        assert!(Series::parse("t,a\n0,1\n1,2\n").is_err());
    }

    #[test]
    fn resampling_interpolates_linearly() {
        let t = [0.0, 1.0, 2.0, 2.5];
        let v = [0.0, 10.0, 20.0, 25.0];
        let r = resample(&t, &v, 0.5, 0.5, 5);
        assert_eq!(r, vec![5.0, 10.0, 15.0, 20.0, 25.0]);
    }
}
