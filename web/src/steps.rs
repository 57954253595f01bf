//! The wizard's steps (SPEC §1 four-step guide, §8) as one enum: the
//! server's rules and step view, the pages' navigation, which step template
//! a page includes (an exhaustive `match` in `wizard.html`) and, through the
//! page's `data-steps`, `data-review-lock` and `data-step-rule` attributes,
//! `assets/wizard.js` all take the list, the order, the names and the
//! review rules from here.

use serde::{Deserialize, Serialize};

/// One wizard step; the serde name is the URL slug and the stored value.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum WizardStep {
    Setup,
    Step1,
    Step2,
    Step3,
    Step4,
    Verify,
    Export,
}

impl WizardStep {
    /// Every step, in the order the engineer goes through them.
    pub const ALL: [Self; 7] = [
        Self::Setup,
        Self::Step1,
        Self::Step2,
        Self::Step3,
        Self::Step4,
        Self::Verify,
        Self::Export,
    ];

    /// URL slug and stored name (`step1`, …).
    pub fn slug(self) -> &'static str {
        match self {
            Self::Setup => "setup",
            Self::Step1 => "step1",
            Self::Step2 => "step2",
            Self::Step3 => "step3",
            Self::Step4 => "step4",
            Self::Verify => "verify",
            Self::Export => "export",
        }
    }

    /// The step named `slug`, `None` for anything else (no catch-all).
    pub fn parse(slug: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|s| s.slug() == slug)
    }

    /// Position in [`WizardStep::ALL`].
    pub fn index(self) -> usize {
        self as usize
    }

    pub fn next(self) -> Option<Self> {
        Self::ALL.get(self.index() + 1).copied()
    }

    pub fn prev(self) -> Option<Self> {
        self.index().checked_sub(1).map(|i| Self::ALL[i])
    }

    /// Every slug in order.
    pub fn slugs() -> Vec<&'static str> {
        Self::ALL.iter().map(|s| s.slug()).collect()
    }

    /// Whether the step's knobs are locked when the engineer looks back at it
    /// from a later step (issue #11): the tuning steps 2–4 each tune one
    /// parameter under a rule of their own, which the later step has
    /// replaced, so changing the knob there would tune against the wrong
    /// controller. The page offers "Re-tune from this step" instead.
    pub fn locked_in_review(self) -> bool {
        matches!(self, Self::Step2 | Self::Step3 | Self::Step4)
    }

    /// The controller rule the step installs on arrival, in the words of the
    /// review banner; `server::wizard::arrival_controller` is the rule
    /// itself (SPEC §1 steps 2 and 3) and its test keeps the two in step.
    pub fn arrival_rule(self) -> Option<&'static str> {
        match self {
            Self::Step2 => Some("δ = 100 and δ_isw = 0, γ̄ kept"),
            Self::Step3 => Some("δ = 100, γ̄ and δ_isw kept"),
            Self::Setup | Self::Step1 | Self::Step4 | Self::Verify | Self::Export => None,
        }
    }

    /// Short navigation label.
    pub fn label(self) -> &'static str {
        match self {
            Self::Setup => "Axis setup",
            Self::Step1 => "1 · Data sheet",
            Self::Step2 => "2 · γ̄",
            Self::Step3 => "3 · δ_isw",
            Self::Step4 => "4 · δ",
            Self::Verify => "Verify",
            Self::Export => "Export",
        }
    }

    /// Title and guidance text of the step view (SPEC §1, §8).
    pub fn guidance(self) -> (&'static str, &'static str) {
        match self {
            Self::Setup => (
                "Axis set-up",
                "Pick the valve from the catalogue (or enter it inline), enter the cylinder, load, \
                 supply and the reference program. The server validates every value.",
            ),
            Self::Step1 => (
                "Step 1: data-sheet values",
                "Check K̂_vA, A_A, μ and σ derived from the valve and cylinder data sheets, the \
                 resulting range of the gain estimate Ĝ, the linear model and the critical position.",
            ),
            Self::Step2 => (
                "Step 2: γ̄",
                "With δ = 100 and δ_isw = 0, increase γ̄ until the tracking is satisfactory without \
                 oscillation; watch the error and valve-input plots.",
            ),
            Self::Step3 => (
                "Step 3: δ_isw",
                "Set the integral window δ_isw so that the steady-state error at stationary reference \
                 is removed (0.2 mm is a reasonable start).",
            ),
            Self::Step4 => (
                "Step 4: δ",
                "Reduce δ until the performance is satisfactory (the seed uses δ = 8).",
            ),
            Self::Verify => (
                "Verify",
                "Compare the M-STA with the automatically designed PI benchmark on the same program.",
            ),
            Self::Export => (
                "Export",
                "Export the parameter sheet for the drive controller (JSON, CSV, HTML, ST).",
            ),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn slugs_are_the_serde_names_and_parse_back() {
        for s in WizardStep::ALL {
            assert_eq!(serde_json::to_value(s).unwrap(), s.slug());
            assert_eq!(WizardStep::parse(s.slug()), Some(s));
            assert_eq!(WizardStep::ALL[s.index()], s);
        }
        // Regression (#16): the guidance's catch-all arm called any unknown
        // step "Export"; an unknown name is now no step at all.
        assert_eq!(WizardStep::parse("exports"), None);
        assert_eq!(WizardStep::parse(""), None);
        assert_eq!(WizardStep::Setup.prev(), None);
        assert_eq!(WizardStep::Export.next(), None);
        assert_eq!(WizardStep::Step4.next(), Some(WizardStep::Verify));
    }
}
