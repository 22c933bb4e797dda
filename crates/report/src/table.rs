//! Plain tables rendered as aligned terminal text, Markdown or HTML.

use crate::escape::escape;

/// A table of strings: headers plus rows (short rows are padded with empty cells).
///
/// ```
/// use sightline_report::Table;
/// let mut t = Table::new(["controller", "tv_u"]);
/// t.row(["dismc", "1.25"]);
/// t.row(["pid", "12.5"]);
/// let text = t.to_text();
/// assert_eq!(text.lines().count(), 4); // header, rule, two rows
/// assert!(t.to_html().contains("<td>12.5</td>"));
/// assert!(t.to_markdown().starts_with("| controller | tv_u |"));
/// ```
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Table {
    /// Column headers.
    pub headers: Vec<String>,
    /// Rows of cells.
    pub rows: Vec<Vec<String>>,
    /// Optional CSS class per row (HTML only), same length as `rows`.
    pub row_classes: Vec<Option<String>>,
}

impl Table {
    /// A table with these headers and no rows.
    pub fn new<I: IntoIterator<Item = S>, S: Into<String>>(headers: I) -> Self {
        Self {
            headers: headers.into_iter().map(Into::into).collect(),
            ..Self::default()
        }
    }

    /// Appends a row.
    pub fn row<I: IntoIterator<Item = S>, S: Into<String>>(&mut self, cells: I) -> &mut Self {
        self.rows.push(cells.into_iter().map(Into::into).collect());
        self.row_classes.push(None);
        self
    }

    /// Appends a row with a CSS class (e.g. `"ok"`, `"bad"`) for the HTML rendering.
    pub fn row_with_class<I: IntoIterator<Item = S>, S: Into<String>>(
        &mut self,
        cells: I,
        class: &str,
    ) -> &mut Self {
        self.rows.push(cells.into_iter().map(Into::into).collect());
        self.row_classes.push(Some(class.to_string()));
        self
    }

    fn ncols(&self) -> usize {
        self.rows
            .iter()
            .map(Vec::len)
            .chain(std::iter::once(self.headers.len()))
            .max()
            .unwrap_or(0)
    }

    fn cell(row: &[String], j: usize) -> &str {
        row.get(j).map(String::as_str).unwrap_or("")
    }

    /// Aligned columns for a terminal: first column left-aligned, others right-aligned, a rule
    /// under the header. Widths count characters, not bytes.
    pub fn to_text(&self) -> String {
        let n = self.ncols();
        let mut w = vec![0usize; n];
        for r in std::iter::once(&self.headers).chain(self.rows.iter()) {
            for (j, wj) in w.iter_mut().enumerate() {
                *wj = (*wj).max(Self::cell(r, j).chars().count());
            }
        }
        let fmt_row = |r: &[String]| {
            let mut line = String::new();
            for (j, wj) in w.iter().enumerate() {
                let c = Self::cell(r, j);
                let pad = wj - c.chars().count();
                if j > 0 {
                    line.push_str("  ");
                    line.push_str(&" ".repeat(pad));
                    line.push_str(c);
                } else {
                    line.push_str(c);
                    line.push_str(&" ".repeat(pad));
                }
            }
            line.trim_end().to_string()
        };
        let mut out = fmt_row(&self.headers);
        out.push('\n');
        let total: usize = w.iter().sum::<usize>() + 2 * n.saturating_sub(1);
        out.push_str(&"-".repeat(total));
        out.push('\n');
        for r in &self.rows {
            out.push_str(&fmt_row(r));
            out.push('\n');
        }
        out
    }

    /// GitHub-flavoured Markdown (pipes in cells are escaped).
    pub fn to_markdown(&self) -> String {
        let n = self.ncols();
        let esc = |s: &str| s.replace('|', "\\|");
        let line = |r: &[String]| {
            let cells: Vec<String> = (0..n).map(|j| esc(Self::cell(r, j))).collect();
            format!("| {} |\n", cells.join(" | "))
        };
        let mut out = line(&self.headers);
        out.push_str(&format!("|{}\n", "---|".repeat(n)));
        for r in &self.rows {
            out.push_str(&line(r));
        }
        out
    }

    /// An HTML `<table>` (all text escaped).
    pub fn to_html(&self) -> String {
        let n = self.ncols();
        let mut out = String::from("<table>\n<thead><tr>");
        for j in 0..n {
            out.push_str(&format!(
                "<th>{}</th>",
                escape(Self::cell(&self.headers, j))
            ));
        }
        out.push_str("</tr></thead>\n<tbody>\n");
        for (i, r) in self.rows.iter().enumerate() {
            match self.row_classes.get(i).and_then(Option::as_deref) {
                Some(c) => out.push_str(&format!("<tr class=\"{}\">", escape(c))),
                None => out.push_str("<tr>"),
            }
            for j in 0..n {
                out.push_str(&format!("<td>{}</td>", escape(Self::cell(r, j))));
            }
            out.push_str("</tr>\n");
        }
        out.push_str("</tbody>\n</table>\n");
        out
    }
}

/// Formats a number for tables: 4 significant digits (fixed notation between 1e-3 and 1e6,
/// scientific otherwise), `"—"` for `None`, `"non-finite"` for NaN/inf.
///
/// ```
/// use sightline_report::fmt_num;
/// assert_eq!(fmt_num(Some(0.123456)), "0.1235");
/// assert_eq!(fmt_num(Some(1234.56)), "1235");
/// assert_eq!(fmt_num(Some(0.0)), "0");
/// assert_eq!(fmt_num(Some(2.5e-5)), "2.500e-5");
/// assert_eq!(fmt_num(None), "—");
/// ```
pub fn fmt_num(v: Option<f64>) -> String {
    match v {
        None => "—".to_string(),
        Some(x) if !x.is_finite() => "non-finite".to_string(),
        Some(0.0) => "0".to_string(),
        Some(x) => {
            let a = x.abs();
            if !(1e-3..1e6).contains(&a) {
                format!("{x:.3e}")
            } else {
                let mag = a.log10().floor() as i32;
                let dec = (3 - mag).max(0) as usize;
                let s = format!("{x:.dec$}");
                if s.contains('.') {
                    s.trim_end_matches('0').trim_end_matches('.').to_string()
                } else {
                    s
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    // Expected (by construction): right-aligned numeric columns, ragged rows padded.
    #[test]
    fn text_alignment() {
        let mut t = Table::new(["name", "value"]);
        t.row(["a", "1"]);
        t.row(["long-name", "123.5"]);
        t.row(["short"]);
        let s = t.to_text();
        let lines: Vec<&str> = s.lines().collect();
        assert_eq!(lines[0], "name       value");
        assert_eq!(lines[2], "a              1");
        assert_eq!(lines[3], "long-name  123.5");
        assert_eq!(lines[4], "short");
    }

    // Expected: HTML special characters are escaped in cells and headers.
    #[test]
    fn html_escapes() {
        let mut t = Table::new(["<a>"]);
        t.row_with_class(["x & y"], "ok");
        let h = t.to_html();
        assert!(h.contains("<th>&lt;a&gt;</th>"));
        assert!(h.contains("<tr class=\"ok\"><td>x &amp; y</td>"));
    }

    // Expected: 4 significant digits, trailing zeros trimmed.
    #[test]
    fn number_format() {
        assert_eq!(fmt_num(Some(-1.5)), "-1.5");
        assert_eq!(fmt_num(Some(15.0)), "15");
        assert_eq!(fmt_num(Some(0.0012346)), "0.001235");
        assert_eq!(fmt_num(Some(f64::NAN)), "non-finite");
        assert_eq!(fmt_num(Some(3.2e7)), "3.200e7");
    }
}
