//! What a run measured: formation error (7.4), constraint residual, distance to the target,
//! clearance and conditioning, accumulated step by step.

use serde::{Deserialize, Serialize};

/// Measurements of one instant.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Sample {
    /// Time.
    pub t: f64,
    /// Total formation error (7.4) against the scheduled lengths.
    pub formation_error: f64,
    /// ‖C(q, t)‖₂.
    pub residual: f64,
    /// Distance of the robots' centroid to the target (where it is at `t`): the tracking error.
    pub centroid_distance: f64,
    /// Smallest distance of any robot to any obstacle surface, if there are obstacles.
    pub clearance: Option<f64>,
    /// Reciprocal condition number of the matrix factored in the last evaluation of the step,
    /// for the methods that factor one.
    pub rcond: Option<f64>,
    /// With wheel limits: the largest gap ‖ṗ_planned − ṗ_achieved‖ between an offset unicycle's
    /// planned velocity and what its clipped wheels achieve (0 when nothing clips); `None` when
    /// no robot has limits.
    pub saturation: Option<f64>,
}

/// What wheel limits did over a run (offset unicycles with `max_speed` or `max_turn_rate`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
pub struct SaturationMetrics {
    /// Samples at which some wheel command was clipped.
    pub samples: usize,
    /// Time of the first of them.
    pub first_t: Option<f64>,
    /// Largest ‖ṗ_planned − ṗ_achieved‖ of any robot.
    pub shortfall_max: f64,
    /// Largest formation error from the first clipped sample on: the error the limits cause
    /// (before it, the offset points move exactly as point masses).
    pub formation_error_max: Option<f64>,
}

/// Summary statistics of a run (or of the part of it that ran).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
pub struct Metrics {
    /// Samples taken (initial state and every step).
    pub samples: usize,
    /// Largest formation error.
    #[serde(deserialize_with = "nan_if_null")]
    pub formation_error_max: f64,
    /// Mean formation error over the samples.
    #[serde(deserialize_with = "nan_if_null")]
    pub formation_error_mean: f64,
    /// Formation error of the last sample.
    #[serde(deserialize_with = "nan_if_null")]
    pub formation_error_final: f64,
    /// Time of the largest formation error.
    #[serde(deserialize_with = "nan_if_null")]
    pub formation_error_max_t: f64,
    /// Largest ‖C‖.
    #[serde(deserialize_with = "nan_if_null")]
    pub residual_max: f64,
    /// ‖C‖ of the last sample.
    #[serde(deserialize_with = "nan_if_null")]
    pub residual_final: f64,
    /// Centroid distance to the target at the last sample.
    #[serde(deserialize_with = "nan_if_null")]
    pub centroid_distance_final: f64,
    /// Smallest centroid distance over the run.
    #[serde(deserialize_with = "nan_if_null")]
    pub centroid_distance_min: f64,
    /// Largest centroid distance to the target (the tracking error) over the run.
    #[serde(default)]
    pub tracking_error_max: f64,
    /// Time of the largest tracking error.
    #[serde(default)]
    pub tracking_error_max_t: f64,
    /// First time the centroid came within the target tolerance, if it did.
    pub target_first_reached_t: Option<f64>,
    /// Whether the last sample is within the target tolerance.
    pub target_reached: bool,
    /// Target tolerance used.
    #[serde(deserialize_with = "nan_if_null")]
    pub target_tolerance: f64,
    /// Smallest clearance to obstacles over the run, if there are obstacles.
    pub clearance_min: Option<f64>,
    /// Smallest reciprocal condition number of the factored matrix over every evaluation.
    pub rcond_min: Option<f64>,
    /// Time of the last sample.
    #[serde(deserialize_with = "nan_if_null")]
    pub t_final: f64,
    /// What wheel limits did, when some robot has them.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub saturation: Option<SaturationMetrics>,
}

/// JSON has no NaN or infinity (serde_json writes them as `null`): a metric without a value
/// (the minimum distance of a run that took no sample) reads back as NaN.
fn nan_if_null<'de, D: serde::Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    Option::<f64>::deserialize(d).map(|v| v.unwrap_or(f64::NAN))
}

/// Accumulates [`Metrics`] from [`Sample`]s and condition numbers.
#[derive(Debug, Clone)]
pub struct MetricsAccumulator {
    m: Metrics,
    sum_error: f64,
}

impl MetricsAccumulator {
    /// Starts with the given target tolerance.
    pub fn new(target_tolerance: f64) -> Self {
        Self {
            m: Metrics { target_tolerance, centroid_distance_min: f64::INFINITY, ..Metrics::default() },
            sum_error: 0.0,
        }
    }

    /// Adds one sample.
    pub fn add(&mut self, s: &Sample) {
        let m = &mut self.m;
        m.samples += 1;
        if s.formation_error > m.formation_error_max || m.samples == 1 {
            m.formation_error_max = s.formation_error;
            m.formation_error_max_t = s.t;
        }
        self.sum_error += s.formation_error;
        m.formation_error_mean = self.sum_error / m.samples as f64;
        m.formation_error_final = s.formation_error;
        m.residual_max = m.residual_max.max(s.residual);
        m.residual_final = s.residual;
        m.centroid_distance_final = s.centroid_distance;
        m.centroid_distance_min = m.centroid_distance_min.min(s.centroid_distance);
        if s.centroid_distance > m.tracking_error_max || m.samples == 1 {
            m.tracking_error_max = s.centroid_distance;
            m.tracking_error_max_t = s.t;
        }
        m.target_reached = s.centroid_distance <= m.target_tolerance;
        if m.target_reached && m.target_first_reached_t.is_none() {
            m.target_first_reached_t = Some(s.t);
        }
        if let Some(c) = s.clearance {
            m.clearance_min = Some(m.clearance_min.map_or(c, |x| x.min(c)));
        }
        if let Some(short) = s.saturation {
            let sat = m.saturation.get_or_insert_with(SaturationMetrics::default);
            if short > 0.0 {
                sat.samples += 1;
                sat.first_t.get_or_insert(s.t);
                sat.shortfall_max = sat.shortfall_max.max(short);
            }
            if sat.first_t.is_some() {
                let e = sat.formation_error_max.map_or(s.formation_error, |x| x.max(s.formation_error));
                sat.formation_error_max = Some(e);
            }
        }
        m.t_final = s.t;
    }

    /// Records the reciprocal condition number of one evaluation.
    pub fn add_rcond(&mut self, r: f64) {
        self.m.rcond_min = Some(self.m.rcond_min.map_or(r, |x| x.min(r)));
    }

    /// The metrics so far.
    pub fn metrics(&self) -> &Metrics {
        &self.m
    }
}
