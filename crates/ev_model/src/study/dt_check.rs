//! A sweep's step check (README "Sweeps: the error of a coarse step"): a deterministic sample
//! of the grid re-run at a finer step, and per metric the relative difference coarse vs fine,
//! so a sweep run at a coarse `dt` states the error it brings.

use serde::{Deserialize, Serialize};
use serde_json::Value as Json;

use super::objective::{lookup, Objective, Point};
use super::sweep::{SweepOutput, SweepSpec};
use super::StudyError;

/// Points sampled when `--dt-check` gives no count.
pub const DEFAULT_SAMPLE_POINTS: usize = 10;

/// The summary keys compared besides the objective's (the sweep table's figures with a scale;
/// a speed error near zero has no meaningful relative difference).
pub const CHECKED_METRICS: &[&str] = &[
    "wh_per_km",
    "range_km",
    "accel_0_50_s",
    "top_speed_kmh",
    "gradeability_0_pct",
];

/// What `--dt-check DT_FINE[:N]` and `--dt-tolerance` ask for.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DtCheck {
    pub fine_dt_s: f64,
    pub sample_points: usize,
    /// Largest relative difference accepted (0.002 = 0.2 %); None: report only.
    pub tolerance: Option<f64>,
}

impl DtCheck {
    /// `DT_FINE[:N]` for a sweep at `dt_s`: refuses a fine step not smaller than `dt_s`, N = 0,
    /// and a tolerance that is not a positive fraction.
    pub fn parse(text: &str, dt_s: f64, tolerance: Option<f64>) -> Result<Self, StudyError> {
        let bad = |reason: &str| StudyError::BadDtCheck {
            text: text.to_string(),
            reason: reason.to_string(),
        };
        let (fine, count) = match text.split_once(':') {
            Some((fine, count)) => (fine, Some(count)),
            None => (text, None),
        };
        let fine_dt_s: f64 = fine
            .trim()
            .parse()
            .map_err(|_| bad("DT_FINE is not a number"))?;
        crate::stepper::check_dt(fine_dt_s)?;
        if fine_dt_s >= dt_s {
            return Err(StudyError::DtCheckNotFiner { fine_dt_s, dt_s });
        }
        let sample_points = match count {
            Some(c) => c
                .trim()
                .parse()
                .map_err(|_| bad("N is not a whole number"))?,
            None => DEFAULT_SAMPLE_POINTS,
        };
        if sample_points == 0 {
            return Err(bad("N = 0 samples nothing"));
        }
        if let Some(t) = tolerance.filter(|t| !(t.is_finite() && *t > 0.0)) {
            return Err(StudyError::BadDtTolerance { value: t });
        }
        Ok(Self {
            fine_dt_s,
            sample_points,
            tolerance,
        })
    }

    /// The sweep's description at the fine step: what the sampled points are re-run with.
    pub fn fine_spec(&self, spec: &SweepSpec) -> SweepSpec {
        SweepSpec {
            dt_s: self.fine_dt_s,
            ..spec.clone()
        }
    }

    /// The grid indices to re-run among `indices` (the run's, in order): N spread evenly from
    /// the first to the last, plus the objective's best point when the run knows it; sorted,
    /// each once.
    pub fn sample(&self, indices: &[usize], best: Option<usize>) -> Vec<usize> {
        let n = self.sample_points.min(indices.len());
        let mut out: Vec<usize> = match n {
            0 => Vec::new(),
            1 => vec![indices[0]],
            _ => (0..n)
                .map(|k| indices[(k * (indices.len() - 1) + (n - 1) / 2) / (n - 1)])
                .collect(),
        };
        out.extend(best);
        out.sort_unstable();
        out.dedup();
        out
    }
}

/// One sampled point: its grid index and each compared metric at both steps.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DtSample {
    pub index: usize,
    /// `[(metric, coarse, fine)]`; a refused point (at either step) has none.
    pub values: Vec<(String, f64, f64)>,
}

/// The difference of one metric over the samples.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MetricDifference {
    pub metric: String,
    pub max_rel: f64,
    pub mean_rel: f64,
    /// The grid index of the largest difference.
    pub worst_index: usize,
}

/// The check's result, as the sweep JSON's `dt_check`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DtReport {
    pub dt_s: f64,
    pub fine_dt_s: f64,
    pub tolerance: Option<f64>,
    /// The grid indices re-run.
    pub points: Vec<usize>,
    pub metrics: Vec<MetricDifference>,
    /// Some metric's largest difference is above `tolerance` (None without one).
    pub exceeded: Option<bool>,
    /// The warning when exceeded, naming the worst point and metric (see [`Self::warned`]).
    pub warning: Option<String>,
    pub samples: Vec<DtSample>,
}

/// |coarse − fine| / |fine|; equal values differ by 0 even at 0.
fn relative(coarse: f64, fine: f64) -> f64 {
    if coarse == fine {
        0.0
    } else {
        (coarse - fine).abs() / fine.abs()
    }
}

/// The metrics compared: the objective's key first, then [`CHECKED_METRICS`].
fn metrics_of(spec: &SweepSpec) -> Vec<String> {
    let objective = spec
        .objective
        .as_deref()
        .and_then(|t| Objective::parse(t).ok())
        .map(|o| o.key);
    let mut keys: Vec<String> = objective.into_iter().collect();
    for k in CHECKED_METRICS {
        if !keys.iter().any(|o| o == k) {
            keys.push(k.to_string());
        }
    }
    keys
}

impl DtReport {
    /// The report from the run's `output` and the sampled points re-run at the fine step.
    pub fn new(check: &DtCheck, output: &SweepOutput, fine_points: &[Point]) -> Self {
        let metrics = metrics_of(&output.spec);
        let samples = fine_points
            .iter()
            .filter_map(|fine| {
                let index = fine.get("index")?.as_u64()? as usize;
                let coarse = output
                    .points
                    .iter()
                    .find(|p| p.get("index").and_then(Json::as_u64) == Some(index as u64))?;
                let values = metrics
                    .iter()
                    .filter_map(|m| Some((m.clone(), lookup(coarse, m)?, lookup(fine, m)?)))
                    .collect();
                Some(DtSample { index, values })
            })
            .collect();
        Self::from_samples(output.spec.dt_s, check, samples).warned(output)
    }

    /// The statistics over `samples` (a merge pools the shards' samples).
    pub fn from_samples(dt_s: f64, check: &DtCheck, mut samples: Vec<DtSample>) -> Self {
        samples.sort_by_key(|s| s.index);
        let mut metrics: Vec<MetricDifference> = Vec::new();
        for sample in &samples {
            for (name, coarse, fine) in &sample.values {
                let rel = relative(*coarse, *fine);
                match metrics.iter_mut().find(|m| &m.metric == name) {
                    Some(m) => {
                        // mean_rel holds the running sum until the counts are known below.
                        m.mean_rel += rel;
                        if rel > m.max_rel {
                            m.max_rel = rel;
                            m.worst_index = sample.index;
                        }
                    }
                    None => metrics.push(MetricDifference {
                        metric: name.clone(),
                        max_rel: rel,
                        mean_rel: rel,
                        worst_index: sample.index,
                    }),
                }
            }
        }
        for m in &mut metrics {
            let count = samples
                .iter()
                .filter(|s| s.values.iter().any(|(n, _, _)| n == &m.metric))
                .count();
            m.mean_rel /= count as f64;
        }
        let exceeded = check
            .tolerance
            .map(|t| metrics.iter().any(|m| m.max_rel > t));
        Self {
            dt_s,
            fine_dt_s: check.fine_dt_s,
            tolerance: check.tolerance,
            points: samples.iter().map(|s| s.index).collect(),
            metrics,
            exceeded,
            warning: None,
            samples,
        }
    }

    /// The check as given: fine step, the sample's size, the tolerance.
    pub fn check(&self) -> DtCheck {
        DtCheck {
            fine_dt_s: self.fine_dt_s,
            sample_points: self.points.len().max(1),
            tolerance: self.tolerance,
        }
    }

    /// The metric with the largest difference.
    pub fn worst(&self) -> Option<&MetricDifference> {
        self.metrics
            .iter()
            .fold(None, |w: Option<&MetricDifference>, m| match w {
                Some(w) if w.max_rel >= m.max_rel => Some(w),
                _ => Some(m),
            })
    }

    /// The printed summary: what was compared, then one line per metric.
    pub fn summary(&self) -> String {
        let list: Vec<String> = self.points.iter().map(usize::to_string).collect();
        let mut text = format!(
            "dt check: dt {} s against {} s on {} points (indices {})\n",
            self.dt_s,
            self.fine_dt_s,
            self.points.len(),
            list.join(", ")
        );
        for m in &self.metrics {
            text.push_str(&format!(
                "  {}: max {:.3} % (point {}), mean {:.3} %\n",
                m.metric,
                100.0 * m.max_rel,
                m.worst_index,
                100.0 * m.mean_rel
            ));
        }
        text
    }

    /// This report with its [`Self::warning`] set from the output it checks.
    pub fn warned(mut self, output: &SweepOutput) -> Self {
        self.warning = self.warning_text(output);
        self
    }

    /// The warning when the measured difference is above the tolerance, naming the worst
    /// point (its swept values, from `output`) and metric.
    fn warning_text(&self, output: &SweepOutput) -> Option<String> {
        let tolerance = self.tolerance?;
        let worst = self.worst().filter(|w| w.max_rel > tolerance)?;
        let at = output
            .points
            .iter()
            .find(|p| p.get("index").and_then(Json::as_u64) == Some(worst.worst_index as u64))
            .map(|p| {
                output
                    .swept_keys()
                    .iter()
                    .map(|k| format!("{k} = {}", p.get(k).map_or("?".into(), Json::to_string)))
                    .collect::<Vec<_>>()
                    .join(", ")
            })
            .unwrap_or_default();
        Some(format!(
            "warning: dt {} s is outside --dt-tolerance {} %: {} at point {} ({at}) differs {:.3} % from dt {} s",
            self.dt_s,
            100.0 * tolerance,
            worst.metric,
            worst.worst_index,
            100.0 * worst.max_rel,
            self.fine_dt_s
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn check(n: usize) -> DtCheck {
        DtCheck::parse(&format!("0.01:{n}"), 0.1, None).unwrap()
    }

    #[test]
    fn the_sample_spans_the_run_and_adds_the_best_once() {
        let all: Vec<usize> = (0..1000).collect();
        let s = check(10).sample(&all, Some(5));
        assert_eq!(s, [0, 5, 111, 222, 333, 444, 555, 666, 777, 888, 999]);
        assert_eq!(check(10).sample(&all, Some(111)).len(), 10);
        // More samples than points: every point once; a shard's own indices only.
        assert_eq!(check(10).sample(&[1, 3, 5], None), [1, 3, 5]);
        assert_eq!(check(1).sample(&[2, 4], None), [2]);
    }

    #[test]
    fn differences_are_relative_to_the_fine_value() {
        let samples = vec![
            DtSample {
                index: 0,
                values: vec![("wh_per_km".into(), 101.0, 100.0)],
            },
            DtSample {
                index: 7,
                values: vec![("wh_per_km".into(), 197.0, 200.0)],
            },
        ];
        let c = DtCheck {
            tolerance: Some(0.012),
            ..check(2)
        };
        let r = DtReport::from_samples(0.1, &c, samples);
        let m = &r.metrics[0];
        assert_eq!((m.max_rel, m.worst_index), (0.015, 7));
        assert!((m.mean_rel - 0.0125).abs() < 1e-15);
        assert_eq!(r.exceeded, Some(true));
    }
}
