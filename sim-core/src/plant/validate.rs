//! Range checks of physical parameters with messages that name the JSON
//! path and the allowed range (SPEC §7), used by the scenario parser and by
//! [`PlantParams::validate`] for parameters built in code (presets, catalogue).

use crate::error::ScenarioError;
use crate::params::{LoadParams, PlantParams, SupplyParams, ValveOrder};

/// `value` must be finite and in [lo, hi].
pub fn in_range(field: &str, value: f64, lo: f64, hi: f64) -> Result<(), ScenarioError> {
    if value.is_finite() && value >= lo && value <= hi {
        Ok(())
    } else {
        Err(ScenarioError::new(
            field,
            range_message(field, value, "[", lo, hi),
        ))
    }
}

/// `value` must be finite and in (lo, hi].
pub fn in_left_open(field: &str, value: f64, lo: f64, hi: f64) -> Result<(), ScenarioError> {
    if value.is_finite() && value > lo && value <= hi {
        Ok(())
    } else {
        Err(ScenarioError::new(
            field,
            range_message(field, value, "(", lo, hi),
        ))
    }
}

/// "must be in [0, 0.4] m, got 0.9 m (form: 0 … 400 mm, got 900 mm)": the
/// SI range of the JSON field and, when the field's unit suffix has one, the
/// same in the unit the wizard's form shows (issue #11), without float noise.
fn range_message(field: &str, value: f64, open: &str, lo: f64, hi: f64) -> String {
    let name = field.rsplit('.').next().unwrap_or(field);
    let got = if value.is_finite() {
        number(value)
    } else {
        value.to_string()
    };
    let Some(u) = display_unit(name) else {
        return format!(
            "must be a number in {open}{}, {}], got {got}",
            number(lo),
            number(hi)
        );
    };
    let mut m = format!(
        "must be a number in {open}{}, {}] {si}, got {got} {si}",
        number(lo),
        number(hi),
        si = u.si
    );
    if u.factor != 1.0 {
        let shown = |v: f64| number(v * u.factor);
        let got_shown = if value.is_finite() {
            shown(value)
        } else {
            got.clone()
        };
        m.push_str(&format!(
            " (in the form: {} … {} {}, got {got_shown} {})",
            shown(lo),
            shown(hi),
            u.shown,
            u.shown
        ));
    }
    m
}

/// SI unit of a field (from its name's suffix) and the unit the form shows.
struct DisplayUnit {
    si: &'static str,
    shown: &'static str,
    factor: f64,
}

fn display_unit(name: &str) -> Option<DisplayUnit> {
    let u = |si, shown, factor| Some(DisplayUnit { si, shown, factor });
    // Longest suffixes first: "_m3_s_pa" before "_pa", "_m_s" before "_s".
    const TABLE: [(&str, &str, &str, f64); 14] = [
        ("_m3_s_pa", "m³/(s·Pa)", "m³/(s·Pa)", 1.0),
        ("_m3_s", "m³/s", "l/min", 60_000.0),
        ("_m3_rad", "m³/rad", "cm³/rad", 1e6),
        ("_m_s", "m/s", "mm/s", 1e3),
        ("_m2", "m²", "cm²", 1e4),
        ("_m3", "m³", "l", 1e3),
        ("_pa", "Pa", "bar", 1e-5),
        ("_rad_s", "rad/s", "rad/s", 1.0),
        ("_kg_m2", "kg·m²", "kg·m²", 1.0),
        ("_rad", "rad", "°", 180.0 / std::f64::consts::PI),
        ("_deg", "°", "°", 1.0),
        ("_kg", "kg", "kg", 1.0),
        ("_n", "N", "N", 1.0),
        ("_m", "m", "mm", 1e3),
    ];
    if name.ends_with("_s")
        && !name.ends_with("_m_s")
        && !name.ends_with("_m3_s")
        && !name.ends_with("_rad_s")
    {
        return u("s", "s", 1.0);
    }
    TABLE
        .iter()
        .find(|(suffix, ..)| name.ends_with(suffix))
        .and_then(|(_, si, shown, f)| u(si, shown, *f))
}

/// A number with at most 6 significant digits and no exponent noise
/// (0.4, 1e-05 → 0.00001, 100000000 → 1e8 only beyond 1e7).
pub fn number(v: f64) -> String {
    if v == 0.0 {
        return "0".into();
    }
    let a = v.abs();
    if !(1e-6..1e8).contains(&a) {
        let s = format!("{v:e}");
        return s;
    }
    let digits = (6 - 1 - a.log10().floor() as i32).max(0) as usize;
    let s = format!("{v:.digits$}");
    let s = if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    };
    if s == "-0" { "0".into() } else { s }
}

fn join(prefix: &str, name: &str) -> String {
    format!("{prefix}.{name}")
}

impl PlantParams {
    /// Check every parameter; errors name `axis.<section>.<field>`.
    pub fn validate(&self) -> Result<(), ScenarioError> {
        self.validate_valve()?;
        self.validate_cylinder()?;
        self.validate_load()?;
        let f = &self.friction;
        let p = "axis.friction";
        in_range(&join(p, "viscous_ns_m"), f.viscous_ns_m, 0.0, 1e8)?;
        in_range(&join(p, "coulomb_n"), f.coulomb_n, 0.0, 1e8)?;
        in_range(&join(p, "stribeck_n"), f.stribeck_n, 0.0, 1e8)?;
        in_left_open(
            &join(p, "stribeck_velocity_m_s"),
            f.stribeck_velocity_m_s,
            0.0,
            10.0,
        )?;
        in_left_open(&join(p, "tanh_gain_s_m"), f.tanh_gain_s_m, 0.0, 1e6)?;
        let fl = &self.fluid;
        in_range("axis.fluid.beta_fluid_pa", fl.beta_fluid_pa, 1e7, 1e11)?;
        in_range("axis.fluid.air_fraction", fl.air_fraction, 0.0, 0.5)?;
        if let Some(b) = fl.constant_bulk_modulus_pa {
            in_range("axis.fluid.bulk_modulus_pa", b, 1e6, 1e11)?;
        }
        let l = &self.leakage;
        in_range(
            "axis.leakage.cross_port_m3_s_pa",
            l.cross_port_m3_s_pa,
            0.0,
            1e-6,
        )?;
        in_range(
            "axis.leakage.external_a_m3_s_pa",
            l.external_a_m3_s_pa,
            0.0,
            1e-6,
        )?;
        in_range(
            "axis.leakage.external_b_m3_s_pa",
            l.external_b_m3_s_pa,
            0.0,
            1e-6,
        )?;
        self.validate_supply()?;
        let s = &self.sensors;
        in_range(
            "axis.sensors.position_resolution_m",
            s.position_resolution_m,
            0.0,
            0.01,
        )?;
        in_range(
            "axis.sensors.position_noise_m",
            s.position_noise_m,
            0.0,
            0.01,
        )?;
        in_range(
            "axis.sensors.pressure_noise_pa",
            s.pressure_noise_pa,
            0.0,
            1e7,
        )?;
        in_range("axis.sensors.spool_noise", s.spool_noise, 0.0, 0.1)
    }

    fn validate_valve(&self) -> Result<(), ScenarioError> {
        let v = &self.valve;
        in_left_open("axis.valve.k_va", v.k_va, 0.0, 1e-2)?;
        in_range("axis.valve.sigma", v.sigma, 0.05, 20.0)?;
        v.flow_curve.validate("axis.valve.flow_curve")?;
        let d = &v.dynamics;
        let p = "axis.valve.dynamics";
        in_left_open(&join(p, "omega1_rad_s"), d.omega1_rad_s, 0.0, 1e5)?;
        if d.order == ValveOrder::ThirdOrder {
            in_left_open(&join(p, "omega2_rad_s"), d.omega2_rad_s, 0.0, 1e5)?;
        }
        in_left_open(&join(p, "zeta"), d.zeta, 0.0, 10.0)?;
        in_left_open(&join(p, "slew_per_s"), d.slew_per_s, 0.0, 1e4)?;
        in_range(&join(p, "delay_s"), d.delay_s, 0.0, 1.0)
    }

    fn validate_cylinder(&self) -> Result<(), ScenarioError> {
        let c = &self.cylinder;
        let p = "axis.cylinder";
        in_range(&join(p, "area_a_m2"), c.area_a_m2, 1e-6, 10.0)?;
        in_range(&join(p, "area_b_m2"), c.area_b_m2, 1e-6, c.area_a_m2)?;
        in_range(&join(p, "stroke_m"), c.stroke_m, 1e-3, 20.0)?;
        in_range(&join(p, "dead_volume_a_m3"), c.dead_volume_a_m3, 1e-8, 10.0)?;
        in_range(&join(p, "dead_volume_b_m3"), c.dead_volume_b_m3, 1e-8, 10.0)
    }

    fn validate_load(&self) -> Result<(), ScenarioError> {
        match &self.load {
            LoadParams::Mass {
                mass_kg,
                gravity_force_n,
            } => {
                in_range("axis.load.mass_kg", *mass_kg, 1e-3, 1e8)?;
                in_range("axis.load.gravity_force_n", *gravity_force_n, -1e9, 1e9)
            }
            LoadParams::Boom(b) => {
                let p = "axis.load";
                in_range(&join(p, "l_oc_m"), b.l_oc_m, 1e-3, 100.0)?;
                in_range(&join(p, "l_od_m"), b.l_od_m, 1e-3, 100.0)?;
                in_range(&join(p, "l_cd_min_m"), b.l_cd_min_m, 1e-3, 100.0)?;
                in_range(&join(p, "inertia_kg_m2"), b.inertia_kg_m2, 1e-6, 1e9)?;
                in_range(&join(p, "mass_kg"), b.mass_kg, 0.0, 1e8)?;
                in_range(&join(p, "cog_radius_m"), b.cog_radius_m, 0.0, 100.0)?;
                in_range(
                    &join(p, "angle_offset_rad"),
                    b.angle_offset_rad,
                    -10.0,
                    10.0,
                )?;
                in_range(
                    &join(p, "gravity_phase_rad"),
                    b.gravity_phase_rad,
                    -10.0,
                    10.0,
                )?;
                self.validate_boom_triangle()
            }
        }
    }

    /// The triangle C–O1–D must exist over the whole stroke with a torque
    /// arm of at least 2 % of L_OD (ψ between about 1° and 179°).
    fn validate_boom_triangle(&self) -> Result<(), ScenarioError> {
        let LoadParams::Boom(b) = &self.load else {
            return Ok(());
        };
        let (lo, hi) = (b.l_cd_min_m, b.l_cd_min_m + self.cylinder.stroke_m);
        let min_len = (b.l_oc_m - b.l_od_m).abs();
        let max_len = b.l_oc_m + b.l_od_m;
        if lo <= min_len || hi >= max_len {
            return Err(ScenarioError::new(
                "axis.load.l_cd_min_m",
                format!(
                    "cylinder length {lo:.4} … {hi:.4} m over the stroke must stay inside \
                     (|l_oc − l_od|, l_oc + l_od) = ({min_len:.4}, {max_len:.4}) m"
                ),
            ));
        }
        let n = 64;
        for i in 0..=n {
            let x = self.cylinder.stroke_m * i as f64 / n as f64;
            let d = super::load::boom_point(b, x).d_tau_m;
            if d < 0.02 * b.l_od_m {
                return Err(ScenarioError::new(
                    "axis.load.l_cd_min_m",
                    format!(
                        "torque arm {d:.4} m at x = {x:.4} m is below 2 % of l_od_m (near a dead point)"
                    ),
                ));
            }
        }
        Ok(())
    }

    fn validate_supply(&self) -> Result<(), ScenarioError> {
        let p_t = self.supply.tank_pressure_pa();
        match &self.supply {
            SupplyParams::Constant { pressure_pa, .. } => {
                in_range("axis.supply.pressure_pa", *pressure_pa, 1e5, 1e8)?;
                in_range("axis.supply.tank_pressure_pa", p_t, 0.0, 0.5 * pressure_pa)
            }
            SupplyParams::Pump { pump, .. } => {
                let p = "axis.supply";
                in_range(&join(p, "set_pressure_pa"), pump.set_pressure_pa, 1e5, 1e8)?;
                in_range(
                    &join(p, "tank_pressure_pa"),
                    p_t,
                    0.0,
                    0.5 * pump.set_pressure_pa,
                )?;
                in_left_open(
                    &join(p, "displacement_m3_rad"),
                    pump.displacement_m3_rad,
                    0.0,
                    1e-2,
                )?;
                in_left_open(
                    &join(p, "shaft_speed_rad_s"),
                    pump.shaft_speed_rad_s,
                    0.0,
                    1e4,
                )?;
                in_range(&join(p, "volume_m3"), pump.volume_m3, 1e-6, 10.0)?;
                in_range(&join(p, "leakage_m3_s_pa"), pump.leakage_m3_s_pa, 0.0, 1e-6)?;
                in_left_open(
                    &join(p, "swivel_omega_rad_s"),
                    pump.swivel_omega_rad_s,
                    0.0,
                    1e4,
                )?;
                in_left_open(&join(p, "swivel_zeta"), pump.swivel_zeta, 0.0, 100.0)?;
                in_left_open(
                    &join(p, "regulator_gain_1_pa"),
                    pump.regulator_gain_1_pa,
                    0.0,
                    1e-2,
                )
            }
        }
    }
}

#[cfg(test)]
mod message_tests {
    use super::*;

    /// Issue #11: the stroke message read "must be a number in [0e0, 4e-1], got 0.9".
    #[test]
    fn range_messages_use_plain_numbers_and_the_form_units() {
        let e = in_range("reference.segments[1].to_m", 0.9, 0.0, 0.4).unwrap_err();
        assert_eq!(
            e.message,
            "must be a number in [0, 0.4] m, got 0.9 m (in the form: 0 … 400 mm, got 900 mm)"
        );
        let e = in_range("axis.supply.pressure_pa", 5e8, 1e5, 1e8).unwrap_err();
        assert!(
            e.message
                .contains("(in the form: 1 … 1000 bar, got 5000 bar)"),
            "{}",
            e.message
        );
        let e = in_left_open("sim.control_period_s", 0.0, 0.0, 0.1).unwrap_err();
        assert_eq!(e.message, "must be a number in (0, 0.1] s, got 0 s");
        assert_eq!(number(0.1 + 0.2), "0.3");
        assert_eq!(number(1e-5), "0.00001");
    }
}
