//! `sc diagnose --mechanism axis --plots DIR` on the real EMPS records: the ten figure files,
//! valid PNG and SVG with their titles and axis labels, and a second run replacing them
//! atomically (no temporary file left); the closed-loop figure says "no data" without the
//! records' controller, and with it draws the simulated loop with the report's errors.

mod common;

use std::path::{Path, PathBuf};

use common::{assert_dir_holds, path_str, sc, stderr};

fn emps(file: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../data/emps")
        .join(file)
}

const FILES: [&str; 10] = [
    "axis_force.png",
    "axis_force.svg",
    "axis_velocity.png",
    "axis_velocity.svg",
    "axis_residual_velocity.png",
    "axis_residual_velocity.svg",
    "axis_ladder.png",
    "axis_ladder.svg",
    "axis_closed_loop.png",
    "axis_closed_loop.svg",
];

/// Run the EMPS diagnosis with `extra` options, plots into `plots`.
fn diagnose(plots: &Path, out: &Path, extra: &[&str]) {
    let (est, val) = (
        emps("emps_estimation.csv"),
        emps("emps_validation_pulses.csv"),
    );
    let mut args = vec![
        "diagnose",
        "--mechanism",
        "axis",
        path_str(&est),
        "--validate",
        path_str(&val),
        "--plots",
        path_str(plots),
        "--out",
        path_str(out),
    ];
    args.extend(extra);
    let run = sc(&args);
    let err = stderr(&run);
    assert!(run.status.success(), "{err}");
    assert!(
        err.contains(&format!("plots: 10 files in {}", plots.display())),
        "{err}"
    );
    assert_dir_holds(plots, &FILES);
}

fn svg(plots: &Path, stem: &str) -> String {
    std::fs::read_to_string(plots.join(format!("{stem}.svg"))).unwrap()
}

/// The PNG of `stem`: signature, decodable, of `size`, with more than `ink` of its pixels not
/// white.
fn check_png(plots: &Path, stem: &str, size: (u32, u32), ink: f64) {
    let path = plots.join(format!("{stem}.png"));
    let bytes = std::fs::read(&path).unwrap();
    assert!(bytes.starts_with(b"\x89PNG\r\n\x1a\n"), "{stem}");
    assert!(bytes.len() > 20_000, "{stem}: {} bytes", bytes.len());
    let image = sc_report::plots::read_png(&bytes).unwrap();
    assert_eq!((image.width, image.height), size, "{stem}");
    let inked = image.rgb().filter(|p| *p != [255, 255, 255]).count();
    let share = inked as f64 / image.rgb().count() as f64;
    assert!(share > ink, "{stem}: {share}");
}

/// The number after `label` in `text` ("RMS position error 1.23 µm": 1.23).
fn number_after(text: &str, label: &str) -> f64 {
    let at = text.find(label).unwrap_or_else(|| panic!("no `{label}`")) + label.len();
    let digits: String = text[at..]
        .chars()
        .take_while(|c| c.is_ascii_digit() || matches!(c, '.' | '-' | 'e'))
        .collect();
    digits.parse().unwrap_or_else(|e| panic!("`{digits}`: {e}"))
}

#[test]
fn emps_axis_plots_are_written_and_replaced() {
    let dir = tempfile::tempdir().unwrap();
    let plots = dir.path().join("plots");
    let out = dir.path().join("r.json");
    diagnose(&plots, &out, &[]);
    assert!(out.is_file());

    // PNGs: signature, decodable, the figure's size, not blank.
    check_png(&plots, "axis_closed_loop", (1200, 1200), 0.005);
    let sizes = [
        ("axis_force", (1200, 800)),
        ("axis_velocity", (1200, 800)),
        ("axis_residual_velocity", (1100, 700)),
        // Six rungs: inertia only, four effects added, the offset dropped.
        ("axis_ladder", (1200, 574)),
    ];
    for (stem, size) in sizes {
        check_png(&plots, stem, size, 0.02);
    }

    // SVGs: complete, with their titles, legends and axis labels, and data.
    let expected: [(&str, &[&str]); 4] = [
        (
            "axis_force",
            &[
                "Held-out force",
                "force (N)",
                "final model residual (N)",
                "time (s)",
                "measured (preprocessed)",
                "inertia only (RMS error",
                "emps_validation_pulses.csv",
            ],
        ),
        (
            "axis_velocity",
            &[
                "Held-out velocity",
                "velocity q_d (m/s)",
                "simulated open loop from the measured force",
                "simulated − preprocessed (m/s)",
            ],
        ),
        (
            "axis_residual_velocity",
            &[
                "residual vs velocity",
                "velocity q_d (m/s)",
                "held-out force residual (N)",
                "binned mean, inertia only",
            ],
        ),
        (
            "axis_ladder",
            &[
                "Gain ladder",
                "held-out RMS force error (N)",
                "held-out RMS velocity error (m/s, log scale)",
                "inertia only",
                "+ viscous_friction",
                "+ coulomb_friction",
                "ΔBIC -",
                " m/s",
            ],
        ),
    ];
    for (stem, needles) in expected {
        let text = svg(&plots, stem);
        assert!(text.contains("<svg"), "{stem}");
        assert!(text.trim_end().ends_with("</svg>"), "{stem}");
        assert!(!text.contains("no data"), "{stem}");
        for needle in needles {
            assert!(text.contains(needle), "{stem}: no `{needle}`");
        }
    }
    // Without the records' controller there is no closed loop to draw.
    let closed = svg(&plots, "axis_closed_loop");
    assert!(closed.contains("no data: no controller given"), "{closed}");

    // A second run (a shorter ladder) replaces every file; nothing else is left in the
    // directory.
    let before = svg(&plots, "axis_ladder");
    diagnose(&plots, &out, &["--max-effects", "1"]);
    let after = svg(&plots, "axis_ladder");
    assert_ne!(before, after);
    assert!(after.contains("+ viscous_friction"));
    assert!(!after.contains("+ coulomb_friction"));
    let png = std::fs::read(plots.join("axis_ladder.png")).unwrap();
    let image = sc_report::plots::read_png(&png).unwrap();
    assert_eq!((image.width, image.height), (1200, 480));
}

/// With the records' controller (`--reference` with a `"controller"`) the closed-loop figure
/// draws the final model in closed loop on the held-out record, and its legend's RMS errors
/// are the report's (the final rung's held-out closed-loop errors).
#[test]
fn emps_axis_closed_loop_plot_matches_the_report() {
    let dir = tempfile::tempdir().unwrap();
    let plots = dir.path().join("plots");
    let out = dir.path().join("r.json");
    let reference = emps("emps_closed_loop.json");
    diagnose(
        &plots,
        &out,
        &[
            "--reference",
            path_str(&reference),
            "--added-drive",
            "pulses",
        ],
    );
    check_png(&plots, "axis_closed_loop", (1200, 1200), 0.02);
    let text = svg(&plots, "axis_closed_loop");
    assert!(text.trim_end().ends_with("</svg>"));
    assert!(!text.contains("no data"));
    for needle in [
        "Held-out closed loop",
        "measured (RMS tracking error ",
        "final model simulated in closed loop (",
        "tracking error q − q_ref (µm)",
        "simulated − measured q (µm)",
        "force (N)",
        "simulated − measured force (N)",
        "emps_validation_pulses.csv",
    ] {
        assert!(text.contains(needle), "no `{needle}`");
    }
    let r: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap();
    let held = r["ladder"].as_array().unwrap().last().unwrap()["closed_loop"]["heldout"]
        .as_array()
        .unwrap()
        .clone();
    let pooled = |key: &str| {
        let (s, n) = held.iter().fold((0.0, 0.0), |(s, n), e| {
            let k = e["samples"].as_f64().unwrap();
            (s + e[key].as_f64().unwrap().powi(2) * k, n + k)
        });
        (s / n).sqrt()
    };
    let position = number_after(&text, "RMS position error ") * 1e-6;
    let force = number_after(&text, "RMS force error ");
    let (want_position, want_force) = (pooled("rms_position"), pooled("rms_force"));
    assert!(
        (position / want_position - 1.0).abs() < 0.01,
        "{position} m against {want_position} m"
    );
    assert!(
        (force / want_force - 1.0).abs() < 0.01,
        "{force} N against {want_force} N"
    );
}
