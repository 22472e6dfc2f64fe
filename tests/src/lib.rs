//! Helpers for multi-process tests. Each test cell gets its own cell name, its own
//! iceoryx2 prefix and its own state folder; every process a test starts is waited
//! for with a watchdog and, if it overstays, killed by its pid. After a test,
//! nothing of its prefix may be left in `/dev/shm` or `/tmp/iceoryx2` but
//! iceoryx2's own `…global_mgmt` segment.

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

    /// Like [`TestCell::new`], with `edit` applied to the cell file's text.
    pub fn with_cell(test: &str, edit: impl FnOnce(&mut String)) -> Self {
        let pid = std::process::id();
        let name = format!("t-{test}-{pid}");
        let prefix = format!("ct{pid}{}_", test.replace('-', ""));
        let dir = std::env::temp_dir().join(format!("cell-test-{test}-{pid}"));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).expect("test folder");
        let mut text = cell_shared::config::DEFAULT_CELL_TOML
            .replace("name = \"default\"", &format!("name = \"{name}\""))
            .replace(
                "register_timeout_ms = 10000",
                "register_timeout_ms = 120000",
            )
            .replace("stall_timeout_ms = 3000", "stall_timeout_ms = 60000");
        edit(&mut text);
        let cell_file = dir.join("cell.toml");
        std::fs::write(&cell_file, text).expect("cell file");
        Self {
            name,
            prefix,
            dir,
            cell_file,
        }
    }

    /// Like [`TestCell::with_cell`] with a single robot (id 1, home (2, 1)), no feeder
    /// or fixture agent, and no two-robot insertions.
    pub fn one_robot(test: &str, edit: impl FnOnce(&mut String)) -> Self {
        Self::with_cell(test, |t| {
            let cut = t.find("[[agents]]").expect("the default cell lists agents");
            t.truncate(cut);
            // One robot cannot hold and insert at once.
            *t = t.replace(
                "two_robot_insertions = true",
                "two_robot_insertions = false",
            );
            t.push_str(
                "[[agents]]\nkind = \"robot\"\nid = 1\nroles = [\"leader\"]\nhome = [2, 1]\n",
            );
            edit(t);
        })
    }

    /// Waits (at most 60 s) until the sim of this cell starts its first episode.
    pub fn wait_first_episode(&self) {
        self.wait_sim_log("episode 0:", "the cell starts its first episode");
    }

    /// Waits (at most a minute) until the sim's log says `text`; `what` says why.
    pub fn wait_sim_log(&self, text: &str, what: &str) {
        let log = self.run_dir().join("sim.log");
        wait_for(Duration::from_secs(60), || {
            std::fs::read_to_string(&log)
                .ok()
                .filter(|t| t.contains(text))
        })
        .expect(what);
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
    pub fn up_summary(&self, extra: &[&str]) -> serde_json::Value {
        let mut up = self.spawn_up(extra);
        let status = up.wait(Duration::from_secs(300));
        assert!(
            status.success(),
            "cellctl up failed: {status}\n{}",
            up.stderr_text()
        );
        read_json(&self.summary_path())
    }

    /// Where `cellctl up` started by [`TestCell::spawn_up`] writes its summary.
    pub fn summary_path(&self) -> PathBuf {
        self.dir.join("summary.json")
    }

    /// Starts `cellctl up --fresh --quiet EXTRA --summary …` on this cell in the
    /// background (stderr kept for the test to read).
    pub fn spawn_up(&self, extra: &[&str]) -> Guarded {
        let mut cmd = self.command("cellctl");
        cmd.args(["up", "--fresh", "--quiet"])
            .args(extra)
            .arg("--summary")
            .arg(self.summary_path())
            .arg(&self.cell_file)
            .stderr(Stdio::piped());
        Guarded::spawn("cellctl up", cmd)
    }

    /// Shared-memory and iceoryx2 files of this cell's prefix still present
    /// (iceoryx2's own `…global_mgmt` segment aside).
    pub fn leftovers(&self) -> Vec<String> {
        let mut found = Vec::new();
        if let Ok(entries) = std::fs::read_dir("/dev/shm") {
            for e in entries.flatten() {
                let n = e.file_name().to_string_lossy().into_owned();
                if n.starts_with(&self.prefix) && !n.ends_with("global_mgmt") {
                    found.push(format!("/dev/shm/{n}"));
                }
            }
        }
        walk(Path::new("/tmp/iceoryx2"), &mut |p| {
            let n = p
                .file_name()
                .map(|n| n.to_string_lossy().into_owned())
                .unwrap_or_default();
            if n.starts_with(&self.prefix) {
                found.push(p.display().to_string());
            }
        });
        found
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
}

impl Drop for TestCell {
    fn drop(&mut self) {
        // A failed test's folder (recording, logs) is kept when asked, to look into.
        if std::thread::panicking() && std::env::var_os("CELL_TEST_KEEP").is_some() {
            eprintln!("kept for inspection: {}", self.dir.display());
            return;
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

/// A cell file edit: real time at 100 Hz (where the recorder loses nothing).
pub fn realtime_100hz(t: &mut String) {
    *t = t
        .replace("mode = \"lockstep\"", "mode = \"realtime\"")
        .replace("rate_hz = 50.0", "rate_hz = 100.0");
}

/// Polls `f` until it returns `Some`, at most `timeout`.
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
    std::fs::read_to_string(cell.run_dir().join("pids"))
        .unwrap_or_default()
        .lines()
        .filter_map(|l| {
            let mut it = l.split_whitespace();
            Some((it.next()?.to_string(), it.next()?.parse().ok()?))
        })
        .collect()
}

/// Reads a JSON file.
pub fn read_json(path: &Path) -> serde_json::Value {
    let text = std::fs::read_to_string(path)
        .unwrap_or_else(|e| panic!("cannot read {}: {e}", path.display()));
    serde_json::from_str(&text).unwrap_or_else(|e| panic!("{} is not JSON: {e}", path.display()))
}

/// One message of a recording: its topic (after `cell/<name>/`), log time and frame.
#[derive(Debug, Clone)]
pub struct Recorded {
    pub topic: String,
    pub log_time: u64,
    pub frame: serde_json::Value,
}

/// Every message of an MCAP recording in log-time order (the work-space grids
/// left out).
pub fn read_recording(path: &Path) -> Vec<Recorded> {
    let bytes = std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let mut out: Vec<Recorded> = mcap::MessageStream::new(&bytes)
        .expect("an MCAP file")
        .map(|m| m.expect("a whole message"))
        .filter(|m| !m.channel.topic.ends_with("/grid"))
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

/// The recorder's own account (the `record.json` beside the recording).
pub fn recorder_lost(cell: &TestCell) -> u64 {
    read_json(&cell.run_dir().join("record.json"))["lost"]
        .as_u64()
        .unwrap_or(u64::MAX)
}
