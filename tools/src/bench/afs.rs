//! `cellctl bench afs`: the AFS network's speed, each against a baseline in the
//! same run. Shadowing by the distance transform against the brute force of eq. 2
//! (every cell's l_max diamond, no early exit), and classification (one min-sum
//! pass per class) against a plain memory scan of the same weight bytes.

use anyhow::{Context, Result};
use cell_agents::recognition::shadow::{shadow, shadow_brute_force};
use cell_agents::recognition::similarity::sum;
use cell_agents::recognition::{AfsNetwork, AfsParams, BinaryMap};
use cell_shared::rng::SplitMix64;
use serde::Serialize;
use std::hint::black_box;
use std::path::PathBuf;
use std::time::{Duration, Instant};

#[derive(Debug, clap::Args)]
pub struct AfsBenchArgs {
    /// Write the results as JSON here.
    #[arg(long)]
    pub json: Option<PathBuf>,
    /// Repetitions of each timing (medians are reported).
    #[arg(long, default_value_t = 7, value_parser = super::args::count::<usize>)]
    pub reps: usize,
}

#[derive(Debug, Serialize)]
struct ShadowRow {
    side: usize,
    l_max: u32,
    transform_ms: f64,
    brute_ms: f64,
    brute_vs_transform: f64,
}

#[derive(Debug, Serialize)]
struct ClassifyRow {
    classes: usize,
    maps_per_s: f64,
    classify_bytes_per_s: f64,
    memory_scan_bytes_per_s: f64,
    classify_vs_memory: f64,
}

#[derive(Debug, Serialize)]
struct Report {
    shadow: Vec<ShadowRow>,
    classify: Vec<ClassifyRow>,
    ratios: serde_json::Map<String, serde_json::Value>,
}

fn random_map(rng: &mut SplitMix64, side: usize) -> BinaryMap {
    BinaryMap::new(
        side,
        side,
        (0..side * side)
            .map(|_| u8::from(rng.chance(0.10)))
            .collect(),
    )
}

/// Median wall time of `f` over `reps` runs (each at least `min` long, looping).
fn median_time(reps: usize, min: Duration, mut f: impl FnMut()) -> Duration {
    let mut times = Vec::with_capacity(reps);
    for _ in 0..reps {
        let t0 = Instant::now();
        let mut n = 0u32;
        while n == 0 || t0.elapsed() < min {
            f();
            n += 1;
        }
        times.push((t0.elapsed() / n).as_secs_f64());
    }
    Duration::from_secs_f64(crate::stats::median(&times).unwrap_or(0.0))
}

pub fn run(args: AfsBenchArgs) -> Result<u8> {
    let mut rng = SplitMix64::new(2026);
    let reps = args.reps.max(1);
    let mut shadow_rows = Vec::new();
    for side in [64usize, 256, 1024] {
        let map = random_map(&mut rng, side);
        for l_max in [2u32, 4, 8] {
            let dt = median_time(reps, Duration::from_millis(20), || {
                black_box(shadow(black_box(&map), 0.5, l_max));
            });
            let brute_reps = if side >= 1024 { reps.min(3) } else { reps };
            let brute = median_time(brute_reps, Duration::from_millis(20), || {
                black_box(shadow_brute_force(black_box(&map), 0.5, l_max));
            });
            assert_eq!(
                shadow(&map, 0.5, l_max),
                shadow_brute_force(&map, 0.5, l_max),
                "the two agree"
            );
            let row = ShadowRow {
                side,
                l_max,
                transform_ms: dt.as_secs_f64() * 1e3,
                brute_ms: brute.as_secs_f64() * 1e3,
                brute_vs_transform: brute.as_secs_f64() / dt.as_secs_f64(),
            };
            eprintln!(
                "shadow {side:>4}² l_max {l_max}: transform {:>9.3} ms, brute force {:>10.3} ms, ratio {:>7.1}",
                row.transform_ms, row.brute_ms, row.brute_vs_transform
            );
            shadow_rows.push(row);
        }
    }
    let mut classify_rows = Vec::new();
    let side = 64;
    let probes: Vec<Vec<f64>> = (0..16)
        .map(|_| shadow(&random_map(&mut rng, side), 0.5, 4))
        .collect();
    for classes in [10usize, 100, 1000] {
        // rho close to 1: every random map makes a class of its own.
        let params = AfsParams {
            rho: 0.999,
            ..AfsParams::default()
        };
        let mut net = AfsNetwork::new(params, side, side)?;
        while net.classes() < classes {
            let xs = shadow(&random_map(&mut rng, side), 0.5, 4);
            net.present_shadowed(&xs);
        }
        let bytes = std::mem::size_of_val(net.all_weights()) as f64;
        let mut k = 0;
        let per_map = median_time(reps, Duration::from_millis(50), || {
            k = (k + 1) % probes.len();
            black_box(net.similarities(black_box(&probes[k])));
        });
        let weights = net.all_weights();
        let scan = median_time(reps, Duration::from_millis(50), || {
            black_box(sum(black_box(weights)));
        });
        let row = ClassifyRow {
            classes,
            maps_per_s: 1.0 / per_map.as_secs_f64(),
            classify_bytes_per_s: bytes / per_map.as_secs_f64(),
            memory_scan_bytes_per_s: bytes / scan.as_secs_f64(),
            classify_vs_memory: scan.as_secs_f64() / per_map.as_secs_f64(),
        };
        eprintln!(
            "classify 64x64 against {classes:>4} classes: {:>10.0} maps/s, {:>6.2} GB/s scanned; memory scan {:>6.2} GB/s; ratio {:.2}",
            row.maps_per_s,
            row.classify_bytes_per_s / 1e9,
            row.memory_scan_bytes_per_s / 1e9,
            row.classify_vs_memory
        );
        classify_rows.push(row);
    }
    let mut ratios = serde_json::Map::new();
    for r in &shadow_rows {
        ratios.insert(
            format!("shadow_dt_vs_brute_{}_l{}", r.side, r.l_max),
            serde_json::json!(r.brute_vs_transform),
        );
    }
    for r in &classify_rows {
        ratios.insert(
            format!("classify_scan_vs_memory_{}", r.classes),
            serde_json::json!(r.classify_vs_memory),
        );
    }
    println!("| map | l_max | transform ms | brute force ms | brute ÷ transform |");
    println!("|---:|---:|---:|---:|---:|");
    for r in &shadow_rows {
        println!(
            "| {}² | {} | {:.3} | {:.3} | {:.1} |",
            r.side, r.l_max, r.transform_ms, r.brute_ms, r.brute_vs_transform
        );
    }
    println!();
    println!("| classes (64×64) | maps/s | classify GB/s | memory scan GB/s | classify ÷ memory |");
    println!("|---:|---:|---:|---:|---:|");
    for r in &classify_rows {
        println!(
            "| {} | {:.0} | {:.2} | {:.2} | {:.2} |",
            r.classes,
            r.maps_per_s,
            r.classify_bytes_per_s / 1e9,
            r.memory_scan_bytes_per_s / 1e9,
            r.classify_vs_memory
        );
    }
    println!();
    let get = |k: &str| ratios.get(k).and_then(|v| v.as_f64()).unwrap_or(f64::NAN);
    println!(
        "shadow_dt_vs_brute_256_l8     = {:.1}  (target >= 20)",
        get("shadow_dt_vs_brute_256_l8")
    );
    println!(
        "classify_scan_vs_memory_1000  = {:.2}  (target >= 0.5)",
        get("classify_scan_vs_memory_1000")
    );
    let report = Report {
        shadow: shadow_rows,
        classify: classify_rows,
        ratios,
    };
    if let Some(path) = &args.json {
        std::fs::write(path, serde_json::to_string_pretty(&report)? + "\n")
            .with_context(|| format!("cannot write {}", path.display()))?;
    }
    Ok(0)
}
