//! The example scenario files under `examples/` parse, validate and are the
//! preset documents they were generated from (regenerate them with
//! `UPDATE_EXAMPLES=1 cargo test -p sim-core --test scenario examples`).

use std::path::PathBuf;

use sim_core::{NoCatalog, Scenario, presets};

const FILES: [(&str, &str); 5] = [
    ("axis2_tc1_pi.json", "axis2_tc1"),
    ("axis2_tc2_pi.json", "axis2_tc2"),
    ("axis3_tc3_pi.json", "axis3_tc3"),
    ("axis2_tc1_msta.json", "axis2_tc1_msta"),
    ("axis3_tc3_mp.json", "axis3_tc3_mp"),
];

fn examples_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../examples")
}

#[test]
fn example_files_parse_and_match_their_presets() {
    let update = std::env::var_os("UPDATE_EXAMPLES").is_some();
    for (file, preset) in FILES {
        let doc = presets::scenario_document(preset).expect("preset");
        let path = examples_dir().join(file);
        if update {
            std::fs::create_dir_all(examples_dir()).expect("mkdir examples");
            let text = serde_json::to_string_pretty(&doc).expect("json") + "\n";
            std::fs::write(&path, text).expect("write example");
        }
        let text =
            std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        let parsed: serde_json::Value = serde_json::from_str(&text).expect("valid JSON");
        assert_eq!(
            parsed, doc,
            "{file} differs from preset {preset}: regenerate it"
        );
        Scenario::from_json(&text, &NoCatalog).unwrap_or_else(|e| panic!("{file}: {e}"));
    }
}
