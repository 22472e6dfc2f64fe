//! Bad input is refused with a clear error and loses nothing: cell files and
//! scenario files before anything starts; bad commands and strange frames at the
//! running sim.

use cell_shared::config::CellConfig;
use cell_shared::frames::*;
use cell_shared::ipc::{self, Inlet, Outlet};
use cell_shared::services::CellServices;
use cell_tests::*;
use std::process::Stdio;
use std::time::Duration;

fn refused(cell: &TestCell, args: &[&str]) -> String {
    let mut cmd = cell.command("cellctl");
    cmd.args(args).stderr(Stdio::piped());
    let mut p = Guarded::spawn("cellctl", cmd);
    let status = p.wait(Duration::from_secs(60));
    let err = p.stderr_text();
    assert_eq!(status.code(), Some(2), "refused with exit code 2: {err}");
    assert!(!cell.run_dir().join("pids").exists(), "nothing was started");
    assert!(cell.leftovers().is_empty());
    err
}

#[test]
fn invalid_cell_file_is_refused_before_anything_starts_naming_the_key() {
    let cell = TestCell::with_cell("badcell", |t| {
        *t = t.replace("z_levels = 8", "z_levels = 99")
    });
    let file = cell.cell_file.display().to_string();
    let err = refused(&cell, &["up", &file]);
    assert!(
        err.contains("grid.z_levels") && err.contains(&file),
        "{err}"
    );
    let unknown = TestCell::with_cell("badkey", |t| *t = t.replace("seed = 7", "sede = 7"));
    let err = refused(&unknown, &["up", &unknown.cell_file.display().to_string()]);
    assert!(err.contains("sede") && err.contains("line"), "{err}");
}

#[test]
fn bad_scenario_file_is_refused_naming_its_line_and_column() {
    let cell = TestCell::with_cell("badscen", |t| {
        *t = t.replace("[scenario]", "[scenario]\nfile = \"grid.txt\"");
    });
    let mut rows = vec![".".repeat(32); 32];
    rows[3] = format!("{}x{}", ".".repeat(5), ".".repeat(26));
    std::fs::write(cell.dir.join("grid.txt"), rows.join("\n") + "\n").expect("scenario file");
    let err = refused(&cell, &["up", &cell.cell_file.display().to_string()]);
    assert!(err.contains("grid.txt:4:6: unknown cell 'x'"), "{err}");
}

#[test]
fn bad_commands_are_rejected_and_strange_frames_ignored_and_counted() {
    // One robot: this test plays it.
    let cell = TestCell::one_robot("badcmd", |_| {});
    let config_cell = CellConfig::load(&cell.cell_file).expect("valid cell");
    let mut sim_cmd = cell.command("cell-sim");
    sim_cmd
        .arg("--cell")
        .arg(&cell.cell_file)
        .stderr(Stdio::null());
    let mut sim = Guarded::spawn("cell-sim", sim_cmd);

    std::env::set_var(ipc::PREFIX_ENV, &cell.prefix);
    let config = ipc::iox_config().expect("config");
    let node = ipc::create_node(&config, &cell.name, "test-robot").expect("node");
    let services = CellServices::new(&config_cell);
    let cmd: Outlet<ActuatorCmd> = Outlet::open(&node, &services).expect("outlet");
    let fb: Inlet<ActuatorFeedback> = Inlet::open(&node, &services).expect("inlet");
    let st: Inlet<SimState> = Inlet::open(&node, &services).expect("inlet");
    let mut seq = 0u64;
    let mut send = |sender: u32, robot: u32, kind: u8, d: [i8; 3], tick: u64, version: u32| {
        let mut c = ActuatorCmd::new(Header::new(sender, seq, tick, 0), robot, CommandKind::Noop);
        c.header.contract_version = version;
        c.kind = kind;
        c.dx = d[0];
        c.dy = d[1];
        c.dz = d[2];
        seq += 1;
        cmd.send(c).expect("send");
        seq - 1
    };
    let answer_within = |seq: u64, within: Duration| {
        wait_for(within, || {
            while let Ok(Some(f)) = fb.receive() {
                if f.cmd_seq == seq {
                    return Some(*f.payload());
                }
            }
            None
        })
    };
    let answer = |seq: u64| answer_within(seq, Duration::from_secs(20));
    let latest_state = |pred: &dyn Fn(&SimState) -> bool| {
        wait_for(Duration::from_secs(20), || {
            let mut found = None;
            while let Ok(Some(s)) = st.receive() {
                if pred(s.payload()) {
                    found = Some(*s.payload());
                }
            }
            found
        })
    };
    // Register (retry until the sim is up and answers).
    let registered = wait_for(Duration::from_secs(30), || {
        let s = send(
            1,
            1,
            CommandKind::Register as u8,
            [0; 3],
            0,
            CONTRACT_VERSION,
        );
        answer_within(s, Duration::from_millis(500))
            .filter(|f| f.outcome() == Some(Outcome::Registered))
    });
    assert!(registered.is_some(), "the sim answers a registration");
    let running =
        latest_state(&|s| s.phase() == Some(SimPhase::Running)).expect("the episode starts");
    let tick = running.header.tick;

    let s = send(
        1,
        1,
        CommandKind::Move as u8,
        [2, 0, 0],
        tick,
        CONTRACT_VERSION,
    );
    let f = answer(s).expect("an answer to an out-of-range move");
    assert_eq!(
        (f.outcome(), RejectReason::from_code(f.detail)),
        (Some(Outcome::Rejected), Some(RejectReason::OutOfRange))
    );

    let tool = TOOL_SENDER_BASE + 5;
    let s = send(
        tool,
        9,
        CommandKind::Noop as u8,
        [0; 3],
        tick + 1,
        CONTRACT_VERSION,
    );
    let f = answer(s).expect("an answer for an unknown robot");
    assert_eq!(
        (f.outcome(), RejectReason::from_code(f.detail)),
        (Some(Outcome::Rejected), Some(RejectReason::UnknownRobot))
    );

    let s = send(1, 1, 250, [0; 3], tick + 1, CONTRACT_VERSION);
    let f = answer(s).expect("an answer to an unknown command code");
    assert_eq!(
        RejectReason::from_code(f.detail),
        Some(RejectReason::UnknownCommand)
    );

    // Ignored without an answer, and counted.
    send(1, 1, CommandKind::Noop as u8, [0; 3], tick + 2, 99);
    send(
        77,
        1,
        CommandKind::Noop as u8,
        [0; 3],
        tick + 2,
        CONTRACT_VERSION,
    );
    let s = send(
        1,
        1,
        CommandKind::Noop as u8,
        [0; 3],
        tick + 2,
        CONTRACT_VERSION,
    );
    assert!(answer(s).is_some(), "the sim goes on");
    let counted =
        latest_state(&|s| s.frames_ignored >= 2).expect("ignored frames are counted in sim/state");
    assert_eq!(counted.frames_ignored, 2);
    let log = std::fs::read_to_string(cell.run_dir().join("sim.log")).unwrap_or_default();
    assert!(
        log.contains("contract version 99") && log.contains("unknown sender 77"),
        "clear log lines:\n{log}"
    );

    drop((cmd, fb, st, node));
    sim.signal(libc::SIGTERM);
    assert!(sim.wait(Duration::from_secs(20)).success());
    let left = cell.leftovers_after(Duration::from_secs(5));
    assert!(left.is_empty(), "left behind: {left:?}");
}
