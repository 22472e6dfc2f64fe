//! Helpers for multi-process tests. Each test cell gets its own cell name, its own
//! iceoryx2 prefix and its own state folder; its cell file is written from the
//! config types (an edit names fields, it cannot silently miss); every process a
//! test starts is waited for with a watchdog and, if it overstays, killed by its
//! pid. A test waits on events — a frame ([`Watch`]), a ready or pid file, the
//! summary — never on a sleep or a log line. After a test, nothing of its prefix
//! may be left in `/dev/shm` or `/tmp/iceoryx2` but iceoryx2's own
//! `…global_mgmt` segment, which the test cell removes when it is dropped.

use cell_shared::config::{CellConfig, ClockMode};
use cell_shared::frames::*;
use cell_shared::ipc::{self, Inlet, Ipc, Outlet};
use cell_shared::services::{CellServices, FixedFrame, RECORDER_BUFFER_FACTOR};
pub use cell_tools::record::RecordSummary;
pub use cell_tools::summary::Summary;
use iceoryx2::node::Node;
use serde::de::DeserializeOwned;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::time::{Duration, Instant};

/// The folder with the workspace's binaries (`target/<profile>`), or
/// `$CELL_BIN_DIR`.
pub fn bin_dir() -> PathBuf {
    if let Some(d) = std::env::var_os("CELL_BIN_DIR") {
        return PathBuf::from(d);
    }
    let exe = std::env::current_exe().expect("test executable path");
    // target/<profile>/deps/<test> → target/<profile>
    let dir = exe
        .parent()
        .and_then(Path::parent)
        .expect("target folder")
        .to_path_buf();
    for b in ["cellctl", "cell-sim", "cell-agent"] {
        assert!(
            dir.join(b).is_file(),
            "{b} is not built in {}: run `cargo build --workspace --bins` before `cargo test` (the README's test command does both)",
            dir.display()
        );
    }
    dir
}

/// A cell of one test: name, iceoryx2 prefix, state folder, cell file.
#[derive(Debug)]
pub struct TestCell {
    pub name: String,
    pub prefix: String,
    pub dir: PathBuf,
    pub cell_file: PathBuf,
}

impl TestCell {
    /// A copy of the default cell named after `test`, with generous lockstep
    /// timeouts (a loaded 2-core machine must not drop a slow robot).
    pub fn new(test: &str) -> Self {
        Self::with_cell(test, |_| {})
    }

    /// Like [`TestCell::new`], with `edit` applied to the cell.
    pub fn with_cell(test: &str, edit: impl FnOnce(&mut CellConfig)) -> Self {
        let pid = std::process::id();
        let name = format!("t-{test}-{pid}");
        let prefix = format!("ct{pid}{}_", test.replace('-', ""));
        let dir = std::env::temp_dir().join(format!("cell-test-{test}-{pid}"));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).expect("test folder");
        let mut cell = CellConfig::default_cell();
        cell.name = name.clone();
        cell.clock.register_timeout_ms = 120_000;
        cell.clock.stall_timeout_ms = 60_000;
        edit(&mut cell);
        let cell_file = dir.join("cell.toml");
        std::fs::write(&cell_file, cell.to_toml()).expect("cell file");
        Self {
            name,
            prefix,
            dir,
            cell_file,
        }
    }

    /// Like [`TestCell::with_cell`] with a single robot (id 1, home (2, 1), the
    /// leader), no feeder or fixture agent, and no two-robot insertions.
    pub fn one_robot(test: &str, edit: impl FnOnce(&mut CellConfig)) -> Self {
        Self::with_cell(test, |c| {
            c.agents.retain(|a| a.id == 1);
            c.agents[0].roles = vec![cell_shared::config::Role::Leader];
            // One robot cannot hold and insert at once.
            c.scenario.two_robot_insertions = false;
            edit(c);
        })
    }

    /// The cell as its file says.
    pub fn config(&self) -> CellConfig {
        CellConfig::load(&self.cell_file).expect("the test's cell file is valid")
    }

    /// Writes another cell file `file` in the test's folder: this cell with `edit`
    /// applied.
    pub fn variant(&self, file: &str, edit: impl FnOnce(&mut CellConfig)) -> PathBuf {
        let mut c = self.config();
        edit(&mut c);
        let path = self.dir.join(file);
        std::fs::write(&path, c.to_toml()).expect("cell file");
        path
    }

    /// Watches this cell's frames (made before the cell, it misses none).
    pub fn watch(&self) -> Watch {
        Watch::new(self, &self.config())
    }

    pub fn state_dir(&self) -> PathBuf {
        self.dir.join("state")
    }

    pub fn run_dir(&self) -> PathBuf {
        self.state_dir().join(&self.name).join("run")
    }

    /// A command for one of the workspace's binaries, in this cell's isolation.
    pub fn command(&self, binary: &str) -> Command {
        let mut c = Command::new(bin_dir().join(binary));
        c.env(cell_shared::ipc::PREFIX_ENV, &self.prefix)
            .env(cell_shared::paths::STATE_DIR_ENV, self.state_dir())
            .env("RUST_LOG", "info")
            .stdin(Stdio::null());
        c
    }

    /// Runs `cellctl ARGS` in this cell's isolation (watchdog: 60 s); returns the
    /// exit code, stdout and stderr.
    pub fn cellctl(&self, args: &[&str]) -> (i32, String, String) {
        let mut cmd = self.command("cellctl");
        cmd.args(args).stdout(Stdio::piped()).stderr(Stdio::piped());
        let mut p = Guarded::spawn("cellctl", cmd);
        let status = p.wait(Duration::from_secs(60));
        let mut out = String::new();
        if let Some(o) = p.child.stdout.as_mut() {
            use std::io::Read;
            let _ = o.read_to_string(&mut out);
        }
        (status.code().unwrap_or(-1), out, p.stderr_text())
    }

    /// Runs `cellctl up --fresh --quiet EXTRA --summary S CELL_FILE` to its end
    /// (watchdog: 300 s), checks it exits 0, and returns the summary.
    pub fn up_summary(&self, extra: &[&str]) -> Summary {
        self.up_summary_of(&self.cell_file, true, extra)
    }

    /// Where `cellctl up` started by [`TestCell::spawn_up`] writes its summary.
    pub fn summary_path(&self) -> PathBuf {
        self.dir.join("summary.json")
    }

    /// The summary of the last `cellctl up`.
    pub fn summary(&self) -> Summary {
        read_summary(&self.summary_path())
    }

    /// The recorder's account of the last run.
    pub fn record_summary(&self) -> RecordSummary {
        read_typed(&self.run_dir().join("record.json"))
    }

    /// The recording of the last run.
    pub fn recording(&self) -> Vec<Recorded> {
        read_recording(&self.run_dir().join("record.mcap"))
    }

    /// Starts `cellctl up --fresh --quiet EXTRA --summary …` on this cell in the
    /// background (stderr kept for the test to read).
    pub fn spawn_up(&self, extra: &[&str]) -> Guarded {
        self.spawn_up_of(&self.cell_file, true, extra)
    }

    /// Starts `cellctl up [--fresh] --quiet EXTRA --summary … CELL_FILE` in the
    /// background: without `fresh`, the agents keep what earlier runs of this
    /// test's cell learned.
    pub fn spawn_up_of(&self, cell_file: &Path, fresh: bool, extra: &[&str]) -> Guarded {
        let mut cmd = self.command("cellctl");
        cmd.arg("up")
            .args(fresh.then_some("--fresh"))
            .arg("--quiet")
            .args(extra)
            .arg("--summary")
            .arg(self.summary_path())
            .arg(cell_file)
            .stderr(Stdio::piped());
        Guarded::spawn("cellctl up", cmd)
    }

    /// [`TestCell::up_summary`] of another cell file of this test, fresh or not.
    pub fn up_summary_of(&self, cell_file: &Path, fresh: bool, extra: &[&str]) -> Summary {
        let mut up = self.spawn_up_of(cell_file, fresh, extra);
        let status = up.wait(Duration::from_secs(300));
        assert!(
            status.success(),
            "cellctl up failed: {status}\n{}",
            up.stderr_text()
        );
        self.summary()
    }

    /// The pid of process `name` of the running cell (from `run/pids`).
    pub fn pid_of(&self, name: &str) -> i32 {
        run_pids(self)
            .into_iter()
            .find(|(n, _)| n == name)
            .unwrap_or_else(|| panic!("{name} in the pid list"))
            .1
    }

    /// The iceoryx2 prefix of every host of the cell (the first host's is
    /// [`TestCell::prefix`]).
    pub fn prefixes(&self) -> Vec<String> {
        let (Ok(cell), Ok(base)) = (
            CellConfig::load(&self.cell_file),
            ipc::iox_config_with_prefix(Some(&self.prefix)),
        ) else {
            return vec![self.prefix.clone()];
        };
        (0..cell.hosts.len().max(1))
            .filter_map(|i| ipc::host_config(&base, &cell, i).ok())
            .map(|c| c.global.prefix.to_string())
            .collect()
    }

    /// Shared-memory and iceoryx2 files of this cell's prefixes (one a host)
    /// still present (iceoryx2's own `…global_mgmt` segment aside).
    pub fn leftovers(&self) -> Vec<String> {
        let prefixes = self.prefixes();
        let ours = |n: &str| prefixes.iter().any(|p| n.starts_with(p.as_str()));
        let mut found = Vec::new();
        if let Ok(entries) = std::fs::read_dir("/dev/shm") {
            for e in entries.flatten() {
                let n = e.file_name().to_string_lossy().into_owned();
                if ours(&n) && !n.ends_with("global_mgmt") {
                    found.push(format!("/dev/shm/{n}"));
                }
            }
        }
        walk(Path::new("/tmp/iceoryx2"), &mut |p| {
            let n = p
                .file_name()
                .map(|n| n.to_string_lossy().into_owned())
                .unwrap_or_default();
            if ours(&n) {
                found.push(p.display().to_string());
            }
        });
        found
    }

    /// Asserts that nothing of this cell's prefix is left (within 5 s: iceoryx2
    /// removes some lazily).
    pub fn assert_nothing_left(&self) {
        let left = self.leftovers_after(Duration::from_secs(5));
        assert!(left.is_empty(), "left behind: {left:?}");
    }

    /// Waits until every leftover is gone (iceoryx2 removes some lazily) or
    /// `timeout` passes; returns what is left.
    pub fn leftovers_after(&self, timeout: Duration) -> Vec<String> {
        let deadline = Instant::now() + timeout;
        loop {
            let left = self.leftovers();
            if left.is_empty() || Instant::now() > deadline {
                return left;
            }
            std::thread::sleep(Duration::from_millis(100));
        }
    }

    /// Each log of the run folders (the cell's, and each machine part's of its
    /// own state folder): its last `per_log` warnings and errors, and its last
    /// lines.
    pub fn warnings_of_run(&self, per_log: usize) -> String {
        let mut logs: Vec<PathBuf> = Vec::new();
        for state in std::fs::read_dir(&self.dir).into_iter().flatten().flatten() {
            let run = state.path().join(&self.name).join("run");
            logs.extend(
                std::fs::read_dir(run)
                    .into_iter()
                    .flatten()
                    .flatten()
                    .map(|e| e.path())
                    .filter(|p| p.extension().is_some_and(|x| x == "log")),
            );
        }
        logs.sort();
        let mut out = String::new();
        for log in logs {
            let text = std::fs::read_to_string(&log).unwrap_or_default();
            let lines: Vec<&str> = text.lines().collect();
            let warnings: Vec<&str> = lines
                .iter()
                .copied()
                .filter(|l| l.contains(" WARN ") || l.contains(" ERROR "))
                .collect();
            out += &format!("--- {} ({} warnings):\n", log.display(), warnings.len());
            for l in &warnings[warnings.len().saturating_sub(per_log)..] {
                out += l;
                out.push('\n');
            }
            out += "    … last lines:\n";
            for l in &lines[lines.len().saturating_sub(3)..] {
                out += l;
                out.push('\n');
            }
        }
        out
    }
}

impl Drop for TestCell {
    fn drop(&mut self) {
        if std::thread::panicking() {
            // What went wrong in the processes, beside the assertion (CI keeps
            // no folder).
            eprint!("{}", self.warnings_of_run(20));
        }
        // A failed test's folder (recording, logs) is kept when asked, to look into.
        if std::thread::panicking() && std::env::var_os("CELL_TEST_KEEP").is_some() {
            eprintln!("kept for inspection: {}", self.dir.display());
            return;
        }
        // The prefixes are this test's alone and its processes are gone.
        for prefix in self.prefixes() {
            ipc::remove_management_segment(&prefix);
        }
        let _ = std::fs::remove_dir_all(&self.dir);
    }
}

fn walk(dir: &Path, f: &mut dyn FnMut(&Path)) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for e in entries.flatten() {
        let p = e.path();
        if p.is_dir() {
            walk(&p, f);
        } else {
            f(&p);
        }
    }
}

/// A test's own node on a cell: subscribed to its state, feedback and commands
/// with the cell's QoS (it makes the services when the cell is not up yet, so it
/// misses nothing), and blocking on their events until a frame says what the
/// test waits for. Drop it before checking for leftovers.
pub struct Watch {
    state: Inlet<SimState>,
    feedback: Inlet<ActuatorFeedback>,
    cmd: Inlet<ActuatorCmd>,
    sensor: Inlet<FixtureSensor>,
    social: Inlet<SocialState>,
    node: Node<Ipc>,
    services: CellServices,
    /// Everything seen so far.
    pub seen: Seen,
}

/// The frames a [`Watch`] has seen, oldest first.
#[derive(Debug, Default)]
pub struct Seen {
    pub states: Vec<SimState>,
    pub feedbacks: Vec<ActuatorFeedback>,
    pub cmds: Vec<ActuatorCmd>,
    /// The fixture's sensor (a test reads it as a tool may).
    pub sensors: Vec<FixtureSensor>,
    /// What the agents said of their social side (`agent/social`).
    pub socials: Vec<SocialState>,
}

impl std::fmt::Debug for Watch {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Watch").field("seen", &self.seen).finish()
    }
}

impl Watch {
    fn new(cell: &TestCell, config: &CellConfig) -> Self {
        let iox = ipc::iox_config_with_prefix(Some(&cell.prefix)).expect("config");
        let node = ipc::create_node(&iox, &cell.name, "test-watch").expect("node");
        let services = CellServices::new(config);
        let all = Some(services.sizing.buffer * RECORDER_BUFFER_FACTOR);
        Self {
            state: Inlet::open_with_buffer(&node, &services, all).expect("sim/state"),
            feedback: Inlet::open_with_buffer(&node, &services, all).expect("feedback"),
            cmd: Inlet::open_with_buffer(&node, &services, all).expect("actuator/cmd"),
            sensor: Inlet::open_with_buffer(&node, &services, all).expect("fixture/sensor"),
            social: Inlet::open_with_buffer(&node, &services, all).expect("agent/social"),
            node,
            services,
            seen: Seen::default(),
        }
    }

    /// A publisher of the test's own on the cell (to play an agent, or a tool).
    pub fn outlet<T: FixedFrame>(&self) -> Outlet<T> {
        Outlet::open(&self.node, &self.services).expect("an outlet")
    }

    /// Blocks until `done` finds what it looks for in what was seen, or
    /// `timeout` passes.
    pub fn until<T>(
        &mut self,
        timeout: Duration,
        mut done: impl FnMut(&Seen) -> Option<T>,
    ) -> Option<T> {
        let deadline = Instant::now() + timeout;
        let waitset = ipc::waitset().expect("wait set");
        let _guards = [
            waitset.attach_notification(&self.state.listener),
            waitset.attach_notification(&self.feedback.listener),
            waitset.attach_notification(&self.cmd.listener),
            waitset.attach_notification(&self.sensor.listener),
            waitset.attach_notification(&self.social.listener),
        ];
        loop {
            let _ = self.state.clear_events();
            let _ = self.feedback.clear_events();
            let _ = self.cmd.clear_events();
            let _ = self.sensor.clear_events();
            let _ = self.social.clear_events();
            while let Ok(Some(s)) = self.social.receive() {
                self.seen.socials.push(*s.payload());
            }
            while let Ok(Some(s)) = self.sensor.receive() {
                self.seen.sensors.push(*s.payload());
            }
            while let Ok(Some(s)) = self.state.receive() {
                self.seen.states.push(*s.payload());
            }
            while let Ok(Some(f)) = self.feedback.receive() {
                self.seen.feedbacks.push(*f.payload());
            }
            while let Ok(Some(c)) = self.cmd.receive() {
                self.seen.cmds.push(*c.payload());
            }
            if let Some(v) = done(&self.seen) {
                return Some(v);
            }
            let left = deadline.checked_duration_since(Instant::now())?;
            let _ = waitset.wait_and_process_once_with_timeout(
                |_| iceoryx2::prelude::CallbackProgression::Stop,
                left,
            );
        }
    }

    /// The latest state (from now on or already seen) that `pred` accepts.
    pub fn state(
        &mut self,
        timeout: Duration,
        pred: impl Fn(&SimState) -> bool,
    ) -> Option<SimState> {
        self.until(timeout, |w| {
            w.states.iter().rev().find(|s| pred(s)).copied()
        })
    }

    /// Waits until the cell runs its first episode.
    pub fn first_episode(&mut self) -> SimState {
        self.state(Duration::from_secs(120), |s| {
            s.phase() == Some(SimPhase::Running)
        })
        .expect("the cell starts its first episode")
    }

    /// Waits until the sim has answered `count` registrations of agent `id`.
    pub fn registrations(&mut self, id: u32, count: usize, timeout: Duration) -> bool {
        self.until(timeout, |w| {
            let n = w
                .feedbacks
                .iter()
                .filter(|f| f.cmd_sender == id && f.outcome() == Some(Outcome::Registered))
                .count();
            (n >= count).then_some(())
        })
        .is_some()
    }
}

/// A child process with a watchdog: if it is still running when the guard is
/// dropped (the test failed or timed out), it is killed by its pid.
#[derive(Debug)]
pub struct Guarded {
    pub child: Child,
    pub name: String,
}

impl Guarded {
    pub fn spawn(name: &str, mut cmd: Command) -> Self {
        let child = cmd
            .spawn()
            .unwrap_or_else(|e| panic!("cannot start {name}: {e}"));
        Self {
            child,
            name: name.to_string(),
        }
    }

    pub fn pid(&self) -> i32 {
        self.child.id() as i32
    }

    /// Waits for the exit, at most `timeout`; panics (killing it) past that.
    pub fn wait(&mut self, timeout: Duration) -> ExitStatus {
        let deadline = Instant::now() + timeout;
        loop {
            if let Some(s) = self.child.try_wait().expect("try_wait") {
                return s;
            }
            if Instant::now() > deadline {
                let _ = self.child.kill();
                let _ = self.child.wait();
                panic!(
                    "{} did not end within {timeout:?}: killed by the watchdog",
                    self.name
                );
            }
            std::thread::sleep(Duration::from_millis(50));
        }
    }

    /// Waits for the exit (at most `timeout`) and asserts it was a success.
    pub fn wait_ok(&mut self, timeout: Duration) {
        let status = self.wait(timeout);
        if !status.success() {
            let err = self.stderr_text();
            panic!("{} failed: {status}\n{err}", self.name);
        }
    }

    /// Sends `sig` to this child (ours, by pid).
    pub fn signal(&self, sig: i32) {
        // SAFETY: a signal to our own child process, not yet reaped.
        unsafe { libc::kill(self.pid(), sig) };
    }

    /// Reads what the child wrote to a piped stderr (after it ended).
    pub fn stderr_text(&mut self) -> String {
        use std::io::Read;
        let mut s = String::new();
        if let Some(e) = self.child.stderr.as_mut() {
            let _ = e.read_to_string(&mut s);
        }
        s
    }
}

impl Drop for Guarded {
    fn drop(&mut self) {
        if let Ok(None) = self.child.try_wait() {
            let _ = self.child.kill();
            let _ = self.child.wait();
        }
    }
}

/// A cell edit: real time at 100 Hz (where the recorder loses nothing).
pub fn realtime_100hz(c: &mut CellConfig) {
    c.clock.mode = ClockMode::Realtime;
    c.clock.rate_hz = 100.0;
}

/// Polls `f` until it returns `Some`, at most `timeout` (for files that say a
/// process is ready; frames are waited for with a [`Watch`]).
pub fn wait_for<T>(timeout: Duration, mut f: impl FnMut() -> Option<T>) -> Option<T> {
    let deadline = Instant::now() + timeout;
    loop {
        if let Some(v) = f() {
            return Some(v);
        }
        if Instant::now() > deadline {
            return None;
        }
        std::thread::sleep(Duration::from_millis(50));
    }
}

/// The pids `cellctl up` wrote into the run folder: `(name, pid)`.
pub fn run_pids(cell: &TestCell) -> Vec<(String, i32)> {
    cell_tools::up::read_pids(&cell.run_dir())
}

/// Reads a JSON file as `T`.
pub fn read_typed<T: DeserializeOwned>(path: &Path) -> T {
    let text = std::fs::read_to_string(path)
        .unwrap_or_else(|e| panic!("cannot read {}: {e}", path.display()));
    serde_json::from_str(&text).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// Reads a summary of `cellctl up`.
pub fn read_summary(path: &Path) -> Summary {
    read_typed(path)
}

/// One message of a recording: its topic (after `cell/<name>/`), log time and frame.
#[derive(Debug, Clone)]
pub struct Recorded {
    pub topic: String,
    pub log_time: u64,
    pub frame: serde_json::Value,
}

impl Recorded {
    /// The frame as its type.
    pub fn typed<T: DeserializeOwned>(&self) -> T {
        serde_json::from_value(self.frame.clone())
            .unwrap_or_else(|e| panic!("a {} frame: {e}: {}", self.topic, self.frame))
    }
}

/// The frames of `topic` in a recording, as their type, in log-time order.
pub fn frames<T: DeserializeOwned>(rec: &[Recorded], topic: &str) -> Vec<T> {
    rec.iter()
        .filter(|r| r.topic == topic)
        .map(Recorded::typed)
        .collect()
}

/// The collaboration frames of a recording with what each says (a frame that
/// does not decode is left out: no agent acts on it either).
pub fn messages(rec: &[Recorded]) -> Vec<(Collab, Message)> {
    frames::<Collab>(rec, "collab")
        .into_iter()
        .filter_map(|c| Some((c, c.message().ok()?)))
        .collect()
}

/// Every message of an MCAP recording in log-time order (the live view's
/// channels left out).
pub fn read_recording(path: &Path) -> Vec<Recorded> {
    let bytes = std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let mut out: Vec<Recorded> = mcap::MessageStream::new(&bytes)
        .expect("an MCAP file")
        .map(|m| m.expect("a whole message"))
        .filter(|m| !cell_tools::scene::is_view_topic(&m.channel.topic))
        .map(|m| Recorded {
            topic: m
                .channel
                .topic
                .splitn(3, '/')
                .nth(2)
                .unwrap_or_default()
                .to_string(),
            log_time: m.log_time,
            frame: message_json(&m),
        })
        .collect();
    out.sort_by_key(|r| r.log_time);
    out
}

/// A recorded message as JSON; a protobuf map frame decoded into the same shape
/// (`user_header`, `len`, `payload`).
pub fn message_json(m: &mcap::Message) -> serde_json::Value {
    if m.channel.message_encoding == "protobuf" {
        let (h, cells) = cell_shared::frames::map_proto::decode(&m.data).expect("a cell.MapFrame");
        return serde_json::json!({
            "user_header": serde_json::to_value(h).expect("a header"),
            "len": cells.len(),
            "payload": cells,
        });
    }
    serde_json::from_slice(&m.data).expect("a JSON message")
}

/// Socket inodes process `pid` holds.
fn socket_inodes(pid: i32) -> Vec<String> {
    std::fs::read_dir(format!("/proc/{pid}/fd"))
        .into_iter()
        .flatten()
        .flatten()
        .filter_map(|e| std::fs::read_link(e.path()).ok())
        .filter_map(|l| {
            l.to_str()?
                .strip_prefix("socket:[")?
                .strip_suffix(']')
                .map(str::to_string)
        })
        .collect()
}

/// The inodes of the TCP and UDP sockets process `pid` holds.
pub fn network_sockets(pid: i32) -> Vec<String> {
    let net: String = ["tcp", "tcp6", "udp", "udp6"]
        .iter()
        .map(|f| std::fs::read_to_string(format!("/proc/net/{f}")).unwrap_or_default())
        .collect();
    let inodes: Vec<&str> = net
        .lines()
        .filter_map(|l| l.split_whitespace().nth(9))
        .collect();
    socket_inodes(pid)
        .into_iter()
        .filter(|s| inodes.contains(&s.as_str()))
        .collect()
}

/// The paths of the Unix sockets process `pid` holds that have one (listening
/// or accepted ones).
pub fn unix_socket_paths(pid: i32) -> Vec<String> {
    let unix = std::fs::read_to_string("/proc/net/unix").unwrap_or_default();
    let mine = socket_inodes(pid);
    unix.lines()
        .skip(1)
        .filter_map(|l| {
            let f: Vec<&str> = l.split_whitespace().collect();
            (f.len() >= 8 && mine.iter().any(|i| i == f[6])).then(|| f[7].to_string())
        })
        .collect()
}
