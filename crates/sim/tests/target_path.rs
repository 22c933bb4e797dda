//! One target path type for references and rendered targets: points CSV files and presets.
//!
//! Expected values: linear interpolation by hand, the file/line/column/value each message
//! must name (the project's error rule), and the presets' formulas (crate docs of `path`).

use nalgebra::Vector3;
use sightline_sim::{PresetPath, TargetPath};

#[test]
fn points_csv_errors_name_the_file_line_column_and_value() {
    let e = TargetPath::parse_csv("t,x,y,z\n0,0,0,1\n0.5,0,zz,1\n", "p.csv")
        .unwrap_err()
        .to_string();
    assert_eq!(e, "p.csv: line 3, column `y`: not a number: `zz`");
    let e = TargetPath::parse_csv("t,x,y\n0,0,0\n", "p.csv")
        .unwrap_err()
        .to_string();
    assert_eq!(e, "p.csv: missing column `z` (header has: t,x,y)");
    let e = TargetPath::parse_csv("t,x,y,z\n1,0,0,1\n1,0,0,1\n", "p.csv")
        .unwrap_err()
        .to_string();
    assert_eq!(
        e,
        "p.csv: line 3, column `t`: t must increase strictly: `1`"
    );
    let e = TargetPath::parse_csv("t,x,y,z\n", "p.csv")
        .unwrap_err()
        .to_string();
    assert!(e.contains("p.csv") && e.contains("at least one row"), "{e}");
}

#[test]
fn points_interpolate_linearly_and_hold_outside() {
    // Columns in any order, comment lines skipped: (t=0: (1,2,3)), (t=2: (3,2,1)).
    let ok = TargetPath::parse_csv("# comment\nx,y,z,t\n1,2,3,0\n3,2,1,2\n", "p.csv").unwrap();
    assert_eq!(ok.point(1.0), Vector3::new(2.0, 2.0, 2.0));
    assert_eq!(ok.point(-5.0), Vector3::new(1.0, 2.0, 3.0));
    assert_eq!(ok.point(0.0), Vector3::new(1.0, 2.0, 3.0));
    assert_eq!(ok.point(7.0), Vector3::new(3.0, 2.0, 1.0));
    assert_eq!(ok.name(), "points");
}

#[test]
fn presets_by_name() {
    // static-2m is 2·A0 with A0 = (sin 60°, 0, cos 60°) at every t.
    let s = TargetPath::from_name("static-2m").unwrap();
    let a0 = Vector3::new(60f64.to_radians().sin(), 0.0, 60f64.to_radians().cos());
    assert!((s.point(3.7) - 2.0 * a0).norm() < 1e-15);
    assert_eq!(s, TargetPath::Preset(PresetPath::Static2m));
    assert_eq!(TargetPath::Fixed(Vector3::x()).point(1.0), Vector3::x());
    // circle-2m: radius 0.2 m about 2·A0.
    let c = TargetPath::from_name("circle-2m").unwrap();
    assert!(((c.point(1.1) - 2.0 * a0).norm() - 0.2).abs() < 1e-12);
}
