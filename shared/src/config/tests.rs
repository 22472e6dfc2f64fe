use super::*;

#[test]
fn embedded_default_cell_is_valid_and_matches_impl_default_values() {
    let cell = CellConfig::default_cell();
    assert_eq!(cell.name, "default");
    assert_eq!(cell.robots().count(), 3);
    let d = CellConfig::default();
    assert_eq!(cell.grid, d.grid);
    assert_eq!(cell.clock, d.clock);
    assert_eq!(cell.scenario, d.scenario);
    assert_eq!(cell.ipc, d.ipc);
    assert_eq!(cell.fixture, d.fixture);
    assert_eq!(cell.recognition, d.recognition);
    assert_eq!(cell.social, d.social);
    assert_eq!(cell.supervision, d.supervision);
}

#[test]
fn round_trips_through_toml() {
    let cell = CellConfig::default_cell();
    let again = CellConfig::from_toml_str(&cell.to_toml(), "again").expect("valid");
    assert_eq!(cell, again);
}

fn refused(text: &str) -> ConfigError {
    CellConfig::from_toml_str(text, "bad.toml").expect_err("must be refused")
}

const ONE_ROBOT: &str = "[[agents]]\nkind = \"robot\"\nid = 1\nroles = [\"leader\"]\n";
/// A valid one-robot cell (one robot cannot do two-robot insertions).
const ONE_ROBOT_CELL: &str =
    "[scenario]\ntwo_robot_insertions = false\n[[agents]]\nkind = \"robot\"\nid = 1\nroles = [\"leader\"]\n";

#[test]
fn unknown_key_is_named() {
    let e = refused(&format!("nmae = \"x\"\n{ONE_ROBOT}"));
    let text = e.to_string();
    assert!(text.contains("bad.toml") && text.contains("nmae"), "{text}");
}

#[test]
fn unknown_nested_key_is_named_with_its_line() {
    let e = refused(&format!("[grid]\nwidht = 10\n{ONE_ROBOT}"));
    let text = e.to_string();
    assert!(text.contains("widht") && text.contains("line 2"), "{text}");
}

#[test]
fn out_of_range_values_name_their_key() {
    let cases = [
        ("[grid]\nwidth = 4\n", "grid.width"),
        ("[grid]\nz_levels = 40\n", "grid.z_levels"),
        ("name = \"a b\"\n", "name"),
        (
            "[clock]\nmode = \"realtime\"\nrate_hz = -1.0\n",
            "clock.rate_hz",
        ),
        ("[fixture]\nx = 99\n", "fixture"),
        (
            "[scenario]\ntasks_per_episode = 0\n",
            "scenario.tasks_per_episode",
        ),
        ("[scenario]\npockets = 9\n", "scenario.pockets"),
        ("[scenario]\nepisodes = 0\n", "scenario.episodes"),
        ("[recognition]\nrho = 1.0\n", "recognition.rho"),
        ("[recognition]\nl_max = 999\n", "recognition.l_max"),
        (
            "[social.motivation]\ngo_help_above = 0.5\n",
            "social.motivation.go_help_above",
        ),
    ];
    for (text, key) in cases {
        match refused(&format!("{text}{ONE_ROBOT}")) {
            ConfigError::Invalid { key: k, origin, .. } => {
                assert_eq!(k, key, "for {text}");
                assert_eq!(origin, "bad.toml");
            }
            other => panic!("{text}: expected Invalid, got {other}"),
        }
    }
}

#[test]
fn agent_errors_name_the_agent() {
    let two_same = "[[agents]]\nkind = \"robot\"\nid = 1\n[[agents]]\nkind = \"robot\"\nid = 1\n";
    assert!(matches!(refused(two_same), ConfigError::Invalid { key, .. } if key == "agents[1].id"));
    let no_robot = "name = \"x\"\n";
    assert!(matches!(refused(no_robot), ConfigError::Invalid { key, .. } if key == "agents"));
    let bad_home = "[[agents]]\nkind = \"robot\"\nid = 1\nhome = [40, 0]\n";
    assert!(
        matches!(refused(bad_home), ConfigError::Invalid { key, .. } if key == "agents[0].home")
    );
    let slow = |kind: &str, ticks: u16| {
        format!("{ONE_ROBOT_CELL}[[agents]]\nkind = \"{kind}\"\nid = 2\nmove_ticks = {ticks}\n")
    };
    for (text, why) in [
        (slow("robot", 0), "outside"),
        (slow("robot", 17), "outside"),
        (slow("feeder", 2), "only a robot"),
    ] {
        let e = refused(&text);
        assert!(
            matches!(&e, ConfigError::Invalid { key, line: Some(10), reason, .. } if key == "agents[1].move_ticks" && reason.contains(why)),
            "{e:?}"
        );
    }
    let fine =
        CellConfig::from_toml_str(&slow("robot", 3), "slow.toml").expect("a slow arm is valid");
    assert_eq!(fine.agents[1].move_ticks(), 3);
    assert_eq!(fine.agents[0].move_ticks(), 1);
    let bad_kind = "[[agents]]\nkind = \"drone\"\nid = 1\n";
    assert!(refused(bad_kind).to_string().contains("drone"));
}

#[test]
fn missing_file_is_a_read_error() {
    let e = CellConfig::load(Path::new("/nonexistent/cell.toml")).expect_err("no file");
    assert!(matches!(e, ConfigError::Read { .. }));
}

#[test]
fn an_impossible_organization_is_refused_with_the_key() {
    let no_leader = "[[agents]]\nkind = \"robot\"\nid = 1\nroles = [\"follower\"]\n";
    let e = refused(no_leader);
    assert!(
        matches!(&e, ConfigError::Invalid { key, reason, .. } if key == "agents" && reason.contains("leader")),
        "{e}"
    );
    let unknown_role = format!(
        "{ONE_ROBOT}[social.rules.boss]\ninitiate = true\nsend = [\"propose\"]\nto = [\"one\"]\n"
    );
    let e = refused(&unknown_role);
    assert!(
        matches!(&e, ConfigError::Invalid { key, reason, .. } if key == "social.rules.boss" && reason.contains("unknown role")),
        "{e}"
    );
    let negative = format!("{ONE_ROBOT}[social.rules.helper]\ninitiate = false\nsend = [\"propose\"]\nto = [\"one\"]\nrange = -3\n");
    let e = refused(&negative);
    assert!(
        matches!(&e, ConfigError::Invalid { key, reason, .. } if key == "social.rules.helper.range" && reason.contains("negative")),
        "{e}"
    );
    let unknown_kind = format!(
        "{ONE_ROBOT}[social.rules.helper]\ninitiate = false\nsend = [\"shout\"]\nto = [\"one\"]\n"
    );
    assert!(refused(&unknown_kind).to_string().contains("shout"));
    let two_feeders = format!(
        "{ONE_ROBOT}[[agents]]\nkind = \"feeder\"\nid = 8\n[[agents]]\nkind = \"feeder\"\nid = 9\n"
    );
    assert!(
        matches!(refused(&two_feeders), ConfigError::Invalid { key, .. } if key == "agents[2].kind")
    );
    let deadline = format!("{ONE_ROBOT}[social]\nheartbeat_every = 10\nheartbeat_deadline = 10\n");
    assert!(
        matches!(refused(&deadline), ConfigError::Invalid { key, .. } if key == "social.heartbeat_deadline")
    );
}

#[test]
fn a_rule_in_the_file_replaces_only_its_role() {
    let text = format!("{ONE_ROBOT_CELL}[social.rules.helper]\ninitiate = false\nsend = [\"propose\"]\nto = [\"one\"]\nrange = 5\n");
    let cell = CellConfig::from_toml_str(&text, "t").expect("valid");
    assert_eq!(cell.social.rule(Role::Helper).range, Some(5));
    assert_eq!(cell.social.rule(Role::Leader), Role::Leader.default_rule());
}

#[test]
fn two_robot_insertions_need_two_robots() {
    let e = refused(ONE_ROBOT);
    assert!(
        matches!(&e, ConfigError::Invalid { key, .. } if key == "scenario.two_robot_insertions"),
        "{e}"
    );
    CellConfig::from_toml_str(ONE_ROBOT_CELL, "t").expect("valid without them");
}

#[test]
fn answer_windows_are_generous_in_real_time() {
    let mut cell = CellConfig::default_cell();
    assert_eq!(cell.social.window_ticks(&cell.clock), 2, "lockstep: ticks");
    cell.clock.mode = ClockMode::Realtime;
    cell.clock.rate_hz = 200.0;
    assert_eq!(
        cell.social.window_ticks(&cell.clock),
        60,
        "300 ms at 200 Hz"
    );
}

#[test]
fn no_corruption_of_a_cell_file_makes_the_parser_panic() {
    let mut rng = crate::rng::SplitMix64::new(5);
    let base = DEFAULT_CELL_TOML.as_bytes();
    let mut refused = 0;
    for _ in 0..400 {
        let bytes = rng.mutate(base);
        let text = String::from_utf8_lossy(&bytes);
        refused += CellConfig::from_toml_str(&text, "fuzz").is_err() as u32;
    }
    assert!(refused > 100, "most corruptions are refused ({refused})");
}

#[test]
fn two_robot_insertions_need_a_helper_and_the_error_names_the_roles_line() {
    let robot = |id: u32, roles: &str| {
        format!("[[agents]]\nkind = \"robot\"\nid = {id}\nroles = [{roles}]\n")
    };
    let text = format!(
        "[scenario]\ntwo_robot_insertions = true\n{}{}",
        robot(1, "\"leader\", \"teacher\""),
        robot(2, "\"follower\", \"opponent\"")
    );
    let e = refused(&text);
    assert!(
        matches!(&e, ConfigError::Invalid { key, line: Some(6), .. } if key == "agents[0].roles"),
        "{e:?}"
    );
    let shown = e.to_string();
    assert!(
        shown.starts_with("bad.toml:6: key `agents[0].roles`") && shown.contains("helper"),
        "{shown}"
    );
    let with_helper = format!(
        "[scenario]\ntwo_robot_insertions = true\n{}{}",
        robot(1, "\"leader\""),
        robot(2, "\"follower\", \"helper\"")
    );
    CellConfig::from_toml_str(&with_helper, "t").expect("a helper holds");
    // A helper's rules without `offer_help` are no helper.
    let muted = format!(
        "{with_helper}[social.rules.helper]\ninitiate = false\nsend = [\"propose\"]\nto = [\"one\"]\n"
    );
    refused(&muted);
    // In a flat team, or with the roles switch off, every robot may hold.
    for switch in ["organization = \"flat\"", "roles = false"] {
        let peers = text.replacen("[[agents]]", &format!("[social]\n{switch}\n[[agents]]"), 1);
        CellConfig::from_toml_str(&peers, "t").unwrap_or_else(|e| panic!("{switch}: {e}"));
    }
}

#[test]
fn the_organization_form_and_the_roles_switch_decide_the_roles_robots_act_in() {
    use super::{OrganizationForm, Role};
    let text = "[[agents]]\nkind = \"robot\"\nid = 1\nroles = [\"leader\", \"teacher\"]\n\
                [[agents]]\nkind = \"robot\"\nid = 2\nroles = [\"follower\", \"helper\"]\nhome = [26, 16]\n\
                [[agents]]\nkind = \"fixture\"\nid = 9\nroles = [\"coordinator\"]\n";
    let mut cell = CellConfig::from_toml_str(text, "t").expect("valid");
    let roles =
        |c: &CellConfig| -> Vec<Vec<Role>> { c.agents.iter().map(|a| c.roles_of(a)).collect() };
    assert_eq!(roles(&cell)[0], [Role::Leader, Role::Teacher]);
    assert_eq!(cell.leader_capable(), [1]);
    cell.social.roles = false;
    let all = [Role::Follower, Role::Helper, Role::Teacher, Role::Opponent];
    assert_eq!(roles(&cell)[0], [&[Role::Leader][..], &all].concat());
    assert_eq!(roles(&cell)[1], all, "leading stays as the file says");
    assert_eq!(cell.leader_capable(), [1]);
    cell.social.roles = true;
    cell.social.organization = OrganizationForm::Leaderless;
    assert_eq!(roles(&cell)[0], [Role::Teacher], "no leader, the rest kept");
    assert!(cell.leader_capable().is_empty());
    cell.social.organization = OrganizationForm::Flat;
    assert_eq!(roles(&cell)[0], [Role::Follower, Role::Helper], "peers");
    assert_eq!(roles(&cell)[1], [Role::Follower, Role::Helper]);
    assert_eq!(
        roles(&cell)[2],
        [Role::Coordinator],
        "the fixture keeps its role"
    );
    // Without a leader no robot needs to be able to lead.
    let flat = "[social]\norganization = \"flat\"\n[[agents]]\nkind = \"robot\"\nid = 1\nroles = [\"follower\"]\n\
                [[agents]]\nkind = \"robot\"\nid = 2\nroles = [\"follower\"]\n";
    CellConfig::from_toml_str(flat, "t").expect("a flat team needs no leader");
    assert!(refused(&flat.replace("organization = \"flat\"\n", ""))
        .to_string()
        .contains("leader"));
}

#[test]
fn the_fixtures_crew_must_hold_a_helper_it_may_call() {
    let cell = |fixture_groups: &str| {
        format!(
            "[[agents]]\nkind = \"robot\"\nid = 1\nroles = [\"leader\"]\nhome = [2, 1]\n\
             [[agents]]\nkind = \"robot\"\nid = 2\nroles = [\"follower\", \"helper\"]\nhome = [2, 30]\ngroups = [1]\n\
             [[agents]]\nkind = \"fixture\"\nid = 9\nroles = [\"coordinator\"]\ngroups = {fixture_groups}\n"
        )
    };
    // Helpers far from the fixture are fine: a call nobody in reach answers goes
    // cell-wide.
    CellConfig::from_toml_str(&cell("[1]"), "t").expect("a crew with a helper");
    let e = refused(&cell("[2]"));
    let shown = e.to_string();
    assert!(
        shown.starts_with("bad.toml:16: key `agents[2].groups`") && shown.contains("group 2"),
        "{shown}"
    );
    // With the range rule off there is no crew call.
    let off = format!("[social]\nrange_rule = false\n{}", cell("[2]"));
    CellConfig::from_toml_str(&off, "t").expect("no crew without the range rule");
    // A coordinator that may not address a group cannot call its crew.
    let mute = format!(
        "{}[social.rules.coordinator]\ninitiate = true\nsend = [\"request_help\", \"accept\", \"reject\"]\nto = [\"broadcast\", \"one\"]\n",
        cell("[1]")
    );
    let shown = refused(&mute).to_string();
    assert!(
        shown.contains("agents[2].groups") && shown.contains("address a group"),
        "{shown}"
    );
}

/// The default cell with the agents `agents` (TOML) on a second host.
fn hosts_with(agents: &str) -> String {
    format!(
        "{DEFAULT_CELL_TOML}\n[[hosts]]\nname = \"main\"\n\n[[hosts]]\nname = \"vision\"\nagents = {agents}\n"
    )
}

/// The default cell with robot 3 and the fixture (9) on a second host.
fn two_hosts() -> String {
    hosts_with("[3, 9]")
}

#[test]
fn hosts_place_agents_and_say_what_crosses() {
    let cell = CellConfig::from_toml_str(&two_hosts(), "two.toml").expect("valid");
    assert!(cell.multi_host());
    assert!(!CellConfig::default_cell().multi_host());
    assert_eq!(cell.agents_on_host(1), vec![3, 9]);
    assert_eq!(
        cell.host_index_of(1),
        0,
        "unnamed agents run on the first host"
    );
    use crate::topics::Topic;
    let crossing = cell.crossing_topics(1);
    for t in [
        Topic::SimState,
        Topic::ActuatorCmd,
        Topic::Collab,
        Topic::FixtureSensor,
    ] {
        assert!(crossing.contains(&t), "{t:?} must cross: {crossing:?}");
    }
    for t in [Topic::SimTruth, Topic::SimStructure, Topic::RecordTaken] {
        assert!(!crossing.contains(&t), "{t:?} is no agent's");
    }
    assert_eq!(
        cell.crossing_topics(0),
        crossing,
        "the first host carries the same"
    );
    // Without the fixture there, its sensor stays home.
    let robot_only = hosts_with("[3]");
    let cell = CellConfig::from_toml_str(&robot_only, "two.toml").expect("valid");
    assert!(!cell.crossing_topics(1).contains(&Topic::FixtureSensor));
    let again = CellConfig::from_toml_str(&cell.to_toml(), "again").expect("round trip");
    assert_eq!(again.hosts, cell.hosts);
}

#[test]
fn bad_hosts_are_refused_with_the_key_and_line() {
    let text = hosts_with("[3, 7]");
    let e = refused(&text);
    let line = Some(text.lines().count());
    assert!(
        matches!(&e, ConfigError::Invalid { key, line: l, .. } if key == "hosts[1].agents" && *l == line),
        "{e}"
    );
    assert!(e.to_string().contains("agent 7"), "{e}");
    let twice = format!("{DEFAULT_CELL_TOML}\n[[hosts]]\nname = \"main\"\nagents = [3]\n\n[[hosts]]\nname = \"vision\"\nagents = [3, 9]\n");
    assert!(refused(&twice).to_string().contains("one host"));
    let same = two_hosts().replace("name = \"vision\"\nagents", "name = \"main\"\nagents");
    assert!(refused(&same).to_string().contains("twice"));
    let bad = two_hosts().replace("name = \"vision\"\nagents", "name = \"Vision_1\"\nagents");
    assert!(matches!(refused(&bad), ConfigError::Invalid { key, .. } if key == "hosts[1].name"));
    let idle = hosts_with("[]");
    let e = refused(&idle);
    assert!(
        matches!(&e, ConfigError::Invalid { key, .. } if key == "hosts[1].agents")
            && e.to_string().contains("runs no agent"),
        "{e}"
    );
    let quick = two_hosts().replace("stall_timeout_ms = 3000", "stall_timeout_ms = 900");
    assert!(
        matches!(refused(&quick), ConfigError::Invalid { key, .. } if key == "clock.stall_timeout_ms")
    );
    assert!(
        CellConfig::from_toml_str(
            &DEFAULT_CELL_TOML.replace("stall_timeout_ms = 3000", "stall_timeout_ms = 900"),
            "one.toml"
        )
        .is_ok(),
        "on one host nothing is held"
    );
    let never = format!("{}\n[link]\nconnect_timeout_ms = 0\n", two_hosts());
    assert!(
        matches!(refused(&never), ConfigError::Invalid { key, .. } if key == "link.connect_timeout_ms")
    );
    let hasty = format!("{}\n[link]\nsim_silence_ms = 0\n", two_hosts());
    assert!(
        matches!(refused(&hasty), ConfigError::Invalid { key, .. } if key == "link.sim_silence_ms")
    );
    let short = CellConfig::from_toml_str(
        &format!("{}\n[link]\nsim_silence_ms = 500\n", two_hosts()),
        "short.toml",
    )
    .expect("a silence shorter than the stall timeout is raised, not refused");
    assert_eq!(
        short.sim_silence(),
        std::time::Duration::from_millis(short.link.connect_timeout_ms),
        "a part waits at least as long as a restarted link may take to connect"
    );
    let mut slow = short.clone();
    slow.clock.stall_timeout_ms = 20_000;
    assert_eq!(
        slow.sim_silence(),
        std::time::Duration::from_millis(21_000),
        "and as long as the sim may wait for a silent agent, and hold"
    );
}

/// The default cell over two machines: each host with `addresses`, and `tls`.
fn two_machines(addresses: [&str; 2], tls: &str) -> String {
    format!(
        "{DEFAULT_CELL_TOML}\n[[hosts]]\nname = \"main\"\n{}\n[[hosts]]\nname = \"vision\"\nagents = [3, 9]\n{}\n{tls}",
        addresses[0], addresses[1]
    )
}

const TLS: &str = "[link.tls]\nca = \"ca.pem\"\ncert = \"host.pem\"\nkey = \"host.key\"\n";

#[test]
fn hosts_on_several_machines_need_an_address_each_and_the_links_certificates() {
    let a = "address = \"10.0.0.1:7447\"";
    let b = "address = \"arm-2.lab:7447\"";
    let ok = CellConfig::from_toml_str(&two_machines([a, b], TLS), "two.toml").expect("valid");
    assert_eq!(ok.hosts[1].address.as_deref(), Some("arm-2.lab:7447"));
    assert!(ok.link.tls.is_some());
    let again = CellConfig::from_toml_str(&ok.to_toml(), "again").expect("round trip");
    assert_eq!((again.hosts, again.link), (ok.hosts, ok.link));
    let key_of = |text: &str| match refused(text) {
        ConfigError::Invalid { key, reason, .. } => (key, reason),
        e => panic!("{e}"),
    };
    let (key, why) = key_of(&two_machines([a, ""], TLS));
    assert_eq!(key, "hosts[1].address", "{why}");
    for bad in ["10.0.0.1", "10.0.0.1:0", "10.0.0.1:70000", ":7447", "a b:1"] {
        let (key, why) = key_of(&two_machines([a, &format!("address = \"{bad}\"")], TLS));
        assert!(
            key == "hosts[1].address" && why.contains("host:port"),
            "{bad}: {key} {why}"
        );
    }
    assert!(
        CellConfig::from_toml_str(&two_machines([a, "address = \"[::1]:7448\""], TLS), "v6")
            .is_ok()
    );
    let (key, why) = key_of(&two_machines([a, "address = \"10.0.0.1:7447\""], TLS));
    assert!(
        key == "hosts[1].address" && why.contains("another host"),
        "{why}"
    );
    let (key, why) = key_of(&two_machines([a, b], ""));
    assert!(
        key == "link.tls" && why.contains("ca, cert and key"),
        "{why}"
    );
    let (key, _) = key_of(&two_machines(["", ""], TLS));
    assert_eq!(key, "link.tls", "certificates for Unix sockets are refused");
}
