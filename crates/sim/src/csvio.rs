//! Numeric CSV input with errors that name the file, line, column and value.

use crate::SimError;
use std::path::Path;

/// Read `path` and return, for every data row, the values of `columns` (by header name, in that
/// order). Extra named columns are ignored; blank lines are skipped; every row must have as many
/// fields as the header (a row with an extra or a missing cell is an error naming the line and
/// both counts); every listed cell must parse as a finite `f64`.
pub(crate) fn read_columns(
    path: &Path,
    columns: &[&str],
) -> Result<Vec<(u64, Vec<f64>)>, SimError> {
    let file = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|source| SimError::Io {
        path: file.clone(),
        source,
    })?;
    parse_columns(&text, &file, columns)
}

pub(crate) fn parse_columns(
    text: &str,
    file: &str,
    columns: &[&str],
) -> Result<Vec<(u64, Vec<f64>)>, SimError> {
    let mut rdr = csv::ReaderBuilder::new()
        .has_headers(true)
        .trim(csv::Trim::All)
        .comment(Some(b'#'))
        .flexible(true)
        .from_reader(text.as_bytes());
    let headers = rdr
        .headers()
        .map_err(|e| SimError::Csv {
            file: file.to_owned(),
            message: e.to_string(),
        })?
        .clone();
    let mut idx = Vec::with_capacity(columns.len());
    for c in columns {
        match headers.iter().position(|h| h == *c) {
            Some(i) => idx.push(i),
            None => {
                return Err(SimError::CsvMissingColumn {
                    file: file.to_owned(),
                    column: (*c).to_owned(),
                    found: header_list(&headers),
                });
            }
        }
    }
    let mut out = Vec::new();
    for rec in rdr.records() {
        let rec = rec.map_err(|e| SimError::Csv {
            file: file.to_owned(),
            message: e.to_string(),
        })?;
        let line = rec.position().map(|p| p.line()).unwrap_or(0);
        if rec.iter().all(|c| c.is_empty()) {
            continue;
        }
        if rec.len() != headers.len() {
            return Err(SimError::Csv {
                file: file.to_owned(),
                message: format!(
                    "line {line}: {} fields, but the header has {} ({})",
                    rec.len(),
                    headers.len(),
                    header_list(&headers)
                ),
            });
        }
        let mut row = Vec::with_capacity(columns.len());
        for (c, &i) in columns.iter().zip(&idx) {
            let cell = rec.get(i).unwrap_or("");
            let v: f64 = cell.parse().map_err(|_| SimError::CsvCell {
                file: file.to_owned(),
                line,
                column: (*c).to_owned(),
                value: cell.escape_debug().to_string(),
                reason: "not a number",
            })?;
            if !v.is_finite() {
                return Err(SimError::CsvCell {
                    file: file.to_owned(),
                    line,
                    column: (*c).to_owned(),
                    value: cell.escape_debug().to_string(),
                    reason: "not finite",
                });
            }
            row.push(v);
        }
        out.push((line, row));
    }
    Ok(out)
}

/// The header cells for a message, comma-separated, each escaped (`\n`, `\0`): a quoted
/// cell may hold a line break, and a message stays one line (fuzz finding
/// `points_csv/line_break_in_a_header_cell`).
fn header_list(headers: &csv::StringRecord) -> String {
    let cells: Vec<String> = headers
        .iter()
        .map(|h| h.escape_debug().to_string())
        .collect();
    cells.join(",")
}

/// Check that a `k` column runs 0, 1, 2, … in order.
pub(crate) fn check_k_sequence(rows: &[(u64, Vec<f64>)], file: &str) -> Result<(), SimError> {
    for (i, (line, r)) in rows.iter().enumerate() {
        if r[0] != i as f64 {
            return Err(SimError::CsvCell {
                file: file.to_owned(),
                line: *line,
                column: "k".into(),
                value: r[0].to_string(),
                reason: "k must run 0, 1, 2, ... without gaps",
            });
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::parse_columns;

    // Issue 12 item 9: a row with an extra column was accepted (the reader is flexible so that
    // blank lines pass); the count is now checked against the header (RFC 4180: "each line
    // should contain the same number of fields throughout the file").
    #[test]
    fn issue12_item9_a_row_with_an_extra_column_is_refused() {
        let text = "k,ad_x,ad_y,ad_z\n0,1,0,0\n1,1,0,0,7\n";
        let e = parse_columns(text, "ref.csv", &["k", "ad_x", "ad_y", "ad_z"]).unwrap_err();
        assert_eq!(
            e.to_string(),
            "ref.csv: line 3: 5 fields, but the header has 4 (k,ad_x,ad_y,ad_z)"
        );
        let short = "k,ad_x,ad_y,ad_z\n0,1,0\n";
        let e = parse_columns(short, "ref.csv", &["k", "ad_x", "ad_y", "ad_z"]).unwrap_err();
        assert!(e.to_string().contains("line 2: 3 fields"), "{e}");
        // Blank lines and comments still pass; extra named columns are still ignored.
        let ok = "k,ad_x,ad_y,ad_z,note\n# c\n0,1,0,0,5\n\n1,1,0,0,6\n";
        let rows = parse_columns(ok, "ref.csv", &["k", "ad_x", "ad_y", "ad_z"]).unwrap();
        assert_eq!(rows.len(), 2);
    }

    // Fuzz finding `points_csv/line_break_in_a_header_cell`: a quoted header cell may hold a
    // line break (RFC 4180 §2.6), and the missing-column message quoted it as is: two lines.
    // Expected: one line, the cell escaped as Rust's `escape_debug` writes it.
    #[test]
    fn fuzz_points_csv_line_break_in_a_header_cell_is_escaped() {
        let text = "\"a\nb\",x\n1,2\n";
        let e = parse_columns(text, "path.csv", &["t"]).unwrap_err();
        assert_eq!(
            e.to_string(),
            "path.csv: missing column `t` (header has: a\\nb,x)"
        );
        let cell = "t\n\"1\n2\"\n";
        let e = parse_columns(cell, "path.csv", &["t"]).unwrap_err();
        assert_eq!(
            e.to_string(),
            "path.csv: line 2, column `t`: not a number: `1\\n2`"
        );
    }
}
