//! Converts a Middlebury `calib.txt` into an OpenCV stereo FileStorage (M1 D1 M2 D2 R T, metres)
//! that `sightline locate --calib` reads.
//!
//! `cargo run -p sightline-camera --example middlebury_rig -- data/middlebury2014-motorcycle-quarter/calib.txt OUT.yml`

use std::path::Path;

use sightline_camera::MiddleburyCalib;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    if args.len() != 3 {
        return Err("usage: middlebury_rig CALIB.txt OUT.yml".into());
    }
    let calib = MiddleburyCalib::read(Path::new(&args[1]))?;
    let rig = calib.stereo_rig();
    rig.write(Path::new(&args[2]))?;
    println!(
        "wrote {} (baseline {:.6} m, f {} px, {}x{})",
        args[2],
        rig.baseline(),
        calib.focal(),
        calib.width,
        calib.height
    );
    Ok(())
}
