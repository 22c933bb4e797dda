//! A self-contained HTML report: sections of paragraphs, lists, code, tables and inline SVG
//! figures. No external assets (no scripts, no stylesheets, no images by URL).
//!
//! ```
//! use sightline_report::{Figure, Panel, Report, Section, Series, Table};
//! let fig = Figure::new("f").panel(Panel::new("p").series(Series::line("s", vec![(0.0, 0.0), (1.0, 1.0)])));
//! let mut t = Table::new(["a", "b"]);
//! t.row(["1", "2"]);
//! let report = Report::new("Run <1>")
//!     .section(
//!         Section::new("Results")
//!             .paragraph("DISMC & PID")
//!             .table(t)
//!             .figure(&fig, "A figure")
//!             .unwrap(),
//!     );
//! let html = report.to_html();
//! assert!(html.starts_with("<!DOCTYPE html>"));
//! assert!(html.contains("<title>Run &lt;1&gt;</title>") && html.contains("DISMC &amp; PID"));
//! assert!(html.contains("<svg") && !html.contains("src=\"http"));
//! ```

use std::path::Path;

use crate::error::Result;
use crate::escape::escape;
use crate::figure::Figure;
use crate::output::write_atomic;
use crate::table::Table;

/// One block of content.
#[derive(Debug, Clone, PartialEq)]
pub enum Block {
    /// A paragraph of plain text (escaped).
    Paragraph(String),
    /// A bulleted list of plain-text items (escaped).
    List(Vec<String>),
    /// Preformatted text, e.g. a TOML scenario (escaped).
    Code(String),
    /// A table.
    Table(Table),
    /// An inline SVG figure with a caption (escaped).
    Figure {
        /// The `<svg>` document.
        svg: String,
        /// Caption text.
        caption: String,
    },
    /// Trusted raw HTML inserted as is (the caller guarantees it is well-formed and safe).
    Html(String),
}

/// A titled section of blocks.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Section {
    /// Heading text.
    pub heading: String,
    /// Content in order.
    pub blocks: Vec<Block>,
}

impl Section {
    /// An empty section.
    pub fn new(heading: impl Into<String>) -> Self {
        Self {
            heading: heading.into(),
            blocks: Vec::new(),
        }
    }
    /// Adds a paragraph.
    pub fn paragraph(mut self, text: impl Into<String>) -> Self {
        self.blocks.push(Block::Paragraph(text.into()));
        self
    }
    /// Adds a bulleted list.
    pub fn list<I: IntoIterator<Item = S>, S: Into<String>>(mut self, items: I) -> Self {
        self.blocks
            .push(Block::List(items.into_iter().map(Into::into).collect()));
        self
    }
    /// Adds preformatted text.
    pub fn code(mut self, text: impl Into<String>) -> Self {
        self.blocks.push(Block::Code(text.into()));
        self
    }
    /// Adds a table.
    pub fn table(mut self, t: Table) -> Self {
        self.blocks.push(Block::Table(t));
        self
    }
    /// Renders `fig` to SVG and adds it inline.
    pub fn figure(mut self, fig: &Figure, caption: impl Into<String>) -> Result<Self> {
        let svg = fig.to_svg_string()?;
        self.blocks.push(Block::Figure {
            svg,
            caption: caption.into(),
        });
        Ok(self)
    }
    /// Adds an already rendered SVG document inline.
    pub fn svg(mut self, svg: impl Into<String>, caption: impl Into<String>) -> Self {
        self.blocks.push(Block::Figure {
            svg: svg.into(),
            caption: caption.into(),
        });
        self
    }
    /// Adds trusted raw HTML.
    pub fn html(mut self, html: impl Into<String>) -> Self {
        self.blocks.push(Block::Html(html.into()));
        self
    }
}

/// A whole page: title, optional subtitle, sections.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Report {
    /// Page title (also the `<h1>`).
    pub title: String,
    /// A line under the title (e.g. the command that produced the page).
    pub subtitle: String,
    /// Sections in order.
    pub sections: Vec<Section>,
}

const STYLE: &str = "body{font-family:'DejaVu Sans',Verdana,sans-serif;max-width:1250px;margin:2em auto;padding:0 1em;color:#222;line-height:1.45}\
h1{font-size:1.7em;margin-bottom:.2em}h2{border-bottom:1px solid #ccc;padding-bottom:.2em;margin-top:1.8em}\
.subtitle{color:#666;margin-top:0}\
table{border-collapse:collapse;margin:1em 0;font-size:.92em}th,td{border:1px solid #ccc;padding:.3em .6em;text-align:right}\
th:first-child,td:first-child{text-align:left}th{background:#f2f2f2}\
tr.ok td{background:#e8f5e9}tr.bad td{background:#fdecea}tr.na td{background:#f5f5f5}\
pre{background:#f7f7f7;border:1px solid #ddd;padding:.8em;overflow-x:auto;font-size:.88em}\
figure{margin:1.2em 0}figure svg{max-width:100%;height:auto;border:1px solid #eee}\
figcaption{color:#555;font-size:.92em;margin-top:.3em}\
nav ol{columns:2;color:#444;font-size:.95em}nav a{color:#1f77b4;text-decoration:none}";

impl Report {
    /// An empty report.
    pub fn new(title: impl Into<String>) -> Self {
        Self {
            title: title.into(),
            ..Self::default()
        }
    }
    /// Sets the subtitle.
    pub fn subtitle(mut self, s: impl Into<String>) -> Self {
        self.subtitle = s.into();
        self
    }
    /// Appends a section.
    pub fn section(mut self, s: Section) -> Self {
        self.sections.push(s);
        self
    }
    /// Appends a section in place.
    pub fn push(&mut self, s: Section) {
        self.sections.push(s);
    }

    /// The complete HTML document (with a table of contents when there are 3 or more
    /// sections; section `i` has the anchor `#s<i>`, 1-based).
    pub fn to_html(&self) -> String {
        let mut h = String::new();
        h.push_str("<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n");
        h.push_str("<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\n");
        h.push_str(&format!("<title>{}</title>\n", escape(&self.title)));
        h.push_str(&format!("<style>{STYLE}</style>\n</head>\n<body>\n"));
        h.push_str(&format!("<h1>{}</h1>\n", escape(&self.title)));
        if !self.subtitle.is_empty() {
            h.push_str(&format!(
                "<p class=\"subtitle\">{}</p>\n",
                escape(&self.subtitle)
            ));
        }
        if self.sections.len() >= 3 {
            h.push_str("<nav><ol>\n");
            for (i, s) in self.sections.iter().enumerate() {
                h.push_str(&format!(
                    "<li><a href=\"#s{}\">{}</a></li>\n",
                    i + 1,
                    escape(&s.heading)
                ));
            }
            h.push_str("</ol></nav>\n");
        }
        for (i, s) in self.sections.iter().enumerate() {
            h.push_str(&format!(
                "<section id=\"s{}\">\n<h2>{}</h2>\n",
                i + 1,
                escape(&s.heading)
            ));
            for b in &s.blocks {
                match b {
                    Block::Paragraph(t) => h.push_str(&format!("<p>{}</p>\n", escape(t))),
                    Block::List(items) => {
                        h.push_str("<ul>\n");
                        for it in items {
                            h.push_str(&format!("<li>{}</li>\n", escape(it)));
                        }
                        h.push_str("</ul>\n");
                    }
                    Block::Code(t) => h.push_str(&format!("<pre>{}</pre>\n", escape(t))),
                    Block::Table(t) => h.push_str(&t.to_html()),
                    Block::Figure { svg, caption } => {
                        h.push_str("<figure>\n");
                        h.push_str(strip_prolog(svg));
                        h.push_str(&format!(
                            "\n<figcaption>{}</figcaption>\n</figure>\n",
                            escape(caption)
                        ));
                    }
                    Block::Html(raw) => {
                        h.push_str(raw);
                        h.push('\n');
                    }
                }
            }
            h.push_str("</section>\n");
        }
        h.push_str("</body>\n</html>\n");
        h
    }

    /// Writes the page to `path` atomically.
    pub fn write(&self, path: impl AsRef<Path>) -> Result<()> {
        write_atomic(path.as_ref(), self.to_html().as_bytes())
    }
}

/// Drops an XML prolog / doctype before the `<svg` element so it can be inlined in HTML.
fn strip_prolog(svg: &str) -> &str {
    match svg.find("<svg") {
        Some(i) => &svg[i..],
        None => svg,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    // Expected: every kind of block renders, text is escaped, raw HTML is kept verbatim and the
    // XML prolog of an SVG is stripped.
    #[test]
    fn blocks_render() {
        let r = Report::new("T").subtitle("sub").section(
            Section::new("S & s")
                .list(["one", "<two>"])
                .code("a = \"b\"")
                .svg("<?xml version=\"1.0\"?><svg></svg>", "cap")
                .html("<b>raw</b>"),
        );
        let h = r.to_html();
        assert!(h.contains("<h2>S &amp; s</h2>"));
        assert!(h.contains("<li>&lt;two&gt;</li>"));
        assert!(h.contains("<pre>a = &quot;b&quot;</pre>"));
        assert!(h.contains("<figure>\n<svg></svg>"));
        assert!(!h.contains("<?xml"));
        assert!(h.contains("<b>raw</b>"));
        assert!(h.contains("<p class=\"subtitle\">sub</p>"));
        assert!(!h.contains("<nav>"), "no contents for one section");
        let three = Report::new("T")
            .section(Section::new("a"))
            .section(Section::new("b <c>"))
            .section(Section::new("d"));
        let h3 = three.to_html();
        assert!(h3.contains("<li><a href=\"#s2\">b &lt;c&gt;</a></li>"));
        assert!(h3.contains("<section id=\"s2\">"));
    }

    // Expected: escape covers the five HTML-special characters.
    #[test]
    fn escape_all() {
        assert_eq!(escape("&<>\"'x"), "&amp;&lt;&gt;&quot;&#39;x");
    }
}
