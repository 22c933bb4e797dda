//! Targets of `sightline-camera`: OpenCV FileStorage (YAML, XML), ROS `camera_info`, Middlebury
//! `calib.txt` and PFM.

use sightline_camera::{
    CameraModel, FileStorage, MiddleburyCalib, RosCameraInfo, StereoRig, parse_pfm,
};

use crate::{check_error, text};

/// The name every camera target gives its input; every error must name it.
const FILE: &str = "fuzz.cal";

/// OpenCV FileStorage YAML (`FileStorage::parse_named`, then the two readers that interpret a
/// document: [`CameraModel::from_storage`] and [`StereoRig::from_storage`]).
///
/// Properties: errors are one line naming the file; a document that parses is written back
/// ([`FileStorage::to_yaml_string`]) and that text parses again; a camera or rig that loads is
/// written, re-read and loads to the same value, bit for bit (OpenCV's `%.16e` numbers).
pub fn opencv_yaml(data: &[u8]) {
    if let Some(t) = text(data) {
        storage(t, false);
    }
}

/// OpenCV FileStorage XML: as [`opencv_yaml`], with the XML reader and writer.
pub fn opencv_xml(data: &[u8]) {
    if let Some(t) = text(data) {
        storage(t, true);
    }
}

fn storage(text: &str, xml: bool) {
    let fs = match FileStorage::parse_named(text, FILE, xml) {
        Ok(fs) => fs,
        Err(e) => return check_error(&e, FILE),
    };
    let written = write(&fs, xml);
    if let Err(e) = FileStorage::parse_named(&written, FILE, xml) {
        panic!("the writer's own output does not parse: {e}\n--- written ---\n{written}");
    }
    match CameraModel::from_storage(&fs) {
        Ok(cam) => {
            let back = reread(&cam.to_storage(), xml);
            let again = CameraModel::from_storage(&back).expect("a written camera loads");
            assert_eq!(again, cam, "camera round trip");
        }
        Err(e) => check_error(&e, FILE),
    }
    match StereoRig::from_storage(&fs) {
        Ok(rig) => {
            rig.check(FILE).expect("a loaded rig passes its own check");
            let back = reread(&rig.to_storage(), xml);
            let again = StereoRig::from_storage(&back).expect("a written rig loads");
            assert_eq!(again, rig, "rig round trip");
        }
        Err(e) => check_error(&e, FILE),
    }
}

fn write(fs: &FileStorage, xml: bool) -> String {
    if xml {
        fs.to_xml_string()
    } else {
        fs.to_yaml_string()
    }
}

fn reread(fs: &FileStorage, xml: bool) -> FileStorage {
    let text = write(fs, xml);
    let mut back = FileStorage::parse_named(&text, FILE, xml)
        .unwrap_or_else(|e| panic!("written file does not parse: {e}\n{text}"));
    back.source = FILE.to_string();
    back
}

/// ROS `camera_info` YAML ([`RosCameraInfo::from_yaml_str`], then
/// [`RosCameraInfo::camera_model`]).
///
/// Properties: errors are one line; a file that loads is written
/// ([`RosCameraInfo::to_yaml_string`]) and reads back equal; its camera model (when it has one)
/// survives [`RosCameraInfo::from_camera`] and a second write.
pub fn ros_camera_info(data: &[u8]) {
    let Some(t) = text(data) else { return };
    let info = match RosCameraInfo::from_yaml_str(t) {
        Ok(i) => i,
        Err(e) => return check_error(&e, "<string>"),
    };
    let written = info.to_yaml_string();
    let back = RosCameraInfo::from_yaml_str(&written)
        .unwrap_or_else(|e| panic!("written camera_info does not parse: {e}\n{written}"));
    assert!(same_ros(&back, &info), "camera_info round trip:\n{written}");
    match info.camera_model() {
        Ok(cam) => {
            let again = RosCameraInfo::from_camera(&info.camera_name, &cam);
            let text = again.to_yaml_string();
            let cam2 = RosCameraInfo::from_yaml_str(&text)
                .and_then(|i| i.camera_model())
                .unwrap_or_else(|e| panic!("written camera does not load: {e}\n{text}"));
            assert_eq!(cam2, cam, "camera model round trip");
        }
        Err(e) => check_error(&e, "<camera_info>"),
    }
}

/// Equality where NaN equals NaN (a file may carry NaN in a field nothing checks, e.g. `R`).
fn same_ros(a: &RosCameraInfo, b: &RosCameraInfo) -> bool {
    let eq = |x: &[f64], y: &[f64]| {
        x.len() == y.len()
            && x.iter()
                .zip(y)
                .all(|(p, q)| p.to_bits() == q.to_bits() || p == q)
    };
    a.image_width == b.image_width
        && a.image_height == b.image_height
        && a.camera_name == b.camera_name
        && a.distortion_model == b.distortion_model
        && eq(a.camera_matrix.as_slice(), b.camera_matrix.as_slice())
        && eq(&a.distortion_coefficients, &b.distortion_coefficients)
        && eq(
            a.rectification_matrix.as_slice(),
            b.rectification_matrix.as_slice(),
        )
        && eq(
            a.projection_matrix.as_slice(),
            b.projection_matrix.as_slice(),
        )
}

/// Middlebury `calib.txt` ([`MiddleburyCalib::parse`]).
///
/// Properties: errors are one line naming the file; an accepted calibration has finite values
/// and yields a rig ([`MiddleburyCalib::stereo_rig`]) that passes [`StereoRig::check`], and its
/// depth and 3-D points are finite or absent.
pub fn middlebury_calib(data: &[u8]) {
    let Some(t) = text(data) else { return };
    let calib = match MiddleburyCalib::parse(t, FILE) {
        Ok(c) => c,
        Err(e) => return check_error(&e, FILE),
    };
    let scalars = [calib.doffs, calib.baseline];
    for v in calib.cam0.iter().chain(calib.cam1.iter()).chain(&scalars) {
        assert!(v.is_finite(), "accepted calib has {v}");
    }
    calib
        .stereo_rig()
        .check(FILE)
        .expect("an accepted calib.txt gives a rig in the accepted ranges");
    for d in [1.0, 60.0, f64::INFINITY, f64::NAN] {
        if let Some(z) = calib.depth(d) {
            assert!(z.is_finite(), "depth({d}) = {z}");
        }
        if let Some(p) = calib.point(10.0, 20.0, d) {
            assert!(p.iter().all(|x| x.is_finite()), "point(d = {d}) = {p:?}");
        }
    }
}

/// PFM disparity maps ([`parse_pfm`]).
///
/// Properties: errors are one line naming the file; an accepted map has exactly
/// `width × height` values and [`sightline_camera::Pfm::get`] answers for every pixel inside and
/// `None` outside.
pub fn pfm(data: &[u8]) {
    let map = match parse_pfm(data, FILE) {
        Ok(m) => m,
        Err(e) => return check_error(&e, FILE),
    };
    assert_eq!(
        map.data.len() as u64,
        u64::from(map.width) * u64::from(map.height)
    );
    if map.width > 0 && map.height > 0 {
        assert!(map.get(map.width - 1, map.height - 1).is_some());
    }
    assert!(map.get(map.width, 0).is_none() && map.get(0, map.height).is_none());
}
