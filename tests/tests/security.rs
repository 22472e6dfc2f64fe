//! The cell keeps to itself: its shared memory, iceoryx2 files and state are the
//! owner's only (iceoryx2's per-prefix `…global_mgmt` segment is iceoryx2's own),
//! none of its processes has a network socket, and an agent of another cell name
//! does not join it.

use cell_shared::frames::{ActuatorFeedback, Outcome};
use cell_tests::*;
use std::os::unix::fs::PermissionsExt;
use std::path::Path;
use std::process::Stdio;
use std::time::Duration;

/// Files and folders under `dir` (with `dir`) whose mode lets group or others in.
fn too_open(dir: &Path, name_has: Option<&str>, out: &mut Vec<String>) {
    for e in std::fs::read_dir(dir).into_iter().flatten().flatten() {
        let p = e.path();
        let Ok(meta) = std::fs::symlink_metadata(&p) else {
            continue;
        };
        let name = e.file_name().to_string_lossy().into_owned();
        let ours = name_has.is_none_or(|n| name.contains(n)) && !name.ends_with("global_mgmt");
        if ours && meta.permissions().mode() & 0o077 != 0 {
            out.push(format!(
                "{} {:o}",
                p.display(),
                meta.permissions().mode() & 0o777
            ));
        }
        if meta.is_dir() {
            too_open(&p, name_has, out);
        }
    }
}

#[test]
fn the_cell_is_private_offline_and_closed_to_other_cells() {
    let cell = TestCell::with_cell("security", |c| {
        c.clock.mode = cell_shared::config::ClockMode::Realtime;
    });
    let mut watch = cell.watch();
    let mut up = cell.spawn_up(&["--episodes", "2"]);
    watch.first_episode();
    drop(watch);

    // An agent of another cell, on the same machine and iceoryx2 prefix, trying
    // to join for the whole run.
    let other = cell.variant("other.toml", |c| c.name = "stranger".into());
    let mut stranger_cmd = cell.command("cell-agent");
    stranger_cmd
        .arg("--cell")
        .arg(&other)
        .arg("--run-dir")
        .arg(&cell.dir)
        .args(["robot", "--id", "1"])
        .stderr(Stdio::null());
    let mut stranger = Guarded::spawn("stranger", stranger_cmd);

    let mut open = Vec::new();
    too_open(Path::new("/dev/shm"), Some(&cell.prefix), &mut open);
    too_open(Path::new("/tmp/iceoryx2"), Some(&cell.prefix), &mut open);
    too_open(&cell.state_dir(), None, &mut open);
    assert!(open.is_empty(), "readable by others: {open:?}");
    let pids = run_pids(&cell);
    assert!(pids.len() >= 7, "sim, recorder and five agents: {pids:?}");
    for (name, pid) in &pids {
        let net = network_sockets(*pid);
        assert!(net.is_empty(), "{name} has a network socket ({net:?})");
    }
    up.wait_ok(Duration::from_secs(240));
    stranger.signal(libc::SIGTERM);
    assert!(
        stranger.wait(Duration::from_secs(20)).success(),
        "the stranger stops cleanly"
    );
    let registered = frames::<ActuatorFeedback>(&cell.recording(), "actuator/feedback")
        .into_iter()
        .filter(|f| f.cmd_sender == 1 && f.outcome() == Some(Outcome::Registered))
        .count();
    assert_eq!(registered, 1, "the stranger did not join as robot 1");
    let s = cell.summary();
    assert_eq!(s.tasks_done, s.tasks_total, "{s:?}");
    cell.assert_nothing_left();
}
