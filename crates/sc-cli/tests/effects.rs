//! `sc effects` lists the catalogue with its stable identifiers.

use std::process::Command;

const IDS: [&str; 10] = [
    "crank_viscous_damping",
    "slider_coulomb_friction",
    "slider_viscous_friction",
    "motor_coulomb_friction",
    "external_slider_force",
    "crank_imbalance",
    "torque_ripple",
    "torque_constant_error",
    "current_lag",
    "slider_spring",
];

#[test]
fn lists_every_effect_as_text_and_json() {
    let out = Command::new(env!("CARGO_BIN_EXE_sc"))
        .arg("effects")
        .output()
        .unwrap();
    assert!(out.status.success());
    let text = String::from_utf8(out.stdout).unwrap();
    for id in IDS {
        assert!(text.contains(id), "{id} missing:\n{text}");
    }
    assert!(text.contains("N m s/rad") && text.contains("regressor columns: c_d"));
    let out = Command::new(env!("CARGO_BIN_EXE_sc"))
        .args(["effects", "--json"])
        .output()
        .unwrap();
    assert!(out.status.success());
    let json: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let ids: Vec<&str> = json
        .as_array()
        .unwrap()
        .iter()
        .map(|e| e["id"].as_str().unwrap())
        .collect();
    assert_eq!(ids, IDS);
    assert_eq!(json[6]["params"][1]["key"], "k");
}
