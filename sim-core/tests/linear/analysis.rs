//! Verification of the linear analysis (SPEC §3.9, issue #3): the
//! closed-form characteristics against the eigenvalues of A, the closed-form
//! margins against a dense frequency sweep, the compensated variant (3.40),
//! the critical-position scan and the automatic PI design.

use std::f64::consts::PI;

use sim_core::control::ControllerConfig;
use sim_core::linear::{
    DEFAULT_OPENING, Direction, FlowGainBasis, LinearError, LinearModel, LoopOptions, MarginSpec,
    TransferFunction, critical_position, design_pi, design_pi_agc, linearize, log_space, margins,
    open_loop,
};
use sim_core::params::*;

use crate::support::axis2_like;

fn model(p: &PlantParams, x: f64, d: Direction) -> LinearModel {
    linearize(p, x, d, DEFAULT_OPENING, FlowGainBasis::Local).expect("valid operating point")
}

fn benchmark(kp: f64, ki: f64) -> ControllerConfig {
    ControllerConfig::Pi {
        kp,
        ki,
        kf_pos: 0.45,
        kf_neg: 0.39,
        integral_window_m: 0.001,
    }
}

fn pi_agc(kp: f64, ki: f64) -> ControllerConfig {
    ControllerConfig::PiAgc {
        kp,
        ki,
        integral_window_m: 0.001,
        compensator: Default::default(),
        adaptation: None,
    }
}

mod characteristics {
    use super::*;

    /// ω_n, ζ_s from (2.95) equal |λ| and −Re λ/|λ| of the complex
    /// eigenvalue pair of A (2.92); A has one eigenvalue at 0 (the integrator).
    #[test]
    fn omega_zeta_match_eigenvalues_of_a() {
        for (mass, fg) in [(20_000.0, 0.0), (5_000.0, 40_000.0), (80_000.0, -20_000.0)] {
            let p = axis2_like(mass, fg);
            for x in [0.05, 0.3, 0.5] {
                for d in Direction::BOTH {
                    let m = model(&p, x, d);
                    let ch = m.characteristics();
                    let eig = m.state_space().0.complex_eigenvalues();
                    let pair = eig.iter().find(|l| l.im > 0.0).expect("oscillatory pair");
                    let zero = eig.iter().map(|l| l.norm()).fold(f64::INFINITY, f64::min);
                    assert!(
                        zero < 1e-9 * ch.omega_n_rad_s,
                        "integrator eigenvalue {zero}"
                    );
                    let rel = (pair.norm() - ch.omega_n_rad_s).abs() / ch.omega_n_rad_s;
                    assert!(
                        rel < 1e-10,
                        "ω_n {} vs |λ| {}",
                        ch.omega_n_rad_s,
                        pair.norm()
                    );
                    let zeta = -pair.re / pair.norm();
                    assert!(
                        (zeta - ch.zeta).abs() < 1e-10 * ch.zeta.max(1.0),
                        "ζ {} vs {zeta}",
                        ch.zeta
                    );
                }
            }
        }
    }

    /// K_s (2.96) is the velocity gain lim s·H1(s) of the state-space model,
    /// and the factored H1 equals C(jωI − A)⁻¹B at every frequency.
    #[test]
    fn k_s_and_h1_match_state_space() {
        let p = axis2_like(20_000.0, 30_000.0);
        for d in Direction::BOTH {
            let m = model(&p, 0.4, d);
            let ch = m.characteristics();
            let w0 = 1e-4;
            let ks =
                (m.h1_from_state_space(w0).expect("solvable") * nalgebra::Complex::new(0.0, w0)).re;
            assert!(
                (ks - ch.k_s_m_s).abs() < 1e-6 * ch.k_s_m_s,
                "K_s {} vs {ks}",
                ch.k_s_m_s
            );
            let h1 = m.h1();
            for w in log_space(0.1, 1e4, 60) {
                let a = h1.eval(w);
                let b = m.h1_from_state_space(w).expect("solvable");
                assert!((a - b).norm() < 1e-9 * b.norm(), "H1({w}) {a} vs {b}");
            }
        }
    }

    /// K_s in m/s per unit input is K_q/A_A up to the small B_v·(K_qp + C_Ll)
    /// term, and K_q follows (2.87): the positive direction sees √(P_S − P_L).
    #[test]
    fn k_s_follows_the_flow_gain_2_87() {
        let p = axis2_like(20_000.0, 0.0);
        let (ps, mu, sigma): (f64, f64, f64) = (160e5, 0.0096 / 0.0127, 0.5);
        let c = sigma * p.valve.k_va / (sigma * sigma + mu * mu * mu).sqrt() / 0.0127;
        let pos = model(&p, 0.5, Direction::Positive)
            .characteristics()
            .k_s_m_s;
        let neg = model(&p, 0.5, Direction::Negative)
            .characteristics()
            .k_s_m_s;
        assert!(
            (pos - c * ps.sqrt()).abs() < 1e-3 * pos,
            "{pos} vs {}",
            c * ps.sqrt()
        );
        assert!((neg - c * (mu * ps).sqrt()).abs() < 1e-3 * neg);
    }

    /// (3.40): the compensated drive has K_qp = 0, K_s = A²/(A² + B_v·C_Ll) ≈ 1
    /// and less damping than the uncompensated one.
    #[test]
    fn compensated_variant_3_40() {
        let p = axis2_like(20_000.0, 20_000.0);
        for d in Direction::BOTH {
            let m = model(&p, 0.5, d);
            let c = m.compensated();
            let (a, b) = (m.area_a_m2, m.b_v);
            let ch = c.characteristics();
            assert_eq!(c.k_qp, 0.0);
            let ks = a * a / (a * a + b * m.c_ll);
            assert!((ch.k_s_m_s - ks).abs() < 1e-12);
            assert!(ch.k_s_m_s < 1.0 && ch.k_s_m_s > 0.99);
            assert!(ch.zeta < m.characteristics().zeta);
            let w = (m.lambda * (a * a + b * m.c_ll) / m.mass_kg).sqrt();
            assert!((ch.omega_n_rad_s - w).abs() < 1e-9 * w);
        }
    }

    /// A load pressure above what the supply can drive is no operating point.
    #[test]
    fn infeasible_points_are_errors() {
        let p = axis2_like(20_000.0, 0.0127 * 170e5);
        assert!(matches!(
            linearize(
                &p,
                0.3,
                Direction::Positive,
                DEFAULT_OPENING,
                FlowGainBasis::Local
            ),
            Err(LinearError::Infeasible(_))
        ));
        assert!(
            linearize(
                &p,
                0.3,
                Direction::Negative,
                DEFAULT_OPENING,
                FlowGainBasis::Local
            )
            .is_ok()
        );
        for x in [-0.01, 0.6, f64::NAN] {
            assert!(matches!(
                linearize(
                    &p,
                    x,
                    Direction::Positive,
                    DEFAULT_OPENING,
                    FlowGainBasis::Local
                ),
                Err(LinearError::Infeasible(_))
            ));
        }
    }
}

mod margins_vs_sweep {
    use super::*;

    /// Margins read off a dense sweep of L(jω) — only `eval` (the complex
    /// value) is used, the phase is unwrapped from atan2 here, crossings are
    /// interpolated linearly in ln ω. Smallest GM / PM as in the routine.
    /// (frequency, margin) of the smallest margin found, if any.
    type Found = Option<(f64, f64)>;

    fn sweep(l: &TransferFunction) -> (Found, Found) {
        let w = log_space(1e-3, 1e4, 200_000);
        let mut ph = Vec::with_capacity(w.len());
        let mut prev: f64 = 0.0;
        for (i, &wi) in w.iter().enumerate() {
            let a = l.eval(wi).arg();
            let v = if i == 0 { a } else { prev + wrap(a - prev) };
            ph.push(v);
            prev = v;
        }
        // Unwrapping starts at an arbitrary branch: shift so ω → 0 matches −180° (double integrator).
        let shift = (-PI - ph[0]) / (2.0 * PI);
        let shift = shift.round() * 2.0 * PI;
        let mag: Vec<f64> = w.iter().map(|&wi| l.eval(wi).norm().ln()).collect();
        let (mut gm, mut pm): (Found, Found) = (None, None);
        for i in 1..w.len() {
            let (p0, p1) = (ph[i - 1] + shift, ph[i] + shift);
            let lw = |t: f64| (w[i - 1].ln() + t * (w[i].ln() - w[i - 1].ln())).exp();
            if mag[i - 1] * mag[i] <= 0.0 && mag[i - 1] != mag[i] {
                let t = mag[i - 1] / (mag[i - 1] - mag[i]);
                let p = p0 + t * (p1 - p0) + PI;
                let pmv = wrap(p).to_degrees();
                if pm.is_none_or(|(_, v)| pmv < v) {
                    pm = Some((lw(t), pmv));
                }
            }
            let k = ((p0 + PI) / (2.0 * PI)).floor();
            let level = -PI + 2.0 * PI * k;
            let (a, b) = (p0 - level, p1 - level);
            if a * b <= 0.0 && a != b {
                let t = a / (a - b);
                let lm = mag[i - 1] + t * (mag[i] - mag[i - 1]);
                let gmv = -20.0 * lm / std::f64::consts::LN_10;
                if gm.is_none_or(|(_, v)| gmv < v) {
                    gm = Some((lw(t), gmv));
                }
            }
        }
        (gm, pm)
    }

    fn wrap(a: f64) -> f64 {
        a - 2.0 * PI * ((a + PI) / (2.0 * PI)).floor()
    }

    fn check(l: &TransferFunction, what: &str) {
        let m = margins(l).expect("margins");
        let (gm, pm) = sweep(l);
        let (wg, g) = gm.expect("sweep finds a phase crossover");
        let (wp, pmv) = pm.expect("sweep finds a gain crossover");
        println!("{what}: routine {m:?}; sweep GM {g:.4} dB at {wg:.4}, PM {pmv:.4}° at {wp:.4}");
        let gm_r = m.gain_margin_db.expect("GM");
        let pm_r = m.phase_margin_deg.expect("PM");
        assert!((gm_r - g).abs() < 0.01, "{what}: GM {gm_r} vs {g}");
        assert!((pm_r - pmv).abs() < 0.02, "{what}: PM {pm_r} vs {pmv}");
        let wpc = m.phase_crossover_rad_s.expect("ω_pc");
        let wgc = m.gain_crossover_rad_s.expect("ω_gc");
        assert!((wpc - wg).abs() < 1e-4 * wg, "{what}: ω_pc {wpc} vs {wg}");
        assert!((wgc - wp).abs() < 1e-4 * wp, "{what}: ω_gc {wgc} vs {wp}");
    }

    #[test]
    fn benchmark_pi_on_seed_and_twin_models() {
        let p = axis2_like(20_000.0, 20_000.0);
        for (kp, ki) in [(0.5, 0.05), (0.3, 0.3), (1.0, 0.0), (2.0, 1.0)] {
            for (opts, name) in [
                (LoopOptions::seed(), "seed"),
                (LoopOptions::twin(0.001), "twin"),
            ] {
                for d in Direction::BOTH {
                    let m = model(&p, 0.3, d);
                    let l = open_loop(&benchmark(kp, ki), &m, &p.valve.dynamics, &opts)
                        .expect("valid")
                        .expect("linear controller");
                    check(&l, &format!("pi kp={kp} ki={ki} {name} {d:?}"));
                }
            }
        }
    }

    #[test]
    fn pi_agc_on_compensated_model() {
        let p = axis2_like(60_000.0, 0.0);
        for opts in [LoopOptions::seed(), LoopOptions::twin(0.001)] {
            let m = model(&p, 0.2, Direction::Negative);
            let l = open_loop(&pi_agc(0.4, 0.04), &m, &p.valve.dynamics, &opts)
                .expect("valid")
                .expect("linear controller");
            check(&l, "pi_agc");
        }
    }

    /// Nonlinear controllers have no loop; bad gains name their field.
    #[test]
    fn non_linear_controllers_and_bad_gains() {
        let p = axis2_like(20_000.0, 0.0);
        let m = model(&p, 0.3, Direction::Positive);
        let sta = ControllerConfig::Sta {
            c_bar: 1.0,
            compensator: Default::default(),
        };
        assert!(
            open_loop(&sta, &m, &p.valve.dynamics, &LoopOptions::seed())
                .expect("ok")
                .is_none()
        );
        let bad = benchmark(-1.0, 1.0);
        match open_loop(&bad, &m, &p.valve.dynamics, &LoopOptions::seed()) {
            Err(LinearError::Invalid(e)) => assert_eq!(e.field, "controller.kp"),
            other => panic!("expected invalid kp, got {other:?}"),
        }
    }
}

mod scan_and_design {
    use super::*;

    /// With a constant bulk modulus, negligible B_v·K and a mass load,
    /// ω_n² ∝ 1/V_A + μ²/V_B, minimal where V_B = μ^(3/2)·V_A.
    #[test]
    fn critical_position_matches_closed_form_for_a_mass() {
        let mut p = axis2_like(20_000.0, 0.0);
        p.fluid.constant_bulk_modulus_pa = Some(1.0e9);
        p.friction.viscous_ns_m = 0.0;
        let c = p.cylinder;
        let mu: f64 = c.area_b_m2 / c.area_a_m2;
        let vb0 = c.dead_volume_b_m3 + c.area_b_m2 * c.stroke_m;
        let k = mu.powf(1.5);
        let x = (vb0 - k * c.dead_volume_a_m3) / (c.area_b_m2 + k * c.area_a_m2);
        let crit = critical_position(&p).expect("scan");
        println!("critical {crit:?}, closed form {x}");
        assert!((crit.x_m - x).abs() < 1e-4, "{} vs {x}", crit.x_m);
    }

    /// The worst-direction margins of the returned configuration, re-derived.
    fn worst_margins(
        p: &PlantParams,
        d: &sim_core::linear::PiDesign,
        opts: &LoopOptions,
    ) -> (f64, f64) {
        let cfg = d.pi_config();
        let (mut gm, mut pm) = (f64::INFINITY, f64::INFINITY);
        for dir in Direction::BOTH {
            let m = model(p, d.design_position_m, dir);
            let l = open_loop(&cfg, &m, &p.valve.dynamics, opts)
                .expect("ok")
                .expect("loop");
            let mg = margins(&l).expect("margins");
            gm = gm.min(mg.gain_margin_db.expect("GM"));
            pm = pm.min(mg.phase_margin_deg.expect("PM"));
        }
        (gm, pm)
    }

    /// The designed benchmark PI meets GM 8–9 dB / PM 75–85° on its own model
    /// (worst direction), with K_f± the velocity gains at the design point.
    #[test]
    fn designed_pi_meets_its_margins() {
        let spec = MarginSpec::default();
        for (mass, fg) in [(20_000.0, 0.0), (60_000.0, 30_000.0), (3_000.0, 0.0)] {
            let p = axis2_like(mass, fg);
            for opts in [LoopOptions::seed(), LoopOptions::twin(0.001)] {
                if mass == 3_000.0 && opts.valve_delay {
                    continue; // delay-limited: see the next test
                }
                let d = design_pi(&p, &opts, &spec, 0.001).expect("design");
                println!(
                    "M={mass} Fg={fg} {opts:?}: kp {:.4} ki {:.4} kf± {:.4}/{:.4} at {:.3} m",
                    d.kp, d.ki, d.kf_pos, d.kf_neg, d.design_position_m
                );
                assert!(d.meets_spec, "{d:?}");
                let (gm, pm) = worst_margins(&p, &d, &opts);
                assert!((8.0..=9.0).contains(&gm), "GM {gm}");
                assert!((75.0..=85.0).contains(&pm), "PM {pm}");
                let ks = model(&p, d.design_position_m, Direction::Positive)
                    .characteristics()
                    .k_s_m_s;
                assert!((d.kf_pos - ks).abs() < 1e-12, "linear valve: K_f+ = K_s+");
                assert!(d.ki > 0.0);
            }
        }
    }

    /// A light, fast axis with the valve's 21 ms delay cannot have GM ≤ 9 dB
    /// and PM ≥ 75° at once: the design says so and keeps the phase margin.
    #[test]
    fn delay_limited_design_is_flagged() {
        let p = axis2_like(3_000.0, 0.0);
        let opts = LoopOptions::twin(0.001);
        let d = design_pi(&p, &opts, &MarginSpec::default(), 0.001).expect("design");
        let (gm, pm) = worst_margins(&p, &d, &opts);
        println!(
            "delay-limited: kp {:.4} ki {:.4} GM {gm:.2} dB PM {pm:.2}°",
            d.kp, d.ki
        );
        assert!(!d.meets_spec);
        assert!(gm > 9.0 && pm >= 75.0, "GM {gm} PM {pm}");
    }

    /// The PI-AGC designed on (3.40) meets the same box.
    #[test]
    fn designed_pi_agc_meets_its_margins() {
        let p = axis2_like(20_000.0, 10_000.0);
        let d = design_pi_agc(
            &p,
            &LoopOptions::twin(0.001),
            &MarginSpec::default(),
            0.0005,
        )
        .expect("design");
        println!("pi_agc kp {} ki {}", d.kp, d.ki);
        assert!(d.meets_spec, "{d:?}");
    }

    /// For a progressive valve the default design takes K_f± from the
    /// small-signal gain (a feed forward must match the velocity gain the
    /// program sees); the seed's "highest flow gain" reading stays
    /// selectable and is then the steepest slope of the curve.
    #[test]
    fn progressive_valve_kf_basis() {
        let mut p = axis2_like(20_000.0, 0.0);
        p.valve.flow_curve = FlowCurve {
            points: vec![(0.0, 0.0), (0.4, 0.2), (0.8, 0.6), (1.0, 1.0)],
        };
        let d = design_pi(&p, &LoopOptions::seed(), &MarginSpec::default(), 0.001).expect("design");
        let local = model(&p, d.design_position_m, Direction::Positive)
            .characteristics()
            .k_s_m_s;
        assert!(
            (d.kf_pos / local - 1.0).abs() < 1e-9,
            "default K_f+ = K_s+: {} / {local}",
            d.kf_pos
        );
        let h = sim_core::linear::design_pi_with_basis(
            &p,
            &LoopOptions::seed(),
            &MarginSpec::default(),
            0.001,
            sim_core::linear::FlowGainBasis::Highest,
        )
        .expect("design");
        let local_h = model(&p, h.design_position_m, Direction::Positive)
            .characteristics()
            .k_s_m_s;
        assert!(
            (h.kf_pos / local_h - 4.0).abs() < 1e-3,
            "slope 2 vs 0.5: {} / {local_h}",
            h.kf_pos
        );
        assert!(h.meets_spec);
        assert!(d.meets_spec);
    }
}

mod bode {
    use super::*;

    /// The Bode phase is continuous and H1 ≈ K_s/(jω) well below ω_n.
    #[test]
    fn h1_bode_low_frequency_and_continuity() {
        let p = axis2_like(20_000.0, 0.0);
        let m = model(&p, 0.5, Direction::Positive);
        let ks = m.characteristics().k_s_m_s;
        let b = m.h1().bode(&log_space(0.01, 1e4, 2000));
        let lf = b[0];
        assert!((lf.magnitude_db - 20.0 * (ks / 0.01).log10()).abs() < 1e-3);
        assert!((lf.phase_deg + 90.0).abs() < 0.1);
        assert!((b.last().expect("points").phase_deg + 270.0).abs() < 1.0);
        for w in b.windows(2) {
            assert!(
                (w[1].phase_deg - w[0].phase_deg).abs() < 20.0,
                "jump at {w:?}"
            );
        }
    }
}
