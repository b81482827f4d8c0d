//! `sc diagnose --mechanism axis --plots DIR` on the real EMPS records: the eight figure files,
//! valid PNG and SVG with their titles and axis labels, and a second run replacing them
//! atomically (no temporary file left).

mod common;

use std::path::{Path, PathBuf};

use common::{assert_dir_holds, path_str, sc, stderr};

fn emps(file: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../data/emps")
        .join(file)
}

const FILES: [&str; 8] = [
    "axis_force.png",
    "axis_force.svg",
    "axis_velocity.png",
    "axis_velocity.svg",
    "axis_residual_velocity.png",
    "axis_residual_velocity.svg",
    "axis_ladder.png",
    "axis_ladder.svg",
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
        err.contains(&format!("plots: 8 files in {}", plots.display())),
        "{err}"
    );
    assert_dir_holds(plots, &FILES);
}

fn svg(plots: &Path, stem: &str) -> String {
    std::fs::read_to_string(plots.join(format!("{stem}.svg"))).unwrap()
}

#[test]
fn emps_axis_plots_are_written_and_replaced() {
    let dir = tempfile::tempdir().unwrap();
    let plots = dir.path().join("plots");
    let out = dir.path().join("r.json");
    diagnose(&plots, &out, &[]);
    assert!(out.is_file());

    // PNGs: signature, decodable, the figure's size, not blank.
    let sizes = [
        ("axis_force", (1200, 800)),
        ("axis_velocity", (1200, 800)),
        ("axis_residual_velocity", (1100, 700)),
        // Six rungs: inertia only, four effects added, the offset dropped.
        ("axis_ladder", (1200, 574)),
    ];
    for (stem, size) in sizes {
        let path = plots.join(format!("{stem}.png"));
        let bytes = std::fs::read(&path).unwrap();
        assert!(bytes.starts_with(b"\x89PNG\r\n\x1a\n"), "{stem}");
        assert!(bytes.len() > 20_000, "{stem}: {} bytes", bytes.len());
        let image = sc_report::plots::read_png(&bytes).unwrap();
        assert_eq!((image.width, image.height), size, "{stem}");
        let ink = image.rgb().filter(|p| *p != [255, 255, 255]).count();
        let share = ink as f64 / image.rgb().count() as f64;
        assert!(share > 0.02, "{stem}: {share}");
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
