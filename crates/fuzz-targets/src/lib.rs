//! # sightline-fuzz-targets: one function per fuzz target
//!
//! Every parser of sightline that reads user input (files, URIs, bytes from a device or a
//! socket) has one function here taking the raw input, `fn(&[u8])`. The function feeds the
//! input to the parser and checks, beyond "no panic", a property of the result where one
//! exists: a parsed value written back and parsed again is equal; errors are one line naming the
//! file; accepted values are finite and in their documented ranges; a stream parser gives the
//! same result however its input is split. A violated property panics, which the fuzzer reports
//! as a crash.
//!
//! Two callers share these functions:
//! - the cargo-fuzz binaries in `fuzz/fuzz_targets/` (one per entry of [`TARGETS`], nightly
//!   flags: see `docs/fuzzing.md`);
//! - `cargo test -p sightline-fuzz-targets`, which replays every file of the committed corpora
//!   (`fuzz/corpus/<target>/`) and of the recorded findings (`fuzz/regressions/<target>/`)
//!   on stable Rust, so CI catches a regression without a fuzzer. Findings in crates that this
//!   crate may not fix yet are listed in [`KNOWN_FAILING`] and skipped by that replay.
//!
//! ```
//! // Each target takes any bytes and returns; a property it checks would panic.
//! sightline_fuzz_targets::pfm(b"Pf\n2 1\n-1.0\n\0\0\x80\x3f\0\0\0\x40");
//! sightline_fuzz_targets::source_uri(b"dir:frames?fps=25");
//! assert!(sightline_fuzz_targets::target("pfm").is_some());
//! ```

use std::fmt::Display;

mod camera;
mod kinematics;
mod live;
mod ptu;
mod sim;
mod vision;

pub use camera::{middlebury_calib, opencv_xml, opencv_yaml, pfm, ros_camera_info};
pub use kinematics::urdf;
pub use live::{http_chunked, http_response_head, live_jpeg, mjpeg_multipart, source_uri};
pub use ptu::{ScriptedLink, dxl_driver, dxl_emu, dxl_head_toml, flir_driver, flir_emu};
pub use sim::{points_csv, scenario_toml, scene_toml, sim_csv, track_scene_toml};
pub use vision::{color_spec, image_io};

/// A fuzz target: its name (the cargo-fuzz binary, the corpus folder) and its function.
#[derive(Debug, Clone, Copy)]
pub struct Target {
    /// Name of the binary in `fuzz/fuzz_targets/` and of the folders `fuzz/corpus/<name>/`
    /// and `fuzz/regressions/<name>/`.
    pub name: &'static str,
    /// The function the binary and the replay call.
    pub run: fn(&[u8]),
}

/// Every target, in the order of `docs/fuzzing.md`.
pub const TARGETS: &[Target] = &[
    Target {
        name: "opencv_yaml",
        run: opencv_yaml,
    },
    Target {
        name: "opencv_xml",
        run: opencv_xml,
    },
    Target {
        name: "ros_camera_info",
        run: ros_camera_info,
    },
    Target {
        name: "middlebury_calib",
        run: middlebury_calib,
    },
    Target {
        name: "pfm",
        run: pfm,
    },
    Target {
        name: "urdf",
        run: urdf,
    },
    Target {
        name: "flir_driver",
        run: flir_driver,
    },
    Target {
        name: "flir_emu",
        run: flir_emu,
    },
    Target {
        name: "dxl_driver",
        run: dxl_driver,
    },
    Target {
        name: "dxl_emu",
        run: dxl_emu,
    },
    Target {
        name: "dxl_head_toml",
        run: dxl_head_toml,
    },
    Target {
        name: "mjpeg_multipart",
        run: mjpeg_multipart,
    },
    Target {
        name: "http_chunked",
        run: http_chunked,
    },
    Target {
        name: "http_response_head",
        run: http_response_head,
    },
    Target {
        name: "source_uri",
        run: source_uri,
    },
    Target {
        name: "live_jpeg",
        run: live_jpeg,
    },
    Target {
        name: "image_io",
        run: image_io,
    },
    Target {
        name: "color_spec",
        run: color_spec,
    },
    Target {
        name: "scenario_toml",
        run: scenario_toml,
    },
    Target {
        name: "sim_csv",
        run: sim_csv,
    },
    Target {
        name: "scene_toml",
        run: scene_toml,
    },
    Target {
        name: "points_csv",
        run: points_csv,
    },
    Target {
        name: "track_scene_toml",
        run: track_scene_toml,
    },
];

/// The target called `name`.
pub fn target(name: &str) -> Option<&'static Target> {
    TARGETS.iter().find(|t| t.name == name)
}

/// A recorded finding in a crate that its engineers are still changing: the reproducer is in
/// `fuzz/regressions/<target>/<file>`, the replay skips it, and the `#[ignore]`d test
/// `known_failing_reproducers` runs it (it passes once the crate is fixed: then delete the
/// entry).
#[derive(Debug, Clone, Copy)]
pub struct KnownFailure {
    /// The target that found it.
    pub target: &'static str,
    /// The reproducer's file name under `fuzz/regressions/<target>/`.
    pub file: &'static str,
    /// What goes wrong, in one line.
    pub finding: &'static str,
}

/// Findings not fixed yet (see [`KnownFailure`]).
pub const KNOWN_FAILING: &[KnownFailure] = &[];

/// The input as UTF-8 text (the file readers read text with `read_to_string`, which refuses
/// anything else before a parser sees it), or `None`.
pub fn text(data: &[u8]) -> Option<&str> {
    std::str::from_utf8(data).ok()
}

/// The weaker rule, for parsers whose messages do not all name the file yet: one line.
///
/// # Panics
/// When the message has a line break.
pub fn check_one_line(e: &dyn Display) {
    let msg = e.to_string();
    assert!(
        !msg.contains(['\n', '\r']),
        "error message of more than one line: {msg:?}"
    );
}

/// The rule for every error message: one line, naming `name` (the file, device or URI).
///
/// # Panics
/// When the message has a line break or does not contain `name`.
pub fn check_error(e: &dyn Display, name: &str) {
    let msg = e.to_string();
    assert!(
        !msg.contains(['\n', '\r']),
        "error message of more than one line: {msg:?}"
    );
    assert!(
        msg.contains(name),
        "error message without `{name}`: {msg:?}"
    );
}

/// Lets a panic raised inside the zune-jpeg decoder unwind to the `catch_unwind` around it
/// (in `sightline_vision::image_io` and `sightline_live::decode_jpeg`) instead of ending the
/// fuzzer: libFuzzer's panic hook aborts on every panic, even one the code under test catches.
/// Every other panic still goes to the previous hook (and aborts). Installed once; call it at
/// the start of each input of the targets that decode JPEG.
///
/// Why: zune-jpeg 0.5.15 multiplies the DC prediction by the quantiser unchecked
/// (`bitstream.rs`, finding `image_io/dc_times_quantiser_overflows`), which panics where
/// overflow checks are on (debug builds, fuzz builds) and wraps in release builds. Our decoders
/// turn that panic into an error naming the file; the fuzzer goes on past it.
pub fn let_decoder_panics_unwind() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        let next = std::panic::take_hook();
        std::panic::set_hook(Box::new(move |info| {
            let in_decoder = info
                .location()
                .is_some_and(|l| l.file().contains("/zune-jpeg-"));
            if !in_decoder {
                next(info);
            }
        }));
    });
}
