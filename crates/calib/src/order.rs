//! Corner order of symmetric chessboards, made to agree between the two images of a stereo pair.
//!
//! A board of `W×H` inner corners with `W + H` even (odd × odd or even × even squares, e.g.
//! 5 × 7 squares = 4 × 6 inner corners) looks the same after a half turn about its centre, and a
//! square board (`W = H`) after a quarter turn too. The detector then cannot tell which corner
//! is corner 0 from the image alone (OpenCV's `findChessboardCorners` cannot either); its rule
//! ("the last row lies below the first", see [`crate::detect`]) depends on how the board appears
//! in each camera and can pick different physical corners in the left and right images of one
//! pair. A single camera does not care (the turned order is the same board under another pose),
//! but a stereo calibration does: both images of a pair must see the *same* board pose.
//!
//! [`resolve_pair_orders`] decides each pair's order from the stereo geometry of all pairs: for a
//! pair with left pose `P_l` and right pose `P_r` (board → camera, from the single-camera
//! calibrations) and a board turn `S`, the rig rotation implied by the pair is
//! `R = R_r·R_S·R_lᵀ`. The correct turn gives the same `R` for every pair (the rig is rigid); a
//! wrong turn differs from it by exactly the turn angle (90° or 180°) about the board normal, so
//! the rotation that most pairs agree on decides every pair. A pair whose every candidate
//! disagrees with it by more than [`ORDER_AGREEMENT_DEG`] is refused (mispaired images or a bad
//! detection), and a set where two different rotations are supported equally (the board's
//! orientation barely changes between pairs) is an error.

use nalgebra::{Matrix3, Vector3};

use crate::{BoardSize, Pose};

/// Two pairs agree on the rig rotation when their implied rotations differ by less than this
/// (degrees). A wrong turn of a symmetric board differs by 90° or 180°; per-pair estimates of a
/// real rig agree within a degree or two.
pub const ORDER_AGREEMENT_DEG: f64 = 10.0;

/// The turns (degrees, counter-clockwise in board coordinates) that map the board's corner grid
/// onto itself with the same colours: `[0]` for `W + H` odd (the colours fix corner 0),
/// `[0, 180]` for `W + H` even, `[0, 90, 180, 270]` for square boards.
///
/// ```
/// use sightline_calib::{BoardSize, order::symmetric_turns};
/// assert_eq!(symmetric_turns(BoardSize { width: 9, height: 6 }), &[0]);
/// assert_eq!(symmetric_turns(BoardSize { width: 4, height: 6 }), &[0, 180]);
/// assert_eq!(symmetric_turns(BoardSize { width: 6, height: 6 }), &[0, 90, 180, 270]);
/// ```
pub fn symmetric_turns(board: BoardSize) -> &'static [u32] {
    if (board.width + board.height) % 2 == 1 {
        &[0]
    } else if board.width != board.height {
        &[0, 180]
    } else {
        &[0, 90, 180, 270]
    }
}

/// The board motion of a turn: `X' = R·X + t` in square units (corner `r·W + c` at `(c, r, 0)`),
/// mapping the grid onto itself. `turn_deg` is 0, 90, 180 or 270 (90 and 270 need `W = H`).
fn turn_motion(board: BoardSize, turn_deg: u32) -> Pose {
    let (w, h) = ((board.width - 1) as f64, (board.height - 1) as f64);
    let (rotation, translation) = match turn_deg {
        90 => (
            Matrix3::new(0.0, -1.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0),
            Vector3::new(h, 0.0, 0.0),
        ),
        180 => (
            Matrix3::new(-1.0, 0.0, 0.0, 0.0, -1.0, 0.0, 0.0, 0.0, 1.0),
            Vector3::new(w, h, 0.0),
        ),
        270 => (
            Matrix3::new(0.0, 1.0, 0.0, -1.0, 0.0, 0.0, 0.0, 0.0, 1.0),
            Vector3::new(0.0, w, 0.0),
        ),
        _ => (Matrix3::identity(), Vector3::zeros()),
    };
    Pose {
        rotation,
        translation,
    }
}

/// Reorders detected corners by a board turn: `out[k] = corners[σ(k)]`, where corner `σ(k)` is
/// where the turn takes corner `k`. The turned list is the same physical detection seen with the
/// board turned by `turn_deg`, i.e. with the pose `P·S` instead of `P`.
///
/// Returns `None` if `corners` does not hold `W·H` points or the turn does not map the grid onto
/// itself (a quarter turn of a non-square board, an angle other than 0/90/180/270).
///
/// ```
/// use sightline_calib::{BoardSize, order::turn_corners};
/// let board = BoardSize { width: 3, height: 2 };
/// let c: Vec<[f64; 2]> = (0..6).map(|i| [i as f64, 0.0]).collect();
/// // A half turn reverses the order (corner r·W + c ↔ (H−1−r)·W + (W−1−c)).
/// let t = turn_corners(&c, board, 180).unwrap();
/// assert_eq!(t.iter().map(|p| p[0] as usize).collect::<Vec<_>>(), [5, 4, 3, 2, 1, 0]);
/// assert!(turn_corners(&c, board, 90).is_none());
/// ```
pub fn turn_corners(
    corners: &[[f64; 2]],
    board: BoardSize,
    turn_deg: u32,
) -> Option<Vec<[f64; 2]>> {
    let (w, h) = (board.width, board.height);
    if corners.len() != w * h || !matches!(turn_deg, 0 | 90 | 180 | 270) {
        return None;
    }
    if turn_deg % 180 == 90 && w != h {
        return None;
    }
    let s = turn_motion(board, turn_deg);
    let mut out = Vec::with_capacity(corners.len());
    for r in 0..h {
        for c in 0..w {
            let x = s.apply(&Vector3::new(c as f64, r as f64, 0.0));
            let (cc, rr) = (x.x.round() as usize, x.y.round() as usize);
            out.push(corners[rr * w + cc]);
        }
    }
    Some(out)
}

/// The pose of the turned detection: `P·S` (board → camera).
pub(crate) fn turned_pose(pose: &Pose, board: BoardSize, turn_deg: u32) -> Pose {
    let s = turn_motion(board, turn_deg);
    Pose {
        rotation: pose.rotation * s.rotation,
        translation: pose.rotation * s.translation + pose.translation,
    }
}

/// Angle between two rotations in degrees, from `‖A − B‖_F = 2√2·sin(θ/2)` (accurate for small
/// angles, unlike the arccosine of the trace).
fn angle_deg(a: &Matrix3<f64>, b: &Matrix3<f64>) -> f64 {
    let s = ((a - b).norm() / (2.0 * std::f64::consts::SQRT_2)).clamp(0.0, 1.0);
    (2.0 * s.asin()).to_degrees()
}

/// The outcome for one pair.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum PairOrder {
    /// Turn the right image's corners by this many degrees (0 = keep); `disagreement_deg` is the
    /// angle between the pair's implied rig rotation and the consensus.
    Turn {
        /// 0, 90, 180 or 270.
        turn_deg: u32,
        /// Degrees from the consensus rotation.
        disagreement_deg: f64,
    },
    /// No turn agrees with the other pairs: the smallest disagreement in degrees.
    Disagrees {
        /// Degrees from the consensus rotation (> [`ORDER_AGREEMENT_DEG`]).
        disagreement_deg: f64,
    },
}

/// Decides, per pair, how the right image's corner order must be turned so that both images see
/// the same board pose (see the module doc). `left` and `right` are the board → camera poses of
/// the single-camera calibrations, pair by pair, with the detector's orders.
///
/// Errors (as text, for the caller to wrap): no two pairs agree, or two different rig rotations
/// are equally supported (the board orientations do not differ enough between pairs).
pub fn resolve_pair_orders(
    board: BoardSize,
    left: &[Pose],
    right: &[Pose],
) -> Result<Vec<PairOrder>, String> {
    let turns = symmetric_turns(board);
    // Candidate rig rotations per pair: R_r·R_S·R_lᵀ for every turn S.
    let cands: Vec<Vec<(u32, Matrix3<f64>)>> = left
        .iter()
        .zip(right)
        .map(|(l, r)| {
            turns
                .iter()
                .map(|&t| {
                    let rt = turned_pose(r, board, t);
                    (t, rt.rotation * l.rotation.transpose())
                })
                .collect()
        })
        .collect();
    let n = cands.len();
    let closest = |pair: &[(u32, Matrix3<f64>)], rot: &Matrix3<f64>| -> (u32, f64) {
        pair.iter()
            .map(|(t, r)| (*t, angle_deg(r, rot)))
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .unwrap_or((0, f64::INFINITY))
    };
    let support = |rot: &Matrix3<f64>| -> usize {
        cands
            .iter()
            .filter(|p| closest(p, rot).1 < ORDER_AGREEMENT_DEG)
            .count()
    };
    // Every candidate is a hypothesis; the most supported one is the consensus, and the most
    // supported hypothesis that disagrees with it is its rival.
    let mut hyps: Vec<(usize, Matrix3<f64>)> = cands
        .iter()
        .flat_map(|p| p.iter().map(|(_, r)| (support(r), *r)))
        .collect();
    hyps.sort_by_key(|h| std::cmp::Reverse(h.0));
    let Some(&(bs, consensus)) = hyps.first() else {
        return Ok(Vec::new());
    };
    let rival = hyps
        .iter()
        .find(|(_, r)| angle_deg(r, &consensus) >= ORDER_AGREEMENT_DEG)
        .copied();
    if n >= 2 && bs < 2 {
        return Err(format!(
            "no two of the {n} pairs imply the same rotation between the cameras (within {ORDER_AGREEMENT_DEG}°)"
        ));
    }
    if let Some((rs, rot)) = rival
        && rs == bs
    {
        return Err(format!(
            "{bs} of {n} pairs support two rotations between the cameras {:.0}° apart; tilt the board differently between pairs",
            angle_deg(&rot, &consensus)
        ));
    }
    Ok(cands
        .iter()
        .map(|pair| {
            let (turn_deg, d) = closest(pair, &consensus);
            if d < ORDER_AGREEMENT_DEG {
                PairOrder::Turn {
                    turn_deg,
                    disagreement_deg: d,
                }
            } else {
                PairOrder::Disagrees {
                    disagreement_deg: d,
                }
            }
        })
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Rotation3;

    fn pose(rx: f64, ry: f64, rz: f64, t: [f64; 3]) -> Pose {
        Pose {
            rotation: Rotation3::from_euler_angles(rx, ry, rz).into_inner(),
            translation: Vector3::from(t),
        }
    }

    #[test]
    fn turned_corners_are_the_turned_board() {
        // Closed form: the corner list reordered by σ is the projection of the board under P·S,
        // i.e. out[k] = P(S(X_k)) for an arbitrary pose P (here the identity "projection" x, y).
        for (board, turns) in [
            (
                BoardSize {
                    width: 4,
                    height: 6,
                },
                &[0u32, 180][..],
            ),
            (
                BoardSize {
                    width: 5,
                    height: 5,
                },
                &[0, 90, 180, 270][..],
            ),
        ] {
            let p = pose(0.3, -0.2, 0.7, [0.1, 0.2, 5.0]);
            let proj = |pp: &Pose, c: usize, r: usize| {
                let x = pp.apply(&Vector3::new(c as f64, r as f64, 0.0));
                [x.x, x.y]
            };
            let corners: Vec<[f64; 2]> = (0..board.height)
                .flat_map(|r| (0..board.width).map(move |c| (c, r)))
                .map(|(c, r)| proj(&p, c, r))
                .collect();
            for &t in turns {
                let turned = turn_corners(&corners, board, t).unwrap();
                let pt = turned_pose(&p, board, t);
                for r in 0..board.height {
                    for c in 0..board.width {
                        let q = proj(&pt, c, r);
                        let got = turned[r * board.width + c];
                        assert!((q[0] - got[0]).abs() < 1e-12 && (q[1] - got[1]).abs() < 1e-12);
                    }
                }
            }
        }
    }

    #[test]
    fn the_consensus_undoes_flipped_pairs() {
        // Synthetic rig (closed form): right pose = M·left pose with a fixed M; pairs 1 and 3
        // have their right detection turned by 180° (pose P_r·S), which the resolution must undo.
        let board = BoardSize {
            width: 4,
            height: 6,
        };
        let m = pose(0.01, -0.15, 0.02, [-0.1, 0.0, 0.01]);
        let lefts: Vec<Pose> = (0..5)
            .map(|k| {
                let a = k as f64;
                pose(
                    0.4 * (a * 1.3).sin(),
                    0.3 * a.cos(),
                    1.5 + 0.2 * a,
                    [0.0, 0.0, 10.0],
                )
            })
            .collect();
        let rights: Vec<Pose> = lefts
            .iter()
            .enumerate()
            .map(|(k, l)| {
                let r = Pose {
                    rotation: m.rotation * l.rotation,
                    translation: m.rotation * l.translation + m.translation,
                };
                if k == 1 || k == 3 {
                    turned_pose(&r, board, 180)
                } else {
                    r
                }
            })
            .collect();
        let orders = resolve_pair_orders(board, &lefts, &rights).unwrap();
        for (k, o) in orders.iter().enumerate() {
            let PairOrder::Turn {
                turn_deg,
                disagreement_deg,
            } = *o
            else {
                panic!("pair {k}: {o:?}");
            };
            assert_eq!(turn_deg, if k == 1 || k == 3 { 180 } else { 0 }, "pair {k}");
            assert!(disagreement_deg < 1e-6);
        }
        // The same board poses for every pair: both rotations are equally supported.
        let same = vec![lefts[0]; 4];
        let same_r = vec![rights[0]; 4];
        let e = resolve_pair_orders(board, &same, &same_r).unwrap_err();
        assert!(e.contains("support two rotations"), "{e}");
    }
}
