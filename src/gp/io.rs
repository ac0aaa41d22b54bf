//! Files of the GP engine: training and query CSVs, prediction CSVs, and the model file.
//!
//! CSVs have a header. Training: `c0,..,c{d-1},dx,dy` (the controller uses d = 4); queries:
//! `c0,..,c{d-1}` with the model's d; predictions: `mean_dx,std_dx,mean_dy,std_dy`.
//!
//! Model file (JSON, [`MODEL_FORMAT`] version [`MODEL_VERSION`]):
//! `format`, `version`, `input_dim`, `input_columns`, `output_columns`, `kernel_form`
//! (`"constant * rbf + white"`), `kernel` (`constant`, `length_scales`, `noise_level`: natural
//! units of the normalised outputs), `diagonal_alpha`, `normalize_y`, `y_mean`, `y_std`,
//! `log_marginal_likelihood`, `jitter`, `fit` (the optimiser report or null), `x_train` (N rows of
//! d inputs), `y_train` (N rows `[dx, dy]`). Prediction needs only the hyperparameters and the
//! training data: the factor is recomputed at load. Files of another format or version are
//! refused.
use std::io::Write;
use std::path::Path;

use serde::{Deserialize, Serialize};

use super::fit::{FitOptions, FitReport, TrainSet};
use super::kernel::{DIAGONAL_ALPHA, Kernel};
use super::model::{GpModel, Prediction};
use super::{GpError, N_OUTPUTS};

/// `format` field of a model file.
pub const MODEL_FORMAT: &str = "cpt-arena-gp";
/// The model-file version this build writes and reads.
pub const MODEL_VERSION: u64 = 1;
const KERNEL_FORM: &str = "constant * rbf + white";
const OUTPUTS: [&str; N_OUTPUTS] = ["dx", "dy"];

fn csv_err(path: &Path, e: csv::Error) -> GpError {
    GpError::Csv {
        path: path.to_path_buf(),
        message: crate::util::shorten_lines(&e.to_string()),
    }
}

fn input_names(d: usize) -> Vec<String> {
    (0..d).map(|k| format!("c{k}")).collect()
}

/// Reads a CSV of inputs (and outputs when `with_outputs`). `expected_d`: the input count the
/// caller needs (`None`: any, read from the header). Returns row-major values and d.
fn read_table(
    path: &Path,
    with_outputs: bool,
    expected_d: Option<usize>,
) -> Result<(Vec<f64>, usize, Vec<f64>), GpError> {
    let file = crate::util::open_input(path).map_err(|cause| GpError::Io {
        path: path.to_path_buf(),
        cause,
    })?;
    let mut rdr = csv::ReaderBuilder::new()
        .flexible(true)
        .trim(csv::Trim::All)
        .from_reader(std::io::BufReader::new(file));
    let header: Vec<String> = rdr
        .headers()
        .map_err(|e| csv_err(path, e))?
        .iter()
        .map(str::to_string)
        .collect();
    let n_out = if with_outputs { N_OUTPUTS } else { 0 };
    let d = header.len().saturating_sub(n_out);
    let mut expected = input_names(d);
    if with_outputs {
        expected.extend(OUTPUTS.iter().map(|s| s.to_string()));
    }
    let want_d = expected_d.unwrap_or(d.max(1));
    if d == 0 || header != expected || d != want_d {
        let mut names = input_names(want_d);
        if with_outputs {
            names.extend(OUTPUTS.iter().map(|s| s.to_string()));
        }
        return Err(GpError::Header {
            path: path.to_path_buf(),
            found: header.iter().map(|h| crate::util::excerpt(h)).collect(),
            expected: names.join(","),
        });
    }
    let width = d + n_out;
    let (mut x, mut y) = (Vec::new(), Vec::new());
    for rec in rdr.records() {
        let rec = rec.map_err(|e| csv_err(path, e))?;
        let line = rec.position().map_or(0, |p| p.line());
        if rec.len() != width {
            return Err(GpError::ColumnCount {
                path: path.to_path_buf(),
                line,
                found: rec.len(),
                expected: width,
            });
        }
        for (k, field) in rec.iter().enumerate() {
            let v: f64 = match field.parse() {
                Ok(v) if f64::is_finite(v) => v,
                _ => {
                    return Err(GpError::NotFinite {
                        path: Some(path.to_path_buf()),
                        line,
                        column: header[k].clone(),
                        value: crate::util::excerpt(field),
                    });
                }
            };
            if v.abs() > super::fit::MAX_ABS_VALUE {
                return Err(GpError::TooLarge {
                    path: Some(path.to_path_buf()),
                    line,
                    column: header[k].clone(),
                    value: v,
                    max: super::fit::MAX_ABS_VALUE,
                });
            }
            if k < d { x.push(v) } else { y.push(v) }
        }
    }
    Ok((x, d, y))
}

/// Reads a training CSV `c0..c{d-1},dx,dy`: row-major inputs, d, row-major outputs.
pub fn read_training_csv(path: &Path) -> Result<(Vec<f64>, usize, Vec<f64>), GpError> {
    read_table(path, true, None)
}

/// Reads a query CSV `c0..c{d-1}` with exactly `d` inputs: row-major inputs.
pub fn read_inputs_csv(path: &Path, d: usize) -> Result<Vec<f64>, GpError> {
    Ok(read_table(path, false, Some(d))?.0)
}

/// Writes `mean_dx,std_dx,mean_dy,std_dy`, one row per prediction (shortest round-trip floats).
pub fn write_predictions_csv<W: Write>(out: W, preds: &[Prediction]) -> std::io::Result<()> {
    let mut w = csv::Writer::from_writer(out);
    w.write_record(["mean_dx", "std_dx", "mean_dy", "std_dy"])?;
    for p in preds {
        w.write_record([
            format!("{:?}", p.mean[0]),
            format!("{:?}", p.std[0]),
            format!("{:?}", p.mean[1]),
            format!("{:?}", p.std[1]),
        ])?;
    }
    w.flush()
}

#[derive(Serialize, Deserialize)]
struct ModelFile {
    format: String,
    version: u64,
    input_dim: usize,
    input_columns: Vec<String>,
    output_columns: Vec<String>,
    kernel_form: String,
    kernel: Kernel,
    diagonal_alpha: f64,
    normalize_y: bool,
    y_mean: [f64; N_OUTPUTS],
    y_std: [f64; N_OUTPUTS],
    log_marginal_likelihood: f64,
    jitter: f64,
    fit: Option<FitReport>,
    x_train: Vec<Vec<f64>>,
    y_train: Vec<[f64; N_OUTPUTS]>,
}

/// The path (`kernel.constant`, `y_train[3][0]`) of the first `null` among a model file's
/// numbers (`fit`, whose report may leave fields out, is not searched).
fn first_null(value: &serde_json::Value) -> Option<String> {
    fn walk(v: &serde_json::Value, path: String) -> Option<String> {
        match v {
            serde_json::Value::Null => Some(path),
            serde_json::Value::Array(a) => a
                .iter()
                .enumerate()
                .find_map(|(i, x)| walk(x, format!("{path}[{i}]"))),
            serde_json::Value::Object(o) => {
                o.iter().find_map(|(k, x)| walk(x, format!("{path}.{k}")))
            }
            _ => None,
        }
    }
    let object = value.as_object()?;
    object
        .iter()
        .filter(|(k, _)| k.as_str() != "fit")
        .find_map(|(k, v)| walk(v, k.clone()))
}

impl GpModel {
    /// The model as JSON text (deterministic: the same model gives the same bytes).
    pub fn to_json(&self) -> String {
        let d = self.ts.d;
        let file = ModelFile {
            format: MODEL_FORMAT.into(),
            version: MODEL_VERSION,
            input_dim: d,
            input_columns: input_names(d),
            output_columns: OUTPUTS.iter().map(|s| s.to_string()).collect(),
            kernel_form: KERNEL_FORM.into(),
            kernel: self.kernel.clone(),
            diagonal_alpha: DIAGONAL_ALPHA,
            normalize_y: self.normalize_y,
            y_mean: self.ts.y_mean,
            y_std: self.ts.y_std,
            log_marginal_likelihood: self.lml,
            jitter: self.jitter,
            fit: self.report.clone(),
            x_train: self.ts.x.chunks_exact(d).map(<[f64]>::to_vec).collect(),
            y_train: self
                .ts
                .y
                .chunks_exact(N_OUTPUTS)
                .map(|r| [r[0], r[1]])
                .collect(),
        };
        let mut s = serde_json::to_string_pretty(&file).expect("model serialises");
        s.push('\n');
        s
    }

    /// Writes the model file. A model with a non-finite number (which JSON would write as
    /// `null`, a file no loader takes) is refused and nothing is written.
    pub fn save(&self, path: &Path) -> Result<(), GpError> {
        let k = &self.kernel;
        let numbers = [
            ("log_marginal_likelihood", self.lml),
            ("jitter", self.jitter),
            ("kernel.constant", k.constant),
            ("kernel.noise_level", k.noise_level),
            ("y_mean", self.ts.y_mean[0] + self.ts.y_mean[1]),
            ("y_std", self.ts.y_std[0] + self.ts.y_std[1]),
        ];
        let scales = k.length_scales.iter().map(|&v| ("kernel.length_scales", v));
        if let Some((field, v)) = numbers
            .into_iter()
            .chain(scales)
            .find(|(_, v)| !v.is_finite())
        {
            return Err(GpError::ModelFormat {
                path: path.to_path_buf(),
                message: format!(
                    "the fitted model's {field} is {v}: not written (the data overflow the fit)"
                ),
            });
        }
        crate::util::write_atomic(path, self.to_json().as_bytes()).map_err(|cause| GpError::Io {
            path: path.to_path_buf(),
            cause,
        })
    }

    /// Reads a model file written by [`Self::save`] and rebuilds the factor.
    pub fn load(path: &Path) -> Result<Self, GpError> {
        let text = crate::util::read_input(path).map_err(|cause| GpError::Io {
            path: path.to_path_buf(),
            cause,
        })?;
        Self::from_json(&text, path)
    }

    /// Parses model JSON; `path` is only used in error messages.
    pub fn from_json(text: &str, path: &Path) -> Result<Self, GpError> {
        let bad = |message: String| GpError::ModelFormat {
            path: path.to_path_buf(),
            message,
        };
        let value: serde_json::Value =
            serde_json::from_str(text).map_err(|e| bad(format!("not JSON: {e}")))?;
        let format = value.get("format").and_then(|v| v.as_str());
        if format != Some(MODEL_FORMAT) {
            return Err(bad(format!(
                "not a GP model file: \"format\" is {:?}, expected {MODEL_FORMAT:?}",
                value.get("format")
            )));
        }
        let version = value.get("version");
        if version.and_then(|v| v.as_u64()) != Some(MODEL_VERSION) {
            return Err(GpError::ModelVersion {
                path: path.to_path_buf(),
                found: version.map_or("missing".into(), |v| v.to_string()),
                supported: "1",
            });
        }
        if let Some(field) = first_null(&value) {
            return Err(bad(format!(
                "field {field} is null, not a number (JSON writes an overflowed number as null: refit the model)"
            )));
        }
        let file: ModelFile =
            serde_json::from_value(value).map_err(|e| bad(format!("invalid model: {e}")))?;
        if file.kernel_form != KERNEL_FORM || file.diagonal_alpha != DIAGONAL_ALPHA {
            return Err(bad(format!(
                "kernel {:?} with alpha {}: this build supports {KERNEL_FORM:?} with alpha {DIAGONAL_ALPHA}",
                file.kernel_form, file.diagonal_alpha
            )));
        }
        // A fit never leaves its bounds (L-BFGS-B clips to them): a hyperparameter beyond the
        // bounds its report records (or the default ones, for a model with none) is an edited
        // file, and one far beyond them predicts displacements of no physical size.
        let (lo, hi) = file
            .fit
            .as_ref()
            .map_or(FitOptions::default().bounds, |f| f.bounds);
        let k = &file.kernel;
        let named = [
            ("kernel.constant", k.constant),
            ("kernel.noise_level", k.noise_level),
        ]
        .into_iter()
        .chain(k.length_scales.iter().map(|&l| ("kernel.length_scales", l)));
        for (field, v) in named {
            // the bounds' own rounding through exp(ln(bound)) is inside
            if !(v >= lo * (1.0 - 1e-9) && v <= hi * (1.0 + 1e-9)) {
                return Err(bad(format!(
                    "{field} is {v:e}, outside the bounds {lo:e}..{hi:e} a fit keeps to (an edited file?); refit the model"
                )));
            }
        }
        let d = file.input_dim;
        if let Some((row, r)) = file.x_train.iter().enumerate().find(|(_, r)| r.len() != d) {
            return Err(bad(format!(
                "x_train row {row} has {} values, input_dim is {d}",
                r.len()
            )));
        }
        let x: Vec<f64> = file.x_train.concat();
        let y: Vec<f64> = file.y_train.as_flattened().to_vec();
        let in_file = |e: GpError| bad(e.to_string());
        let ts = TrainSet::new(x, d, y, file.normalize_y).map_err(in_file)?;
        if ts.y_mean != file.y_mean || ts.y_std != file.y_std {
            return Err(bad(
                "y_mean/y_std do not match the training outputs (edited file?)".into(),
            ));
        }
        GpModel::assemble(ts, file.kernel, file.fit, file.normalize_y).map_err(in_file)
    }
}
