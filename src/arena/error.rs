use std::path::PathBuf;

/// Why an arena could not be loaded. Every variant names the file; `Invalid` names the field.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ArenaError {
    /// The arena file could not be read.
    #[error("{}: cannot read the arena file: {cause}", path.display())]
    Io {
        /// The arena file.
        path: PathBuf,
        /// The I/O error from reading it.
        cause: std::io::Error,
    },
    /// The file is not valid TOML or does not have the arena's shape (unknown or missing keys,
    /// wrong types).
    #[error("{}: not a valid arena file: {message}", path.display())]
    Parse {
        /// The arena file.
        path: PathBuf,
        /// The TOML parser's message (it names the line and key).
        message: String,
    },
    /// The file parses, but a value is out of range or inconsistent with the rest of the arena.
    #[error("{}: field `{field}`: {problem}", path.display())]
    Invalid {
        /// The arena file.
        path: PathBuf,
        /// The offending field, as its TOML path (e.g. `source.x_m`).
        field: String,
        /// What is wrong with it.
        problem: String,
    },
}
