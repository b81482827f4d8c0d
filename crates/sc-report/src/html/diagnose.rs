//! The page of a slider-crank diagnosis (`sc diagnose`, docs/formats.md#diagnosis-report-json):
//! verdict and summary, findings with their confounded groups and separating input, the
//! baseline against the extended model, figures, candidates and criterion, data and notes,
//! the extended model's parameters.

use serde_json::Value;

use super::markup::{
    before_after, cell, entries, items, key_values, num_cell, number, text, texts, wide_cell,
    with_stderr, Cell, Table, MISSING,
};
use super::page::Page;
use super::{data_names, elapsed, verdict_words};
use crate::plots::Svg;

/// The page of `r`, with `figures`; `missing` notes figures that could not be drawn.
pub fn page(r: &Value, figures: &[Svg], missing: Option<&str>) -> Result<String, String> {
    let names = data_names(items(&r["data"]).iter().map(|p| &p["name"]));
    let mut page = Page::new(
        "sc diagnose: slider-crank",
        &format!("Diagnosis of {names}"),
    );
    let verdict = text(&r["verdict"]);
    page.verdict(&verdict, verdict_words(&verdict));
    page.summary(&text(&r["summary"]));
    findings(&mut page, r);
    models(&mut page, r);
    page.figures(figures, missing)?;
    candidates(&mut page, r);
    data(&mut page, r);
    page.parameters(
        "Parameters (extended model)",
        "The extended model's full parameter object, in SI units: `sc simulate --params FILE` \
         and `sc identify --params FILE` accept it.",
        &r["extended"]["parameters"],
    );
    Ok(page.finish(&format!(
        "sc {} · diagnosis in {} · report JSON: docs/formats.md#diagnosis-report-json",
        env!("CARGO_PKG_VERSION"),
        elapsed(&r["elapsed_s"])
    )))
}

/// The separating input of a confounded group, in words: the designed (or menu) input and its
/// expected delta BIC against the best menu profile's (reports before `sc design-input` gave
/// the likeness under a menu profile only).
fn separation(s: &Value) -> String {
    if s.is_null() {
        return MISSING.to_string();
    }
    if s["separable"].as_bool() == Some(false) {
        return format!(
            "none: each imitates the others under every profile tried (likeness {} here)",
            number(&s["likeness_here"]),
        );
    }
    if s.get("delta_bic").is_none() {
        return format!(
            "{} (likeness {} here, {} there)",
            text(&s["input"]),
            number(&s["likeness_here"]),
            number(&s["likeness_there"])
        );
    }
    format!(
        "{} ({}; expected delta BIC of the weakest pair {}, best menu profile {} {}; \
         likeness {} here)",
        text(&s["input"]),
        text(&s["chosen"]),
        number(&s["delta_bic"]),
        text(&s["menu_input"]),
        number(&s["menu_delta_bic"]),
        number(&s["likeness_here"]),
    )
}

fn findings(page: &mut Page, r: &Value) {
    let found = items(&r["findings"]);
    let partial = items(&r["partial_findings"]);
    let h = page.section("findings", "Findings");
    if found.is_empty() && partial.is_empty() {
        h.para("", "No catalogue effect was selected.");
    }
    if !partial.is_empty() {
        h.para(
            "note",
            "No effect is named as a cause: a structured residual remains (verdict \
             unexplained_residual), so something outside the catalogue is at work. The \
             selection added the partial findings below; each improves the fit, but may be the \
             catalogue's nearest match to what is outside it.",
        );
    }
    let tagged = found
        .iter()
        .map(|f| (f, false))
        .chain(partial.iter().map(|f| (f, true)));
    for (f, is_partial) in tagged {
        let g = &f["gain"];
        let params: Vec<String> = entries(&f["parameters"])
            .into_iter()
            .map(|(k, v)| format!("{k} = {}", with_stderr(v, &f["stderr"][k])))
            .collect();
        let group = texts(&f["confounded_with"]);
        match is_partial {
            false => h.element("h3", "finding", &text(&f["effect"])),
            true => h.element(
                "h3",
                "finding partial",
                &format!("{} (partial finding)", text(&f["effect"])),
            ),
        };
        h.table(&key_values(&[
            ("parameters (± standard error)", params.join(", ")),
            (
                "held-out ΔBIC, output error (decides)",
                number(&g["delta_bic_output"]),
            ),
            (
                "held-out ΔBIC, equation error (screen)",
                number(&g["delta_bic"]),
            ),
            (
                "ω RMS error (rad/s), before → after",
                before_after(&g["omega_rms_before"], &g["omega_rms_after"]),
            ),
            (
                "θ RMS error (rad), before → after",
                before_after(&g["theta_rms_before"], &g["theta_rms_after"]),
            ),
            (
                "ω fit (%), before → after",
                before_after(&g["fit_percent_before"], &g["fit_percent_after"]),
            ),
            (
                "confounded with",
                if group.is_empty() {
                    "none".to_string()
                } else {
                    group.join(", ")
                },
            ),
            ("ranked by", text(&f["ranked_by"])),
            ("separating input", separation(&f["separation"])),
        ]));
        if !group.is_empty() {
            h.para(
                "note",
                &format!(
                    "{} cannot be told from {} on this data: each explains the residual about \
                     as well, and neither adds anything on top of the other.",
                    text(&f["effect"]),
                    group.join(", ")
                ),
            );
        }
    }
    page.end();
}

fn models(page: &mut Page, r: &Value) {
    let (b, e) = (&r["baseline"], &r["extended"]);
    let row = |name: &str, pick: &dyn Fn(&Value) -> Cell| vec![cell(name), pick(b), pick(e)];
    let mut t = Table::new(&["held-out quantity", "baseline", "extended"]);
    t.row(row("θ RMS error (rad)", &|s| {
        num_cell(&s["holdout"]["theta_rms"])
    }));
    t.row(row("ω RMS error (rad/s)", &|s| {
        num_cell(&s["holdout"]["omega_rms"])
    }));
    t.row(row("ω fit (%)", &|s| {
        num_cell(&s["holdout"]["fit_percent"])
    }));
    t.row(row("equation error RMS (N m)", &|s| {
        num_cell(&s["residual_tests"]["equation_rms"])
    }));
    t.row(row("… on the model's own replica (N m)", &|s| {
        num_cell(&s["residual_tests"]["replica_equation_rms"])
    }));
    t.row(row("output error / replica's (mean square)", &|s| {
        num_cell(&s["residual_tests"]["output_ratio"])
    }));
    t.row(row("effective samples", &|s| {
        num_cell(&s["residual_tests"]["effective_samples"])
    }));
    t.row(row("residual white (Ljung-Box p)", &|s| {
        let w = &s["residual_tests"]["whiteness"];
        let white = match w["white"].as_bool() {
            Some(true) => "yes",
            Some(false) => "no",
            None => MISSING,
        };
        cell(format!("{white} (p = {})", number(&w["p_value"])))
    }));
    for (k, against) in items(&b["residual_tests"]["structure"]).iter().enumerate() {
        let label = format!(
            "mean residual against {} (F test p)",
            text(&against["against"])
        );
        t.row(row(&label, &|s| {
            num_cell(&s["residual_tests"]["structure"][k]["p_value"])
        }));
    }
    let h = page.section("models", "Baseline and extended model on the held-out data");
    h.table(&t);
    page.end();
}

fn candidates(page: &mut Page, r: &Value) {
    let selected: Vec<String> = items(&r["findings"])
        .iter()
        .chain(items(&r["partial_findings"]).iter())
        .map(|f| text(&f["effect"]))
        .collect();
    let mut t = Table::new(&[
        "effect",
        "variant",
        "held-out ΔBIC, equation error",
        "held-out ΔBIC, output error",
        "ω RMS with it (rad/s)",
        "selected",
        "note",
    ]);
    for c in items(&r["candidates"]) {
        let effect = text(&c["effect"]);
        let chosen = if selected.contains(&effect) {
            "yes"
        } else {
            ""
        };
        t.row(vec![
            cell(effect),
            cell(c["variant"].as_str().unwrap_or("")),
            num_cell(&c["delta_bic"]),
            num_cell(&c["delta_bic_output"]),
            num_cell(&c["omega_rms"]),
            cell(chosen),
            wide_cell(c["note"].as_str().unwrap_or("")),
        ]);
    }
    let crit = &r["criterion"];
    let h = page.section("candidates", "Candidates against the baseline");
    h.table(&t);
    h.para(
        "note",
        &format!(
            "Criterion (a candidate pays below ΔBIC {}, confounded within {}): {}",
            number(&crit["threshold"]),
            number(&crit["confound_margin"]),
            text(&crit["statement"])
        ),
    );
    page.end();
}

fn data(page: &mut Page, r: &Value) {
    let mut t = Table::new(&["trace", "role", "samples", "span (s)"]);
    let mut notes = Vec::new();
    for p in items(&r["data"]) {
        let span = &p["span_s"];
        t.row(vec![
            cell(text(&p["name"])),
            cell(text(&p["role"])),
            num_cell(&p["samples"]),
            cell(format!("{} – {}", number(&span[0]), number(&span[1]))),
        ]);
        for n in texts(&p["notes"]) {
            notes.push(format!("{}: {n}", text(&p["name"])));
        }
    }
    let h = page.section("data", "Data and preprocessing");
    h.table(&t);
    h.list("notes", &notes);
    let remarks = texts(&r["notes"]);
    if !remarks.is_empty() {
        h.element("h3", "", "Notes");
        h.list("notes", &remarks);
    }
    h.table(&key_values(&[(
        "wall time of the diagnosis",
        elapsed(&r["elapsed_s"]),
    )]));
    page.end();
}

#[cfg(test)]
mod tests {
    use super::separation;
    use serde_json::json;

    /// A designed proposal quotes its expected delta BIC beside the best menu profile's; an
    /// older report's menu proposal its likeness there; an inseparable group says so.
    #[test]
    fn the_separating_input_is_told_with_its_evidence() {
        let designed = json!({"input": "sines:offset=0.1,freqs=1,amps=0.2,phases=0",
            "chosen": "designed", "likeness_here": 0.9998, "likeness_there": 0.9997,
            "separable": true, "delta_bic": 78.55, "menu_input": "multisine:amp=0.4",
            "menu_delta_bic": 31.07, "inseparable": []});
        let s = separation(&designed);
        assert!(s.contains("sines:offset=0.1"), "{s}");
        assert!(s.contains("designed") && s.contains("78.5"), "{s}");
        assert!(s.contains("multisine:amp=0.4") && s.contains("31.0"), "{s}");
        let old = json!({"input": "multisine:amp=0.8", "likeness_here": 1.0,
            "likeness_there": 0.799, "separable": true});
        assert!(
            separation(&old).contains("0.799 there"),
            "{}",
            separation(&old)
        );
        let none = json!({"separable": false, "likeness_here": 1.0, "likeness_there": 1.0});
        assert!(separation(&none).starts_with("none: each imitates the others"));
    }
}
