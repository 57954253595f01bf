//! The least-squares problem of grey-box identification: residuals of the
//! twin replayed against measured experiments, a forward-difference
//! Jacobian (one twin run per parameter, in parallel), solved by the
//! `levenberg-marquardt` crate (a MINPACK port; it uses nalgebra 0.34,
//! hence the `nalgebra_lm` alias at this boundary).

use levenberg_marquardt::LeastSquaresProblem;
use nalgebra_lm::storage::Owned;
use nalgebra_lm::{DMatrix, DVector, Dyn};
use rayon::prelude::*;

use super::params::{Param, plant_with};
use super::replay::{ReplayInputs, ReplayMode, replay};
use crate::control::DriveModel;
use crate::measured::MeasuredTrace;
use crate::params::PlantParams;
use crate::scenario::Scenario;
use crate::sim::Sample;
use crate::tuning::Progress;

/// One uniformly sampled experiment; samples `[0, fit_end)` enter the fit.
#[derive(Debug, Clone)]
pub struct Experiment {
    pub trace: MeasuredTrace,
    pub mode: ReplayMode,
    pub fit_end: usize,
    /// Normalisation of each fitted signal: (name, 1/scale).
    pub weights: Vec<(&'static str, f64)>,
}

/// Largest number of residual samples per signal and experiment (every
/// n-th sample beyond; neighbouring 1 kHz samples carry little new
/// information and the Jacobian stays small).
const MAX_RESIDUALS_PER_SIGNAL: usize = 5_000;
/// Forward-difference step in internal coordinates (1e-3: 0.1 % of a
/// log-coordinate parameter, 0.001 of an offset — large against the twin's
/// integration error, small against the parameters' plausible errors).
pub const FD_STEP: f64 = 1e-3;

impl Experiment {
    /// Weights: 1/std of each measured signal (floored: 1 mm, 1 bar), so
    /// position and pressures count alike.
    pub fn new(trace: MeasuredTrace, fit_end: usize) -> Self {
        let mode = ReplayMode::for_trace(&trace);
        let mut weights = Vec::new();
        for (name, sig) in trace.signals() {
            let floor = match name {
                "x_m" => 1e-3,
                "p_a_pa" | "p_b_pa" => 1e5,
                _ => continue,
            };
            if let Some(s) = sig {
                weights.push((
                    name,
                    1.0 / std_dev(&s[..fit_end.max(2).min(s.len())]).max(floor),
                ));
            }
        }
        Self {
            trace,
            mode,
            fit_end,
            weights,
        }
    }

    fn stride(&self) -> usize {
        self.fit_end.div_ceil(MAX_RESIDUALS_PER_SIGNAL).max(1)
    }

    /// Number of residuals this experiment contributes.
    pub fn residual_count(&self) -> usize {
        self.weights.len() * self.fit_end.div_ceil(self.stride())
    }

    fn push_residuals(&self, twin: &[Sample], out: &mut Vec<f64>) {
        let stride = self.stride();
        let n = self.fit_end.div_ceil(stride) as f64;
        for &(name, w) in &self.weights {
            let measured = match name {
                "x_m" => &self.trace.x_m,
                "p_a_pa" => self.trace.p_a_pa.as_ref().unwrap_or(&self.trace.x_m),
                _ => self.trace.p_b_pa.as_ref().unwrap_or(&self.trace.x_m),
            };
            let scale = w / n.sqrt();
            for k in (0..self.fit_end).step_by(stride) {
                let s = &twin[k];
                let model = match name {
                    "x_m" => s.x_m,
                    "p_a_pa" => s.p_a_pa,
                    _ => s.p_b_pa,
                };
                out.push((measured[k] - model) * scale);
            }
        }
    }
}

fn std_dev(v: &[f64]) -> f64 {
    let n = v.len().max(1) as f64;
    let mean = v.iter().sum::<f64>() / n;
    (v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n).sqrt()
}

/// The twin over all experiments as a function of the free parameters.
pub struct TwinProblem<'a> {
    pub scenario: &'a Scenario,
    pub base: PlantParams,
    pub drive: DriveModel,
    pub experiments: &'a [Experiment],
    /// Free parameters (internal coordinates in `z`).
    pub free: Vec<Param>,
    /// Parameters held at a value (not fitted), physical.
    pub fixed: Vec<(Param, f64)>,
    pub z: Vec<f64>,
    /// Residuals at `z` (None: a replay failed there).
    pub residuals: Option<Vec<f64>>,
    /// One tick per replay of the experiments; once cancelled, every
    /// residual evaluation fails, so the solver stops at its next step.
    pub progress: Progress,
}

impl<'a> TwinProblem<'a> {
    /// Physical values of all parameters at internal point `z`.
    pub fn values_at(&self, z: &[f64]) -> Vec<(Param, f64)> {
        let mut v: Vec<(Param, f64)> = self
            .free
            .iter()
            .zip(z)
            .map(|(p, &zi)| (*p, p.to_physical(zi, &self.base)))
            .collect();
        v.extend(self.fixed.iter().copied());
        v
    }

    /// Replay every experiment at `values`; the twins' samples.
    pub fn twins(&self, values: &[(Param, f64)]) -> Option<Vec<Vec<Sample>>> {
        let plant = plant_with(&self.base, values);
        let inputs = ReplayInputs {
            null_offset: values
                .iter()
                .find(|(p, _)| *p == Param::NullOffset)
                .map_or(0.0, |v| v.1),
        };
        self.experiments
            .iter()
            .map(|e| replay(self.scenario, &plant, &self.drive, &e.trace, e.mode, inputs).ok())
            .collect()
    }

    /// Weighted residual vector at internal point `z`.
    pub fn residuals_at(&self, z: &[f64]) -> Option<Vec<f64>> {
        if self.progress.is_cancelled() {
            return None;
        }
        let twins = self.twins(&self.values_at(z));
        self.progress.tick();
        let twins = twins?;
        let mut out = Vec::with_capacity(
            self.experiments
                .iter()
                .map(Experiment::residual_count)
                .sum(),
        );
        for (e, t) in self.experiments.iter().zip(&twins) {
            e.push_residuals(t, &mut out);
        }
        out.iter().all(|r| r.is_finite()).then_some(out)
    }

    /// Forward-difference Jacobian at `z` (columns in parallel; each run
    /// is deterministic, so the result does not depend on the thread count).
    pub fn jacobian_at(&self, z: &[f64], r0: &[f64]) -> Option<DMatrix<f64>> {
        let cols: Vec<Option<Vec<f64>>> = (0..z.len())
            .into_par_iter()
            .map(|j| {
                let mut zj = z.to_vec();
                zj[j] += FD_STEP;
                let rj = self.residuals_at(&zj)?;
                Some(rj.iter().zip(r0).map(|(a, b)| (a - b) / FD_STEP).collect())
            })
            .collect();
        let mut jac = DMatrix::zeros(r0.len(), z.len());
        for (j, c) in cols.into_iter().enumerate() {
            jac.set_column(j, &DVector::from_vec(c?));
        }
        Some(jac)
    }
}

impl LeastSquaresProblem<f64, Dyn, Dyn> for TwinProblem<'_> {
    type ResidualStorage = Owned<f64, Dyn>;
    type JacobianStorage = Owned<f64, Dyn, Dyn>;
    type ParameterStorage = Owned<f64, Dyn>;

    fn set_params(&mut self, x: &DVector<f64>) {
        self.z = x.iter().copied().collect();
        self.residuals = self.residuals_at(&self.z);
    }

    fn params(&self) -> DVector<f64> {
        DVector::from_vec(self.z.clone())
    }

    fn residuals(&self) -> Option<DVector<f64>> {
        self.residuals.clone().map(DVector::from_vec)
    }

    fn jacobian(&self) -> Option<DMatrix<f64>> {
        self.jacobian_at(&self.z, self.residuals.as_ref()?)
    }
}
