//! The spec's equations on small hand-worked cases.

use super::*;

fn p(alpha: f64, l_max: u32, beta: f64, rho: f64, c_max: u32) -> AfsParams {
    AfsParams {
        alpha,
        l_max,
        beta,
        rho,
        c_max,
    }
}

fn map(rows: &[&str]) -> BinaryMap {
    let n = rows.len();
    let m = rows[0].len();
    BinaryMap::new(
        n,
        m,
        rows.iter()
            .flat_map(|r| r.bytes().map(|b| u8::from(b == b'#')))
            .collect(),
    )
}

fn named(maps: &[BinaryMap]) -> Vec<(String, BinaryMap)> {
    maps.iter()
        .enumerate()
        .map(|(i, m)| (format!("map-{i}"), m.clone()))
        .collect()
}

#[test]
fn ties_go_to_the_lowest_index() {
    assert_eq!(pick_max(&[0.5, 0.5 + 0.5e-9, 0.2]), Some(0));
    assert_eq!(pick_max(&[0.5, 0.5 + 2e-9]), Some(1));
    assert_eq!(pick_min(&[0.3, 0.3 - 0.5e-9]), Some(0));
    assert_eq!(pick_max(&[]), None);
}

#[test]
fn first_presentation_makes_class_zero_with_t_zero() {
    let mut net = AfsNetwork::new(p(0.5, 1, 0.5, 0.5, 2), 2, 2).expect("valid");
    let x = map(&["#.", ".."]);
    let pr = net.present("a", &x).expect("same size");
    assert_eq!(
        pr,
        Presentation {
            class: 0,
            t: 0.0,
            new: true
        }
    );
    assert_eq!(net.weights(0), &[1.0, 0.5, 0.5, 0.0]);
}

#[test]
fn a_similar_map_updates_the_winner_by_eq_12() {
    let mut net = AfsNetwork::new(p(0.5, 1, 0.5, 0.3, 2), 2, 2).expect("valid");
    net.present("a", &map(&["#.", ".."])).expect("ok");
    // X* of "##/.." = [1, 1, 0.5, 0.5]; W = [1, .5, .5, 0].
    // ∧ = 1 + .5 + .5 + 0 = 2; ∨ = 1 + 1 + .5 + .5 = 3; T = 2/3 > 0.3.
    let pr = net.present("b", &map(&["##", ".."])).expect("ok");
    assert!(!pr.new && pr.class == 0);
    assert!((pr.t - 2.0 / 3.0).abs() < 1e-12);
    // W ← W − 0.5 (W − X*) = [1, .75, .5, .25].
    assert_eq!(net.weights(0), &[1.0, 0.75, 0.5, 0.25]);
    assert_eq!(net.fired, vec![2]);
}

#[test]
fn a_dissimilar_map_makes_a_new_class_carrying_the_best_existing_t() {
    let mut net = AfsNetwork::new(p(0.5, 0, 0.5, 0.9, 2), 2, 2).expect("valid");
    net.present("a", &map(&["#.", ".."])).expect("ok");
    // l_max 0: X* = X. "##/.." vs "#./..": ∧ = 1, ∨ = 2, T = 0.5 ≤ 0.9.
    let pr = net.present("b", &map(&["##", ".."])).expect("ok");
    assert_eq!(
        pr,
        Presentation {
            class: 1,
            t: 0.5,
            new: true
        }
    );
    assert_eq!(net.classes(), 2);
}

#[test]
fn t_equal_to_rho_is_not_enough() {
    let mut net = AfsNetwork::new(p(0.5, 0, 0.5, 0.5, 2), 2, 2).expect("valid");
    net.present("a", &map(&["#.", ".."])).expect("ok");
    let pr = net.present("b", &map(&["##", ".."])).expect("ok");
    assert!(pr.new, "T = 0.5 is not > rho = 0.5");
}

#[test]
fn empty_maps_are_identical_to_each_other() {
    let mut net = AfsNetwork::new(p(0.5, 2, 0.5, 0.5, 2), 2, 3).expect("valid");
    let empty = map(&["...", "..."]);
    assert!(net.present("e", &empty).expect("ok").new);
    let again = net.present("e2", &empty).expect("ok");
    assert_eq!(
        again,
        Presentation {
            class: 0,
            t: 1.0,
            new: false
        },
        "T = 1 when |X ∨ W| = 0"
    );
    // Against an obstacle map: ∧ = 0, T = 0.
    let c = net.classify("x", &map(&["#..", "..."])).expect("ok");
    assert_eq!((c.class, c.best, c.t), (None, Some(0), 0.0));
}

#[test]
fn read_only_classify_changes_nothing() {
    let mut net = AfsNetwork::new(p(0.5, 1, 0.5, 0.5, 2), 2, 2).expect("valid");
    let x = map(&["#.", ".."]);
    net.present("a", &x).expect("ok");
    let before = net.clone();
    let c = net.classify("a", &x).expect("ok");
    assert_eq!((c.class, c.t), (Some(0), 1.0));
    assert_eq!(net, before);
    let empty = AfsNetwork::new(p(0.5, 1, 0.5, 0.5, 2), 2, 2).expect("valid");
    let c = empty.classify("a", &x).expect("ok");
    assert_eq!((c.class, c.best, c.t), (None, None, 0.0));
}

#[test]
fn size_mismatch_is_an_error() {
    let mut net = AfsNetwork::new(p(0.5, 1, 0.5, 0.5, 2), 2, 2).expect("valid");
    let e = net
        .present("big", &map(&["...", "..."]))
        .expect_err("wrong size");
    assert!(matches!(e, AfsError::SizeMismatch { got_m: 3, .. }));
}

#[test]
fn centres_start_at_the_least_dense_map_and_take_the_least_overlap_next() {
    // l_max 0: X* = X. Densities 2, 1, 1, 2 → first centre map 1 (lowest index of the least).
    let maps = [
        map(&["##", ".."]),
        map(&["#.", ".."]),
        map(&[".#", ".."]),
        map(&["..", "##"]),
    ];
    let shadows: Vec<Vec<f64>> = maps.iter().map(|m| shadow(m, 0.5, 0)).collect();
    // S against centre 1 ("#./.."): map 0 → 1/(1·2) = .5, map 2 → 0, map 3 → 0: tie → 2.
    assert_eq!(seek_centres(&maps, &shadows, 2), vec![1, 2]);
    // Next: S over centres {1, 2}: map 0 → (1 + 1)/(2·2) = .5, map 3 → 0 → 3.
    assert_eq!(seek_centres(&maps, &shadows, 3), vec![1, 2, 3]);
}

#[test]
fn c_max_beyond_the_distinct_maps_and_identical_maps() {
    let a = map(&["#.", ".."]);
    let b = map(&["..", ".#"]);
    let maps = [a.clone(), a.clone(), b.clone(), a];
    let shadows: Vec<Vec<f64>> = maps.iter().map(|m| shadow(m, 0.5, 1)).collect();
    assert_eq!(
        seek_centres(&maps, &shadows, 10),
        vec![0, 2],
        "two distinct maps, two centres"
    );
}

#[test]
fn an_empty_candidate_has_s_zero() {
    let maps = [map(&["#.", ".."]), map(&["..", ".."]), map(&["##", "#."])];
    let shadows: Vec<Vec<f64>> = maps.iter().map(|m| shadow(m, 0.5, 1)).collect();
    // Least density: the empty map (1) first; then S of others against it is 0 for
    // both (X*_c = 0): tie → map 0.
    assert_eq!(seek_centres(&maps, &shadows, 2), vec![1, 0]);
}

#[test]
fn training_presents_centres_then_every_map() {
    let maps = named(&[map(&["##", ".."]), map(&["#.", ".."]), map(&["..", "##"])]);
    let t = train(p(0.5, 0, 0.5, 0.6, 2), &maps).expect("trains");
    // Centres: map 1 (density 1), then map 2 (S = 0) over map 0 (S = .5).
    assert_eq!(t.centres, vec![1, 2]);
    assert_eq!(t.assignments.len(), 3);
    // Second pass, map 0 "##/..": vs class 0 (from map 1, "#./.."): T = 1/2 ≤ .6;
    // vs class 1 ("../##"): T = 0. New class 2 with t = 0.5.
    assert_eq!(
        t.assignments[0],
        Presentation {
            class: 2,
            t: 0.5,
            new: true
        }
    );
    // Map 1 again: class 0, T = 1.
    assert_eq!(
        t.assignments[1],
        Presentation {
            class: 0,
            t: 1.0,
            new: false
        }
    );
    assert_eq!(t.network.classes(), 3);
    assert!(matches!(
        train(p(0.5, 0, 0.5, 0.6, 2), &[]),
        Err(AfsError::NoMaps)
    ));
}

#[test]
fn property_shadow_in_unit_range_t_symmetric_t_self_one_trained_map_classified_into_its_class() {
    let mut rng = cell_shared::rng::SplitMix64::new(21);
    for _ in 0..100 {
        let (n, m) = (1 + rng.below(12), 1 + rng.below(12));
        let mk = |rng: &mut cell_shared::rng::SplitMix64| {
            let pr = rng.unit() * 0.4;
            BinaryMap::new(n, m, (0..n * m).map(|_| u8::from(rng.chance(pr))).collect())
        };
        let (a, b) = (mk(&mut rng), mk(&mut rng));
        let params = p(
            0.05 + 0.9 * rng.unit(),
            rng.below(5) as u32,
            0.05 + 0.9 * rng.unit(),
            0.05 + 0.9 * rng.unit(),
            3,
        );
        let (sa, sb) = (
            shadow(&a, params.alpha, params.l_max),
            shadow(&b, params.alpha, params.l_max),
        );
        assert!(sa.iter().all(|&v| (0.0..=1.0).contains(&v)));
        let (tab, tba) = (
            super::super::similarity::similarity(&sa, &sb),
            super::super::similarity::similarity(&sb, &sa),
        );
        assert!((tab - tba).abs() < 1e-12 && (0.0..=1.0).contains(&tab));
        assert_eq!(super::super::similarity::similarity(&sa, &sa), 1.0);
        let mut net = AfsNetwork::new(params, n, m).expect("valid");
        net.present("b", &b).expect("ok");
        let pr = net.present("a", &a).expect("ok");
        let c = net.classify("a", &a).expect("ok");
        assert_eq!(
            c.class,
            Some(pr.class),
            "a map that trained a class is classified into it right after"
        );
    }
}
