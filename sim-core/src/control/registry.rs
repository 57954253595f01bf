//! The registry of controller kinds (SPEC §4.2, §7): every kind is ONE entry
//! below — its `kind` name, its §7 fields (which give the serde shape and the
//! JSON Schema), its validation, how it is built, and an example. The
//! `controller_kinds!` macro turns the list into [`ControllerConfig`] and its
//! `kind()`, `validate()`, `build()`, [`ControllerConfig::KINDS`] and
//! [`ControllerConfig::examples`], so adding a kind is one entry here plus
//! the law itself (a [`Law`] in its own file); no other match needs a new arm.
//!
//! Inside an entry's `validate`, `law` and `controller` parts the field names
//! are bound by reference to the configuration's values.

use super::check::{in_left_open, non_negative, positive};
use super::config::{
    adaptive, gain, gains, homogeneity, positive_gain, reaching, validate_command,
};
use super::homogeneous::{Mp, Msta, MstaLawParams, Mta, MtaParams};
use super::law::{Driven, KindLaw, Law, OutputSpec};
use super::open_loop::OpenLoop;
use super::pi::{BenchmarkPi, PiAgc, PiLawParams};
use super::sliding::{Pca, Reaching, Smc1E, Smc1S, Sta, Ta};
use super::ta3::{Ta3, Ta3Params};
use super::{AdaptationConfig, Compensator, Controller, DriveModel};
use crate::error::ScenarioError;
use serde::{Deserialize, Serialize};

/// Generates the enum and its per-kind dispatch from the entries. An entry:
///
/// ```text
/// /// doc (becomes the variant's doc and schema description)
/// Variant = "kind_name" { field: Type, … }
/// validate(prefix) { …Result<(), ScenarioError>… }
/// law LawType => (params, OutputSpec)    // a closed-loop law, or
/// controller(drive) { …Box<dyn Controller>… }
/// example Self::Variant { … };
/// ```
macro_rules! controller_kinds {
    ($(
        $(#[$vmeta:meta])*
        $variant:ident = $kind:literal {
            $( $(#[$fmeta:meta])* $field:ident : $fty:ty ),* $(,)?
        }
        validate($prefix:ident) $validate:block
        build { $($build:tt)* }
        example $example:expr;
    )*) => {
        // (The kinds are this file's entries; the doc is the schema's
        // description, user-facing.)
        /// The controller section of a scenario (SPEC §7 table). Symbols of §4;
        /// velocity gains in m/s per unit input, errors in m.
        #[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
        // The wire name is the snake_case variant name (utoipa reads the
        // container's rename_all, not a macro-made per-variant rename); the
        // registry test checks it equals the entry's `kind`.
        #[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
        #[cfg_attr(feature = "schema", derive(utoipa::ToSchema))]
        pub enum ControllerConfig {
            $(
                $(#[$vmeta])*
                $variant { $( $(#[$fmeta])* $field: $fty ),* },
            )*
        }

        impl ControllerConfig {
            /// Every registered `kind` name, in registry order.
            pub const KINDS: &'static [&'static str] = &[$($kind),*];

            /// The `kind` string of this configuration.
            pub fn kind(&self) -> &'static str {
                match self {
                    $(Self::$variant { .. } => $kind,)*
                }
            }

            /// One sensible configuration of every registered kind, in
            /// registry order (compensator `none`: the tests run them on an
            /// ideal drive ẋ = 0.8·u_v and through the AGC).
            pub fn examples() -> Vec<Self> {
                vec![$($example),*]
            }

            /// Validate every parameter; errors name `field_prefix.field`.
            /// Fields are checked in declaration order, so the first bad one
            /// is reported.
            pub fn validate(&self, field_prefix: &str) -> Result<(), ScenarioError> {
                match self {
                    $(
                        #[allow(unused_variables)]
                        Self::$variant { $($field),* } => {
                            let $prefix = field_prefix;
                            $validate
                        }
                    )*
                }
            }

            /// The controller of this (validated) configuration.
            fn build_kind(&self, drive: &DriveModel) -> Box<dyn Controller> {
                match self {
                    $(
                        #[allow(unused_variables)]
                        Self::$variant { $($field),* } => {
                            controller_kinds!(@build drive; $($build)*)
                        }
                    )*
                }
            }
        }

        $( controller_kinds!(@law $variant [$($field)*] $($build)*); )*
    };
    (@build $drive:ident; law $law:ty => $params:expr) => {
        Driven::<$law>::boxed($params, $drive)
    };
    (@build $drive:ident; controller($d:ident) $body:block) => {{
        let $d = $drive;
        $body
    }};
    (@law $variant:ident [$($field:ident)*] law $law:ty => $params:expr) => {
        impl KindLaw for $law {
            fn params(
                config: &ControllerConfig,
            ) -> Option<(<$law as Law>::Params, OutputSpec)> {
                match config {
                    #[allow(unused_variables)]
                    ControllerConfig::$variant { $($field),* } => Some($params),
                    _ => None,
                }
            }
        }
    };
    (@law $variant:ident [$($field:ident)*] controller($d:ident) $body:block) => {};
}

/// `error_unit_m` when absent, m: the homogeneous laws' errors are in mm
/// (SPEC §7 table, "error_unit_m (default 0.001)").
pub fn default_error_unit() -> f64 {
    0.001
}

const NONE: Compensator = Compensator::None;

controller_kinds! {
    /// Piecewise-constant valve command [[t_s, u], …].
    OpenLoop = "open_loop" { command: Vec<(f64, f64)> }
    validate(f) { validate_command(f, command) }
    build { controller(_drive) { Box::new(OpenLoop::new(command)) } }
    example Self::OpenLoop { command: vec![(0.5, 0.2), (1.0, -0.4)] };

    /// Benchmark PI (2.100), (2.101).
    Pi = "pi" {
        kp: f64,
        ki: f64,
        kf_pos: f64,
        kf_neg: f64,
        #[serde(default)]
        integral_window_m: f64,
    }
    validate(f) {
        gains(f, &[("kp", *kp), ("ki", *ki)])?;
        positive_gain(f, "kf_pos", *kf_pos)?;
        positive_gain(f, "kf_neg", *kf_neg)?;
        non_negative(f, "integral_window_m", *integral_window_m)
    }
    build {
        law BenchmarkPi => (
            PiLawParams { kp: *kp, ki: *ki, window_m: *integral_window_m },
            OutputSpec::Directional { kf_pos: *kf_pos, kf_neg: *kf_neg },
        )
    }
    example Self::Pi { kp: 4.0, ki: 4.0, kf_pos: 0.45, kf_neg: 0.29, integral_window_m: 0.001 };

    /// PI through the AGC (3.42).
    PiAgc = "pi_agc" {
        kp: f64,
        ki: f64,
        #[serde(default)]
        integral_window_m: f64,
        #[serde(default)]
        compensator: Compensator,
        /// Online correction of K̂_vA (issue #15); absent: off.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        adaptation: Option<AdaptationConfig>,
    }
    validate(f) {
        gains(f, &[("kp", *kp), ("ki", *ki)])?;
        non_negative(f, "integral_window_m", *integral_window_m)?;
        adaptive(f, *compensator, adaptation.as_ref())
    }
    build {
        law PiAgc => (
            PiLawParams { kp: *kp, ki: *ki, window_m: *integral_window_m },
            OutputSpec::agc(*compensator, *adaptation),
        )
    }
    example Self::PiAgc {
        kp: 4.0,
        ki: 4.0,
        integral_window_m: 0.001,
        compensator: NONE,
        adaptation: None,
    };

    /// 1SMC-e (5.4).
    Smc1E = "smc1_e" {
        alpha: f64,
        reaching_gain: f64,
        reaching_exponent: f64,
        boundary_layer_m: f64,
        #[serde(default)]
        compensator: Compensator,
    }
    validate(f) {
        gain(f, "alpha", *alpha)?;
        reaching(f, *reaching_gain, *reaching_exponent, *boundary_layer_m)
    }
    build {
        law Smc1E => (
            Reaching::new(*alpha, *reaching_gain, *reaching_exponent, *boundary_layer_m),
            OutputSpec::Agc(*compensator),
        )
    }
    example Self::Smc1E {
        alpha: 0.01,
        reaching_gain: 2.0,
        reaching_exponent: 0.9,
        boundary_layer_m: 0.009,
        compensator: NONE,
    };

    /// 1SMC-S (5.6), (5.8).
    Smc1S = "smc1_s" {
        alpha: f64,
        lambda: f64,
        reaching_gain: f64,
        reaching_exponent: f64,
        boundary_layer_m: f64,
        #[serde(default)]
        compensator: Compensator,
    }
    validate(f) {
        gains(f, &[("alpha", *alpha), ("lambda", *lambda)])?;
        reaching(f, *reaching_gain, *reaching_exponent, *boundary_layer_m)
    }
    build {
        law Smc1S => (
            (
                *lambda,
                Reaching::new(*alpha, *reaching_gain, *reaching_exponent, *boundary_layer_m),
            ),
            OutputSpec::Agc(*compensator),
        )
    }
    example Self::Smc1S {
        alpha: 0.01,
        lambda: 4.0,
        reaching_gain: 2.0,
        reaching_exponent: 0.9,
        boundary_layer_m: 0.009,
        compensator: NONE,
    };

    /// PCA (6.5), (6.7).
    Pca = "pca" {
        alpha: f64,
        lambda: f64,
        gamma: f64,
        reaching_gain: f64,
        reaching_exponent: f64,
        boundary_layer_m: f64,
        #[serde(default)]
        compensator: Compensator,
    }
    validate(f) {
        gains(f, &[("alpha", *alpha), ("lambda", *lambda)])?;
        in_left_open(f, "gamma", *gamma, 0.0, 1.0)?;
        reaching(f, *reaching_gain, *reaching_exponent, *boundary_layer_m)
    }
    build {
        law Pca => (
            (
                *lambda,
                *gamma,
                Reaching::new(*alpha, *reaching_gain, *reaching_exponent, *boundary_layer_m),
            ),
            OutputSpec::Agc(*compensator),
        )
    }
    example Self::Pca {
        alpha: 0.01,
        lambda: 4.0,
        gamma: 0.875,
        reaching_gain: 2.0,
        reaching_exponent: 0.9,
        boundary_layer_m: 0.009,
        compensator: NONE,
    };

    /// TA (6.19).
    Ta = "ta" {
        alpha1: f64,
        alpha2: f64,
        reaching_gain: f64,
        reaching_exponent: f64,
        boundary_layer_m: f64,
        #[serde(default)]
        compensator: Compensator,
    }
    validate(f) {
        gain(f, "alpha1", *alpha1)?;
        positive_gain(f, "alpha2", *alpha2)?;
        reaching(f, *reaching_gain, *reaching_exponent, *boundary_layer_m)
    }
    build {
        law Ta => (
            (
                *alpha1,
                Reaching::new(*alpha2, *reaching_gain, *reaching_exponent, *boundary_layer_m),
            ),
            OutputSpec::Agc(*compensator),
        )
    }
    example Self::Ta {
        alpha1: 0.02,
        alpha2: 0.01,
        reaching_gain: 2.0,
        reaching_exponent: 0.9,
        boundary_layer_m: 0.004,
        compensator: NONE,
    };

    /// STA (6.20) with (6.26).
    Sta = "sta" {
        c_bar: f64,
        #[serde(default)]
        compensator: Compensator,
    }
    validate(f) { positive_gain(f, "c_bar", *c_bar) }
    build { law Sta<false> => ((*c_bar, 0.0), OutputSpec::Agc(*compensator)) }
    example Self::Sta { c_bar: 0.05, compensator: NONE };

    /// STA with boundary layer.
    StaB = "sta_b" {
        c_bar: f64,
        boundary_layer_m: f64,
        #[serde(default)]
        compensator: Compensator,
    }
    validate(f) {
        positive_gain(f, "c_bar", *c_bar)?;
        positive(f, "boundary_layer_m", *boundary_layer_m)
    }
    build {
        law Sta<true> => ((*c_bar, *boundary_layer_m), OutputSpec::Agc(*compensator))
    }
    example Self::StaB { c_bar: 0.05, boundary_layer_m: 0.0005, compensator: NONE };

    /// M-P (7.6).
    Mp = "mp" {
        alpha: f64,
        gamma: f64,
        #[serde(default = "default_error_unit")]
        error_unit_m: f64,
        #[serde(default)]
        compensator: Compensator,
    }
    validate(f) {
        positive_gain(f, "alpha", *alpha)?;
        in_left_open(f, "gamma", *gamma, 0.0, 1.0)?;
        positive(f, "error_unit_m", *error_unit_m)
    }
    build { law Mp => ((*alpha, *gamma, *error_unit_m), OutputSpec::Agc(*compensator)) }
    example Self::Mp { alpha: 4.0, gamma: 0.7, error_unit_m: 0.001, compensator: NONE };

    /// M-TA (7.10), (7.18).
    Mta = "mta" {
        alpha1: f64,
        alpha2: f64,
        delta: f64,
        #[serde(default = "default_error_unit")]
        error_unit_m: f64,
        #[serde(default)]
        compensator: Compensator,
    }
    validate(f) {
        gain(f, "alpha1", *alpha1)?;
        positive_gain(f, "alpha2", *alpha2)?;
        homogeneity(f, *delta)?;
        positive(f, "error_unit_m", *error_unit_m)
    }
    build {
        law Mta => (
            MtaParams::from_delta(*alpha1, *alpha2, *delta, *error_unit_m),
            OutputSpec::Agc(*compensator),
        )
    }
    example Self::Mta {
        alpha1: 4.0,
        alpha2: 4.0,
        delta: 8.0,
        error_unit_m: 0.001,
        compensator: NONE,
    };

    /// M-STA final form (9.1)–(9.3).
    Msta = "msta" {
        gamma_bar: f64,
        delta: f64,
        #[serde(default)]
        integral_window_m: f64,
        #[serde(default = "default_error_unit")]
        error_unit_m: f64,
        #[serde(default)]
        compensator: Compensator,
        /// Online correction of K̂_vA (issue #15); absent: off.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        adaptation: Option<AdaptationConfig>,
    }
    validate(f) {
        positive_gain(f, "gamma_bar", *gamma_bar)?;
        homogeneity(f, *delta)?;
        non_negative(f, "integral_window_m", *integral_window_m)?;
        positive(f, "error_unit_m", *error_unit_m)?;
        adaptive(f, *compensator, adaptation.as_ref())
    }
    build {
        law Msta => (
            MstaLawParams::from_gamma_bar(*gamma_bar, *delta, *integral_window_m, *error_unit_m),
            OutputSpec::agc(*compensator, *adaptation),
        )
    }
    example Self::Msta {
        gamma_bar: 4.0,
        delta: 8.0,
        integral_window_m: 0.0002,
        error_unit_m: 0.001,
        compensator: NONE,
        adaptation: None,
    };

    /// 3TA (8.46), (8.56).
    Ta3 = "ta3" {
        alpha: f64,
        lambda: f64,
        reaching_gain: f64,
        reaching_exponent: f64,
        boundary_layer_m: f64,
        filter_time_constant_s: f64,
        #[serde(default)]
        compensator: Compensator,
    }
    validate(f) {
        gains(f, &[("alpha", *alpha), ("lambda", *lambda)])?;
        reaching(f, *reaching_gain, *reaching_exponent, *boundary_layer_m)?;
        positive(f, "filter_time_constant_s", *filter_time_constant_s)
    }
    build {
        law Ta3 => (
            Ta3Params {
                lambda: *lambda,
                reach: Reaching::new(*alpha, *reaching_gain, *reaching_exponent, *boundary_layer_m),
                tau_f_s: *filter_time_constant_s,
            },
            OutputSpec::Agc(*compensator),
        )
    }
    example Self::Ta3 {
        alpha: 0.05,
        lambda: 0.5,
        reaching_gain: 0.0,
        reaching_exponent: 0.5,
        boundary_layer_m: 0.004,
        filter_time_constant_s: 0.05,
        compensator: NONE,
    };
}

impl ControllerConfig {
    /// Validate and build the controller for a drive.
    pub fn build(&self, drive: &DriveModel) -> Result<Box<dyn Controller>, ScenarioError> {
        self.validate("controller")?;
        drive.validate("drive")?;
        Ok(self.build_kind(drive))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The registry's contract: every registered kind has an example of
    /// that kind (an entry whose example names another variant fails here),
    /// the examples validate and build, and their scenario JSON carries the
    /// registered `kind` and reads back to the same value.
    #[test]
    fn every_registered_kind_has_a_valid_example_of_its_own_kind() {
        let examples = ControllerConfig::examples();
        let kinds: Vec<&str> = examples.iter().map(ControllerConfig::kind).collect();
        assert_eq!(
            kinds,
            ControllerConfig::KINDS,
            "one example per kind, in order"
        );
        let drive = DriveModel::from_plant(&crate::presets::axis2());
        for c in &examples {
            c.build(&drive)
                .unwrap_or_else(|e| panic!("{}: {e}", c.kind()));
            let json = serde_json::to_value(c).unwrap();
            assert_eq!(json["kind"], c.kind());
            let back: ControllerConfig = serde_json::from_value(json).unwrap();
            assert_eq!(&back, c);
        }
    }

    /// Retune recognises its own kind only: every built controller accepts
    /// its own configuration and refuses every other kind's.
    #[test]
    fn a_controller_retunes_to_its_own_kind_only() {
        let drive = DriveModel::from_plant(&crate::presets::axis2());
        let examples = ControllerConfig::examples();
        for c in &examples {
            let mut built = c.build(&drive).unwrap();
            for other in &examples {
                let same = other.kind() == c.kind();
                assert_eq!(
                    built.retune(other).unwrap(),
                    same,
                    "{} ← {}",
                    c.kind(),
                    other.kind()
                );
            }
        }
    }
}
