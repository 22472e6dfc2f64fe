//! `tools/launch-cell.sh` starts the processes one by one; `cellctl down` stops
//! the group it started.

use cell_tests::*;
use std::process::{Command, Stdio};
use std::time::Duration;

#[test]
fn script_launches_the_cell_and_cellctl_down_stops_it() {
    let cell = TestCell::new("script");
    let script = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../tools/launch-cell.sh");
    let mut cmd = Command::new("bash");
    cmd.arg(&script)
        .arg(&cell.cell_file)
        .env("CELL_BIN_DIR", bin_dir())
        .env(cell_shared::ipc::PREFIX_ENV, &cell.prefix)
        .env(cell_shared::paths::STATE_DIR_ENV, cell.state_dir())
        .stdin(Stdio::null())
        .stderr(Stdio::piped());
    let mut watch = cell.watch();
    let mut script = Guarded::spawn("launch-cell.sh", cmd);
    let tasks = watch.state(Duration::from_secs(120), |s| s.episode >= 1);
    drop(watch);
    let mut down = cell.command("cellctl");
    down.args(["down", &cell.name]).stderr(Stdio::null());
    let mut down = Guarded::spawn("cellctl down", down);
    assert!(down.wait(Duration::from_secs(60)).success());
    let status = script.wait(Duration::from_secs(60));
    let err = script.stderr_text();
    assert!(
        tasks.is_some(),
        "the scripted cell ran an episode to its end; script said:\n{err}"
    );
    assert!(
        status.success(),
        "the script stops cleanly on cellctl down: {status}\n{err}"
    );
    assert!(err.contains("is down"), "{err}");
    assert!(!cell.run_dir().join("supervisor.pid").exists());
    cell.assert_nothing_left();
}
