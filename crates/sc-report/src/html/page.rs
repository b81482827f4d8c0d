//! The page around the sections: head (charset, viewport, the Content-Security-Policy of
//! [`super::csp`], title, the inline style sheet), header with the verdict, table of contents,
//! the figures, the parameters JSON with its copy button, footer and the one inline script.

use serde_json::Value;

use super::csp;
use super::markup::{escape, Html};
use super::svg;
use crate::plots::Svg;

/// The page's only style sheet. Narrow screens: tables scroll inside their own box, figures
/// scale to the width (`max-width: 100%`), long words (paths) wrap. A figure with a narrow
/// layout ([`Svg::narrow`]) shows it below 1030 px, where the wide one (1000 to 1200 px, its
/// smallest text 11.3 px) would scale its text below 9 px; the narrow one (400 px) reads at
/// 9 px and more from a 375 px phone up, and grows to at most 640 px.
pub const STYLE: &str = "\
*,*::before,*::after{box-sizing:border-box}\
html{-webkit-text-size-adjust:100%;text-size-adjust:100%}\
body{margin:0;background:#f4f5f7;color:#1c2128;font:16px/1.5 system-ui,-apple-system,\"Segoe UI\",Roboto,\"DejaVu Sans\",sans-serif}\
main{max-width:1120px;margin:0 auto;padding:16px}\
header,section,nav{background:#fff;border:1px solid #d9dde3;border-radius:8px;padding:12px 18px;margin:0 0 14px}\
h1{font-size:1.45rem;margin:.2em 0 .3em}h2{font-size:1.15rem;margin:.3em 0 .6em}h3{font-size:1rem;margin:1em 0 .4em}\
p,li,figcaption,caption{overflow-wrap:anywhere}td{overflow-wrap:break-word}\
.sub{color:#57606a;margin:0 0 .6em}\
.verdict{display:inline-block;margin:.2em 0 .6em;padding:.25em .8em;border-radius:999px;font-weight:700;background:#eaeef2}\
.verdict.effects_found{background:#dafbe1;color:#116329}\
.verdict.no_significant_effect{background:#ddf4ff;color:#0550ae}\
.verdict.unexplained_residual{background:#fff1c5;color:#7d4e00}\
.summary{margin:.3em 0}\
nav ul{display:flex;flex-wrap:wrap;gap:.3em 1.1em;margin:0;padding:0;list-style:none}\
a{color:#0969da}\
.scroll{overflow-x:auto;-webkit-overflow-scrolling:touch;max-width:100%;margin:.4em 0 .8em}\
table{border-collapse:collapse;font-size:.9rem;min-width:100%}\
caption{text-align:left;color:#57606a;padding:0 0 .3em}\
th,td{border-bottom:1px solid #e4e7eb;padding:.35em .6em;text-align:left;vertical-align:top}\
th{background:#f6f8fa}\
td:first-child{min-width:9em}td.wide{min-width:18em}table.kv td{overflow-wrap:anywhere}td.num{min-width:0;text-align:right;white-space:nowrap;font-variant-numeric:tabular-nums}\
figure{margin:.6em 0 1.4em}\
figure svg{display:block;width:100%;max-width:100%;height:auto;border:1px solid #e4e7eb;border-radius:4px;background:#fff}\
figure svg.narrow{display:none;max-width:640px;margin:0 auto}\
@media (max-width:1030px){figure svg.wide{display:none}figure svg.narrow{display:block}}\
figcaption{color:#57606a;font-size:.9rem;margin-top:.3em}\
.note{color:#57606a;font-size:.92rem}\
.notes li{margin:.2em 0}\
pre{overflow-x:auto;max-width:100%;background:#f6f8fa;border:1px solid #e4e7eb;border-radius:4px;padding:10px;font-size:.82rem;line-height:1.35}\
button.copy{font:inherit;padding:.3em .9em;border:1px solid #b7bec7;border-radius:6px;background:#f6f8fa;cursor:pointer}\
footer{color:#57606a;font-size:.85rem;text-align:center;padding:6px 0 18px}\
@media (max-width:600px){main{padding:8px}header,section,nav{padding:10px 12px}h1{font-size:1.25rem}table{font-size:.84rem}}\
";

/// The page's only script: the copy buttons (the clipboard API where the page may use it,
/// else a selected hidden text area and `execCommand('copy')`).
pub const SCRIPT: &str = "\
function scCopyFallback(t){var a=document.createElement('textarea');a.value=t;a.setAttribute('readonly','');\
a.style.position='fixed';a.style.top='0';a.style.opacity='0';document.body.appendChild(a);a.select();\
try{document.execCommand('copy')}catch(e){}document.body.removeChild(a)}\
document.querySelectorAll('button.copy').forEach(function(b){b.addEventListener('click',function(){\
var t=document.getElementById(b.getAttribute('data-target')).textContent;\
var done=function(){b.textContent='Copied';setTimeout(function(){b.textContent='Copy JSON'},1500)};\
if(navigator.clipboard&&window.isSecureContext){navigator.clipboard.writeText(t).then(done,function(){scCopyFallback(t);done()})}\
else{scCopyFallback(t);done()}})});";

/// A page being assembled.
pub struct Page {
    title: String,
    subtitle: String,
    verdict: Option<(String, String)>,
    summary: Option<String>,
    toc: Vec<(String, String)>,
    body: Html,
}

impl Page {
    /// A page titled `title`, with `subtitle` (what the page is of) under it.
    pub fn new(title: &str, subtitle: &str) -> Page {
        Page {
            title: title.to_string(),
            subtitle: subtitle.to_string(),
            verdict: None,
            summary: None,
            toc: Vec::new(),
            body: Html::new(),
        }
    }

    /// The verdict badge: its JSON value (for the colour) and its words.
    pub fn verdict(&mut self, value: &str, words: &str) {
        self.verdict = Some((value.to_string(), words.to_string()));
    }

    /// The paragraph under the verdict.
    pub fn summary(&mut self, text: &str) {
        self.summary = Some(text.to_string());
    }

    /// Open a section (listed in the table of contents); close it with [`Page::end`].
    pub fn section(&mut self, id: &str, heading: &str) -> &mut Html {
        self.toc.push((id.to_string(), heading.to_string()));
        self.body.section(id, heading)
    }

    /// The body, to add to the open section.
    pub fn html(&mut self) -> &mut Html {
        &mut self.body
    }

    pub fn end(&mut self) {
        self.body.raw("</section>");
    }

    /// A section of figures, each checked by [`svg::checked`], with its title and caption;
    /// `missing` (a note on figures that could not be drawn) under them.
    pub fn figures(&mut self, figures: &[Svg], missing: Option<&str>) -> Result<(), String> {
        if figures.is_empty() && missing.is_none() {
            return Ok(());
        }
        self.section("figures", "Figures");
        for f in figures {
            let (title, caption) = describe(f.stem);
            let unsafe_figure = |e| format!("the figure {} is not safe to inline: {e}", f.stem);
            let wide_class = f.narrow.as_ref().map(|_| "wide");
            let svg = svg::checked(&f.text, title, wide_class).map_err(unsafe_figure)?;
            let narrow = match &f.narrow {
                Some(text) => svg::checked(text, title, Some("narrow")).map_err(unsafe_figure)?,
                None => String::new(),
            };
            let h = self.html();
            h.raw(&format!("<figure id=\"fig-{}\">", escape(f.stem)));
            h.element("h3", "", title);
            h.raw(&svg).raw(&narrow);
            h.element("figcaption", "", caption).raw("</figure>");
        }
        if let Some(note) = missing {
            self.html().para("note", note);
        }
        self.end();
        Ok(())
    }

    /// The parameters section: `params` as pretty JSON with a copy button, `how` above it.
    pub fn parameters(&mut self, heading: &str, how: &str, params: &Value) {
        let json = serde_json::to_string_pretty(params).unwrap_or_else(|_| "null".into());
        let h = self.section("parameters", heading);
        h.para("", how);
        h.raw("<p><button class=\"copy\" type=\"button\" data-target=\"params-json\">Copy JSON</button></p>");
        h.raw("<pre id=\"params-json\">").text(&json).raw("</pre>");
        self.end();
    }

    /// The whole document.
    pub fn finish(self, footer: &str) -> String {
        let mut h = Html::new();
        h.raw("<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">");
        h.raw("<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">");
        h.raw(&format!(
            "<meta http-equiv=\"Content-Security-Policy\" content=\"{}\">",
            escape(&csp::policy(STYLE, SCRIPT))
        ));
        h.raw(&format!(
            "<meta name=\"generator\" content=\"sc {}\">",
            env!("CARGO_PKG_VERSION")
        ));
        // No favicon request.
        h.raw("<link rel=\"icon\" href=\"data:,\">");
        h.element("title", "", &self.title);
        h.raw("<style>")
            .raw(STYLE)
            .raw("</style></head>\n<body><main>");
        h.raw("<header>");
        h.element("h1", "", &self.title);
        h.para("sub", &self.subtitle);
        if let Some((value, words)) = &self.verdict {
            h.raw(&format!(
                "<p id=\"verdict\" class=\"verdict {}\">",
                escape(value)
            ));
            h.text(words).raw("</p>");
        }
        if let Some(summary) = &self.summary {
            h.raw("<p id=\"summary\" class=\"summary\">")
                .text(summary)
                .raw("</p>");
        }
        h.raw("</header>");
        if !self.toc.is_empty() {
            h.raw("<nav aria-label=\"Contents\"><ul>");
            for (id, heading) in &self.toc {
                h.raw(&format!("<li><a href=\"#{}\">", escape(id)))
                    .text(heading)
                    .raw("</a></li>");
            }
            h.raw("</ul></nav>");
        }
        h.raw(&self.body.finish());
        h.element("footer", "", footer);
        h.raw("</main><script>")
            .raw(SCRIPT)
            .raw("</script></body></html>\n");
        h.finish()
    }
}

/// A figure's title and caption, by its stem.
fn describe(stem: &str) -> (&'static str, &'static str) {
    match stem {
        "gain" => (
            "Gain ladder: held-out ΔBIC of each candidate effect",
            "Each catalogue effect fitted on top of the baseline and scored on the held-out \
             data (equation-error screen, signed log scale); negative pays, below the dashed \
             threshold it can be selected. Selected effects are outlined.",
        ),
        "compare" => (
            "Held-out prediction: measured vs baseline vs extended",
            "Crank angle θ (rad) and speed ω (rad/s) on the held-out data, measured against \
             the baseline and the extended model simulated from each piece's first measured \
             state.",
        ),
        "residual_time" => (
            "Equation-error residual against time",
            "The held-out equation error (N m) of the baseline and of the extended model.",
        ),
        "residual_angle" => (
            "Equation-error residual against crank angle",
            "The same residuals (N m) against the crank angle wrapped to [0, 2π): structure \
             here points at an angle-dependent effect.",
        ),
        "axis_ladder" => (
            "Gain ladder: the models from inertia only to the final one",
            "Each rung's held-out RMS force error (N, bars, with its ΔBIC against the rung \
             above) and RMS velocity error (m/s, simulated open loop from the measured force).",
        ),
        "axis_force" => (
            "Held-out force: measured vs inertia only vs final model",
            "The measured force (N) on the held-out records against the predictions, and the \
             final model's residual.",
        ),
        "axis_velocity" => (
            "Held-out velocity: measured vs final model",
            "The velocity from the preprocessing (m/s) against the final model simulated open \
             loop from the measured force, and their difference.",
        ),
        "axis_residual_velocity" => (
            "Force residual against velocity",
            "The held-out force residual (N) of inertia only and of the final model against \
             velocity (m/s), with the mean per velocity bin: a step at zero is Coulomb \
             friction, a slope viscous friction.",
        ),
        "axis_closed_loop" => (
            "Held-out closed loop: measured vs final model under the records' controller",
            "The final model simulated in closed loop, following each held-out record's \
             reference under its controller: the tracking error q − q_ref (µm) measured and \
             simulated and their difference (the position error), the force (N) measured and \
             simulated and their difference.",
        ),
        "identify_compare" => (
            "Measured vs identified model",
            "Each input record against the identified model (records placed end to end).",
        ),
        _ => ("Figure", ""),
    }
}
