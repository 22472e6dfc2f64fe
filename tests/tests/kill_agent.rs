//! An agent killed with SIGKILL: `cellctl up` reports it, starts it again (its
//! restart policy), the robot rejoins, and after `cellctl down` nothing of the cell
//! is left in shared memory. A hung agent is found by its silence, killed and
//! started again. A node whose process died half-way through removing it is
//! cleaned too.

use cell_shared::frames::SimPhase;
use cell_tests::*;
use std::process::Stdio;
use std::time::Duration;

#[test]
fn killed_agent_is_reported_restarted_and_leaves_no_stale_shared_memory() {
    let cell = TestCell::new("kill");
    let mut watch = cell.watch();
    let mut up = cell.spawn_up(&[]);
    watch.first_episode();
    let victim = cell.pid_of("robot-2");
    // SAFETY: robot-2 is a child of the cellctl up this test started.
    unsafe { libc::kill(victim, libc::SIGKILL) };
    // Its policy (on-failure) starts it again, and it registers again.
    let rejoined = watch.registrations(2, 2, Duration::from_secs(60));
    drop(watch);
    let mut down = cell.command("cellctl");
    down.args(["down", &cell.name]).stderr(Stdio::null());
    let mut down = Guarded::spawn("cellctl down", down);
    assert!(
        down.wait(Duration::from_secs(60)).success(),
        "cellctl down succeeds"
    );
    let status = up.wait(Duration::from_secs(60));
    let err = up.stderr_text();
    assert!(
        err.contains(&format!(
            "robot-2 (pid {victim}) was killed by signal 9 (SIGKILL)"
        )),
        "cellctl up reports the killed agent on stderr:\n{err}"
    );
    assert!(rejoined, "the restarted robot rejoins the cell");
    assert!(
        status.success(),
        "a run whose agent was started again lost nothing: {err}"
    );
    let s = cell.summary();
    assert_eq!(s.deaths.len(), 1, "{s:?}");
    assert!(s.deaths[0].contains(&format!("pid {victim}")), "{s:?}");
    assert_eq!(s.restarts.len(), 1, "{s:?}");
    let restarted = cell.pid_of("robot-2");
    assert_ne!(restarted, victim, "a new process");
    let left = cell.leftovers_after(Duration::from_secs(5));
    assert!(
        left.is_empty(),
        "stale shared memory after shutdown: {left:?}"
    );
}

#[test]
fn a_hung_agent_is_killed_and_started_again_and_the_run_finishes() {
    hung_agent("hung", |w| {
        w.first_episode();
    });
}

#[test]
fn an_agent_hung_before_its_first_turn_is_found_too() {
    // Stopped once registered, before the first tick: its registration (stamped
    // tick 0) is no turn for tick 0.
    hung_agent("hungfirst", |w| {
        assert!(
            w.registrations(3, 1, Duration::from_secs(60)),
            "robot 3 registers"
        );
    });
}

/// Robot 3 is stopped (SIGSTOP) once `when` returns; the supervisor must find it
/// hung, kill it and start it again, and the run finish.
fn hung_agent(test: &str, when: impl FnOnce(&mut Watch)) {
    let cell = TestCell::with_cell(test, |c| c.supervision.health_timeout_ms = 2000);
    let mut watch = cell.watch();
    let mut up = cell.spawn_up(&["--episodes", "2"]);
    when(&mut watch);
    drop(watch);
    let victim = wait_for(Duration::from_secs(30), || {
        run_pids(&cell).into_iter().find(|(n, _)| n == "robot-3")
    })
    .expect("robot-3 in the pid list")
    .1;
    // SIGSTOP: the process lives but does nothing, as a hung agent does.
    // SAFETY: robot-3 is a child of the cellctl up this test started.
    unsafe { libc::kill(victim, libc::SIGSTOP) };
    let status = up.wait(Duration::from_secs(240));
    let err = up.stderr_text();
    assert!(
        err.contains(&format!("robot-3 (pid {victim}) sent no command for"))
            && err.contains("hung, killed"),
        "the supervisor found it hung: {err}"
    );
    assert!(
        status.success(),
        "it was started again and the run finished: {err}"
    );
    let s = cell.summary();
    assert_eq!(s.tasks_done, s.tasks_total, "{s:?}");
    assert_eq!(
        s.restarts.len(),
        1,
        "only the hung one was started again: {s:?}"
    );
    assert_eq!(s.deaths.len(), 1, "{s:?}");
    cell.assert_nothing_left();
}

/// Whether `pid` still runs (a zombie waiting for its reaper does not).
fn running(pid: i32) -> bool {
    std::fs::read_to_string(format!("/proc/{pid}/stat"))
        .map(|s| {
            s.rsplit(')')
                .next()
                .and_then(|r| r.split_whitespace().next())
                != Some("Z")
        })
        .unwrap_or(false)
}

#[test]
fn killing_the_supervisor_takes_every_child_with_it() {
    let cell = TestCell::new("orphans");
    let mut cmd = cell.command("cellctl");
    cmd.args(["up", "--fresh", "--quiet"])
        .arg(&cell.cell_file)
        .stderr(Stdio::null());
    let mut watch = cell.watch();
    let up = Guarded::spawn("cellctl up", cmd);
    watch.first_episode();
    drop(watch);
    let children = run_pids(&cell);
    assert!(children.len() >= 7, "{children:?}");
    up.signal(libc::SIGKILL);
    let orphans = wait_for(Duration::from_secs(20), || {
        let left: Vec<_> = children.iter().filter(|(_, p)| running(*p)).collect();
        left.is_empty().then_some(())
    });
    assert!(
        orphans.is_some(),
        "children outlived the supervisor: {:?}",
        children
            .iter()
            .filter(|(_, p)| running(*p))
            .collect::<Vec<_>>()
    );
    // What the killed processes left in shared memory goes with the next look.
    let _ = cell.cellctl(&["down", &cell.name]);
    cell.assert_nothing_left();
}

#[test]
fn an_agent_the_sim_dropped_while_it_stood_still_registers_again_and_the_run_finishes() {
    // The sim drops a robot silent for 1.5 s; the supervisor would wait a minute.
    let cell = TestCell::with_cell("dropped", |c| {
        c.clock.mode = cell_shared::config::ClockMode::Lockstep;
        c.clock.stall_timeout_ms = 1500;
        c.supervision.health_timeout_ms = 60_000;
    });
    let mut watch = cell.watch();
    let mut up = cell.spawn_up(&["--episodes", "3"]);
    watch.first_episode();
    let victim = cell.pid_of("robot-3");
    // SAFETY: robot-3 is a child of the cellctl up this test started.
    unsafe { libc::kill(victim, libc::SIGSTOP) };
    // Dropped, and the cell goes on long enough for the sim's one notice to be
    // overwritten in robot 3's feedback buffer by the others' feedback.
    let dropped = watch
        .state(Duration::from_secs(60), |s| {
            let running = s.phase() == Some(SimPhase::Running);
            s.phase() == Some(SimPhase::Finished)
                || running && s.robot(3).is_some_and(|r| r.registered == 0)
        })
        .filter(|s| s.phase() == Some(SimPhase::Running))
        .expect("the sim drops the robot that stands still, while the run goes on");
    let on = watch.state(Duration::from_secs(60), |s| {
        s.header.tick > dropped.header.tick + 200 || s.phase() == Some(SimPhase::Finished)
    });
    // SAFETY: as above.
    unsafe { libc::kill(victim, libc::SIGCONT) };
    assert!(on.is_some(), "the others went on without it");
    let rejoined = watch.registrations(3, 2, Duration::from_secs(60));
    drop(watch);
    let status = up.wait(Duration::from_secs(240));
    let err = up.stderr_text();
    assert!(rejoined, "robot 3 registers again: {err}");
    assert!(status.success(), "the run finished: {err}");
    let s = cell.summary();
    assert_eq!(s.tasks_done, s.tasks_total, "{s:?}");
    assert!(s.deaths.is_empty(), "no agent was killed: {s:?}");
    cell.assert_nothing_left();
}

/// Set in the process [`a_node_that_died_half_removed_is_cleaned_by_cellctl_down`]
/// starts: there the test only makes a node, says so, and waits to be killed.
const NODE_HOLDER_ENV: &str = "CELL_TEST_NODE_HOLDER";

/// The child of [`a_node_that_died_half_removed_is_cleaned_by_cellctl_down`]:
/// a node of the cell, held until SIGKILL (or its parent's end, or 2 minutes).
fn hold_a_node(ready: &str) -> ! {
    // SAFETY: asks the kernel to kill this process when its parent ends.
    unsafe { libc::prctl(libc::PR_SET_PDEATHSIG, libc::SIGKILL) };
    let parent = std::os::unix::process::parent_id();
    let cell = std::env::var("CELL_TEST_CELL").expect("the cell's name");
    let config = cell_shared::ipc::iox_config().expect("the test's prefix");
    let _node = cell_shared::ipc::create_node(&config, &cell, "holder").expect("a node");
    std::fs::write(ready, "").expect("the ready file");
    for _ in 0..1200 {
        if std::os::unix::process::parent_id() != parent {
            break;
        }
        std::thread::sleep(Duration::from_millis(100));
    }
    std::process::exit(1)
}

/// Whatever of its prefix a failed test left, removed as a last resort.
struct CleanUpOnFailure<'a>(&'a TestCell);

impl Drop for CleanUpOnFailure<'_> {
    fn drop(&mut self) {
        if std::thread::panicking() {
            if let Ok(config) = cell_shared::ipc::iox_config_with_prefix(Some(&self.0.prefix)) {
                let _ = cell_shared::ipc::list_nodes(&config, "", true);
            }
            for file in self.0.leftovers() {
                let _ = std::fs::remove_file(file);
            }
        }
    }
}

#[test]
fn a_node_that_died_half_removed_is_cleaned_by_cellctl_down() {
    if let Ok(ready) = std::env::var(NODE_HOLDER_ENV) {
        hold_a_node(&ready);
    }
    let cell = TestCell::new("halfnode");
    let config = cell_shared::ipc::iox_config_with_prefix(Some(&cell.prefix)).expect("config");
    let _clean = CleanUpOnFailure(&cell);
    // Its details folder gone, or emptied: what a process leaves that died
    // half-way through removing a node (its own or a dead one's), the details
    // going first and the monitor last.
    for keep_folder in [false, true] {
        let ready = cell.dir.join(format!("holder-ready-{keep_folder}"));
        let mut holder = std::process::Command::new(std::env::current_exe().expect("this test"));
        holder
            .args([
                "--exact",
                "a_node_that_died_half_removed_is_cleaned_by_cellctl_down",
            ])
            .env(NODE_HOLDER_ENV, &ready)
            .env("CELL_TEST_CELL", &cell.name)
            .env(cell_shared::ipc::PREFIX_ENV, &cell.prefix)
            .stdout(Stdio::null())
            .stderr(Stdio::null());
        let mut holder = Guarded::spawn("node holder", holder);
        let deadline = std::time::Instant::now() + Duration::from_secs(60);
        while !ready.exists() {
            let ended = holder.child.try_wait().expect("try_wait");
            assert!(ended.is_none(), "the holder ended early: {ended:?}");
            assert!(std::time::Instant::now() < deadline, "the holder's node");
            std::thread::sleep(Duration::from_millis(20));
        }
        let (nodes, _) = cell_shared::ipc::list_nodes(&config, "", false).expect("nodes");
        let node = nodes
            .iter()
            .find(|n| n.pid == Some(holder.pid()))
            .expect("the holder's node is listed")
            .clone();
        holder.signal(libc::SIGKILL);
        holder.wait(Duration::from_secs(10));
        let details =
            std::path::Path::new(&config.global.node_dir().to_string()).join(node.id.to_string());
        std::fs::remove_dir_all(&details).expect("the node's details folder");
        if keep_folder {
            std::fs::create_dir(&details).expect("an empty details folder");
        }
        let (nodes, _) = cell_shared::ipc::list_nodes(&config, "", false).expect("nodes");
        assert!(
            nodes
                .iter()
                .any(|n| n.id == node.id && !n.alive && n.name.is_empty()),
            "a dead node without details: {nodes:?}"
        );
        assert!(!cell.leftovers().is_empty(), "its monitor is left");
        // And a listener's shared memory without its socket: what one killed
        // while it was being dropped leaves (no node knows it any more).
        let orphan = format!(
            "/dev/shm/{}33c1ac61b54bf6edd0a0a8390f0c2fd7cf74d745_1234.event_mgmt",
            cell.prefix
        );
        std::fs::File::create(&orphan)
            .and_then(|f| f.set_modified(std::time::SystemTime::now() - Duration::from_secs(60)))
            .expect("a listener's segment");
        let (code, _, err) = cell.cellctl(&["down", &cell.name]);
        assert_eq!(code, 0, "{err}");
        cell.assert_nothing_left();
        assert!(!details.exists(), "the empty details folder goes too");
    }
}

#[test]
fn a_cell_stopped_while_it_starts_stops_every_child_and_leaves_nothing() {
    let cell = TestCell::new("earlystop");
    let mut up = cell.spawn_up(&[]);
    // The recorder is the first child, and the supervisor waits for its ready
    // file before it starts the others: a SIGTERM now comes mid start-up.
    let ready = cell.run_dir().join("record.ready");
    assert!(
        wait_for(Duration::from_secs(60), || ready.exists().then_some(())).is_some(),
        "the recorder got ready"
    );
    up.signal(libc::SIGTERM);
    let status = up.wait(Duration::from_secs(60));
    let err = up.stderr_text();
    assert!(
        status.success(),
        "stopped cleanly, not by the signal: {status}\n{err}"
    );
    let children = run_pids(&cell);
    assert!(
        children.iter().all(|(_, p)| !running(*p)),
        "a child outlived the supervisor: {children:?}"
    );
    // No `cellctl down`: every process removed its own ports on the way out.
    cell.assert_nothing_left();
}
