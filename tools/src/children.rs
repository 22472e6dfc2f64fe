//! The cell's child processes: started in one process group, each dying with the
//! supervisor (parent-death signal), stopped in order with SIGTERM, and SIGKILL
//! only for one that does not stop in time. Only our own children are signalled,
//! by pid.

use anyhow::{bail, Context, Result};
use cell_shared::signals::Signal;
use std::os::unix::process::CommandExt;
use std::path::{Path, PathBuf};
use std::process::{Command, ExitStatus, Stdio};
use std::time::{Duration, Instant};

/// Where the cell's binaries are: `$CELL_BIN_DIR`, else beside this executable.
pub fn bin_dir() -> Result<PathBuf> {
    if let Some(dir) = std::env::var_os("CELL_BIN_DIR").filter(|d| !d.is_empty()) {
        return Ok(PathBuf::from(dir));
    }
    let exe = std::env::current_exe().context("cannot find this executable's path")?;
    Ok(exe.parent().map(Path::to_path_buf).unwrap_or_default())
}

/// The path of binary `name` in `dir`, or an error that says how to build it.
pub fn binary(dir: &Path, name: &str) -> Result<PathBuf> {
    let path = dir.join(name);
    if !path.is_file() {
        bail!(
            "{name} not found in {}: build the whole workspace first (cargo build --release --workspace), or point CELL_BIN_DIR at the binaries",
            dir.display()
        );
    }
    Ok(path)
}

/// A running (or ended) child.
#[derive(Debug)]
pub struct ChildProc {
    pub name: String,
    pub pid: i32,
    child: std::process::Child,
    pub exit: Option<ExitStatus>,
}

/// Describes how a child ended, for people.
pub fn describe_exit(status: &ExitStatus) -> String {
    use std::os::unix::process::ExitStatusExt;
    match (status.code(), status.signal()) {
        (Some(0), _) => "exited normally".into(),
        (Some(code), _) => format!("exited with code {code}"),
        (None, Some(sig)) => format!("was killed by signal {sig}{}", signal_name(sig)),
        _ => "ended".into(),
    }
}

fn signal_name(sig: i32) -> &'static str {
    match sig {
        libc::SIGKILL => " (SIGKILL)",
        libc::SIGTERM => " (SIGTERM)",
        libc::SIGINT => " (SIGINT)",
        libc::SIGSEGV => " (SIGSEGV)",
        libc::SIGABRT => " (SIGABRT)",
        _ => "",
    }
}

impl ChildProc {
    /// Starts `program args` as `name`, with `env` added to ours; stderr goes
    /// to `log` (appended). `group` is the process group to join (`None`: a new
    /// group led by this child).
    pub fn spawn(
        name: &str,
        program: &Path,
        args: &[String],
        env: &[(String, String)],
        log: &Path,
        group: Option<i32>,
    ) -> Result<Self> {
        let log_file = std::fs::OpenOptions::new()
            .create(true)
            .append(true)
            .open(log)
            .with_context(|| format!("cannot open log file {}", log.display()))?;
        let mut cmd = Command::new(program);
        cmd.args(args)
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .stderr(log_file)
            .env(cell_shared::logging::STDERR_IS_LOG_ENV, "1")
            .envs(env.iter().map(|(k, v)| (k, v)))
            .process_group(group.unwrap_or(0));
        // SAFETY: the hook runs in the child between fork and exec; it makes one
        // system call (prctl, async-signal-safe, no allocation) that only sets this
        // child's parent-death signal, so the child gets SIGTERM if the supervisor
        // dies, even by SIGKILL.
        unsafe {
            cmd.pre_exec(|| {
                rustix::process::set_parent_process_death_signal(Some(Signal::TERM))
                    .map_err(std::io::Error::from)
            });
        }
        let child = cmd
            .spawn()
            .with_context(|| format!("cannot start {name} ({})", program.display()))?;
        Ok(Self {
            name: name.to_string(),
            pid: child.id() as i32,
            child,
            exit: None,
        })
    }

    /// Polls the child; returns its status the first time it is seen ended.
    pub fn poll(&mut self) -> Option<ExitStatus> {
        if self.exit.is_some() {
            return None;
        }
        match self.child.try_wait() {
            Ok(Some(status)) => {
                self.exit = Some(status);
                Some(status)
            }
            _ => None,
        }
    }

    pub fn running(&self) -> bool {
        self.exit.is_none()
    }

    /// SIGKILL, for a child that is hung (it would not heed SIGTERM).
    pub fn kill(&self) {
        self.signal(Signal::KILL);
    }

    fn signal(&self, sig: Signal) {
        if self.running() {
            // Our own child, not reaped yet: the pid is still its.
            let _ = cell_shared::signals::send(self.pid, sig);
        }
    }
}

/// Stops `children` (a group stopped together, e.g. all agents) with SIGTERM,
/// waits up to `grace`, then SIGKILLs what is left. Returns the names of those
/// that had to be killed.
pub fn stop(children: &mut [&mut ChildProc], grace: Duration) -> Vec<String> {
    for c in children.iter() {
        c.signal(Signal::TERM);
    }
    let deadline = Instant::now() + grace;
    while Instant::now() < deadline
        && children.iter_mut().any(|c| {
            c.poll();
            c.running()
        })
    {
        std::thread::sleep(Duration::from_millis(20));
    }
    let mut killed = Vec::new();
    for c in children.iter_mut() {
        if c.running() {
            c.signal(Signal::KILL);
            let _ = c.child.wait().map(|s| c.exit = Some(s));
            killed.push(c.name.clone());
        }
    }
    killed
}
