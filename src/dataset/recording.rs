//! Recordings: what the wind tunnel's camera and sensor array saw during one trial.
//!
//! # Recording CSV format
//!
//! One file per trial, UTF-8, comma-separated, one header line, then one row per camera frame
//! (the paper's camera runs at 15 Hz), in time order:
//!
//! | column | unit | meaning |
//! |---|---|---|
//! | `frame` | - | camera frame number, a whole number that increases from row to row (gaps allowed) |
//! | `t_s` | s | time of the frame since the start of the trial; strictly increasing |
//! | `x_m` | m | position of the moth (its body centre) in the arena (world) frame |
//! | `y_m` | m | as `x_m` |
//! | `heading_rad` | rad | heading of the moth, counter-clockwise from +x (informative: not used by the pipeline) |
//! | `s00` .. `s26` | V | the array's sensor voltages at that frame (latest 100 Hz sample), one column per sensor |
//!
//! Sensor columns are numbered as the arena's `[sensor_array]` lists them: x-major, y inner
//! (`s00 = (x_m[0], y_m[0])`, `s01 = (x_m[0], y_m[1])`, ...); a recording must have exactly as
//! many as the arena has sensors, named `s00` up without gaps (`s000` from 100 sensors on). The
//! columns may come in any order; other columns are ignored. Positions are in the arena's
//! world frame, the pipeline turns them into the wind frame. Frames are assumed to be evenly
//! spaced (appendix B takes steps of one frame). A trial succeeded when a frame lies within the
//! arena's `success_radius_m` of the source: a recording that ends there is a success, one that
//! never gets there a failure.
//!
//! The synthetic pipeline writes beside each CSV a JSON file of the same stem with the arena
//! (name, path, SHA-256), the seeds and the moth's parameters that made it; it is informative
//! and not needed to build a training set.
use std::path::Path;

use super::DatasetError;

/// The required non-sensor columns, in the order the writer puts them.
pub const BASE_COLUMNS: [&str; 5] = ["frame", "t_s", "x_m", "y_m", "heading_rad"];

/// One trial's frames, column by column (SI units: s, m, rad, V).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Recording {
    /// Camera frame number of each frame (strictly increasing in a file that was read).
    pub frame: Vec<u64>,
    /// Time of each frame since the start of the trial, s (strictly increasing in a file that
    /// was read).
    pub t_s: Vec<f64>,
    /// x of the moth's body centre in the arena's world frame, m.
    pub x_m: Vec<f64>,
    /// y of the moth's body centre in the arena's world frame, m.
    pub y_m: Vec<f64>,
    /// Heading of the moth, rad, counter-clockwise from +x (informative: the pipeline does not
    /// use it).
    pub heading_rad: Vec<f64>,
    /// Frames x sensors, row-major, volts.
    pub volts: Vec<f64>,
    /// Sensors per frame: the length of each row of `volts`.
    pub n_sensors: usize,
}

/// Sensor column names for `n` sensors: `s00..` (three digits from 100 sensors on).
pub fn sensor_columns(n: usize) -> Vec<String> {
    let width = if n > 100 { 3 } else { 2 };
    (0..n).map(|i| format!("s{i:0width$}")).collect()
}

impl Recording {
    /// An empty recording of `n_sensors` sensors.
    pub fn new(n_sensors: usize) -> Self {
        Recording {
            n_sensors,
            ..Default::default()
        }
    }

    /// Number of frames.
    pub fn len(&self) -> usize {
        self.t_s.len()
    }

    /// True when the recording has no frames.
    pub fn is_empty(&self) -> bool {
        self.t_s.is_empty()
    }

    /// Appends a frame.
    pub fn push(&mut self, frame: u64, t_s: f64, pose: (f64, f64, f64), volts: &[f64]) {
        debug_assert_eq!(volts.len(), self.n_sensors);
        self.frame.push(frame);
        self.t_s.push(t_s);
        self.x_m.push(pose.0);
        self.y_m.push(pose.1);
        self.heading_rad.push(pose.2);
        self.volts.extend_from_slice(volts);
    }

    /// The sensor voltages of frame `i`.
    pub fn frame_volts(&self, i: usize) -> &[f64] {
        &self.volts[i * self.n_sensors..(i + 1) * self.n_sensors]
    }

    /// The recording as CSV text (deterministic). Positions to 1 um, time to 0.1 ms, headings to
    /// 1 urad; voltages exactly (shortest representation that reads back to the same value).
    pub fn to_csv(&self) -> String {
        let mut csv = crate::util::CsvText::new(
            BASE_COLUMNS
                .iter()
                .map(|c| c.to_string())
                .chain(sensor_columns(self.n_sensors)),
        );
        for i in 0..self.len() {
            let base = [
                self.frame[i].to_string(),
                format!("{:.4}", self.t_s[i]),
                format!("{:.6}", self.x_m[i]),
                format!("{:.6}", self.y_m[i]),
                format!("{:.6}", self.heading_rad[i]),
            ];
            csv.row(
                base.into_iter()
                    .chain(self.frame_volts(i).iter().map(f64::to_string)),
            );
        }
        csv.into_string()
    }

    /// Writes [`Self::to_csv`] to `path`.
    pub fn write_csv(&self, path: &Path) -> Result<(), DatasetError> {
        write_text(path, &self.to_csv())
    }

    /// Reads a recording in the format above and checks it against an array of
    /// `expected_sensors` sensors (`arena` names it in errors).
    pub fn read_csv(
        path: &Path,
        expected_sensors: usize,
        arena: &str,
    ) -> Result<Recording, DatasetError> {
        let text = crate::util::read_input(path).map_err(|e| DatasetError::io(path, e))?;
        Self::parse_csv(&text, path, expected_sensors, arena)
    }

    /// [`Self::read_csv`] from text; `path` names it in errors.
    pub fn parse_csv(
        text: &str,
        path: &Path,
        expected_sensors: usize,
        arena: &str,
    ) -> Result<Recording, DatasetError> {
        let mut rec = Recording::new(expected_sensors);
        parse_rows(
            text,
            path,
            expected_sensors,
            arena,
            Layout::Trial,
            |frame, t, pose, volts| rec.push(frame, t, pose.unwrap_or_default(), volts),
        )?;
        Ok(rec)
    }
}

/// Checks that every voltage of a file read from `path` lies in 0..Vcc of the arena's array
/// (`frames` x `n_sensors`, row-major, one row per line after the header).
fn check_volts(
    path: &Path,
    volts: &[f64],
    n_sensors: usize,
    arena: &crate::arena::Arena,
) -> Result<(), DatasetError> {
    let Some(array) = &arena.sensor_array else {
        return Ok(());
    };
    // The divider never exceeds the sensor's supply; the ADC's own noise may read a little
    // above it (an ADC whose span is wider than the supply, such as the array's DAQ).
    let vcc = array.sensor.vcc_v;
    let top = vcc + 6.0 * array.sensor.noise_v + array.sensor.lsb_v();
    match volts.iter().position(|v| !(0.0..=top).contains(v)) {
        None => Ok(()),
        Some(i) => Err(DatasetError::OutOfRange {
            path: path.to_path_buf(),
            line: (i / n_sensors.max(1)) as u64 + 2,
            column: format!("s{:02}", i % n_sensors.max(1)),
            value: volts[i],
            range: format!("0..{vcc} V (the sensor's supply, [sensor_array.sensor] vcc_v)"),
        }),
    }
}

impl Recording {
    /// Checks what parsing cannot: every voltage lies in 0..Vcc of the arena's sensors and every
    /// position inside the arena's field; the error names the file, the line and the column.
    pub fn check_against(
        &self,
        path: &Path,
        arena: &crate::arena::Arena,
    ) -> Result<(), DatasetError> {
        check_volts(path, &self.volts, self.n_sensors, arena)?;
        let f = &arena.field;
        for (i, (&x, &y)) in self.x_m.iter().zip(&self.y_m).enumerate() {
            let (column, value, lo, hi) = if !(f.x_min_m..=f.x_max_m).contains(&x) {
                ("x_m", x, f.x_min_m, f.x_max_m)
            } else if !(f.y_min_m..=f.y_max_m).contains(&y) {
                ("y_m", y, f.y_min_m, f.y_max_m)
            } else {
                continue;
            };
            return Err(DatasetError::OutOfRange {
                path: path.to_path_buf(),
                line: i as u64 + 2,
                column: column.into(),
                value,
                range: format!("the field of {} ({lo}..{hi} m)", arena.name),
            });
        }
        Ok(())
    }
}

impl ArrayRecord {
    /// Checks that every voltage lies in 0..Vcc of the arena's sensors (see
    /// [`Recording::check_against`]).
    pub fn check_against(
        &self,
        path: &Path,
        arena: &crate::arena::Arena,
    ) -> Result<(), DatasetError> {
        check_volts(path, &self.volts, self.n_sensors, arena)
    }
}

/// Writes a recording's or a record's CSV text to `path` atomically.
fn write_text(path: &Path, text: &str) -> Result<(), DatasetError> {
    crate::util::write_atomic(path, text.as_bytes()).map_err(|e| DatasetError::io(path, e))
}

/// Which columns a file of this format has besides the sensors.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Layout {
    /// A trial: `frame, t_s, x_m, y_m, heading_rad` ([`BASE_COLUMNS`]).
    Trial,
    /// The array alone: `frame, t_s` ([`ArrayRecord`]).
    Array,
}

impl Layout {
    fn base_columns(self) -> &'static [&'static str] {
        match self {
            Layout::Trial => &BASE_COLUMNS,
            Layout::Array => &BASE_COLUMNS[..2],
        }
    }
}

/// Parses the rows of a recording or an array record, checking the header, the sensor count,
/// every value and the order of frames and times; hands each row to `row` (the pose is None in
/// [`Layout::Array`]).
fn parse_rows(
    text: &str,
    path: &Path,
    expected_sensors: usize,
    arena: &str,
    layout: Layout,
    mut row: impl FnMut(u64, f64, Option<(f64, f64, f64)>, &[f64]),
) -> Result<(), DatasetError> {
    let csv_err = |e: csv::Error| DatasetError::Csv {
        path: path.to_path_buf(),
        message: crate::util::shorten_lines(&e.to_string()),
    };
    let mut rdr = csv::ReaderBuilder::new()
        .flexible(true)
        .trim(csv::Trim::All)
        .from_reader(text.as_bytes());
    let header: Vec<String> = rdr
        .headers()
        .map_err(csv_err)?
        .iter()
        .map(str::to_string)
        .collect();
    for (i, h) in header.iter().enumerate() {
        if header[..i].contains(h) {
            return Err(DatasetError::BadHeader {
                path: path.to_path_buf(),
                column: i + 1,
                problem: format!("`{}` appears twice", crate::util::excerpt(h)),
            });
        }
    }
    let find = |name: &str| -> Result<usize, DatasetError> {
        header
            .iter()
            .position(|h| h == name)
            .ok_or_else(|| DatasetError::MissingColumn {
                path: path.to_path_buf(),
                column: name.to_string(),
                header: crate::util::excerpt(&header.join(",")),
            })
    };
    let base: Vec<usize> = layout
        .base_columns()
        .iter()
        .map(|c| find(c))
        .collect::<Result<_, _>>()?;
    let is_sensor =
        |h: &str| h.len() > 1 && h.starts_with('s') && h[1..].bytes().all(|b| b.is_ascii_digit());
    let found = header.iter().filter(|h| is_sensor(h)).count();
    if found != expected_sensors {
        return Err(DatasetError::SensorCount {
            path: path.to_path_buf(),
            found,
            expected: expected_sensors,
            arena: arena.to_string(),
        });
    }
    let sensors: Vec<usize> = sensor_columns(expected_sensors)
        .iter()
        .map(|c| find(c))
        .collect::<Result<_, _>>()?;

    let mut last: Option<(u64, f64)> = None;
    let mut row_volts = vec![0.0; expected_sensors];
    for r in rdr.records() {
        let r = r.map_err(csv_err)?;
        let line = r.position().map_or(0, |p| p.line());
        if r.len() != header.len() {
            return Err(DatasetError::FieldCount {
                path: path.to_path_buf(),
                line,
                found: r.len(),
                expected: header.len(),
            });
        }
        let num = |k: usize| -> Result<f64, DatasetError> {
            match r[k].parse::<f64>() {
                Ok(v) if v.is_finite() => Ok(v),
                _ => Err(DatasetError::BadValue {
                    path: path.to_path_buf(),
                    line,
                    column_index: k + 1,
                    column: header[k].clone(),
                    value: crate::util::excerpt(&r[k]),
                    expected: "a finite number",
                }),
            }
        };
        let frame: u64 = r[base[0]].parse().map_err(|_| DatasetError::BadValue {
            path: path.to_path_buf(),
            line,
            column_index: base[0] + 1,
            column: "frame".into(),
            value: crate::util::excerpt(&r[base[0]]),
            expected: "a whole number",
        })?;
        let t = num(base[1])?;
        // An array record is replayed on the trial's clock: its own must start near 0 and
        // step like a sampler's.
        let array = matches!(layout, Layout::Array);
        if array && last.is_none() && !(0.0..MAX_TIME_ORIGIN_S).contains(&t) {
            return Err(DatasetError::TimeOrigin {
                path: path.to_path_buf(),
                line,
                value: t,
            });
        }
        if let Some((_, pt)) = last
            && array
            && t - pt > MAX_TIME_STEP_S
        {
            return Err(DatasetError::TimeStep {
                path: path.to_path_buf(),
                line,
                step: t - pt,
                max: MAX_TIME_STEP_S,
            });
        }
        if let Some((pf, pt)) = last {
            if frame <= pf {
                return Err(DatasetError::NotMonotonic {
                    path: path.to_path_buf(),
                    line,
                    column: "frame",
                    value: frame as f64,
                    previous: pf as f64,
                });
            }
            if t <= pt {
                return Err(DatasetError::NotMonotonic {
                    path: path.to_path_buf(),
                    line,
                    column: "t_s",
                    value: t,
                    previous: pt,
                });
            }
        }
        let pose = match layout {
            Layout::Trial => Some((num(base[2])?, num(base[3])?, num(base[4])?)),
            Layout::Array => None,
        };
        for (v, &k) in row_volts.iter_mut().zip(&sensors) {
            *v = num(k)?;
        }
        last = Some((frame, t));
        row(frame, t, pose, &row_volts);
    }
    if last.is_none() && matches!(layout, Layout::Array) {
        return Err(DatasetError::NoRows {
            path: path.to_path_buf(),
        });
    }
    Ok(())
}

/// The latest first time a record's clock may start at, s: a day. A record's `t_s` counts from
/// its start; a Unix time (about 1.7e9 s) is refused.
pub const MAX_TIME_ORIGIN_S: f64 = 86_400.0;

/// The largest step between two rows of a record, s: no camera or DAQ of a plume experiment
/// samples less often than every 10 s.
pub const MAX_TIME_STEP_S: f64 = 10.0;

/// What the array alone recorded: its sensors' voltages at every camera frame, without a moth
/// (the odour record that the paper's simulation experiment replays, section 5.1).
///
/// # Array record CSV format
///
/// As a recording, without the moth's columns: one header line `frame,t_s,s00,s01,...`, then one
/// row per camera frame in time order; `frame` a whole number that increases, `t_s` (s) strictly
/// increasing, `s00..` the voltages (V) of the arena's replay array (`[sensor_array]` with its
/// rows under the walls, [`crate::sensor::SensorArrayConfig::with_wall_rows`]), numbered x-major,
/// y inner. Voltages are written exactly (shortest representation that reads back to the same
/// value), so a record replays from its file as from memory.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ArrayRecord {
    /// Camera frame number of each frame.
    pub frame: Vec<u64>,
    /// Time of each frame since the start, s.
    pub t_s: Vec<f64>,
    /// Frames x sensors, row-major, volts.
    pub volts: Vec<f64>,
    /// Sensors per frame.
    pub n_sensors: usize,
}

impl ArrayRecord {
    /// An empty record of `n_sensors` sensors.
    pub fn new(n_sensors: usize) -> Self {
        ArrayRecord {
            n_sensors,
            ..Default::default()
        }
    }

    /// Number of frames.
    pub fn len(&self) -> usize {
        self.t_s.len()
    }

    /// True when there is no frame.
    pub fn is_empty(&self) -> bool {
        self.t_s.is_empty()
    }

    /// Appends one frame.
    pub fn push(&mut self, frame: u64, t_s: f64, volts: &[f64]) {
        self.frame.push(frame);
        self.t_s.push(t_s);
        self.volts.extend_from_slice(volts);
    }

    /// The sensors' voltages at frame `i`.
    pub fn frame_volts(&self, i: usize) -> &[f64] {
        &self.volts[i * self.n_sensors..(i + 1) * self.n_sensors]
    }

    /// The record as CSV text (deterministic): time to 0.1 ms, voltages exactly.
    pub fn to_csv(&self) -> String {
        let mut csv = crate::util::CsvText::new(
            BASE_COLUMNS[..2]
                .iter()
                .map(|c| c.to_string())
                .chain(sensor_columns(self.n_sensors)),
        );
        for i in 0..self.len() {
            let base = [self.frame[i].to_string(), format!("{:.4}", self.t_s[i])];
            csv.row(
                base.into_iter()
                    .chain(self.frame_volts(i).iter().map(f64::to_string)),
            );
        }
        csv.into_string()
    }

    /// Writes [`Self::to_csv`] to `path`.
    pub fn write_csv(&self, path: &Path) -> Result<(), DatasetError> {
        write_text(path, &self.to_csv())
    }

    /// Reads an array record and checks it against an array of `expected_sensors` sensors
    /// (`arena` names it in errors).
    pub fn read_csv(
        path: &Path,
        expected_sensors: usize,
        arena: &str,
    ) -> Result<ArrayRecord, DatasetError> {
        let text = crate::util::read_input(path).map_err(|e| DatasetError::io(path, e))?;
        ArrayRecord::parse_csv(&text, path, expected_sensors, arena)
    }

    /// Parses an array record's text as [`ArrayRecord::read_csv`] reads it (`path` names it in
    /// errors).
    ///
    /// # Errors
    /// As [`ArrayRecord::read_csv`], but for the file's reading.
    pub fn parse_csv(
        text: &str,
        path: &Path,
        expected_sensors: usize,
        arena: &str,
    ) -> Result<ArrayRecord, DatasetError> {
        let mut rec = ArrayRecord::new(expected_sensors);
        parse_rows(
            text,
            path,
            expected_sensors,
            arena,
            Layout::Array,
            |frame, t, _, volts| rec.push(frame, t, volts),
        )?;
        Ok(rec)
    }
}
