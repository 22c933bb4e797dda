//! The metrics of a run set as a table and as `metrics.json`.

use super::*;

/// Metric names in `metrics.json` order, with units, for tables.
pub const METRIC_ROWS: [(&str, &str); 13] = [
    ("ts2_s", "s"),
    ("ts5_s", "s"),
    ("overshoot_pct", "%"),
    ("peak_ratio", "-"),
    ("rms_last_third", "-"),
    ("iae", "s"),
    ("ise", "s"),
    ("max_abs_u", "rad/s"),
    ("tv_u", "rad/s"),
    ("du_sign_changes", "count"),
    ("angle_rms_last_third_deg", "deg"),
    ("angle_ts_5deg_s", "s"),
    ("diverged", "-"),
];

/// The value of metric `name` (one of [`METRIC_ROWS`]) formatted for a table; settling times
/// that never settle print "not settled".
pub fn metric_cell(m: &Metrics, name: &str) -> String {
    let settle = |v: Option<f64>| v.map_or("not settled".to_string(), |x| fmt_num(Some(x)));
    match name {
        "ts2_s" => settle(m.ts2_s),
        "ts5_s" => settle(m.ts5_s),
        "overshoot_pct" => fmt_num(Some(m.overshoot_pct)),
        "peak_ratio" => fmt_num(Some(m.peak_ratio)),
        "rms_last_third" => fmt_num(Some(m.rms_last_third)),
        "iae" => fmt_num(Some(m.iae)),
        "ise" => fmt_num(Some(m.ise)),
        "max_abs_u" => fmt_num(Some(m.max_abs_u)),
        "tv_u" => fmt_num(Some(m.tv_u)),
        "du_sign_changes" => m.du_sign_changes.to_string(),
        "angle_rms_last_third_deg" => fmt_num(Some(m.angle_rms_last_third_deg)),
        "angle_ts_5deg_s" => settle(m.angle_ts_5deg_s),
        "diverged" => if m.diverged { "yes" } else { "no" }.to_string(),
        _ => String::new(),
    }
}

/// The metrics of every run: one row per metric (with its unit), one column per run label.
pub fn metrics_table(runs: &[&Run]) -> Table {
    let mut headers = vec!["metric".to_string(), "unit".to_string()];
    headers.extend(runs.iter().map(|r| r.trace.label.clone()));
    let mut t = Table::new(headers);
    for (name, unit) in METRIC_ROWS {
        let mut row = vec![name.to_string(), unit.to_string()];
        row.extend(runs.iter().map(|r| metric_cell(&r.metrics, name)));
        t.row(row);
    }
    t
}

struct OrderedMetrics<'a>(&'a [&'a Run]);

impl Serialize for OrderedMetrics<'_> {
    fn serialize<S: serde::Serializer>(&self, s: S) -> std::result::Result<S::Ok, S::Error> {
        let mut m = s.serialize_map(Some(self.0.len()))?;
        for r in self.0 {
            m.serialize_entry(&r.trace.label, &r.metrics)?;
        }
        m.end()
    }
}

/// `metrics.json`: an object keyed by trace label (in run order), each value the [`Metrics`]
/// object (settling times that never settle are `null`). Never contains NaN or inf.
pub fn metrics_json(runs: &[&Run]) -> Result<String> {
    serde_json::to_string_pretty(&OrderedMetrics(runs)).map_err(|e| ReportError::Json {
        name: "metrics.json".into(),
        message: e.to_string(),
    })
}
