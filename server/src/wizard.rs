//! The commissioning wizard's steps (SPEC §1 four-step guide, §8) and the
//! server-side checks of what each step needs before the engineer moves on.

use serde::Serialize;
use sim_core::control::{Compensator, ControllerConfig, default_error_unit};
use sim_core::tuning::MstaParams;
use utoipa::ToSchema;

pub use web::steps::WizardStep;

/// One requirement for leaving a step, with whether it holds.
#[derive(Debug, Clone, Serialize, ToSchema)]
pub struct Need {
    /// What must hold, in words.
    pub what: String,
    /// JSON path the requirement is about.
    pub field: String,
    pub ok: bool,
}

/// Facts about a session the checks look at.
pub struct Facts<'a> {
    /// `None` when the stored scenario no longer reads (no kind to check).
    pub controller: Option<&'a ControllerConfig>,
    /// Cycle metrics or evaluations recorded under the current parameter set.
    pub runs_with_current_params: i64,
    /// Verification results recorded under the current parameter set.
    pub verifies_with_current_params: i64,
    /// Set when the valve cannot follow the program (issue #11).
    pub program_blocker: Option<crate::axis_check::Blocker>,
}

fn need(what: &str, field: &str, ok: bool) -> Need {
    Need {
        what: what.into(),
        field: field.into(),
        ok,
    }
}

fn is_msta(c: Option<&ControllerConfig>) -> bool {
    matches!(c, Some(ControllerConfig::Msta { .. }))
}

fn integral_window_set(c: Option<&ControllerConfig>) -> bool {
    matches!(c, Some(ControllerConfig::Msta { integral_window_m, .. }) if *integral_window_m > 0.0)
}

/// What must hold before leaving `step` forwards.
pub fn needs_to_leave(step: WizardStep, f: &Facts<'_>) -> Vec<Need> {
    let c = f.controller;
    let tried = need(
        "run the program with the current parameters at least once (live stream or POST …/evaluate)",
        "controller",
        f.runs_with_current_params > 0,
    );
    let followable = need(
        &match &f.program_blocker {
            Some(b) => format!(
                "a program the valve can follow. {} {}",
                b.message, b.way_out
            ),
            None => "a program the valve can follow".into(),
        },
        "reference",
        f.program_blocker.is_none(),
    );
    match step {
        WizardStep::Setup | WizardStep::Export => vec![],
        WizardStep::Step1 => vec![followable],
        WizardStep::Step2 => vec![
            need("controller is M-STA", "controller.kind", is_msta(c)),
            tried,
        ],
        WizardStep::Step3 => vec![
            need("controller is M-STA", "controller.kind", is_msta(c)),
            need(
                "integral window δ_isw > 0 is set (SPEC §1 step 3)",
                "controller.integral_window_m",
                integral_window_set(c),
            ),
            tried,
        ],
        WizardStep::Step4 => vec![
            need("controller is M-STA", "controller.kind", is_msta(c)),
            tried,
        ],
        WizardStep::Verify => vec![need(
            "verification (POST …/verify) was run with the current parameters",
            "controller",
            f.verifies_with_current_params > 0,
        )],
    }
}

/// The controller to install on entering step 2: M-STA with δ = 100 and
/// δ_isw = 0 (SPEC §1 step 2), keeping γ̄ if the session already has one.
pub fn step2_controller(current: Option<&ControllerConfig>) -> ControllerConfig {
    let (gamma_bar, error_unit_m, compensator) = match current {
        Some(&ControllerConfig::Msta {
            gamma_bar,
            error_unit_m,
            compensator,
            ..
        }) => (gamma_bar, error_unit_m, compensator),
        _ => (1.0, default_error_unit(), Compensator::default()),
    };
    // The adaptation is not carried over: step 2 starts from the data sheet.
    MstaParams::step2_start(gamma_bar, error_unit_m, compensator).to_config()
}

/// The controller a step's rule installs on arriving there, whichever way
/// (Next, Back, a tab, the API; issue #11): step 2 runs δ = 100 and
/// δ_isw = 0 (SPEC §1 step 2); step 3, reached back from step 4, runs
/// δ = 100 again with γ̄ and δ_isw kept. `None`: the step changes nothing.
pub fn arrival_controller(
    target: WizardStep,
    from: WizardStep,
    current: Option<&ControllerConfig>,
) -> Option<ControllerConfig> {
    match (target, current) {
        (WizardStep::Step2, _) => Some(step2_controller(current)),
        (WizardStep::Step3, Some(c @ ControllerConfig::Msta { .. }))
            if from > WizardStep::Step3 =>
        {
            let mut c = c.clone();
            if let ControllerConfig::Msta { delta, .. } = &mut c {
                *delta = 100.0;
            }
            Some(c)
        }
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn msta(gamma_bar: f64, delta: f64, integral_window_m: f64) -> ControllerConfig {
        ControllerConfig::Msta {
            gamma_bar,
            delta,
            integral_window_m,
            error_unit_m: default_error_unit(),
            compensator: Compensator::Agc,
            adaptation: None,
        }
    }

    /// (γ̄, δ, δ_isw) of an M-STA.
    fn msta_gains(c: &ControllerConfig) -> Option<(f64, f64, f64)> {
        match *c {
            ControllerConfig::Msta {
                gamma_bar,
                delta,
                integral_window_m,
                ..
            } => Some((gamma_bar, delta, integral_window_m)),
            _ => None,
        }
    }

    #[test]
    fn step3_needs_a_positive_window_and_a_run() {
        let c = msta(4.0, 100.0, 0.0);
        let f = Facts {
            controller: Some(&c),
            runs_with_current_params: 1,
            verifies_with_current_params: 0,
            program_blocker: None,
        };
        let needs = needs_to_leave(WizardStep::Step3, &f);
        assert_eq!(needs.iter().filter(|n| !n.ok).count(), 1);
        assert_eq!(
            needs.iter().find(|n| !n.ok).unwrap().field,
            "controller.integral_window_m"
        );
    }

    #[test]
    fn step2_controller_keeps_gamma_and_resets_delta() {
        let mut c = msta(3.0, 8.0, 0.001);
        if let ControllerConfig::Msta {
            error_unit_m,
            compensator,
            ..
        } = &mut c
        {
            (*error_unit_m, *compensator) = (0.01, Compensator::None);
        }
        let s = step2_controller(Some(&c));
        assert_eq!(msta_gains(&s), Some((3.0, 100.0, 0.0)));
        assert!(
            matches!(s, ControllerConfig::Msta { error_unit_m, compensator: Compensator::None, .. }
            if error_unit_m == 0.01)
        );
        let pi: ControllerConfig = serde_json::from_value(
            serde_json::json!({"kind": "pi", "kp": 4, "ki": 1, "kf_pos": 0.45, "kf_neg": 0.45}),
        )
        .expect("pi");
        assert_eq!(
            msta_gains(&step2_controller(Some(&pi))),
            Some((1.0, 100.0, 0.0))
        );
        assert_eq!(step2_controller(None), step2_controller(Some(&pi)));
        assert_eq!(step2_controller(None).validate("controller"), Ok(()));
    }

    /// Issue #11: revisiting step 2 from step 4 said "δ = 100 fixed" while
    /// δ 4.6 ran; arriving at step 2 from anywhere installs its rule.
    #[test]
    fn arriving_back_at_steps_2_and_3_restores_their_rules() {
        let c = msta(6.0, 4.6, 0.0002);
        let c = Some(&c);
        let s2 = arrival_controller(WizardStep::Step2, WizardStep::Step4, c).expect("rule");
        assert_eq!(msta_gains(&s2), Some((6.0, 100.0, 0.0)));
        let s3 = arrival_controller(WizardStep::Step3, WizardStep::Step4, c).expect("rule");
        assert_eq!(msta_gains(&s3), Some((6.0, 100.0, 0.0002)));
        assert!(arrival_controller(WizardStep::Step3, WizardStep::Step2, c).is_none());
        assert!(arrival_controller(WizardStep::Step4, WizardStep::Step3, c).is_none());
        assert!(arrival_controller(WizardStep::Step3, WizardStep::Step4, None).is_none());
    }

    /// The number `words` gives for `name` ("δ = 100, …" → 100).
    fn stated(words: &str, name: &str) -> Option<f64> {
        let rest = &words[words.find(&format!("{name} = "))? + name.len() + 3..];
        let end = rest
            .find(|c: char| !(c.is_ascii_digit() || c == '.'))
            .unwrap_or(rest.len());
        rest[..end].parse().ok()
    }

    /// The review banner's words (`WizardStep::arrival_rule`, shown by
    /// wizard.js) describe the rule this module installs: a step has words
    /// exactly when arriving there from a later step changes the
    /// controller, and they state the δ and δ_isw it sets or say it keeps
    /// them.
    #[test]
    fn the_arrival_rules_words_match_the_rules() {
        let c = msta(6.0, 4.6, 0.0002);
        let kept = msta_gains(&c).expect("msta");
        for s in WizardStep::ALL {
            let installed = arrival_controller(s, WizardStep::Export, Some(&c));
            assert_eq!(installed.is_some(), s.arrival_rule().is_some(), "{s:?}");
            let (Some(n), Some(words)) = (installed, s.arrival_rule()) else {
                continue;
            };
            let (g, d, w) = msta_gains(&n).expect("an M-STA");
            for (value, was, name) in [(d, kept.1, "δ"), (w, kept.2, "δ_isw"), (g, kept.0, "γ̄")]
            {
                match stated(words, name) {
                    Some(v) => assert_eq!(v, value, "{s:?}: {words}"),
                    None => {
                        assert!(
                            words.contains(name) && words.contains("kept"),
                            "{s:?}: {words}"
                        );
                        assert_eq!(value, was, "{s:?}: {name} kept");
                    }
                }
            }
        }
    }

    #[test]
    fn step1_is_blocked_by_a_program_the_valve_cannot_follow() {
        let f = Facts {
            controller: None,
            runs_with_current_params: 0,
            verifies_with_current_params: 0,
            program_blocker: Some(crate::axis_check::Blocker {
                message: "too fast".into(),
                way_out: "bigger valve".into(),
            }),
        };
        let n = needs_to_leave(WizardStep::Step1, &f);
        assert!(!n[0].ok && n[0].what.contains("too fast") && n[0].what.contains("bigger valve"));
        assert_eq!(n[0].field, "reference");
    }
}
