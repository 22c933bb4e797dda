//! The loop's deadline statistics with and without a connected page (issue 13: "the loop's
//! deadline statistics with and without a connected page, in the docs").
//!
//! Runs the synthetic real-time loop of the browser test (two 640×480 images drawn, both
//! segmented with `sightline-vision`, one sample and — when asked — one image pair published
//! per step) at T (default 0.1 s, the live loop's test period) for `STEPS` steps (default
//! 300): with nobody connected, with three raw clients (the stream and both MJPEG streams read
//! and discarded: the console's own share), and with the page open in a headless Chromium.
//! Prints missed deadlines, lateness and work per step, and the CPU time (from
//! `/proc/.../schedstat`) of the loop thread, of the console's threads and of the browser.
//!
//! `cargo run --release -p sightline-console --example deadline_cost [STEPS] [T]`
//! (needs Debian's `chromium` for the second half; say where it is with `SIGHTLINE_CHROMIUM`).

#[path = "../tests/support/mod.rs"]
#[allow(unused_imports)]
mod support;

use std::io::{Read, Write};
use std::net::{SocketAddr, TcpStream};
use std::sync::atomic::Ordering;
use std::time::{Duration, Instant};

use sightline_browser::{Chromium, find_chromium};
use sightline_console::ConsoleStats;
use support::synthetic::SyntheticRig;

struct Row {
    steps: u64,
    missed: u64,
    max_lateness_ms: f64,
    mean_work_ms: f64,
    max_work_ms: f64,
    /// CPU use (% of one core) of the loop thread, the console's threads, the browser.
    cpu: [f64; 3],
}

/// CPU time (s) of the tasks under `/proc/{pid}/task` whose name passes `keep`
/// (`schedstat`'s first field: ns on the CPU; proc(5)).
fn task_cpu(pid: &str, keep: &dyn Fn(&str) -> bool) -> f64 {
    let Ok(dir) = std::fs::read_dir(format!("/proc/{pid}/task")) else {
        return 0.0;
    };
    dir.flatten()
        .filter(|e| std::fs::read_to_string(e.path().join("comm")).is_ok_and(|c| keep(c.trim())))
        .filter_map(|e| std::fs::read_to_string(e.path().join("schedstat")).ok())
        .filter_map(|s| s.split_whitespace().next()?.parse::<f64>().ok())
        .sum::<f64>()
        * 1e-9
}

/// CPU time (s) of process `root` and all its descendants.
fn tree_cpu(root: u32) -> f64 {
    let parent = |pid: &str| -> Option<u32> {
        let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).ok()?;
        stat[stat.rfind(')')? + 2..].split(' ').nth(1)?.parse().ok()
    };
    let mut total = 0.0;
    for e in std::fs::read_dir("/proc").into_iter().flatten().flatten() {
        let name = e.file_name().to_string_lossy().to_string();
        let Ok(mut pid) = name.parse::<u32>() else {
            continue;
        };
        let mut hops = 0;
        while pid != root && pid > 1 && hops < 64 {
            match parent(&pid.to_string()) {
                Some(p) => pid = p,
                None => break,
            }
            hops += 1;
        }
        if pid == root {
            total += task_cpu(&name, &|_| true);
        }
    }
    total
}

/// CPU seconds so far: (the loop thread, the console's threads, the browser tree).
fn cpu(browser: Option<u32>) -> [f64; 3] {
    [
        task_cpu("self", &|c| c == "synthetic-loop"),
        task_cpu("self", &|c| c.starts_with("console-")),
        browser.map_or(0.0, tree_cpu),
    ]
}

/// Reset the statistics, run `steps` more steps, read them.
fn measure(rig: &SyntheticRig, steps: u64, t: f64, browser: Option<u32>) -> Row {
    rig.shared.reset.store(true, Ordering::SeqCst);
    let start = Instant::now();
    let mut c0 = None;
    loop {
        let (d, sum, n) = *rig.shared.deadlines.lock().unwrap();
        if c0.is_none() && !rig.shared.reset.load(Ordering::SeqCst) {
            c0 = Some((cpu(browser), Instant::now()));
        }
        if n >= steps && !rig.shared.reset.load(Ordering::SeqCst) {
            let (c0, t0) = c0.unwrap_or((cpu(browser), Instant::now()));
            let c1 = cpu(browser);
            let wall = t0.elapsed().as_secs_f64().max(1e-9);
            return Row {
                steps: n,
                missed: d.missed,
                max_lateness_ms: d.max_lateness_s * 1e3,
                mean_work_ms: sum / n as f64 * 1e3,
                max_work_ms: d.max_work_s * 1e3,
                cpu: [0, 1, 2].map(|i| (c1[i] - c0[i]) / wall * 100.0),
            };
        }
        assert!(
            start.elapsed() < Duration::from_secs_f64(steps as f64 * t * 3.0 + 30.0),
            "the loop stalled"
        );
        std::thread::sleep(Duration::from_millis(50));
    }
}

/// A client of `path` that reads and discards until the socket is shut down.
fn reader(addr: SocketAddr, path: &str) -> (TcpStream, std::thread::JoinHandle<()>) {
    let mut s = TcpStream::connect(addr).unwrap();
    write!(s, "GET {path} HTTP/1.1\r\nHost: {addr}\r\n\r\n").unwrap();
    let mut r = s.try_clone().unwrap();
    let t = std::thread::spawn(move || {
        let mut buf = vec![0u8; 1 << 16];
        while let Ok(n) = r.read(&mut buf) {
            if n == 0 {
                break;
            }
        }
    });
    (s, t)
}

fn load() -> String {
    std::fs::read_to_string("/proc/loadavg")
        .map(|s| s.split_whitespace().take(3).collect::<Vec<_>>().join(" "))
        .unwrap_or_else(|_| "?".into())
}

fn main() {
    let steps: u64 = std::env::args()
        .nth(1)
        .and_then(|a| a.parse().ok())
        .unwrap_or(300);
    let t: f64 = std::env::args()
        .nth(2)
        .and_then(|a| a.parse().ok())
        .filter(|t: &f64| t.is_finite() && *t > 0.0)
        .unwrap_or(0.1);
    let mut cfg = support::config(t);
    cfg.title = "deadline_cost".into();
    let rig = SyntheticRig::start_sized(cfg, 4 * steps + 2000, (640, 480));
    eprintln!("console on {}", rig.console.url());
    // Warm up (the first steps build the colour table), then measure with nobody connected.
    std::thread::sleep(Duration::from_secs(1));
    let alone = measure(&rig, steps, t, None);
    let load_alone = load();
    let stats_alone = rig.console.stats();

    // The console serving a page's three streams to clients that read and discard (no
    // browser): the console's own share.
    let raw = {
        let addr = rig.console.local_addr();
        let readers: Vec<_> = ["/api/stream", "/left.mjpg", "/right.mjpg"]
            .iter()
            .map(|p| reader(addr, p))
            .collect();
        let start = Instant::now();
        while rig.console.stats().mjpeg_clients < 2 || rig.console.stats().stream_clients < 1 {
            assert!(
                start.elapsed() < Duration::from_secs(30),
                "readers did not connect"
            );
            std::thread::sleep(Duration::from_millis(20));
        }
        let before = rig.console.stats();
        let row = measure(&rig, steps, t, None);
        let after = rig.console.stats();
        for (s, t) in readers {
            let _ = s.shutdown(std::net::Shutdown::Both);
            let _ = t.join();
        }
        (row, load(), before, after)
    };

    let with_page = find_chromium().map(|bin| {
        let dir =
            std::env::temp_dir().join(format!("sightline-deadline-cost-{}", std::process::id()));
        let chrome = Chromium::launch(&bin, &dir, (1280, 900)).unwrap();
        let mut page = chrome.page().unwrap();
        page.navigate(&rig.console.url()).unwrap();
        page.wait_until(
            "window.sightline.samples > 20 && document.getElementById('left').naturalWidth > 0",
            Duration::from_secs(60),
            "the page to show samples and images",
        )
        .unwrap();
        let before = rig.console.stats();
        let row = measure(&rig, steps, t, Some(chrome.pid()));
        let after = rig.console.stats();
        (row, load(), before, after, chrome)
    });

    println!(
        "synthetic loop, T = {} ms, 2 x 640x480 images drawn and segmented per step",
        t * 1e3
    );
    println!(
        "{:<22} {:>6} {:>7} {:>17} {:>14} {:>13} {:>24}  load",
        "",
        "steps",
        "missed",
        "max lateness [ms]",
        "mean work [ms]",
        "max work [ms]",
        "CPU % loop/console/web"
    );
    let print = |name: &str, r: &Row, load: &str| {
        println!(
            "{name:<22} {:>6} {:>7} {:>17.2} {:>14.2} {:>13.2} {:>24}  {load}",
            r.steps,
            r.missed,
            r.max_lateness_ms,
            r.mean_work_ms,
            r.max_work_ms,
            format!("{:.1} / {:.1} / {:.1}", r.cpu[0], r.cpu[1], r.cpu[2])
        );
    };
    print("no client", &alone, &load_alone);
    println!(
        "  console: {} samples, {} image pairs rendered",
        stats_alone.samples, stats_alone.frames_rendered
    );
    let counts = |before: &ConsoleStats, after: &ConsoleStats| {
        println!(
            "  console: {} image pairs handed over, {} rendered, {} JPEGs sent, {} dropped by slow clients, {} samples lost",
            after.frames_published - before.frames_published,
            after.frames_rendered - before.frames_rendered,
            after.frames_sent - before.frames_sent,
            after.frames_dropped - before.frames_dropped,
            after.samples_lost
        );
    };
    print("3 raw clients", &raw.0, &raw.1);
    counts(&raw.2, &raw.3);
    match &with_page {
        Some((row, load, before, after, _)) => {
            print("page open (Chromium)", row, load);
            counts(before, after);
        }
        None => println!("page open: skipped, no Chromium (set SIGHTLINE_CHROMIUM)"),
    }
    drop(with_page);
    drop(rig);
}
