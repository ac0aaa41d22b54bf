//! Software in the loop: a controller that is the user's own program, run as a child process
//! (`--exec 'CMD ARGS'`) or reached over TCP (`--connect HOST:PORT`), spoken to in JSON Lines
//! ([`protocol`]). The paper's robot sends its sensor value every 0.1 s to a desktop PC, which
//! answers with a displacement every 0.4 s [paper 6.1]; a person rehearsing it already has that
//! PC-side program, and here it drives the simulated robot unchanged.
//!
//! **Lockstep** (the default): at every control tick the simulation sends the samples since the
//! last tick and waits for the command, so it runs as fast as the program and a program that
//! uses only its `seed` gives the same trial every time. **Realtime** ([`ExternalSpec::realtime_latency_s`]):
//! the simulation keeps pace with the wall clock; the samples reach the program a link latency
//! after they are taken and its command reaches the body a link latency after it is sent, which
//! is when the body takes it up (the previous command holds meanwhile).
//!
//! A program that exits, crashes, prints what is not a command or stays silent past the reply
//! timeout ends the trial as `controller_error` with the reason and its last stderr lines; it is
//! then killed and reaped, and a fresh one is started for the next trial. One program serves
//! many trials (a `reset` between them) unless a fresh process per trial is asked for; it is
//! sent `bye`, then killed if it has not exited within 2 s, when its controller is dropped.
use std::sync::atomic::AtomicBool;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use rand::Rng as _;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use super::{Controller, ControllerFailure, ControllerSetup, Motion, Observation};

pub mod link;
pub mod protocol;

use link::{Link, RecvError};
use protocol::{Hello, PROTOCOL_VERSION, SampleMsg, SamplesMsg};

/// Where the program is.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Program {
    /// A command line (split into words, no shell), started as a child process.
    Exec(String),
    /// A TCP address, HOST:PORT.
    Connect(String),
}

/// The paper's Bluetooth delay between the robot and the PC, s [paper 6.1: about 0.02 s].
pub const PAPER_LINK_LATENCY_S: f64 = 0.02;
/// The default time a program may take to answer one `samples` message, s.
pub const DEFAULT_REPLY_TIMEOUT_S: f64 = 5.0;
/// The default time a program may take to answer its first `samples` after a `hello` (it may
/// load a model first), s.
pub const DEFAULT_START_TIMEOUT_S: f64 = 60.0;

/// How to run an external controller. Written beside the results (`experiment.json`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ExternalSpec {
    /// The program.
    pub program: Program,
    /// Seconds the program may take to answer a `samples` message.
    pub reply_timeout_s: f64,
    /// Seconds the program may take to answer its first `samples` after a `hello`.
    pub start_timeout_s: f64,
    /// Some(link latency, s) to keep pace with the wall clock; None for lockstep.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub realtime_latency_s: Option<f64>,
    /// One program per trial instead of one per worker reused through `reset`.
    #[serde(default)]
    pub fresh_process: bool,
}

impl ExternalSpec {
    /// A lockstep spec for `program` with the default timeouts, one program per worker.
    pub fn new(program: Program) -> ExternalSpec {
        ExternalSpec {
            program,
            reply_timeout_s: DEFAULT_REPLY_TIMEOUT_S,
            start_timeout_s: DEFAULT_START_TIMEOUT_S,
            realtime_latency_s: None,
            fresh_process: false,
        }
    }

    /// Checks the timeouts and the latency, and that an `--exec` command splits into words.
    ///
    /// # Errors
    /// A one-line reason naming the flag.
    pub fn validate(&self) -> Result<(), String> {
        let positive = |flag: &str, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(format!(
                    "{flag} must be a positive number of seconds, got {v}"
                ))
            }
        };
        positive("--reply-timeout", self.reply_timeout_s)?;
        positive("--start-timeout", self.start_timeout_s)?;
        if let Some(l) = self.realtime_latency_s
            && !(l.is_finite() && l >= 0.0)
        {
            return Err(format!(
                "--link-latency must be zero or a positive number of seconds, got {l}"
            ));
        }
        match &self.program {
            Program::Exec(cmd) => link::split_command(cmd).map(|_| ()),
            Program::Connect(addr) => {
                let port = addr
                    .rsplit_once(':')
                    .filter(|(host, _)| !host.is_empty())
                    .map(|(_, port)| port.parse::<u16>());
                match port {
                    Some(Ok(p)) if p > 0 => Ok(()),
                    Some(_) => Err(format!(
                        "--connect {addr}: the port must be a number from 1 to 65535"
                    )),
                    None => Err(format!(
                        "--connect takes HOST:PORT (for example 127.0.0.1:5555), got `{addr}`"
                    )),
                }
            }
        }
    }

    /// What is recorded of the spec beside the results: the program, the pacing and whether each
    /// trial had a fresh process (the timeouts change no trial that succeeds, so a batch may be
    /// resumed with others).
    pub fn input(&self) -> ExternalInput {
        ExternalInput {
            program: self.program.clone(),
            pacing: match self.realtime_latency_s {
                None => "lockstep".into(),
                Some(l) => format!("realtime, link latency {l} s"),
            },
            fresh_process: self.fresh_process,
        }
    }

    /// The program as the user named it.
    pub fn describe(&self) -> String {
        match &self.program {
            Program::Exec(c) => format!("--exec '{c}'"),
            Program::Connect(a) => format!("--connect {a}"),
        }
    }
}

/// An external controller as `experiment.json` records it ([`ExternalSpec::input`]).
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct ExternalInput {
    /// The program.
    pub program: Program,
    /// `lockstep`, or `realtime, link latency L s`.
    pub pacing: String,
    /// One program per trial.
    pub fresh_process: bool,
}

/// What the program is told about the experiment, beside the controller setup.
#[derive(Debug, Clone, PartialEq)]
pub struct ProgramContext {
    /// The arena's name.
    pub arena: String,
    /// `robot` or `point`.
    pub body: &'static str,
    /// The ADC's resolution, bits.
    pub adc_bits: u32,
    /// The ADC's reference, V.
    pub adc_reference_v: f64,
    /// One ADC count, V ([`crate::sensor::Mics5524Params::lsb_v`]).
    pub lsb_v: f64,
}

impl ProgramContext {
    /// What a program of a trial in `arena` (its name), moving `body` (`robot` or `point`)
    /// and sensing through `sensor`, is told.
    pub fn new(
        arena: &str,
        body: &'static str,
        sensor: &crate::sensor::Mics5524Params,
    ) -> ProgramContext {
        ProgramContext {
            arena: arena.to_string(),
            body,
            adc_bits: sensor.adc_bits,
            adc_reference_v: sensor.adc_reference_v,
            lsb_v: sensor.lsb_v(),
        }
    }
}

/// State labels given by programs, kept for the life of the experiment (a [`Motion`]'s label
/// is `'static`): at most 64 distinct ones, the rest shown as `external`.
#[derive(Debug, Default)]
pub struct StateLabels(Mutex<Vec<&'static str>>);

impl StateLabels {
    fn get(&self, label: &str) -> &'static str {
        self.intern(label, "external")
    }

    /// The label `label` as a `'static` one, kept for the life of these labels; `otherwise`
    /// once 64 distinct labels are kept, or for a label that is not 1 to 24 characters of
    /// letters, digits, `_` and `-`.
    pub fn intern(&self, label: &str, otherwise: &'static str) -> &'static str {
        let mut v = self.0.lock().unwrap_or_else(|p| p.into_inner());
        if let Some(l) = v.iter().find(|l| **l == label) {
            return l;
        }
        if v.len() >= 64 || !protocol::valid_state(label) {
            return otherwise;
        }
        let l: &'static str = Box::leak(label.to_string().into_boxed_str());
        v.push(l);
        l
    }
}

/// A controller that is an external program (see the module's documentation).
pub struct ExternalController {
    spec: Arc<ExternalSpec>,
    context: ProgramContext,
    labels: Arc<StateLabels>,
    stop: Option<Arc<AtomicBool>>,
    link: Option<Link>,
    trial: u64,
    setup: Option<ControllerSetup>,
    /// A failure found at reset, reported at the first tick.
    pending_failure: Option<String>,
    /// The next reply is the first after a hello.
    first_reply: bool,
    /// Wall-clock time of the trial's t = 0 (realtime).
    wall0: Instant,
    samples: Vec<SampleMsg>,
}

impl ExternalController {
    /// A controller for `spec`; the program starts at the first [`Controller::reset`]. `labels`
    /// is shared by an experiment's controllers; `stop`, when raised, fails the tick that waits
    /// (a batch raises it on Ctrl-C, and does not write that trial).
    pub fn new(
        spec: Arc<ExternalSpec>,
        context: ProgramContext,
        labels: Arc<StateLabels>,
        stop: Option<Arc<AtomicBool>>,
    ) -> ExternalController {
        ExternalController {
            spec,
            context,
            labels,
            stop,
            link: None,
            trial: 0,
            setup: None,
            pending_failure: None,
            first_reply: true,
            wall0: Instant::now(),
            samples: Vec::new(),
        }
    }

    fn start(&self) -> Result<Link, String> {
        match &self.spec.program {
            Program::Exec(cmd) => Link::spawn(cmd),
            Program::Connect(addr) => Link::connect(
                addr,
                Duration::from_secs_f64(self.spec.start_timeout_s.min(30.0)),
            ),
        }
    }

    /// Ends the trial's link after `reason`: its exit status and trial stderr are gathered, then
    /// the program is killed and reaped (its state is unknown), and a fresh one starts at the
    /// next reset.
    fn fail(&mut self, t_s: f64, reason: String) -> ControllerFailure {
        let mut reason = reason;
        let mut stderr = None;
        if let Some(mut link) = self.link.take() {
            if let Some(status) = link.exit_status(Duration::from_millis(200)) {
                reason = format!("{reason}; it {status}");
            }
            stderr = link.trial_stderr();
            reason = format!("{}: {reason}", link.label);
            link.kill();
        }
        ControllerFailure {
            t_s,
            reason,
            stderr,
        }
    }
}

impl Controller for ExternalController {
    fn name(&self) -> &str {
        "external"
    }

    fn set_trial_index(&mut self, index: u64) {
        self.trial = index;
    }

    fn reset(&mut self, setup: &ControllerSetup, mut rng: ChaCha8Rng) {
        self.setup = Some(setup.clone());
        self.pending_failure = None;
        self.first_reply = true;
        let kind = if self.link.is_some() {
            "reset"
        } else {
            match self.start() {
                Ok(l) => self.link = Some(l),
                Err(e) => {
                    self.pending_failure = Some(e);
                    return;
                }
            }
            "hello"
        };
        let hello = Hello {
            kind: kind.into(),
            protocol: PROTOCOL_VERSION,
            simulator: format!("{} {}", env!("CARGO_PKG_NAME"), env!("CARGO_PKG_VERSION")),
            arena: self.context.arena.clone(),
            body: self.context.body.into(),
            trial: self.trial,
            seed: rng.next_u64(),
            upwind_body_rad: setup.upwind_body_rad,
            sample_period_s: setup.sensor_period_s,
            control_period_s: setup.control_period_s,
            execution_s: setup.execution_s(),
            displacement_scale: setup.displacement_scale,
            adc_bits: self.context.adc_bits,
            adc_reference_v: self.context.adc_reference_v,
        };
        let link = self.link.as_mut().expect("a link");
        link.mark_stderr();
        let line = serde_json::to_string(&hello).expect("a hello serialises");
        if let Err(e) = link.send(&line) {
            self.pending_failure = Some(e);
        }
        self.wall0 = Instant::now();
    }

    fn tick(&mut self, obs: &Observation<'_>) -> Motion {
        // Without the trial runner to end the trial, a failed program stands still.
        self.try_tick(obs)
            .unwrap_or_else(|_| Motion::stop("controller_error"))
    }

    fn try_tick(&mut self, obs: &Observation<'_>) -> Result<Motion, ControllerFailure> {
        let t = obs.t_s;
        if let Some(e) = self.pending_failure.take() {
            return Err(self.fail(t, e));
        }
        let Some(setup) = self.setup.clone() else {
            return Err(self.fail(t, "ticked before reset".into()));
        };
        if self.link.is_none() {
            return Err(self.fail(t, "the program is not running".into()));
        }
        let lsb = self.context.lsb_v;
        let n = obs.samples_v.len();
        self.samples.clear();
        self.samples
            .extend(obs.samples_v.iter().enumerate().map(|(k, &v)| SampleMsg {
                t_s: protocol::wire_time(t - (n - 1 - k) as f64 * setup.sensor_period_s),
                volts: v,
                adc: (v / lsb).round().max(0.0) as u32,
            }));
        let msg = SamplesMsg {
            kind: "samples".into(),
            t_s: protocol::wire_time(t),
            samples: std::mem::take(&mut self.samples),
        };
        let line = serde_json::to_string(&msg).expect("samples serialise");
        self.samples = msg.samples;
        if let Some(latency) = self.spec.realtime_latency_s {
            // The samples reach the program a link latency after the tick.
            let due = self.wall0 + Duration::from_secs_f64(t + latency);
            if let Some(wait) = due.checked_duration_since(Instant::now()) {
                std::thread::sleep(wait);
            }
        }
        let (timeout, what, flag) = if self.first_reply {
            (
                self.spec.start_timeout_s,
                "its first command",
                "--start-timeout",
            )
        } else {
            (self.spec.reply_timeout_s, "a command", "--reply-timeout")
        };
        let link = self.link.as_mut().expect("a link");
        if let Some(extra) = link.unasked() {
            let what = if self.first_reply {
                "before its first `samples` (hello and reset are not answered)"
            } else {
                "more than one line for one `samples`"
            };
            let shown = crate::util::excerpt(extra.trim_end());
            return Err(self.fail(t, format!("the program sent {what}: `{shown}`")));
        }
        if let Err(e) = link.send(&line) {
            return Err(self.fail(t, e));
        }
        let deadline = Instant::now() + Duration::from_secs_f64(timeout);
        let stop = self.stop.clone();
        let reply = match link.recv(deadline, stop.as_deref()) {
            Ok(l) => l,
            Err(RecvError::Timeout) => {
                return Err(self.fail(
                    t,
                    format!("no answer within {timeout} s ({what}; {flag} sets the limit)"),
                ));
            }
            Err(RecvError::Closed(how)) => return Err(self.fail(t, how)),
            Err(RecvError::Interrupted) => {
                return Err(self.fail(t, "interrupted".into()));
            }
        };
        self.first_reply = false;
        let cmd = match protocol::parse_command(&reply) {
            Ok(c) => c,
            Err(e) => return Err(self.fail(t, e)),
        };
        let velocity =
            match protocol::to_body_velocity(&cmd, setup.upwind_body_rad, setup.execution_s()) {
                Ok(v) => v,
                Err(e) => return Err(self.fail(t, e)),
            };
        let state = cmd
            .state
            .as_deref()
            .map_or("external", |s| self.labels.get(s));
        let mut motion = Motion::new(velocity, state);
        if let Some(latency) = self.spec.realtime_latency_s {
            // The command reaches the body a link latency after the program sent it.
            let arrives = self.wall0.elapsed().as_secs_f64() + latency;
            motion.delay_s = (arrives - t).max(0.0);
        }
        Ok(motion)
    }
}

impl Drop for ExternalController {
    fn drop(&mut self) {
        if let Some(mut link) = self.link.take() {
            link.close(Some(r#"{"type":"bye"}"#));
        }
    }
}

#[cfg(test)]
mod tests;
