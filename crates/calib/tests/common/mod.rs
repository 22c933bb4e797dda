//! Helpers shared by the synthetic tests.

use nalgebra::{Matrix3, Vector3};

/// Anti-aliased rendering (`n`×`n` supersampling) of a chessboard of `squares = [columns, rows]`
/// squares seen through a homography `h`: board square coordinates → pixels, where square
/// `(i, j)` spans `[i, i + 1] × [j, j + 1]` (so inner corner `(c, r)` is at `(c + 1, r + 1)`) and
/// square (0, 0) is dark; 1.5 squares of white paper around it, grey beyond. Grey levels 30
/// (dark), 220 (paper), 90 (background). Returns the mean level of each pixel, row-major.
pub fn render_board(
    h: &Matrix3<f64>,
    w: usize,
    ht: usize,
    squares: [usize; 2],
    n: usize,
) -> Vec<f64> {
    let hi = h.try_inverse().expect("invertible");
    let mut data = vec![0f64; w * ht];
    for y in 0..ht {
        for x in 0..w {
            let mut acc = 0.0;
            for sy in 0..n {
                for sx in 0..n {
                    let px = x as f64 - 0.5 + (sx as f64 + 0.5) / n as f64;
                    let py = y as f64 - 0.5 + (sy as f64 + 0.5) / n as f64;
                    let q = hi * Vector3::new(px, py, 1.0);
                    acc += board_level(q.x / q.z, q.y / q.z, squares);
                }
            }
            data[y * w + x] = acc / (n * n) as f64;
        }
    }
    data
}

/// The grey level at board square coordinates `(u, v)` (see [`render_board`]).
pub fn board_level(u: f64, v: f64, squares: [usize; 2]) -> f64 {
    let (sw, sh) = (squares[0] as f64, squares[1] as f64);
    let inside = (0.0..sw).contains(&u) && (0.0..sh).contains(&v);
    let dark = inside && ((u.floor() as i64 + v.floor() as i64) % 2 == 0);
    let paper = (-1.5..sw + 1.5).contains(&u) && (-1.5..sh + 1.5).contains(&v);
    if dark {
        30.0
    } else if paper {
        220.0
    } else {
        90.0
    }
}
