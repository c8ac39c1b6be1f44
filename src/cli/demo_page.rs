//! The demo's page: `index.html` beside `report.json`, with each stage's figures (from the
//! report) and its pictures ([`super::demo_pictures`], drawn by the renderer of the thesis's
//! section 2.5). Plain HTML and CSS, no scripts, and only relative links to the pictures,
//! so the output folder can be moved or served as it is.

use std::fmt::Write as _;
use std::path::Path;

use serde_json::Value;

/// The stages in the page's order: the report's key, and a title.
const STAGES: [(&str, &str); 5] = [
    ("models", "1. The bundled models"),
    (
        "mls_projection",
        "2. MLS projection of the bunny (thesis 2.2)",
    ),
    (
        "resampling",
        "3. Down- and up-sampling of the bunny (thesis 2.3–2.4)",
    ),
    (
        "denoising",
        "4. Bilateral denoising of a noisy fandisk (thesis 4.2)",
    ),
    (
        "progressive",
        "5. Progressive point set surface of the bunny (thesis chapter 3)",
    ),
];

const STYLE: &str = "body{font-family:sans-serif;margin:2em auto;max-width:70em;color:#222;\
background:#fafafa}h1{font-size:1.6em}h2{margin-top:2em;border-bottom:1px solid #ccc}\
figure{display:inline-block;margin:0 1em 1em 0;vertical-align:top}\
figure img{display:block;border:1px solid #ccc;max-width:100%}\
figcaption{font-size:.85em;max-width:48em}table{border-collapse:collapse;font-size:.85em;\
margin:.5em 0}td,th{border:1px solid #ddd;padding:.15em .5em;text-align:left;\
vertical-align:top}th{background:#eee;font-weight:normal}\
.row{display:flex;flex-wrap:wrap;gap:1em;align-items:flex-start}";

/// `text` with `&`, `<`, `>` and `"` escaped.
fn escape(text: &str) -> String {
    text.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// A number as the page shows it: integers whole, others to four significant digits.
fn number(n: &serde_json::Number) -> String {
    match (n.as_i64(), n.as_f64()) {
        (Some(i), _) => i.to_string(),
        (None, Some(0.0)) => "0".into(),
        (None, Some(x)) if x.abs() < 1e-3 || x.abs() >= 1e6 => format!("{x:.3e}"),
        (None, Some(x)) => {
            let digits = (3 - x.abs().log10().floor() as i32).clamp(0, 6) as usize;
            format!("{x:.digits$}")
        }
        _ => n.to_string(),
    }
}

/// `value` as HTML: objects as tables of their fields, arrays of scalars as lists, arrays
/// of objects as a row of tables.
fn figures(value: &Value, out: &mut String) {
    match value {
        Value::Object(fields) => {
            out.push_str("<table>");
            for (key, v) in fields {
                let _ = write!(out, "<tr><th>{}</th><td>", escape(key));
                figures(v, out);
                out.push_str("</td></tr>");
            }
            out.push_str("</table>");
        }
        Value::Array(items) if items.iter().all(|v| !v.is_object() && !v.is_array()) => {
            for (i, v) in items.iter().enumerate() {
                if i > 0 {
                    out.push_str(", ");
                }
                figures(v, out);
            }
        }
        Value::Array(items) => {
            out.push_str("<div class=\"row\">");
            items.iter().for_each(|v| figures(v, out));
            out.push_str("</div>");
        }
        Value::Number(n) => out.push_str(&number(n)),
        Value::String(s) => out.push_str(&escape(s)),
        Value::Bool(b) => out.push_str(if *b { "yes" } else { "no" }),
        Value::Null => out.push_str("n/a"),
    }
}

/// The page of `report` (the demo's report, as JSON, with its `pictures`).
pub fn page(report: &Value) -> String {
    let mut out = String::new();
    let _ = write!(
        out,
        "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">\
         <title>pss demo</title><style>{STYLE}</style></head><body>\n\
         <h1>pss demo: point set surfaces on the bundled data</h1>\n\
         <p>Each stage's figures, as in <a href=\"report.json\">report.json</a>, and its \
         pictures, drawn by the project's software renderer (thesis 2.5).</p>\n"
    );
    for (key, title) in STAGES {
        let _ = writeln!(out, "<section id=\"{key}\"><h2>{}</h2>", escape(title));
        if let Some(Value::Array(pictures)) = report.pointer(&format!("/pictures/{key}")) {
            for p in pictures {
                let file = p.get("file").and_then(Value::as_str).unwrap_or_default();
                let caption = p.get("caption").and_then(Value::as_str).unwrap_or_default();
                let _ = writeln!(
                    out,
                    "<figure><img src=\"{}\" alt=\"{}\"><figcaption>{}</figcaption></figure>",
                    escape(file),
                    escape(caption),
                    escape(caption)
                );
            }
        }
        if let Some(v) = report.get(key) {
            figures(v, &mut out);
        }
        out.push_str("</section>\n");
    }
    out.push_str("</body></html>\n");
    out
}

/// Writes `dir/index.html` for `report`, through a temporary file renamed into place.
pub fn write(dir: &Path, report: &Value) -> Result<std::path::PathBuf, String> {
    let path = dir.join("index.html");
    pss_io::write_file_atomically(&path, page(report).as_bytes()).map_err(|e| e.to_string())?;
    Ok(path)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_page_escapes_and_links_the_pictures() {
        let report = serde_json::json!({
            "models": [{"name": "a<b", "points": 3}],
            "pictures": {"models": [{"file": "x.png", "caption": "x & y"}]},
        });
        let html = page(&report);
        assert!(html.contains("<img src=\"x.png\" alt=\"x &amp; y\">"));
        assert!(html.contains("a&lt;b"));
        assert!(!html.contains("<script"));
    }

    #[test]
    fn numbers_keep_four_significant_digits() {
        let n = |x: f64| number(&serde_json::Number::from_f64(x).unwrap());
        assert_eq!(n(8.72345), "8.723");
        assert_eq!(n(123.456), "123.5");
        assert_eq!(n(0.0001234), "1.234e-4");
        assert_eq!(n(0.0), "0");
    }
}
