//! Reading a URDF document into a [`Robot`] with urdfdom's rules (see the module docs of
//! [`crate::urdf`]).

use super::{Joint, JointType, Limit, Link, MAX_XML_DEPTH, Mimic, Robot};
use crate::KinematicsError;
use roxmltree::{Document, Node, ParsingOptions};

/// The XML options: a document type declaration is allowed (urdfdom's tinyxml2 skips
/// `<!DOCTYPE robot>`); roxmltree's entity-loop detector refuses entity bombs.
fn options<'a>() -> ParsingOptions<'a> {
    ParsingOptions {
        allow_dtd: true,
        ..ParsingOptions::default()
    }
}

/// How many distinct undeclared namespace prefixes are declared before giving up.
const MAX_UNDECLARED_PREFIXES: usize = 16;

/// Parses `text`; when it uses namespace prefixes it never declares (e.g. a `xacro:` element left
/// by a tool), declares them on the root element in `storage` and parses that. tinyxml2, which
/// urdfdom uses, is not namespace-aware and reads such files; roxmltree refuses them.
fn parse_xml<'s>(text: &'s str, storage: &'s mut String) -> Result<Document<'s>, roxmltree::Error> {
    let first = match Document::parse_with_options(text, options()) {
        Err(roxmltree::Error::UnknownNamespace(prefix, _)) => prefix,
        other => return other,
    };
    let mut prefixes = vec![first];
    loop {
        let candidate = declare_prefixes(text, &prefixes);
        match Document::parse_with_options(&candidate, options()) {
            Err(roxmltree::Error::UnknownNamespace(p, _))
                if prefixes.len() < MAX_UNDECLARED_PREFIXES && !prefixes.contains(&p) =>
            {
                prefixes.push(p)
            }
            _ => {
                *storage = candidate;
                break;
            }
        }
    }
    let storage: &'s String = storage;
    Document::parse_with_options(storage, options())
}

/// `text` with `xmlns:p="urn:sightline:undeclared:p"` added to the root element's start tag for
/// each prefix (unchanged when the start tag cannot be found; the parser then reports the error).
fn declare_prefixes(text: &str, prefixes: &[String]) -> String {
    let Some(at) = root_name_end(text) else {
        return text.to_owned();
    };
    let mut out = String::with_capacity(text.len() + 64 * prefixes.len());
    out.push_str(&text[..at]);
    for p in prefixes {
        out.push_str(&format!(" xmlns:{p}=\"urn:sightline:undeclared:{p}\""));
    }
    out.push_str(&text[at..]);
    out
}

/// The byte offset just after the root element's name: skips a BOM, whitespace, the XML
/// declaration and processing instructions, comments and a document type declaration.
fn root_name_end(text: &str) -> Option<usize> {
    let mut i = text.strip_prefix('\u{feff}').map_or(0, |_| 3);
    let b = text.as_bytes();
    loop {
        while i < b.len() && b[i].is_ascii_whitespace() {
            i += 1;
        }
        let rest = &text[i..];
        if rest.starts_with("<?") {
            i += rest.find("?>")? + 2;
        } else if rest.starts_with("<!--") {
            i += rest.find("-->")? + 3;
        } else if rest.starts_with("<!") {
            // A document type declaration, possibly with an internal subset in brackets.
            let mut depth = 0usize;
            let end = rest.char_indices().find(|&(_, c)| {
                match c {
                    '[' => depth += 1,
                    ']' => depth = depth.saturating_sub(1),
                    '>' if depth == 0 => return true,
                    _ => {}
                }
                false
            })?;
            i += end.0 + 1;
        } else if let Some(tag) = rest.strip_prefix('<') {
            let name = tag
                .find(|c: char| c.is_whitespace() || c == '/' || c == '>')
                .unwrap_or(tag.len());
            return Some(i + 1 + name);
        } else {
            return None;
        }
    }
}

/// 1-based line of a node in the document.
fn line(doc: &Document, node: Node) -> u32 {
    doc.text_pos_at(node.range().start).row
}

/// Refuses documents nested deeper than [`MAX_XML_DEPTH`] elements (one pass, no recursion).
fn check_depth(doc: &Document, file: &str) -> Result<(), KinematicsError> {
    // Depth of each node by id; a parent always precedes its children in document order.
    let mut depth = vec![0u32; doc.descendants().count() + 1];
    for node in doc.descendants() {
        let d = node.parent().map_or(0, |p| depth[p.id().get_usize()]) + 1;
        depth[node.id().get_usize()] = d;
        // The document node is depth 1, so the root element is 2.
        if node.is_element() && d as usize > MAX_XML_DEPTH + 1 {
            return Err(KinematicsError::UrdfTooDeep {
                file: file.to_owned(),
                limit: MAX_XML_DEPTH,
                line: line(doc, node),
            });
        }
    }
    Ok(())
}

/// Everything that labels one parse: the file and the document (for line numbers).
struct Ctx<'d, 'i> {
    file: &'d str,
    doc: &'d Document<'i>,
    /// The namespace of `<robot>`: URDF elements are those in it (tinyxml2 matches the qualified
    /// name, so `<xacro:link>` is not a link there either).
    ns: Option<&'d str>,
}

impl<'d, 'i> Ctx<'d, 'i> {
    /// `el` is a `<name>` element of the document's URDF namespace.
    fn is(&self, el: Node, name: &str) -> bool {
        el.is_element() && el.tag_name().name() == name && el.tag_name().namespace() == self.ns
    }

    /// The first child element `<name>` (urdfdom reads only the first of each).
    fn first<'a>(&self, el: Node<'a, 'i>, name: &str) -> Option<Node<'a, 'i>> {
        el.children().find(|c| self.is(*c, name))
    }

    fn value_error(
        &self,
        element: &str,
        field: String,
        value: &str,
        expected: &'static str,
    ) -> KinematicsError {
        KinematicsError::UrdfValue {
            file: self.file.to_owned(),
            element: element.to_owned(),
            field,
            value: value.to_owned(),
            expected,
        }
    }

    fn missing(&self, element: &str, field: &str) -> KinematicsError {
        KinematicsError::UrdfMissing {
            file: self.file.to_owned(),
            element: element.to_owned(),
            field: field.to_owned(),
        }
    }

    /// A required or optional number attribute `<tag attr="…">`.
    fn number(
        &self,
        element: &str,
        el: Node,
        tag: &str,
        attr: &str,
    ) -> Result<Option<f64>, KinematicsError> {
        let Some(text) = el.attribute(attr) else {
            return Ok(None);
        };
        parse_number(text).map(Some).ok_or_else(|| {
            self.value_error(element, format!("<{tag} {attr}>"), text, "a finite number")
        })
    }

    /// An optional 3-vector attribute `<tag attr="x y z">`.
    fn vector(
        &self,
        element: &str,
        el: Node,
        tag: &str,
        attr: &str,
    ) -> Result<Option<[f64; 3]>, KinematicsError> {
        let Some(text) = el.attribute(attr) else {
            return Ok(None);
        };
        parse_vector(text).map(Some).ok_or_else(|| {
            self.value_error(
                element,
                format!("<{tag} {attr}>"),
                text,
                "three finite numbers",
            )
        })
    }
}

/// A number as urdfdom's `strToDouble` reads one (C locale `istream >> double`): decimal digits,
/// sign, point and exponent only, so `nan`, `inf` and hexadecimal are refused, and so is a value
/// that overflows (`1e400`). Surrounding whitespace is allowed.
pub(crate) fn parse_number(text: &str) -> Option<f64> {
    let t = text.trim();
    if t.is_empty()
        || !t
            .bytes()
            .all(|c| c.is_ascii_digit() || matches!(c, b'+' | b'-' | b'.' | b'e' | b'E'))
    {
        return None;
    }
    t.parse::<f64>().ok().filter(|v| v.is_finite())
}

/// Exactly three numbers separated by whitespace (urdfdom's `Vector3::init`).
pub(crate) fn parse_vector(text: &str) -> Option<[f64; 3]> {
    let mut it = text.split_ascii_whitespace();
    let v = [
        parse_number(it.next()?)?,
        parse_number(it.next()?)?,
        parse_number(it.next()?)?,
    ];
    it.next().is_none().then_some(v)
}

/// urdfdom's `URDFVersion`: absent, or `major.minor` equal to 1.0.
fn check_version(ctx: &Ctx, robot: Node) -> Result<(), KinematicsError> {
    let Some(v) = robot.attribute("version") else {
        return Ok(());
    };
    let parts: Vec<&str> = v.split('.').collect();
    let num = |s: &str| s.trim_start().parse::<i64>().ok().filter(|n| *n >= 0);
    let ok = parts.len() == 2 && num(parts[0]) == Some(1) && num(parts[1]) == Some(0);
    if ok {
        Ok(())
    } else {
        Err(ctx.value_error(
            "<robot>",
            "version".into(),
            v,
            "1.0, the only URDF version urdfdom reads",
        ))
    }
}

fn joint_type(text: &str) -> Option<JointType> {
    Some(match text {
        "revolute" => JointType::Revolute,
        "continuous" => JointType::Continuous,
        "prismatic" => JointType::Prismatic,
        "fixed" => JointType::Fixed,
        "floating" => JointType::Floating,
        "planar" => JointType::Planar,
        _ => return None,
    })
}

fn read_joint(ctx: &Ctx, el: Node) -> Result<Joint, KinematicsError> {
    let line = line(ctx.doc, el);
    let Some(name) = el.attribute("name") else {
        return Err(ctx.missing(&format!("<joint> at line {line}"), "name"));
    };
    let label = format!("joint `{name}`");
    let label = label.as_str();
    let (mut origin_xyz, mut origin_rpy) = ([0.0; 3], [0.0; 3]);
    if let Some(o) = ctx.first(el, "origin") {
        origin_xyz = ctx.vector(label, o, "origin", "xyz")?.unwrap_or(origin_xyz);
        origin_rpy = ctx.vector(label, o, "origin", "rpy")?.unwrap_or(origin_rpy);
    }
    let link_of = |tag: &str| {
        ctx.first(el, tag)
            .and_then(|p| p.attribute("link"))
            .unwrap_or("")
            .to_owned()
    };
    let (parent, child) = (link_of("parent"), link_of("child"));
    let Some(type_text) = el.attribute("type") else {
        return Err(ctx.missing(label, "type"));
    };
    let kind = joint_type(type_text).ok_or_else(|| {
        ctx.value_error(
            label,
            "type".into(),
            type_text,
            "revolute, continuous, prismatic, fixed, floating or planar",
        )
    })?;
    // urdfdom parses the axis only for joints that move about or along one; `<axis/>` without
    // `xyz` leaves it at zero.
    let axis = match kind {
        JointType::Fixed | JointType::Floating => [0.0; 3],
        _ => match ctx.first(el, "axis") {
            None => [1.0, 0.0, 0.0],
            Some(a) => ctx.vector(label, a, "axis", "xyz")?.unwrap_or([0.0; 3]),
        },
    };
    let limit = match ctx.first(el, "limit") {
        Some(l) => {
            let get = |attr| ctx.number(label, l, "limit", attr);
            Some(Limit {
                lower: get("lower")?.unwrap_or(0.0),
                upper: get("upper")?.unwrap_or(0.0),
                effort: get("effort")?.ok_or_else(|| ctx.missing(label, "<limit effort>"))?,
                velocity: get("velocity")?.ok_or_else(|| ctx.missing(label, "<limit velocity>"))?,
            })
        }
        None if matches!(kind, JointType::Revolute | JointType::Prismatic) => {
            return Err(ctx.missing(
                label,
                &format!("<limit> (required for a {type_text} joint)"),
            ));
        }
        None => None,
    };
    let mimic = match ctx.first(el, "mimic") {
        Some(m) => Some(Mimic {
            joint: m
                .attribute("joint")
                .ok_or_else(|| ctx.missing(label, "<mimic joint>"))?
                .to_owned(),
            multiplier: ctx.number(label, m, "mimic", "multiplier")?.unwrap_or(1.0),
            offset: ctx.number(label, m, "mimic", "offset")?.unwrap_or(0.0),
        }),
        None => None,
    };
    Ok(Joint {
        name: name.to_owned(),
        kind,
        parent,
        child,
        origin_xyz,
        origin_rpy,
        axis,
        limit,
        mimic,
        line,
    })
}

/// Checks urdfdom's tree rules (`initTree`, `initRoot`) and returns the root link.
fn check_tree(file: &str, links: &[Link], joints: &[Joint]) -> Result<String, KinematicsError> {
    let structure = |message: String| KinematicsError::UrdfStructure {
        file: file.to_owned(),
        message,
    };
    let known = |name: &str| links.iter().any(|l| l.name == name);
    let mut has_parent = std::collections::HashSet::new();
    for j in joints {
        if j.parent.is_empty() || j.child.is_empty() {
            return Err(structure(format!(
                "joint `{}` (line {}) lacks a <parent link> or <child link>",
                j.name, j.line
            )));
        }
        for (role, link) in [("child", &j.child), ("parent", &j.parent)] {
            if !known(link) {
                return Err(structure(format!(
                    "joint `{}` (line {}): {role} link `{link}` is not declared by any <link>",
                    j.name, j.line
                )));
            }
        }
        has_parent.insert(j.child.as_str());
    }
    let roots: Vec<&str> = links
        .iter()
        .map(|l| l.name.as_str())
        .filter(|n| !has_parent.contains(n))
        .collect();
    match roots.as_slice() {
        [root] => Ok((*root).to_owned()),
        [] => Err(structure(
            "no root link: every link is the child of a joint (the joints form a cycle)".into(),
        )),
        [a, b, ..] => Err(structure(format!(
            "two root links `{a}` and `{b}`: a URDF is one tree (join them with a joint)"
        ))),
    }
}

/// Parses a URDF document (see [`Robot::parse`]).
pub(super) fn parse(xml: &str, file: &str) -> Result<Robot, KinematicsError> {
    let mut storage = String::new();
    // roxmltree quotes the offending character as it is: a line break made a two-line message
    // (found by the `urdf` fuzz target); escaped, the message stays one line.
    let doc = parse_xml(xml, &mut storage).map_err(|e| KinematicsError::UrdfParse {
        source_name: file.to_owned(),
        message: sightline_io::escape_controls(&e.to_string()),
    })?;
    check_depth(&doc, file)?;
    let root = doc.root_element();
    let ctx = Ctx {
        file,
        doc: &doc,
        ns: root.tag_name().namespace(),
    };
    if root.tag_name().name() != "robot" {
        return Err(KinematicsError::UrdfStructure {
            file: file.to_owned(),
            message: format!(
                "the root element is <{}>, not <robot>",
                root.tag_name().name()
            ),
        });
    }
    let Some(name) = root.attribute("name") else {
        return Err(ctx.missing("<robot>", "name"));
    };
    check_version(&ctx, root)?;
    let mut links: Vec<Link> = Vec::new();
    let mut joints: Vec<Joint> = Vec::new();
    let mut seen_links = std::collections::HashMap::new();
    let mut seen_joints = std::collections::HashMap::new();
    let duplicate =
        |kind: &'static str, name: &str, first: u32, second: u32| KinematicsError::UrdfDuplicate {
            file: file.to_owned(),
            kind,
            name: name.to_owned(),
            lines: [first, second],
        };
    for el in root.children().filter(|c| ctx.is(*c, "link")) {
        // urdfdom keeps a <link> without a name as the link "" (its parseLink error is ignored).
        let link = Link {
            name: el.attribute("name").unwrap_or("").to_owned(),
            line: line(&doc, el),
        };
        if let Some(&first) = seen_links.get(&link.name) {
            return Err(duplicate("link", &link.name, first, link.line));
        }
        seen_links.insert(link.name.clone(), link.line);
        links.push(link);
    }
    if links.is_empty() {
        return Err(KinematicsError::UrdfStructure {
            file: file.to_owned(),
            message: "no <link> element".into(),
        });
    }
    for el in root.children().filter(|c| ctx.is(*c, "joint")) {
        let j = read_joint(&ctx, el)?;
        if let Some(&first) = seen_joints.get(&j.name) {
            return Err(duplicate("joint", &j.name, first, j.line));
        }
        seen_joints.insert(j.name.clone(), j.line);
        joints.push(j);
    }
    let root_link = check_tree(file, &links, &joints)?;
    Ok(Robot {
        name: name.to_owned(),
        source: file.to_owned(),
        links,
        joints,
        root: root_link,
    })
}
