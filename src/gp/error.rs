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
        /// The file.
        path: PathBuf,
        /// The I/O error.
        cause: std::io::Error,
    },
    /// A CSV file is malformed (the csv crate's message carries the record and line).
    #[error("{path}: {message}")]
    Csv {
        /// The CSV file.
        path: PathBuf,
        /// The csv crate's message.
        message: String,
    },
    /// The header does not name the expected columns.
    #[error("{path}: header {found:?}: expected {expected}")]
    Header {
        /// The CSV file.
        path: PathBuf,
        /// The header's column names as read.
        found: Vec<String>,
        /// The expected names, comma-separated (`c0,c1,..` then `dx,dy` for training data).
        expected: String,
    },
    /// A data row has the wrong number of fields.
    #[error("{path}: line {line}: {found} fields, expected {expected}")]
    ColumnCount {
        /// The CSV file.
        path: PathBuf,
        /// 1-based line in the file (header = line 1).
        line: u64,
        /// Fields on that line.
        found: usize,
        /// Fields the header calls for.
        expected: usize,
    },
    /// A field is not a number, or is NaN or infinite.
    #[error("{}line {line}: column {column}: {value:?} is not a finite number", path_prefix(.path))]
    NotFinite {
        /// The CSV file; `None` for in-memory data.
        path: Option<PathBuf>,
        /// 1-based line in the file (header = line 1); for in-memory data, the 0-based row.
        line: u64,
        /// The column's name (`c0`.. for inputs, `dx` or `dy` for outputs).
        column: String,
        /// The offending value as text.
        value: String,
    },
    /// A finite value so large that normalising or fitting would overflow (its square, or a
    /// sum of squares, would be infinite).
    #[error("{}line {line}: column {column}: {value:e} is too large (|value| must be at most {max:e})", path_prefix(.path))]
    TooLarge {
        /// The CSV or model file; `None` for in-memory data.
        path: Option<PathBuf>,
        /// 1-based line in the file (header = line 1); for in-memory data, the 0-based row.
        line: u64,
        /// The column's name (`c0`.. for inputs, `dx` or `dy` for outputs).
        column: String,
        /// The value.
        value: f64,
        /// The largest magnitude accepted ([`crate::gp::MAX_ABS_VALUE`]).
        max: f64,
    },
    /// Too few training rows to normalise the outputs and fit hyperparameters.
    #[error("{rows} training rows: at least {min} are needed")]
    TooFewRows {
        /// Rows given.
        rows: usize,
        /// Rows needed.
        min: usize,
    },
    /// An output column has zero variance: normalisation (docs/MODELS.md section 7) is undefined and
    /// the likelihood has no maximum in the bounds.
    #[error("output column {column} is constant ({value}): nothing to learn")]
    ConstantOutput {
        /// The output column (`dx` or `dy`).
        column: String,
        /// Its (mean) value, m.
        value: f64,
    },
    /// Shapes that do not agree (inputs against outputs, a query against the model).
    #[error("dimension mismatch: {what}: got {found}, expected {expected}")]
    Dimension {
        /// What has the wrong size.
        what: &'static str,
        /// The size given.
        found: usize,
        /// The size needed.
        expected: usize,
    },
    /// A fit option or hyperparameter outside its valid range.
    #[error("invalid {field}: {value}: {reason}")]
    InvalidOption {
        /// The option or hyperparameter (e.g. `bounds`, `theta`).
        field: &'static str,
        /// Its value as text.
        value: String,
        /// The valid range, or why the value is refused.
        reason: &'static str,
    },
    /// The kernel matrix stayed non positive definite even after the largest jitter.
    #[error(
        "kernel matrix not positive definite (N = {n}) even with jitter {jitter:e} on the diagonal"
    )]
    NotPositiveDefinite {
        /// Number of training rows (K is N x N).
        n: usize,
        /// The largest jitter tried, as added to the diagonal (1e-4 times c + s).
        jitter: f64,
    },
    /// Every optimiser start failed.
    #[error("hyperparameter optimisation failed from every start: {message}")]
    Optimizer {
        /// What failed.
        message: String,
    },
    /// A matrix decomposition other than the Cholesky factorisation failed (the
    /// eigen-decomposition of K behind the fast variance path).
    #[error("{what} failed (N = {n}): {message}")]
    Decomposition {
        /// Which decomposition.
        what: &'static str,
        /// Number of training rows (K is N x N).
        n: usize,
        /// The linear-algebra library's report.
        message: String,
    },
    /// A model file is not valid JSON or misses fields.
    #[error("{path}: {message}")]
    ModelFormat {
        /// The model file.
        path: PathBuf,
        /// What is wrong with it.
        message: String,
    },
    /// A model file written by another (newer or unknown) format version.
    #[error(
        "{path}: model file format {found:?} is not supported (this build reads {supported:?}); \
         refit the model or use a newer cpt-arena"
    )]
    ModelVersion {
        /// The model file.
        path: PathBuf,
        /// The file's `version` field as text (`missing` when absent).
        found: String,
        /// The version this build reads.
        supported: &'static str,
    },
}

fn path_prefix(path: &Option<PathBuf>) -> String {
    match path {
        Some(p) => format!("{}: ", p.display()),
        None => String::new(),
    }
}
