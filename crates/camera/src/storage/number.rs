//! Numbers in OpenCV's text forms, shared by the YAML and XML readers and writers.

use super::Node;

/// C's `%.16e` in OpenCV's `icvDoubleToString` flavour: integral values as `"1."`, non-finite
/// values as `.Nan`, `.Inf`, `-.Inf`.
pub(crate) fn fmt_real(v: f64) -> String {
    if v.is_nan() {
        return ".Nan".into();
    }
    if v.is_infinite() {
        return if v > 0.0 {
            ".Inf".into()
        } else {
            "-.Inf".into()
        };
    }
    if v.fract() == 0.0 && v.abs() < 2.147_483_647e9 {
        return format!("{}.", v as i64);
    }
    let s = format!("{v:.16e}");
    // Rust prints `1.2345e-3`; C prints `1.2345e-03`.
    match s.split_once('e') {
        Some((mant, exp)) => {
            let (sign, digits) = match exp.strip_prefix('-') {
                Some(d) => ('-', d),
                None => ('+', exp),
            };
            format!("{mant}e{sign}{digits:0>2}")
        }
        None => s,
    }
}

/// YAML's and OpenCV's spellings of the non-finite reals (`.nan`, `.inf`, `-.inf`, …).
pub(super) fn parse_special_real(s: &str) -> Option<f64> {
    match s {
        ".nan" | ".NaN" | ".Nan" | ".NAN" => Some(f64::NAN),
        ".inf" | ".Inf" | ".INF" | "+.inf" | "+.Inf" => Some(f64::INFINITY),
        "-.inf" | "-.Inf" | "-.INF" => Some(f64::NEG_INFINITY),
        _ => None,
    }
}

/// The text of an integer or real node as OpenCV writes it (`None` for other nodes).
pub(super) fn number_token(n: &Node) -> Option<String> {
    match n {
        Node::Int(i) => Some(i.to_string()),
        Node::Real(r) => Some(fmt_real(*r)),
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    // Expected strings: C printf("%.16e") as OpenCV's icvDoubleToString does.
    #[test]
    fn real_formatting_matches_c() {
        assert_eq!(fmt_real(1.0), "1.");
        assert_eq!(fmt_real(0.0), "0.");
        assert_eq!(fmt_real(-3.0), "-3.");
        assert_eq!(fmt_real(534.803_268_450_513_1), "5.3480326845051309e+02");
        assert_eq!(fmt_real(-2.2902516598725528e-06), "-2.2902516598725528e-06");
        assert_eq!(fmt_real(f64::NAN), ".Nan");
        assert_eq!(fmt_real(f64::NEG_INFINITY), "-.Inf");
    }
}
