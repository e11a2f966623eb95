//! The library's error type: every failure names what went wrong and, where there is one, the file.

use std::path::PathBuf;

/// Result with the library's [`Error`].
pub type Result<T, E = Error> = std::result::Result<T, E>;

/// Everything that can go wrong in the library.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A model name that is not in the registry.
    #[error("unknown camera model '{name}' (known: {known})")]
    UnknownModel {
        /// The name given.
        name: String,
        /// The registry's names.
        known: String,
    },
    /// A parameter vector of the wrong length for its model.
    #[error("model {model} takes {expected} parameters, got {got}")]
    ParamCount {
        /// The model's name.
        model: &'static str,
        /// How many it takes.
        expected: usize,
        /// How many were given.
        got: usize,
    },
    /// A parameter that is not a finite number.
    #[error("parameter {name} = {value} is not a finite number")]
    InvalidParam {
        /// The parameter's name.
        name: String,
        /// Its value.
        value: f64,
    },
    /// A board specification that cannot be used.
    #[error("invalid board '{spec}': {reason}")]
    InvalidBoard {
        /// What was given.
        spec: String,
        /// Why it cannot be used.
        reason: String,
    },
    /// An image that cannot be read or decoded.
    #[error("{}: {reason}", path.display())]
    Image {
        /// The file.
        path: PathBuf,
        /// Why it cannot be used.
        reason: String,
    },
    /// A file or folder that cannot be read or written.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The system's error.
        #[source]
        source: std::io::Error,
    },
    /// An input folder or file list with nothing usable in it.
    #[error("{}: {reason}", path.display())]
    NoInput {
        /// The folder or file.
        path: PathBuf,
        /// What is missing.
        reason: String,
    },
    /// A file whose content is malformed.
    #[error("{}: {reason}", path.display())]
    Parse {
        /// The file.
        path: PathBuf,
        /// What is wrong, with the line where known.
        reason: String,
    },
    /// A request that is inconsistent or out of range.
    #[error("{0}")]
    InvalidArgument(String),
    /// Fewer usable views than a calibration needs.
    #[error("only {usable} usable view(s), calibration needs at least {needed}{detail}")]
    TooFewViews {
        /// Views left after the unusable ones were set aside.
        usable: usize,
        /// The minimum.
        needed: usize,
        /// Why the other views were set aside (empty, or starting with "; ").
        detail: String,
    },
    /// Data from which the requested parameters cannot be determined (for example every view fronto-parallel).
    #[error("degenerate calibration data: {0}")]
    Degenerate(String),
    /// A parameter name that the camera model does not have.
    #[error("model {model} has no parameter '{name}' (its parameters: {known})")]
    UnknownParam {
        /// The name given.
        name: String,
        /// The model's name.
        model: &'static str,
        /// The model's parameter names.
        known: String,
    },
    /// A camera of a rig that cannot be calibrated on its own (no views, too few, degenerate...).
    #[error("camera {camera}: {source}")]
    RigCamera {
        /// The camera's name.
        camera: String,
        /// Why its calibration failed.
        #[source]
        source: Box<Error>,
    },
    /// Rig cameras that share no frame, directly or through other cameras, with camera 0.
    #[error(
        "the rig's co-observation graph is not connected: camera(s) {disconnected} share no board view \
             (directly or through other cameras) with camera(s) {connected}; check that frames are matched \
             across cameras (file names) and that the boards are seen by overlapping cameras"
    )]
    RigDisconnected {
        /// Names of the cameras not reached from camera 0.
        disconnected: String,
        /// Names of the cameras reached from camera 0 (camera 0 first).
        connected: String,
    },
    /// A camera whose model is not central (its rays have their own origins) given to an operation that needs one
    /// centre of projection (rectification, maps to a pinhole).
    #[error("{what} needs a central camera model: camera {camera} has model {model}, which is not central")]
    NotCentral {
        /// What could not be done.
        what: &'static str,
        /// The camera's name (or its role, such as "0" of a pair).
        camera: String,
        /// The camera's model.
        model: &'static str,
    },
    /// A stereo pair that cannot be rectified (baseline too short, no common field of view, ...).
    #[error("stereo rectification: {0}")]
    Rectification(String),
}

impl Error {
    /// An I/O error on a path.
    pub fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        Error::Io { path: path.into(), source }
    }
}
