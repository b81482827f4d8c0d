//! The gate for SVG text going into a page raw: [`checked`] accepts only well-formed SVG made
//! of plotters' drawing elements (balanced tags, quoted attributes), with no event handler,
//! link or script, and labels it for screen readers.

use super::markup::escape;

/// The elements a plotters figure is made of.
const ELEMENTS: &[&str] = &[
    "svg", "g", "rect", "circle", "ellipse", "line", "polyline", "polygon", "path", "text", "defs",
    "clipPath", "title", "desc",
];

/// `svg` checked ([`check`]) with `role="img"` and `aria-label="label"` added to its root,
/// and `class="class"` when given.
pub fn checked(svg: &str, label: &str, class: Option<&str>) -> Result<String, String> {
    check(svg)?;
    let svg = svg.trim();
    let rest = svg
        .strip_prefix("<svg")
        .ok_or_else(|| "the figure does not start with <svg".to_string())?;
    let class = class.map_or(String::new(), |c| format!(" class=\"{}\"", escape(c)));
    Ok(format!(
        "<svg role=\"img\" aria-label=\"{}\"{class}{rest}",
        escape(label)
    ))
}

/// Check that `svg` is one `<svg>` element of [`ELEMENTS`], tags balanced, every attribute
/// quoted and none an event handler (`on...`), a link (`href`) or a `javascript:` value.
pub fn check(svg: &str) -> Result<(), String> {
    let mut stack: Vec<&str> = Vec::new();
    let mut roots = 0;
    let mut rest = svg.trim();
    if !rest.starts_with("<svg") {
        return Err("the figure does not start with <svg".into());
    }
    while let Some(start) = rest.find('<') {
        if stack.is_empty() && !rest[..start].trim().is_empty() {
            return Err("text outside the <svg> element".into());
        }
        let after = &rest[start + 1..];
        let end = after
            .find('>')
            .ok_or_else(|| "an unterminated tag".to_string())?;
        let tag = &after[..end];
        rest = &after[end + 1..];
        if let Some(name) = tag.strip_prefix('/') {
            let name = name.trim();
            match stack.pop() {
                Some(open) if open == name => {}
                other => {
                    return Err(format!(
                        "</{name}> closes {}",
                        other.map_or("nothing".to_string(), |o| format!("<{o}>"))
                    ))
                }
            }
            continue;
        }
        let (body, self_closing) = match tag.strip_suffix('/') {
            Some(b) => (b, true),
            None => (tag, false),
        };
        let name_end = body.find(|c: char| c.is_whitespace()).unwrap_or(body.len());
        let name = &body[..name_end];
        if !ELEMENTS.contains(&name) {
            return Err(format!("the element <{name}> is not allowed in a figure"));
        }
        if name == "svg" && stack.is_empty() {
            roots += 1;
        }
        check_attributes(name, &body[name_end..])?;
        if !self_closing {
            stack.push(name);
        }
    }
    if !rest.trim().is_empty() {
        return Err("text after the <svg> element".into());
    }
    match (stack.last(), roots) {
        (Some(open), _) => Err(format!("<{open}> is not closed")),
        (None, 1) => Ok(()),
        (None, n) => Err(format!("{n} root elements, expected one <svg>")),
    }
}

/// Check the attributes ` name="value" ...` of an element.
fn check_attributes(element: &str, mut attrs: &str) -> Result<(), String> {
    loop {
        attrs = attrs.trim_start();
        if attrs.is_empty() {
            return Ok(());
        }
        let eq = attrs
            .find('=')
            .ok_or_else(|| format!("<{element}>: an attribute without a value"))?;
        let name = attrs[..eq].trim();
        let lower = name.to_ascii_lowercase();
        if name.is_empty()
            || !name
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || matches!(c, '-' | ':' | '_'))
        {
            return Err(format!("<{element}>: a malformed attribute name `{name}`"));
        }
        if lower.starts_with("on") || lower.contains("href") {
            return Err(format!(
                "<{element}>: the attribute `{name}` is not allowed"
            ));
        }
        let value = &attrs[eq + 1..];
        let quote = value
            .chars()
            .next()
            .filter(|c| *c == '"' || *c == '\'')
            .ok_or_else(|| format!("<{element}>: the attribute `{name}` is not quoted"))?;
        let close = value[1..]
            .find(quote)
            .ok_or_else(|| format!("<{element}>: the attribute `{name}` is not closed"))?;
        let text = &value[1..1 + close];
        if text.to_ascii_lowercase().contains("javascript:") {
            return Err(format!("<{element}>: a script in the attribute `{name}`"));
        }
        attrs = &value[close + 2..];
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn html_svg_gate_accepts_plotters_output_and_labels_it() {
        let svg = "<svg width=\"10\" height=\"5\" viewBox=\"0 0 10 5\" xmlns=\"http://www.w3.org/2000/svg\">\n<rect x=\"0\" y=\"0\" width=\"10\" height=\"5\" fill=\"#FFFFFF\"/>\n<text x=\"1\" y=\"2\">a &lt;b&gt;</text>\n</svg>\n";
        let out = checked(svg, "a \"figure\"", None).unwrap();
        assert!(out.starts_with("<svg role=\"img\" aria-label=\"a &quot;figure&quot;\" width="));
        check(&out).unwrap();
        let out = checked(svg, "f", Some("narrow")).unwrap();
        assert!(out.starts_with("<svg role=\"img\" aria-label=\"f\" class=\"narrow\" width="));
        check(&out).unwrap();
    }

    #[test]
    fn html_svg_gate_refuses_scripts_and_malformed_svg() {
        for bad in [
            "<svg><script>alert(1)</script></svg>",
            "<svg onload=\"alert(1)\"></svg>",
            "<svg><a href=\"javascript:alert(1)\"></a></svg>",
            "<svg><g xlink:href=\"x\"></g></svg>",
            "<svg><rect fill=\"javascript:x\"/></svg>",
            "<svg><g></svg>",
            "<svg></svg><svg></svg>",
            "<svg><g>",
            "<svg><rect x=1/></svg>",
            "<svg></svg><img src=x>",
            "text<svg></svg>",
            "<svg><text>a</g></svg>",
            "<div></div>",
        ] {
            assert!(check(bad).is_err(), "{bad}");
        }
    }
}
