//! The cell does not change by accident: for seeds 1, 2 and 3 every episode of
//! the default cell (structure, slots, parts and what they need, the optimum)
//! and the run itself (its sim/state digest sequence, made here by the in-process
//! harness) hash to what `tests/reference/default-cell.txt` says, a file made by
//! `write_reference` below (the harness runs as the processes do: `determinism.rs`).

use cell_shared::config::CellConfig;
use cell_shared::frames::Motion;
use cell_sim::episode::{Episode, EpisodePlanner};
use cell_sim::world::Fnv;
use cell_tools::harness::Harness;
use std::collections::BTreeMap;

/// The reference file: `seed episode ticks digests structure` per line.
const REFERENCE: &str = include_str!("../../tests/reference/default-cell.txt");

/// FNV-1a of everything generated for an episode.
fn structure_hash(e: &Episode) -> u64 {
    let mut h = Fnv::new();
    let s = &e.world.structure;
    h.u64(s.width as u64 | (s.height as u64) << 16 | (s.z_levels as u64) << 32);
    for y in 0..s.height {
        for x in 0..s.width {
            h.u64(s.column(x, y) as u64);
        }
    }
    for slot in &s.slots {
        h.u64(slot.x as u64 | (slot.y as u64) << 16 | (slot.pocket as u64) << 32);
    }
    for p in &e.world.parts {
        let (x, y, z) = p.pos.unwrap_or((u16::MAX, u16::MAX, u16::MAX));
        h.u64(x as u64 | (y as u64) << 16 | (z as u64) << 32);
        h.u64(
            p.need.turns as u64
                | (!p.need.takes_motion(Motion::Plain) as u64) << 8
                | (p.needs_hold as u64) << 9
                | (p.order as u64) << 16
                | (p.queued as u64) << 24,
        );
    }
    for r in &e.world.robots {
        h.u64(r.id as u64 | (r.pos.0 as u64) << 32 | (r.pos.1 as u64) << 48);
    }
    for &o in &e.optimal {
        h.u64(o as u64);
    }
    h.u64(e.info.family as u64 | (e.info.kind as u64) << 32);
    h.finish()
}

fn cell(seed: u64) -> CellConfig {
    let mut c = CellConfig::default_cell();
    c.seed = seed;
    c
}

#[test]
fn every_structure_of_seeds_1_to_3_is_what_it_was() {
    let mut checked = 0;
    for line in REFERENCE.lines().filter(|l| !l.starts_with('#')) {
        let f: Vec<&str> = line.split_whitespace().collect();
        let (seed, episode): (u64, u32) =
            (f[0].parse().expect("seed"), f[1].parse().expect("episode"));
        let e = EpisodePlanner::new(&cell(seed), None).episode(episode);
        assert_eq!(
            format!("{:016x}", structure_hash(&e)),
            f[4],
            "seed {seed} episode {episode}: the generated world changed"
        );
        checked += 1;
    }
    assert_eq!(checked, 36, "three seeds of twelve episodes");
}

/// Per episode: ticks and the FNV-1a of its `(tick, digest)` sequence.
fn digest_hashes(digests: &[(u32, u64, u64)]) -> BTreeMap<u32, (u32, u64)> {
    let mut per: BTreeMap<u32, (u32, Fnv)> = BTreeMap::new();
    for &(episode, tick, digest) in digests {
        let e = per.entry(episode).or_insert((0, Fnv::new()));
        e.0 += 1;
        e.1.u64(tick);
        e.1.u64(digest);
    }
    per.into_iter()
        .map(|(k, (n, h))| (k, (n, h.finish())))
        .collect()
}

#[test]
fn the_in_process_cell_runs_as_the_processes_did_for_seeds_1_to_3() {
    for seed in 1..=3u64 {
        let mut h = Harness::new(&cell(seed)).expect("harness");
        h.run(1_000_000).expect("runs to its end");
        let got = digest_hashes(&h.record.digests);
        for line in REFERENCE.lines().filter(|l| !l.starts_with('#')) {
            let f: Vec<&str> = line.split_whitespace().collect();
            if f[0] != seed.to_string() {
                continue;
            }
            let episode: u32 = f[1].parse().expect("episode");
            let (ticks, hash) = got.get(&episode).copied().unwrap_or_default();
            assert_eq!(
                (ticks.to_string(), format!("{hash:016x}")),
                (f[2].to_string(), f[3].to_string()),
                "seed {seed} episode {episode}: ticks and digest sequence"
            );
        }
    }
}

#[test]
fn one_seed_twice_is_one_run_another_seed_another() {
    let run = |seed| {
        let mut c = cell(seed);
        c.scenario.episodes = Some(3);
        let mut h = Harness::new(&c).expect("harness");
        h.run(1_000_000).expect("runs");
        h.record.digests
    };
    let a = run(11);
    assert_eq!(a, run(11));
    assert_ne!(a, run(12));
}

/// Writes the reference from the in-process harness (which `determinism.rs`
/// checks against the processes). Run by hand only, when the world or the
/// agents change on purpose: `cargo test -p cell-tools --test same_world --
/// --ignored write_reference`.
#[test]
#[ignore]
fn write_reference() {
    let mut out = String::from(
        "# The default cell (`cellctl up --fresh --seed S --episodes 12`), seeds 1-3, its\n\
         # hidden world. Per episode: its ticks, the FNV-1a of its sim/state digests\n\
         # (run/sim-digests.log: tick, digest) and of the generated structure with its\n\
         # tasks and optimum. Made by `write_reference` in tools/tests/same_world.rs.\n\
         # seed episode ticks digests structure\n",
    );
    for seed in 1..=3u64 {
        let mut h = Harness::new(&cell(seed)).expect("harness");
        h.run(10_000_000).expect("runs to its end");
        let got = digest_hashes(&h.record.digests);
        let planner = EpisodePlanner::new(&cell(seed), None);
        for episode in 0..12u32 {
            let (ticks, hash) = got.get(&episode).copied().unwrap_or_default();
            let e = planner.episode(episode);
            out.push_str(&format!(
                "{seed} {episode} {ticks} {hash:016x} {:016x}\n",
                structure_hash(&e)
            ));
        }
    }
    std::fs::write(
        concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../tests/reference/default-cell.txt"
        ),
        out,
    )
    .expect("write the reference");
}
