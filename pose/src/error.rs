//! The crate's typed errors.

use std::path::PathBuf;

/// What can go wrong in `rigcal-pose`. A target that is not in an image is not an error: the estimators return
/// it as not found, with a warning.
#[derive(Debug, thiserror::Error)]
pub enum PoseError {
    /// An error of rigcal (loading the calibration file or an image, writing the report, a camera model).
    #[error(transparent)]
    Rigcal(#[from] rigcal::Error),
    /// A target file that cannot be read or is not a valid target.
    #[error("target file {path}: {message}")]
    Target {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// A calibration file whose camera cannot be chosen (several cameras and no name given).
    #[error("calibration file {path}: {message}")]
    CameraChoice {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// A camera model that is not central (the estimators intersect rays through one centre).
    #[error(
        "calibration file {path}: camera '{camera}' has a non-central model; the pose estimators need a central one"
    )]
    NonCentral {
        /// The file.
        path: PathBuf,
        /// The camera's name.
        camera: String,
    },
    /// An image whose size is not the calibrated camera's.
    #[error("image {image} is {width}x{height} but camera '{camera}' of {calib} is calibrated for {calib_width}x{calib_height}")]
    ImageSize {
        /// The image file.
        image: PathBuf,
        /// Its width.
        width: usize,
        /// Its height.
        height: usize,
        /// The calibration file.
        calib: PathBuf,
        /// The camera's name in it.
        camera: String,
        /// The calibrated width.
        calib_width: u32,
        /// The calibrated height.
        calib_height: u32,
    },
    /// Too few points for an ellipse fit (5 at least).
    #[error("ellipse fit: {0} points, at least 6 needed")]
    TooFewPoints(usize),
    /// The points' best conic is not an ellipse (a hyperbola, a parabola or a degenerate conic).
    #[error("ellipse fit: the points do not determine an ellipse")]
    NotAnEllipse,
    /// A conic that is not the image of a circle in front of the camera (not a real cone of one sign pattern).
    #[error("circle pose: the conic is not the image of a circle in front of the camera")]
    NotACircleImage,
    /// A report that cannot be written as JSON.
    #[error("report: {0}")]
    Json(#[from] serde_json::Error),
}

/// The crate's result type.
pub type Result<T> = std::result::Result<T, PoseError>;
