//! The shipped SLURM job scripts (`examples/slurm/`) on a real one-node cluster: munged,
//! slurmctld and slurmd started by the test, on localhost only, with their key, state, spool,
//! pid files and logs in a temporary directory, and stopped at the end whatever the outcome.
//!
//! - A 4-task job array of a 40-trial batch and its dependent merge (`submit.sh batch`) give
//!   `trials.jsonl` and `summary.json` byte-identical to one local run.
//! - A task cancelled mid-run (`scancel`) cancels the merge; `resubmit.sh batch` names the
//!   unfinished shard, queues the array again with `--resume`, and the merge is again
//!   byte-identical.
//! - A 4-point sweep as a job array and its `--merge` (`submit.sh sweep`) give the same
//!   `sweep.csv` as `sweep` run locally (20 trials a point here; the ignored
//!   `a_4x200_sweep_as_a_job_array_equals_the_local_sweep` runs the 4 x 200 of the target).
//! - The tunnel experiment as a job array and its `--merge` (`submit.sh tunnel`) give the
//!   local run's `table.csv`.
//!
//! The daemons need the packages `slurm-wlm` and `munge` and root (slurmd starts every job as
//! its user). Without them the test says so and passes, unless `CPT_ARENA_REQUIRE_SLURM` is set
//! (as `.ci/run` sets it after installing them), so CI always runs it. Installed daemons that do
//! not start fail the test with their logs.
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

/// The repository's root: where jobs are submitted from (the scripts' relative paths).
fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

fn bin() -> &'static str {
    env!("CARGO_BIN_EXE_cpt-arena")
}

/// A program on PATH or in the system directories daemons are installed in.
fn program(name: &str) -> Option<PathBuf> {
    let path = std::env::var_os("PATH").unwrap_or_default();
    std::env::split_paths(&path)
        .chain(["/usr/sbin", "/sbin", "/usr/bin"].map(PathBuf::from))
        .map(|d| d.join(name))
        .find(|p| p.is_file())
}

/// Why this machine cannot run the cluster, if it cannot.
fn unavailable() -> Option<String> {
    for name in [
        "munged",
        "slurmctld",
        "slurmd",
        "sbatch",
        "squeue",
        "scancel",
        "sinfo",
    ] {
        if program(name).is_none() {
            return Some(format!(
                "`{name}` is not installed (apt-get install slurm-wlm munge; .ci/run does)"
            ));
        }
    }
    let uid = std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines()
                .find_map(|l| l.strip_prefix("Uid:"))
                .and_then(|l| l.split_whitespace().next().map(str::to_string))
        })
        .unwrap_or_default();
    if uid != "0" {
        return Some(format!(
            "the one-node cluster's slurmd runs jobs as their user and needs root (uid {uid})"
        ));
    }
    None
}

/// Skips (saying why) when the machine cannot run the cluster, unless CI requires it.
fn cluster_or_skip() -> Option<Cluster> {
    if let Some(why) = unavailable() {
        assert!(
            std::env::var_os("CPT_ARENA_REQUIRE_SLURM").is_none(),
            "CPT_ARENA_REQUIRE_SLURM is set but no SLURM cluster can run here: {why}"
        );
        eprintln!("skipped: {why}");
        return None;
    }
    Some(Cluster::start().unwrap_or_else(|e| panic!("the one-node SLURM cluster: {e}")))
}

/// A free TCP port on localhost (the daemons bind it a moment later).
fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port()
}

/// munged, slurmctld and slurmd, with everything they write under `dir`.
struct Cluster {
    dir: tempfile::TempDir,
    conf: PathBuf,
    /// slurmctld's and slurmd's ports.
    ports: [u16; 2],
}

impl Cluster {
    fn path(&self, p: &str) -> PathBuf {
        self.dir.path().join(p)
    }

    /// Writes the key and `slurm.conf`, starts the daemons and waits until the node is idle.
    fn start() -> Result<Cluster, String> {
        let dir = tempfile::Builder::new()
            .prefix("cpt-slurm")
            .tempdir()
            .map_err(|e| e.to_string())?;
        let d = dir.path().to_path_buf();
        for sub in ["munge", "state", "spool", "log"] {
            std::fs::create_dir_all(d.join(sub)).map_err(|e| e.to_string())?;
        }
        use std::os::unix::fs::PermissionsExt;
        std::fs::set_permissions(d.join("munge"), std::fs::Permissions::from_mode(0o711))
            .map_err(|e| e.to_string())?;
        // A key of this cluster's own (munge wants at least 32 bytes, readable by its owner).
        let key = d.join("munge/munge.key");
        let mut bytes = vec![0u8; 128];
        use std::io::Read;
        std::fs::File::open("/dev/urandom")
            .and_then(|mut f| f.read_exact(&mut bytes))
            .map_err(|e| e.to_string())?;
        std::fs::write(&key, &bytes).map_err(|e| e.to_string())?;
        std::fs::set_permissions(&key, std::fs::Permissions::from_mode(0o600))
            .map_err(|e| e.to_string())?;

        let host = std::fs::read_to_string("/proc/sys/kernel/hostname")
            .map_err(|e| format!("the host name: {e}"))?;
        let host = host
            .trim()
            .split('.')
            .next()
            .unwrap_or("localhost")
            .to_string();
        let cpus = std::thread::available_parallelism().map_or(1, |n| n.get());
        let socket = d.join("munge/socket");
        let p = |s: &str| d.join(s).display().to_string();
        let conf = d.join("slurm.conf");
        let ports = [free_port(), free_port()];
        let text = format!(
            "# A one-node cluster for cpt-arena's tests: localhost only, everything under {dir}.
ClusterName=cptarena
SlurmctldHost={host}(127.0.0.1)
SlurmUser=root
SlurmdUser=root
SlurmctldPort={ctld_port}
SlurmdPort={d_port}
CommunicationParameters=NoInAddrAny,NoCtldInAddrAny
AuthType=auth/munge
AuthInfo=socket={socket}
CredType=cred/munge
StateSaveLocation={state}
SlurmdSpoolDir={spool}
SlurmctldPidFile={ctld_pid}
SlurmdPidFile={d_pid}
SlurmctldLogFile={ctld_log}
SlurmdLogFile={d_log}
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
SchedulerType=sched/builtin
# The whole queue tested every second (SLURM's default, 60 s, leaves a merge waiting).
SchedulerParameters=sched_interval=1,sched_min_interval=0
AccountingStorageType=accounting_storage/none
JobAcctGatherType=jobacct_gather/none
JobCompType=jobcomp/none
MpiDefault=none
ReturnToService=2
NodeName={host} NodeAddr=127.0.0.1 CPUs={cpus} State=UNKNOWN
PartitionName=test Nodes={host} Default=YES MaxTime=INFINITE State=UP
",
            dir = d.display(),
            ctld_port = ports[0],
            d_port = ports[1],
            socket = socket.display(),
            state = p("state"),
            spool = p("spool"),
            ctld_pid = p("slurmctld.pid"),
            d_pid = p("slurmd.pid"),
            ctld_log = p("log/slurmctld.log"),
            d_log = p("log/slurmd.log"),
        );
        std::fs::write(&conf, text).map_err(|e| e.to_string())?;
        let cluster = Cluster { dir, conf, ports };

        let munged = Command::new(program("munged").unwrap())
            .arg("--force")
            .arg(format!("--key-file={}", key.display()))
            .arg(format!("--socket={}", socket.display()))
            .arg(format!("--pid-file={}", p("munge/munged.pid")))
            .arg(format!("--log-file={}", p("log/munged.log")))
            .arg(format!("--seed-file={}", p("munge/seed")))
            .output()
            .map_err(|e| format!("munged: {e}"))?;
        if !munged.status.success() {
            return Err(format!("munged did not start: {}", cluster.logs(&munged)));
        }
        for daemon in ["slurmctld", "slurmd"] {
            let o = cluster
                .command(program(daemon).unwrap())
                .arg("-f")
                .arg(&cluster.conf)
                .output()
                .map_err(|e| format!("{daemon}: {e}"))?;
            if !o.status.success() {
                return Err(format!("{daemon} did not start: {}", cluster.logs(&o)));
            }
        }
        let start = Instant::now();
        loop {
            let o = cluster.tool("sinfo", &["-h", "-o", "%t"]);
            let state = String::from_utf8_lossy(&o.stdout).trim().to_string();
            if state == "idle" {
                break;
            }
            if start.elapsed() > Duration::from_secs(60) {
                return Err(format!(
                    "the node is `{state}`, not idle, after 60 s: {}",
                    cluster.logs(&o)
                ));
            }
            std::thread::sleep(Duration::from_millis(200));
        }
        cluster.listening_on_localhost_only()?;
        eprintln!(
            "slurm: node {host} idle {:.1} s after the daemons' start",
            start.elapsed().as_secs_f64()
        );
        Ok(cluster)
    }

    /// The daemons' listening sockets, from the kernel's table: each on 127.0.0.1, none on
    /// another address.
    fn listening_on_localhost_only(&self) -> Result<(), String> {
        let mut seen = Vec::new();
        for table in ["/proc/net/tcp", "/proc/net/tcp6"] {
            let text = std::fs::read_to_string(table).unwrap_or_default();
            for line in text.lines().skip(1) {
                let f: Vec<&str> = line.split_whitespace().collect();
                // local address ADDR:PORT (hex), state 0A = LISTEN
                let (Some(local), Some(&"0A")) = (f.get(1), f.get(3)) else {
                    continue;
                };
                let Some((addr, port)) = local.split_once(':') else {
                    continue;
                };
                let port = u16::from_str_radix(port, 16).unwrap_or(0);
                if self.ports.contains(&port) {
                    if addr != "0100007F" {
                        return Err(format!(
                            "port {port} listens on {addr} ({table}), not only on 127.0.0.1"
                        ));
                    }
                    seen.push(port);
                }
            }
        }
        for port in self.ports {
            if !seen.contains(&port) {
                return Err(format!("nothing listens on 127.0.0.1:{port}"));
            }
        }
        Ok(())
    }

    /// A command that talks to this cluster (SLURM_CONF), from the repository's root.
    fn command(&self, program: impl AsRef<std::ffi::OsStr>) -> Command {
        let mut c = Command::new(program);
        c.env("SLURM_CONF", &self.conf).current_dir(root());
        for k in [
            "SLURM_ARRAY_TASK_ID",
            "SLURM_ARRAY_TASK_COUNT",
            "SLURM_JOB_ID",
            "SLURM_CPUS_PER_TASK",
        ] {
            c.env_remove(k);
        }
        c
    }

    /// Runs a SLURM client tool to the end.
    fn tool(&self, name: &str, args: &[&str]) -> Output {
        self.command(program(name).unwrap())
            .args(args)
            .output()
            .unwrap()
    }

    /// The job ids in the queue.
    fn queue(&self) -> Vec<String> {
        let o = self.tool("squeue", &["-h", "-o", "%i %T"]);
        String::from_utf8_lossy(&o.stdout)
            .lines()
            .map(str::to_string)
            .collect()
    }

    /// A command's output and the daemons' logs' last lines, for a failure's message.
    fn logs(&self, o: &Output) -> String {
        let mut s = format!(
            "{}{}",
            String::from_utf8_lossy(&o.stdout),
            String::from_utf8_lossy(&o.stderr)
        );
        for log in ["munged", "slurmctld", "slurmd"] {
            let text =
                std::fs::read_to_string(self.path(&format!("log/{log}.log"))).unwrap_or_default();
            let tail: Vec<&str> = text.lines().rev().take(15).collect();
            s.push_str(&format!("\n--- {log}.log (last lines)\n"));
            for l in tail.iter().rev() {
                s.push_str(l);
                s.push('\n');
            }
        }
        s
    }

    /// A script of `examples/slurm/` with the experiment's environment.
    fn script(&self, name: &str, kind: &str, runs: &Path, env: &[(&str, &str)]) -> Output {
        let mut c = self.command(root().join("examples/slurm").join(name));
        c.arg(kind)
            .arg("--cpus-per-task=1")
            .env("CPT_ARENA", bin())
            .env("RUNS", runs)
            .env("SHARDS", "4");
        for (k, v) in env {
            c.env(k, v);
        }
        c.output().unwrap()
    }

    /// Waits until `file` exists and the queue is empty, at most `limit`; the jobs' logs on
    /// failure.
    fn wait_for(&self, file: &Path, runs: &Path, limit: Duration) {
        let start = Instant::now();
        loop {
            // The queue first: a merge that leaves it has written its file.
            let queue = self.queue();
            let written = file.exists();
            if written && queue.is_empty() {
                return;
            }
            if queue.is_empty() && start.elapsed() > Duration::from_secs(2) {
                panic!(
                    "the jobs left the queue without writing {}:\n{}",
                    file.display(),
                    job_logs(runs)
                );
            }
            if start.elapsed() > limit {
                panic!(
                    "{} not written after {} s; queue: {queue:?}\n{}",
                    file.display(),
                    limit.as_secs(),
                    job_logs(runs)
                );
            }
            std::thread::sleep(Duration::from_millis(100));
        }
    }

    /// Waits until the queue is empty.
    fn wait_empty(&self, limit: Duration) {
        let start = Instant::now();
        while !self.queue().is_empty() {
            assert!(
                start.elapsed() < limit,
                "jobs still queued after {} s: {:?}",
                limit.as_secs(),
                self.queue()
            );
            std::thread::sleep(Duration::from_millis(100));
        }
    }
}

impl Drop for Cluster {
    /// Cancels what is left in the queue, then stops slurmd, slurmctld and munged by their pids
    /// (SIGTERM, then SIGKILL after 10 s).
    fn drop(&mut self) {
        let ids: Vec<String> = self
            .queue()
            .iter()
            .filter_map(|l| l.split_whitespace().next().map(str::to_string))
            .collect();
        if !ids.is_empty() {
            let mut c = self.command(program("scancel").unwrap());
            let _ = c
                .args(&ids)
                .stdout(Stdio::null())
                .stderr(Stdio::null())
                .status();
            let start = Instant::now();
            while !self.queue().is_empty() && start.elapsed() < Duration::from_secs(10) {
                std::thread::sleep(Duration::from_millis(100));
            }
        }
        let pids: Vec<rustix::process::Pid> = ["slurmd.pid", "slurmctld.pid", "munge/munged.pid"]
            .iter()
            .filter_map(|f| std::fs::read_to_string(self.path(f)).ok())
            .filter_map(|s| s.trim().parse::<i32>().ok())
            .filter_map(rustix::process::Pid::from_raw)
            .collect();
        // All three stop at once; what has not stopped 10 s later is killed.
        for &pid in &pids {
            let _ = rustix::process::kill_process(pid, rustix::process::Signal::TERM);
        }
        let start = Instant::now();
        let alive = |pid: &rustix::process::Pid| {
            Path::new(&format!("/proc/{}", pid.as_raw_nonzero())).exists()
        };
        while pids.iter().any(alive) && start.elapsed() < Duration::from_secs(10) {
            std::thread::sleep(Duration::from_millis(50));
        }
        for &pid in pids.iter().filter(|p| alive(p)) {
            let _ = rustix::process::kill_process(pid, rustix::process::Signal::KILL);
        }
    }
}

/// Every job log under `runs/logs`, for a failure's message.
fn job_logs(runs: &Path) -> String {
    let mut s = String::new();
    let mut logs: Vec<PathBuf> = std::fs::read_dir(runs.join("logs"))
        .map(|d| d.filter_map(|e| e.ok().map(|e| e.path())).collect())
        .unwrap_or_default();
    logs.sort();
    for log in logs {
        s.push_str(&format!(
            "--- {}\n{}\n",
            log.display(),
            std::fs::read_to_string(&log).unwrap_or_default()
        ));
    }
    s
}

fn ok(o: &Output, what: &str) {
    assert!(
        o.status.success(),
        "{what}: {}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
}

fn same_bytes(a: &Path, b: &Path) {
    assert!(
        std::fs::read(a).unwrap() == std::fs::read(b).unwrap(),
        "{} and {} differ",
        a.display(),
        b.display()
    );
}

/// The shipped model cut to its first 300 training rows (the same kernel and normalisation,
/// not refitted), written into `dir`: what the scripts are tested with, the cluster's test
/// being about shards and merges, not the model. A process prepares it in a fraction of the
/// time the 1,500 rows take (their eigendecomposition, once per process, is the larger part
/// of a short task in the test profile).
fn cut_model(dir: &Path) -> PathBuf {
    crate::support::gp::shipped_model_cut(300, dir)
}

const BATCH: [&str; 8] = [
    "--arena",
    "arenas/robot-open.toml",
    "--controller",
    "gp",
    "--trials",
    "40",
    "--seed",
    "1",
];

/// The sweep the job array runs, with `trials` a point.
fn sweep_args(trials: &str) -> Vec<&str> {
    vec![
        "sweep",
        "--arena",
        "arenas/robot-open.toml",
        "--controller",
        "gp",
        "--scale",
        "10,20,30,40",
        "--trials",
        trials,
        "--seed",
        "1",
    ]
}

/// The sweep as a 4-task array (`submit.sh sweep`) and locally: the same `sweep.csv`.
/// `model`: the GP model file (None: the shipped one).
fn sweep_as_array(
    cluster: &Cluster,
    tmp: &Path,
    trials: &str,
    model: Option<&str>,
    limit: Duration,
) {
    let runs = tmp.join("sweep");
    let mut env = vec![("TRIALS", trials), ("SCALES", "10,20,30,40"), ("SEED", "1")];
    let mut local = Command::new(bin());
    local.args(sweep_args(trials));
    if let Some(m) = model {
        env.push(("MODEL", m));
        local.args(["--model", m]);
    }
    let submitted = cluster.script("submit.sh", "sweep", &runs, &env);
    ok(&submitted, "submit.sh sweep");
    let local = local
        .args(["--jobs", "1", "--out"])
        .arg(tmp.join("sweep-local"))
        .current_dir(root())
        .output()
        .unwrap();
    ok(&local, "the local sweep");
    cluster.wait_for(&runs.join("all/sweep.csv"), &runs, limit);
    same_bytes(
        &tmp.join("sweep-local/sweep.csv"),
        &runs.join("all/sweep.csv"),
    );
    same_bytes(
        &tmp.join("sweep-local/sweep.svg"),
        &runs.join("all/sweep.svg"),
    );
}

#[test]
fn job_arrays_on_a_one_node_cluster_merge_to_the_bytes_of_one_local_run() {
    let test_start = Instant::now();
    let Some(cluster) = cluster_or_skip() else {
        return;
    };
    let tmp = tempfile::tempdir().unwrap();
    let tmp = tmp.path();
    let model = cut_model(tmp);
    let model = model.to_str().unwrap();
    let env = [("TRIALS", "40"), ("SEED", "1"), ("MODEL", model)];

    // The reference: the batch on one machine, run while the array runs.
    let local_dir = tmp.join("local");
    let local = Command::new(bin())
        .arg("batch")
        .args(BATCH)
        .args(["--model", model, "--jobs", "1", "--out"])
        .arg(&local_dir)
        .current_dir(root())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();

    // 1. A 4-task array of the 40-trial batch and its dependent merge.
    let runs = tmp.join("batch");
    let submitted = cluster.script("submit.sh", "batch", &runs, &env);
    ok(&submitted, "submit.sh batch");
    let local = local.wait_with_output().unwrap();
    ok(&local, "the local batch");
    cluster.wait_for(
        &runs.join("all/summary.json"),
        &runs,
        Duration::from_secs(90),
    );
    for file in ["trials.jsonl", "summary.json"] {
        same_bytes(&local_dir.join(file), &runs.join("all").join(file));
    }
    eprintln!(
        "slurm: batch array merged at {:.0} s",
        test_start.elapsed().as_secs_f64()
    );
    let shard = std::fs::read_to_string(runs.join("shard-2/experiment.json")).unwrap();
    assert!(
        shard.contains("SLURM_ARRAY_TASK_ID=2, SLURM_ARRAY_TASK_COUNT=4"),
        "the shard's experiment.json says where its shard came from: {shard}"
    );

    // 2. A task cancelled mid-run: the merge is cancelled with it; resubmit.sh names the
    // unfinished shard, queues the array again with --resume, and the merge is the same.
    let runs = tmp.join("killed");
    let submitted = cluster.script("submit.sh", "batch", &runs, &env);
    ok(&submitted, "submit.sh batch");
    let text = String::from_utf8_lossy(&submitted.stdout).to_string();
    let array = text
        .split_whitespace()
        .nth(1)
        .unwrap_or_else(|| panic!("submit.sh printed no job id: {text}"))
        .to_string();
    let rows = |k: usize| {
        std::fs::read_to_string(runs.join(format!("shard-{k}/trials.jsonl")))
            .map_or(0, |t| t.lines().count())
    };
    // Shard K has 10 of the 40 trials: cancel the first that has begun and not finished.
    let start = Instant::now();
    let killed = loop {
        if let Some(k) = (0..4).find(|&k| (1..10).contains(&rows(k))) {
            ok(
                &cluster.tool("scancel", &[&format!("{array}_{k}")]),
                "scancel",
            );
            break k;
        }
        assert!(
            start.elapsed() < Duration::from_secs(60) && (0..4).any(|k| rows(k) < 10),
            "no task was caught mid-run (rows: {:?})\n{}",
            (0..4).map(rows).collect::<Vec<_>>(),
            job_logs(&runs)
        );
        std::thread::sleep(Duration::from_millis(10));
    };
    eprintln!(
        "slurm: cancelled at {:.0} s",
        test_start.elapsed().as_secs_f64()
    );
    cluster.wait_empty(Duration::from_secs(60));
    eprintln!(
        "slurm: queue empty at {:.0} s",
        test_start.elapsed().as_secs_f64()
    );
    assert!(
        !runs.join("all").exists(),
        "the merge ran though task {killed} was cancelled"
    );
    assert!(
        rows(killed) < 10,
        "shard {killed} finished though cancelled"
    );
    let resubmitted = cluster.script("resubmit.sh", "batch", &runs, &env);
    ok(&resubmitted, "resubmit.sh batch");
    let said = String::from_utf8_lossy(&resubmitted.stderr);
    assert!(
        said.contains(&format!("shard {killed}/4 has")),
        "resubmit.sh names the unfinished shard: {said}"
    );
    cluster.wait_for(
        &runs.join("all/summary.json"),
        &runs,
        Duration::from_secs(90),
    );
    for file in ["trials.jsonl", "summary.json"] {
        same_bytes(&local_dir.join(file), &runs.join("all").join(file));
    }

    eprintln!(
        "slurm: resubmitted array merged at {:.0} s",
        test_start.elapsed().as_secs_f64()
    );
    // 3. A sweep of 4 points as a job array and its merge: the local sweep's sweep.csv.
    sweep_as_array(&cluster, tmp, "20", Some(model), Duration::from_secs(120));
    eprintln!(
        "slurm: sweep merged at {:.0} s",
        test_start.elapsed().as_secs_f64()
    );

    // 4. The tunnel experiment (environment A, 4 trials a cell) as a 2-task array and its
    // merge: the local run's table.
    let runs = tmp.join("tunnel");
    let env = [
        ("TUNNEL_ENV", "open"),
        ("TRIALS", "4"),
        ("SEED", "0"),
        ("SHARDS", "2"),
        ("MODEL", model),
    ];
    let submitted = cluster.script("submit.sh", "tunnel", &runs, &env);
    ok(&submitted, "submit.sh tunnel");
    let local = Command::new(bin())
        .args(["tunnel", "--env", "open", "--trials", "4", "--seed", "0"])
        .args(["--model", model, "--jobs", "1", "--out"])
        .arg(tmp.join("tunnel-local"))
        .current_dir(root())
        .output()
        .unwrap();
    ok(&local, "the local tunnel");
    cluster.wait_for(&runs.join("all/table.csv"), &runs, Duration::from_secs(120));
    same_bytes(
        &tmp.join("tunnel-local/table.csv"),
        &runs.join("all/table.csv"),
    );
    same_bytes(
        &tmp.join("tunnel-local/open/start1/gp/trials.jsonl"),
        &runs.join("all/open/start1/gp/trials.jsonl"),
    );
    eprintln!(
        "slurm: the cluster's test took {:.0} s",
        test_start.elapsed().as_secs_f64()
    );
}

/// The target's sweep: 4 points x 200 trials as a job array on the one-node cluster, and
/// locally. Run it with `cargo test --test it -- slurm:: --ignored` (a few minutes).
#[test]
#[ignore = "4 x 200 trials twice: cargo test --test it -- slurm:: --ignored"]
fn a_4x200_sweep_as_a_job_array_equals_the_local_sweep() {
    let Some(cluster) = cluster_or_skip() else {
        return;
    };
    let tmp = tempfile::tempdir().unwrap();
    sweep_as_array(&cluster, tmp.path(), "200", None, Duration::from_secs(1200));
}
