//! Our URDF reader against urdfdom's rules. Expected verdicts: urdfdom 3.0.1's `check_urdf`
//! (Debian 12, package liburdfdom-tools 3.0.1-1) run on each document below; where we differ on
//! purpose the case says so (and `crates/kinematics/src/urdf/mod.rs` documents it).

use nalgebra::Vector3;
use proptest::prelude::*;
use sightline_kinematics::urdf::{JointType, MAX_XML_DEPTH, Robot};
use sightline_kinematics::{Chain, KinematicsError, UrdfWarning};
use std::path::Path;

const UR3_UNNAMED: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../../data/urdf/ur3_unnamed.urdf"
);

/// Two links `a`, `b` and one joint `j` of `kind` between them, with `extra` inside the joint.
fn one_joint(kind: &str, extra: &str) -> String {
    format!(
        r#"<robot name="r"><link name="a"/><link name="b"/><joint name="j" type="{kind}"><parent link="a"/><child link="b"/>{extra}</joint></robot>"#
    )
}

const LIMIT: &str = r#"<limit effort="1" velocity="1"/>"#;

/// Documents and urdfdom 3.0.1's verdict on each (true = `check_urdf` exits 0).
fn urdfdom_cases() -> Vec<(&'static str, String, bool)> {
    let links3 = r#"<link name="a"/><link name="b"/><link name="c"/>"#;
    let fixed = |n: &str, p: &str, c: &str| {
        format!(r#"<joint name="{n}" type="fixed"><parent link="{p}"/><child link="{c}"/></joint>"#)
    };
    vec![
        ("revolute with limit", one_joint("revolute", LIMIT), true),
        (
            "version 2.0",
            r#"<robot name="r" version="2.0"><link name="a"/></robot>"#.into(),
            false,
        ),
        (
            "version 1.0",
            r#"<robot name="r" version="1.0"><link name="a"/></robot>"#.into(),
            true,
        ),
        (
            "version 1",
            r#"<robot name="r" version="1"><link name="a"/></robot>"#.into(),
            false,
        ),
        (
            "version 1.0.0",
            r#"<robot name="r" version="1.0.0"><link name="a"/></robot>"#.into(),
            false,
        ),
        (
            "version with a leading space",
            r#"<robot name="r" version=" 1.0"><link name="a"/></robot>"#.into(),
            true,
        ),
        ("link without name", r#"<robot name="r"><link/></robot>"#.into(), true),
        (
            "two links without name",
            r#"<robot name="r"><link/><link/></robot>"#.into(),
            false,
        ),
        (
            "duplicate link",
            r#"<robot name="r"><link name="a"/><link name="a"/></robot>"#.into(),
            false,
        ),
        (
            "duplicate joint",
            format!(
                r#"<robot name="r">{links3}{}{}</robot>"#,
                fixed("j", "a", "b"),
                fixed("j", "b", "c")
            ),
            false,
        ),
        (
            "undeclared child link",
            format!(r#"<robot name="r"><link name="a"/>{}</robot>"#, fixed("j", "a", "b")),
            false,
        ),
        ("revolute without limit", one_joint("revolute", ""), false),
        ("prismatic without limit", one_joint("prismatic", ""), false),
        ("continuous without limit", one_joint("continuous", ""), true),
        (
            "limit without effort",
            one_joint("continuous", r#"<limit velocity="1"/>"#),
            false,
        ),
        (
            "limit without effort on a fixed joint",
            one_joint("fixed", r#"<limit velocity="1"/>"#),
            false,
        ),
        (
            "limit without velocity",
            one_joint("revolute", r#"<limit effort="1"/>"#),
            false,
        ),
        (
            "axis without xyz",
            one_joint("revolute", &format!("<axis/>{LIMIT}")),
            true,
        ),
        (
            "malformed axis on a fixed joint (not read)",
            one_joint("fixed", r#"<axis xyz="1 2"/>"#),
            true,
        ),
        (
            "axis with two numbers",
            one_joint("revolute", &format!(r#"<axis xyz="1 2"/>{LIMIT}"#)),
            false,
        ),
        (
            "nan in origin",
            one_joint("revolute", &format!(r#"<origin xyz="nan 0 0"/>{LIMIT}"#)),
            false,
        ),
        (
            "inf velocity",
            one_joint("revolute", r#"<limit effort="1" velocity="inf"/>"#),
            false,
        ),
        (
            "overflowing velocity",
            one_joint("revolute", r#"<limit effort="1" velocity="1e400"/>"#),
            false,
        ),
        (
            "hexadecimal velocity",
            one_joint("revolute", r#"<limit effort="1" velocity="0x10"/>"#),
            false,
        ),
        (
            "leading space in a number",
            one_joint("revolute", r#"<limit effort="1" velocity=" 1"/>"#),
            true,
        ),
        (
            "four numbers in xyz",
            one_joint("revolute", &format!(r#"<origin xyz="1 0 0 0"/>{LIMIT}"#)),
            false,
        ),
        (
            "extra spaces in xyz",
            one_joint("revolute", &format!(r#"<origin xyz="  1  0 0 "/>{LIMIT}"#)),
            true,
        ),
        (
            "joint without type",
            r#"<robot name="r"><link name="a"/><link name="b"/><joint name="j"><parent link="a"/><child link="b"/></joint></robot>"#.into(),
            false,
        ),
        ("unknown joint type", one_joint("hinge", ""), false),
        ("spherical joint (not urdfdom's)", one_joint("spherical", ""), false),
        (
            "joint without parent",
            r#"<robot name="r"><link name="a"/><link name="b"/><joint name="j" type="fixed"><child link="b"/></joint></robot>"#.into(),
            false,
        ),
        (
            "mimic without joint",
            one_joint("revolute", &format!("{LIMIT}<mimic/>")),
            false,
        ),
        (
            "texture without filename",
            format!(
                r#"<robot name="r"><material name="m"><texture/><color rgba="1 1 1 1"/></material><link name="a"/><link name="b"/>{}</robot>"#,
                fixed("j", "a", "b")
            ),
            true,
        ),
        (
            "material without name",
            format!(
                r#"<robot name="r"><material/><link name="a"/><link name="b"/>{}</robot>"#,
                fixed("j", "a", "b")
            ),
            true,
        ),
        (
            "unparsable inertial",
            r#"<robot name="r"><link name="a"><inertial><mass value="x"/></inertial></link></robot>"#.into(),
            true,
        ),
        (
            "two root links",
            r#"<robot name="r"><link name="a"/><link name="b"/></robot>"#.into(),
            false,
        ),
        (
            "a link with two parent joints below one root",
            format!(
                r#"<robot name="r">{links3}{}{}{}</robot>"#,
                fixed("j", "a", "b"),
                fixed("k", "a", "c"),
                fixed("m", "c", "b")
            ),
            true,
        ),
        ("no links", r#"<robot name="r"></robot>"#.into(), false),
        (
            "robot without name",
            r#"<robot><link name="a"/></robot>"#.into(),
            false,
        ),
        (
            "declared xacro prefix left in",
            format!(
                r#"<robot name="r" xmlns:xacro="http://wiki.ros.org/xacro"><link name="a"/><link name="b"/>{}<xacro:property name="x" value="1"/></robot>"#,
                fixed("j", "a", "b")
            ),
            true,
        ),
        (
            "undeclared xacro prefix left in",
            format!(
                r#"<robot name="r"><link name="a"/><link name="b"/>{}<xacro:property name="x" value="1"/></robot>"#,
                fixed("j", "a", "b")
            ),
            true,
        ),
        (
            "undeclared prefixed attribute",
            r#"<robot name="r" xacro:foo="1"><link name="a"/></robot>"#.into(),
            true,
        ),
        (
            "document type declaration",
            r#"<?xml version="1.0"?><!DOCTYPE robot><robot name="r"><link name="a"/></robot>"#
                .into(),
            true,
        ),
        (
            "document type declaration with a system id",
            r#"<?xml version="1.0"?><!DOCTYPE robot SYSTEM "urdf.dtd"><robot name="r"><link name="a"/></robot>"#.into(),
            true,
        ),
        (
            "root element other than robot",
            r#"<foo><robot name="r"><link name="a"/></robot></foo>"#.into(),
            false,
        ),
        (
            "a robot nested in the robot (ignored)",
            r#"<robot name="r"><link name="a"/><robot name="q"><link name="zz"/></robot></robot>"#
                .into(),
            true,
        ),
        (
            "byte order mark",
            "\u{feff}<robot name=\"r\"><link name=\"a\"/></robot>".into(),
            true,
        ),
        (
            "a joint inside a link (not a robot joint)",
            r#"<robot name="r"><link name="a"><joint name="j" type="fixed"><parent link="a"/><child link="b"/></joint></link></robot>"#.into(),
            true,
        ),
        (
            "negative velocity",
            one_joint("revolute", r#"<limit effort="1" velocity="-1"/>"#),
            true,
        ),
        (
            "lower above upper",
            one_joint(
                "revolute",
                r#"<limit lower="1" upper="-1" effort="1" velocity="1"/>"#,
            ),
            true,
        ),
        ("planar joint", one_joint("planar", ""), true),
        (
            "quaternion origin (not read at version 1.0)",
            one_joint("fixed", r#"<origin quat_xyzw="0 0 0 1"/>"#),
            true,
        ),
        (
            "letters in rpy",
            one_joint("fixed", r#"<origin rpy="a b c"/>"#),
            false,
        ),
        (
            "character references",
            r#"<robot name="r&amp;q"><link name="a&#65;"/></robot>"#.into(),
            true,
        ),
    ]
}

/// Every case above gets urdfdom's verdict from our reader.
#[test]
fn issue12_item11_urdfdom_verdicts() {
    for (what, xml, urdfdom_accepts) in urdfdom_cases() {
        let ours = Robot::parse(&xml, "case.urdf");
        assert_eq!(
            ours.is_ok(),
            urdfdom_accepts,
            "{what}: urdfdom {}, ours {ours:?}",
            if urdfdom_accepts {
                "accepts"
            } else {
                "refuses"
            }
        );
        if let Err(e) = ours {
            let msg = e.to_string();
            assert!(
                msg.contains("case.urdf") && !msg.contains('\n'),
                "{what}: {msg}"
            );
        }
    }
}

/// The documented differences: where urdfdom refuses and we accept (we do not check what we
/// ignore; XML attribute normalisation turns tabs and line breaks into spaces; trailing spaces),
/// and where urdfdom (tinyxml2) accepts a document that is not well-formed XML and we refuse it.
#[test]
fn documented_differences_from_urdfdom() {
    let lenient = [
        one_joint("revolute", &format!("{LIMIT}<safety_controller/>")),
        one_joint("revolute", &format!("{LIMIT}<dynamics/>")),
        one_joint("revolute", &format!("<origin xyz=\"1\t0 0\"/>{LIMIT}")),
        one_joint("revolute", &format!("<origin xyz=\"1\n0 0\"/>{LIMIT}")),
        one_joint("revolute", r#"<limit effort="1" velocity="1 "/>"#),
        r#"<!DOCTYPE robot [<!ELEMENT robot ANY>]><robot name="r"><link name="a"/></robot>"#.into(),
    ];
    for xml in lenient {
        assert!(Robot::parse(&xml, "x.urdf").is_ok(), "{xml}");
    }
    let not_xml = [
        r#"<foo/><robot name="r"><link name="a"/></robot>"#,
        r#"<robot name="r"><link name="a&foo;"/></robot>"#,
        r#"<robot name="r"><link name="a<"/></robot>"#,
    ];
    for xml in not_xml {
        let e = Robot::parse(xml, "x.urdf").unwrap_err();
        assert!(matches!(e, KinematicsError::UrdfParse { .. }), "{xml}: {e}");
    }
}

/// ur3.urdf of example-robot-data 6.0.0 is an empty xacro output without a robot name: urdfdom
/// 3.0.1 says "No name given for the robot." and so do we (urdf-rs 0.10 accepted it).
#[test]
fn unnamed_robot_file_is_refused_like_urdfdom() {
    let e = Robot::read(Path::new(UR3_UNNAMED)).unwrap_err();
    assert_eq!(
        e.to_string(),
        format!("{UR3_UNNAMED}: <robot>: missing name")
    );
}

/// ≈ 20 000 nested elements inside a link (≈ 160 KB): refused with the file and the line, on a
/// thread with a small stack (no recursion on depth anywhere). The limit is libxml2's default
/// element depth (256). urdfdom 3.0.1 itself loads this file (tinyxml2 does not bound depth).
#[test]
fn issue12_item3_deep_xml_is_refused() {
    let deep = format!(
        "<robot name=\"r\">\n<link name=\"a\">\n{}{}</link></robot>",
        "<x>".repeat(20_000),
        "</x>".repeat(20_000)
    );
    let e = std::thread::Builder::new()
        .stack_size(256 * 1024)
        .spawn(move || Robot::parse(&deep, "deep.urdf").unwrap_err())
        .unwrap()
        .join()
        .unwrap();
    assert_eq!(
        e,
        KinematicsError::UrdfTooDeep {
            file: "deep.urdf".into(),
            limit: MAX_XML_DEPTH,
            line: 3
        }
    );
    assert_eq!(
        e.to_string(),
        "deep.urdf: URDF elements nest deeper than 256 levels (at line 3)"
    );
    // Exactly at the limit it loads: robot (1), link (2), then 254 more.
    let at_limit = format!(
        "<robot name=\"r\"><link name=\"a\">{}{}</link></robot>",
        "<x>".repeat(MAX_XML_DEPTH - 2),
        "</x>".repeat(MAX_XML_DEPTH - 2)
    );
    assert!(Robot::parse(&at_limit, "ok.urdf").is_ok());
    let over = at_limit
        .replacen("<x>", "<x><x>", 1)
        .replacen("</x>", "</x></x>", 1);
    assert!(matches!(
        Robot::parse(&over, "over.urdf"),
        Err(KinematicsError::UrdfTooDeep { .. })
    ));
}

/// The billion-laughs entity bomb in a document type declaration is refused by roxmltree's
/// entity-loop detector (its documented limit), quickly and without memory growth.
#[test]
fn entity_bomb_is_refused() {
    let mut s = String::from("<?xml version=\"1.0\"?><!DOCTYPE robot [<!ENTITY l0 \"lol\">");
    for i in 1..10 {
        s += &format!("<!ENTITY l{i} \"{}\">", format!("&l{};", i - 1).repeat(10));
    }
    s += "]><robot name=\"&l9;\"><link name=\"a\"/></robot>";
    let e = Robot::parse(&s, "bomb.urdf").unwrap_err();
    assert!(matches!(e, KinematicsError::UrdfParse { .. }), "{e}");
    assert!(e.to_string().contains("bomb.urdf"), "{e}");
}

#[test]
fn issue12_item9_duplicate_link_and_joint_names_are_errors() {
    let links = "<robot name=\"r\">\n<link name=\"a\"/>\n<link name=\"a\"/>\n</robot>";
    let e = Robot::parse(links, "dup.urdf").unwrap_err();
    assert_eq!(
        e.to_string(),
        "dup.urdf: two links are named `a` (lines 2 and 3)"
    );
    let joints = r#"<robot name="r"><link name="a"/><link name="b"/><link name="c"/>
<joint name="j" type="fixed"><parent link="a"/><child link="b"/></joint>
<joint name="j" type="fixed"><parent link="b"/><child link="c"/></joint></robot>"#;
    let e = Robot::parse(joints, "dup.urdf").unwrap_err();
    assert_eq!(
        e,
        KinematicsError::UrdfDuplicate {
            file: "dup.urdf".into(),
            kind: "joint",
            name: "j".into(),
            lines: [2, 3]
        }
    );
}

/// Value errors name the file, the element, the field and the value as written (the rule of
/// issue 12 item 9), in one line. Expected strings: that rule applied to each input.
#[test]
fn issue12_item9_urdf_value_errors_name_file_field_value() {
    let cases = [
        (
            one_joint("revolute", &format!(r#"<origin xyz="1 2"/>{LIMIT}"#)),
            r#"v.urdf: joint `j`: <origin xyz> = "1 2": expected three finite numbers"#,
        ),
        (
            one_joint("revolute", r#"<limit effort="1" velocity="1e400"/>"#),
            r#"v.urdf: joint `j`: <limit velocity> = "1e400": expected a finite number"#,
        ),
        (
            one_joint("revolute", r#"<limit effort="1" velocity="fast"/>"#),
            r#"v.urdf: joint `j`: <limit velocity> = "fast": expected a finite number"#,
        ),
        (
            one_joint("revolute", ""),
            "v.urdf: joint `j`: missing <limit> (required for a revolute joint)",
        ),
        (
            one_joint("hinge", ""),
            r#"v.urdf: joint `j`: type = "hinge": expected revolute, continuous, prismatic, fixed, floating or planar"#,
        ),
        (
            r#"<robot name="r" version="1.1"><link name="a"/></robot>"#.into(),
            r#"v.urdf: <robot>: version = "1.1": expected 1.0, the only URDF version urdfdom reads"#,
        ),
        (
            r#"<robot name="r"><link name="a"/><joint type="fixed"/></robot>"#.into(),
            "v.urdf: <joint> at line 1: missing name",
        ),
        (
            r#"<robot name="r"><link name="a"/><link name="b"/></robot>"#.into(),
            "v.urdf: two root links `a` and `b`: a URDF is one tree (join them with a joint)",
        ),
    ];
    for (xml, expected) in cases {
        assert_eq!(
            Robot::parse(&xml, "v.urdf").unwrap_err().to_string(),
            expected
        );
    }
    // Huge but finite axis components are still a direction (scaled before normalising).
    let huge = one_joint(
        "revolute",
        &format!(r#"<axis xyz="1e308 1e308 0"/>{LIMIT}"#),
    );
    let c = Chain::from_urdf_str(&huge, "a", "b", Vector3::z()).unwrap();
    assert!((c.home_axes()[0] - Vector3::new(1.0, 1.0, 0.0).normalize()).norm() < 1e-15);
}

/// Defaults from urdfdom: missing origin = identity, missing axis = (1, 0, 0), `<axis/>` without
/// xyz = (0, 0, 0), missing lower/upper = 0, missing mimic multiplier/offset = 1/0, first of
/// repeated elements wins.
#[test]
fn urdfdom_defaults() {
    let xml = r#"<robot name="r"><link name="a"/><link name="b"/><link name="c"/><link name="d"/>
<joint name="j1" type="revolute"><parent link="a"/><child link="b"/><limit effort="1" velocity="2"/>
  <origin xyz="1 2 3"/><origin xyz="9 9 9"/></joint>
<joint name="j2" type="continuous"><parent link="b"/><child link="c"/><axis/><mimic joint="j1"/></joint>
<joint name="j3" type="prismatic"><parent link="c"/><child link="d"/><limit effort="1" velocity="1" lower="-1"/></joint>
</robot>"#;
    let r = Robot::parse(xml, "d.urdf").unwrap();
    let j1 = r.joint("j1").unwrap();
    assert_eq!(
        (j1.origin_xyz, j1.origin_rpy, j1.axis),
        ([1.0, 2.0, 3.0], [0.0; 3], [1.0, 0.0, 0.0])
    );
    let l = j1.limit.unwrap();
    assert_eq!(
        (l.lower, l.upper, l.effort, l.velocity),
        (0.0, 0.0, 1.0, 2.0)
    );
    let j2 = r.joint("j2").unwrap();
    assert_eq!(
        (j2.kind, j2.axis, j2.limit),
        (JointType::Continuous, [0.0; 3], None)
    );
    let m = j2.mimic.as_ref().unwrap();
    assert_eq!((m.joint.as_str(), m.multiplier, m.offset), ("j1", 1.0, 0.0));
    assert_eq!(r.joint("j3").unwrap().limit.unwrap().lower, -1.0);
    // j1 with lower = upper = 0 loads and says it cannot move; j2's zero axis is an error.
    let c = r.chain("a", "b", Vector3::z()).unwrap();
    assert_eq!(
        c.warnings,
        vec![UrdfWarning::NoPositionRange {
            file: "d.urdf".into(),
            joint: "j1".into(),
            position: 0.0
        }]
    );
    let e = r.chain("a", "c", Vector3::z()).unwrap_err();
    assert_eq!(
        e.to_string(),
        r#"d.urdf: joint `j2`: <axis xyz> = "0 0 0": expected a non-zero direction"#
    );
}

/// A link that is the child of two joints is accepted by urdfdom (the file above loads), but a
/// chain through it is ambiguous: an error naming both joints.
#[test]
fn two_parent_joints_on_the_path_are_ambiguous() {
    let (_, xml, _) = urdfdom_cases()
        .into_iter()
        .find(|c| c.0 == "a link with two parent joints below one root")
        .unwrap();
    let r = Robot::parse(&xml, "t.urdf").unwrap();
    assert!(r.chain("a", "c", Vector3::z()).is_ok());
    let e = r.chain("a", "b", Vector3::z()).unwrap_err();
    assert!(
        e.to_string().starts_with(
            "t.urdf: link `b` is the child of two joints, `j` (line 1) and `m` (line 1)"
        ),
        "{e}"
    );
}

/// A continuous joint without `<limit>` has no velocity limit: loaded, and said.
#[test]
fn continuous_without_limit_is_reported() {
    let c = Robot::parse(&one_joint("continuous", ""), "c.urdf")
        .unwrap()
        .chain("a", "b", Vector3::z())
        .unwrap();
    assert_eq!(c.chain.limits()[0].max_velocity, f64::INFINITY);
    assert_eq!(
        c.warnings[0].to_string(),
        "c.urdf: no usable velocity limit on `j` (no <limit>): treated as unlimited"
    );
}

#[test]
fn bytes_that_are_not_utf8_are_refused() {
    let e = Robot::parse_bytes(b"<robot name=\"\xff\"/>", "b.urdf").unwrap_err();
    assert!(
        e.to_string()
            .starts_with("URDF `b.urdf` does not parse: not UTF-8"),
        "{e}"
    );
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    /// Bad input never panics: any cut, and any byte overwritten, of a real-looking document
    /// gives a robot or an error (the fuzzing engineer's targets extend this).
    #[test]
    fn never_panics_on_mangled_documents(cut in 0usize..400, at in 0usize..400, byte in any::<u8>()) {
        let xml = r#"<?xml version="1.0"?><robot name="r"><link name="a"/><link name="b"/><link name="c"/><joint name="j" type="revolute"><origin xyz="0 0 1" rpy="0 1.57 0"/><parent link="a"/><child link="b"/><axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="0"/><mimic joint="k"/></joint><joint name="k" type="continuous"><parent link="b"/><child link="c"/></joint></robot>"#.to_string();
        let mut bytes = xml.into_bytes();
        let at = at.min(bytes.len() - 1);
        bytes[at] = byte;
        bytes.truncate(cut.max(1).min(bytes.len()));
        if let Ok(r) = Robot::parse_bytes(&bytes, "m.urdf") {
            for base in r.links.iter() {
                for tip in r.links.iter() {
                    let _ = r.chain(&base.name, &tip.name, Vector3::z());
                }
            }
        }
    }
}

/// Writes every case of [`urdfdom_cases`] to `$URDF_CASES_DIR/NN.urdf` with its expected verdict
/// in `verdicts.txt`, for `scripts/urdfdom_verdicts.sh` to re-run urdfdom's `check_urdf` on them.
#[test]
#[ignore = "writes the cases for the urdfdom cross-check script; needs URDF_CASES_DIR"]
fn write_cases_for_check_urdf() {
    let dir = std::path::PathBuf::from(std::env::var("URDF_CASES_DIR").expect("URDF_CASES_DIR"));
    std::fs::create_dir_all(&dir).unwrap();
    let mut verdicts = String::new();
    for (i, (what, xml, accepts)) in urdfdom_cases().into_iter().enumerate() {
        std::fs::write(dir.join(format!("{i:02}.urdf")), xml).unwrap();
        verdicts += &format!(
            "{i:02} {} {what}\n",
            if accepts { "accept" } else { "refuse" }
        );
    }
    std::fs::write(dir.join("verdicts.txt"), verdicts).unwrap();
}

#[test]
fn fuzz_urdf_parser_error_quoting_a_line_break_is_one_line() {
    // Found by the `urdf` fuzz target (fuzz/regressions/urdf/): an unclosed tag before a line
    // break made the XML parser's message quote the line break itself. Expected: the rule of
    // every message (one line naming the file), the character escaped.
    let e = Robot::parse(
        "<robot name=\"r\">\n<link name=\"a\"/\n</robot>\n",
        "f.urdf",
    )
    .unwrap_err()
    .to_string();
    assert_eq!(
        e,
        "URDF `f.urdf` does not parse: expected '>' not '\\n' at 2:16"
    );
}
