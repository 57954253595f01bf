//! Test fixtures for the controller tests: an ideal integrating drive
//! ẋ = g·x_v with optional input delay and spool slew limit (the "simple
//! example" plant of section 4.4.1), and a neutral drive model.

use std::collections::VecDeque;

use sim_core::control::{Controller, ControllerConfig, DriveModel, Measurement, ReferenceSample};
use sim_core::params::FlowCurve;

/// A drive model whose numbers do not matter (tests use `compensator: none`).
pub fn neutral_drive() -> DriveModel {
    DriveModel {
        k_va_hat: 1.0e-5,
        sigma: 1.0,
        area_a_m2: 1.0e-3,
        mu: 1.0,
        flow_curve: FlowCurve {
            points: vec![(0.0, 0.0), (1.0, 1.0)],
        },
        tank_pressure_pa: 0.0,
    }
}

/// ẋ = g·x_v; x_v follows the command after `delay_s`, at most `slew_per_s`.
pub struct IdealIntegrator {
    pub x: f64,
    pub x_v: f64,
    pub gain: f64,
    pub slew_per_s: f64,
    /// Additive velocity disturbance F of (3.28), m/s.
    pub disturbance: f64,
    queue: VecDeque<f64>,
}

impl IdealIntegrator {
    pub fn new(x0: f64, gain: f64, delay_s: f64, slew_per_s: f64, dt_s: f64) -> Self {
        let n = (delay_s / dt_s).round() as usize;
        Self {
            x: x0,
            x_v: 0.0,
            gain,
            slew_per_s,
            disturbance: 0.0,
            queue: std::iter::repeat_n(0.0, n).collect(),
        }
    }

    /// One period with the command held (ZOH); exact for the integrator.
    pub fn step(&mut self, u: f64, dt_s: f64) {
        self.queue.push_back(u);
        let target = self.queue.pop_front().unwrap_or(u);
        let max_move = self.slew_per_s * dt_s;
        let new_xv = self.x_v + (target - self.x_v).clamp(-max_move, max_move);
        // Trapezoid over the (linear) spool ramp.
        self.x += (self.gain * 0.5 * (self.x_v + new_xv) + self.disturbance) * dt_s;
        self.x_v = new_xv;
    }
}

/// Closed loop of `config` around the integrator, fixed reference `r`;
/// returns the error trace e = x − x_R, one entry per period.
pub fn run_fixed_reference(
    config: &ControllerConfig,
    plant: &mut IdealIntegrator,
    r: ReferenceSample,
    dt_s: f64,
    steps: usize,
) -> Vec<f64> {
    let mut c = config.build(&neutral_drive()).expect("valid config");
    run_with(&mut *c, plant, |_| r, dt_s, steps)
}

/// Closed loop with a time-varying reference.
pub fn run_with(
    c: &mut dyn Controller,
    plant: &mut IdealIntegrator,
    reference: impl Fn(f64) -> ReferenceSample,
    dt_s: f64,
    steps: usize,
) -> Vec<f64> {
    let mut errors = Vec::with_capacity(steps);
    for k in 0..steps {
        let t = k as f64 * dt_s;
        let r = reference(t);
        let m = Measurement {
            t_s: t,
            x_m: plant.x,
            x_v: plant.x_v,
            ..Default::default()
        };
        let u = c.update(&m, &r, dt_s);
        plant.step(u, dt_s);
        errors.push(plant.x - reference(t + dt_s).x_m);
    }
    errors
}
