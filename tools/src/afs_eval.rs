//! `cellctl afs eval`: recognition quality on structure families from the scenario
//! generator. A network is trained (working mode) on the base structure of every
//! family; then variants (shifted by 1, 2, 3 cells, rotated by 5–20°, reshaped,
//! turned by 90°) are classified read-only: a variant is recognized when it falls
//! into its base's class. Unrelated structures are falsely accepted when they fall
//! into any class. Swept over rho and l_max. Then order dependence: the adjusted
//! Rand index between the partitions of 10 shuffled presentation orders and the
//! original order, with and without the centre-seeking initiation.

use crate::world_arg::WorldArg;
use anyhow::{Context, Result};
use cell_agents::recognition::{network, AfsNetwork, AfsParams, BinaryMap};
use cell_shared::config::{CellConfig, WorldKind};
use cell_shared::rng::SplitMix64;
use cell_sim::generator::{self, KeepOut};
use cell_sim::layout::{Layout, Transform};
use serde::Serialize;
use std::path::PathBuf;

#[derive(Debug, clap::Args)]
pub struct EvalArgs {
    /// Write the figures as JSON here.
    #[arg(long)]
    pub json: Option<PathBuf>,
    /// Draw the sweep as a PNG here.
    #[arg(long)]
    pub plot: Option<PathBuf>,
    /// Structure families (and as many unrelated structures).
    #[arg(long, default_value_t = 30)]
    pub families: u32,
    /// Seed of the generator.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// rho values to sweep (comma-separated).
    #[arg(
        long,
        value_delimiter = ',',
        default_value = "0.3,0.35,0.4,0.45,0.5,0.55,0.6,0.7,0.8"
    )]
    pub rho: Vec<f64>,
    /// l_max values to sweep (comma-separated).
    #[arg(long, value_delimiter = ',', default_value = "0,1,2,3,4,6,8")]
    pub l_max: Vec<u32>,
    #[arg(long, default_value_t = AfsParams::default().alpha)]
    pub alpha: f64,
    #[arg(long, default_value_t = AfsParams::default().beta)]
    pub beta: f64,
    /// Shuffled orders for the order-dependence figure.
    #[arg(long, default_value_t = 10)]
    pub orders: usize,
    /// The generator's world the families are built in.
    #[arg(long, value_enum, default_value_t = WorldArg::Hidden)]
    pub world: WorldArg,
}

/// The variant kinds measured, in table order.
pub const KINDS: [&str; 6] = ["shift1", "shift2", "shift3", "rotate", "reshape", "rot90"];

/// The maps of one family: its base and one variant of each kind.
#[derive(Debug, Clone)]
pub struct Family {
    pub base: BinaryMap,
    pub variants: Vec<BinaryMap>,
}

fn to_map(layout: Layout, cell: &CellConfig, keep: &KeepOut) -> BinaryMap {
    let s = generator::finish(layout, cell, keep);
    BinaryMap::new(s.height as usize, s.width as usize, s.top_view())
}

/// Families and unrelated structures of the default cell's generator.
pub fn dataset(families: u32, seed: u64, world: WorldKind) -> (Vec<Family>, Vec<BinaryMap>) {
    let mut cell = CellConfig::default_cell();
    cell.seed = seed;
    cell.scenario.world = world;
    cell.scenario.families = families;
    let keep = KeepOut::from_config(&cell);
    let (w, h) = (cell.grid.width, cell.grid.height);
    let mut rng = SplitMix64::new(seed).fork(0xE7A1);
    let fams = (0..families)
        .map(|f| {
            let base = generator::family_base(&cell, f);
            let mut variants = Vec::new();
            for d in 1..=3 {
                let (dx, dy) = [(d, 0), (-d, 0), (0, d), (0, -d)][rng.below(4)];
                variants.push(base.transformed(
                    &Transform {
                        dx,
                        dy,
                        ..Default::default()
                    },
                    w,
                    h,
                ));
            }
            let angle = rng.range_i32(5, 20) as f64 * if rng.chance(0.5) { 1.0 } else { -1.0 };
            variants.push(base.transformed(
                &Transform {
                    angle_deg: angle,
                    ..Default::default()
                },
                w,
                h,
            ));
            let mut reshaped = base.clone();
            generator::reshape(&mut rng, &mut reshaped);
            variants.push(reshaped);
            variants.push(base.transformed(
                &Transform {
                    quarter_turns: 1,
                    ..Default::default()
                },
                w,
                h,
            ));
            Family {
                base: to_map(base, &cell, &keep),
                variants: variants
                    .into_iter()
                    .map(|l| to_map(l, &cell, &keep))
                    .collect(),
            }
        })
        .collect();
    let unrelated = (0..families)
        .map(|k| to_map(generator::unrelated(&cell, k).0, &cell, &keep))
        .collect();
    (fams, unrelated)
}

#[derive(Debug, Clone, Serialize)]
pub struct SweepRow {
    pub rho: f64,
    pub l_max: u32,
    /// Recognition rate per kind of [`KINDS`].
    pub recognized: Vec<f64>,
    pub false_accept: f64,
    /// Classes the bases made.
    pub classes: usize,
}

/// One point of the sweep.
pub fn sweep_point(
    fams: &[Family],
    unrelated: &[BinaryMap],
    params: AfsParams,
) -> Result<SweepRow> {
    let (n, m) = (fams[0].base.n, fams[0].base.m);
    let mut net = AfsNetwork::new(params, n, m)?;
    let base_class: Vec<usize> = fams
        .iter()
        .enumerate()
        .map(|(i, f)| net.present(&format!("base-{i}"), &f.base).map(|p| p.class))
        .collect::<Result<_, _>>()?;
    let mut recognized = vec![0.0; KINDS.len()];
    for (f, fam) in fams.iter().enumerate() {
        for (k, v) in fam.variants.iter().enumerate() {
            if net.classify("variant", v)?.class == Some(base_class[f]) {
                recognized[k] += 1.0;
            }
        }
    }
    for r in &mut recognized {
        *r /= fams.len() as f64;
    }
    let accepted = unrelated
        .iter()
        .map(|u| net.classify("unrelated", u).map(|c| c.class.is_some()))
        .collect::<Result<Vec<_>, _>>()?;
    let false_accept =
        accepted.iter().filter(|&&a| a).count() as f64 / unrelated.len().max(1) as f64;
    Ok(SweepRow {
        rho: params.rho,
        l_max: params.l_max,
        recognized,
        false_accept,
        classes: net.classes(),
    })
}

/// Adjusted Rand index of two labelings of the same items.
pub fn adjusted_rand_index(a: &[usize], b: &[usize]) -> f64 {
    use std::collections::HashMap;
    let n = a.len() as f64;
    let c2 = |x: f64| x * (x - 1.0) / 2.0;
    let mut table: HashMap<(usize, usize), f64> = HashMap::new();
    let mut ra: HashMap<usize, f64> = HashMap::new();
    let mut rb: HashMap<usize, f64> = HashMap::new();
    for (&x, &y) in a.iter().zip(b) {
        *table.entry((x, y)).or_default() += 1.0;
        *ra.entry(x).or_default() += 1.0;
        *rb.entry(y).or_default() += 1.0;
    }
    let index: f64 = table.values().map(|&v| c2(v)).sum();
    let sa: f64 = ra.values().map(|&v| c2(v)).sum();
    let sb: f64 = rb.values().map(|&v| c2(v)).sum();
    let expected = sa * sb / c2(n);
    let max = (sa + sb) / 2.0;
    if (max - expected).abs() < 1e-12 {
        1.0
    } else {
        (index - expected) / (max - expected)
    }
}

/// Final partition of `maps` (read-only classes; an unknown map is alone).
fn partition(net: &AfsNetwork, maps: &[BinaryMap]) -> Result<Vec<usize>> {
    maps.iter()
        .enumerate()
        .map(|(i, x)| Ok(net.classify("m", x)?.class.unwrap_or(usize::MAX / 2 + i)))
        .collect()
}

#[derive(Debug, Clone, Serialize)]
pub struct OrderFigure {
    pub with_initiation: bool,
    pub ari_mean: f64,
    pub ari_min: f64,
    pub classes_min: usize,
    pub classes_max: usize,
}

/// ARI of shuffled orders against the original order.
pub fn order_dependence(
    maps: &[BinaryMap],
    params: AfsParams,
    orders: usize,
    with_initiation: bool,
    seed: u64,
) -> Result<OrderFigure> {
    let run = |order: &[usize]| -> Result<(Vec<usize>, usize)> {
        let shuffled: Vec<(String, BinaryMap)> = order
            .iter()
            .map(|&i| (format!("m{i}"), maps[i].clone()))
            .collect();
        let net = if with_initiation {
            network::train(params, &shuffled)?.network
        } else {
            let mut net = AfsNetwork::new(params, maps[0].n, maps[0].m)?;
            for (name, x) in &shuffled {
                net.present(name, x)?;
            }
            net
        };
        Ok((partition(&net, maps)?, net.classes()))
    };
    let identity: Vec<usize> = (0..maps.len()).collect();
    let (reference, c0) = run(&identity)?;
    let mut rng = SplitMix64::new(seed).fork(0x0DE5);
    let (mut aris, mut classes) = (Vec::new(), vec![c0]);
    for _ in 0..orders {
        let mut order = identity.clone();
        rng.shuffle(&mut order);
        let (p, c) = run(&order)?;
        aris.push(adjusted_rand_index(&reference, &p));
        classes.push(c);
    }
    Ok(OrderFigure {
        with_initiation,
        ari_mean: aris.iter().sum::<f64>() / aris.len().max(1) as f64,
        ari_min: aris.iter().copied().fold(f64::INFINITY, f64::min),
        classes_min: *classes.iter().min().unwrap_or(&0),
        classes_max: *classes.iter().max().unwrap_or(&0),
    })
}

#[derive(Debug, Serialize)]
struct Report {
    families: u32,
    seed: u64,
    kinds: Vec<&'static str>,
    defaults: AfsParams,
    sweep: Vec<SweepRow>,
    at_defaults: SweepRow,
    order: Vec<OrderFigure>,
}

pub fn run(args: EvalArgs) -> Result<u8> {
    let defaults = AfsParams::default();
    let (fams, unrelated) = dataset(args.families, args.seed, args.world.kind());
    let mut sweep = Vec::new();
    for &l_max in &args.l_max {
        for &rho in &args.rho {
            let p = AfsParams {
                alpha: args.alpha,
                beta: args.beta,
                rho,
                l_max,
                ..defaults
            };
            sweep.push(sweep_point(&fams, &unrelated, p)?);
        }
    }
    let at_defaults = sweep_point(&fams, &unrelated, defaults)?;
    let mut all: Vec<BinaryMap> = Vec::new();
    for f in &fams {
        all.push(f.base.clone());
        // Bases and their near variants (shifts, rotation, reshape): what should group.
        all.extend(f.variants[..5].iter().cloned());
    }
    let order = vec![
        order_dependence(&all, defaults, args.orders, false, args.seed)?,
        order_dependence(&all, defaults, args.orders, true, args.seed)?,
    ];
    println!("recognition rate of variants (into their base's class), false accepts of unrelated structures");
    println!(
        "| l_max | rho | {} | false accept | classes |",
        KINDS.join(" | ")
    );
    println!("|---:|---:|{}---:|---:|", "---:|".repeat(KINDS.len()));
    for r in sweep.iter().chain(std::iter::once(&at_defaults)) {
        let rates: Vec<String> = r
            .recognized
            .iter()
            .map(|v| format!("{:.0}%", 100.0 * v))
            .collect();
        println!(
            "| {} | {} | {} | {:.0}% | {} |",
            r.l_max,
            r.rho,
            rates.join(" | "),
            100.0 * r.false_accept,
            r.classes
        );
    }
    println!(
        "defaults alpha {} l_max {} beta {} rho {}: shift1 {:.0}%, reshape {:.0}%, false accept {:.0}% (targets >= 90%, >= 90%, <= 5%)",
        defaults.alpha,
        defaults.l_max,
        defaults.beta,
        defaults.rho,
        100.0 * at_defaults.recognized[0],
        100.0 * at_defaults.recognized[4],
        100.0 * at_defaults.false_accept
    );
    for o in &order {
        println!(
            "order dependence ({} initiation), {} shuffled orders of {} maps: ARI mean {:.3}, min {:.3}; classes {}..{}",
            if o.with_initiation { "with" } else { "without" },
            args.orders,
            all.len(),
            o.ari_mean,
            o.ari_min,
            o.classes_min,
            o.classes_max
        );
    }
    let report = Report {
        families: args.families,
        seed: args.seed,
        kinds: KINDS.to_vec(),
        defaults,
        sweep,
        at_defaults,
        order,
    };
    if let Some(path) = &args.json {
        std::fs::write(path, serde_json::to_string_pretty(&report)? + "\n")
            .with_context(|| format!("cannot write {}", path.display()))?;
    }
    if let Some(path) = &args.plot {
        crate::plot::afs_sweep(path, &report.sweep, &args.l_max, defaults.l_max)?;
        eprintln!("plot: {}", path.display());
    }
    Ok(0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ari_of_equal_partitions_is_one_and_of_a_split_less() {
        assert_eq!(adjusted_rand_index(&[0, 0, 1, 1], &[5, 5, 7, 7]), 1.0);
        assert!(adjusted_rand_index(&[0, 0, 1, 1], &[0, 1, 2, 3]) < 0.5);
    }
}
