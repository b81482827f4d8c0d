//! Building HTML safely: every text goes through [`escape`]; the only markup added raw is this
//! crate's own (tags, constant CSS and script) and SVG checked by [`super::svg::checked`].
//! Helpers read a report's JSON leniently (a missing or null field shows as a dash) and format
//! numbers for a person.

use std::fmt::Write as _;

use serde_json::Value;

/// What a missing, null or non-finite value shows as.
pub const MISSING: &str = "—";

/// `text` with `&`, `<`, `>`, `"` and `'` replaced by character references: safe as element
/// content and as a quoted attribute value.
pub fn escape(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    for c in text.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&#39;"),
            c => out.push(c),
        }
    }
    out
}

/// An HTML fragment under construction.
#[derive(Debug, Default)]
pub struct Html {
    out: String,
}

impl Html {
    pub fn new() -> Html {
        Html::default()
    }

    /// Add trusted markup: only this crate's own constant tags and attributes.
    pub fn raw(&mut self, markup: &str) -> &mut Html {
        self.out.push_str(markup);
        self
    }

    /// Add `text`, escaped.
    pub fn text(&mut self, text: &str) -> &mut Html {
        self.out.push_str(&escape(text));
        self
    }

    /// `<tag class="class">text</tag>` with `text` escaped (no class when empty).
    pub fn element(&mut self, tag: &str, class: &str, text: &str) -> &mut Html {
        self.open(tag, class).text(text).close(tag)
    }

    /// `<tag class="class">` (no class when empty).
    pub fn open(&mut self, tag: &str, class: &str) -> &mut Html {
        if class.is_empty() {
            let _ = write!(self.out, "<{tag}>");
        } else {
            let _ = write!(self.out, "<{tag} class=\"{}\">", escape(class));
        }
        self
    }

    pub fn close(&mut self, tag: &str) -> &mut Html {
        let _ = write!(self.out, "</{tag}>");
        self
    }

    /// A section with an id (for the table of contents) and a heading.
    pub fn section(&mut self, id: &str, heading: &str) -> &mut Html {
        let _ = write!(self.out, "<section id=\"{}\">", escape(id));
        self.element("h2", "", heading)
    }

    /// A paragraph of escaped text.
    pub fn para(&mut self, class: &str, text: &str) -> &mut Html {
        self.element("p", class, text)
    }

    /// A bulleted list of escaped items (nothing when empty).
    pub fn list<S: AsRef<str>>(&mut self, class: &str, items: &[S]) -> &mut Html {
        if items.is_empty() {
            return self;
        }
        self.open("ul", class);
        for item in items {
            self.element("li", "", item.as_ref());
        }
        self.close("ul")
    }

    /// A table, scrolling horizontally inside its own box on a narrow screen.
    pub fn table(&mut self, table: &Table) -> &mut Html {
        if table.class.is_empty() {
            self.raw("<div class=\"scroll\"><table>");
        } else {
            self.raw(&format!(
                "<div class=\"scroll\"><table class=\"{}\">",
                escape(table.class)
            ));
        }
        if let Some(caption) = &table.caption {
            self.element("caption", "", caption);
        }
        self.raw("<thead><tr>");
        for h in &table.head {
            self.element("th", "", h);
        }
        self.raw("</tr></thead><tbody>");
        for row in &table.rows {
            self.raw("<tr>");
            for cell in row {
                self.element("td", cell.class(), &cell.text);
            }
            self.raw("</tr>");
        }
        self.raw("</tbody></table></div>")
    }

    pub fn finish(self) -> String {
        self.out
    }
}

/// A table cell: text, and its class: `num` for a number (right-aligned, not wrapped), `wide`
/// for a long text (kept readable on a narrow screen: the table scrolls instead).
#[derive(Debug, Clone, PartialEq)]
pub struct Cell {
    pub text: String,
    pub class: &'static str,
}

impl Cell {
    fn class(&self) -> &'static str {
        self.class
    }
}

/// A text cell.
pub fn cell(text: impl Into<String>) -> Cell {
    Cell {
        text: text.into(),
        class: "",
    }
}

/// A cell of long text (a list of estimates, a note).
pub fn wide_cell(text: impl Into<String>) -> Cell {
    Cell {
        text: text.into(),
        class: "wide",
    }
}

/// A number cell from a JSON value ([`number`]).
pub fn num_cell(v: &Value) -> Cell {
    Cell {
        text: number(v),
        class: "num",
    }
}

/// A table: header, rows of cells, an optional caption, a class (`kv` for the two-column
/// tables of [`key_values`], whose values wrap anywhere on a narrow screen).
#[derive(Debug, Clone, Default)]
pub struct Table {
    pub class: &'static str,
    pub caption: Option<String>,
    pub head: Vec<String>,
    pub rows: Vec<Vec<Cell>>,
}

impl Table {
    pub fn new(head: &[&str]) -> Table {
        Table {
            class: "",
            caption: None,
            head: head.iter().map(|h| h.to_string()).collect(),
            rows: Vec::new(),
        }
    }

    pub fn row(&mut self, cells: Vec<Cell>) -> &mut Table {
        self.rows.push(cells);
        self
    }
}

/// A two-column table of (quantity, value) pairs.
pub fn key_values(rows: &[(&str, String)]) -> Table {
    let mut t = Table::new(&["quantity", "value"]);
    t.class = "kv";
    for (k, v) in rows {
        t.row(vec![cell(*k), cell(v.clone())]);
    }
    t
}

// ---------------------------------------------------------------------------------------------
// Reading the report's JSON
// ---------------------------------------------------------------------------------------------

/// The array at `v` (empty when absent or not an array).
pub fn items(v: &Value) -> &[Value] {
    v.as_array().map_or(&[], Vec::as_slice)
}

/// The string at `v`, or a string form of a number or bool; [`MISSING`] otherwise.
pub fn text(v: &Value) -> String {
    match v {
        Value::String(s) => s.clone(),
        Value::Number(_) => number(v),
        Value::Bool(b) => b.to_string(),
        _ => MISSING.to_string(),
    }
}

/// The strings of an array (non-strings shown by [`text`]).
pub fn texts(v: &Value) -> Vec<String> {
    items(v).iter().map(text).collect()
}

/// A number for a person: integers as they are, else 4 significant digits, in scientific
/// notation below 1e-3 and from 1e5 in magnitude; [`MISSING`] for a non-number.
pub fn number(v: &Value) -> String {
    if let Some(i) = v.as_i64() {
        return i.to_string();
    }
    match v.as_f64() {
        Some(x) => format_f64(x),
        None => MISSING.to_string(),
    }
}

/// [`number`] of an `f64`.
pub fn format_f64(x: f64) -> String {
    if !x.is_finite() {
        return MISSING.to_string();
    }
    if x == 0.0 {
        return "0".to_string();
    }
    let a = x.abs();
    if !(1e-3..1e5).contains(&a) {
        let s = format!("{x:.3e}");
        // 1.230e-4 -> 1.23e-4
        return match s.split_once('e') {
            Some((m, e)) if m.contains('.') => {
                format!("{}e{e}", m.trim_end_matches('0').trim_end_matches('.'))
            }
            _ => s,
        };
    }
    let decimals = (3 - a.log10().floor() as i32).clamp(0, 6) as usize;
    let s = format!("{x:.decimals$}");
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    }
}

/// "value ± stderr" (the stderr with 2 significant digits), or the value alone.
pub fn with_stderr(value: &Value, stderr: &Value) -> String {
    match stderr.as_f64().filter(|s| s.is_finite()) {
        Some(s) => format!("{} ± {}", number(value), format_f64(round_sig(s, 2))),
        None => number(value),
    }
}

/// `name = value ± stderr` for every entry of `estimates`, the standard errors by the same
/// names in `stderr`, joined by ", ".
pub fn estimates_inline(estimates: &Value, stderr: &Value) -> String {
    entries(estimates)
        .into_iter()
        .map(|(k, v)| format!("{k} = {}", with_stderr(v, &stderr[k])))
        .collect::<Vec<_>>()
        .join(", ")
}

/// A length in m as µm (null when not a number).
pub fn micro(v: &Value) -> Value {
    v.as_f64().map_or(Value::Null, |x| Value::from(x * 1e6))
}

fn round_sig(x: f64, digits: i32) -> f64 {
    if x == 0.0 || !x.is_finite() {
        return x;
    }
    let p = 10f64.powi(digits - 1 - x.abs().log10().floor() as i32);
    (x * p).round() / p
}

/// "before → after" of two numbers.
pub fn before_after(before: &Value, after: &Value) -> String {
    format!("{} → {}", number(before), number(after))
}

/// The name/value pairs of an object, in order.
pub fn entries(v: &Value) -> Vec<(&str, &Value)> {
    v.as_object()
        .map(|m| m.iter().map(|(k, v)| (k.as_str(), v)).collect())
        .unwrap_or_default()
}

#[cfg(test)]
mod tests {
    use serde_json::json;

    use super::*;

    #[test]
    fn html_escape_covers_the_five_characters() {
        assert_eq!(
            escape(r#"<a href="x" onclick='y'>&</a>"#),
            "&lt;a href=&quot;x&quot; onclick=&#39;y&#39;&gt;&amp;&lt;/a&gt;"
        );
        let mut h = Html::new();
        h.element("td", "a\"b", "<script>");
        assert_eq!(h.finish(), "<td class=\"a&quot;b\">&lt;script&gt;</td>");
    }

    #[test]
    fn html_numbers_for_a_person() {
        assert_eq!(format_f64(0.0003143871884562678), "3.144e-4");
        assert_eq!(format_f64(0.8082317785164335), "0.8082");
        assert_eq!(format_f64(73.05126351148704), "73.05");
        assert_eq!(format_f64(-850.0516471694077), "-850.1");
        assert_eq!(format_f64(2.0e6), "2e6");
        assert_eq!(format_f64(1.0), "1");
        assert_eq!(format_f64(f64::NAN), MISSING);
        assert_eq!(number(&json!(53)), "53");
        assert_eq!(number(&json!(null)), MISSING);
        assert_eq!(number(&json!("x")), MISSING);
        assert_eq!(
            with_stderr(&json!(0.000314387), &json!(5.5449e-7)),
            "3.144e-4 ± 5.5e-7"
        );
        assert_eq!(with_stderr(&json!(1.5), &json!(null)), "1.5");
        assert_eq!(text(&json!(true)), "true");
    }
}
