//! The commissioning wizard's steps (SPEC §1 four-step guide, §8) and the
//! server-side checks of what each step needs before the engineer moves on.

use serde::Serialize;
use serde_json::{Value, json};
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
    pub controller: &'a Value,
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

fn num(c: &Value, key: &str) -> Option<f64> {
    c.get(key).and_then(Value::as_f64)
}

fn is_msta(c: &Value) -> bool {
    c.get("kind").and_then(Value::as_str) == Some("msta")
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
                num(c, "integral_window_m").is_some_and(|w| w > 0.0),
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
pub fn step2_controller(current: &Value) -> Value {
    let gamma_bar = if is_msta(current) {
        num(current, "gamma_bar")
    } else {
        None
    };
    let mut c = json!({
        "kind": "msta",
        "gamma_bar": gamma_bar.unwrap_or(1.0),
        "delta": 100.0,
        "integral_window_m": 0.0,
    });
    for key in ["error_unit_m", "compensator"] {
        if let (Some(v), true) = (current.get(key), is_msta(current)) {
            c[key] = v.clone();
        }
    }
    c
}

/// The controller a step's rule installs on arriving there, whichever way
/// (Next, Back, a tab, the API; issue #11): step 2 runs δ = 100 and
/// δ_isw = 0 (SPEC §1 step 2); step 3, reached back from step 4, runs
/// δ = 100 again with γ̄ and δ_isw kept. `None`: the step changes nothing.
pub fn arrival_controller(target: WizardStep, from: WizardStep, current: &Value) -> Option<Value> {
    match target {
        WizardStep::Step2 => Some(step2_controller(current)),
        WizardStep::Step3 if from > WizardStep::Step3 && is_msta(current) => {
            let mut c = current.clone();
            c["delta"] = json!(100.0);
            Some(c)
        }
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn step3_needs_a_positive_window_and_a_run() {
        let c = json!({"kind": "msta", "gamma_bar": 4, "delta": 100, "integral_window_m": 0.0});
        let f = Facts {
            controller: &c,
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
        let c = json!({"kind": "msta", "gamma_bar": 3.0, "delta": 8, "integral_window_m": 0.001});
        let s = step2_controller(&c);
        assert_eq!(
            (s["gamma_bar"].as_f64(), s["delta"].as_f64()),
            (Some(3.0), Some(100.0))
        );
        assert_eq!(s["integral_window_m"].as_f64(), Some(0.0));
        let pi = json!({"kind": "pi", "kp": 4});
        assert_eq!(step2_controller(&pi)["gamma_bar"].as_f64(), Some(1.0));
    }

    /// Issue #11: revisiting step 2 from step 4 said "δ = 100 fixed" while
    /// δ 4.6 ran; arriving at step 2 from anywhere installs its rule.
    #[test]
    fn arriving_back_at_steps_2_and_3_restores_their_rules() {
        let c =
            json!({"kind": "msta", "gamma_bar": 6.0, "delta": 4.6, "integral_window_m": 0.0002});
        let s2 = arrival_controller(WizardStep::Step2, WizardStep::Step4, &c).expect("rule");
        assert_eq!(
            (
                s2["delta"].as_f64(),
                s2["integral_window_m"].as_f64(),
                s2["gamma_bar"].as_f64()
            ),
            (Some(100.0), Some(0.0), Some(6.0))
        );
        let s3 = arrival_controller(WizardStep::Step3, WizardStep::Step4, &c).expect("rule");
        assert_eq!(
            (s3["delta"].as_f64(), s3["integral_window_m"].as_f64()),
            (Some(100.0), Some(0.0002))
        );
        assert!(arrival_controller(WizardStep::Step3, WizardStep::Step2, &c).is_none());
        assert!(arrival_controller(WizardStep::Step4, WizardStep::Step3, &c).is_none());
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
        let c =
            json!({"kind": "msta", "gamma_bar": 6.0, "delta": 4.6, "integral_window_m": 0.0002});
        for s in WizardStep::ALL {
            let installed = arrival_controller(s, WizardStep::Export, &c);
            assert_eq!(installed.is_some(), s.arrival_rule().is_some(), "{s:?}");
            let (Some(n), Some(words)) = (installed, s.arrival_rule()) else {
                continue;
            };
            for (key, name) in [
                ("delta", "δ"),
                ("integral_window_m", "δ_isw"),
                ("gamma_bar", "γ̄"),
            ] {
                let value = n[key].as_f64();
                match stated(words, name) {
                    Some(v) => assert_eq!(Some(v), value, "{s:?}: {words}"),
                    None => {
                        assert!(
                            words.contains(name) && words.contains("kept"),
                            "{s:?}: {words}"
                        );
                        assert_eq!(value, c[key].as_f64(), "{s:?}: {name} kept");
                    }
                }
            }
        }
    }

    #[test]
    fn step1_is_blocked_by_a_program_the_valve_cannot_follow() {
        let c = json!({"kind": "pi"});
        let f = Facts {
            controller: &c,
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
