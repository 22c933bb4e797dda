//! `record`: every frame pair the loop used, with its timestamps and the head's states, in a
//! folder that [`Recording`] reads back and [`replay`] turns into the **same detections**.
//!
//! ## Layout (version 1)
//! ```text
//! DIR/recording.json   header: format, version, sample time, image size, sources, head,
//!                      joint names, pose mode, pairs written, complete (false until the end)
//! DIR/calib.yml        the stereo calibration the run used (OpenCV FileStorage)
//! DIR/frames.csv       one row per used pair (see below), written as the run goes
//! DIR/heads.csv        every joint state the loop read: t, source (read | command), θ, θ̇
//! DIR/left/NNNNNN.jpg  the left image of pair k = NNNNNN: the camera's JPEG bytes unchanged,
//! DIR/right/NNNNNN.jpg or .png (lossless) when the source gave no JPEG; for a side-by-side
//!                      (`sbs:`) source both are the one side-by-side JPEG (the right file a
//!                      hard link to the left one), `frames.csv` saying which half is which
//! ```
//! So every recording, of two cameras or of one side-by-side camera, replays with the same
//! `sightline track --left-dir DIR/left --right-dir DIR/right` (the recording beside the left
//! folder is found and read through [`Recording::source`]). Recordings written before this
//! layout kept a side-by-side JPEG in `DIR/sbs/`; `frames.csv` names it, so they still load.
//! `frames.csv` columns: `k, left_file, right_file, left_region, right_region` (`whole`,
//! `left-half`, `right-half`: which part of the file the image is), `left_seq, right_seq`,
//! `left_stamp, right_stamp` (`driver`, `stream`, `schedule`, `arrival`), `t_left, t_right`
//! (capture instants), `t_taken` (the pair taken by the loop), `t_read` (the sample's joint
//! reading), `pose_lookup` (`interpolated`, `clamped`, `extrapolated`, `processing`),
//! `pose_theta_1..n` (the pose that turned `V_s` into `A_d`), `read_theta_1..n` (the reading).
//! Times are seconds on the head's time axis (`sightline_head::JointState::t`), printed with
//! the shortest digits that read back to the same `f64`. Files are named by the sample `k` at
//! which the pair was first used; a sample that reused a pair adds no row.
//!
//! Decoding the recorded bytes with the same decoder as the live source
//! ([`sightline_live::decode_jpeg`], then the same half-width split for `sbs:`) reproduces the
//! live pixels exactly, so the same detector gives the same blobs.

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::mpsc::{Receiver, SyncSender, sync_channel};
use std::thread::JoinHandle;
use std::time::Instant;

use image::RgbImage;
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};
use sightline_camera::StereoRig;
use sightline_head::JointState;
use sightline_kinematics::Chain;
use sightline_live::{Frame, Region, StampSource, split_side_by_side};
use sightline_scene::CameraPose;
use sightline_track::{Acquired, FrameSource, Localizer, Measurement, PairBuffer};

use crate::error::RigError;

/// The `format` of `recording.json`.
pub const RECORDING_FORMAT: &str = "sightline-live-recording";
/// The layout version this crate writes and reads.
pub const RECORDING_VERSION: u32 = 1;
/// Pairs the writer thread may hold before the loop waits for the disk.
const QUEUE: usize = 64;

/// `recording.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RecordingHeader {
    /// [`RECORDING_FORMAT`].
    pub format: String,
    /// [`RECORDING_VERSION`].
    pub version: u32,
    /// Sample time T (s).
    pub sample_time: f64,
    /// The calibration's image size (px), when known.
    pub image_size: Option<[u32; 2]>,
    /// Both images come from one side-by-side source.
    pub side_by_side: bool,
    /// The left source.
    pub left: String,
    /// The right source.
    pub right: String,
    /// The head's device string.
    pub head: String,
    /// Joint names, in the order of the `theta` columns.
    pub joint_names: Vec<String>,
    /// `capture` or `processing`.
    pub pose: String,
    /// The calibration file in the folder, if written.
    pub calibration: Option<String>,
    /// Pairs written.
    pub pairs: usize,
    /// Joint states written.
    pub head_states: usize,
    /// The run ended and every file was flushed.
    pub complete: bool,
}

/// Where a frame's pixels came from, as the recorder stores them.
#[derive(Debug, Clone)]
pub(crate) enum FrameBytes {
    /// The source's JPEG and which part of it the frame is.
    Jpeg(Arc<[u8]>, Region),
    /// Decoded pixels only (stored as PNG).
    Pixels(RgbImage),
}

impl FrameBytes {
    pub(crate) fn of(frame: &Frame) -> FrameBytes {
        match &frame.encoded {
            Some(e) => FrameBytes::Jpeg(e.jpeg.clone(), e.region),
            None => FrameBytes::Pixels(frame.image.clone()),
        }
    }
}

/// One used pair, for the writer.
#[derive(Debug, Clone)]
pub(crate) struct PairRecord {
    pub(crate) k: usize,
    pub(crate) left: FrameBytes,
    pub(crate) right: FrameBytes,
    pub(crate) seq: [u64; 2],
    pub(crate) stamp: [StampSource; 2],
    pub(crate) t_capture: [f64; 2],
    pub(crate) t_taken: f64,
    pub(crate) t_read: f64,
    pub(crate) pose_lookup: &'static str,
    pub(crate) pose_theta: Vec<f64>,
    pub(crate) read_theta: Vec<f64>,
}

enum Msg {
    Pair(Box<PairRecord>),
    State(JointState, &'static str),
}

/// The writer: a thread that writes files as the loop hands pairs over (the loop never waits
/// for the disk unless [`QUEUE`] pairs are pending).
pub(crate) struct RecordWriter {
    dir: PathBuf,
    header: RecordingHeader,
    tx: Option<SyncSender<Msg>>,
    thread: Option<JoinHandle<Result<(usize, usize), RigError>>>,
}

fn rec_err(path: &Path, e: impl std::fmt::Display) -> RigError {
    RigError::Record {
        path: path.to_path_buf(),
        message: e.to_string(),
    }
}

fn num(v: f64) -> String {
    if v.is_finite() {
        format!("{v:?}")
    } else {
        String::new()
    }
}

fn region_name(r: Region) -> &'static str {
    match r {
        Region::Whole => "whole",
        Region::LeftHalf => "left-half",
        Region::RightHalf => "right-half",
    }
}

fn stamp_name(s: StampSource) -> String {
    s.to_string()
}

fn write_header(dir: &Path, header: &RecordingHeader) -> Result<(), RigError> {
    let path = dir.join("recording.json");
    let mut text = serde_json::to_string_pretty(header).map_err(|e| rec_err(&path, e))?;
    text.push('\n');
    sightline_report::write_atomic(&path, text.as_bytes())?;
    Ok(())
}

impl RecordWriter {
    /// Create `dir` (refused when it already holds a recording: nothing is overwritten), write
    /// the header and the calibration, start the writer thread.
    pub(crate) fn create(
        dir: &Path,
        mut header: RecordingHeader,
        rig: &StereoRig,
    ) -> Result<RecordWriter, RigError> {
        if dir.join("recording.json").exists() {
            return Err(rec_err(
                dir,
                "already holds a recording (recording.json); choose another folder",
            ));
        }
        for sub in ["", "left", "right"] {
            let p = dir.join(sub);
            std::fs::create_dir_all(&p).map_err(|e| rec_err(&p, e))?;
        }
        let calib = dir.join("calib.yml");
        sightline_report::write_atomic(&calib, rig.to_storage().to_yaml_string().as_bytes())?;
        header.calibration = Some("calib.yml".into());
        write_header(dir, &header)?;
        let n = header.joint_names.len();
        let frames_path = dir.join("frames.csv");
        let heads_path = dir.join("heads.csv");
        let mut frames =
            BufWriter::new(File::create(&frames_path).map_err(|e| rec_err(&frames_path, e))?);
        let mut heads =
            BufWriter::new(File::create(&heads_path).map_err(|e| rec_err(&heads_path, e))?);
        let mut cols: Vec<String> = [
            "k",
            "left_file",
            "right_file",
            "left_region",
            "right_region",
            "left_seq",
            "right_seq",
            "left_stamp",
            "right_stamp",
            "t_left",
            "t_right",
            "t_taken",
            "t_read",
            "pose_lookup",
        ]
        .iter()
        .map(|s| s.to_string())
        .collect();
        cols.extend((1..=n).map(|i| format!("pose_theta_{i}")));
        cols.extend((1..=n).map(|i| format!("read_theta_{i}")));
        writeln!(frames, "{}", cols.join(",")).map_err(|e| rec_err(&frames_path, e))?;
        let mut hcols: Vec<String> = vec!["t".into(), "source".into()];
        hcols.extend((1..=n).map(|i| format!("theta_{i}")));
        hcols.extend((1..=n).map(|i| format!("theta_dot_{i}")));
        writeln!(heads, "{}", hcols.join(",")).map_err(|e| rec_err(&heads_path, e))?;
        let (tx, rx) = sync_channel::<Msg>(QUEUE);
        let d = dir.to_path_buf();
        let thread = std::thread::Builder::new()
            .name("sightline recorder".into())
            .spawn(move || write_loop(&d, rx, frames, heads, n))
            .map_err(|e| rec_err(dir, e))?;
        Ok(RecordWriter {
            dir: dir.to_path_buf(),
            header,
            tx: Some(tx),
            thread: Some(thread),
        })
    }

    /// Hand a used pair over.
    pub(crate) fn pair(&self, p: PairRecord) {
        if let Some(tx) = &self.tx {
            let _ = tx.send(Msg::Pair(Box::new(p)));
        }
    }

    /// Hand a joint state over (`source`: `read` or `command`).
    pub(crate) fn state(&self, s: &JointState, source: &'static str) {
        if let Some(tx) = &self.tx {
            let _ = tx.send(Msg::State(s.clone(), source));
        }
    }

    /// Flush everything, mark the recording complete. Returns the pairs written.
    pub(crate) fn finish(mut self) -> Result<usize, RigError> {
        self.tx = None;
        let (pairs, states) = match self.thread.take().map(|t| t.join()) {
            Some(Ok(r)) => r?,
            Some(Err(_)) => return Err(rec_err(&self.dir, "the recorder thread panicked")),
            None => (0, 0),
        };
        self.header.pairs = pairs;
        self.header.head_states = states;
        self.header.complete = true;
        write_header(&self.dir, &self.header)?;
        Ok(pairs)
    }
}

fn write_loop(
    dir: &Path,
    rx: Receiver<Msg>,
    mut frames: BufWriter<File>,
    mut heads: BufWriter<File>,
    n: usize,
) -> Result<(usize, usize), RigError> {
    let (mut pairs, mut states) = (0usize, 0usize);
    let frames_path = dir.join("frames.csv");
    let heads_path = dir.join("heads.csv");
    // Keep draining after an error so the loop never blocks on a full queue; report the first.
    let mut first_err: Option<RigError> = None;
    for msg in rx {
        if first_err.is_some() {
            continue;
        }
        let r = match msg {
            Msg::Pair(p) => write_pair(dir, &p, &mut frames, &frames_path, n).map(|_| pairs += 1),
            Msg::State(s, source) => {
                let mut line = format!("{},{source}", num(s.t));
                for j in 0..n {
                    line.push(',');
                    line.push_str(&s.theta.get(j).map_or(String::new(), |v| num(*v)));
                }
                for j in 0..n {
                    line.push(',');
                    if let Some(d) = s.theta_dot.as_ref().and_then(|d| d.get(j)) {
                        line.push_str(&num(*d));
                    }
                }
                writeln!(heads, "{line}")
                    .map_err(|e| rec_err(&heads_path, e))
                    .map(|_| states += 1)
            }
        };
        if let Err(e) = r {
            first_err = Some(e);
        }
    }
    let flushed = frames
        .flush()
        .map_err(|e| rec_err(&frames_path, e))
        .and_then(|_| heads.flush().map_err(|e| rec_err(&heads_path, e)));
    match first_err {
        Some(e) => Err(e),
        None => flushed.map(|_| (pairs, states)),
    }
}

fn write_pair(
    dir: &Path,
    p: &PairRecord,
    frames: &mut BufWriter<File>,
    frames_path: &Path,
    n: usize,
) -> Result<(), RigError> {
    let stem = format!("{:06}", p.k);
    let write_one = |side: &str, f: &FrameBytes| -> Result<(String, Region), RigError> {
        match f {
            FrameBytes::Jpeg(bytes, region) => {
                let rel = format!("{side}/{stem}.jpg");
                let path = dir.join(&rel);
                if !path.exists() {
                    // A side-by-side frame: both halves are the one JPEG, so the right file is
                    // a hard link to the left one (a copy where the file system has none).
                    let twin = dir.join(format!("left/{stem}.jpg"));
                    let linked = *region == Region::RightHalf
                        && twin.is_file()
                        && std::fs::hard_link(&twin, &path).is_ok();
                    if !linked {
                        std::fs::write(&path, bytes).map_err(|e| rec_err(&path, e))?;
                    }
                }
                Ok((rel, *region))
            }
            FrameBytes::Pixels(img) => {
                let rel = format!("{side}/{stem}.png");
                let path = dir.join(&rel);
                img.save_with_format(&path, image::ImageFormat::Png)
                    .map_err(|e| rec_err(&path, e))?;
                Ok((rel, Region::Whole))
            }
        }
    };
    let (lf, lr) = write_one("left", &p.left)?;
    let (rf, rr) = write_one("right", &p.right)?;
    let mut cells: Vec<String> = vec![
        p.k.to_string(),
        lf,
        rf,
        region_name(lr).into(),
        region_name(rr).into(),
        p.seq[0].to_string(),
        p.seq[1].to_string(),
        stamp_name(p.stamp[0]),
        stamp_name(p.stamp[1]),
        num(p.t_capture[0]),
        num(p.t_capture[1]),
        num(p.t_taken),
        num(p.t_read),
        p.pose_lookup.into(),
    ];
    for j in 0..n {
        cells.push(p.pose_theta.get(j).map_or(String::new(), |v| num(*v)));
    }
    for j in 0..n {
        cells.push(p.read_theta.get(j).map_or(String::new(), |v| num(*v)));
    }
    writeln!(frames, "{}", cells.join(",")).map_err(|e| rec_err(frames_path, e))?;
    frames.flush().map_err(|e| rec_err(frames_path, e))
}

/// One row of `frames.csv`.
#[derive(Debug, Clone, PartialEq)]
pub struct RecordedPair {
    /// The sample at which the pair was first used.
    pub k: usize,
    /// Left image file (relative to the recording).
    pub left_file: PathBuf,
    /// Right image file.
    pub right_file: PathBuf,
    /// Which part of the left file the left image is.
    pub left_region: Region,
    /// Which part of the right file the right image is.
    pub right_region: Region,
    /// Sequence numbers (left, right).
    pub seq: [u64; 2],
    /// Stamp kinds (left, right), as text.
    pub stamp: [String; 2],
    /// Capture instants (left, right), head time axis (s).
    pub t_capture: [f64; 2],
    /// When the loop took the pair (s).
    pub t_taken: f64,
    /// The sample's joint reading time (s).
    pub t_read: f64,
    /// How the pose was obtained.
    pub pose_lookup: String,
    /// The pose that turned `V_s` into `A_d` (rad).
    pub pose_theta: Vec<f64>,
    /// The sample's joint reading (rad).
    pub read_theta: Vec<f64>,
}

/// A recording read back (see the [module docs](self)).
#[derive(Debug, Clone)]
pub struct Recording {
    dir: PathBuf,
    header: RecordingHeader,
    pairs: Vec<RecordedPair>,
    states: Vec<(JointState, String)>,
}

fn parse_region(path: &Path, line: usize, field: &str, v: &str) -> Result<Region, RigError> {
    match v {
        "whole" => Ok(Region::Whole),
        "left-half" => Ok(Region::LeftHalf),
        "right-half" => Ok(Region::RightHalf),
        _ => Err(field_err(
            path,
            line,
            field,
            v,
            "expected whole, left-half or right-half",
        )),
    }
}

fn field_err(path: &Path, line: usize, field: &str, v: &str, why: &str) -> RigError {
    RigError::Record {
        path: path.to_path_buf(),
        message: format!("line {line}: field `{field}` = `{v}`: {why}"),
    }
}

/// A CSV file's header and its rows as (line number, cells).
type Rows = (Vec<String>, Vec<(usize, Vec<String>)>);

/// The CSV rows of `path`; a row of the wrong width is an error.
fn read_rows(path: &Path) -> Result<Rows, RigError> {
    let mut r = csv::ReaderBuilder::new()
        .has_headers(true)
        .flexible(false)
        .from_path(path)
        .map_err(|e| rec_err(path, e))?;
    let header: Vec<String> = r
        .headers()
        .map_err(|e| rec_err(path, e))?
        .iter()
        .map(str::to_owned)
        .collect();
    let mut rows = Vec::new();
    for rec in r.records() {
        let rec = rec.map_err(|e| rec_err(path, e))?;
        let line = rec.position().map_or(0, |p| p.line() as usize);
        rows.push((line, rec.iter().map(str::to_owned).collect()));
    }
    Ok((header, rows))
}

struct Row<'a> {
    path: &'a Path,
    line: usize,
    header: &'a [String],
    cells: &'a [String],
}

impl Row<'_> {
    fn get(&self, field: &str) -> Result<&str, RigError> {
        let i = self
            .header
            .iter()
            .position(|h| h == field)
            .ok_or_else(|| rec_err(self.path, format!("no column `{field}` in the header")))?;
        Ok(self.cells.get(i).map_or("", String::as_str))
    }
    fn f64(&self, field: &str) -> Result<f64, RigError> {
        let v = self.get(field)?;
        v.parse::<f64>()
            .ok()
            .filter(|x| x.is_finite())
            .ok_or_else(|| field_err(self.path, self.line, field, v, "not a finite number"))
    }
    fn opt_f64(&self, field: &str) -> Result<Option<f64>, RigError> {
        if self.get(field)?.is_empty() {
            Ok(None)
        } else {
            self.f64(field).map(Some)
        }
    }
    fn u64(&self, field: &str) -> Result<u64, RigError> {
        let v = self.get(field)?;
        v.parse::<u64>()
            .map_err(|_| field_err(self.path, self.line, field, v, "not a whole number"))
    }
    fn file(&self, dir: &Path, field: &str) -> Result<PathBuf, RigError> {
        let v = self.get(field)?;
        let p = Path::new(v);
        let ok = !v.is_empty()
            && p.components()
                .all(|c| matches!(c, std::path::Component::Normal(_)));
        if !ok {
            return Err(field_err(
                self.path,
                self.line,
                field,
                v,
                "must be a relative path inside the recording",
            ));
        }
        let _ = dir;
        Ok(p.to_path_buf())
    }
}

impl Recording {
    /// Read `dir/recording.json`, `frames.csv` and `heads.csv`. A folder without a recording,
    /// another format or version, or a malformed row is an error naming the file, line and
    /// field. An incomplete recording (a run that ended abruptly) is read up to its last full
    /// row.
    pub fn open(dir: &Path) -> Result<Recording, RigError> {
        let hp = dir.join("recording.json");
        let text = std::fs::read_to_string(&hp).map_err(|e| rec_err(&hp, e))?;
        let header: RecordingHeader = serde_json::from_str(&text).map_err(|e| rec_err(&hp, e))?;
        if header.format != RECORDING_FORMAT {
            return Err(rec_err(
                &hp,
                format!(
                    "field `format` = `{}`: not a {RECORDING_FORMAT}",
                    header.format
                ),
            ));
        }
        if header.version != RECORDING_VERSION {
            return Err(rec_err(
                &hp,
                format!(
                    "field `version` = {}: this build reads version {RECORDING_VERSION}",
                    header.version
                ),
            ));
        }
        let n = header.joint_names.len();
        let fp = dir.join("frames.csv");
        let (fh, rows) = read_rows(&fp)?;
        let mut pairs = Vec::with_capacity(rows.len());
        for (line, cells) in &rows {
            let row = Row {
                path: &fp,
                line: *line,
                header: &fh,
                cells,
            };
            let thetas = |prefix: &str| -> Result<Vec<f64>, RigError> {
                (1..=n).map(|i| row.f64(&format!("{prefix}{i}"))).collect()
            };
            pairs.push(RecordedPair {
                k: row.u64("k")? as usize,
                left_file: row.file(dir, "left_file")?,
                right_file: row.file(dir, "right_file")?,
                left_region: parse_region(&fp, *line, "left_region", row.get("left_region")?)?,
                right_region: parse_region(&fp, *line, "right_region", row.get("right_region")?)?,
                seq: [row.u64("left_seq")?, row.u64("right_seq")?],
                stamp: [
                    row.get("left_stamp")?.to_owned(),
                    row.get("right_stamp")?.to_owned(),
                ],
                t_capture: [row.f64("t_left")?, row.f64("t_right")?],
                t_taken: row.f64("t_taken")?,
                t_read: row.f64("t_read")?,
                pose_lookup: row.get("pose_lookup")?.to_owned(),
                pose_theta: thetas("pose_theta_")?,
                read_theta: thetas("read_theta_")?,
            });
        }
        let sp = dir.join("heads.csv");
        let (sh, srows) = read_rows(&sp)?;
        let mut states = Vec::with_capacity(srows.len());
        for (line, cells) in &srows {
            let row = Row {
                path: &sp,
                line: *line,
                header: &sh,
                cells,
            };
            let theta = (1..=n)
                .map(|i| row.f64(&format!("theta_{i}")))
                .collect::<Result<Vec<_>, _>>()?;
            let dots = (1..=n)
                .map(|i| row.opt_f64(&format!("theta_dot_{i}")))
                .collect::<Result<Vec<_>, _>>()?;
            let theta_dot = dots
                .iter()
                .all(Option::is_some)
                .then(|| dots.iter().map(|d| d.unwrap_or(0.0)).collect::<Vec<f64>>());
            let mut s = JointState::default();
            s.set(&theta, theta_dot.as_deref(), row.f64("t")?);
            states.push((s, row.get("source")?.to_owned()));
        }
        Ok(Recording {
            dir: dir.to_path_buf(),
            header,
            pairs,
            states,
        })
    }

    /// The folder.
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// The header.
    pub fn header(&self) -> &RecordingHeader {
        &self.header
    }

    /// The pairs, in the order they were used.
    pub fn pairs(&self) -> &[RecordedPair] {
        &self.pairs
    }

    /// Every joint state the loop read, oldest first, with its source (`read`, `command`).
    pub fn head_states(&self) -> &[(JointState, String)] {
        &self.states
    }

    /// The calibration stored with the recording.
    pub fn rig(&self) -> Result<StereoRig, RigError> {
        let name = self.header.calibration.as_deref().ok_or_else(|| {
            rec_err(
                &self.dir.join("recording.json"),
                "no calibration was recorded",
            )
        })?;
        let path = self.dir.join(name);
        StereoRig::from_file(&path).map_err(|source| RigError::Calibration { path, source })
    }

    /// Decode pair `i` (left, right), exactly as the live source decoded it.
    pub fn load(&self, i: usize) -> Result<(RgbImage, RgbImage), RigError> {
        let p = self.pairs.get(i).ok_or_else(|| {
            rec_err(
                &self.dir.join("frames.csv"),
                format!("no pair #{i} (the recording has {})", self.pairs.len()),
            )
        })?;
        let l = self.load_image(&p.left_file, p.left_region, p.seq[0])?;
        let r = self.load_image(&p.right_file, p.right_region, p.seq[1])?;
        Ok((l, r))
    }

    fn load_image(&self, rel: &Path, region: Region, seq: u64) -> Result<RgbImage, RigError> {
        let path = self.dir.join(rel);
        let bytes = std::fs::read(&path).map_err(|e| rec_err(&path, e))?;
        let img = if bytes.starts_with(&[0xFF, 0xD8]) {
            sightline_live::decode_jpeg(&bytes).map_err(|e| rec_err(&path, e))?
        } else {
            image::load_from_memory(&bytes)
                .map_err(|e| rec_err(&path, e))?
                .to_rgb8()
        };
        if region == Region::Whole {
            return Ok(img);
        }
        let (l, r) = split_side_by_side(
            &path.display().to_string(),
            Frame::new(img, Instant::now(), seq),
        )?;
        Ok(if region == Region::LeftHalf {
            l.image
        } else {
            r.image
        })
    }

    /// The pairs as a [`FrameSource`] of `sightline-track` (pair `k` = the `k`-th row), for
    /// the offline mode (`track --left-dir/--right-dir` extended to a recording). It owns a
    /// copy of the index, so it can be boxed and sent to a thread.
    pub fn source(&self) -> RecordedSource {
        RecordedSource {
            recording: self.clone(),
            pair: PairBuffer::default(),
        }
    }

    /// The pose each pair was turned into `A_d` with (rad, one joint vector per pair, in
    /// order): for `sightline_track::Capture::PerFrame` in the offline mode.
    pub fn capture_poses(&self) -> Vec<Vec<f64>> {
        self.pairs.iter().map(|p| p.pose_theta.clone()).collect()
    }

    /// The recording `dir` is the `left` folder of, if any (its parent holds
    /// `recording.json`): how `track --left-dir DIR/left` finds the recorded head states.
    /// `Ok(None)` for any other folder; an error when the recording is there but unreadable.
    pub fn beside(dir: &Path) -> Result<Option<Recording>, RigError> {
        if dir.file_name().and_then(|n| n.to_str()) != Some("left") {
            return Ok(None);
        }
        let parent = match dir.parent() {
            Some(p) if !p.as_os_str().is_empty() => p,
            _ => Path::new("."),
        };
        if !parent.join("recording.json").is_file() {
            return Ok(None);
        }
        Recording::open(parent).map(Some)
    }
}

/// [`Recording::source`].
pub struct RecordedSource {
    recording: Recording,
    pair: PairBuffer,
}

impl FrameSource for RecordedSource {
    fn acquire(&mut self, k: usize, _head: &CameraPose) -> sightline_track::Result<Acquired<'_>> {
        match self.recording.load(k) {
            Ok((l, r)) => Ok(self.pair.keep(l, r)),
            Err(e) => Ok(Acquired::Unreadable(e.to_string())),
        }
    }

    fn len(&self) -> Option<usize> {
        Some(self.recording.pairs.len())
    }
}

/// One recorded pair measured again.
#[derive(Debug, Clone, PartialEq)]
pub struct ReplaySample {
    /// The sample at which the pair was used live.
    pub k: usize,
    /// Blobs, triangulation and the camera-frame direction.
    pub measurement: Measurement,
    /// The direction in the base frame with the recorded pose (the live `meas_*` columns).
    pub direction_base: Option<Vector3<f64>>,
}

/// Measure every recorded pair again with `localizer` and turn each direction into the base
/// frame with the recorded pose on `chain`: offline, the same detections and references as the
/// live run (given the same colour ranges, selection and calibration).
pub fn replay(
    recording: &Recording,
    localizer: &mut Localizer,
    chain: &Chain,
) -> Result<Vec<ReplaySample>, RigError> {
    let mut out = Vec::with_capacity(recording.pairs.len());
    for (i, p) in recording.pairs.iter().enumerate() {
        let (l, r) = recording.load(i)?;
        let measurement = localizer.measure(&l, &r);
        let direction_base = match measurement.direction_camera {
            Some(d) => {
                let f = chain.forward(&p.pose_theta)?;
                Some(f.base_from_camera.to_rotation_matrix() * d)
            }
            None => None,
        };
        out.push(ReplaySample {
            k: p.k,
            measurement,
            direction_base,
        });
    }
    Ok(out)
}
