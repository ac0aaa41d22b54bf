use std::path::PathBuf;

/// Why a robot could not be loaded. Every variant names the file; `Invalid` names the field and
/// `NotMecanum` says what the URDF lacks.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum RobotError {
    #[error("{}: cannot read the robot file: {cause}", path.display())]
    Io {
        path: PathBuf,
        cause: std::io::Error,
    },
    #[error("{}: not a valid URDF file: {message}", path.display())]
    Urdf { path: PathBuf, message: String },
    #[error("{}: not a valid robot TOML file: {message}", path.display())]
    Toml { path: PathBuf, message: String },
    #[error("{}: field `{field}`: {problem}", path.display())]
    Invalid {
        path: PathBuf,
        field: String,
        problem: String,
    },
    #[error("{}: {element}: {problem}", path.display())]
    UrdfInvalid {
        path: PathBuf,
        element: String,
        problem: String,
    },
    #[error("{}: cannot make a Mecanum robot: {missing}", path.display())]
    NotMecanum { path: PathBuf, missing: String },
}
