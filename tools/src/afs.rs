//! `cellctl afs shadow | train | classify | eval`: the AFS network offline, reading
//! map files and printing the spec's JSON on stdout.

use anyhow::{Context, Result};
use cell_agents::recognition::{map_file, model_file, network, AfsParams, BinaryMap};
use cell_shared::config::validate_shadow;
use serde_json::{json, Value};
use std::path::PathBuf;

#[derive(Debug, clap::Subcommand)]
pub enum AfsCmd {
    /// Print the shadowed hidden layer X* of every map.
    #[command(allow_negative_numbers = true)]
    Shadow {
        #[arg(long)]
        alpha: f64,
        #[arg(long)]
        l_max: u32,
        /// Map file.
        file: PathBuf,
    },
    /// Seek centres, train on every map, and classify them after training.
    #[command(allow_negative_numbers = true)]
    Train {
        #[arg(long)]
        alpha: f64,
        #[arg(long)]
        l_max: u32,
        #[arg(long)]
        beta: f64,
        #[arg(long)]
        rho: f64,
        #[arg(long)]
        c_max: u32,
        /// Map file.
        file: PathBuf,
        /// Save the trained model here.
        #[arg(long)]
        save: Option<PathBuf>,
    },
    /// Classify every map with a saved model (read-only, or learning with --learn).
    Classify {
        #[arg(long)]
        model: PathBuf,
        /// Map file.
        file: PathBuf,
        /// Present every map in working mode (the network learns) and save the model back.
        #[arg(long)]
        learn: bool,
    },
    /// Recognition quality on structure families from the scenario generator.
    Eval(crate::afs_eval::EvalArgs),
}

fn class_json(c: Option<usize>) -> Value {
    c.map_or(Value::Null, |k| json!(k))
}

fn final_rows(net: &network::AfsNetwork, maps: &[(String, BinaryMap)]) -> Result<Vec<Value>> {
    maps.iter()
        .map(|(name, x)| {
            let c = net.classify(name, x)?;
            Ok(json!({"name": name, "class": class_json(c.class), "t": c.t}))
        })
        .collect()
}

/// Runs an `afs` command; prints its JSON; returns the exit code.
pub fn run(cmd: AfsCmd) -> Result<u8> {
    let out = match cmd {
        AfsCmd::Shadow { alpha, l_max, file } => {
            // Everything but l_max (which needs the maps' size) before any work.
            AfsParams {
                alpha,
                ..AfsParams::default()
            }
            .validate(None)?;
            let maps = map_file::load(&file)?;
            let (n, m) = (maps[0].1.n, maps[0].1.m);
            validate_shadow(alpha, l_max, n, m)?;
            let rows: Vec<Value> = maps
                .iter()
                .map(|(name, x)| {
                    let s = cell_agents::recognition::shadow::shadow(x, alpha, l_max);
                    let grid: Vec<&[f64]> = s.chunks(x.m).collect();
                    json!({"name": name, "shadow": grid})
                })
                .collect();
            json!({ "maps": rows })
        }
        AfsCmd::Train {
            alpha,
            l_max,
            beta,
            rho,
            c_max,
            file,
            save,
        } => {
            let p = AfsParams {
                alpha,
                l_max,
                beta,
                rho,
                c_max,
            };
            // Everything but l_max (which needs the maps' size) before any work.
            p.validate(None)?;
            let maps = map_file::load(&file)?;
            let t = network::train(p, &maps)?;
            let assignments: Vec<Value> = maps
                .iter()
                .zip(&t.assignments)
                .map(|((name, _), a)| json!({"name": name, "class": a.class, "t": a.t, "new": a.new}))
                .collect();
            let finals = final_rows(&t.network, &maps)?;
            if let Some(path) = save {
                model_file::save(&t.network, &path)?;
            }
            json!({
                "centers": t.centres,
                "classes": t.network.classes(),
                "assignments": assignments,
                "final": finals,
            })
        }
        AfsCmd::Classify { model, file, learn } => {
            let mut net = model_file::load(&model)?;
            let maps = map_file::load(&file)?;
            for (name, x) in &maps {
                net.check(name, x)
                    .with_context(|| file.display().to_string())?;
            }
            let rows = if learn {
                let rows: Vec<Value> = maps
                    .iter()
                    .map(|(name, x)| {
                        let p = net.present(name, x)?;
                        Ok(json!({"name": name, "class": p.class, "t": p.t, "new": p.new}))
                    })
                    .collect::<Result<_>>()?;
                model_file::save(&net, &model)?;
                rows
            } else {
                final_rows(&net, &maps)?
            };
            json!({ "final": rows })
        }
        AfsCmd::Eval(args) => return crate::afs_eval::run(args),
    };
    println!("{}", serde_json::to_string(&out)?);
    Ok(0)
}
