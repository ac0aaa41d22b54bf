//! The transport to an external controller program: a child process spoken to over its
//! stdin/stdout (`--exec`), or a TCP connection (`--connect`). Reading runs on a thread of its
//! own, so a silent program can only make a reply late (the caller's timeout), never hang the
//! simulation. Writing is direct: in lockstep at most one message waits unread (the simulator
//! sends the next only after the answer), far below a pipe's buffer, so a write cannot block
//! on a program that stopped reading; a socket has a write timeout besides. A child's stderr is
//! kept (its last lines) for the trial's row; the child is killed and reaped when the link is
//! dropped.
use std::collections::VecDeque;
use std::io::{BufRead, BufReader, Read, Write};
use std::net::{TcpStream, ToSocketAddrs};
use std::process::{Child, Command, Stdio};
use std::sync::mpsc::{self, Receiver, RecvTimeoutError, Sender};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

/// The longest line a program may send, bytes.
pub const MAX_LINE_BYTES: usize = 1 << 20;
/// How many of a program's last stderr lines are kept.
const STDERR_LINES: usize = 40;
/// How long a program may take to exit after `bye` before it is killed.
const EXIT_GRACE: Duration = Duration::from_secs(2);

/// What the reader thread hands on.
enum Incoming {
    Line(String),
    End(String),
}

/// What went wrong waiting for a line.
#[derive(Debug, Clone, PartialEq)]
pub enum RecvError {
    /// Nothing arrived within the timeout.
    Timeout,
    /// The program closed its output (exited, crashed, closed the socket), with how.
    Closed(String),
    /// The stop flag was raised while waiting.
    Interrupted,
}

/// The last lines a child wrote on stderr; `mark` is where the current trial's begin.
#[derive(Debug, Default)]
struct StderrTail {
    lines: VecDeque<String>,
    /// Lines written since the last [`Link::mark_stderr`].
    since_mark: usize,
}

/// A live connection to a program.
pub struct Link {
    child: Option<Child>,
    out: Option<Box<dyn Write + Send>>,
    incoming: Receiver<Incoming>,
    stderr: Option<Arc<Mutex<StderrTail>>>,
    /// How the program's output ended, when [`Link::unasked`] saw it end.
    ended: Option<String>,
    /// The program as the user named it (for messages).
    pub label: String,
}

/// Splits a command line into words: whitespace separates, single and double quotes group, a
/// backslash escapes the next character (outside single quotes). No shell is involved.
///
/// # Errors
/// An unclosed quote, or an empty command.
pub fn split_command(line: &str) -> Result<Vec<String>, String> {
    let mut words = Vec::new();
    let mut cur = String::new();
    let mut in_word = false;
    let mut chars = line.chars();
    while let Some(c) = chars.next() {
        match c {
            '\'' => {
                in_word = true;
                loop {
                    match chars.next() {
                        Some('\'') => break,
                        Some(c) => cur.push(c),
                        None => return Err(format!("unclosed ' in `{line}`")),
                    }
                }
            }
            '"' => {
                in_word = true;
                loop {
                    match chars.next() {
                        Some('"') => break,
                        Some('\\') => match chars.next() {
                            Some(c) => cur.push(c),
                            None => return Err(format!("unclosed \" in `{line}`")),
                        },
                        Some(c) => cur.push(c),
                        None => return Err(format!("unclosed \" in `{line}`")),
                    }
                }
            }
            '\\' => {
                in_word = true;
                if let Some(c) = chars.next() {
                    cur.push(c);
                }
            }
            c if c.is_whitespace() => {
                if in_word {
                    words.push(std::mem::take(&mut cur));
                    in_word = false;
                }
            }
            c => {
                in_word = true;
                cur.push(c);
            }
        }
    }
    if in_word {
        words.push(cur);
    }
    if words.is_empty() {
        return Err("the command is empty".into());
    }
    Ok(words)
}

/// Reads lines from `r` and hands them on until the end, an error or an over-long line.
fn read_lines(r: impl Read, tx: Sender<Incoming>, what: &'static str) {
    let mut r = BufReader::new(r);
    let mut buf = Vec::new();
    loop {
        buf.clear();
        let mut limited = (&mut r).take(MAX_LINE_BYTES as u64 + 1);
        match limited.read_until(b'\n', &mut buf) {
            Ok(0) => {
                let _ = tx.send(Incoming::End(format!("the program closed its {what}")));
                return;
            }
            Ok(_) if buf.last() != Some(&b'\n') && buf.len() > MAX_LINE_BYTES => {
                let _ = tx.send(Incoming::End(format!(
                    "the program wrote a line longer than {MAX_LINE_BYTES} bytes"
                )));
                return;
            }
            Ok(_) => {
                let line = String::from_utf8_lossy(&buf).into_owned();
                if tx.send(Incoming::Line(line)).is_err() {
                    return;
                }
            }
            Err(e) => {
                let _ = tx.send(Incoming::End(format!("reading its {what} failed: {e}")));
                return;
            }
        }
    }
}

impl Link {
    /// Starts `command` (split into words by [`split_command`], no shell) with piped
    /// stdin/stdout/stderr.
    ///
    /// # Errors
    /// A one-line reason when the command cannot be split or started.
    pub fn spawn(command: &str) -> Result<Link, String> {
        let words = split_command(command)?;
        let mut child = Command::new(&words[0])
            .args(&words[1..])
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .map_err(|e| format!("cannot start `{}`: {e}", words[0]))?;
        let (stdin, stdout, stderr) = (
            child.stdin.take().expect("piped stdin"),
            child.stdout.take().expect("piped stdout"),
            child.stderr.take().expect("piped stderr"),
        );
        let (in_tx, incoming) = mpsc::channel();
        std::thread::spawn(move || read_lines(stdout, in_tx, "stdout"));
        let tail = Arc::new(Mutex::new(StderrTail::default()));
        let t = tail.clone();
        std::thread::spawn(move || {
            for line in BufReader::new(stderr).lines() {
                let Ok(line) = line else { return };
                let mut t = t.lock().unwrap_or_else(|p| p.into_inner());
                if t.lines.len() == STDERR_LINES {
                    t.lines.pop_front();
                }
                t.lines.push_back(crate::util::excerpt(&line));
                t.since_mark += 1;
            }
        });
        Ok(Link {
            label: format!("`{command}` (pid {})", child.id()),
            child: Some(child),
            out: Some(Box::new(stdin)),
            incoming,
            stderr: Some(tail),
            ended: None,
        })
    }

    /// Connects to `address` (HOST:PORT) within `timeout`.
    ///
    /// # Errors
    /// A one-line reason when the address does not resolve or the connection fails.
    pub fn connect(address: &str, timeout: Duration) -> Result<Link, String> {
        let addrs: Vec<_> = address
            .to_socket_addrs()
            .map_err(|e| format!("cannot resolve `{address}`: {e}"))?
            .collect();
        let mut last = format!("`{address}` resolves to no address");
        for a in addrs {
            match TcpStream::connect_timeout(&a, timeout) {
                Ok(stream) => {
                    let _ = stream.set_nodelay(true);
                    let reader = stream
                        .try_clone()
                        .map_err(|e| format!("cannot use the connection to {address}: {e}"))?;
                    let (in_tx, incoming) = mpsc::channel();
                    std::thread::spawn(move || read_lines(reader, in_tx, "connection"));
                    let _ = stream.set_write_timeout(Some(timeout));
                    return Ok(Link {
                        label: address.to_string(),
                        child: None,
                        out: Some(Box::new(stream)),
                        incoming,
                        stderr: None,
                        ended: None,
                    });
                }
                Err(e) => last = format!("cannot connect to {address}: {e}"),
            }
        }
        Err(last)
    }

    /// Writes one line (a newline is added) to the program.
    ///
    /// # Errors
    /// When the write fails (the program closed its input or exited).
    pub fn send(&mut self, line: &str) -> Result<(), String> {
        let out = self.out.as_mut().ok_or("the link is closed")?;
        let mut bytes = Vec::with_capacity(line.len() + 1);
        bytes.extend_from_slice(line.as_bytes());
        bytes.push(b'\n');
        out.write_all(&bytes)
            .and_then(|()| out.flush())
            .map_err(|e| format!("the program closed its input ({e})"))
    }

    /// A line the program sent without being asked (before the `samples` it would answer), if
    /// any: a second command for one tick, or an answer to `hello`.
    pub fn unasked(&mut self) -> Option<String> {
        match self.incoming.try_recv() {
            Ok(Incoming::Line(l)) => Some(l),
            Ok(Incoming::End(how)) => {
                // Left for the wait that follows to report.
                self.ended = Some(how);
                None
            }
            Err(_) => None,
        }
    }

    /// Waits for the next line until `deadline`, looking at `stop` every 50 ms.
    pub fn recv(
        &self,
        deadline: Instant,
        stop: Option<&std::sync::atomic::AtomicBool>,
    ) -> Result<String, RecvError> {
        if let Some(how) = &self.ended {
            return Err(RecvError::Closed(how.clone()));
        }
        loop {
            if stop.is_some_and(|s| s.load(std::sync::atomic::Ordering::Relaxed)) {
                return Err(RecvError::Interrupted);
            }
            let now = Instant::now();
            if now >= deadline {
                return Err(RecvError::Timeout);
            }
            let slice = (deadline - now).min(Duration::from_millis(50));
            match self.incoming.recv_timeout(slice) {
                Ok(Incoming::Line(l)) => return Ok(l),
                Ok(Incoming::End(how)) => return Err(RecvError::Closed(how)),
                Err(RecvTimeoutError::Timeout) => {}
                Err(RecvTimeoutError::Disconnected) => {
                    return Err(RecvError::Closed("the link closed".into()));
                }
            }
        }
    }

    /// Waits up to `wait` for the child to exit; its status in words, or None if it still runs.
    pub fn exit_status(&mut self, wait: Duration) -> Option<String> {
        let child = self.child.as_mut()?;
        let t0 = Instant::now();
        loop {
            match child.try_wait() {
                Ok(Some(s)) => return Some(describe_status(s)),
                Ok(None) if t0.elapsed() < wait => std::thread::sleep(Duration::from_millis(5)),
                _ => return None,
            }
        }
    }

    /// Starts a new trial's stderr: lines written from now on belong to it.
    pub fn mark_stderr(&self) {
        if let Some(t) = &self.stderr {
            t.lock().unwrap_or_else(|p| p.into_inner()).since_mark = 0;
        }
    }

    /// The stderr lines written since [`Link::mark_stderr`] (at most the last 40), or None when
    /// there are none or the program has no stderr (a socket).
    pub fn trial_stderr(&self) -> Option<String> {
        let t = self.stderr.as_ref()?;
        // Lines written just before the pipe closed may still be on their way.
        std::thread::sleep(Duration::from_millis(20));
        let t = t.lock().unwrap_or_else(|p| p.into_inner());
        let n = t.since_mark.min(t.lines.len());
        (n > 0).then(|| {
            t.lines
                .iter()
                .skip(t.lines.len() - n)
                .cloned()
                .collect::<Vec<_>>()
                .join("\n")
        })
    }

    /// Sends `bye`-style last words `line` (if given), closes the program's input, waits a
    /// moment for it to exit, then kills and reaps it.
    pub fn close(&mut self, line: Option<&str>) {
        if let Some(l) = line {
            let _ = self.send(l);
        }
        // Dropping the writer closes the pipe: the program reads the end of its input.
        self.out = None;
        if let Some(mut child) = self.child.take() {
            let t0 = Instant::now();
            loop {
                match child.try_wait() {
                    Ok(Some(_)) => return,
                    Ok(None) if t0.elapsed() < EXIT_GRACE => {
                        std::thread::sleep(Duration::from_millis(2));
                    }
                    _ => break,
                }
            }
            let _ = child.kill();
            let _ = child.wait();
        }
    }

    /// Kills and reaps the program at once (after a failure: its state is unknown).
    pub fn kill(&mut self) {
        self.out = None;
        if let Some(mut child) = self.child.take() {
            let _ = child.kill();
            let _ = child.wait();
        }
    }
}

impl Drop for Link {
    fn drop(&mut self) {
        self.kill();
    }
}

/// An exit status in words: `exited with status 3`, `was killed by signal 11 (SIGSEGV)`.
fn describe_status(s: std::process::ExitStatus) -> String {
    use std::os::unix::process::ExitStatusExt;
    if let Some(code) = s.code() {
        return format!("exited with status {code}");
    }
    match s.signal() {
        Some(sig) => {
            let name = match sig {
                2 => " (SIGINT)",
                6 => " (SIGABRT)",
                9 => " (SIGKILL)",
                11 => " (SIGSEGV)",
                15 => " (SIGTERM)",
                _ => "",
            };
            format!("was killed by signal {sig}{name}")
        }
        None => format!("ended ({s})"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn command_lines_split_into_words_without_a_shell() {
        assert_eq!(
            split_command("python3 'my dir/ctl.py' --gain \"1 2\" a\\ b").unwrap(),
            ["python3", "my dir/ctl.py", "--gain", "1 2", "a b"]
        );
        assert!(split_command("  ").is_err());
        assert!(
            split_command("python3 'open")
                .unwrap_err()
                .contains("unclosed")
        );
    }
}
