//! The options of `sightline track --live`.

use sightline_rig::PoseMode;

/// The options of `track --live` (flattened into `sightline track`'s arguments; `--calib`,
/// `--range`, `--sample-time`, `--controller`, `--lost`, `--select`, `--out`, `--json` are
/// shared with the offline modes).
#[derive(clap::Args, Default)]
pub struct LiveArgs {
    /// Track live: cameras (--left/--right) and a head (--head) at period --sample-time, until
    /// --duration or Ctrl-C (which halts the head and still writes the outputs).
    #[arg(
        long,
        requires_all = ["head", "left", "calib", "sample_time"],
        conflicts_with_all = ["scene", "left_dir", "steps", "delay", "theta0", "capture_theta",
                              "realtime", "save_frames"]
    )]
    pub live: bool,
    /// The head, as `sightline ptu --device`: tcp://HOST:PORT (FLIR over Ethernet) or a serial
    /// device (/dev/ttyUSB0, a pty link; FLIR, or Dynamixel with --protocol dynamixel). The
    /// in-process emu: units run on simulated time and are refused (use `sightline twin` or
    /// `sightline ptu-emu` for an emulated unit on the wall clock).
    #[arg(long, value_name = "DEV", requires = "live")]
    pub head: Option<String>,
    /// Dynamixel head file of a --protocol dynamixel head (servo IDs, signs, zero offsets; as
    /// `sightline ptu --head`) [default: ID 1 pan, ID 2 tilt].
    #[arg(long, value_name = "HEAD.toml", requires = "live")]
    pub head_file: Option<std::path::PathBuf>,
    /// Protocol of a serial head: flir or dynamixel [default: flir].
    #[arg(long, value_name = "PROTOCOL", requires = "live")]
    pub protocol: Option<String>,
    /// Baud rate of a serial head [default: 9600 FLIR, 57600 Dynamixel].
    #[arg(long, value_name = "N", requires = "live")]
    pub baud: Option<u32>,
    /// Left camera: http://…/left.mjpg, v4l2:/dev/videoN, dir:PATH, or sbs:URI (both images
    /// side by side; then no --right).
    #[arg(long, value_name = "SRC", requires = "live")]
    pub left: Option<String>,
    /// Right camera (the reference camera of the calibration).
    #[arg(long, value_name = "SRC", requires = "live")]
    pub right: Option<String>,
    /// How long to run (s), including the latency check's samples [default: until Ctrl-C].
    #[arg(
        long,
        value_name = "SECONDS",
        requires = "live",
        allow_negative_numbers = true
    )]
    pub duration: Option<f64>,
    /// Head pose that turns the target direction into A_d: capture (at the image's exposure,
    /// default) or processing (the paper's choice).
    #[arg(long, value_name = "capture|processing", requires = "live")]
    pub pose: Option<PoseMode>,
    /// Track even when the law is not stable at the latency measured over the first samples
    /// (a warning instead of a refusal).
    #[arg(long, requires = "live")]
    pub insist: bool,
    /// Also record every used frame pair and the head states into OUT/recording (replay with
    /// --left-dir OUT/recording).
    #[arg(long, requires = "live")]
    pub record: bool,
    /// Serve the live console (docs/console.md) on ADDR (HOST:PORT, port 0 = any free port;
    /// loopback only unless --allow-remote): images, plots, halt/resume, controller, gain,
    /// colour. With --live every --controller given can be switched to (the first runs).
    #[arg(long, value_name = "ADDR")]
    pub serve: Option<String>,
    /// Allow --serve on an address other than loopback (anyone who can reach it can halt and
    /// steer the head; the page says so).
    #[arg(long, requires = "serve")]
    pub allow_remote: bool,
}
