//! Timing statistics: the median of several runs with its spread. The median, not the mean, because on a
//! shared machine the noise is one-sided (another process can only make a run slower).

use serde::Serialize;

/// Seconds measured over several runs.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct Timing {
    /// Median of the runs.
    pub median: f64,
    /// Fastest run.
    pub min: f64,
    /// Slowest run.
    pub max: f64,
    /// Every run, in the order taken.
    pub runs: Vec<f64>,
}

impl Timing {
    /// Summarises `runs` (seconds); all zeros for no runs.
    pub fn from_runs(runs: Vec<f64>) -> Self {
        let mut sorted: Vec<f64> = runs.iter().copied().filter(|x| x.is_finite()).collect();
        sorted.sort_by(f64::total_cmp);
        let Some((&min, &max)) = sorted.first().zip(sorted.last()) else {
            return Self { runs, ..Default::default() };
        };
        let n = sorted.len();
        let median = if n % 2 == 1 { sorted[n / 2] } else { 0.5 * (sorted[n / 2 - 1] + sorted[n / 2]) };
        Self { median, min, max, runs }
    }

    /// The same timing multiplied by `factor` (an extrapolation from a subset of the work).
    pub fn scaled(&self, factor: f64) -> Self {
        Self {
            median: self.median * factor,
            min: self.min * factor,
            max: self.max * factor,
            runs: self.runs.iter().map(|r| r * factor).collect(),
        }
    }

    /// Spread as a fraction of the median: (max − min) / median.
    pub fn relative_spread(&self) -> f64 {
        if self.median > 0.0 { (self.max - self.min) / self.median } else { 0.0 }
    }
}

/// A duration in seconds for people: `812 µs`, `43.1 ms`, `2.41 s`, `3.2 min`.
pub fn human_seconds(s: f64) -> String {
    if !s.is_finite() {
        "-".to_string()
    } else if s < 1e-3 {
        format!("{:.0} µs", s * 1e6)
    } else if s < 1.0 {
        format!("{:.1} ms", s * 1e3)
    } else if s < 120.0 {
        format!("{s:.2} s")
    } else {
        format!("{:.1} min", s / 60.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn median_and_spread() {
        let t = Timing::from_runs(vec![3.0, 1.0, 2.0]);
        assert_eq!((t.median, t.min, t.max), (2.0, 1.0, 3.0));
        assert_eq!(Timing::from_runs(vec![4.0, 1.0, 2.0, 3.0]).median, 2.5);
        assert_eq!(Timing::from_runs(vec![]).median, 0.0);
        assert_eq!(t.scaled(10.0).max, 30.0);
        assert_eq!(t.relative_spread(), 1.0);
        assert_eq!(human_seconds(0.0431), "43.1 ms");
        assert_eq!(human_seconds(300.0), "5.0 min");
    }
}
