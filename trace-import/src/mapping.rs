//! The user's column mapping: which file column carries which signal, in
//! which unit, and the time base (a time column or a fixed sample rate).
//! One text grammar shared by the CLI's `--map` and the REST query:
//! `t=Time:ms,x=Pos:mm,xr=Ref:mm,u=Cmd:%,pa=pA:bar` (or `rate=1000` instead
//! of `t=`). A column is named by its header text or by `#N` (1-based).

use serde::{Deserialize, Serialize};

use crate::ImportError;

/// A unit of a mapped column; conversion to SI / normalised is `to_si`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Unit {
    // time
    S,
    Ms,
    Us,
    // length
    M,
    Mm,
    Um,
    // pressure
    Pa,
    Kpa,
    Bar,
    Mpa,
    // command / spool: %, normalised, ±10 V, ±10 mA, 4–20 mA (12 mA = null)
    Percent,
    Normalised,
    Volt,
    Milliamp,
    Milliamp4To20,
}

/// What a unit measures (so `x=Pos:bar` is rejected).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Quantity {
    Time,
    Length,
    Pressure,
    Command,
}

impl Unit {
    /// Parse the unit text of the grammar (case-insensitive).
    pub fn parse(text: &str) -> Option<Self> {
        Some(match text.trim().to_ascii_lowercase().as_str() {
            "s" => Self::S,
            "ms" => Self::Ms,
            "us" | "µs" => Self::Us,
            "m" => Self::M,
            "mm" => Self::Mm,
            "um" | "µm" => Self::Um,
            "pa" => Self::Pa,
            "kpa" => Self::Kpa,
            "bar" => Self::Bar,
            "mpa" => Self::Mpa,
            "%" | "percent" => Self::Percent,
            "1" | "norm" | "normalised" | "normalized" => Self::Normalised,
            "v" => Self::Volt,
            "ma" => Self::Milliamp,
            "ma420" | "4-20ma" | "4..20ma" => Self::Milliamp4To20,
            _ => return None,
        })
    }

    pub fn quantity(self) -> Quantity {
        match self {
            Self::S | Self::Ms | Self::Us => Quantity::Time,
            Self::M | Self::Mm | Self::Um => Quantity::Length,
            Self::Pa | Self::Kpa | Self::Bar | Self::Mpa => Quantity::Pressure,
            _ => Quantity::Command,
        }
    }

    /// Convert a value in this unit to SI (s, m, Pa) or to the normalised
    /// command of SPEC §2 (±10 V and ±10 mA are the usual proportional-valve
    /// input ranges; 4–20 mA maps 12 mA to the null).
    pub fn to_si(self, v: f64) -> f64 {
        match self {
            Self::S | Self::M | Self::Pa | Self::Normalised => v,
            Self::Ms | Self::Mm | Self::Kpa => v * 1e-3,
            Self::Us | Self::Um => v * 1e-6,
            Self::Bar => v * 1e5,
            Self::Mpa => v * 1e6,
            Self::Percent => v * 1e-2,
            Self::Volt | Self::Milliamp => v / 10.0,
            Self::Milliamp4To20 => (v - 12.0) / 8.0,
        }
    }
}

/// Where a signal comes from in the file.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct ColumnSpec {
    /// Header text, or `#N` for the N-th column (1-based).
    pub column: String,
    pub unit: Unit,
}

/// The signals a mapping can fill, with their short names in the grammar.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Role {
    Time,
    Position,
    Reference,
    Command,
    Spool,
    PressureA,
    PressureB,
    PressureS,
}

impl Role {
    pub const ALL: [Role; 8] = [
        Role::Time,
        Role::Position,
        Role::Reference,
        Role::Command,
        Role::Spool,
        Role::PressureA,
        Role::PressureB,
        Role::PressureS,
    ];

    pub fn key(self) -> &'static str {
        match self {
            Self::Time => "t",
            Self::Position => "x",
            Self::Reference => "xr",
            Self::Command => "u",
            Self::Spool => "xv",
            Self::PressureA => "pa",
            Self::PressureB => "pb",
            Self::PressureS => "ps",
        }
    }

    fn from_key(key: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|r| r.key() == key)
    }

    pub fn quantity(self) -> Quantity {
        match self {
            Self::Time => Quantity::Time,
            Self::Position | Self::Reference => Quantity::Length,
            Self::Command | Self::Spool => Quantity::Command,
            _ => Quantity::Pressure,
        }
    }
}

/// The complete mapping of one import.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ColumnMap {
    /// Time column; exactly one of `time` and `rate_hz` is set.
    pub time: Option<ColumnSpec>,
    /// Fixed sample rate, Hz (files without a time column).
    pub rate_hz: Option<f64>,
    pub position: Option<ColumnSpec>,
    pub reference: Option<ColumnSpec>,
    pub command: Option<ColumnSpec>,
    pub spool: Option<ColumnSpec>,
    pub pressure_a: Option<ColumnSpec>,
    pub pressure_b: Option<ColumnSpec>,
    pub pressure_s: Option<ColumnSpec>,
}

/// Upper bound of a fixed sample rate, Hz (a 1 MHz scope).
const MAX_RATE_HZ: f64 = 1.0e6;

impl ColumnMap {
    /// Parse the `role=column:unit,…` grammar.
    pub fn parse(text: &str) -> Result<Self, ImportError> {
        let mut map = ColumnMap::default();
        for item in text.split(',').map(str::trim).filter(|s| !s.is_empty()) {
            let (key, value) = item
                .split_once('=')
                .ok_or_else(|| bad_map(format!("'{item}' is not role=column:unit")))?;
            if key.trim() == "rate" {
                map.rate_hz = Some(
                    value
                        .trim()
                        .parse()
                        .map_err(|_| bad_map(format!("rate '{value}' is not a number of Hz")))?,
                );
                continue;
            }
            let role = Role::from_key(key.trim()).ok_or_else(|| {
                bad_map(format!(
                    "unknown role '{key}' (allowed: rate, t, x, xr, u, xv, pa, pb, ps)"
                ))
            })?;
            let (column, unit) = value
                .rsplit_once(':')
                .ok_or_else(|| bad_map(format!("'{item}' lacks ':unit'")))?;
            let unit = Unit::parse(unit)
                .ok_or_else(|| bad_map(format!("unknown unit '{unit}' for role {key}")))?;
            *map.slot(role) = Some(ColumnSpec {
                column: column.trim().to_string(),
                unit,
            });
        }
        map.validate()?;
        Ok(map)
    }

    /// The spec of `role`, if mapped.
    pub fn get(&self, role: Role) -> Option<&ColumnSpec> {
        match role {
            Role::Time => self.time.as_ref(),
            Role::Position => self.position.as_ref(),
            Role::Reference => self.reference.as_ref(),
            Role::Command => self.command.as_ref(),
            Role::Spool => self.spool.as_ref(),
            Role::PressureA => self.pressure_a.as_ref(),
            Role::PressureB => self.pressure_b.as_ref(),
            Role::PressureS => self.pressure_s.as_ref(),
        }
    }

    fn slot(&mut self, role: Role) -> &mut Option<ColumnSpec> {
        match role {
            Role::Time => &mut self.time,
            Role::Position => &mut self.position,
            Role::Reference => &mut self.reference,
            Role::Command => &mut self.command,
            Role::Spool => &mut self.spool,
            Role::PressureA => &mut self.pressure_a,
            Role::PressureB => &mut self.pressure_b,
            Role::PressureS => &mut self.pressure_s,
        }
    }

    /// Position is required; exactly one time base; units fit their roles.
    pub fn validate(&self) -> Result<(), ImportError> {
        if self.position.is_none() {
            return Err(bad_map("the position column (x=…) is required".into()));
        }
        match (&self.time, self.rate_hz) {
            (Some(_), Some(_)) => {
                return Err(bad_map(
                    "give either a time column (t=…) or rate=…, not both".into(),
                ));
            }
            (None, None) => {
                return Err(bad_map(
                    "a time column (t=…) or a sample rate (rate=…) is required".into(),
                ));
            }
            (None, Some(r)) if !(r.is_finite() && r > 0.0 && r <= MAX_RATE_HZ) => {
                return Err(bad_map(format!(
                    "rate must be in (0, {MAX_RATE_HZ}] Hz, got {r}"
                )));
            }
            _ => {}
        }
        for role in Role::ALL {
            if let Some(spec) = self.get(role) {
                if spec.unit.quantity() != role.quantity() {
                    return Err(bad_map(format!(
                        "unit {:?} does not fit role {} ({:?} expected)",
                        spec.unit,
                        role.key(),
                        role.quantity()
                    )));
                }
                if spec.column.is_empty() || spec.column.len() > 200 {
                    return Err(bad_map(format!(
                        "role {}: column name must be 1–200 characters",
                        role.key()
                    )));
                }
            }
        }
        Ok(())
    }
}

fn bad_map(message: String) -> ImportError {
    ImportError::Mapping(message)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_the_plc_like_mapping() {
        let m = ColumnMap::parse("t=Time:ms, x=Pos:mm, u=Cmd:%, pa=#4:bar").unwrap();
        assert_eq!(m.time.as_ref().unwrap().unit, Unit::Ms);
        assert_eq!(m.pressure_a.as_ref().unwrap().column, "#4");
        assert!((Unit::Bar.to_si(2.5) - 2.5e5).abs() < 1e-9);
        assert!((Unit::Milliamp4To20.to_si(20.0) - 1.0).abs() < 1e-12);
    }

    #[test]
    fn rejects_mismatched_units_and_missing_roles() {
        let e = ColumnMap::parse("t=T:s,x=Pos:bar").unwrap_err().to_string();
        assert!(e.contains("does not fit role x"), "{e}");
        let e = ColumnMap::parse("t=T:s").unwrap_err().to_string();
        assert!(e.contains("position"), "{e}");
        let e = ColumnMap::parse("x=P:mm").unwrap_err().to_string();
        assert!(e.contains("time column"), "{e}");
        let e = ColumnMap::parse("x=P:mm,rate=-5").unwrap_err().to_string();
        assert!(e.contains("rate must be"), "{e}");
        let e = ColumnMap::parse("x=P:furlong,rate=5")
            .unwrap_err()
            .to_string();
        assert!(e.contains("unknown unit"), "{e}");
    }
}
