//! Errors of the GP engine: one enum, with the file, the field (column), the line and the value
//! wherever they are known.
use std::path::PathBuf;

/// Everything that can go wrong when reading data, fitting, predicting or persisting a GP.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum GpError {
    /// A file could not be opened, read or written.
    #[error("{path}: {cause}")]
    Io {
        path: PathBuf,
        cause: std::io::Error,
    },
    /// A CSV file is malformed (the csv crate's message carries the record and line).
    #[error("{path}: {message}")]
    Csv { path: PathBuf, message: String },
    /// The header does not name the expected columns.
    #[error("{path}: header {found:?}: expected {expected}")]
    Header {
        path: PathBuf,
        found: Vec<String>,
        expected: String,
    },
    /// A data row has the wrong number of fields.
    #[error("{path}: line {line}: {found} fields, expected {expected}")]
    ColumnCount {
        path: PathBuf,
        line: u64,
        found: usize,
        expected: usize,
    },
    /// A field is not a number, or is NaN or infinite.
    #[error("{}line {line}: column {column}: {value:?} is not a finite number", path_prefix(.path))]
    NotFinite {
        path: Option<PathBuf>,
        /// 1-based line in the file (header = line 1); for in-memory data, the 0-based row.
        line: u64,
        column: String,
        value: String,
    },
    /// Too few training rows to normalise the outputs and fit hyperparameters.
    #[error("{rows} training rows: at least {min} are needed")]
    TooFewRows { rows: usize, min: usize },
    /// An output column has zero variance: normalisation (MODELS.md section 7) is undefined and
    /// the likelihood has no maximum in the bounds.
    #[error("output column {column} is constant ({value}): nothing to learn")]
    ConstantOutput { column: String, value: f64 },
    /// Shapes that do not agree (inputs against outputs, a query against the model).
    #[error("dimension mismatch: {what}: got {found}, expected {expected}")]
    Dimension {
        what: &'static str,
        found: usize,
        expected: usize,
    },
    /// A fit option or hyperparameter outside its valid range.
    #[error("invalid {field}: {value}: {reason}")]
    InvalidOption {
        field: &'static str,
        value: String,
        reason: &'static str,
    },
    /// The kernel matrix stayed non positive definite even after the largest jitter.
    #[error(
        "kernel matrix not positive definite (N = {n}) even with jitter {jitter:e} on the diagonal"
    )]
    NotPositiveDefinite { n: usize, jitter: f64 },
    /// Every optimiser start failed.
    #[error("hyperparameter optimisation failed from every start: {message}")]
    Optimizer { message: String },
    /// A model file is not valid JSON or misses fields.
    #[error("{path}: {message}")]
    ModelFormat { path: PathBuf, message: String },
    /// A model file written by another (newer or unknown) format version.
    #[error(
        "{path}: model file format {found:?} is not supported (this build reads {supported:?}); \
         refit the model or use a newer cpt-arena"
    )]
    ModelVersion {
        path: PathBuf,
        found: String,
        supported: &'static str,
    },
}

fn path_prefix(path: &Option<PathBuf>) -> String {
    match path {
        Some(p) => format!("{}: ", p.display()),
        None => String::new(),
    }
}
