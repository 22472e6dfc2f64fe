//! `cellctl afs` as a person uses it: map files in, the spec's JSON out, a model
//! saved and used again, errors with file, line and column.

use cell_tests::*;

#[test]
fn shadow_train_classify_and_learn() {
    let cell = TestCell::new("afscli");
    let maps = cell.dir.join("maps.txt");
    std::fs::write(&maps, "> a\n#...\n....\n\n> b\n....\n...#\n\n#...\n....\n").expect("map file");
    let path = maps.display().to_string();

    let (code, out, err) =
        cell.cellctl(&["afs", "shadow", "--alpha", "0.5", "--l-max", "1", &path]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).expect("JSON");
    assert_eq!(v["maps"][0]["name"], "a");
    assert_eq!(v["maps"][2]["name"], "map-2");
    assert_eq!(
        v["maps"][0]["shadow"],
        serde_json::json!([[1.0, 0.5, 0.0, 0.0], [0.5, 0.0, 0.0, 0.0]])
    );

    let model = cell.dir.join("m.afs");
    let model_s = model.display().to_string();
    let (code, out, err) = cell.cellctl(&[
        "afs", "train", "--alpha", "0.5", "--l-max", "1", "--beta", "0.5", "--rho", "0.5",
        "--c-max", "4", &path, "--save", &model_s,
    ]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).expect("JSON");
    // Centres: a (density 1, first), then b (no overlap); map-2 equals a.
    assert_eq!(v["centers"], serde_json::json!([0, 1]));
    assert_eq!(v["classes"], 2);
    assert_eq!(
        v["assignments"][2],
        serde_json::json!({"name": "map-2", "class": 0, "t": 1.0, "new": false})
    );
    assert_eq!(v["final"][1]["class"], 1);

    let other = cell.dir.join("other.txt");
    std::fs::write(&other, "##..\n##..\n").expect("map file");
    let (code, out, err) = cell.cellctl(&[
        "afs",
        "classify",
        "--model",
        &model_s,
        &other.display().to_string(),
    ]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).expect("JSON");
    assert!(v["final"][0]["class"].is_null(), "unknown: {v}");
    let (code, out, _) = cell.cellctl(&[
        "afs",
        "classify",
        "--model",
        &model_s,
        &other.display().to_string(),
        "--learn",
    ]);
    assert_eq!(code, 0);
    let v: serde_json::Value = serde_json::from_str(&out).expect("JSON");
    assert_eq!(
        (v["final"][0]["class"].clone(), v["final"][0]["new"].clone()),
        (serde_json::json!(2), serde_json::json!(true))
    );
    let (_, out, _) = cell.cellctl(&[
        "afs",
        "classify",
        "--model",
        &model_s,
        &other.display().to_string(),
    ]);
    let v: serde_json::Value = serde_json::from_str(&out).expect("JSON");
    assert_eq!(v["final"][0]["class"], 2, "--learn saved the model back");
}

#[test]
fn bad_input_is_refused_with_where_and_what() {
    let cell = TestCell::new("afsbad");
    let maps = cell.dir.join("bad.txt");
    std::fs::write(&maps, "#..\n#x.\n").expect("map file");
    let path = maps.display().to_string();
    let (code, _, err) = cell.cellctl(&["afs", "shadow", "--alpha", "0.5", "--l-max", "1", &path]);
    assert_ne!(code, 0);
    assert!(err.contains(&format!("{path}:2:2:")), "{err}");
    let good = cell.dir.join("good.txt");
    std::fs::write(&good, "#..\n...\n").expect("map file");
    let good_s = good.display().to_string();
    let (code, _, err) =
        cell.cellctl(&["afs", "shadow", "--alpha", "1.5", "--l-max", "1", &good_s]);
    assert_ne!(code, 0);
    assert!(err.contains("alpha"), "{err}");
    let (code, _, err) =
        cell.cellctl(&["afs", "shadow", "--alpha", "0.5", "--l-max", "6", &good_s]);
    assert_ne!(code, 0, "l_max above n + m = 5");
    assert!(err.contains("l_max"), "{err}");
    let junk = cell.dir.join("junk.afs");
    std::fs::write(&junk, "CELLAFS\0\x02\0\0\0 truncated").expect("junk");
    let (code, _, err) = cell.cellctl(&[
        "afs",
        "classify",
        "--model",
        &junk.display().to_string(),
        &good_s,
    ]);
    assert_ne!(code, 0);
    assert!(err.contains("truncated"), "{err}");
}
