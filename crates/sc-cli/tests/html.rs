//! `--html FILE` of `sc diagnose` and `sc identify`: one self-contained page beside the JSON,
//! with the figures inline, written atomically (no temporary file left, an existing page
//! replaced), and its JSON on standard output when there is no `--out`.
//! (Refusals of an input or of the `--out` file: tests/hardening.rs; the page in a browser:
//! tests/python/test_html.py.)

mod common;

use std::path::{Path, PathBuf};

use common::{assert_dir_holds, path_str, sc, stderr};

fn data(file: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../data")
        .join(file)
}

fn check_page(page: &str, title: &str, figures: usize) {
    assert!(page.starts_with("<!DOCTYPE html>"), "{}", &page[..100]);
    assert!(page.contains(&format!("<title>{title}</title>")), "{title}");
    assert!(page.contains("id=\"verdict\""));
    // Each figure twice: the wide layout and the narrow one that a phone shows.
    assert_eq!(page.matches("<figure id=\"fig-").count(), figures);
    assert_eq!(page.matches("<svg").count(), 2 * figures);
    assert_eq!(
        page.matches("<svg role=\"img\" aria-label=").count(),
        2 * figures
    );
    assert_eq!(page.matches(" class=\"narrow\" ").count(), figures);
    assert_eq!(page.matches("<script").count(), 1);
    let bare = page.replace("xmlns=\"http://www.w3.org/2000/svg\"", "");
    assert!(!bare.contains("http://") && !bare.contains("https://"));
}

#[test]
fn diagnose_html_beside_the_report() {
    let dir = tempfile::tempdir().unwrap();
    let (out, html) = (dir.path().join("r.json"), dir.path().join("r.html"));
    std::fs::write(&html, "old page").unwrap();
    let run = sc(&[
        "diagnose",
        path_str(&data("paper_story.csv")),
        "--out",
        path_str(&out),
        "--html",
        path_str(&html),
    ]);
    let err = stderr(&run);
    assert!(run.status.success(), "{err}");
    assert!(
        err.contains(&format!("html report written to {}", html.display())),
        "{err}"
    );
    assert_dir_holds(dir.path(), &["r.html", "r.json"]);
    let page = std::fs::read_to_string(&html).unwrap();
    check_page(&page, "sc diagnose: slider-crank", 4);
    for text in [
        "Effects found",
        "crank_viscous_damping",
        "id=\"fig-compare\"",
    ] {
        assert!(page.contains(text), "{text}");
    }
}

#[test]
fn identify_html_of_both_kinds() {
    let dir = tempfile::tempdir().unwrap();
    let html = dir.path().join("fit.html");
    let run = sc(&[
        "identify",
        "--no-progress",
        path_str(&data("paper_sec52.csv")),
        "--html",
        path_str(&html),
    ]);
    assert!(run.status.success(), "{}", stderr(&run));
    let json: serde_json::Value = serde_json::from_slice(&run.stdout).unwrap();
    assert!(
        json["estimate"]["m1"].is_number(),
        "the JSON still goes to stdout"
    );
    let page = std::fs::read_to_string(&html).unwrap();
    check_page(&page, "sc identify: slider-crank", 1);
    assert!(page.contains("id=\"fig-identify_compare\"") && page.contains("m1 = "));

    let html = dir.path().join("axis.html");
    let run = sc(&[
        "identify",
        "--mechanism",
        "axis",
        path_str(&data("emps/emps_estimation.csv")),
        "--out",
        path_str(&dir.path().join("axis.json")),
        "--html",
        path_str(&html),
    ]);
    assert!(run.status.success(), "{}", stderr(&run));
    let page = std::fs::read_to_string(&html).unwrap();
    check_page(&page, "sc identify: axis", 1);
    assert!(page.contains("force u (N)") && page.contains("f_c (N)"));
    assert_dir_holds(dir.path(), &["axis.html", "axis.json", "fit.html"]);
}
