//! Calibration files made from calibrations (the format and its checks are [`crate::calibfile`]).

use crate::board::Board;
use crate::calib::rig::RigCalibration;
use crate::calib::Calibration;
use crate::calibfile::{CalibrationFile, CameraEntry, Provenance, RectificationEntry};
use crate::rectify::StereoRectification;

fn provenance(board: Option<&Board>, views_used: usize, views_total: usize, rms_px: f64) -> Provenance {
    Provenance::now(board, views_used, views_total, rms_px)
}

/// The file of a mono calibration: one camera named `name`, with standard deviations and provenance;
/// `views_without_board` images that gave no view count among the views given.
pub fn mono_file(cal: &Calibration, name: &str, board: Option<&Board>, views_without_board: usize) -> CalibrationFile {
    CalibrationFile::new(
        vec![CameraEntry::new(name, &cal.camera, Some(&cal.std), None)],
        provenance(board, cal.views_used(), cal.views.len() + views_without_board, cal.rms_px),
    )
}

/// The file of a rig calibration: every camera with its standard deviations and `cam_from_rig`, the pairs'
/// rectifications (`rects[i]` of `cal.pairs[i]`, `None` for a pair not rectified) and `images` images given.
pub fn rig_file(
    cal: &RigCalibration,
    board: &Board,
    images: usize,
    rects: &[Option<&StereoRectification>],
) -> CalibrationFile {
    CalibrationFile {
        rigcal_calibration: crate::calibfile::SCHEMA_VERSION,
        cameras: cal
            .cameras
            .iter()
            .map(|c| {
                let mut e = CameraEntry::new(&c.name, &c.camera, Some(&c.std), Some(&c.cam_from_rig));
                e.housing = c.port.as_ref().map(crate::camera::housing::HousingEntry::of);
                e
            })
            .collect(),
        provenance: provenance(Some(board), cal.cameras.iter().map(|c| c.frames_used).sum(), images, cal.rms_px),
        rectification: cal
            .pairs
            .iter()
            .zip(rects)
            .filter_map(|(p, r)| {
                r.map(|rect| RectificationEntry::new(&cal.cameras[p.a].name, &cal.cameras[p.b].name, rect))
            })
            .collect(),
        transforms: Vec::new(),
    }
}
