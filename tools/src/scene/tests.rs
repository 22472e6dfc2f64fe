use super::*;
use cell_shared::frames::{RobotState, TaskState, TaskStatus};
use foxglove::Decode;

fn grid_of(m: &SceneMessage) -> Grid {
    assert_eq!(m.channel, SceneChannel::Map);
    Grid::decode(m.data.as_slice()).expect("a foxglove.Grid")
}

fn update_of(m: &SceneMessage) -> SceneUpdate {
    SceneUpdate::decode(m.data.as_slice()).expect("a foxglove.SceneUpdate")
}

#[test]
fn a_map_becomes_a_grid_when_its_cells_change() {
    let h = MapHeader {
        width: 2,
        height: 2,
        ..Default::default()
    };
    let mut scene = Scene::new();
    let g = grid_of(&scene.map(&h, &[0, 1, 1, 0], 1_500_000_000).expect("a grid"));
    assert_eq!((g.column_count, g.row_stride, g.cell_stride), (2, 2, 1));
    assert_eq!(g.data.as_ref(), &[0, 100, 100, 0]);
    assert_eq!(
        g.timestamp.map(|t| (t.sec(), t.nsec())),
        Some((1, 500_000_000))
    );
    assert_eq!(g.frame_id, FRAME);
    assert!(scene.map(&h, &[0, 1, 1, 0], 2).is_none(), "the same cells");
    assert!(scene.map(&h, &[0, 0, 1, 0], 3).is_some());
}

#[test]
fn runs_of_a_column_bottom_up() {
    assert_eq!(shapes::runs(0b1101, 4), vec![(0, 1), (2, 4)]);
    assert_eq!(shapes::runs(0, 4), vec![]);
    assert_eq!(shapes::runs(u32::MAX, 32), vec![(0, 32)]);
}

#[test]
fn the_structure_is_a_box_a_run() {
    let h = StructureHeader {
        width: 3,
        height: 1,
        z_levels: 4,
        episode: 7,
        ..Default::default()
    };
    // A wall to the ceiling, a roof on level 3 over a free cell, nothing.
    let payload = cell_shared::frames::structure_payload(&[0b1111, 0b1000, 0]);
    let u = update_of(&Scene::new().structure(&h, &payload, 0).expect("cubes"));
    let e = &u.entities[0];
    assert_eq!((e.id.as_str(), e.frame_id.as_str()), ("structure", FRAME));
    assert_eq!(e.cubes.len(), 2);
    let centre = |c: &foxglove::messages::CubePrimitive| {
        let p = c
            .pose
            .as_ref()
            .and_then(|p| p.position.as_ref())
            .expect("a pose");
        (p.x, p.y, p.z)
    };
    let tall = |c: &foxglove::messages::CubePrimitive| c.size.as_ref().map(|s| s.z);
    assert_eq!(centre(&e.cubes[0]), (0.5, 0.5, 2.0));
    assert_eq!(tall(&e.cubes[0]), Some(4.0));
    assert_eq!(centre(&e.cubes[1]), (1.5, 0.5, 3.5));
    assert_eq!(tall(&e.cubes[1]), Some(1.0));
    assert_ne!(e.cubes[0].color, e.cubes[1].color, "a wall is not a roof");
    assert!(
        Scene::new().structure(&h, &payload[..4], 0).is_none(),
        "a payload its header does not match draws nothing"
    );
}

fn state() -> SimState {
    let mut s = SimState {
        robot_count: 2,
        task_count: 4,
        fixture_x: 9,
        fixture_y: 1,
        tasks_done_total: 1,
        tasks_total: 4,
        faults_total: 3,
        ..Default::default()
    };
    s.header.tick = 40;
    s.robots[0] = RobotState {
        id: 1,
        registered: 1,
        x: 2,
        y: 3,
        z: 4,
        faults: 3,
        tasks_done: 1,
        ..Default::default()
    };
    s.robots[1] = RobotState {
        id: 2,
        registered: 0,
        ..Default::default()
    };
    let task = |part, status: TaskStatus, by| TaskState {
        part,
        status: status as u8,
        rot: 1,
        part_x: 5,
        part_y: 6,
        by,
        ..Default::default()
    };
    s.tasks[0] = task(0, TaskStatus::Waiting, 0);
    s.tasks[1] = task(1, TaskStatus::Carried, 1);
    s.tasks[2] = task(2, TaskStatus::Inserted, 1);
    s.tasks[3] = task(3, TaskStatus::Queued, 0);
    s
}

#[test]
fn grippers_and_parts_stand_where_the_state_says() {
    let [bodies, tasks] = Scene::new().state(&state(), 0);
    let u = update_of(&bodies);
    let ids: Vec<&str> = u.entities.iter().map(|e| e.id.as_str()).collect();
    assert_eq!(ids, ["fixture", "robots", "parts"]);
    let robots = &u.entities[1];
    assert_eq!(robots.cubes.len(), 1, "only registered robots");
    let at = |c: &foxglove::messages::CubePrimitive| {
        let p = c.pose.expect("a pose");
        let (v, q) = (p.position.expect("x"), p.orientation.expect("q"));
        ((v.x, v.y, v.z), q)
    };
    assert_eq!(at(&robots.cubes[0]).0, (2.5, 3.5, 4.5));
    assert_eq!(robots.texts[0].text, "robot 1");
    let parts = &u.entities[2];
    assert_eq!(parts.cubes.len(), 3, "a queued part is not out yet");
    let ((x, y, _), q) = at(&parts.cubes[0]);
    assert_eq!((x, y), (5.5, 6.5));
    // A quarter turn about z.
    let half = std::f64::consts::FRAC_PI_4;
    assert!((q.z - half.sin()).abs() < 1e-12 && (q.w - half.cos()).abs() < 1e-12);
    let (carried, _) = at(&parts.cubes[1]);
    assert_eq!((carried.0, carried.1), (2.5, 3.5), "under its gripper");
    assert!(carried.2 < 4.5);
    let (inserted, _) = at(&parts.cubes[2]);
    assert_eq!((inserted.0, inserted.1), (9.5, 1.5), "on the fixture");

    assert_eq!(tasks.channel, SceneChannel::Tasks);
    let v: serde_json::Value = serde_json::from_slice(&tasks.data).expect("JSON");
    assert_eq!(v["faults"], 3);
    assert_eq!(v["robots"]["robot_1"]["tasks_done"], 1);
    assert_eq!(v["tick"], 40);
}

fn valid(channel: SceneChannel, v: &serde_json::Value) -> bool {
    let schema = channel.schema();
    assert_eq!(schema.encoding, "jsonschema");
    let s: serde_json::Value = serde_json::from_slice(&schema.data).expect("JSON");
    jsonschema::validator_for(&s).expect("a schema").is_valid(v)
}

#[test]
fn plots_hold_every_agent_and_keep_to_their_schemas() {
    let mut scene = Scene::new();
    let mut s = SocialState::default();
    s.header.sender = 3;
    s.help = 0.25;
    scene.social(&s);
    s.header.sender = 4;
    s.help = f32::NAN;
    let m = scene.social(&s);
    let v: serde_json::Value = serde_json::from_slice(&m.data).expect("JSON");
    assert_eq!(v["agents"]["agent_3"]["help"], 0.25);
    assert!(v["agents"]["agent_4"]["help"].is_null(), "NaN is null");
    assert!(valid(SceneChannel::Motivation, &v));
    let [_, tasks] = scene.state(&state(), 0);
    let mut v: serde_json::Value = serde_json::from_slice(&tasks.data).expect("JSON");
    assert!(valid(SceneChannel::Tasks, &v));
    v["faults"] = serde_json::json!("three");
    assert!(!valid(SceneChannel::Tasks, &v));
}

#[test]
fn channels_say_what_they_carry() {
    assert_eq!(SceneChannel::Map.schema().name, "foxglove.Grid");
    assert_eq!(SceneChannel::Map.schema().encoding, "protobuf");
    assert!(
        !SceneChannel::Map.schema().data.is_empty(),
        "a descriptor set"
    );
    assert_eq!(SceneChannel::Bodies.schema().name, "foxglove.SceneUpdate");
    assert_eq!(SceneChannel::Structure.message_encoding(), "protobuf");
    assert_eq!(SceneChannel::Tasks.message_encoding(), "json");
    assert_eq!(SceneChannel::Bodies.topic("a"), "cell/a/view/bodies");
    for c in SceneChannel::ALL {
        assert!(is_view_topic(&c.topic("default")));
    }
    assert!(!is_view_topic("cell/default/vision/map"));
    assert!(!is_view_topic("cell/view/sim/state"), "a cell named view");
}
