//! The page of an identification (`sc identify`, docs/formats.md#identify-result-json, and
//! `sc identify --mechanism axis`): the estimates with standard errors and units, fit
//! statistics, correlations, warnings and notes, the compare figure, the parameters.

use serde_json::Value;

use super::axis::{estimates_table, preprocessing_table, records_table};
use super::elapsed;
use super::markup::{
    cell, entries, estimates_inline, format_f64, items, key_values, micro, num_cell, number, text,
    texts, wide_cell, with_stderr, Table, MISSING,
};
use super::page::Page;
use crate::plots::Svg;

/// The unit of a slider-crank parameter.
fn unit(name: &str) -> &'static str {
    match name {
        "m1" | "m2" | "m3" => "kg",
        "r" | "l" => "m",
        "c_d" => "N m s/rad",
        _ => "",
    }
}

/// The page of a slider-crank identification `r`.
pub fn page(r: &Value, figures: &[Svg], missing: Option<&str>) -> Result<String, String> {
    let files = items(&r["inputs"]);
    let names = super::data_names(files.iter().map(|f| &f["file"]));
    let samples: u64 = files.iter().filter_map(|f| f["samples"].as_u64()).sum();
    let method = text(&r["method"]);
    let mut page = Page::new(
        "sc identify: slider-crank",
        &format!("Identification from {names}"),
    );
    let estimates: Vec<String> = entries(&r["estimate"])
        .into_iter()
        .map(|(k, v)| format!("{k} = {} {}", with_stderr(v, &r["stderr"][k]), unit(k)))
        .collect();
    page.verdict("identified", &format!("Identified by {method}"));
    page.summary(&format!(
        "Method {method}, {samples} samples from {} file{}: {}. Re-simulated on each trace's \
         own iq, the estimate leaves RMS errors of {} rad in θ and {} rad/s in ω; the RMS \
         equation error is {} N m.",
        files.len(),
        if files.len() == 1 { "" } else { "s" },
        if estimates.is_empty() {
            MISSING.to_string()
        } else {
            estimates.join(", ")
        },
        number(&r["rms"]["theta"]),
        number(&r["rms"]["omega"]),
        number(&r["rms"]["equation"]),
    ));

    let mut t = Table::new(&[
        "parameter",
        "estimate (± standard error)",
        "unit",
        "relative standard error (%)",
    ]);
    for (k, v) in entries(&r["estimate"]) {
        let rel = match (v.as_f64(), r["stderr"][k].as_f64()) {
            (Some(x), Some(s)) if x != 0.0 => format_f64(100.0 * s / x.abs()),
            _ => MISSING.to_string(),
        };
        t.row(vec![
            cell(k),
            cell(with_stderr(v, &r["stderr"][k])),
            cell(unit(k)),
            cell(rel),
        ]);
    }
    let h = page.section("estimates", "Estimates");
    h.table(&t);
    page.end();

    let mut stats = vec![
        ("method", method.clone()),
        ("fitness D / Σ E² (Eq. 37a)", number(&r["fitness"])),
        ("condition number", number(&r["condition_number"])),
        ("RMS equation error (N m)", number(&r["rms"]["equation"])),
        (
            "RMS θ error, re-simulated (rad)",
            number(&r["rms"]["theta"]),
        ),
        (
            "RMS ω error, re-simulated (rad/s)",
            number(&r["rms"]["omega"]),
        ),
        ("equation-error evaluations", number(&r["evaluations"])),
        ("seed", number(&r["seed"])),
        ("wall time", elapsed(&r["elapsed_s"])),
    ];
    if let Some(i) = r["intersample"].as_object() {
        stats.push((
            "iq between samples (chosen / used)",
            format!("{} / {}", text(&i["choice"]), text(&i["used"])),
        ));
    }
    if let Some(f) = r["refine"].as_object() {
        stats.push((
            "output-error refinement, weighted cost",
            format!(
                "{} → {}",
                number(&f["cost_before"]),
                number(&f["cost_after"])
            ),
        ));
    }
    if let Some(s) = r["slider"].as_object() {
        stats.push(("slider samples used (x_b, v_b)", number(&s["samples"])));
    }
    let h = page.section("fit", "Fit statistics");
    h.table(&key_values(&stats));
    let names: Vec<&str> = entries(&r["correlation"])
        .into_iter()
        .map(|(k, _)| k)
        .collect();
    if !names.is_empty() {
        let mut head = vec![""];
        head.extend(&names);
        let mut c = Table::new(&head);
        for a in &names {
            let mut row = vec![cell(*a)];
            row.extend(names.iter().map(|b| num_cell(&r["correlation"][a][b])));
            c.row(row);
        }
        c.caption = Some("Correlations of the estimates".into());
        h.table(&c);
    }
    page.end();

    let h = page.section("notes", "Warnings, inputs and notes");
    let warnings = texts(&r["warnings"]);
    if warnings.is_empty() {
        h.para("", "No warnings.");
    } else {
        h.element("h3", "", "Warnings");
        h.list("notes", &warnings);
    }
    let mut inputs = Table::new(&["file", "samples"]);
    let mut notes = Vec::new();
    for f in files {
        inputs.row(vec![cell(text(&f["file"])), num_cell(&f["samples"])]);
        for n in texts(&f["notes"]) {
            notes.push(format!("{}: {n}", text(&f["file"])));
        }
    }
    h.table(&inputs);
    h.list("notes", &notes);
    page.end();

    page.figures(figures, missing)?;
    page.parameters(
        "Parameters",
        "The full parameter object with the estimates written in, in SI units: `sc simulate \
         --params FILE` re-simulates it.",
        &r["parameters"],
    );
    Ok(page.finish(&format!(
        "sc {} · report JSON: docs/formats.md#identify-result-json",
        env!("CARGO_PKG_VERSION")
    )))
}

/// The page of an axis identification `r` (IDIM-LS, IDIM-IV or DIDIM; with the iterations
/// and the closed-loop errors when present).
pub fn axis_page(r: &Value, figures: &[Svg], missing: Option<&str>) -> Result<String, String> {
    let files = items(&r["files"]);
    let names = super::data_names(files.iter().map(|f| &f["file"]));
    let mut page = Page::new("sc identify: axis", &format!("Identification from {names}"));
    let estimates = estimates_inline(&r["estimates"], &r["stderr"]);
    page.verdict(
        "identified",
        &format!("Identified by {}", text(&r["method"])),
    );
    let method = text(&r["method"]).to_uppercase();
    let iterations = match r["converged"].as_bool() {
        Some(true) => format!(
            ", converged in {} iterations",
            items(&r["iterations"]).len()
        ),
        Some(false) => format!(
            ", NOT converged in {} iterations",
            items(&r["iterations"]).len()
        ),
        None => String::new(),
    };
    page.summary(&format!(
        "{method} on {} moving samples: {}; RMS force residual {} N{iterations}.",
        number(&r["samples"]),
        estimates,
        number(&r["rms_force"])
    ));
    let h = page.section("estimates", "Estimates");
    h.table(&estimates_table(
        &r["estimates"],
        &r["stderr"],
        Some(&r["stderr_white"]),
    ));
    h.para(
        "note",
        "Standard errors corrected for the residual's autocorrelation; the classical ones \
         (white residual) beside them.",
    );
    page.end();
    let h = page.section("fit", "Fit statistics");
    h.table(&key_values(&[
        ("method", text(&r["method"])),
        ("RMS force residual (N)", number(&r["rms_force"])),
        (
            "samples fitted (moving, preprocessed)",
            number(&r["samples"]),
        ),
        ("at rest below (m/s), left out", number(&r["rest_velocity"])),
        ("wall time", elapsed(&r["elapsed_s"])),
    ]));
    let steps = items(&r["iterations"]);
    if !steps.is_empty() {
        h.element("h3", "", "Iterations from the IDIM-LS start");
        let mut t = Table::new(&["iteration", "estimates", "RMS force residual (N)"]);
        for (i, step) in steps.iter().enumerate() {
            let est: Vec<String> = entries(&step["estimates"])
                .into_iter()
                .map(|(k, v)| format!("{k} = {}", number(v)))
                .collect();
            t.row(vec![
                cell((i + 1).to_string()),
                wide_cell(est.join(", ")),
                num_cell(&step["rms_force"]),
            ]);
        }
        h.table(&t);
    }
    page.end();
    let runs = items(&r["closed_loop"]);
    if !runs.is_empty() {
        let h = page.section("closed-loop", "Closed loop");
        h.para(
            "",
            "The estimate simulated under the records' controller, following each record's \
             reference, against the measured position and force.",
        );
        let mut t = Table::new(&[
            "record",
            "RMS position error (µm)",
            "largest position error (µm)",
            "the loop's tracking error, RMS (µm)",
            "RMS force error (N)",
            "the force's RMS (N)",
        ]);
        for run in runs {
            t.row(vec![
                cell(text(&run["file"])),
                num_cell(&micro(&run["rms_position"])),
                num_cell(&micro(&run["max_position"])),
                num_cell(&micro(&run["tracking_rms"])),
                num_cell(&run["rms_force"]),
                num_cell(&run["force_rms"]),
            ]);
        }
        h.table(&t);
        page.end();
    }
    let refs: Vec<&Value> = files.iter().collect();
    let h = page.section("data", "Data and preprocessing");
    h.table(&records_table(&refs));
    h.element("h3", "", "Preprocessing (IDIM-LS)");
    h.table(&preprocessing_table(&r["preprocessing"]));
    page.end();
    page.figures(figures, missing)?;
    page.parameters(
        "Parameters",
        "The identified axis parameter object (\"kind\": \"axis\"), in SI units.",
        &r["parameters"],
    );
    Ok(page.finish(&format!(
        "sc {} · identification result JSON",
        env!("CARGO_PKG_VERSION")
    )))
}
