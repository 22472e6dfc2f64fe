//! Bad input is refused with a clear error and loses nothing: cell files and
//! scenario files before anything starts; bad commands and strange frames at the
//! running sim.

use cell_shared::frames::*;
use cell_shared::ipc::Outlet;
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
    let cell = TestCell::with_cell("badcell", |c| c.grid.z_levels = 99);
    let file = cell.cell_file.display().to_string();
    let err = refused(&cell, &["up", &file]);
    assert!(
        err.contains("grid.z_levels") && err.contains(&file),
        "{err}"
    );
    // A key the cell file does not know (a typo of `seed`), put in the parsed file.
    let unknown = TestCell::new("badkey");
    let mut table: toml::Table =
        toml::from_str(&std::fs::read_to_string(&unknown.cell_file).expect("cell file"))
            .expect("TOML");
    let seed = table.remove("seed").expect("the cell file has a seed");
    table.insert("sede".into(), seed);
    std::fs::write(&unknown.cell_file, toml::to_string(&table).expect("TOML")).expect("write");
    let err = refused(&unknown, &["up", &unknown.cell_file.display().to_string()]);
    assert!(err.contains("sede") && err.contains("line"), "{err}");
    // An override out of range names the cell, the key, and the command line.
    let good = TestCell::new("override");
    let file = good.cell_file.display().to_string();
    for (args, origin) in [
        (vec!["up", "--episodes", "0"], "<embedded default cell>"),
        (vec!["up", &file, "--episodes", "0"], file.as_str()),
    ] {
        let err = refused(&good, &args);
        assert!(
            err.contains(&format!("{origin}: key `scenario.episodes`"))
                && err.contains("(with the command line's overrides)"),
            "{err}"
        );
    }
}

#[test]
fn bad_scenario_file_is_refused_naming_its_line_and_column() {
    let cell = TestCell::with_cell("badscen", |c| c.scenario.file = Some("grid.txt".into()));
    let mut rows = vec![".".repeat(32); 32];
    rows[3] = format!("{}x{}", ".".repeat(5), ".".repeat(26));
    std::fs::write(cell.dir.join("grid.txt"), rows.join("\n") + "\n").expect("scenario file");
    let err = refused(&cell, &["up", &cell.cell_file.display().to_string()]);
    assert!(err.contains("grid.txt:4:6: unknown cell 'x'"), "{err}");
    // What the grid cannot say is checked as closely: an opening where no wall is.
    rows[3] = format!("{}s{}", ".".repeat(5), ".".repeat(26));
    rows.push("@opening 1 1 0 1".into());
    std::fs::write(cell.dir.join("grid.txt"), rows.join("\n") + "\n").expect("scenario file");
    let err = refused(&cell, &["up", &cell.cell_file.display().to_string()]);
    assert!(
        err.contains("grid.txt:33:10: an opening outside its partition"),
        "{err}"
    );
}

/// The sim's answer to command `seq` of the test, if it comes within `within`.
fn answer(watch: &mut Watch, seq: u64, within: Duration) -> Option<ActuatorFeedback> {
    watch.until(within, |w| {
        w.feedbacks.iter().find(|f| f.cmd_seq == seq).copied()
    })
}

#[test]
fn bad_commands_are_rejected_and_strange_frames_ignored_and_counted() {
    // One robot: this test plays it.
    let cell = TestCell::one_robot("badcmd", |_| {});
    let mut watch = cell.watch();
    let cmd: Outlet<ActuatorCmd> = watch.outlet();
    let mut sim_cmd = cell.command("cell-sim");
    sim_cmd
        .arg("--cell")
        .arg(&cell.cell_file)
        .stderr(Stdio::null());
    let mut sim = Guarded::spawn("cell-sim", sim_cmd);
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
    // Register (ask again until the sim is up and answers).
    let deadline = std::time::Instant::now() + Duration::from_secs(30);
    let registered = loop {
        let s = send(
            1,
            1,
            CommandKind::Register as u8,
            [0; 3],
            0,
            CONTRACT_VERSION,
        );
        let f = answer(&mut watch, s, Duration::from_millis(500));
        if f.is_some_and(|f| f.outcome() == Some(Outcome::Registered)) {
            break true;
        }
        if std::time::Instant::now() > deadline {
            break false;
        }
    };
    assert!(registered, "the sim answers a registration");
    let running = watch
        .state(Duration::from_secs(20), |s| {
            s.phase() == Some(SimPhase::Running)
        })
        .expect("the episode starts");
    let tick = running.header.tick;

    let s = send(
        1,
        1,
        CommandKind::Move as u8,
        [2, 0, 0],
        tick,
        CONTRACT_VERSION,
    );
    let f =
        answer(&mut watch, s, Duration::from_secs(20)).expect("an answer to an out-of-range move");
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
    let f = answer(&mut watch, s, Duration::from_secs(20)).expect("an answer for an unknown robot");
    assert_eq!(
        (f.outcome(), RejectReason::from_code(f.detail)),
        (Some(Outcome::Rejected), Some(RejectReason::UnknownRobot))
    );

    let s = send(1, 1, 250, [0; 3], tick + 1, CONTRACT_VERSION);
    let f = answer(&mut watch, s, Duration::from_secs(20))
        .expect("an answer to an unknown command code");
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
    assert!(
        answer(&mut watch, s, Duration::from_secs(20)).is_some(),
        "the sim goes on"
    );
    let counted = watch
        .state(Duration::from_secs(20), |s| s.frames_ignored >= 2)
        .expect("ignored frames are counted in sim/state");
    assert_eq!(counted.frames_ignored, 2);
    let log = std::fs::read_to_string(cell.run_dir().join("sim.log")).unwrap_or_default();
    assert!(
        log.contains("contract version 99") && log.contains("unknown sender 77"),
        "clear log lines:\n{log}"
    );

    drop((cmd, watch));
    sim.signal(libc::SIGTERM);
    assert!(sim.wait(Duration::from_secs(20)).success());
    cell.assert_nothing_left();
}

#[test]
fn bench_options_that_cannot_be_measured_are_refused_naming_the_option() {
    let cell = TestCell::new("badbench");
    for (args, says) in [
        (vec!["bench", "social", "--robots", "9"], "from 1 to 8"),
        (vec!["bench", "social", "--robots", "0"], "from 1 to 8"),
        (vec!["bench", "social", "--episodes", "0"], "at least 1"),
        (vec!["bench", "social", "--rate-hz", "0"], "(0, 10000] Hz"),
        (
            vec!["bench", "social", "--ablate", "--seeds", "0"],
            "at least 1",
        ),
        (vec!["bench", "learning", "--families", "0"], "at least 1"),
        (vec!["bench", "afs", "--reps", "0"], "at least 1"),
        (vec!["bench", "record", "--seconds", "0"], "at least 1"),
        (vec!["bench", "record", "--side", "7"], "from 8 to 1024"),
    ] {
        let err = refused(&cell, &args);
        assert!(
            err.contains(args[args.len() - 2]) && err.contains(says),
            "{args:?}: {err}"
        );
    }
}
