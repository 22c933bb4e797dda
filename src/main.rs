//! `sightline`: the command-line front end. Glue only: parsing, files, printing.
//! Every algorithm lives in a library crate under `crates/`.

// The clap doc comments double as `--help` text and use interval notation such as `[0,255]`,
// which rustdoc would otherwise read as intra-doc links.
#![allow(rustdoc::broken_intra_doc_links)]

use clap::{Parser, Subcommand};

mod cmd;

#[derive(Parser)]
#[command(
    name = "sightline",
    version,
    about = "Point a camera head at a moving target and keep it there (DISMC visual tracking)",
    long_about = "Point a camera head at a moving target and keep it there.\n\
                  With no subcommand, runs `sightline demo` (the embedded default scene)."
)]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
}

#[derive(Subcommand)]
enum Command {
    /// Forward kinematics, Jacobian and camera centre of a chain at a joint vector.
    Kinematics(cmd::kinematics::Args),
    /// The paper's experiment (DISMC vs PID): traces, metrics, figures, report.
    Paper(cmd::control::PaperArgs),
    /// Run any scenario file (one or several controllers).
    Simulate(cmd::control::SimulateArgs),
    /// Grid over the DISMC gain G (and T) against Theorem 1's bound.
    Sweep(cmd::control::SweepArgs),
    /// HSV colour segmentation of one image.
    Hsv(cmd::vision::HsvArgs),
    /// Locate a coloured target in a stereo pair (segment both, triangulate).
    Locate(cmd::locate::Args),
    /// In-process micro-benchmarks.
    #[command(subcommand)]
    Bench(cmd::vision::BenchCommand),
    /// Stereo calibration from chessboard images.
    Calibrate(cmd::calibrate::Args),
    /// The closed loop from stereo images (a synthetic scene or image sequences).
    Track(cmd::track::TrackArgs),
    /// The embedded default demo (also what runs with no subcommand).
    Demo(cmd::track::DemoArgs),
    /// The digital twin: an emulated FLIR PTU and two cameras rendered from its pose.
    Twin(cmd::twin::TwinArgs),
    /// Drive a pan-tilt unit: FLIR PTU (serial, TCP), Dynamixel head, or an emulated one.
    Ptu(cmd::ptu::Args),
    /// Serve an emulated pan-tilt unit on loopback TCP or a pseudo-terminal.
    PtuEmu(cmd::ptu_emu::Args),
}

/// Die quietly on a closed pipe (`sightline ... | head`), like other Unix tools, instead of
/// panicking in `println!`.
fn restore_sigpipe() {
    #[cfg(unix)]
    // SAFETY: called once at start-up before any other thread exists; SIG_DFL is a valid handler.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
}

fn main() -> std::process::ExitCode {
    restore_sigpipe();
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) => exit_on_clap_error(e),
    };
    let result = match cli.command {
        None => cmd::track::demo(cmd::track::DemoArgs::default()),
        Some(Command::Kinematics(a)) => cmd::kinematics::run(a),
        Some(Command::Paper(a)) => cmd::control::paper(a),
        Some(Command::Simulate(a)) => cmd::control::simulate(a),
        Some(Command::Sweep(a)) => cmd::control::sweep(a),
        Some(Command::Hsv(a)) => cmd::vision::hsv(a),
        Some(Command::Locate(a)) => cmd::locate::run(a),
        Some(Command::Bench(a)) => cmd::vision::bench(a),
        Some(Command::Calibrate(a)) => cmd::calibrate::run(a),
        Some(Command::Track(a)) => cmd::track::track(a),
        Some(Command::Demo(a)) => cmd::track::demo(a),
        Some(Command::Twin(a)) => cmd::twin::run(a),
        Some(Command::Ptu(a)) => cmd::ptu::run(a),
        Some(Command::PtuEmu(a)) => cmd::ptu_emu::run(a),
    };
    match result {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            std::process::ExitCode::FAILURE
        }
    }
}

/// `--help`/`--version` print as clap does; a usage error prints as one line (clap's message and
/// any `tip:` joined, without the usage block) and exits with clap's code (2).
fn exit_on_clap_error(e: clap::Error) -> ! {
    use clap::error::ErrorKind;
    if matches!(
        e.kind(),
        ErrorKind::DisplayHelp
            | ErrorKind::DisplayVersion
            | ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand
    ) {
        e.exit();
    }
    let text = e.to_string();
    let msg = text
        .lines()
        .map(str::trim)
        .take_while(|l| !l.starts_with("Usage:") && !l.starts_with("For more information"))
        .filter(|l| !l.is_empty())
        .collect::<Vec<_>>()
        .join(" ");
    eprintln!("{msg}");
    std::process::exit(e.exit_code());
}
