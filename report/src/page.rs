//! The HTML document around the figures: head, style, a table of contents, sections.

use super::svg::{escape, FIGURE_STYLE};

/// Readable at 1400 px and printable; figures keep their drawn size and wrap. The rules
/// before the figures'.
const STYLE: &str = r#"
:root { --ink: #1b1f24; --muted: #57606a; --rule: #d0d7de; --accent: #0b5cad; }
* { box-sizing: border-box; }
body { font: 15px/1.45 "DejaVu Sans", "Segoe UI", Helvetica, Arial, sans-serif; color: var(--ink);
  margin: 0 auto; max-width: 1360px; padding: 0 24px 48px; background: #fff; }
header { border-bottom: 2px solid var(--accent); padding: 18px 0 10px; }
h1 { font-size: 26px; margin: 0 0 4px; }
h2 { font-size: 21px; margin: 34px 0 10px; border-bottom: 1px solid var(--rule); padding-bottom: 4px; }
h3 { font-size: 17px; margin: 26px 0 6px; }
nav { font-size: 14px; color: var(--muted); }
nav a { margin-right: 14px; }
a { color: var(--accent); text-decoration: none; }
a:hover { text-decoration: underline; }
p.note, figcaption { color: var(--muted); font-size: 13px; }
.badge { display: inline-block; padding: 1px 8px; border-radius: 10px; font-size: 13px; font-weight: bold; }
.badge.synthetic { background: #fff1c2; color: #7a4d00; }
.badge.pass { background: #dafbe1; color: #116329; }
.badge.fail { background: #ffebe9; color: #a40e26; }
table { border-collapse: collapse; font-size: 14px; margin: 6px 0 12px; }
th, td { border-bottom: 1px solid var(--rule); padding: 3px 10px 3px 0; text-align: left; vertical-align: top; }
td.num, th.num { text-align: right; font-variant-numeric: tabular-nums; }
code { font-size: 13px; background: #f3f4f6; padding: 0 3px; border-radius: 3px; word-break: break-all; }
.grid { display: flex; flex-wrap: wrap; gap: 6px 12px; align-items: flex-start; }
figure { margin: 4px 0; }
.user { border-top: 1px solid var(--rule); margin-top: 18px; }
.users-index { columns: 8; font-size: 13px; }
"#;

/// The page's rules after the figures' ([`FIGURE_STYLE`]): for print.
const PRINT_STYLE: &str = r#"@media print {
  body { max-width: none; padding: 0; font-size: 11px; }
  nav { display: none; }
  .user, figure, table { break-inside: avoid; }
  a { color: inherit; }
}
"#;

/// A page under construction: sections in order, each listed in the contents.
pub struct Page {
    title: String,
    contents: Vec<(String, String)>,
    body: String,
}

impl Page {
    pub fn new(title: &str) -> Page {
        Page {
            title: title.to_string(),
            contents: Vec::new(),
            body: String::new(),
        }
    }

    /// Appends a section with the anchor `id`; `html` is its already-escaped body.
    pub fn section(&mut self, id: &str, heading: &str, html: &str) {
        self.contents.push((id.to_string(), heading.to_string()));
        self.body.push_str(&format!(
            "<section id=\"{id}\" data-section=\"{id}\"><h2>{}</h2>\n{html}\n</section>\n",
            escape(heading)
        ));
    }

    pub fn finish(self) -> String {
        let nav: String = self
            .contents
            .iter()
            .map(|(id, h)| format!("<a href=\"#{id}\">{}</a>", escape(h)))
            .collect();
        format!(
            "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n\
             <meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\n\
             <meta name=\"generator\" content=\"datagrace {}\">\n<title>{}</title>\n\
             <style>{STYLE}{FIGURE_STYLE}{PRINT_STYLE}</style>\n</head>\n<body>\n<header><h1>{}</h1><nav>{nav}</nav></header>\n\
             <main>\n{}</main>\n</body>\n</html>\n",
            env!("CARGO_PKG_VERSION"),
            escape(&self.title),
            escape(&self.title),
            self.body
        )
    }
}

/// An HTML table: `head` cells, then rows; cells are already escaped. Columns listed
/// in `numeric` align right.
pub fn table(head: &[&str], rows: &[Vec<String>], numeric: &[usize]) -> String {
    let class = |k: usize| {
        if numeric.contains(&k) {
            " class=\"num\""
        } else {
            ""
        }
    };
    let mut html = String::from("<table><thead><tr>");
    for (k, h) in head.iter().enumerate() {
        html.push_str(&format!("<th{}>{}</th>", class(k), escape(h)));
    }
    html.push_str("</tr></thead><tbody>");
    for row in rows {
        html.push_str("<tr>");
        for (k, cell) in row.iter().enumerate() {
            html.push_str(&format!("<td{}>{cell}</td>", class(k)));
        }
        html.push_str("</tr>");
    }
    html.push_str("</tbody></table>");
    html
}

/// A figure with its caption (already escaped).
pub fn figure(svg: &str, caption: &str) -> String {
    format!("<figure>{svg}<figcaption>{caption}</figcaption></figure>")
}
