//! A live session on an emulated FLIR D46 over loopback TCP (wall clock) with cameras replayed
//! from JPEG folders: the joint limits, the speed bound and the unit's ramp are respected; the
//! recording replays offline to the same detections.
//!
//! The frames are static (the demo's ball about 7° off the optical axis, rendered once), so
//! with the pose taken at capture time the measured reference turns with the head and the
//! head chases it into a joint limit: exactly what the limits must stop. Expected values: the
//! D46's figures from its manual (185.1428 arc-s per position, PU 2902 positions/s, PA 2000
//! positions/s², limits −3090..3090 / −907..604 positions), the session's margin option, and
//! the replay's definition (same bytes, same decoder, same detector).

mod common;

use common::*;
use sightline_live::PairingOptions;
use sightline_rig::{LatencyCheck, LiveOptions, LiveSession, Recording, live_columns, replay};
use sightline_sim::ControllerSpec;
use sightline_track::Localizer;
use sightline_vision::SelectPolicy;

const RAD: f64 = 185.1428 * std::f64::consts::PI / 648_000.0;

fn col(names: &[String], name: &str) -> usize {
    names.iter().position(|c| c == name).unwrap()
}

#[test]
fn a_chasing_head_stays_inside_its_limits_its_speed_and_its_ramp_and_replays() {
    let _serial = serial();
    let flir = Flir::serve("");
    let head = flir.open();
    let dir = tempdir("limits");
    let (l, r) = jpeg_folders(&dir, demo_pair(), 1);
    let (lu, ru) = dir_uris(&l, &r, 20.0);
    let t = 0.1;
    let mut o = LiveOptions::new(t, color());
    o.chain = horizontal_chain();
    o.controller = ControllerSpec::from_kind_name("pid").unwrap();
    o.duration = Some(6.0);
    o.select = SelectPolicy::Ball;
    o.min_area = 4;
    o.latency_check = Some(LatencyCheck {
        samples: 3,
        insist: false,
    });
    o.record = Some(dir.join("rec"));
    let margin = o.limit_margin;
    let session =
        LiveSession::open(head, &lu, Some(&ru), &calib(), PairingOptions::default(), o).unwrap();
    let (run, head) = session.run(None, &mut |_| {});
    assert!(run.error.is_none(), "{:?}", run.error);
    let mut head = head.unwrap();
    assert!(run.summary.halt.halted);
    assert!(is_still(&mut head), "the head is still after the run");

    // The unit's own figures (D46 manual).
    let lim = [(-3090.0 * RAD, 3090.0 * RAD), (-907.0 * RAD, 604.0 * RAD)];
    let vmax = 2902.0 * RAD;
    let a = 2000.0 * RAD;
    let rows = &run.trace.rows;
    assert!(rows.len() > 50, "{} rows", rows.len());
    let mut prev = [0.0f64; 2];
    let mut closest = f64::INFINITY;
    for row in rows {
        for (j, (&th, lim)) in row.theta.iter().zip(&lim).enumerate() {
            // Inside the margined limits (the braking bound allows for a command that takes up
            // to one sample to act), up to 2 mrad of rounding to whole positions (0.9 mrad).
            assert!(
                th >= lim.0 + margin - 2e-3 && th <= lim.1 - margin + 2e-3,
                "k {} joint {j} at {th}",
                row.k
            );
            closest = closest.min(th - lim.0).min(lim.1 - th);
        }
        if let Some(u) = &row.u {
            for j in 0..2 {
                assert!(u[j].abs() <= vmax, "k {} joint {j} u {}", row.k, u[j]);
                assert!(
                    (u[j] - prev[j]).abs() <= a * t + 1e-9,
                    "k {} joint {j}: Δu {} > a·T",
                    row.k,
                    u[j] - prev[j]
                );
                prev[j] = u[j];
            }
        }
    }
    // It did drive into a limit (the test is not vacuous): within 3 margins of a stop.
    assert!(closest < 3.0 * margin, "closest approach {closest} rad");

    // Replay: same blobs (bit for bit) and the same base-frame directions.
    let names = live_columns(2);
    assert_eq!(run.trace.extra_columns, names);
    let rec = Recording::open(&dir.join("rec")).unwrap();
    assert!(rec.header().complete);
    let fresh = col(&names, "fresh");
    let used: Vec<_> = rows
        .iter()
        .filter(|r| r.extra[fresh] == Some(1.0))
        .collect();
    assert_eq!(rec.pairs().len(), used.len());
    let mut loc = Localizer::new(rec.rig().unwrap(), color(), SelectPolicy::Ball, 4).unwrap();
    let again = replay(&rec, &mut loc, &horizontal_chain()).unwrap();
    let (cx, mx) = (col(&names, "cx_left"), col(&names, "meas_x"));
    for (s, row) in again.iter().zip(&used) {
        assert_eq!(s.k, row.k);
        let b = (s.measurement.left.unwrap(), s.measurement.right.unwrap());
        let live = &row.extra;
        assert_eq!(live[cx], Some(b.0.centroid[0]));
        assert_eq!(live[cx + 1], Some(b.0.centroid[1]));
        assert_eq!(live[cx + 2], Some(b.1.centroid[0]));
        assert_eq!(live[cx + 3], Some(b.1.centroid[1]));
        let d = s.direction_base.unwrap();
        assert_eq!(
            [live[mx], live[mx + 1], live[mx + 2]],
            [Some(d.x), Some(d.y), Some(d.z)]
        );
    }
    eprintln!(
        "rows {}, closest approach to a stop {closest:.4} rad, latency p50 {:.2} ms, pairs {}",
        rows.len(),
        run.summary.latency.latency_ms.p50,
        rec.pairs().len()
    );
}
