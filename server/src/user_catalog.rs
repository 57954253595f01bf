//! The user catalogue (issue #11): valves an engineer enters from a data
//! sheet, stored as full catalogue entries (every fact sourced `user`) in
//! `<data dir>/user-valves.json`, listed beside the built-in entries with
//! `user_defined: true`, and resolvable by `axis.valve.catalog_id` in the
//! wizard, the REST API and the CLI (`--data-dir`).

use std::path::{Path, PathBuf};
use std::sync::{Arc, RwLock};

use serde_json::Value;
use sim_core::ValveResolver;
use sim_core::params::ValveParams;
use valve_catalog::model::ValveEntry;
use valve_catalog::{Catalog, CatalogError, import};

/// File name of the user catalogue inside the data directory.
pub const FILE: &str = "user-valves.json";

/// At most this many user valves (bounded storage, SPEC security).
pub const MAX_USER_VALVES: usize = 1000;

/// The built-in catalogue plus the user's entries, persisted on change.
pub struct UserCatalog {
    path: Option<PathBuf>,
    state: RwLock<Snapshot>,
}

/// The user entries and the merged catalogue built from them.
#[derive(Clone)]
struct Snapshot {
    entries: Vec<ValveEntry>,
    merged: Arc<Catalog>,
}

impl UserCatalog {
    /// Load `<dir>/user-valves.json` (absent: empty).
    pub fn open(dir: &Path) -> Result<Self, CatalogError> {
        let path = dir.join(FILE);
        let entries = match std::fs::read_to_string(&path) {
            Ok(text) => import::parse_json(&text, Catalog::builtin())
                .map_err(|e| e.within(&path.display().to_string()))?,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => Vec::new(),
            Err(e) => return Err(CatalogError::new(path.display().to_string(), e.to_string())),
        };
        let merged = Catalog::builtin().with_user_entries(entries.clone())?;
        Ok(Self {
            path: Some(path),
            state: RwLock::new(Snapshot {
                entries,
                merged: Arc::new(merged),
            }),
        })
    }

    /// The built-in catalogue only, nothing persisted (tests, no data dir).
    pub fn builtin_only() -> Self {
        Self {
            path: None,
            state: RwLock::new(Snapshot {
                entries: Vec::new(),
                merged: Arc::new(Catalog::builtin().clone()),
            }),
        }
    }

    /// The merged catalogue (cheap: an `Arc`).
    pub fn catalog(&self) -> Arc<Catalog> {
        // A poisoned lock only means a writer panicked before swapping.
        self.state
            .read()
            .unwrap_or_else(|p| p.into_inner())
            .merged
            .clone()
    }

    /// The user's entries as stored (the export).
    pub fn entries(&self) -> Vec<ValveEntry> {
        self.state
            .read()
            .unwrap_or_else(|p| p.into_inner())
            .entries
            .clone()
    }

    /// Add entries parsed from JSON or CSV text; all or nothing. Returns the new ids.
    pub fn import(&self, text: &str, csv: bool) -> Result<Vec<String>, CatalogError> {
        let base = self.catalog();
        let new = if csv {
            import::parse_csv(text, &base)?
        } else {
            import::parse_json(text, &base)?
        };
        let ids = new.iter().map(|e| e.id.clone()).collect();
        self.change(|entries| {
            entries.extend(new);
            Ok(())
        })?;
        Ok(ids)
    }

    /// Remove one user entry; `false` if there is none with this id.
    pub fn remove(&self, id: &str) -> Result<bool, CatalogError> {
        let mut found = false;
        self.change(|entries| {
            let before = entries.len();
            entries.retain(|e| e.id != id);
            found = entries.len() != before;
            Ok(())
        })?;
        Ok(found)
    }

    /// Apply an edit to the entry list, rebuild, persist, then swap in.
    fn change(
        &self,
        edit: impl FnOnce(&mut Vec<ValveEntry>) -> Result<(), CatalogError>,
    ) -> Result<(), CatalogError> {
        let mut guard = self.state.write().unwrap_or_else(|p| p.into_inner());
        let mut entries = guard.entries.clone();
        edit(&mut entries)?;
        if entries.len() > MAX_USER_VALVES {
            return Err(CatalogError::new(
                "",
                format!("the user catalogue holds at most {MAX_USER_VALVES} valves"),
            ));
        }
        let merged = Catalog::builtin().with_user_entries(entries.clone())?;
        self.persist(&entries)?;
        *guard = Snapshot {
            entries,
            merged: Arc::new(merged),
        };
        Ok(())
    }

    /// Write to a temporary file and rename, so a crash leaves the old file.
    fn persist(&self, entries: &[ValveEntry]) -> Result<(), CatalogError> {
        let Some(path) = &self.path else {
            return Ok(());
        };
        let io = |e: std::io::Error| CatalogError::new(path.display().to_string(), e.to_string());
        let text = serde_json::to_string_pretty(entries)
            .map_err(|e| CatalogError::new("", e.to_string()))?;
        if let Some(dir) = path.parent() {
            std::fs::create_dir_all(dir).map_err(io)?;
        }
        let tmp = path.with_extension("json.tmp");
        std::fs::write(&tmp, text).map_err(io)?;
        std::fs::rename(&tmp, path).map_err(io)
    }

    /// Whether an id belongs to a user entry.
    pub fn is_user(&self, id: &str) -> bool {
        self.catalog().get(id).is_some_and(|v| v.user_defined)
    }

    /// The entries as a JSON array (export, re-importable).
    pub fn export_json(&self) -> Value {
        serde_json::to_value(self.entries()).unwrap_or(Value::Null)
    }
}

impl ValveResolver for UserCatalog {
    fn resolve_valve(&self, catalog_id: &str) -> Option<ValveParams> {
        self.catalog().resolve_valve(catalog_id)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const PRESS_VALVE: &str = r#"{"id": "user-press-ng10", "manufacturer": "Example",
        "type_code": "PV10-60", "class": "pilot_proportional", "rated_flow_l_min": 60,
        "rated_dp_bar": 10, "rated_dp_basis": "total_valve", "sigma": 1.0,
        "overlap_percent": 0, "phase_90_hz": 40, "slew_per_s": 20, "delay_s": 0.01,
        "max_pressure_bar": 315}"#;

    /// Issue #11: a user valve survives a restart and resolves by its id.
    #[test]
    fn user_valves_persist_and_resolve() {
        let dir = std::env::temp_dir().join(format!("ht-usercat-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let _ = std::fs::remove_file(dir.join(FILE));
        let cat = UserCatalog::open(&dir).unwrap();
        assert_eq!(
            cat.import(PRESS_VALVE, false).unwrap(),
            vec!["user-press-ng10"]
        );
        let dup = cat.import(PRESS_VALVE, false).unwrap_err();
        assert!(
            dup.to_string().contains("already in the catalogue"),
            "{dup}"
        );
        let again = UserCatalog::open(&dir).unwrap();
        let p = again
            .resolve_valve("user-press-ng10")
            .expect("resolves after reopen");
        let rated = p.k_va * 5e5_f64.sqrt() * 60_000.0;
        assert!(
            (rated - 60.0).abs() < 1e-6,
            "60 l/min at 5 bar per edge, got {rated}"
        );
        assert!(again.is_user("user-press-ng10"));
        assert!(again.resolve_valve("rexroth-4wrte-10-v1-100l").is_some());
        assert!(again.remove("user-press-ng10").unwrap());
        assert!(
            UserCatalog::open(&dir)
                .unwrap()
                .resolve_valve("user-press-ng10")
                .is_none()
        );
        let _ = std::fs::remove_dir_all(&dir);
    }
}
