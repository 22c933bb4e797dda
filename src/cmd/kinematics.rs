//! `sightline kinematics`: forward kinematics, Jacobian and camera centre of a chain at θ.
//!
//! ```text
//! sightline kinematics (--chain ptu | --urdf FILE --base LINK --tip LINK [--axis X,Y,Z])
//!                      --theta T1,T2,... [--json]
//! ```
//! Everything is printed in the chain's base frame; angles in rad, lengths in metres.

use anyhow::bail;
use clap::ValueEnum;
use sightline_kinematics::{Chain, Forward, min_singular_value, ptu};
use std::path::PathBuf;

/// Built-in chains.
#[derive(Clone, Copy, Debug, ValueEnum)]
pub enum Preset {
    /// The paper's pan-tilt unit: L1 = e3 (pan), L2 = e1 (tilt), A0 = e3.
    Ptu,
}

#[derive(clap::Args, Debug)]
#[command(group(clap::ArgGroup::new("source").required(true).args(["chain", "urdf"])))]
pub struct Args {
    /// A built-in chain.
    #[arg(long, value_enum)]
    chain: Option<Preset>,
    /// A URDF file (with --base and --tip).
    #[arg(long, value_name = "FILE", requires_all = ["base", "tip"])]
    urdf: Option<PathBuf>,
    /// Base link of the URDF chain (everything is reported in its frame).
    #[arg(long, value_name = "LINK", requires = "urdf")]
    base: Option<String>,
    /// Tip link of the URDF chain (the camera frame, e.g. its optical frame).
    #[arg(long, value_name = "LINK", requires = "urdf")]
    tip: Option<String>,
    /// Optical axis in the tip frame [default: 0,0,1, the ROS optical-frame convention].
    #[arg(
        long,
        value_name = "X,Y,Z",
        requires = "urdf",
        allow_hyphen_values = true
    )]
    axis: Option<String>,
    /// Joint angles in rad, base → tip, comma-separated (e.g. `-1.2,0.7`).
    #[arg(
        long,
        value_name = "T1,T2,...",
        required = true,
        allow_hyphen_values = true
    )]
    theta: String,
    /// Print one JSON object instead of a table.
    #[arg(long)]
    json: bool,
}

/// The JSON output; field order is the documented key order.
#[derive(serde::Serialize)]
struct Output<'a> {
    a: [f64; 3],
    jacobian: [Vec<f64>; 3],
    camera_center: [f64; 3],
    joint_names: &'a [String],
    min_singular_value: f64,
}

fn parse_list(flag: &str, text: &str) -> anyhow::Result<Vec<f64>> {
    if text.trim().is_empty() {
        bail!("--{flag} is empty: expected comma-separated numbers");
    }
    text.split(',')
        .enumerate()
        .map(|(i, s)| {
            s.trim().parse::<f64>().map_err(|_| {
                anyhow::anyhow!(
                    "--{flag}: entry {} `{}` is not a number (in `{text}`)",
                    i + 1,
                    s.trim()
                )
            })
        })
        .collect()
}

fn load(a: &Args) -> anyhow::Result<(Chain, String)> {
    if let Some(Preset::Ptu) = a.chain {
        return Ok((Chain::ptu(), "ptu (the paper's pan-tilt unit)".into()));
    }
    let (Some(path), Some(base), Some(tip)) = (&a.urdf, &a.base, &a.tip) else {
        bail!("give --chain ptu, or --urdf FILE with --base LINK and --tip LINK");
    };
    let axis = match &a.axis {
        None => nalgebra::Vector3::z(),
        Some(s) => {
            let v = parse_list("axis", s)?;
            if v.len() != 3 {
                bail!("--axis `{s}` has {} entries: expected X,Y,Z", v.len());
            }
            nalgebra::Vector3::new(v[0], v[1], v[2])
        }
    };
    let loaded = sightline_kinematics::urdf::Robot::read(path)?.chain(base, tip, axis)?;
    // Said once: joints without a usable velocity limit, mimic tags.
    for w in &loaded.warnings {
        eprintln!("warning: {w}");
    }
    let chain = loaded.chain;
    Ok((chain, format!("{} ({base} -> {tip})", path.display())))
}

pub fn run(a: Args) -> anyhow::Result<()> {
    let (chain, label) = load(&a)?;
    // An empty --theta is the (only) valid input for a chain without joints (base = tip).
    let theta = if a.theta.trim().is_empty() && chain.dof() == 0 {
        Vec::new()
    } else {
        parse_list("theta", &a.theta)?
    };
    check_theta_magnitude(&chain, &theta)?;
    let f = chain.forward(&theta)?;
    // The PTU's σ_min is |sin θ2| in closed form (the generic 3×2 formula can be 1 ulp off).
    let sigma = match a.chain {
        Some(Preset::Ptu) => ptu::evaluate(theta[0], theta[1]).min_singular_value,
        None => min_singular_value(&f.jacobian),
    };
    if a.json {
        // `+ 0.0` turns −0.0 into 0.0 and leaves every other value unchanged.
        let row = |r: usize| {
            f.jacobian
                .row(r)
                .iter()
                .map(|v| v + 0.0)
                .collect::<Vec<f64>>()
        };
        let v3 = |v: &nalgebra::Vector3<f64>| [v.x + 0.0, v.y + 0.0, v.z + 0.0];
        let out = Output {
            a: v3(&f.a),
            jacobian: [row(0), row(1), row(2)],
            camera_center: v3(&f.camera_center),
            joint_names: chain.joint_names(),
            min_singular_value: sigma,
        };
        println!("{}", serde_json::to_string(&out)?);
    } else {
        print!("{}", table(&chain, &label, &theta, &f, sigma));
    }
    Ok(())
}

/// The largest |θ| (rad) accepted: 2²² rad ≈ 667 000 turns. Beyond it adjacent `f64` values
/// are more than 1e-9 rad apart (ulp(2²²) = 2⁻³⁰ ≈ 9.3e-10), so the angle modulo a turn, which
/// is all the pose depends on, is no longer given to the table's nine decimals: `--theta 1e308`
/// names a pose only up to a step of 2⁹⁷¹ rad, i.e. none. Refused rather than printed.
const MAX_ABS_THETA: f64 = 4_194_304.0;

fn check_theta_magnitude(chain: &Chain, theta: &[f64]) -> anyhow::Result<()> {
    for (i, t) in theta.iter().enumerate() {
        if t.is_finite() && t.abs() > MAX_ABS_THETA {
            let name = chain.joint_names().get(i).map_or("?", |n| n.as_str());
            bail!(
                "--theta: entry {} (joint `{name}`) = {t:e} rad: |theta| must be at most 2^22 = \
                 {MAX_ABS_THETA} rad (beyond it adjacent floating-point angles are more than \
                 1e-9 rad apart, so the pose is not defined to the printed precision)",
                i + 1
            );
        }
    }
    Ok(())
}

/// Nine decimals, without a "-0.000000000" for values that round to zero.
fn num(v: f64) -> String {
    let v = if v.abs() < 5e-10 { 0.0 } else { v };
    format!("{v:+.9}")
}

fn vec3(v: &nalgebra::Vector3<f64>) -> String {
    format!("[{}, {}, {}]", num(v.x), num(v.y), num(v.z))
}

fn table(chain: &Chain, label: &str, theta: &[f64], f: &Forward, sigma: f64) -> String {
    use std::fmt::Write;
    let mut s = String::new();
    let w = chain
        .joint_names()
        .iter()
        .map(|n| n.len())
        .max()
        .unwrap_or(0)
        .max(14);
    let _ = writeln!(
        s,
        "chain: {label}, {} joints (base frame; rad, m)",
        chain.dof()
    );
    let _ = writeln!(
        s,
        "  {:<w$}  {:>13}  {:>13}  {:>13}  {:>9}",
        "joint", "theta", "lower", "upper", "max vel"
    );
    for ((name, t), l) in chain.joint_names().iter().zip(theta).zip(chain.limits()) {
        let flag = if l.contains(*t) {
            ""
        } else {
            "  (outside limits)"
        };
        let _ = writeln!(
            s,
            "  {name:<w$}  {t:>+13.9}  {:>+13.9}  {:>+13.9}  {:>9.4}{flag}",
            l.lower, l.upper, l.max_velocity
        );
    }
    let _ = writeln!(s, "optical axis A    {}", vec3(&f.a));
    let _ = writeln!(s, "camera centre O_c {}", vec3(&f.camera_center));
    let _ = writeln!(s, "J_A = dA/dtheta (rows x, y, z; columns = joints):");
    for r in 0..3 {
        let row: Vec<String> = f.jacobian.row(r).iter().map(|v| num(*v)).collect();
        let _ = writeln!(s, "  [{}]", row.join(", "));
    }
    let _ = writeln!(s, "min singular value {sigma:.9}");
    s
}
