//! The transport to an external controller program: a child process spoken to over its
//! stdin/stdout (`--exec`), or a TCP connection (`--connect`). Replies are read on the
//! simulator's own thread after `poll(2)` says they have come, with a timeout, so a silent
//! program can only make a reply late (the caller's timeout), never hang the simulation.
//! Writing is direct too: in lockstep at most one message waits unread (the simulator
//! sends the next only after the answer), far below a pipe's buffer, so a write cannot block
//! on a program that stopped reading; a socket has a write timeout besides. A child's stderr is
//! kept (its last lines) for the trial's row; the child is killed and reaped when the link is
//! dropped.
use std::collections::VecDeque;
use std::io::{BufRead, BufReader, Read, Write};
use std::net::{TcpStream, ToSocketAddrs};
use std::os::fd::AsFd;
use std::os::unix::process::CommandExt;
use std::process::{Child, Command, Stdio};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use rustix::event::{PollFd, PollFlags, Timespec};

/// The longest line a program may send, bytes.
pub const MAX_LINE_BYTES: usize = 1 << 20;
/// How many of a program's last stderr lines are kept.
const STDERR_LINES: usize = 40;
/// How long a program may take to exit after `bye` before it is killed.
const EXIT_GRACE: Duration = Duration::from_secs(2);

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
    incoming: LineReader,
    stderr: Option<Arc<Mutex<StderrTail>>>,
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

/// A program's output, read on the simulator's own thread: `poll(2)` waits for it with a
/// timeout, so a silent program only makes a reply late, and no thread hands lines on (one
/// context switch less per tick).
struct LineReader {
    source: Box<dyn ReadFd>,
    /// Bytes read and not yet returned as lines.
    pending: Vec<u8>,
    /// How the output ended, once it has.
    ended: Option<String>,
    what: &'static str,
}

/// What a program's output is: readable, and a file descriptor to poll.
trait ReadFd: Read + AsFd + Send {}
impl<T: Read + AsFd + Send> ReadFd for T {}

impl LineReader {
    fn new(source: Box<dyn ReadFd>, what: &'static str) -> LineReader {
        LineReader {
            source,
            pending: Vec::with_capacity(4096),
            ended: None,
            what,
        }
    }

    /// The next whole line already read, if any.
    fn take_line(&mut self) -> Option<String> {
        let end = self.pending.iter().position(|&b| b == b'\n')?;
        let line = String::from_utf8_lossy(&self.pending[..=end]).into_owned();
        self.pending.drain(..=end);
        Some(line)
    }

    /// Waits up to `wait` for output and reads what has come (or notes the end).
    fn fill(&mut self, wait: Duration) {
        if self.ended.is_some() {
            return;
        }
        let ready = {
            let mut fds = [PollFd::new(&self.source, PollFlags::IN)];
            let timeout = Timespec {
                tv_sec: wait.as_secs() as _,
                tv_nsec: wait.subsec_nanos() as _,
            };
            match rustix::event::poll(&mut fds, Some(&timeout)) {
                Ok(n) => n > 0,
                // Interrupted by a signal (Ctrl-C): the caller looks at its stop flag.
                Err(rustix::io::Errno::INTR) => false,
                Err(e) => {
                    self.ended = Some(format!("waiting on its {} failed: {e}", self.what));
                    false
                }
            }
        };
        if !ready {
            return;
        }
        let mut chunk = [0u8; 8192];
        match self.source.read(&mut chunk) {
            Ok(0) => self.ended = Some(format!("the program closed its {}", self.what)),
            Ok(n) => {
                self.pending.extend_from_slice(&chunk[..n]);
                if self.pending.len() > MAX_LINE_BYTES && !self.pending.contains(&b'\n') {
                    self.ended = Some(format!(
                        "the program wrote a line longer than {MAX_LINE_BYTES} bytes"
                    ));
                }
            }
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
            Err(e) => self.ended = Some(format!("reading its {} failed: {e}", self.what)),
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
        // Its own process group, so whatever it starts ends with it (see `end_group`).
        let mut child = Command::new(&words[0])
            .args(&words[1..])
            .process_group(0)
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
        let incoming = LineReader::new(Box::new(stdout), "stdout");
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
                    let incoming = LineReader::new(Box::new(reader), "connection");
                    let _ = stream.set_write_timeout(Some(timeout));
                    return Ok(Link {
                        label: address.to_string(),
                        child: None,
                        out: Some(Box::new(stream)),
                        incoming,
                        stderr: None,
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
        self.incoming.fill(Duration::ZERO);
        self.incoming.take_line()
    }

    /// Waits for the next line until `deadline`, looking at `stop` every 50 ms.
    pub fn recv(
        &mut self,
        deadline: Instant,
        stop: Option<&std::sync::atomic::AtomicBool>,
    ) -> Result<String, RecvError> {
        loop {
            if let Some(line) = self.incoming.take_line() {
                return Ok(line);
            }
            if let Some(how) = &self.incoming.ended {
                return Err(RecvError::Closed(how.clone()));
            }
            if stop.is_some_and(|s| s.load(std::sync::atomic::Ordering::Relaxed)) {
                return Err(RecvError::Interrupted);
            }
            let now = Instant::now();
            if now >= deadline {
                return Err(RecvError::Timeout);
            }
            self.incoming
                .fill((deadline - now).min(Duration::from_millis(50)));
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
                    Ok(Some(_)) => {
                        end_group(&child);
                        return;
                    }
                    Ok(None) if t0.elapsed() < EXIT_GRACE => {
                        std::thread::sleep(Duration::from_millis(2));
                    }
                    _ => break,
                }
            }
            end_group(&child);
            let _ = child.kill();
            let _ = child.wait();
        }
    }

    /// Kills and reaps the program at once (after a failure: its state is unknown).
    pub fn kill(&mut self) {
        self.out = None;
        if let Some(mut child) = self.child.take() {
            end_group(&child);
            let _ = child.kill();
            let _ = child.wait();
        }
    }
}

/// Kills what is left of the program's process group: the children it started (a shell's
/// pipeline, a worker pool), which would otherwise outlive the trial and the batch. The group
/// id is the program's pid (spawned with `process_group(0)`); a group already gone is fine.
fn end_group(child: &std::process::Child) {
    let _ = rustix::process::kill_process_group(
        rustix::process::Pid::from_child(child),
        rustix::process::Signal::KILL,
    );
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
