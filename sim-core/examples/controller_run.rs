//! Runs one controller on one preset and prints the key metrics, for
//! exploring tunings by hand:
//!
//!     cargo run -p sim-core --release --example controller_run -- axis3_tc3 '{"kind":"mp","alpha":16.5,"gamma":0.8}'
//!
//! Further arguments `/json/pointer=VALUE` override document fields, e.g.
//! `/axis/friction/stribeck_n=2000`.

use sim_core::scenario::{NoCatalog, Scenario};
use sim_core::sim::{RunOptions, run};

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let (Some(name), Some(controller)) = (args.get(1), args.get(2)) else {
        eprintln!("usage: controller_run PRESET CONTROLLER_JSON");
        std::process::exit(2);
    };
    let Some(mut doc) = sim_core::presets::scenario_document(name) else {
        eprintln!(
            "unknown preset {name}; known: {:?}",
            sim_core::presets::names()
        );
        std::process::exit(2);
    };
    doc["controller"] = match serde_json::from_str(controller) {
        Ok(v) => v,
        Err(e) => {
            eprintln!("controller JSON: {e}");
            std::process::exit(2);
        }
    };
    for patch in &args[3..] {
        let Some((pointer, value)) = patch.split_once('=') else {
            eprintln!("override {patch}: expected /pointer=VALUE");
            std::process::exit(2);
        };
        let parsed: serde_json::Value = match serde_json::from_str(value) {
            Ok(v) => v,
            Err(e) => {
                eprintln!("override {patch}: {e}");
                std::process::exit(2);
            }
        };
        // An existing field is replaced; a missing last key of an existing
        // object is added (e.g. /sim/integrator="rk4", not in the presets).
        let (parent, key) = pointer.rsplit_once('/').unwrap_or(("", pointer));
        if let Some(slot) = doc.pointer_mut(pointer) {
            *slot = parsed;
        } else if let Some(obj) = doc.pointer_mut(parent).and_then(|p| p.as_object_mut()) {
            obj.insert(key.to_string(), parsed);
        } else {
            eprintln!("override {patch}: no field {pointer}");
            std::process::exit(2);
        }
    }
    let scenario = match Scenario::from_value(doc, &NoCatalog) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("{e}");
            std::process::exit(2);
        }
    };
    // TRACE_EVERY=n prints every n-th trace sample as CSV after the metrics.
    let every: usize = std::env::var("TRACE_EVERY")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(0);
    let opts = RunOptions {
        trace_every: every.max(1),
        max_samples: if every > 0 { usize::MAX } else { 0 },
    };
    match run(&scenario, &opts) {
        Ok(r) => {
            let m = &r.metrics;
            // Frequency of the largest flagged dwell oscillation, Hz.
            let lc_hz = m
                .dwells
                .iter()
                .filter(|d| d.limit_cycle)
                .max_by(|a, b| a.error_p2p_m.total_cmp(&b.error_p2p_m))
                .map_or(0.0, |d| d.oscillation_hz);
            println!(
                "rms {:.4} mm  max {:.4} mm  ss {:.4} mm  LC {} (p2p {:.3} mm, {lc_hz:.1} Hz)  settle {:?}  rms_u {:.3}  chatter {:.1}/s",
                m.rms_error_m * 1e3,
                m.max_error_m * 1e3,
                m.steady_state_error_m * 1e3,
                m.limit_cycle_detected,
                m.limit_cycle_p2p_m * 1e3,
                m.max_settling_time_s,
                m.rms_u,
                m.chattering_index_per_s
            );
            if every > 0 {
                println!("{}", sim_core::sim::Sample::COLUMNS.join(","));
                for s in &r.trace {
                    let v: Vec<String> = s.values().iter().map(|x| format!("{x:.6e}")).collect();
                    println!("{}", v.join(","));
                }
            }
        }
        Err(e) => {
            eprintln!("{e}");
            std::process::exit(1);
        }
    }
}
