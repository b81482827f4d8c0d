//! The page of an axis diagnosis (`sc diagnose --mechanism axis`,
//! docs/formats.md#axis-diagnosis-report-json): verdict and summary, the final model with its
//! estimates, the reference comparison, the known force and the force timing when present, the
//! ladder, the closed loop when the records' controller was known (each rung's closed-loop
//! errors, the three identification methods and the one chosen), what remains, figures,
//! candidates, data and preprocessing, the final parameters.

use serde_json::Value;

use super::markup::{
    cell, entries, estimates_inline, items, key_values, micro, num_cell, number, text, texts,
    wide_cell, with_stderr, Html, Table, MISSING,
};
use super::page::Page;
use super::{data_names, elapsed, verdict_words};
use crate::plots::Svg;

/// The page of `r`, with `figures`; `missing` notes figures that could not be drawn.
pub fn page(r: &Value, figures: &[Svg], missing: Option<&str>) -> Result<String, String> {
    let d = &r["data"];
    let files = items(&d["estimation"])
        .iter()
        .chain(items(&d["validation"]))
        .map(|f| &f["file"]);
    let mut page = Page::new(
        "sc diagnose: axis",
        &format!("Diagnosis of {}", data_names(files)),
    );
    let verdict = text(&r["verdict"]);
    page.verdict(&verdict, verdict_words(&verdict));
    page.summary(&text(&r["summary"]));
    findings(&mut page, r);
    ladder(&mut page, r);
    closed_loop(&mut page, r);
    remaining(&mut page, r);
    page.figures(figures, missing)?;
    candidates(&mut page, r);
    data(&mut page, r);
    page.parameters(
        "Parameters (final model)",
        "The final model's axis parameter object (\"kind\": \"axis\"), in SI units.",
        &r["parameters"],
    );
    Ok(page.finish(&format!(
        "sc {} · diagnosis in {} · report JSON: docs/formats.md#axis-diagnosis-report-json",
        env!("CARGO_PKG_VERSION"),
        elapsed(&r["elapsed_s"])
    )))
}

/// The estimates of a rung (or an identification) with their standard errors.
pub(super) fn estimates_table(estimates: &Value, stderr: &Value, white: Option<&Value>) -> Table {
    let mut head = vec!["coefficient", "estimate (± standard error)"];
    if white.is_some() {
        head.push("standard error, white residual");
    }
    let mut t = Table::new(&head);
    for (k, v) in entries(estimates) {
        let mut row = vec![
            cell(format!("{k} ({})", axis_unit(k))),
            cell(with_stderr(v, &stderr[k])),
        ];
        if let Some(w) = white {
            row.push(num_cell(&w[k]));
        }
        t.row(row);
    }
    t
}

/// The unit of an axis coefficient, by its column name.
pub(super) fn axis_unit(column: &str) -> &'static str {
    match column {
        "m" => "kg",
        c if c.starts_with("f_v") => "N s/m",
        c if c.starts_with("f_c") || c == "f_0" => "N",
        c if c.starts_with("ripple") || c.starts_with("a_") => "N",
        _ => "SI",
    }
}

fn findings(page: &mut Page, r: &Value) {
    let effects = texts(&r["effects"]);
    let last = items(&r["ladder"]).last().cloned().unwrap_or(Value::Null);
    let h = page.section("findings", "Findings");
    if effects.is_empty() {
        h.para("", "No effect beyond inertia pays on the held-out data.");
    } else {
        h.para(
            "",
            &format!(
                "Effects in the final model, in the order added: {}.",
                effects.join(", ")
            ),
        );
    }
    h.table(&estimates_table(&last["estimates"], &last["stderr"], None));
    if let Some(b) = r["reference"].as_object() {
        let mut t = Table::new(&[
            "coefficient",
            "estimate (± standard error)",
            "published",
            "difference (%)",
        ]);
        for (k, c) in entries(&b["parameters"]) {
            t.row(vec![
                cell(format!("{k} ({})", axis_unit(k))),
                cell(with_stderr(&c["value"], &c["stderr"])),
                num_cell(&c["published"]),
                num_cell(&c["difference_percent"]),
            ]);
        }
        h.element("h3", "", "Reference model's structure, fitted");
        h.table(&t);
        h.para(
            "note",
            &format!(
                "Largest difference {} %; RMS force error {} N in sample, {} N held out.",
                number(&b["worst_difference_percent"]),
                number(&b["estimation_rms_force"]),
                number(&b["heldout_rms_force"])
            ),
        );
    }
    if let Some(k) = r["known_force"].as_object() {
        h.element("h3", "", "Known force");
        h.table(&key_values(&[
            ("column", text(&k["column"])),
            (
                "held-out RMS force error with it (N)",
                number(&k["heldout_rms_force_with"]),
            ),
            ("… without it (N)", number(&k["heldout_rms_force_without"])),
            (
                "effects found without it",
                texts(&k["effects_without"]).join(", "),
            ),
            ("verdict without it", text(&k["verdict_without"])),
        ]));
    }
    if let Some(f) = r["force_timing"].as_object() {
        h.element("h3", "", "Timing of the recorded force");
        h.table(&key_values(&[
            (
                "held-out RMS force error, as recorded (N)",
                number(&f["heldout_rms_force_as_recorded"]),
            ),
            (
                "… read as held over each sample (N)",
                number(&f["heldout_rms_force_held"]),
            ),
            ("ΔBIC of the held reading", number(&f["delta_bic"])),
            (
                "the held reading pays (rerun with --held-force)",
                text(&f["held_pays"]),
            ),
            (
                "effects of the held reading",
                texts(&f["effects_held"]).join(", "),
            ),
            ("its verdict", text(&f["verdict_held"])),
        ]));
    }
    page.end();
}

/// RMS over records of one error key of `errors` (an array of closed-loop error objects),
/// weighted by their samples.
fn pooled(errors: &Value, key: &str) -> Value {
    let (mut s, mut n) = (0.0, 0.0);
    for e in items(errors) {
        let (v, k) = (e[key].as_f64(), e["samples"].as_f64());
        if let (Some(v), Some(k)) = (v, k) {
            s += v * v * k;
            n += k;
        }
    }
    if n > 0.0 {
        Value::from((s / n).sqrt())
    } else {
        Value::Null
    }
}

/// The closed loop: each rung's errors, the methods on the final structure, the choice.
fn closed_loop(page: &mut Page, r: &Value) {
    let Some(c) = r["closed_loop"].as_object() else {
        return;
    };
    let h = page.section("closed-loop", "Closed loop");
    let ctrl = &c["controller"];
    h.para(
        "",
        &format!(
            "Each model simulated under the records' {} controller (k_p = {} 1/s, k_v = {}, \
             gain {} N per unit, {}-sample velocity), following each record's reference{}.",
            text(&ctrl["kind"]),
            number(&ctrl["kp"]),
            number(&ctrl["kv"]),
            number(&ctrl["gain"]),
            number(&ctrl["velocity_taps"]),
            c.get("added_drive")
                .and_then(Value::as_str)
                .map_or(String::new(), |d| format!(
                    ", with `{d}` added at the drive"
                )),
        ),
    );
    let mut t = Table::new(&[
        "rung",
        "model",
        "held-out RMS position error (µm)",
        "held-out RMS force error (N)",
        "in-sample RMS position error (µm)",
        "in-sample RMS force error (N)",
    ]);
    for rung in items(&r["ladder"]) {
        let cl = &rung["closed_loop"];
        if !cl.is_object() {
            continue;
        }
        t.row(vec![
            num_cell(&rung["rung"]),
            cell(rung_label(rung)),
            num_cell(&micro(&pooled(&cl["heldout"], "rms_position"))),
            num_cell(&pooled(&cl["heldout"], "rms_force")),
            num_cell(&micro(&pooled(&cl["estimation"], "rms_position"))),
            num_cell(&pooled(&cl["estimation"], "rms_force")),
        ]);
    }
    h.table(&t);
    h.element("h3", "", "Identification method");
    let mut m = Table::new(&[
        "method",
        "estimates (± standard error)",
        "iterations",
        "held-out RMS position error (µm)",
        "held-out RMS force error (N)",
        "time (s)",
    ]);
    for row in items(&c["methods"]) {
        let iterations = match row["converged"].as_bool() {
            Some(true) => number(&row["iterations"]),
            Some(false) => format!("{} (not converged)", number(&row["iterations"])),
            None => "–".into(),
        };
        m.row(vec![
            cell(text(&row["method"])),
            wide_cell(estimates_inline(&row["estimates"], &row["stderr"])),
            cell(iterations),
            num_cell(&micro(&pooled(
                &row["closed_loop"]["heldout"],
                "rms_position",
            ))),
            num_cell(&pooled(&row["closed_loop"]["heldout"], "rms_force")),
            num_cell(&row["elapsed_s"]),
        ]);
    }
    h.table(&m);
    h.para(
        "",
        &format!(
            "Chosen: {}. Why: {}.",
            text(&c["chosen"]),
            text(&c["reason"])
        ),
    );
    page.end();
}

fn rung_label(rung: &Value) -> String {
    if let Some(gone) = rung["removed"].as_str() {
        return format!("− {gone}");
    }
    if let Some(added) = rung["added"].as_str() {
        return format!("+ {added}");
    }
    let effects = texts(&rung["effects"]);
    if effects.is_empty() {
        "inertia only".into()
    } else {
        format!("+ {}", effects.join(" + "))
    }
}

fn ladder(page: &mut Page, r: &Value) {
    let mut t = Table::new(&[
        "rung",
        "model",
        "held-out RMS force (N)",
        "held-out RMS velocity (m/s)",
        "in-sample RMS force (N)",
        "held-out ΔBIC vs rung above",
        "effective samples",
        "estimates (± standard error)",
    ]);
    for rung in items(&r["ladder"]) {
        let velocity = if rung["heldout_rms_velocity"].is_null() {
            cell("simulation failed")
        } else {
            num_cell(&rung["heldout_rms_velocity"])
        };
        t.row(vec![
            num_cell(&rung["rung"]),
            cell(rung_label(rung)),
            num_cell(&rung["heldout_rms_force"]),
            velocity,
            num_cell(&rung["estimation_rms_force"]),
            num_cell(&rung["delta_bic"]),
            num_cell(&rung["n_eff"]),
            wide_cell(estimates_inline(&rung["estimates"], &rung["stderr"])),
        ]);
    }
    let h = page.section("ladder", "Ladder of models");
    h.table(&t);
    page.end();
}

fn remaining(page: &mut Page, r: &Value) {
    let res = &r["residual"];
    let w = &res["whiteness"];
    let l = &res["localized"];
    let yes_no = |v: &Value| match v.as_bool() {
        Some(true) => "yes".to_string(),
        Some(false) => "no".to_string(),
        None => MISSING.to_string(),
    };
    let h: &mut Html = page.section("remaining", "What remains");
    h.table(&key_values(&[
        (
            "RMS force error in sample (N)",
            number(&res["estimation_rms_force"]),
        ),
        (
            "RMS force error held out (N)",
            number(&res["heldout_rms_force"]),
        ),
        ("held out / in sample", number(&res["ratio"])),
        (
            "held-out residual white (Ljung-Box p)",
            format!("{} (p = {})", yes_no(&w["white"]), number(&w["p_value"])),
        ),
        ("localized in time", yes_no(&l["localized"])),
        (
            "windows flagged",
            format!("{} of {}", number(&l["flagged"]), number(&l["windows"])),
        ),
        (
            "share of time / of residual energy flagged",
            format!(
                "{} / {}",
                number(&l["time_fraction"]),
                number(&l["energy_fraction"])
            ),
        ),
    ]));
    page.end();
}

fn candidates(page: &mut Page, r: &Value) {
    let mut t = Table::new(&[
        "step",
        "effect",
        "held-out ΔBIC",
        "held-out RMS force with it (N)",
        "ripple period (m)",
        "removal tried",
    ]);
    for c in items(&r["candidates"]) {
        t.row(vec![
            num_cell(&c["step"]),
            cell(text(&c["effect"])),
            num_cell(&c["delta_bic"]),
            num_cell(&c["heldout_rms_force"]),
            if c["period"].is_null() {
                cell("")
            } else {
                num_cell(&c["period"])
            },
            cell(if c["removal"].as_bool() == Some(true) {
                "yes"
            } else {
                ""
            }),
        ]);
    }
    let h = page.section("candidates", "Candidates at each step");
    h.table(&t);
    page.end();
}

/// The records, the preprocessing and the notes (shared with the axis identification).
pub(super) fn records_table(records: &[&Value]) -> Table {
    let mut t = Table::new(&[
        "record",
        "role",
        "samples read",
        "samples after preprocessing",
    ]);
    for r in records {
        t.row(vec![
            cell(text(&r["file"])),
            cell(r["role"].as_str().unwrap_or("estimation")),
            num_cell(&r["samples"]),
            num_cell(&r["prepared"]),
        ]);
    }
    t
}

/// The preprocessing report as (quantity, value) rows.
pub(super) fn preprocessing_table(p: &Value) -> Table {
    key_values(&[
        ("filter", text(&p["filter"])),
        ("order", number(&p["order"])),
        ("cutoff (Hz)", number(&p["cutoff_hz"])),
        ("sample rate (Hz)", number(&p["sample_rate_hz"])),
        ("decimation", number(&p["decimate"])),
        ("edge trimmed (s)", number(&p["trim_s"])),
        (
            "samples trimmed at each end",
            number(&p["trimmed_samples_each_end"]),
        ),
        (
            "samples in → out",
            format!(
                "{} → {}",
                number(&p["samples_in"]),
                number(&p["samples_out"])
            ),
        ),
        ("derivative", text(&p["derivative"])),
        ("force alignment", text(&p["force_alignment"])),
    ])
}

fn data(page: &mut Page, r: &Value) {
    let d = &r["data"];
    let mut records: Vec<Value> = Vec::new();
    for (role, key) in [("estimation", "estimation"), ("validation", "validation")] {
        for f in items(&d[key]) {
            let mut f = f.clone();
            if let Some(o) = f.as_object_mut() {
                o.insert("role".into(), Value::String(role.into()));
            }
            records.push(f);
        }
    }
    let refs: Vec<&Value> = records.iter().collect();
    let h = page.section("data", "Data and preprocessing");
    h.table(&records_table(&refs));
    h.table(&key_values(&[
        ("held-out data", text(&d["held_out"])),
        (
            "known force column",
            d["known_force"].as_str().unwrap_or("none").to_string(),
        ),
        (
            "at rest below (m/s), left out of fits and scores",
            number(&d["rest_velocity"]),
        ),
    ]));
    if !d["preprocessing"].is_null() {
        h.element("h3", "", "Preprocessing (IDIM-LS)");
        h.table(&preprocessing_table(&d["preprocessing"]));
    }
    let notes = texts(&r["notes"]);
    if !notes.is_empty() {
        h.element("h3", "", "Notes");
        h.list("notes", &notes);
    }
    page.end();
}
