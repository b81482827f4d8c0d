//! The pages of real results (tests/fixtures: `sc diagnose data/paper_story.csv`, the EMPS
//! axis diagnosis, `sc identify` of both kinds): every section present, the figures well-formed
//! SVG, text escaped wherever a report carries it, nothing loaded from elsewhere.

use serde_json::Value;

use super::*;
use crate::plots::identify::{AxisPiece, CrankPiece};

const HOSTILE: &str = "<script>alert('x')</script><img src=x onerror=alert(1)>&amp;\"";

fn fixture(name: &str) -> Value {
    let text = match name {
        "diagnose" => include_str!("../../tests/fixtures/diagnose.json"),
        "axis_diagnose" => include_str!("../../tests/fixtures/axis_diagnose.json"),
        "axis_diagnose_closed_loop" => {
            include_str!("../../tests/fixtures/axis_diagnose_closed_loop.json")
        }
        "identify" => include_str!("../../tests/fixtures/identify.json"),
        "axis_identify" => include_str!("../../tests/fixtures/axis_identify.json"),
        "axis_identify_didim" => include_str!("../../tests/fixtures/axis_identify_didim.json"),
        _ => unreachable!(),
    };
    serde_json::from_str(text).unwrap()
}

/// Every `<svg>...</svg>` of a page.
fn svgs_of(page: &str) -> Vec<&str> {
    let mut out = Vec::new();
    let mut rest = page;
    while let Some(start) = rest.find("<svg") {
        let end = rest[start..].find("</svg>").expect("an <svg> is closed") + start + 6;
        out.push(&rest[start..end]);
        rest = &rest[end..];
    }
    out
}

/// What every page must be: one document, the one script and style sheet, a CSP, no external
/// reference, the given section ids, well-formed figures.
fn check_page(page: &str, sections: &[&str], figures: usize) {
    assert!(page.starts_with("<!DOCTYPE html>"));
    assert!(page.trim_end().ends_with("</html>"));
    assert_eq!(page.matches("<script").count(), 1, "one script");
    assert_eq!(page.matches("<style").count(), 1, "one style sheet");
    assert!(page.contains("http-equiv=\"Content-Security-Policy\""));
    assert!(page.contains("name=\"viewport\""));
    // No external resource: the only URLs are the SVG namespace.
    let without_ns = page.replace("xmlns=\"http://www.w3.org/2000/svg\"", "");
    for needle in [
        "http://",
        "https://",
        "<img",
        "<link rel=\"stylesheet",
        "<iframe",
        "@import",
        "url(",
    ] {
        assert!(!without_ns.contains(needle), "{needle}");
    }
    for id in sections
        .iter()
        .chain(&["verdict", "summary", "parameters", "params-json"])
    {
        assert!(page.contains(&format!("id=\"{id}\"")), "section {id}");
    }
    // Each figure in both layouts: the wide one, then the narrow one of NARROW_WIDTH px.
    assert_eq!(
        page.matches("<figure id=\"fig-").count(),
        figures,
        "figures"
    );
    let svgs = svgs_of(page);
    assert_eq!(svgs.len(), 2 * figures, "two layouts per figure");
    for pair in svgs.chunks(2) {
        assert!(pair[0].contains("class=\"wide\""), "{}", &pair[0][..200]);
        assert!(pair[1].contains("class=\"narrow\""), "{}", &pair[1][..200]);
        let width = crate::plots::NARROW_WIDTH;
        assert!(pair[1].contains(&format!("viewBox=\"0 0 {width} ")));
    }
    for s in svgs {
        svg::check(s).unwrap();
        assert!(s.contains("viewBox=") && s.contains("role=\"img\""));
    }
    assert!(page.contains("<button class=\"copy\""));
}

/// The parameters block holds the JSON, escaped, that parses back to `params`.
fn check_params_block(page: &str, params: &Value) {
    let start = page.find("<pre id=\"params-json\">").unwrap() + 22;
    let end = start + page[start..].find("</pre>").unwrap();
    let text = page[start..end]
        .replace("&quot;", "\"")
        .replace("&#39;", "'")
        .replace("&lt;", "<")
        .replace("&gt;", ">")
        .replace("&amp;", "&");
    let back: Value = serde_json::from_str(&text).unwrap();
    assert_eq!(&back, params);
}

#[test]
fn html_diagnosis_page_has_every_section() {
    let r = fixture("diagnose");
    assert_eq!(ReportKind::of(&r).unwrap(), ReportKind::Diagnosis);
    let page = render(&r, &[]).unwrap();
    check_page(
        &page,
        &["findings", "models", "figures", "candidates", "data"],
        1,
    );
    check_params_block(&page, &r["extended"]["parameters"]);
    for text in [
        "Effects found",
        "crank_viscous_damping",
        "motor_coulomb_friction, torque_constant_error",
        "multisine:amp=0.8000,freqs=0.5;1;2;4,offset=0",
        "catalogue order (the data cannot rank them)",
        "id=\"fig-gain\"",
        "carries no curves",
        "paper_story.csv",
    ] {
        assert!(page.contains(text), "{text}");
    }
}

/// An `unexplained_residual` report names no cause: its page shows the effects added as
/// partial findings, says why, and draws them as selected in the gain chart.
#[test]
fn html_diagnosis_page_shows_partial_findings_under_an_unexplained_residual() {
    let mut r = fixture("diagnose");
    let found = r["findings"].take();
    r["partial_findings"] = found;
    r["findings"] = Value::Array(Vec::new());
    r["verdict"] = Value::from("unexplained_residual");
    let page = render(&r, &[]).unwrap();
    check_page(
        &page,
        &["findings", "models", "figures", "candidates", "data"],
        1,
    );
    for text in [
        "No effect is named as a cause",
        "crank_viscous_damping (partial finding)",
        "motor_coulomb_friction, torque_constant_error",
    ] {
        assert!(page.contains(text), "{text}");
    }
    assert!(!page.contains("No catalogue effect was selected."));
    let bars = gain_curves(&r).candidates;
    let damping = bars
        .iter()
        .find(|b| b.label == "crank_viscous_damping")
        .unwrap();
    assert!(damping.selected);
}

#[test]
fn html_diagnosis_page_with_curves_has_four_figures() {
    let r = fixture("diagnose");
    let mut curves = crate::plots::crank_fixtures::sample_curves();
    curves.holdout[0].name = HOSTILE.into();
    let mut figures = slider_svgs(&curves).unwrap();
    figures.sort_by_key(|s| s.stem != "gain");
    let page = render(&r, &figures).unwrap();
    check_page(
        &page,
        &["findings", "models", "figures", "candidates", "data"],
        4,
    );
    assert!(!page.contains("carries no curves"));
    let gain = page.find("id=\"fig-gain\"").unwrap();
    assert!(gain < page.find("id=\"fig-compare\"").unwrap());
    assert!(!page.contains("<script>alert"));
}

#[test]
fn html_render_with_curves_draws_every_figure_and_checks_the_kind() {
    let r = fixture("diagnose");
    let curves = crate::plots::crank_fixtures::sample_curves();
    let mut figures = slider_svgs(&curves).unwrap();
    figures.sort_by_key(|s| s.stem != "gain");
    let page = render_with_curves(&r, PageCurves::Diagnosis(&curves)).unwrap();
    assert_eq!(page, render(&r, &figures).unwrap());
    check_page(
        &page,
        &["findings", "models", "figures", "candidates", "data"],
        4,
    );
    for stem in ["gain", "compare", "residual_time", "residual_angle"] {
        assert!(page.contains(&format!("id=\"fig-{stem}\"")), "{stem}");
    }
    let axis = AxisCurves::default();
    let err = render_with_curves(&r, PageCurves::AxisDiagnosis(&axis)).unwrap_err();
    assert!(err.contains("not those of this report"), "{err}");
    let fit = fixture("identify");
    let err = render_with_curves(&fit, PageCurves::Diagnosis(&curves)).unwrap_err();
    assert!(err.contains("not those of this report"), "{err}");
    let pieces = IdentifyCurves::SliderCrank(vec![CrankPiece {
        name: "run.csv".into(),
        t: vec![0.0, 0.1, 0.2],
        theta_measured: vec![0.0, 0.1, 0.3],
        theta_model: vec![0.0, 0.1, 0.3],
        omega_measured: vec![1.0, 1.5, 2.0],
        omega_model: vec![1.0, 1.5, 2.0],
    }]);
    let page = render_with_curves(&fit, PageCurves::Identification(&pieces)).unwrap();
    assert!(page.contains("id=\"fig-identify_compare\"") && !page.contains("carries no curves"));
    assert_eq!(
        page,
        identification_page(&fit, Some(&pieces)).unwrap(),
        "the CLI's page"
    );
}

#[test]
fn html_axis_diagnosis_page_has_every_section() {
    let r = fixture("axis_diagnose");
    assert_eq!(ReportKind::of(&r).unwrap(), ReportKind::AxisDiagnosis);
    let page = render(&r, &[]).unwrap();
    check_page(
        &page,
        &[
            "findings",
            "ladder",
            "remaining",
            "figures",
            "candidates",
            "data",
        ],
        2,
    );
    check_params_block(&page, &r["parameters"]);
    for text in [
        "id=\"fig-axis_ladder\"",
        "id=\"fig-axis_residual_velocity\"",
        "inertia only",
        "Preprocessing (IDIM-LS)",
        "Reference model",
    ] {
        assert!(page.contains(text), "{text}");
    }
}

/// With the records' controller known (the EMPS report of `sc diagnose --mechanism axis
/// --reference data/emps/emps_closed_loop.json --added-drive pulses`), the page has the closed
/// loop: every rung's errors in µm and N, the three methods, and the choice with its reason.
#[test]
fn html_axis_diagnosis_page_shows_the_closed_loop() {
    let r = fixture("axis_diagnose_closed_loop");
    let page = render(&r, &[]).unwrap();
    check_page(
        &page,
        &["findings", "ladder", "closed-loop", "remaining", "figures"],
        2,
    );
    for text in [
        "Each model simulated under the records&#39; pd controller",
        "held-out RMS position error (µm)",
        "idim-iv",
        "didim",
        "Chosen: idim-ls.",
        "agree within 2 combined standard errors",
    ] {
        assert!(page.contains(text), "{text}");
    }
    // Without a controller there is no such section.
    assert!(!render(&fixture("axis_diagnose"), &[])
        .unwrap()
        .contains("id=\"closed-loop\""));
}

/// A DIDIM identification (`sc identify --method didim --params data/emps/emps_closed_loop.json`)
/// shows its iterations and the estimate's closed-loop errors; an IDIM-LS one without a
/// controller shows neither.
#[test]
fn html_axis_identification_page_shows_iterations_and_the_closed_loop() {
    let page = render(&fixture("axis_identify_didim"), &[]).unwrap();
    for text in [
        "DIDIM on 4883 moving samples",
        "converged in 4 iterations",
        "Iterations from the IDIM-LS start",
        "id=\"closed-loop\"",
        "the loop&#39;s tracking error, RMS (µm)",
    ] {
        assert!(page.contains(text), "{text}");
    }
    let plain = render(&fixture("axis_identify"), &[]).unwrap();
    assert!(!plain.contains("id=\"closed-loop\"") && !plain.contains("Iterations from"));
}

#[test]
fn html_identification_pages_have_every_section() {
    let r = fixture("identify");
    assert_eq!(ReportKind::of(&r).unwrap(), ReportKind::Identification);
    let t: Vec<f64> = (0..40).map(|i| 0.02 * i as f64).collect();
    let curves = IdentifyCurves::SliderCrank(vec![CrankPiece {
        name: HOSTILE.into(),
        t: t.clone(),
        theta_measured: t.clone(),
        theta_model: t.clone(),
        omega_measured: vec![1.0; t.len()],
        omega_model: vec![1.0; t.len()],
    }]);
    let page = identification_page(&r, Some(&curves)).unwrap();
    check_page(&page, &["estimates", "fit", "notes", "figures"], 1);
    check_params_block(&page, &r["parameters"]);
    assert!(page.contains("m1 = ") && page.contains("kg"));
    assert!(page.contains("id=\"fig-identify_compare\""));
    assert!(!page.contains("<script>alert"));
    let alone = render(&r, &[]).unwrap();
    check_page(&alone, &["estimates", "fit", "notes", "figures"], 0);
    assert!(alone.contains("sc identify --html"));

    let r = fixture("axis_identify");
    assert_eq!(ReportKind::of(&r).unwrap(), ReportKind::AxisIdentification);
    let curves = IdentifyCurves::Axis(vec![AxisPiece {
        name: "r.csv".into(),
        t: t.clone(),
        force_measured: t.clone(),
        force_model: t.clone(),
        residual: vec![0.0; t.len()],
    }]);
    let page = identification_page(&r, Some(&curves)).unwrap();
    check_page(&page, &["estimates", "fit", "data", "figures"], 1);
    check_params_block(&page, &r["parameters"]);
    assert!(page.contains("f_c (N)") && page.contains("idim-ls"));
}

/// Put `HOSTILE` into every string of `v` (keys of known objects stay).
fn poison(v: &mut Value) {
    match v {
        Value::String(s) => s.push_str(HOSTILE),
        Value::Array(a) => a.iter_mut().for_each(poison),
        Value::Object(o) => o.values_mut().for_each(poison),
        _ => {}
    }
}

#[test]
fn html_escapes_every_text_of_every_kind() {
    for name in [
        "diagnose",
        "axis_diagnose",
        "axis_diagnose_closed_loop",
        "identify",
        "axis_identify",
        "axis_identify_didim",
    ] {
        let mut r = fixture(name);
        let mechanism = r["mechanism"].clone();
        poison(&mut r);
        if !mechanism.is_null() {
            r["mechanism"] = mechanism;
        }
        // Hostile keys too, where a report has free-form ones.
        for key in ["/estimate", "/findings/0/parameters", "/ladder/0/estimates"] {
            if let Some(o) = r.pointer_mut(key).and_then(Value::as_object_mut) {
                o.insert(HOSTILE.into(), Value::from(1.0));
            }
        }
        let page = render(&r, &[]).unwrap();
        assert_eq!(page.matches("<script").count(), 1, "{name}");
        for bad in ["<img", "<script>alert"] {
            assert!(!page.contains(bad), "{name}: {bad}");
        }
        assert!(
            page.contains("&lt;script&gt;alert(&#39;x&#39;)&lt;/script&gt;"),
            "{name}"
        );
        for s in svgs_of(&page) {
            svg::check(s).unwrap();
        }
    }
}

#[test]
fn html_refuses_what_is_not_a_report_and_unsafe_figures() {
    for bad in [
        serde_json::json!([1, 2]),
        serde_json::json!({"a": 1}),
        Value::Null,
    ] {
        assert!(render(&bad, &[]).is_err(), "{bad}");
    }
    let r = fixture("identify");
    let evil = Svg {
        stem: "identify_compare",
        text: "<svg viewBox=\"0 0 1 1\"><script>alert(1)</script></svg>".into(),
        narrow: None,
    };
    let err = render(&r, &[evil]).unwrap_err();
    assert!(err.contains("not safe"), "{err}");
}

#[test]
fn html_csp_names_the_page_style_and_script() {
    let page = render(&fixture("identify"), &[]).unwrap();
    let policy = csp::policy(STYLE, SCRIPT);
    assert!(page.contains(&markup::escape(&policy)));
    assert!(policy.starts_with("default-src 'none'"));
    assert!(page.contains(&format!("<style>{STYLE}</style>")));
    assert!(page.contains(&format!("<script>{SCRIPT}</script>")));
}

/// The `font-size` values of an SVG's text, px in its own units, and its viewBox width.
fn font_sizes(svg: &str) -> (Vec<f64>, f64) {
    let sizes = svg
        .split("font-size=\"")
        .skip(1)
        .map(|rest| rest[..rest.find('"').unwrap()].parse::<f64>().unwrap())
        .collect();
    let vb = &svg[svg.find("viewBox=\"0 0 ").unwrap() + 13..];
    let width = vb[..vb.find(' ').unwrap()].parse().unwrap();
    (sizes, width)
}

/// Every figure's text reads at 9 CSS px or more wherever the page shows it: the narrow layout
/// from a 375 px phone on (shown about 331 px wide: the page's paddings and borders), the wide
/// one from 1031 px on (shown 1031 - 72 px wide at least), where the style sheet switches.
/// (tests/python/test_html.py measures the same in Chromium.)
#[test]
fn html_figure_text_reads_at_phone_and_desktop_widths() {
    let crank = crate::plots::crank_fixtures::sample_curves();
    let mut figures = slider_svgs(&crank).unwrap();
    figures.extend(axis_svgs(&AxisCurves::default(), &fixture("axis_diagnose"), true).unwrap());
    let pieces = IdentifyCurves::SliderCrank(vec![CrankPiece {
        name: "a rather long file name of a trace.csv".into(),
        t: vec![0.0, 0.1, 0.2],
        theta_measured: vec![0.0, 0.1, 0.3],
        theta_model: vec![0.0, 0.1, 0.3],
        omega_measured: vec![1.0, 1.5, 2.0],
        omega_model: vec![1.0, 1.5, 2.0],
    }]);
    figures.push(identify_svg(&pieces).unwrap());
    assert!(page::STYLE.contains("@media (max-width:1030px)"));
    for f in &figures {
        let narrow = f.narrow.as_deref().expect("a narrow layout");
        for (svg, shown, layout) in [(narrow, 331.0, "narrow"), (f.text.as_str(), 959.0, "wide")] {
            let (sizes, width) = font_sizes(svg);
            assert!(!sizes.is_empty(), "{} {layout}: no text", f.stem);
            let smallest = sizes.iter().copied().fold(f64::INFINITY, f64::min);
            let css = smallest * shown / width;
            assert!(
                css >= 9.0,
                "{} {layout}: {smallest} px of {width} show at {css:.2} px",
                f.stem
            );
        }
        let (_, width) = font_sizes(narrow);
        assert_eq!(width, f64::from(crate::plots::NARROW_WIDTH), "{}", f.stem);
    }
}
