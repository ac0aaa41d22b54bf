//! Errors of the training pipeline: one enum, naming the file, line and column (or the field)
//! wherever they are known.
use std::path::PathBuf;

use crate::arena::ArenaError;

/// Everything that can go wrong while simulating, reading recordings or building a training set.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum DatasetError {
    /// A file or directory could not be read, created or written.
    #[error("{}: {cause}", path.display())]
    Io {
        /// The file or directory.
        path: PathBuf,
        /// The I/O error.
        cause: std::io::Error,
    },
    /// The csv crate could not read a record (its message names the record and line).
    #[error("{}: {message}", path.display())]
    Csv {
        /// The recording.
        path: PathBuf,
        /// The csv crate's message.
        message: String,
    },
    /// A required column is absent from the header.
    #[error("{}: line 1: missing column `{column}` (the header is {header:?}; a recording needs frame,t_s,x_m,y_m,heading_rad,s00..)", path.display())]
    MissingColumn {
        /// The recording.
        path: PathBuf,
        /// The column that is missing.
        column: String,
        /// The header as read, comma-separated.
        header: String,
    },
    /// The recording's sensor columns do not match the arena's sensor array.
    #[error("{}: line 1: {found} sensor columns (s00..), but the arena {arena} has {expected} sensors", path.display())]
    SensorCount {
        /// The recording.
        path: PathBuf,
        /// Sensor columns in the header.
        found: usize,
        /// Sensors in the arena's array.
        expected: usize,
        /// The arena, as [`crate::arena::Arena::display_origin`] names it.
        arena: String,
    },
    /// A header name appears twice, or a sensor column name is out of sequence.
    #[error("{}: line 1: column {column}: {problem}", path.display())]
    BadHeader {
        /// The recording.
        path: PathBuf,
        /// 1-based column index.
        column: usize,
        /// What is wrong with it.
        problem: String,
    },
    /// A row with the wrong number of fields.
    #[error("{}: line {line}: {found} fields, expected {expected}", path.display())]
    FieldCount {
        /// The recording.
        path: PathBuf,
        /// 1-based line in the file (header = line 1).
        line: u64,
        /// Fields on that line.
        found: usize,
        /// Fields in the header.
        expected: usize,
    },
    /// A field that is not a finite number (or, for `frame`, not a whole number).
    #[error("{}: line {line}, column {column_index} `{column}`: {value:?} is not {expected}", path.display())]
    BadValue {
        /// The recording.
        path: PathBuf,
        /// 1-based line in the file (header = line 1).
        line: u64,
        /// 1-based column index.
        column_index: usize,
        /// The column's name.
        column: String,
        /// The offending field as text.
        value: String,
        /// What the field should be (`a finite number`, `a whole number`).
        expected: &'static str,
    },
    /// A finite value that cannot be: a voltage outside the sensor's 0..Vcc, a position
    /// outside the arena's field.
    #[error("{}: line {line}, column `{column}`: {value} is outside {range}", path.display())]
    OutOfRange {
        /// The recording.
        path: PathBuf,
        /// 1-based line in the file (header = line 1).
        line: u64,
        /// The column's name.
        column: String,
        /// The value.
        value: f64,
        /// What it should lie in, e.g. `0..5 V (the array's vcc_v)`.
        range: String,
    },
    /// Time (or the frame counter) does not increase from one row to the next.
    #[error("{}: line {line}, column `{column}`: {value} does not increase after {previous} (rows must be in time order, one per camera frame)", path.display())]
    NotMonotonic {
        /// The recording.
        path: PathBuf,
        /// 1-based line in the file (header = line 1).
        line: u64,
        /// `frame` or `t_s`.
        column: &'static str,
        /// The value on this line (a frame number, or a time in s).
        value: f64,
        /// The value on the line before.
        previous: f64,
    },
    /// The clock of a recording or an array record starts too late to be a time from the
    /// start of the record (a Unix time, say): the replayed odour would freeze at its first
    /// frame.
    #[error("{}: line {line}, column `t_s`: the clock starts at {value} s; a record's t_s counts seconds from its start (0 up to a day): subtract the first time from every row", path.display())]
    TimeOrigin {
        /// The file.
        path: PathBuf,
        /// 1-based line of the first row.
        line: u64,
        /// The first time, s.
        value: f64,
    },
    /// Two successive rows lie further apart in time than a camera or DAQ ever samples.
    #[error("{}: line {line}, column `t_s`: {step} s after the row before (at most {max} s between rows: a gap in the record, or a time in another unit)", path.display())]
    TimeStep {
        /// The file.
        path: PathBuf,
        /// 1-based line.
        line: u64,
        /// The step to this row, s.
        step: f64,
        /// The largest step accepted, s.
        max: f64,
    },
    /// An array record (or a recording) with a header but no rows.
    #[error("{}: no rows after the header: the record holds no frames", path.display())]
    NoRows {
        /// The file.
        path: PathBuf,
    },
    /// Too few frames for the four-step inputs of appendix B.
    #[error("{}: {frames} frames: at least {min} are needed", path.display())]
    TooShort {
        /// The recording.
        path: PathBuf,
        /// Frames in it.
        frames: usize,
        /// Frames needed.
        min: usize,
    },
    /// The arena has no `[sensor_array]` table.
    #[error("{}: field `sensor_array`: this arena has no sensor array (add a [sensor_array] table, see arenas/tunnel-open.toml)", path.display())]
    NoSensorArray {
        /// The arena, as [`crate::arena::Arena::display_origin`] names it.
        path: PathBuf,
    },
    /// A directory without recordings.
    #[error("{}: no recording (*.csv) found", path.display())]
    NoRecordings {
        /// The directory.
        path: PathBuf,
    },
    /// No trial reached the source: there is nothing to learn from.
    #[error(
        "none of the {trials} trials reached the source (no frame within the arena's success radius, {radius_m} m): no training rows"
    )]
    NoSuccessfulTrials {
        /// Trials (recordings) in all.
        trials: usize,
        /// The arena's success radius, m.
        radius_m: f64,
    },
    /// An option out of range.
    #[error("option `{field}`: {problem}")]
    InvalidOption {
        /// The option (e.g. `moths`, `moth`).
        field: &'static str,
        /// What is wrong with it.
        problem: String,
    },
    /// An arena error, passed through unchanged.
    #[error(transparent)]
    Arena(#[from] ArenaError),
}

impl DatasetError {
    /// The arena's sensor array, or [`DatasetError::NoSensorArray`] naming the arena: the one
    /// check of every step that needs the tunnel's array.
    pub(crate) fn require_array(
        arena: &crate::arena::Arena,
    ) -> Result<&crate::sensor::SensorArrayConfig, DatasetError> {
        arena
            .sensor_array
            .as_ref()
            .ok_or_else(|| DatasetError::NoSensorArray {
                path: arena.display_origin(),
            })
    }

    pub(crate) fn io(path: impl Into<PathBuf>, cause: std::io::Error) -> Self {
        DatasetError::Io {
            path: path.into(),
            cause,
        }
    }
}
