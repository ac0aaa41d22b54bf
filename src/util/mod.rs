//! Small shared helpers: content hashes of input files, atomic writes, the output-directory
//! probe and CSV text. Seeds are derived in [`crate::seeds`].
use std::path::Path;

use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};

/// An input file and the SHA-256 of its bytes, as recorded beside every result.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct InputFile {
    /// The path as it was given (not canonicalised).
    pub path: String,
    /// SHA-256 of the file's bytes, 64 lower-case hex digits.
    pub sha256: String,
}

impl InputFile {
    /// Reads and hashes `path`.
    pub fn hash(path: &Path) -> std::io::Result<InputFile> {
        let mut bytes = Vec::new();
        std::io::Read::read_to_end(&mut open_input(path)?, &mut bytes)?;
        Ok(InputFile {
            path: path.display().to_string(),
            sha256: sha256_hex(&bytes),
        })
    }
}

/// A name that reports, file names and SVG text can carry: not empty, at most 200 characters,
/// and no control characters (a newline or an escape code breaks the SVG and the tables).
pub fn check_name(name: &str) -> Result<(), String> {
    if name.trim().is_empty() {
        return Err("must not be empty".into());
    }
    if name.chars().count() > 200 {
        return Err(format!("{} characters: at most 200", name.chars().count()));
    }
    match name.chars().find(|c| c.is_control()) {
        Some(c) => Err(format!(
            "{} contains the control character {c:?}",
            quote_excerpt(name)
        )),
        None => Ok(()),
    }
}

/// Input text for a message, cut to its first [`EXCERPT_CHARS`] characters (with the total
/// length said) so that a 200 kB field is never echoed whole, and on one line: a control
/// character (a line break, a carriage return, a tab) is written as its escape (`\n`).
pub fn excerpt(text: &str) -> String {
    let n = text.chars().count();
    if n <= EXCERPT_CHARS {
        one_line(text)
    } else {
        let head: String = text.chars().take(EXCERPT_CHARS).collect();
        format!("{}... ({n} characters)", one_line(&head))
    }
}

/// `text` with every control character written as its escape (`\n`, `\r`, `\t`,
/// `\u{1b}`): a message that quotes it stays one line.
pub fn one_line(text: &str) -> String {
    if !text.chars().any(char::is_control) {
        return text.to_string();
    }
    text.chars()
        .map(|c| {
            if c.is_control() {
                c.escape_default().to_string()
            } else {
                c.to_string()
            }
        })
        .collect()
}

/// [`excerpt`], quoted.
pub fn quote_excerpt(text: &str) -> String {
    format!("{:?}", excerpt(text))
}

/// A parser's message (which may quote the offending line of the input) with every line cut
/// to [`MESSAGE_LINE_CHARS`] characters.
pub fn shorten_lines(message: &str) -> String {
    shorten_lines_to(message, MESSAGE_LINE_CHARS)
}

/// `message` with every line longer than `max` characters cut to `max`, the total said.
pub fn shorten_lines_to(message: &str, max: usize) -> String {
    message
        .trim_end()
        .lines()
        .map(|line| {
            let n = line.chars().count();
            if n <= max {
                line.to_string()
            } else {
                let head: String = line.chars().take(max).collect();
                format!("{head}... ({n} characters)")
            }
        })
        .collect::<Vec<_>>()
        .join("\n")
}

/// The longest line of a parser's message that [`shorten_lines`] keeps.
pub const MESSAGE_LINE_CHARS: usize = 200;

/// How much of an input [`excerpt`] keeps.
pub const EXCERPT_CHARS: usize = 60;

/// Lower-case hex SHA-256 of bytes.
pub fn sha256_hex(bytes: &[u8]) -> String {
    let digest = Sha256::digest(bytes);
    digest.iter().map(|b| format!("{b:02x}")).collect()
}

/// What kind of file system object `file_type` is, for messages: `a directory`, `a FIFO`, ...
fn kind_of(file_type: std::fs::FileType) -> &'static str {
    use std::os::unix::fs::FileTypeExt;
    if file_type.is_file() {
        "a regular file"
    } else if file_type.is_dir() {
        "a directory"
    } else if file_type.is_fifo() {
        "a FIFO"
    } else if file_type.is_char_device() {
        "a character device"
    } else if file_type.is_block_device() {
        "a block device"
    } else if file_type.is_socket() {
        "a socket"
    } else {
        "neither a file nor a directory"
    }
}

/// An error unless `path` (followed through symlinks) is a regular file: `is a FIFO, not a
/// regular file`. Looking at the metadata never blocks, where opening a FIFO without a writer
/// would wait for ever and reading a device such as /dev/zero would never end.
fn require_regular(metadata: &std::fs::Metadata) -> std::io::Result<()> {
    if metadata.is_file() {
        return Ok(());
    }
    Err(std::io::Error::new(
        std::io::ErrorKind::InvalidInput,
        format!("is {}, not a regular file", kind_of(metadata.file_type())),
    ))
}

/// Opens an input file for reading, refusing anything but a regular file (a directory, a FIFO,
/// a device, a socket) before opening it, so no input can hang or never end. Inputs are read
/// once to parse and once to hash, which a FIFO could not give twice. Every input of the
/// library is opened through here or [`read_input`].
pub fn open_input(path: &Path) -> std::io::Result<std::fs::File> {
    require_regular(&std::fs::metadata(path)?)?;
    std::fs::File::open(path)
}

/// [`open_input`], read whole as UTF-8 text.
pub fn read_input(path: &Path) -> std::io::Result<String> {
    let mut text = String::new();
    std::io::Read::read_to_string(&mut open_input(path)?, &mut text)?;
    Ok(text)
}

/// An error if `path` exists (followed through symlinks) and is not a regular file: an output
/// file is never written over a device, a FIFO or a directory, nor over a symlink to one.
pub fn check_output_file(path: &Path) -> std::io::Result<()> {
    match std::fs::metadata(path) {
        Ok(m) => require_regular(&m)
            .map_err(|e| std::io::Error::new(e.kind(), format!("{e}; it is left untouched"))),
        Err(_) => Ok(()),
    }
}

/// Writes `bytes` to `path` atomically: a temporary file in the same directory, then a rename,
/// so a reader never sees half a file and an interrupted run leaves the old one intact.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let dir = path
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "out".into());
    check_output_file(path)?;
    let tmp = dir.join(format!(".{name}.tmp{}", std::process::id()));
    std::fs::write(&tmp, bytes)?;
    std::fs::rename(&tmp, path).inspect_err(|_| {
        let _ = std::fs::remove_file(&tmp);
    })
}

/// A result file that could not be written.
#[derive(Debug, thiserror::Error)]
#[error("cannot write {}", path.display())]
pub struct WriteError {
    /// The file.
    pub path: std::path::PathBuf,
    /// The operating system's error.
    #[source]
    pub cause: std::io::Error,
}

/// [`write_atomic`], with the file named in the error.
pub fn write_result(path: &Path, bytes: &[u8]) -> Result<(), WriteError> {
    write_atomic(path, bytes).map_err(|cause| WriteError {
        path: path.to_path_buf(),
        cause,
    })
}

/// The most bytes [`probe_output_dir`] writes to check for free space (larger outputs are
/// checked up to this much: enough to catch a full disk, cheap enough to run every time).
pub const PROBE_MAX_BYTES: u64 = 16 << 20;

/// Checks, before any work starts, that results can be written to `dir`: creates it if needed,
/// then writes, flushes and removes a probe file of `expected_bytes` (at most
/// [`PROBE_MAX_BYTES`]), so a missing permission, a read-only file system or a full disk is
/// reported now and not after hours of trials. The error names the directory and the cause.
pub fn probe_output_dir(dir: &Path, expected_bytes: u64) -> Result<(), OutputDirError> {
    use std::io::Write;
    let fail = |what: &str, cause: std::io::Error| OutputDirError {
        what: "directory",
        dir: dir.to_path_buf(),
        problem: format!("{what}: {cause}"),
    };
    refuse_existing(dir, "directory")?;
    std::fs::create_dir_all(dir).map_err(|e| fail("cannot create it", e))?;
    let probe = dir.join(format!(".cpt-arena-probe{}", std::process::id()));
    let result = (|| {
        let mut f =
            std::fs::File::create(&probe).map_err(|e| fail("cannot write a file in it", e))?;
        let chunk = vec![b'\n'; 1 << 16];
        let mut left = expected_bytes.clamp(1, PROBE_MAX_BYTES);
        while left > 0 {
            let n = left.min(chunk.len() as u64) as usize;
            f.write_all(&chunk[..n]).map_err(|e| {
                fail(
                    &format!(
                        "cannot write {} of output (the expected size) in it",
                        human_bytes(expected_bytes.clamp(1, PROBE_MAX_BYTES))
                    ),
                    e,
                )
            })?;
            left -= n as u64;
        }
        f.sync_all()
            .map_err(|e| fail("cannot flush a file in it", e))
    })();
    let _ = std::fs::remove_file(&probe);
    result
}

/// An error when the output `path` exists (followed through symlinks) and is not what it
/// should be (`what`: a `directory`, or a regular `file`): it is left untouched.
fn refuse_existing(path: &Path, what: &'static str) -> Result<(), OutputDirError> {
    let Ok(m) = std::fs::metadata(path) else {
        return Ok(());
    };
    let (fits, noun) = match what {
        "directory" => (m.is_dir(), "a directory"),
        _ => (m.is_file(), "a regular file"),
    };
    if fits {
        return Ok(());
    }
    Err(OutputDirError {
        what,
        dir: path.to_path_buf(),
        problem: format!(
            "exists and is {}, not {noun}; it is left untouched",
            kind_of(m.file_type())
        ),
    })
}

/// Checks, before any work starts, that the single result file `path` can be written: it is
/// not a directory, a device, a FIFO or a symlink to one, and its directory takes
/// `expected_bytes` ([`probe_output_dir`]). The file itself is not created.
pub fn probe_output_file(path: &Path, expected_bytes: u64) -> Result<(), OutputDirError> {
    refuse_existing(path, "file")?;
    let dir = path
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    probe_output_dir(dir, expected_bytes)
}

/// The file that marks each kind of result directory this program writes, and its kind.
pub const RESULT_MARKERS: [(&str, &str); 6] = [
    ("trial.json", "a run (cpt-arena run)"),
    ("experiment.json", "a batch (cpt-arena batch)"),
    ("sweep.csv", "a sweep (cpt-arena sweep)"),
    ("table.csv", "a tunnel experiment (cpt-arena tunnel)"),
    ("rehearsal.svg", "a rehearsal (cpt-arena rehearse)"),
    ("training.csv", "a dataset (cpt-arena dataset synth)"),
];

/// Whether `a` and `b` name the same existing file (through links and `..`): an output that
/// would replace an input. A path that does not exist yet is no input.
pub fn same_file(a: &Path, b: &Path) -> bool {
    match (a.canonicalize(), b.canonicalize()) {
        (Ok(a), Ok(b)) => a == b,
        _ => false,
    }
}

/// Refuses, before any work, an output directory that already holds the results of another
/// kind of command (any of [`RESULT_MARKERS`] but `own`), so they are never mixed or replaced.
pub fn refuse_other_results(dir: &Path, own: &str) -> Result<(), OutputDirError> {
    match RESULT_MARKERS
        .iter()
        .find(|(file, _)| *file != own && dir.join(file).exists())
    {
        None => Ok(()),
        Some((file, kind)) => Err(OutputDirError {
            what: "directory",
            dir: dir.to_path_buf(),
            problem: format!(
                "holds the results of {kind} ({file}); they are left untouched: choose another --out"
            ),
        }),
    }
}

/// An output directory that cannot take the results (from [`probe_output_dir`]).
#[derive(Debug, thiserror::Error)]
#[error("output {what} {}: {problem}; nothing was run", dir.display())]
pub struct OutputDirError {
    /// `directory`, or `file` for a command that writes one file.
    pub what: &'static str,
    /// The directory that was probed.
    pub dir: std::path::PathBuf,
    /// What is wrong, with the operating system's error where there is one (e.g. `cannot
    /// create it: Permission denied (os error 13)`).
    pub problem: String,
}

/// CSV text built in memory with the csv crate, from fields the caller has already formatted
/// (so every number keeps the formatting it is written with); a field is quoted only when it
/// must be.
pub struct CsvText {
    writer: csv::Writer<Vec<u8>>,
}

impl CsvText {
    /// A CSV whose first record is `header`.
    pub fn new<F: AsRef<str>>(header: impl IntoIterator<Item = F>) -> CsvText {
        let mut csv = CsvText {
            writer: csv::WriterBuilder::new()
                .flexible(true)
                .from_writer(Vec::new()),
        };
        csv.row(header);
        csv
    }

    /// Appends one record.
    pub fn row<F: AsRef<str>>(&mut self, fields: impl IntoIterator<Item = F>) {
        // Memory cannot fail to take the bytes, and a flexible writer takes any field count.
        for field in fields {
            self.writer
                .write_field(field.as_ref())
                .expect("a CSV field written to memory");
        }
        self.writer
            .write_record(None::<&[u8]>)
            .expect("a CSV record ended in memory");
    }

    /// The CSV's bytes.
    pub fn into_bytes(self) -> Vec<u8> {
        self.writer
            .into_inner()
            .expect("a CSV written to memory flushes")
    }

    /// The CSV's text (every field is text, so the bytes are UTF-8).
    pub fn into_string(self) -> String {
        String::from_utf8(self.into_bytes()).expect("CSV from UTF-8 fields")
    }
}

/// `1.5 MiB`, `320 B`: sizes for messages.
pub(crate) fn human_bytes(bytes: u64) -> String {
    const UNITS: [&str; 5] = ["B", "KiB", "MiB", "GiB", "TiB"];
    let mut v = bytes as f64;
    let mut u = 0;
    while v >= 1024.0 && u + 1 < UNITS.len() {
        v /= 1024.0;
        u += 1;
    }
    if u == 0 {
        format!("{bytes} B")
    } else {
        format!("{v:.1} {}", UNITS[u])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sha256_of_abc() {
        assert_eq!(
            sha256_hex(b"abc"),
            "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad"
        );
    }

    #[test]
    fn csv_text_keeps_the_fields_as_formatted_and_quotes_only_where_it_must() {
        let mut csv = CsvText::new(["x_m", "label"]);
        csv.row([format!("{:.4}", 0.5), "plain".to_string()]);
        csv.row(["1e-7".to_string(), "a,b".to_string()]);
        assert_eq!(csv.into_string(), "x_m,label\n0.5000,plain\n1e-7,\"a,b\"\n");
    }
}
