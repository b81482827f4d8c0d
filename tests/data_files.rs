//! The shipped data files are what the code says they are.

use sc_core::{simulate, Input, Params, SimOptions};

fn root(path: &str) -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join(path)
}

/// `data/paper_sec52.csv` was made by `sc simulate --out data/paper_sec52.csv`: a fresh run of
/// the same defaults writes the same bytes.
#[test]
fn paper_trace_is_a_fresh_default_run() {
    let sim = simulate(
        &Params::paper(),
        &Input::parse("const:0.4", 2.0).unwrap(),
        &SimOptions::default(),
    )
    .unwrap();
    let mut fresh = Vec::new();
    sim.trace.write_csv(&mut fresh).unwrap();
    let shipped = std::fs::read(root("data/paper_sec52.csv")).unwrap();
    assert!(
        shipped == fresh,
        "data/paper_sec52.csv is stale: regenerate it with the command in data/README.md"
    );
}

#[test]
fn paper_params_file_is_the_paper() {
    let p = Params::from_json_file(&root("data/paper_params.json")).unwrap();
    assert_eq!(p, Params::paper());
}

#[test]
fn emps_records_are_present_with_their_columns() {
    for (file, header) in [
        ("data/emps/emps_estimation.csv", "t,q,q_ref,force"),
        (
            "data/emps/emps_validation_pulses.csv",
            "t,q,q_ref,force,pulses",
        ),
    ] {
        let text = std::fs::read_to_string(root(file)).unwrap();
        let mut lines = text.lines();
        assert_eq!(lines.next(), Some(header), "{file}");
        assert_eq!(lines.count(), 24841, "{file}: 24.84 s at 1 kHz");
    }
}
