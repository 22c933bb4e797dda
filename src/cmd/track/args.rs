//! The arguments of `sightline track` and `sightline demo`.

use std::path::PathBuf;

use sightline_track::LostPolicy;

/// `sightline track`: a synthetic scene (`--scene`) or the paper's offline mode
/// (`--left-dir/--right-dir`).
#[derive(clap::Args)]
pub struct TrackArgs {
    /// Track scene TOML (rig, target, backdrop, controllers, vision, lost policy).
    #[arg(long, value_name = "SCENE.toml", conflicts_with_all = ["left_dir", "right_dir", "calib"])]
    pub scene: Option<PathBuf>,
    /// Folder of left images (paired with --right-dir by sorted file name).
    #[arg(long, value_name = "DIR", requires_all = ["right_dir", "calib", "sample_time"])]
    pub left_dir: Option<PathBuf>,
    /// Folder of right images (the reference camera).
    #[arg(long, value_name = "DIR", requires = "left_dir")]
    pub right_dir: Option<PathBuf>,
    /// Stereo calibration (OpenCV YAML/XML with M1, D1, M2, D2, R, T; with --live also an
    /// http://…/calib.yml URL, as the twin serves it).
    #[arg(long, value_name = "STEREO.yml")]
    pub calib: Option<PathBuf>,
    /// HSV range `H,S,V:H,S,V` (OpenCV scale, H in [0,180)); repeat for a union.
    #[arg(long = "range", value_name = "H,S,V:H,S,V")]
    pub ranges: Vec<String>,
    /// Sample time T in seconds (image sequences).
    #[arg(long, value_name = "SECONDS", allow_negative_numbers = true)]
    pub sample_time: Option<f64>,
    /// Head pose the images were captured at, `pan,tilt` in rad (sequences: default θ0; with
    /// --scene: render every frame from this fixed pose, the offline mode on synthetic data).
    #[arg(
        long,
        value_delimiter = ',',
        allow_hyphen_values = true,
        value_name = "T1,T2"
    )]
    pub capture_theta: Vec<f64>,
    /// Initial joint angles of the simulated head, `pan,tilt` in rad (default: the scene's, or
    /// the paper's π/2,π/3).
    #[arg(
        long,
        value_delimiter = ',',
        allow_hyphen_values = true,
        value_name = "T1,T2"
    )]
    pub theta0: Vec<f64>,
    /// Controllers to run (comma-separated or repeated): dismc, pid, smc, xu-abidi,
    /// dismc-tangent, with the paper's gains (default: the scene's; dismc,pid for sequences).
    #[arg(long = "controller", value_delimiter = ',', value_name = "KIND")]
    pub controllers: Vec<String>,
    /// Lost-target policy: hold, stop, predict (5 frames) or predict:N.
    #[arg(long, value_name = "POLICY")]
    pub lost: Option<LostPolicy>,
    /// Measurement delay in whole samples.
    #[arg(long, value_name = "N", allow_negative_numbers = true)]
    pub delay: Option<usize>,
    /// Blob selection: largest, ball or nearest:X,Y.
    #[arg(long, value_name = "POLICY")]
    pub select: Option<String>,
    /// Override the scene's number of steps.
    #[arg(long, value_name = "N", allow_negative_numbers = true)]
    pub steps: Option<usize>,
    /// Run on the wall clock at period T (Ctrl-C stops and still writes the trace so far).
    #[arg(long)]
    pub realtime: bool,
    /// Output directory (created if missing).
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// Also save every rendered pair of the first controller's run as
    /// `DIR/left/NNN.png`, `DIR/right/NNN.png` (scenes only; input for `--left-dir`).
    #[arg(long, value_name = "DIR")]
    pub save_frames: Option<PathBuf>,
    /// Print the summary as JSON instead of a table.
    #[arg(long)]
    pub json: bool,
    #[command(flatten)]
    pub live: Box<crate::cmd::live::LiveArgs>,
}

/// `sightline demo`: the embedded default scene, DISMC beside PID.
#[derive(clap::Args, Default)]
pub struct DemoArgs {
    /// Output directory (default `out/demo`).
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Print the summary as JSON instead of a table.
    #[arg(long)]
    pub json: bool,
}
