//! Issue 12 end to end: what the binary does with hostile output paths and inputs.
//!
//! Expected behaviour comes from the issue's rules: a failed run leaves the old output set
//! exactly as it was; everything checkable is checked before the run; special paths are written
//! through, never replaced; a write error is a non-zero exit; messages name the file, field and
//! value. Each test states which item it covers.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;

use crate::{BIN, TempDir, run, stderr};

const SMARTIES: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/data/opencv-color-samples/smarties.png"
);
const CHESS: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/data/opencv-stereo-chessboard");

/// Every file under `dir` (recursively) with its bytes.
fn snapshot(dir: &Path) -> BTreeMap<PathBuf, Vec<u8>> {
    let mut m = BTreeMap::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else {
                m.insert(p.clone(), std::fs::read(&p).unwrap());
            }
        }
    }
    m
}

fn no_temporaries(dir: &Path) {
    for p in snapshot(dir).keys() {
        let name = p.file_name().unwrap().to_string_lossy();
        assert!(
            !name.starts_with(".sightline-"),
            "left behind: {}",
            p.display()
        );
    }
}

const SCENARIO: &str = r#"
sample_time = 0.22
steps = 20
theta0 = [1.5707963267948966, 1.0471975511965976]
chain = "ptu"
[reference]
constant = [0.0, 0.8, 0.6]
[[controller]]
kind = "dismc"
g = -0.5
[[controller]]
kind = "pid"
"#;

// Item 1: a second run whose report path is blocked by a directory fails before the run and
// leaves the first run's files byte for byte; no temporary remains.
#[test]
fn issue12_item1_simulate_blocked_output_keeps_the_old_set() {
    let tmp = TempDir::new("blocked");
    let sc = tmp.path().join("s.toml");
    std::fs::write(&sc, SCENARIO).unwrap();
    let out = tmp.path().join("out");
    let o = run(&[
        "simulate",
        sc.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    std::fs::remove_file(out.join("report.html")).unwrap();
    std::fs::create_dir_all(out.join("report.html").join("keep")).unwrap();
    let before = snapshot(&out);
    std::fs::write(&sc, SCENARIO.replace("steps = 20", "steps = 25")).unwrap();
    let o = run(&[
        "simulate",
        sc.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(1));
    let err = stderr(&o);
    assert!(err.contains("report.html: is a directory"), "{err}");
    assert_eq!(err.lines().count(), 1, "{err}");
    assert_eq!(snapshot(&out), before);
    no_temporaries(&out);
}

// Item 1: a controller name too long for a file name (NAME_MAX = 255 bytes on Linux file
// systems) is refused before the run, and nothing is created.
#[test]
fn issue12_item1_long_label_is_refused_before_the_run() {
    let tmp = TempDir::new("long");
    let name = "x".repeat(300);
    let sc = tmp.path().join("s.toml");
    let text = SCENARIO.replace(
        "kind = \"pid\"",
        &format!("kind = \"pid\"\nname = \"{name}\""),
    );
    std::fs::write(&sc, text).unwrap();
    let out = tmp.path().join("out");
    let o = run(&[
        "simulate",
        sc.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(1));
    let err = stderr(&o);
    assert!(err.contains("the file name is 310 bytes"), "{err}");
    assert!(!out.exists(), "{err}");
}

// Item 1 (labels): two controllers with one label are refused before the run.
#[test]
fn issue12_item1_duplicate_labels_are_refused_before_the_run() {
    let tmp = TempDir::new("dup");
    let sc = tmp.path().join("s.toml");
    std::fs::write(
        &sc,
        SCENARIO.replace("kind = \"pid\"", "kind = \"pid\"\nname = \"dismc\""),
    )
    .unwrap();
    let out = tmp.path().join("out");
    let o = run(&[
        "simulate",
        sc.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(1));
    assert!(
        stderr(&o).contains("have the label `dismc`"),
        "{}",
        stderr(&o)
    );
    assert!(!out.exists());
}

// Items 1 and 10b: `demo --out FILE` and a blocked trace path fail at once, before the run.
#[test]
fn issue12_item10_demo_checks_out_before_the_run() {
    let tmp = TempDir::new("demo");
    let f = tmp.path().join("file");
    std::fs::write(&f, "mine").unwrap();
    let o = run(&["demo", "--out", f.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("is not a directory"), "{}", stderr(&o));
    assert_eq!(std::fs::read_to_string(&f).unwrap(), "mine");
    let out = tmp.path().join("out");
    std::fs::create_dir_all(out.join("metrics.json")).unwrap();
    let o = run(&["demo", "--out", out.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(1));
    assert!(
        stderr(&o).contains("metrics.json: is a directory"),
        "{}",
        stderr(&o)
    );
    // Refused before the run: the only entry is the blocking directory.
    assert_eq!(std::fs::read_dir(&out).unwrap().count(), 1);
}

// Item 2: `--mask-out /dev/null` is written through (it stays a character device) and the
// other outputs are written; `--overlay /dev/full` is an error (ENOSPC) naming /dev/full and
// the other outputs keep their old content.
#[cfg(target_os = "linux")]
#[test]
fn issue12_item2_hsv_writes_through_devices() {
    use std::os::unix::fs::FileTypeExt;
    let tmp = TempDir::new("dev");
    let hsv_out = tmp.path().join("hsv.png");
    let range = "0,100,100:10,255,255";
    let o = run(&[
        "hsv",
        SMARTIES,
        "--range",
        range,
        "--mask-out",
        "/dev/null",
        "--hsv-out",
        hsv_out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        std::fs::symlink_metadata("/dev/null")
            .unwrap()
            .file_type()
            .is_char_device()
    );
    assert!(std::fs::read(&hsv_out).unwrap().starts_with(b"\x89PNG"));
    std::fs::write(&hsv_out, "old").unwrap();
    let o = run(&[
        "hsv",
        SMARTIES,
        "--range",
        range,
        "--hsv-out",
        hsv_out.to_str().unwrap(),
        "--overlay",
        "/dev/full",
    ]);
    assert_eq!(o.status.code(), Some(1));
    let err = stderr(&o);
    assert!(err.contains("/dev/full: cannot write"), "{err}");
    assert_eq!(std::fs::read_to_string(&hsv_out).unwrap(), "old");
    no_temporaries(tmp.path());
}

// Item 1: a blocked calibration summary or `--corners-out` is refused before the (slow)
// calibration, and the old calibration files are kept.
#[test]
fn issue12_item1_calibrate_checks_every_output_first() {
    let tmp = TempDir::new("calib");
    let out = tmp.path().join("stereo.yml");
    std::fs::write(&out, "old calibration").unwrap();
    std::fs::create_dir_all(tmp.path().join("stereo_summary.json").join("x")).unwrap();
    let left = format!("{CHESS}/left*.jpg");
    let right = format!("{CHESS}/right*.jpg");
    let args = |corners: Option<&str>| {
        let mut v = vec![
            "calibrate".to_string(),
            "--board".into(),
            "9x6".into(),
            "--square".into(),
            "0.025".into(),
            "--left".into(),
            left.clone(),
            "--right".into(),
            right.clone(),
            "--out".into(),
            out.to_str().unwrap().into(),
        ];
        if let Some(c) = corners {
            v.push("--corners-out".into());
            v.push(c.into());
        }
        v
    };
    let a = args(None);
    let o = run(&a.iter().map(String::as_str).collect::<Vec<_>>());
    assert_eq!(o.status.code(), Some(1));
    let err = stderr(&o);
    assert!(err.contains("stereo_summary.json: is a directory"), "{err}");
    assert_eq!(std::fs::read_to_string(&out).unwrap(), "old calibration");
    std::fs::remove_dir_all(tmp.path().join("stereo_summary.json")).unwrap();
    let blocker = tmp.path().join("corners");
    std::fs::write(&blocker, "a file").unwrap();
    let a = args(Some(blocker.to_str().unwrap()));
    let o = run(&a.iter().map(String::as_str).collect::<Vec<_>>());
    assert_eq!(o.status.code(), Some(1));
    let err = stderr(&o);
    assert!(err.starts_with("error: --corners-out"), "{err}");
    assert!(err.contains("is not a directory"), "{err}");
    assert_eq!(std::fs::read_to_string(&out).unwrap(), "old calibration");
    no_temporaries(tmp.path());
}

const DATA: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/data");

/// The demo scene with its rig path made absolute and `edit` applied to its text.
fn demo_scene(dir: &Path, edit: impl Fn(String) -> String) -> PathBuf {
    let text = std::fs::read_to_string(format!("{DATA}/scenes/demo.toml"))
        .unwrap()
        .replace(
            "rig = \"../rig/opencv_samples_stereo.yml\"",
            &format!("rig = \"{DATA}/rig/opencv_samples_stereo.yml\""),
        );
    let p = dir.join("scene.toml");
    std::fs::write(&p, edit(text)).unwrap();
    p
}

// Item 5: ten million steps (the documented maximum, once 8 GB and an abort) are refused when
// the file is loaded, from the estimate, naming the key and the budget.
#[test]
fn issue12_item5_huge_steps_are_refused_from_an_estimate() {
    let tmp = TempDir::new("steps");
    let sc = tmp.path().join("s.toml");
    std::fs::write(&sc, SCENARIO.replace("steps = 20", "steps = 10000000")).unwrap();
    let out = tmp.path().join("out");
    let o = run(&[
        "simulate",
        sc.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(1));
    let err = stderr(&o);
    assert!(err.contains("`steps`") || err.contains("steps"), "{err}");
    assert!(err.contains("10000000 steps of 2 controller(s)"), "{err}");
    assert!(
        err.contains("more than the memory budget of 2 GiB"),
        "{err}"
    );
    assert!(!out.exists());
}

// Item 5: a rig of 100000 × 100000 pixels (once a 120 GB allocation) is refused from the
// estimate, naming the scene file and key.
#[test]
fn issue12_item5_a_huge_rig_is_refused_from_an_estimate() {
    let tmp = TempDir::new("rig");
    let rig = std::fs::read_to_string(format!("{DATA}/rig/opencv_samples_stereo.yml"))
        .unwrap()
        .replace("image_width: 640", "image_width: 100000")
        .replace("image_height: 480", "image_height: 100000");
    assert!(rig.contains("100000"), "fixture changed: {rig}");
    std::fs::write(tmp.path().join("big.yml"), rig).unwrap();
    let scene = demo_scene(tmp.path(), |t| {
        t.replace(
            &format!("{DATA}/rig/opencv_samples_stereo.yml"),
            &tmp.path().join("big.yml").display().to_string(),
        )
    });
    let o = run(&[
        "track",
        "--scene",
        scene.to_str().unwrap(),
        "--out",
        tmp.path().join("out").to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(1));
    let err = stderr(&o);
    assert!(err.contains("scene.rig"), "{err}");
    assert!(err.contains("100000×100000"), "{err}");
    assert!(
        err.contains("more than the memory budget of 2048 MiB"),
        "{err}"
    );
}

// Item 6: `track --steps 1000000000000` is refused at the edge (it looped in validation).
#[test]
fn issue12_item6_track_huge_steps_are_refused_at_the_edge() {
    let tmp = TempDir::new("tsteps");
    let o = run(&[
        "track",
        "--scene",
        &format!("{DATA}/scenes/demo.toml"),
        "--steps",
        "1000000000000",
        "--out",
        tmp.path().join("out").to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(1));
    assert_eq!(
        stderr(&o).trim(),
        "error: --steps 1000000000000: need 1..=10000000"
    );
}

// Item 6: `--realtime` with a sample time of 1e20 s is an error, not a panic in the clock.
#[test]
fn issue12_item6_realtime_with_a_huge_sample_time_is_an_error() {
    let tmp = TempDir::new("t1e20");
    let scene = demo_scene(tmp.path(), |t| {
        t.replace("sample_time = 0.22", "sample_time = 1e20")
            .replace("[[controller]]\nkind = \"dismc\"\ng = -0.5\n\n", "")
    });
    let o = run(&[
        "track",
        "--scene",
        scene.to_str().unwrap(),
        "--realtime",
        "--out",
        tmp.path().join("out").to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(1));
    let err = stderr(&o);
    assert!(!err.contains("panicked"), "{err}");
    assert!(
        err.contains("1e20") || err.contains("100000000000000000000"),
        "{err}"
    );
}

// Item 6: Ctrl-C (SIGINT) interrupts a long real-time sleep (T = 600 s): the run ends at once
// and still writes its outputs (bounded wait: 60 s).
#[cfg(unix)]
#[test]
fn issue12_item6_ctrl_c_interrupts_a_long_sleep() {
    use std::io::{BufRead, BufReader};
    use std::process::Stdio;
    let tmp = TempDir::new("sigint");
    let scene = demo_scene(tmp.path(), |t| {
        t.replace("sample_time = 0.22", "sample_time = 600")
            .replace("[[controller]]\nkind = \"dismc\"\ng = -0.5\n\n", "")
    });
    let out = tmp.path().join("out");
    let mut child = Command::new(BIN)
        .args(["track", "--scene", scene.to_str().unwrap(), "--realtime"])
        .args(["--steps", "3", "--out", out.to_str().unwrap()])
        .stderr(Stdio::piped())
        .stdout(Stdio::null())
        .spawn()
        .unwrap();
    let mut err = BufReader::new(child.stderr.take().unwrap());
    let mut line = String::new();
    let mut seen = String::new();
    while err.read_line(&mut line).unwrap() > 0 {
        seen.push_str(&line);
        if line.starts_with("realtime:") {
            break;
        }
        line.clear();
    }
    assert!(seen.contains("realtime:"), "{seen}");
    // Let step 0 run and the 600 s sleep before step 1 begin.
    std::thread::sleep(std::time::Duration::from_millis(500));
    let pid = libc::pid_t::try_from(child.id()).unwrap();
    // SAFETY: sends SIGINT to our own child process.
    assert_eq!(unsafe { libc::kill(pid, libc::SIGINT) }, 0);
    let mut status = None;
    for _ in 0..600 {
        if let Some(s) = child.try_wait().unwrap() {
            status = Some(s);
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(100));
    }
    let Some(status) = status else {
        let _ = child.kill();
        let _ = child.wait();
        panic!("Ctrl-C did not end the 600 s sleep within 60 s");
    };
    assert!(status.success(), "{status:?}");
    let trace = std::fs::read_to_string(out.join("trace_pid.csv")).unwrap();
    assert!(trace.lines().count() >= 2, "{trace}");
}

// Item 10: a sweep of a million G values is refused before the work.
#[test]
fn issue12_item10_a_huge_sweep_is_refused() {
    let tmp = TempDir::new("sweep");
    let out = tmp.path().join("out");
    let o = run(&[
        "sweep",
        "--g-steps",
        "1000000",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(1));
    assert!(
        stderr(&o).contains("--g-steps 1000000: need 1..=2000"),
        "{}",
        stderr(&o)
    );
    let o = run(&[
        "sweep",
        "--g-steps",
        "2000",
        "--t-values",
        "0.2,0.3,0.4,0.5,0.6,0.7,0.8,0.9,1.0,1.1,1.2",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(1));
    assert!(
        stderr(&o).contains("= 22000 grid points: at most 20000"),
        "{}",
        stderr(&o)
    );
    assert!(!out.exists());
}

// Item 7: a truncated JPEG is an error naming the file in `hsv`, `locate` and `bench` (the
// `image` crate alone fills the missing part with grey and exits 0).
#[test]
fn issue12_item7_truncated_jpeg_is_an_error_in_every_command() {
    let tmp = TempDir::new("jpeg");
    let bytes = std::fs::read(format!("{CHESS}/left01.jpg")).unwrap();
    let cut = tmp.path().join("cut.jpg");
    std::fs::write(&cut, &bytes[..bytes.len() / 2]).unwrap();
    let cut_s = cut.to_str().unwrap();
    let range = "0,100,100:10,255,255";
    let hsv = run(&["hsv", cut_s, "--range", range]);
    let bench = run(&["bench", "segment", cut_s, "--range", range]);
    let rig = format!("{DATA}/rig/opencv_samples_stereo.yml");
    let locate = run(&[
        "locate", "--left", cut_s, "--right", cut_s, "--calib", &rig, "--range", range,
    ]);
    for (what, o) in [("hsv", hsv), ("bench", bench), ("locate", locate)] {
        assert_eq!(o.status.code(), Some(1), "{what}");
        let err = stderr(&o);
        assert!(err.contains("cut.jpg: truncated JPEG"), "{what}: {err}");
    }
}

// Item 8: a scenario in a subfolder (`sc/s.toml` with `directions = "ref.csv"`) resolves its
// relative paths once, against its own folder (it looked for `sc/sc/ref.csv`).
#[test]
fn issue12_item8_relative_paths_resolve_once() {
    let tmp = TempDir::new("subdir");
    std::fs::create_dir(tmp.path().join("sc")).unwrap();
    let mut csv = String::from("k,ad_x,ad_y,ad_z\n");
    for k in 0..=20 {
        csv.push_str(&format!("{k},0.0,0.8,0.6\n"));
    }
    std::fs::write(tmp.path().join("sc").join("ref.csv"), csv).unwrap();
    std::fs::write(
        tmp.path().join("sc").join("s.toml"),
        SCENARIO.replace("constant = [0.0, 0.8, 0.6]", "directions = \"ref.csv\""),
    )
    .unwrap();
    for args in [
        vec!["simulate", "sc/s.toml", "--out", "out1"],
        vec![
            "sweep",
            "--scenario",
            "sc/s.toml",
            "--g-steps",
            "3",
            "--quiet",
            "--out",
            "out2",
        ],
    ] {
        let o = Command::new(BIN)
            .args(&args)
            .current_dir(tmp.path())
            .output()
            .unwrap();
        assert!(o.status.success(), "{args:?}: {}", stderr(&o));
    }
    assert!(tmp.path().join("out1").join("trace_dismc.csv").is_file());
    assert!(tmp.path().join("out2").join("sweep.csv").is_file());
}

// Item 9: a reference CSV row with an extra column is refused naming the file, line and
// counts (RFC 4180: the same number of fields on every line).
#[test]
fn issue12_item9_a_csv_row_with_an_extra_column_is_refused() {
    let tmp = TempDir::new("csv");
    std::fs::write(
        tmp.path().join("ref.csv"),
        "k,ad_x,ad_y,ad_z\n0,0,0.8,0.6\n1,0,0.8,0.6,9\n",
    )
    .unwrap();
    let sc = tmp.path().join("s.toml");
    std::fs::write(
        &sc,
        SCENARIO
            .replace("constant = [0.0, 0.8, 0.6]", "directions = \"ref.csv\"")
            .replace("steps = 20", "steps = 1"),
    )
    .unwrap();
    let o = run(&[
        "simulate",
        sc.to_str().unwrap(),
        "--out",
        tmp.path().join("o").to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(1));
    let err = stderr(&o);
    assert!(
        err.contains("ref.csv: line 3: 5 fields, but the header has 4 (k,ad_x,ad_y,ad_z)"),
        "{err}"
    );
}

// Item 9: Romeo's hand has `velocity="0"` on three joints (the file's "not given"): the chain
// loads and the CLI says so once, in one line naming the file and the joints.
#[test]
fn issue12_item9_urdf_velocity_warning_is_printed_once() {
    let o = run(&[
        "kinematics",
        "--urdf",
        &format!("{DATA}/urdf/romeo.urdf"),
        "--base",
        "l_wrist",
        "--tip",
        "LFinger13Link",
        "--theta",
        "0,0,0",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let err = stderr(&o);
    let warnings: Vec<&str> = err
        .lines()
        .filter(|l| l.contains("no usable velocity limit"))
        .collect();
    assert_eq!(warnings.len(), 1, "{err}");
    assert!(warnings[0].starts_with("warning: "), "{err}");
    assert!(warnings[0].contains("romeo.urdf"), "{err}");
    assert!(warnings[0].contains("`LHand` (velocity = 0)"), "{err}");
}

// Item 7: a scene whose photo backdrop is a truncated JPEG fails naming the file (it rendered
// over grey filler).
#[test]
fn issue12_item7_truncated_photo_backdrop_is_an_error() {
    let tmp = TempDir::new("backdrop");
    let bytes = std::fs::read(format!("{CHESS}/left01.jpg")).unwrap();
    let cut = tmp.path().join("cut.jpg");
    std::fs::write(&cut, &bytes[..bytes.len() * 2 / 3]).unwrap();
    let text = std::fs::read_to_string(format!("{DATA}/scenes/photo_backdrop.toml"))
        .unwrap()
        .replace(
            "rig = \"../rig/opencv_samples_stereo.yml\"",
            &format!("rig = \"{DATA}/rig/opencv_samples_stereo.yml\""),
        )
        .replace(
            "image = \"../opencv-color-samples/baboon_decoded.png\"",
            &format!("image = \"{}\"", cut.display()),
        );
    assert!(text.contains("cut.jpg"), "fixture changed");
    let scene = tmp.path().join("scene.toml");
    std::fs::write(&scene, text).unwrap();
    let out = tmp.path().join("out");
    let o = run(&[
        "track",
        "--scene",
        scene.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(1));
    let err = stderr(&o);
    assert!(
        err.contains("cut.jpg") && err.contains("truncated JPEG"),
        "{err}"
    );
    assert_eq!(err.lines().count(), 1, "{err}");
}
