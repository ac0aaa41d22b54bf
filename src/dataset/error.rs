//! Errors of the training pipeline: one enum, naming the file, line and column (or the field)
//! wherever they are known.
use std::path::PathBuf;

use crate::arena::ArenaError;
use crate::gp::GpError;

/// Everything that can go wrong while simulating, reading recordings or building a training set.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum DatasetError {
    #[error("{}: {cause}", path.display())]
    Io {
        path: PathBuf,
        cause: std::io::Error,
    },
    /// The csv crate could not read a record (its message names the record and line).
    #[error("{}: {message}", path.display())]
    Csv { path: PathBuf, message: String },
    /// A required column is absent from the header.
    #[error("{}: line 1: missing column `{column}` (the header is {header:?}; a recording needs frame,t_s,x_m,y_m,heading_rad,s00..)", path.display())]
    MissingColumn {
        path: PathBuf,
        column: String,
        header: String,
    },
    /// The recording's sensor columns do not match the arena's sensor array.
    #[error("{}: line 1: {found} sensor columns (s00..), but the arena {arena} has {expected} sensors", path.display())]
    SensorCount {
        path: PathBuf,
        found: usize,
        expected: usize,
        arena: String,
    },
    /// A header name appears twice, or a sensor column name is out of sequence.
    #[error("{}: line 1: column {column}: {problem}", path.display())]
    BadHeader {
        path: PathBuf,
        column: usize,
        problem: String,
    },
    /// A row with the wrong number of fields.
    #[error("{}: line {line}: {found} fields, expected {expected}", path.display())]
    FieldCount {
        path: PathBuf,
        line: u64,
        found: usize,
        expected: usize,
    },
    /// A field that is not a finite number (or, for `frame`, not a whole number).
    #[error("{}: line {line}, column {column_index} `{column}`: {value:?} is not {expected}", path.display())]
    BadValue {
        path: PathBuf,
        line: u64,
        column_index: usize,
        column: String,
        value: String,
        expected: &'static str,
    },
    /// Time (or the frame counter) does not increase from one row to the next.
    #[error("{}: line {line}, column `{column}`: {value} does not increase after {previous} (rows must be in time order, one per camera frame)", path.display())]
    NotMonotonic {
        path: PathBuf,
        line: u64,
        column: &'static str,
        value: f64,
        previous: f64,
    },
    /// Too few frames for the four-step inputs of appendix B.
    #[error("{}: {frames} frames: at least {min} are needed", path.display())]
    TooShort {
        path: PathBuf,
        frames: usize,
        min: usize,
    },
    /// The arena has no `[sensor_array]` table.
    #[error("{}: field `sensor_array`: this arena has no sensor array (add a [sensor_array] table, see arenas/tunnel-open.toml)", path.display())]
    NoSensorArray { path: PathBuf },
    /// A directory without recordings.
    #[error("{}: no recording (*.csv) found", path.display())]
    NoRecordings { path: PathBuf },
    /// No trial reached the source: there is nothing to learn from.
    #[error("none of the {trials} trials reached the source: no training rows")]
    NoSuccessfulTrials { trials: usize },
    /// An option out of range.
    #[error("option `{field}`: {problem}")]
    InvalidOption {
        field: &'static str,
        problem: String,
    },
    #[error(transparent)]
    Arena(#[from] ArenaError),
    #[error(transparent)]
    Gp(#[from] GpError),
}

impl DatasetError {
    pub(crate) fn io(path: impl Into<PathBuf>, cause: std::io::Error) -> Self {
        DatasetError::Io {
            path: path.into(),
            cause,
        }
    }
}
