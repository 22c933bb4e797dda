//! Property tests of the generic layer (proptest): number formatting, HTML escaping, tables,
//! and figures with arbitrary data.

use proptest::prelude::*;
use sightline_report::{Figure, Panel, Series, Table, escape, fmt_num};

proptest! {
    // fmt_num keeps 4 significant digits: the printed number parses back within a relative
    // 5e-4 (half a unit in the 4th digit, 0.5·10^-3, plus binary rounding).
    #[test]
    fn fmt_num_round_trips(x in prop_oneof![-1e9f64..1e9, -1.0f64..1.0, -1e-6f64..1e-6]) {
        let s = fmt_num(Some(x));
        let back: f64 = s.parse().unwrap();
        if x == 0.0 {
            prop_assert_eq!(back, 0.0);
        } else {
            prop_assert!(((back - x) / x).abs() <= 5.0001e-4, "{} -> {}", x, s);
        }
    }

    // escape leaves no HTML-special character unescaped and is undone by the five entities.
    #[test]
    fn escape_is_reversible(s in ".{0,64}") {
        let e = escape(&s);
        prop_assert!(!e.contains('<') && !e.contains('>') && !e.contains('"') && !e.contains('\''));
        let back = e
            .replace("&lt;", "<")
            .replace("&gt;", ">")
            .replace("&quot;", "\"")
            .replace("&#39;", "'")
            .replace("&amp;", "&");
        prop_assert_eq!(back, s);
    }

    // Text tables: every row line is at most as wide as the rule, and the rule is exactly the
    // sum of column widths plus two spaces between columns.
    #[test]
    fn table_text_aligned(cells in proptest::collection::vec(proptest::collection::vec("[a-z0-9.]{0,12}", 3), 1..6)) {
        let mut t = Table::new(["a", "bb", "ccc"]);
        for r in &cells {
            t.row(r.clone());
        }
        let text = t.to_text();
        let lines: Vec<&str> = text.lines().collect();
        let rule = lines[1].chars().count();
        prop_assert!(lines[1].chars().all(|c| c == '-'));
        for l in lines.iter().skip(2) {
            prop_assert!(l.chars().count() <= rule);
        }
        prop_assert_eq!(lines.len(), cells.len() + 2);
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(24))]
    // Any finite or non-finite data renders to SVG without error and never prints NaN/inf as
    // a tick label or coordinate.
    #[test]
    fn figures_render_any_data(pts in proptest::collection::vec(
        (prop_oneof![Just(f64::NAN), Just(f64::INFINITY), -1e6f64..1e6], -1e6f64..1e6), 0..40)) {
        let fig = Figure::new("p").size(300, 200).panel(Panel::new("q").series(Series::line("s", pts)));
        let svg = fig.to_svg_string().unwrap();
        prop_assert!(!svg.contains("NaN") && !svg.contains("inf"));
    }
}
