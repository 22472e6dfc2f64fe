//! `cellctl report FILE.mcap --out DIR`: pictures of a recorded run, and one HTML
//! page that shows them: actions ÷ optimum of every task per robot (the learning
//! curves), faults over time, every agent's motivation over time (from
//! `agent/social`), per variant kind the actions and faults of a task with and
//! without experience, the classes the robots' networks gave each map, and the
//! work-space of every episode with what its top view does not show (openings
//! in orange, roofed pockets in blue, from `sim/truth`).

use anyhow::{bail, Context, Result};
use plotters::prelude::*;
use serde_json::Value;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

#[derive(Debug, clap::Args)]
pub struct ReportArgs {
    /// The recording.
    pub file: PathBuf,
    /// Folder for the pictures and index.html.
    #[arg(long)]
    pub out: PathBuf,
}

/// What the report reads out of a recording.
#[derive(Debug, Default)]
struct Run {
    /// (robot, episode, part, actions, faults, experience used)
    tasks: Vec<(u32, u32, u8, u32, u32, bool)>,
    /// Optimum by (episode, part).
    optimal: BTreeMap<(u32, u8), u32>,
    /// (tick, faults per robot id)
    faults: Vec<(u64, BTreeMap<u32, u32>)>,
    /// (robot, map seq, class, new)
    classes: Vec<(u32, u64, i64, bool)>,
    /// (episode, width, height, cells)
    maps: Vec<(u32, usize, usize, Vec<u8>)>,
    /// By agent: (tick, help, persist)
    motivation: BTreeMap<u32, Vec<(u64, f64, f64)>>,
    /// By episode: its variant kind's code.
    variants: BTreeMap<u32, u8>,
    /// By episode: what the top view does not show.
    hidden: BTreeMap<u32, Hidden>,
}

/// Openings (x, y, lowest and highest free level) and roofed pockets (x, y, the
/// side it opens to as `sim/truth` codes it).
#[derive(Debug, Default, Clone)]
struct Hidden {
    openings: Vec<(i32, i32, u64, u64)>,
    roofs: Vec<(i32, i32, u8)>,
}

fn read(file: &Path) -> Result<Run> {
    let bytes = std::fs::read(file).with_context(|| format!("cannot read {}", file.display()))?;
    if !bytes.starts_with(mcap::MAGIC) {
        bail!("{} is not an MCAP recording", file.display());
    }
    let mut run = Run::default();
    for m in mcap::MessageStream::new(&bytes)? {
        let m = m.with_context(|| {
            format!(
                "{} is damaged (cellctl record recover saves what is whole)",
                file.display()
            )
        })?;
        let topic = m
            .channel
            .topic
            .splitn(3, '/')
            .nth(2)
            .unwrap_or("")
            .to_string();
        if crate::scene::is_view_topic(&m.channel.topic) {
            continue;
        }
        let v: Value = super::message_json(&m.channel, &m.data)?;
        let u = |v: &Value| v.as_u64().unwrap_or(0);
        match topic.as_str() {
            "agent/metrics" => run.tasks.push((
                u(&v["header"]["sender"]) as u32,
                u(&v["episode"]) as u32,
                u(&v["part"]) as u8,
                u(&v["actions"]) as u32,
                u(&v["faults"]) as u32,
                u(&v["experience_used"]) != 0,
            )),
            "sim/truth" => {
                let e = u(&v["episode"]) as u32;
                run.variants.insert(e, u(&v["variant"]) as u8);
                let list = |key: &str, count: &str| -> Vec<Value> {
                    v[key]
                        .as_array()
                        .into_iter()
                        .flatten()
                        .take(u(&v[count]) as usize)
                        .cloned()
                        .collect()
                };
                let i = |v: &Value| v.as_i64().unwrap_or(-1) as i32;
                run.hidden.insert(
                    e,
                    Hidden {
                        openings: list("openings", "opening_count")
                            .iter()
                            .map(|o| (i(&o["x"]), i(&o["y"]), u(&o["z_lo"]), u(&o["z_hi"])))
                            .collect(),
                        roofs: list("roofs", "roof_count")
                            .iter()
                            .map(|r| (i(&r["x"]), i(&r["y"]), u(&r["open"]) as u8))
                            .collect(),
                    },
                );
                for (i, o) in v["optimal_actions"]
                    .as_array()
                    .into_iter()
                    .flatten()
                    .take(u(&v["task_count"]) as usize)
                    .enumerate()
                {
                    run.optimal.insert((e, i as u8), u(o) as u32);
                }
            }
            "sim/state" => {
                let n = u(&v["robot_count"]) as usize;
                let per: BTreeMap<u32, u32> = v["robots"]
                    .as_array()
                    .into_iter()
                    .flatten()
                    .take(n)
                    .map(|r| (u(&r["id"]) as u32, u(&r["faults"]) as u32))
                    .collect();
                run.faults.push((u(&v["header"]["tick"]), per));
            }
            "agent/social" => {
                let f = |v: &Value| v.as_f64().unwrap_or(0.0);
                run.motivation
                    .entry(u(&v["header"]["sender"]) as u32)
                    .or_default()
                    .push((u(&v["header"]["tick"]), f(&v["help"]), f(&v["persist"])));
            }
            "vision/agent" => {
                let h = &v["user_header"];
                run.classes.push((
                    u(&h["header"]["sender"]) as u32,
                    u(&h["map_seq"]),
                    h["class"].as_i64().unwrap_or(-1),
                    u(&h["new_class"]) != 0,
                ));
            }
            "vision/map" => {
                let h = &v["user_header"];
                let cells: Vec<u8> = v["payload"]
                    .as_array()
                    .into_iter()
                    .flatten()
                    .map(|c| u(c) as u8)
                    .collect();
                run.maps.push((
                    u(&h["episode"]) as u32,
                    u(&h["width"]) as usize,
                    u(&h["height"]) as usize,
                    cells,
                ));
            }
            _ => {}
        }
    }
    Ok(run)
}

type Draw = std::result::Result<(), Box<dyn std::error::Error>>;

fn learning(path: &Path, run: &Run) -> Draw {
    let root = BitMapBackend::new(path, (1000, 480)).into_drawing_area();
    root.fill(&WHITE)?;
    let mut by_robot: BTreeMap<u32, Vec<(f64, f64)>> = BTreeMap::new();
    for (i, &(robot, e, part, actions, _, _)) in run.tasks.iter().enumerate() {
        if let Some(&o) = run.optimal.get(&(e, part)).filter(|&&o| o > 0) {
            by_robot
                .entry(robot)
                .or_default()
                .push((i as f64, actions as f64 / o as f64));
        }
    }
    let top = by_robot
        .values()
        .flatten()
        .map(|p| p.1)
        .fold(1.5f64, f64::max)
        .min(10.0)
        * 1.1;
    let mut chart = ChartBuilder::on(&root)
        .caption(
            "actions ÷ optimum of each task, per robot",
            ("sans-serif", 20),
        )
        .margin(15)
        .x_label_area_size(40)
        .y_label_area_size(50)
        .build_cartesian_2d(0.0..(run.tasks.len().max(1) as f64), 0.0..top)?;
    chart
        .configure_mesh()
        .x_desc("task (in the order reported)")
        .y_desc("actions ÷ optimum")
        .draw()?;
    for (k, (robot, pts)) in by_robot.iter().enumerate() {
        let c = Palette99::pick(k).to_rgba();
        chart
            .draw_series(LineSeries::new(
                pts.iter().map(|p| (p.0, p.1.min(top))),
                c.stroke_width(2),
            ))?
            .label(format!("robot-{robot}"))
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], c.stroke_width(2)));
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .draw()?;
    root.present()?;
    Ok(())
}

fn faults(path: &Path, run: &Run) -> Draw {
    let root = BitMapBackend::new(path, (1000, 420)).into_drawing_area();
    root.fill(&WHITE)?;
    let robots: Vec<u32> = run
        .faults
        .last()
        .map(|(_, m)| m.keys().copied().collect())
        .unwrap_or_default();
    let max_t = run.faults.last().map_or(1, |f| f.0.max(1)) as f64;
    let max_f = run
        .faults
        .iter()
        .flat_map(|(_, m)| m.values())
        .copied()
        .max()
        .unwrap_or(1)
        .max(1) as f64
        * 1.1;
    let mut chart = ChartBuilder::on(&root)
        .caption("faults so far, per robot", ("sans-serif", 20))
        .margin(15)
        .x_label_area_size(40)
        .y_label_area_size(50)
        .build_cartesian_2d(0.0..max_t, 0.0..max_f)?;
    chart
        .configure_mesh()
        .x_desc("tick")
        .y_desc("faults")
        .draw()?;
    for (k, id) in robots.iter().enumerate() {
        let c = Palette99::pick(k).to_rgba();
        let pts: Vec<(f64, f64)> = run
            .faults
            .iter()
            .filter_map(|(t, m)| m.get(id).map(|&f| (*t as f64, f as f64)))
            .collect();
        chart
            .draw_series(LineSeries::new(pts, c.stroke_width(2)))?
            .label(format!("robot-{id}"))
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], c.stroke_width(2)));
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .position(SeriesLabelPosition::UpperLeft)
        .draw()?;
    root.present()?;
    Ok(())
}

fn motivation(path: &Path, run: &Run) -> Draw {
    let root = BitMapBackend::new(path, (1000, 420)).into_drawing_area();
    root.fill(&WHITE)?;
    let max_t = run
        .motivation
        .values()
        .flatten()
        .map(|p| p.0)
        .max()
        .unwrap_or(1)
        .max(1) as f64;
    let mut chart = ChartBuilder::on(&root)
        .caption(
            "motivation: to persist (solid) and to help (thin), per agent",
            ("sans-serif", 20),
        )
        .margin(15)
        .x_label_area_size(40)
        .y_label_area_size(50)
        .build_cartesian_2d(0.0..max_t, 0.0..1.05)?;
    chart
        .configure_mesh()
        .x_desc("tick")
        .y_desc("drive")
        .draw()?;
    // Robots have motivations; the feeder and fixture publish zeros: left out.
    let agents = run
        .motivation
        .iter()
        .filter(|(_, pts)| pts.iter().any(|p| p.1 > 0.0 || p.2 > 0.0));
    for (k, (id, pts)) in agents.enumerate() {
        let c = Palette99::pick(k).to_rgba();
        chart
            .draw_series(LineSeries::new(
                pts.iter().map(|p| (p.0 as f64, p.2)),
                c.stroke_width(2),
            ))?
            .label(format!("agent {id}"))
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], c.stroke_width(2)));
        chart.draw_series(LineSeries::new(
            pts.iter().map(|p| (p.0 as f64, p.1)),
            c.mix(0.5).stroke_width(1),
        ))?;
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .position(SeriesLabelPosition::LowerRight)
        .draw()?;
    root.present()?;
    Ok(())
}

fn workspace(path: &Path, w: usize, h: usize, cells: &[u8], hidden: Option<&Hidden>) -> Draw {
    let scale = 8i32;
    let root = BitMapBackend::new(path, (w as u32 * scale as u32, h as u32 * scale as u32))
        .into_drawing_area();
    root.fill(&WHITE)?;
    let cell = |x: i32, y: i32| {
        [
            (x * scale, y * scale),
            (x * scale + scale, y * scale + scale),
        ]
    };
    for y in 0..h {
        for x in 0..w {
            if cells.get(y * w + x).copied().unwrap_or(0) != 0 {
                root.draw(&Rectangle::new(cell(x as i32, y as i32), BLACK.filled()))?;
            }
        }
    }
    let orange = RGBColor(240, 140, 0);
    let blue = RGBColor(30, 100, 230);
    for &(x, y, _, _) in hidden.map_or(&[][..], |h| &h.openings) {
        root.draw(&Rectangle::new(cell(x, y), orange.filled()))?;
    }
    // A roofed pocket: its slot outlined, the way in under the roof filled.
    const STEP: [(i32, i32); 4] = [(1, 0), (0, 1), (-1, 0), (0, -1)];
    for &(x, y, open) in hidden.map_or(&[][..], |h| &h.roofs) {
        let (dx, dy) = STEP[(open as usize).min(3)];
        root.draw(&Rectangle::new(cell(x, y), blue.stroke_width(2)))?;
        root.draw(&Rectangle::new(
            cell(x + dx, y + dy),
            blue.mix(0.6).filled(),
        ))?;
    }
    root.present()?;
    Ok(())
}

/// Per variant kind, the medians of a task's actions and faults with and without
/// experience (kinds with neither are left out).
fn by_kind(run: &Run) -> Vec<crate::plot::ReuseBar> {
    use cell_shared::frames::VariantKind;
    let mut per: BTreeMap<u8, [Vec<(f64, f64)>; 2]> = BTreeMap::new();
    for &(_, e, _, actions, faults, used) in &run.tasks {
        let kind = run.variants.get(&e).copied().unwrap_or(u8::MAX);
        per.entry(kind).or_default()[used as usize].push((actions as f64, faults as f64));
    }
    let med = |v: &[(f64, f64)], f: fn(&(f64, f64)) -> f64| match v.is_empty() {
        true => f64::NAN,
        false => crate::bench::median(v.iter().map(f).collect()),
    };
    per.into_iter()
        .map(|(kind, [without, with])| crate::plot::ReuseBar {
            kind: VariantKind::from_code(kind)
                .map_or("?".into(), |k| format!("{k:?}").to_lowercase()),
            with_actions: med(&with, |p| p.0),
            without_actions: med(&without, |p| p.0),
            with_faults: med(&with, |p| p.1),
            without_faults: med(&without, |p| p.1),
        })
        .collect()
}

pub fn run(args: ReportArgs) -> Result<u8> {
    let run = read(&args.file)?;
    crate::plot::ensure_font()?;
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("cannot create {}", args.out.display()))?;
    fn err(what: &'static str) -> impl Fn(Box<dyn std::error::Error>) -> anyhow::Error {
        move |e| anyhow::anyhow!("cannot draw {what}: {e}")
    }
    learning(&args.out.join("learning.png"), &run).map_err(err("the learning curves"))?;
    faults(&args.out.join("faults.png"), &run).map_err(err("the faults"))?;
    motivation(&args.out.join("motivation.png"), &run).map_err(err("the motivations"))?;
    let mut maps = String::new();
    for (i, (episode, w, h, cells)) in run.maps.iter().enumerate() {
        let name = format!("map-{i}.png");
        workspace(
            &args.out.join(&name),
            *w,
            *h,
            cells,
            run.hidden.get(episode),
        )
        .map_err(err("a work-space"))?;
        maps.push_str(&format!(
            "<figure><img src=\"{name}\"><figcaption>episode {episode}</figcaption></figure>\n"
        ));
    }
    let mut classes =
        String::from("<table><tr><th>robot</th><th>map</th><th>class</th><th>new</th></tr>\n");
    for (robot, seq, class, new) in &run.classes {
        classes.push_str(&format!(
            "<tr><td>robot-{robot}</td><td>{seq}</td><td>{class}</td><td>{}</td></tr>\n",
            if *new { "yes" } else { "" }
        ));
    }
    classes.push_str("</table>\n");
    let used = run.tasks.iter().filter(|t| t.5).count();
    let bars = by_kind(&run);
    let mut kinds = String::from("<table><tr><th>variant</th><th>actions with experience</th><th>without</th><th>faults with</th><th>without</th></tr>\n");
    let cell = |v: f64| {
        if v.is_nan() {
            "-".to_string()
        } else {
            format!("{v:.0}")
        }
    };
    for b in &bars {
        kinds.push_str(&format!(
            "<tr><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td></tr>\n",
            b.kind,
            cell(b.with_actions),
            cell(b.without_actions),
            cell(b.with_faults),
            cell(b.without_faults)
        ));
    }
    kinds.push_str("</table>\n");
    crate::plot::reuse_bars(&args.out.join("experience.png"), "a task (median)", &bars)?;
    let html = format!(
        "<!doctype html>\n<html><head><meta charset=\"utf-8\"><title>cell report</title>\n<style>body{{font-family:sans-serif;margin:2em}} figure{{display:inline-block;margin:.5em}} img{{border:1px solid #ccc}} td,th{{padding:.2em .8em}}</style></head><body>\n<h1>Run of {}</h1>\n<p>{} tasks, {} of them following a stored plan; {} maps.</p>\n<h2>Learning</h2><img src=\"learning.png\">\n<h2>With and without experience, per variant kind</h2><img src=\"experience.png\">\n{kinds}<h2>Faults</h2><img src=\"faults.png\">\n<h2>Motivation</h2><img src=\"motivation.png\">\n<h2>Classes the networks formed</h2>\n{classes}<h2>Work-spaces</h2>\n{maps}</body></html>\n",
        args.file.display(),
        run.tasks.len(),
        used,
        run.maps.len()
    );
    std::fs::write(args.out.join("index.html"), html)?;
    eprintln!("report: {}", args.out.join("index.html").display());
    Ok(0)
}
