//! A cell over two hosts on this machine (three in one test): robot 3 and the
//! fixture in an iceoryx2 domain of their own, joined to the first host's by the link
//! (`cell-link`, built by `scripts/build-link`).

use cell_shared::config::{CellConfig, HostConfig, TlsConfig};
use cell_shared::frames::{ActuatorCmd, Collab, SimPhase, TaskStatus};
use cell_tests::*;
use cell_tools::up::policy::EndReason;
use cell_tools::up::LINK_MIN_RUN;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Duration;

fn two_hosts(test: &str) -> TestCell {
    two_hosts_with(test, |_| {})
}

/// The default cell with robot 3 and the fixture on host "vision", and `edit`.
fn two_hosts_with(test: &str, edit: impl FnOnce(&mut CellConfig)) -> TestCell {
    TestCell::with_cell(test, |c| {
        c.hosts = vec![
            HostConfig {
                name: "main".into(),
                agents: vec![],
                ..Default::default()
            },
            HostConfig {
                name: "vision".into(),
                agents: vec![3, 9],
                ..Default::default()
            },
        ];
        edit(c);
    })
}

#[test]
fn a_cell_over_two_hosts_does_every_task_and_the_first_host_records_the_other() {
    let cell = two_hosts("hosts");
    assert_eq!(cell.prefixes().len(), 2, "a domain a host");
    let s = cell.up_summary(&["--episodes", "2"]);
    assert_eq!(s.ended, EndReason::Episodes);
    assert_eq!(s.tasks_total, 6);
    assert_eq!(s.tasks_done, s.tasks_total, "every task done: {s:?}");
    let robot3 = &s.agents["robot-3"];
    assert!(
        robot3.actions > 0,
        "robot 3 acted from the other host: {s:?}"
    );
    // The recorder, on the first host, has what the other host's agents sent.
    let rec = cell.recording();
    for sender in [3, 9] {
        assert!(
            frames::<Collab>(&rec, "collab")
                .iter()
                .any(|c| c.header.sender == sender),
            "collaboration frames of agent {sender} crossed"
        );
        assert!(
            frames::<ActuatorCmd>(&rec, "actuator/cmd")
                .iter()
                .any(|c| c.header.sender == sender),
            "commands of agent {sender} crossed"
        );
    }
    // Both links ran as the cell's children, and nothing of either domain is left.
    let pids = run_pids(&cell);
    for link in ["link-main", "link-vision"] {
        assert!(pids.iter().any(|(n, _)| n == link), "{link} in {pids:?}");
    }
    cell.assert_nothing_left();
}

#[test]
fn a_killed_link_is_started_again_and_the_agents_behind_it_rejoin() {
    // Agents cut off count as gone after 2 s of silence.
    let cell = two_hosts_with("hostkill", |c| c.clock.stall_timeout_ms = 2_000);
    let mut watch = cell.watch();
    let mut up = cell.spawn_up(&["--episodes", "3"]);
    watch
        .state(Duration::from_secs(120), |s| {
            s.phase() == Some(SimPhase::Running) && s.header.tick >= 30
        })
        .expect("the cell runs over both hosts");
    // `cellctl ls` lists the nodes of both hosts, each with its host.
    let (code, out, err) = cell.cellctl(&["ls", "--json", &cell.name]);
    assert_eq!(code, 0, "{err}");
    let ls: serde_json::Value = serde_json::from_str(&out).expect("ls --json");
    let host_of = |process: &str| {
        ls["nodes"].as_array().and_then(|nodes| {
            nodes
                .iter()
                .find(|n| {
                    n["name"].as_str().is_some_and(|s| s.ends_with(process)) && n["alive"] == true
                })
                .map(|n| n["host"].as_str().unwrap_or("?").to_string())
        })
    };
    for (process, host) in [
        ("/sim", "main"),
        ("/robot-1", "main"),
        ("/robot-3", "vision"),
        ("/link-vision", "vision"),
    ] {
        assert_eq!(host_of(process).as_deref(), Some(host), "{process} in {ls}");
    }
    // No process has a network socket; the links talk over Unix sockets in
    // the run folder, and only there.
    let hosts_dir = cell.run_dir().join("hosts").display().to_string();
    for (name, pid) in run_pids(&cell) {
        let net = network_sockets(pid);
        assert!(net.is_empty(), "{name} has a network socket ({net:?})");
        let unix = unix_socket_paths(pid);
        if name.starts_with("link-") {
            assert!(
                unix.iter()
                    .any(|p| p == &format!("{hosts_dir}/{}.sock", &name[5..])),
                "{name} listens on its socket: {unix:?}"
            );
        }
        for p in unix.iter().filter(|p| p.ends_with(".sock")) {
            assert!(
                p.starts_with(&hosts_dir),
                "{name} holds a socket outside the run folder: {p}"
            );
        }
    }
    let victim = cell.pid_of("link-main");
    // A link that ends sooner after its start stays down (it cannot start):
    // this one ran longer, past more ticks. The margin: `cellctl up` counts from
    // after the spawn, and /proc's start time is in clock ticks.
    let old_enough = watch.state(Duration::from_secs(120), |_| {
        cell_tools::procfs::age(victim)
            .is_some_and(|a| a > LINK_MIN_RUN + Duration::from_millis(500))
    });
    let killed_at = old_enough
        .unwrap_or_else(|| panic!("the link runs past {LINK_MIN_RUN:?}"))
        .header
        .tick;
    // SAFETY: the link is a child of the cellctl up this test started.
    unsafe { libc::kill(victim, libc::SIGKILL) };
    // Robot 3 goes on through the new link: either the link was back before
    // the stall timeout, or the sim dropped it and it registered again (the
    // sim does not tick on past a silent agent before it drops it).
    let on = watch.state(Duration::from_secs(60), |s| {
        s.header.tick > killed_at + 100 && s.robot(3).is_some_and(|r| r.registered == 1)
    });
    assert!(on.is_some(), "robot 3 acts again through the new link");
    drop(watch);
    let status = up.wait(Duration::from_secs(300));
    let err = up.stderr_text();
    assert!(status.success(), "the run finishes: {err}");
    assert!(
        err.contains(&format!("link-main (pid {victim}) was killed by signal 9")),
        "cellctl up reports the link's death:\n{err}"
    );
    let s = cell.summary();
    assert_eq!(s.tasks_done, s.tasks_total, "every task done: {s:?}");
    // The agents behind the link found their way back themselves: none was
    // killed as hung (the fixture, whose last command the cut lost, once was).
    assert_eq!(s.deaths.len(), 1, "only the link died: {:?}", s.deaths);
    assert!(
        s.restarts
            .iter()
            .any(|r| r.contains("link-main started again")),
        "{s:?}"
    );
    assert_ne!(cell.pid_of("link-main"), victim, "a new link");
    // Robot 3's and the fixture's commands came through two ports of link-main,
    // the old and the new: the recorder counts what the cut cost, not the new
    // port's numbers as everything sent before it.
    let record = cell.record_summary();
    for id in [3, 9] {
        let cmds = &record.gaps.by_service[&format!("cell/{}/actuator/cmd", cell.name)][&id];
        assert!(
            cmds.restarts >= 1,
            "a new port for agent {id}'s commands: {cmds:?}"
        );
        assert!(
            cmds.lost < 100,
            "agent {id} lost only what the cut link did not carry: {cmds:?}"
        );
    }
    cell.assert_nothing_left();
}

/// Sends SIGCONT to a process stopped by the test, whatever the test's end.
struct Resume(i32);

impl Drop for Resume {
    fn drop(&mut self) {
        // SAFETY: the pid is a child of the cellctl up the test started.
        unsafe { libc::kill(self.0, libc::SIGCONT) };
    }
}

#[test]
fn a_link_cut_for_a_while_leaves_its_robots_part_to_the_others_and_the_robot_rejoins() {
    // Robot 3 alone on the second host (the fixture stays with the sim: a
    // part that needs a holder is called for by it).
    let cell = two_hosts_with("hostcut", |c| {
        c.clock.stall_timeout_ms = 2_000;
        c.hosts[1].agents = vec![3];
        // More than it runs: the test stops it (`cellctl down`).
        c.scenario.episodes = Some(20);
    });
    let mut watch = cell.watch();
    let mut up = cell.spawn_up(&[]);
    let carried_by_3 = |s: &cell_shared::frames::SimState| {
        s.tasks()
            .iter()
            .find(|t| t.by == 3 && TaskStatus::from_code(t.status) == Some(TaskStatus::Carried))
            .map(|t| t.part)
    };
    let carrying = watch
        .state(Duration::from_secs(120), |s| {
            s.phase() == Some(SimPhase::Running) && carried_by_3(s).is_some()
        })
        .expect("robot 3 carries a part");
    let (episode, part) = (carrying.episode, carried_by_3(&carrying).unwrap_or(0));
    // A stopped link lives on but carries nothing: the link is cut, not dead.
    let link = cell.pid_of("link-vision");
    // SAFETY: the link is a child of the cellctl up this test started.
    unsafe { libc::kill(link, libc::SIGSTOP) };
    let resume = Resume(link);
    let taken_over = watch.state(Duration::from_secs(120), |s| {
        s.episode == episode
            && s.tasks().iter().any(|t| {
                t.part == part
                    && t.by != 3
                    && TaskStatus::from_code(t.status) == Some(TaskStatus::Inserted)
            })
    });
    assert!(
        taken_over.is_some(),
        "robot 3's part {part} of episode {episode} is put in by another robot"
    );
    drop(resume);
    assert!(
        watch.registrations(3, 2, Duration::from_secs(60)),
        "robot 3 registers again once the link carries again"
    );
    // Back in the society: the next call for proposals gives it work (the
    // tasks of the episode it came back in may all be awarded already).
    let back_in = watch
        .state(Duration::from_secs(30), |s| {
            s.robot(3).is_some_and(|r| r.registered == 1)
        })
        .expect("a state that counts robot 3 again")
        .episode;
    let works = watch.state(Duration::from_secs(120), |s| {
        s.episode > back_in && carried_by_3(s).is_some()
    });
    assert!(
        works.is_some(),
        "robot 3 carries a part again after episode {back_in}"
    );
    drop(watch);
    let (code, _, err) = cell.cellctl(&["down", &cell.name]);
    assert_eq!(code, 0, "cellctl down: {err}");
    let status = up.wait(Duration::from_secs(120));
    let err = up.stderr_text();
    assert!(status.success(), "the run ends cleanly: {err}");
    assert_eq!(cell.summary().ended, EndReason::Signal);
    cell.assert_nothing_left();
}

#[test]
fn a_link_that_cannot_start_stays_down_and_the_run_says_so() {
    let cell = two_hosts_with("hostbad", |c| {
        c.clock.register_timeout_ms = 2_000;
        c.scenario.episodes = Some(1);
        c.scenario.max_ticks_per_episode = 200;
    });
    let mut cmd = cell.command("cellctl");
    cmd.args(["up", "--fresh", "--quiet", "--no-record", "--episodes", "1"])
        .arg(&cell.cell_file)
        .env(cell_tools::up::hosts::LINK_BIN_ENV, "/bin/false")
        .stderr(std::process::Stdio::piped());
    let mut up = Guarded::spawn("cellctl up", cmd);
    let status = up.wait(Duration::from_secs(120));
    let err = up.stderr_text();
    assert!(
        !status.success(),
        "a cell whose link is down lost something:\n{err}"
    );
    for link in ["link-main", "link-vision"] {
        assert!(
            err.contains(link) && err.contains("stays down"),
            "cellctl up says that {link} stays down:\n{err}"
        );
    }
    cell.assert_nothing_left();
}

#[test]
fn a_lockstep_run_over_three_hosts_gives_the_digests_of_the_same_run_on_one() {
    // Robot 2 on a third host: what it and robot 3 send each other crosses
    // between two hosts that are not the sim's.
    let cell = two_hosts_with("hostsame", |c| {
        c.hosts.push(HostConfig {
            name: "arm".into(),
            agents: vec![2],
            ..Default::default()
        })
    });
    assert_eq!(cell.prefixes().len(), 3, "a domain a host");
    let one_host = cell.variant("one.toml", |c| c.hosts.clear());
    let digests = |file: &std::path::Path| {
        let s = cell.up_summary_of(file, true, &["--episodes", "2", "--no-record"]);
        assert_eq!(s.tasks_done, s.tasks_total, "every task done: {s:?}");
        std::fs::read_to_string(cell.run_dir().join("sim-digests.log")).expect("digest log")
    };
    let one = digests(&one_host);
    let two = digests(&cell.cell_file);
    assert!(one.lines().count() > 50, "a real run has many ticks");
    let first_difference = one
        .lines()
        .zip(two.lines())
        .position(|(a, b)| a != b)
        .map(|i| {
            format!(
                "line {}: {:?} against {:?}",
                i + 1,
                one.lines().nth(i),
                two.lines().nth(i)
            )
        });
    assert!(
        one == two,
        "the same digests tick for tick ({} lines against {}); first difference: {first_difference:?}",
        one.lines().count(),
        two.lines().count()
    );
    cell.assert_nothing_left();
}

#[test]
fn a_link_that_cannot_reach_its_peer_exits_naming_it_after_the_connect_timeout() {
    let cell = TestCell::new("hostlost");
    let link = bin_dir().join("../link/release/cell-link");
    assert!(
        link.is_file(),
        "{} is not built: run scripts/build-link (the README's test command does)",
        link.display()
    );
    let (listen, peer) = (cell.dir.join("me.sock"), cell.dir.join("nobody.sock"));
    let zenoh = cell.dir.join("link.json5");
    let config = cell_tools::up::hosts::zenoh_config(
        &format!("unixsock-stream/{}", listen.display()),
        &[format!("unixsock-stream/{}", peer.display())],
        1_500,
        None,
    );
    std::fs::write(&zenoh, config).expect("the link's config");
    let mut cmd = std::process::Command::new(&link);
    cmd.args([
        "--prefix",
        &cell.prefix,
        "--node",
        "cell/lost/link-b",
        "--allow",
        "cell/lost/*",
    ])
    .arg("--zenoh-config")
    .arg(&zenoh)
    .stdin(std::process::Stdio::null())
    .stderr(std::process::Stdio::piped());
    let started = std::time::Instant::now();
    let mut up = Guarded::spawn("cell-link", cmd);
    let status = up.wait(Duration::from_secs(60));
    let err = up.stderr_text();
    assert!(!status.success(), "it gives up: {err}");
    assert!(
        started.elapsed() >= Duration::from_millis(1_500),
        "not before its timeout"
    );
    assert!(
        err.contains(&peer.display().to_string()) && err.contains("1500 ms"),
        "it names the peer it could not reach:\n{err}"
    );
    cell.assert_nothing_left();
}

/// A certificate authority `authority` in `dir` and a certificate it signed for
/// 127.0.0.1 and localhost, as `[link.tls]` takes them (openssl makes them).
fn certificates(dir: &Path, authority: &str) -> TlsConfig {
    let file = |name: &str| dir.join(format!("{authority}-{name}"));
    let openssl = |args: &[&str], files: &[&PathBuf]| {
        let mut cmd = Command::new("openssl");
        cmd.args(args)
            .args(files)
            .stdout(std::process::Stdio::null());
        let out = cmd
            .stderr(std::process::Stdio::piped())
            .output()
            .expect("openssl (the TLS tests make their certificates with it)");
        assert!(
            out.status.success(),
            "openssl {args:?}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
    };
    let (ca_key, ca, key, csr, cert, ext) = (
        file("ca.key"),
        file("ca.pem"),
        file("host.key"),
        file("host.csr"),
        file("host.pem"),
        file("host.ext"),
    );
    let subject = format!("/CN={authority} cell authority");
    openssl(
        &[
            "req", "-x509", "-newkey", "rsa:2048", "-nodes", "-days", "2", "-subj", &subject,
            "-keyout",
        ],
        &[&ca_key, &PathBuf::from("-out"), &ca],
    );
    openssl(
        &[
            "req",
            "-newkey",
            "rsa:2048",
            "-nodes",
            "-subj",
            "/CN=localhost",
            "-keyout",
        ],
        &[&key, &PathBuf::from("-out"), &csr],
    );
    std::fs::write(&ext, "subjectAltName=IP:127.0.0.1,DNS:localhost\n").expect("extensions");
    openssl(
        &["x509", "-req", "-days", "2", "-CAcreateserial", "-in"],
        &[
            &csr,
            &PathBuf::from("-CA"),
            &ca,
            &PathBuf::from("-CAkey"),
            &ca_key,
            &PathBuf::from("-extfile"),
            &ext,
            &PathBuf::from("-out"),
            &cert,
        ],
    );
    TlsConfig { ca, cert, key }
}

/// [`two_hosts_with`] as hosts on two machines: an address each on loopback
/// and certificates of one authority, made in the test's folder.
fn two_machines(test: &str) -> TestCell {
    two_machines_with(test, |_| {})
}

/// [`two_machines`], edited.
fn two_machines_with(test: &str, edit: impl FnOnce(&mut CellConfig)) -> TestCell {
    two_hosts_with(test, |c| {
        // The folder `TestCell` made for this test, before it writes the file.
        let dir = std::env::temp_dir().join(format!("cell-test-{test}-{}", std::process::id()));
        c.link.tls = Some(certificates(&dir, "cell"));
        for h in &mut c.hosts {
            h.address = Some(format!("127.0.0.1:{}", free_port()));
        }
        edit(c);
    })
}

/// A part without the sim that hears nothing for 5 s ends (the floor of the
/// silence: the stall timeout and the hold, a link's connect timeout).
fn quick_silence(c: &mut CellConfig) {
    c.clock.stall_timeout_ms = 3_000;
    c.link.connect_timeout_ms = 5_000;
    c.link.sim_silence_ms = 5_000;
}

/// `cellctl up --host HOST` of `cell` with its own state folder and summary, as
/// on a machine of its own.
fn host_part(cell: &TestCell, host: &str, state: &Path, summary: &Path, args: &[&str]) -> Guarded {
    let mut cmd = cell.command("cellctl");
    cmd.args(["up", "--fresh", "--quiet", "--host", host])
        .args(args)
        .arg("--state-dir")
        .arg(state)
        .arg("--summary")
        .arg(summary)
        .arg(&cell.cell_file)
        .stderr(std::process::Stdio::piped());
    Guarded::spawn(&format!("cellctl up --host {host}"), cmd)
}

/// Both machines' parts of `cell`, each with its own state folder; the main
/// part's summary is the cell's.
struct Parts {
    main: Guarded,
    vision: Guarded,
    main_state: PathBuf,
    vision_state: PathBuf,
    vision_summary: PathBuf,
}

fn both_parts(cell: &TestCell, main_args: &[&str], vision_args: &[&str]) -> Parts {
    let (main_state, vision_state) = (cell.dir.join("state"), cell.dir.join("vision-state"));
    let vision_summary = cell.dir.join("vision-summary.json");
    Parts {
        main: host_part(cell, "main", &main_state, &cell.summary_path(), main_args),
        vision: host_part(cell, "vision", &vision_state, &vision_summary, vision_args),
        main_state,
        vision_state,
        vision_summary,
    }
}

/// Each part (its state folder) stopped its children, none killed: a link's
/// Zenoh close waits some 5 s for the other part's link, gone by then.
fn no_child_killed(cell: &TestCell, states: &[&Path]) {
    for state in states {
        let log = state.join(&cell.name).join("run/cellctl-up.log");
        let text = std::fs::read_to_string(&log).expect("the part's log");
        assert!(!text.contains("did not stop"), "{}:\n{text}", log.display());
    }
}

/// A UDP port on loopback (QUIC's) that nothing held a moment ago.
fn free_port() -> u16 {
    let s = std::net::UdpSocket::bind("127.0.0.1:0").expect("a loopback port");
    s.local_addr().expect("its address").port()
}

#[test]
fn hosts_with_addresses_meet_over_quic_with_mutual_tls_and_only_the_links_hold_network_sockets() {
    let cell = two_machines("hosttls");
    let mut watch = cell.watch();
    let mut up = cell.spawn_up(&["--episodes", "1"]);
    watch
        .state(Duration::from_secs(120), |s| {
            s.phase() == Some(SimPhase::Running) && s.header.tick >= 30
        })
        .expect("the cell runs over both hosts");
    for (name, pid) in run_pids(&cell) {
        let net = network_sockets(pid);
        if name.starts_with("link-") {
            assert!(!net.is_empty(), "{name} meets the other over QUIC");
        } else {
            assert!(net.is_empty(), "{name} has a network socket ({net:?})");
        }
        let unix = unix_socket_paths(pid);
        assert!(
            !unix.iter().any(|p| p.ends_with(".sock")),
            "{name} holds a link socket on a cell of addresses: {unix:?}"
        );
    }
    drop(watch);
    let status = up.wait(Duration::from_secs(300));
    let err = up.stderr_text();
    assert!(status.success(), "the run finishes: {err}");
    let s = cell.summary();
    assert_eq!(
        s.tasks_done, s.tasks_total,
        "every task done over QUIC: {s:?}"
    );
    assert!(s.deaths.is_empty(), "nothing died: {:?}", s.deaths);
    cell.assert_nothing_left();
}

#[test]
fn each_machine_starts_its_hosts_part_and_the_cell_does_every_task() {
    // Two machines, played on loopback: each part has its own state folder,
    // as it would on a machine of its own.
    let cell = two_machines_with("hostpart", quick_silence);
    // Only the main part is told how many episodes: the other ends when the
    // sim has finished them and gone quiet.
    let Parts {
        mut main,
        mut vision,
        main_state,
        vision_state,
        vision_summary,
    } = both_parts(&cell, &["--episodes", "1"], &[]);
    for (name, up) in [("main", &mut main), ("vision", &mut vision)] {
        let status = up.wait(Duration::from_secs(300));
        assert!(status.success(), "the {name} part: {}", up.stderr_text());
    }
    let s = cell.summary();
    assert_eq!(s.tasks_done, s.tasks_total, "every task done: {s:?}");
    assert_eq!(s.tasks_total, 3);
    assert!(
        s.agents["robot-3"].tasks_done >= 1,
        "robot 3 on the other machine works"
    );
    let v = read_summary(&vision_summary);
    assert_eq!(
        v.ended,
        EndReason::Episodes,
        "the vision part ends with the episodes"
    );
    let err = vision.stderr_text();
    assert!(
        err.contains("the sim finished its episodes"),
        "it says why it ends: {err}"
    );
    // Each part started only its own: the sim and the recorder on main, robot
    // 3 and the fixture on vision, a link each.
    let names = |state: &Path| -> Vec<String> {
        cell_tools::up::read_pids(&state.join(&cell.name).join("run"))
            .into_iter()
            .map(|(n, _)| n)
            .collect()
    };
    let (on_main, on_vision) = (names(&main_state), names(&vision_state));
    for n in [
        "sim",
        "recorder",
        "link-main",
        "robot-1",
        "robot-2",
        "feeder-8",
    ] {
        assert!(on_main.iter().any(|m| m == n), "{n} on main: {on_main:?}");
    }
    for n in ["link-vision", "robot-3", "fixture-9"] {
        assert!(
            on_vision.iter().any(|m| m == n),
            "{n} on vision: {on_vision:?}"
        );
    }
    assert_eq!(on_vision.len(), 3, "nothing else on vision: {on_vision:?}");
    no_child_killed(&cell, &[&main_state, &vision_state]);
    cell.assert_nothing_left();
}

#[test]
fn a_machines_part_ends_when_the_sims_part_is_gone_and_says_why() {
    let cell = two_machines_with("hostsilent", quick_silence);
    let mut watch = cell.watch();
    // Neither part is told when to end: the main one is stopped by hand.
    let Parts {
        mut main,
        mut vision,
        main_state,
        vision_state,
        vision_summary,
    } = both_parts(&cell, &[], &[]);
    watch
        .state(Duration::from_secs(120), |s| {
            s.phase() == Some(SimPhase::Running) && s.robot(3).is_some_and(|r| r.registered == 1)
        })
        .expect("robot 3 on the other machine takes part");
    drop(watch);
    let (code, _, err) = cell.cellctl(&["down", &cell.name]);
    assert_eq!(code, 0, "cellctl down: {err}");
    let status = main.wait(Duration::from_secs(120));
    assert!(
        status.success(),
        "the main part stops: {}",
        main.stderr_text()
    );
    let status = vision.wait(Duration::from_secs(120));
    let err = vision.stderr_text();
    assert!(
        !status.success(),
        "a part whose sim is gone did not run as asked: {err}"
    );
    assert!(
        err.contains("no state from the sim") && err.contains("link.sim_silence_ms"),
        "it says why: {err}"
    );
    assert_eq!(read_summary(&vision_summary).ended, EndReason::SimSilent);
    no_child_killed(&cell, &[&main_state, &vision_state]);
    cell.assert_nothing_left();
}

#[test]
fn a_link_whose_certificate_another_authority_signed_is_not_let_in() {
    let cell = TestCell::new("hoststranger");
    let link = bin_dir().join("../link/release/cell-link");
    use cell_tools::up::hosts::{zenoh_config, LinkCertificates};
    let (ours, other) = (
        certificates(&cell.dir, "cell"),
        certificates(&cell.dir, "other"),
    );
    let find = |c: &TlsConfig| LinkCertificates::find(c).expect("certificates");
    let address = format!("quic/127.0.0.1:{}", free_port());
    let start = |name: &str, config: String| {
        let zenoh = cell.dir.join(format!("{name}.json5"));
        std::fs::write(&zenoh, config).expect("the link's config");
        let mut cmd = Command::new(&link);
        cmd.args(["--prefix", &cell.prefix, "--node"])
            .arg(format!("cell/stranger/{name}"))
            .args(["--allow", "cell/stranger/*", "--zenoh-config"])
            .arg(&zenoh)
            .stdin(std::process::Stdio::null())
            .stderr(std::process::Stdio::piped());
        Guarded::spawn(name, cmd)
    };
    let mut first = start(
        "link-a",
        zenoh_config(&address, &[], 1_500, Some(&find(&ours))),
    );
    // One that trusts another authority, and one that trusts ours but shows a
    // certificate ours did not sign (only the listener's check stops it).
    let strangers = [
        ("link-b", other.clone()),
        (
            "link-c",
            TlsConfig {
                ca: ours.ca.clone(),
                ..other
            },
        ),
    ];
    for (name, tls) in strangers {
        let mut stranger = start(
            name,
            zenoh_config(
                &format!("quic/127.0.0.1:{}", free_port()),
                std::slice::from_ref(&address),
                1_500,
                Some(&find(&tls)),
            ),
        );
        let status = stranger.wait(Duration::from_secs(60));
        let err = stranger.stderr_text();
        assert!(!status.success(), "{name} is not let in: {err}");
        assert!(
            err.contains(&address),
            "{name} names the peer it could not join:\n{err}"
        );
    }
    assert!(
        first.child.try_wait().ok().flatten().is_none(),
        "ours runs on"
    );
    // SAFETY: the link is this test's child.
    unsafe { libc::kill(first.child.id() as i32, libc::SIGTERM) };
    let _ = first.wait(Duration::from_secs(30));
    cell.assert_nothing_left();
}

#[test]
fn the_link_bench_runs_the_cell_on_one_host_and_two_and_says_what_crossed() {
    let cell = TestCell::new("hostbench");
    let json = cell.dir.join("link.json");
    let mut cmd = cell.command("cellctl");
    cmd.args([
        "bench",
        "link",
        "--episodes",
        "1",
        "--samples",
        "20",
        "--frames",
        "2",
        "--json",
    ])
    .arg(&json)
    .stdout(std::process::Stdio::null())
    .stderr(std::process::Stdio::piped());
    let mut bench = Guarded::spawn("cellctl bench link", cmd);
    let pid = bench.child.id();
    bench.wait_ok(Duration::from_secs(600));
    let r: serde_json::Value =
        serde_json::from_slice(&std::fs::read(&json).expect("the bench's JSON")).expect("JSON");
    assert_eq!(r["digests_equal"], true, "{r}");
    for side in ["one_host", "two_host"] {
        let s = &r[side];
        assert!(
            s["tasks_total"].as_u64() > Some(0) && s["tasks_done"] == s["tasks_total"],
            "{side}: {s}"
        );
        for trip in ["collab_rtt_us", "cmd_rtt_us"] {
            let p50 = s[trip]["p50"].as_f64().unwrap_or(0.0);
            assert!(
                p50 > 0.0 && s[trip]["p99"].as_f64() >= Some(p50),
                "{side} {trip}: {s}"
            );
        }
        assert!(s["ticks_per_second"].as_f64() > Some(0.0));
    }
    let sizes = r["frame_sizes"].as_array().expect("frame sizes");
    assert_eq!(
        sizes.last().map(|f| &f["bytes"]),
        Some(&serde_json::json!(1 << 20))
    );
    assert!(r["largest_frame_bytes"].as_u64() > Some(0), "{r}");
    // Its own prefix, and nothing of it left.
    let left: Vec<String> = std::fs::read_dir("/dev/shm")
        .into_iter()
        .flatten()
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n.contains(&format!("bl{pid}_")))
        .collect();
    assert!(left.is_empty(), "left behind: {left:?}");
}

#[test]
fn a_machines_part_whose_link_never_meets_the_first_host_ends_once_the_link_stays_down() {
    // The first host's part is never started: the link gives up after its
    // connect timeout, again after each restart, and then stays down.
    let cell = two_machines_with("hostalone", |c| {
        quick_silence(c);
        c.link.connect_timeout_ms = 2_000;
    });
    let (vision_state, vision_summary) = (cell.dir.join("vision-state"), cell.dir.join("v.json"));
    let mut vision = host_part(&cell, "vision", &vision_state, &vision_summary, &[]);
    let status = vision.wait(Duration::from_secs(300));
    let err = vision.stderr_text();
    assert!(!status.success(), "it did not run as asked: {err}");
    assert!(
        err.contains("link-vision stays down") && err.contains("its link is down"),
        "it says why: {err}"
    );
    assert_eq!(read_summary(&vision_summary).ended, EndReason::SimSilent);
    cell.assert_nothing_left();
}
