//! Stereo pairing on synthetic timestamps. Expected values: the stamps themselves (closed
//! form: which frames are nearest, their differences), and, for random streams, a brute-force
//! mutual-nearest matcher written here independently of the pairer.

use std::time::{Duration, Instant};

use proptest::prelude::*;
use sightline_live::{Frame, Pairer, PairingOptions, Side};

fn frame(t0: Instant, us: u64, seq: u64) -> Frame {
    Frame::new(
        image::RgbImage::new(0, 0),
        t0 + Duration::from_micros(us),
        seq,
    )
}

/// Push two streams (µs stamps) interleaved in capture order, collect all pairs as
/// (left seq, right seq).
fn run(p: &mut Pairer, left: &[u64], right: &[u64]) -> Vec<(u64, u64)> {
    let t0 = Instant::now();
    let mut events: Vec<(u64, Side, u64)> = left
        .iter()
        .enumerate()
        .map(|(i, &t)| (t, Side::Left, i as u64))
        .chain(
            right
                .iter()
                .enumerate()
                .map(|(i, &t)| (t, Side::Right, i as u64)),
        )
        .collect();
    events.sort_by_key(|e| (e.0, e.1 == Side::Right));
    let mut out = Vec::new();
    for (t, side, seq) in events {
        p.push(side, frame(t0, t, seq));
        while let Some(pair) = p.pop() {
            out.push((pair.left.seq, pair.right.seq));
        }
    }
    out
}

#[test]
fn two_30_fps_cameras_5_ms_apart_pair_one_to_one() {
    // 30 fps = 33 333 µs; the right camera exposes 5 ms after the left.
    let left: Vec<u64> = (0..30).map(|k| k * 33_333).collect();
    let right: Vec<u64> = left.iter().map(|t| t + 5_000).collect();
    let mut p = Pairer::new(PairingOptions::default());
    let pairs = run(&mut p, &left, &right);
    // The first left frame waits for a period estimate (two frames), then pairs as well.
    assert_eq!(pairs, (0..30).map(|k| (k, k)).collect::<Vec<_>>());
    let s = p.stats();
    assert_eq!((s.pairs, s.left.dropped(), s.right.dropped()), (30, 0, 0));
    // Skew = +5 ms exactly (right − left).
    let skew = s.skew_ms.summary();
    assert!((skew.min - 5.0).abs() < 1e-9 && (skew.max - 5.0).abs() < 1e-9);
    // Default maximum skew: half the estimated 33.333 ms period.
    assert_eq!(p.max_skew(), Some(Duration::from_micros(33_333) / 2));
}

#[test]
fn a_camera_that_drops_frames_costs_the_other_side_its_partners() {
    // The right camera loses frames 3, 4 and 7: the left frames 3, 4, 7 have their nearest
    // right frame a whole period (> 16.7 ms) away: dropped as over the skew.
    let left: Vec<u64> = (0..10).map(|k| k * 33_333).collect();
    let right: Vec<u64> = (0..10)
        .filter(|k| ![3, 4, 7].contains(k))
        .map(|k| k * 33_333 + 2_000)
        .collect();
    let mut p = Pairer::new(PairingOptions::default());
    let pairs = run(&mut p, &left, &right);
    let lefts: Vec<u64> = pairs.iter().map(|p| p.0).collect();
    assert_eq!(lefts, [0, 1, 2, 5, 6, 8, 9]);
    let s = p.stats();
    assert_eq!(s.left.over_skew, 3);
    assert_eq!(s.right.over_skew, 0);
    assert_eq!(s.over_skew(), 3);
    assert_eq!(s.report().pairs_over_skew, 3);
}

#[test]
fn a_nearer_next_frame_supersedes_the_earlier_one() {
    // Left runs at twice the right's rate: left 0, 10, 20, 30 ms; right 12, 32 ms; skew 15 ms.
    // Right 12 is nearest to left 10 (2 ms), so left 0 (12 ms away) is superseded; right 32
    // pairs with left 30; left 20 is 12 ms from right 32 but 30 is nearer: superseded.
    let mut p = Pairer::new(PairingOptions {
        max_skew: Some(Duration::from_millis(15)),
        ..Default::default()
    });
    let pairs = run(&mut p, &[0, 10_000, 20_000, 30_000], &[12_000, 32_000]);
    assert_eq!(pairs, [(1, 0), (3, 1)]);
    assert_eq!(p.stats().left.superseded, 2);
}

#[test]
fn pop_latest_takes_the_newest_and_counts_the_rest_unused() {
    let mut p = Pairer::new(PairingOptions {
        max_skew: Some(Duration::from_millis(1)),
        queue: 8,
    });
    let t0 = Instant::now();
    for k in 0..5u64 {
        p.push(Side::Left, frame(t0, k * 10_000, k));
        p.push(Side::Right, frame(t0, k * 10_000 + 100, k));
    }
    assert_eq!(p.ready(), 5);
    let newest = p.pop_latest().unwrap();
    assert_eq!((newest.left.seq, newest.right.seq), (4, 4));
    assert_eq!(p.stats().unused, 4);
    assert!(p.pop().is_none());
    // Age at use: recorded 1 s after the older frame's capture (40 ms): 960 ms.
    p.record_use(&newest, t0 + Duration::from_secs(1));
    let age = p.stats().age_ms.summary();
    assert_eq!(age.count, 1);
    assert!((age.max - 960.0).abs() < 1e-6);
}

#[test]
fn a_stalled_side_overflows_the_queue_and_counts_it() {
    // Only the left camera delivers: the queue keeps the newest 4, the rest overflow; at the
    // end, flush counts what never paired.
    let mut p = Pairer::new(PairingOptions {
        max_skew: Some(Duration::from_millis(5)),
        queue: 4,
    });
    let t0 = Instant::now();
    for k in 0..10 {
        p.push(Side::Left, frame(t0, k * 33_333, k));
    }
    assert_eq!(p.stats().left.overflow, 6);
    p.flush();
    let s = p.stats().left;
    assert_eq!(
        (s.received, s.overflow, s.left_over, s.dropped()),
        (10, 6, 4, 10)
    );
}

#[test]
fn side_by_side_halves_pair_at_once_without_a_period() {
    // Identical stamps pair even before any period is known (a side-by-side device).
    let mut p = Pairer::new(PairingOptions::default());
    let t0 = Instant::now();
    p.push(Side::Left, frame(t0, 0, 0));
    p.push(Side::Right, frame(t0, 0, 0));
    let pair = p.pop().unwrap();
    assert_eq!(pair.skew_s(), 0.0);
    assert_eq!(p.max_skew(), None);
}

#[test]
fn nominal_periods_set_the_default_skew() {
    // 25 fps left, 30 fps right: half the smaller period (33.3 ms / 2).
    let mut p = Pairer::new(PairingOptions::default());
    p.set_nominal_period(Side::Left, Some(Duration::from_millis(40)));
    p.set_nominal_period(Side::Right, Some(Duration::from_micros(33_333)));
    assert_eq!(p.max_skew(), Some(Duration::from_nanos(16_666_500)));
    let mut p = Pairer::new(PairingOptions {
        max_skew: Some(Duration::from_millis(3)),
        ..Default::default()
    });
    p.set_nominal_period(Side::Left, Some(Duration::from_millis(40)));
    assert_eq!(p.max_skew(), Some(Duration::from_millis(3)));
}

/// Brute force: (i, j) pairs when each is the other's nearest frame (ties: the earlier) and
/// their distance is within `max`.
fn mutual_nearest(left: &[u64], right: &[u64], max: u64) -> Vec<(u64, u64)> {
    let nearest = |t: u64, other: &[u64]| -> Option<usize> {
        (0..other.len()).min_by_key(|&j| (t.abs_diff(other[j]), j))
    };
    let mut out = Vec::new();
    for (i, &tl) in left.iter().enumerate() {
        if let Some(j) = nearest(tl, right)
            && nearest(right[j], left) == Some(i)
            && tl.abs_diff(right[j]) <= max
        {
            out.push((i as u64, j as u64));
        }
    }
    out
}

/// A stream with intervals in [min_gap, min_gap + spread).
fn stream(start: u64, gaps: &[u64]) -> Vec<u64> {
    let mut t = start;
    gaps.iter()
        .map(|g| {
            t += g;
            t
        })
        .collect()
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, ..ProptestConfig::default() })]

    /// Jittered streams whose frame intervals all exceed twice the maximum skew: the pairer's
    /// online pairs are exactly the mutually-nearest pairs within the skew.
    #[test]
    fn pairing_matches_mutual_nearest(
        start_l in 0u64..40_000,
        start_r in 0u64..40_000,
        gaps_l in prop::collection::vec(20_001u64..60_000, 1..40),
        gaps_r in prop::collection::vec(20_001u64..60_000, 1..40),
        max in 1u64..10_000,
    ) {
        let left = stream(start_l, &gaps_l);
        let right = stream(start_r, &gaps_r);
        let mut p = Pairer::new(PairingOptions {
            max_skew: Some(Duration::from_micros(max)),
            queue: 64,
        });
        let pairs = run(&mut p, &left, &right);
        prop_assert_eq!(&pairs, &mutual_nearest(&left, &right, max));
        // Every frame is accounted for once (paired, dropped, or still waiting).
        p.flush();
        let s = p.stats();
        prop_assert_eq!(s.left.paired + s.left.dropped(), left.len() as u64);
        prop_assert_eq!(s.right.paired + s.right.dropped(), right.len() as u64);
    }
}
