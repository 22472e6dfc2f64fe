//! Pictures (PNG) with plotters. Text needs a font: the first of `$CELL_FONT` and
//! the usual DejaVu/Liberation paths that exists is read once at run time.

use crate::afs_eval::{SweepRow, KINDS};
use anyhow::{bail, Context, Result};
use plotters::prelude::*;
use std::path::Path;
use std::sync::OnceLock;

const FONT_PATHS: [&str; 4] = [
    "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf",
    "/usr/share/fonts/dejavu/DejaVuSans.ttf",
    "/usr/share/fonts/truetype/liberation/LiberationSans-Regular.ttf",
    "/usr/share/fonts/TTF/DejaVuSans.ttf",
];

/// Registers a sans-serif font for plotters, once; says where fonts were looked for.
pub fn ensure_font() -> Result<()> {
    static DONE: OnceLock<Result<(), String>> = OnceLock::new();
    let r = DONE.get_or_init(|| {
        let mut candidates: Vec<String> = std::env::var("CELL_FONT").into_iter().collect();
        candidates.extend(FONT_PATHS.iter().map(|s| s.to_string()));
        for path in &candidates {
            if let Ok(bytes) = std::fs::read(path) {
                let bytes: &'static [u8] = Box::leak(bytes.into_boxed_slice());
                if plotters::style::register_font("sans-serif", FontStyle::Normal, bytes).is_ok() {
                    return Ok(());
                }
            }
        }
        Err(format!(
            "no usable font for the plot's text (looked at {}): install fonts-dejavu-core or set CELL_FONT to a .ttf file",
            candidates.join(", ")
        ))
    });
    match r {
        Ok(()) => Ok(()),
        Err(e) => bail!("{e}"),
    }
}

fn palette(i: usize) -> RGBColor {
    const C: [RGBColor; 8] = [
        RGBColor(31, 119, 180),
        RGBColor(255, 127, 14),
        RGBColor(44, 160, 44),
        RGBColor(214, 39, 40),
        RGBColor(148, 103, 189),
        RGBColor(140, 86, 75),
        RGBColor(227, 119, 194),
        RGBColor(127, 127, 127),
    ];
    C[i % C.len()]
}

/// The AFS sweep: left, every variant kind and the false accepts against rho at
/// the default l_max; right, shift-by-1 recognition and false accepts against rho
/// for each l_max.
pub fn afs_sweep(
    path: &Path,
    sweep: &[SweepRow],
    l_maxes: &[u32],
    default_l_max: u32,
) -> Result<()> {
    ensure_font()?;
    let draw = || -> Result<(), Box<dyn std::error::Error>> {
        let root = BitMapBackend::new(path, (1400, 560)).into_drawing_area();
        root.fill(&WHITE)?;
        let (left, right) = root.split_horizontally(700);
        let rhos: Vec<f64> = {
            let mut r: Vec<f64> = sweep.iter().map(|s| s.rho).collect();
            r.sort_by(|a, b| a.total_cmp(b));
            r.dedup();
            r
        };
        let (lo, hi) = (
            rhos.first().copied().unwrap_or(0.0),
            rhos.last().copied().unwrap_or(1.0),
        );
        let shown_l = if l_maxes.contains(&default_l_max) {
            default_l_max
        } else {
            l_maxes.first().copied().unwrap_or(0)
        };
        {
            let mut chart = ChartBuilder::on(&left)
                .caption(
                    format!("AFS: variants recognized, unrelated accepted (l_max {shown_l})"),
                    ("sans-serif", 20),
                )
                .margin(15)
                .x_label_area_size(40)
                .y_label_area_size(50)
                .build_cartesian_2d(lo..hi, 0.0..1.02)?;
            chart.configure_mesh().x_desc("rho").y_desc("rate").draw()?;
            let rows: Vec<&SweepRow> = sweep.iter().filter(|s| s.l_max == shown_l).collect();
            for (k, kind) in KINDS.iter().enumerate() {
                let pts: Vec<(f64, f64)> = rows.iter().map(|r| (r.rho, r.recognized[k])).collect();
                let c = palette(k);
                chart
                    .draw_series(LineSeries::new(pts, c.stroke_width(2)))?
                    .label(*kind)
                    .legend(move |(x, y)| {
                        PathElement::new(vec![(x, y), (x + 20, y)], c.stroke_width(2))
                    });
            }
            let fa: Vec<(f64, f64)> = rows.iter().map(|r| (r.rho, r.false_accept)).collect();
            chart
                .draw_series(LineSeries::new(fa, BLACK.stroke_width(3)))?
                .label("unrelated accepted")
                .legend(|(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], BLACK.stroke_width(3))
                });
            chart
                .configure_series_labels()
                .background_style(WHITE.mix(0.85))
                .border_style(BLACK)
                .position(SeriesLabelPosition::LowerLeft)
                .draw()?;
        }
        {
            let mut chart = ChartBuilder::on(&right)
                .caption(
                    "shift by 1 recognized (solid), unrelated accepted (thin), per l_max",
                    ("sans-serif", 20),
                )
                .margin(15)
                .x_label_area_size(40)
                .y_label_area_size(50)
                .build_cartesian_2d(lo..hi, 0.0..1.02)?;
            chart.configure_mesh().x_desc("rho").y_desc("rate").draw()?;
            for (i, &l) in l_maxes.iter().enumerate() {
                let rows: Vec<&SweepRow> = sweep.iter().filter(|s| s.l_max == l).collect();
                let c = palette(i);
                let rec: Vec<(f64, f64)> = rows.iter().map(|r| (r.rho, r.recognized[0])).collect();
                let fa: Vec<(f64, f64)> = rows.iter().map(|r| (r.rho, r.false_accept)).collect();
                chart
                    .draw_series(LineSeries::new(rec, c.stroke_width(3)))?
                    .label(format!("l_max {l}"))
                    .legend(move |(x, y)| {
                        PathElement::new(vec![(x, y), (x + 20, y)], c.stroke_width(3))
                    });
                chart.draw_series(LineSeries::new(fa, c.stroke_width(1)))?;
            }
            chart
                .configure_series_labels()
                .background_style(WHITE.mix(0.85))
                .border_style(BLACK)
                .position(SeriesLabelPosition::LowerLeft)
                .draw()?;
        }
        root.present()?;
        Ok(())
    };
    draw()
        .map_err(|e| anyhow::anyhow!("{e}"))
        .with_context(|| format!("cannot draw {}", path.display()))
}

/// The learning curve: actions ÷ optimum of each task in order, a point per task
/// (filled where a stored plan was followed), and the running median of five.
pub fn learning_curve(
    path: &Path,
    points: &[(f64, f64, bool)],
    episodes_per_pass: u32,
) -> Result<()> {
    ensure_font()?;
    let draw = || -> Result<(), Box<dyn std::error::Error>> {
        let root = BitMapBackend::new(path, (1000, 520)).into_drawing_area();
        root.fill(&WHITE)?;
        let n = points.len().max(1) as f64;
        let top = points.iter().map(|p| p.1).fold(1.0f64, f64::max).min(10.0) * 1.1;
        let mut chart = ChartBuilder::on(&root)
            .caption(
                format!("learning curve: actions ÷ optimum per task ({episodes_per_pass} episodes a pass, twice)"),
                ("sans-serif", 20),
            )
            .margin(15)
            .x_label_area_size(40)
            .y_label_area_size(50)
            .build_cartesian_2d(0.0..n, 0.0..top)?;
        chart
            .configure_mesh()
            .x_desc("task (in the order done)")
            .y_desc("actions ÷ optimum")
            .draw()?;
        let blue = palette(0);
        let orange = palette(1);
        chart
            .draw_series(
                points
                    .iter()
                    .filter(|p| !p.2)
                    .map(|p| Circle::new((p.0, p.1.min(top)), 4, blue.stroke_width(2))),
            )?
            .label("searched anew")
            .legend(move |(x, y)| Circle::new((x + 10, y), 4, blue.stroke_width(2)));
        chart
            .draw_series(
                points
                    .iter()
                    .filter(|p| p.2)
                    .map(|p| Circle::new((p.0, p.1.min(top)), 4, orange.filled())),
            )?
            .label("followed a stored plan")
            .legend(move |(x, y)| Circle::new((x + 10, y), 4, orange.filled()));
        let running: Vec<(f64, f64)> = (0..points.len())
            .map(|i| {
                let lo = i.saturating_sub(2);
                let hi = (i + 3).min(points.len());
                let w: Vec<f64> = points[lo..hi].iter().map(|p| p.1).collect();
                let m = crate::stats::median(&w).unwrap_or(0.0);
                (i as f64, m.min(top))
            })
            .collect();
        chart
            .draw_series(LineSeries::new(running, BLACK.stroke_width(2)))?
            .label("running median of 5")
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLACK.stroke_width(2)));
        chart.draw_series(LineSeries::new(
            vec![(0.0, 1.0), (n, 1.0)],
            RGBColor(120, 120, 120).stroke_width(1),
        ))?;
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .position(SeriesLabelPosition::UpperRight)
            .draw()?;
        root.present()?;
        Ok(())
    };
    draw()
        .map_err(|e| anyhow::anyhow!("{e}"))
        .with_context(|| format!("cannot draw {}", path.display()))
}

/// One variant kind's medians, with and without experience.
#[derive(Debug, Clone)]
pub struct ReuseBar {
    pub kind: String,
    pub with_actions: f64,
    pub without_actions: f64,
    pub with_faults: f64,
    pub without_faults: f64,
}

/// The paper's claim at a glance: per variant kind, actions (left) and faults
/// (right) of `what` (a variant's first part, a task) with and without experience.
pub fn reuse_bars(path: &Path, what_of: &str, bars: &[ReuseBar]) -> Result<()> {
    ensure_font()?;
    let draw = || -> Result<(), Box<dyn std::error::Error>> {
        let root = BitMapBackend::new(path, (1000, 460)).into_drawing_area();
        root.fill(&WHITE)?;
        let (left, right) = root.split_horizontally(500);
        type Pick = fn(&ReuseBar) -> (f64, f64);
        let panels: [(&DrawingArea<_, _>, &str, Pick); 2] = [
            (&left, "actions", |b| (b.without_actions, b.with_actions)),
            (&right, "faults", |b| (b.without_faults, b.with_faults)),
        ];
        for (area, what, get) in panels {
            let top = bars
                .iter()
                .map(|b| get(b).0.max(get(b).1))
                .filter(|v| v.is_finite())
                .fold(1.0f64, f64::max)
                * 1.15;
            let n = bars.len().max(1) as f64;
            let mut chart = ChartBuilder::on(area)
                .caption(format!("{what_of}: {what}"), ("sans-serif", 18))
                .margin(12)
                .x_label_area_size(35)
                .y_label_area_size(50)
                .build_cartesian_2d(0.0..n, 0.0..top)?;
            let names: Vec<String> = bars.iter().map(|b| b.kind.clone()).collect();
            chart
                .configure_mesh()
                .disable_x_mesh()
                .x_labels(bars.len().max(1) * 2 + 1)
                .x_label_formatter(&|x| {
                    let i = (*x - 0.5).round();
                    if i >= 0.0 && (i - (*x - 0.5)).abs() < 0.01 {
                        names.get(i as usize).cloned().unwrap_or_default()
                    } else {
                        String::new()
                    }
                })
                .y_desc(format!("{what} (median)"))
                .draw()?;
            let (without, with) = (palette(0), palette(1));
            chart
                .draw_series(bars.iter().enumerate().map(|(i, b)| {
                    let x = i as f64;
                    Rectangle::new([(x + 0.1, 0.0), (x + 0.48, get(b).0)], without.filled())
                }))?
                .label("without experience")
                .legend(move |(x, y)| {
                    Rectangle::new([(x, y - 5), (x + 12, y + 5)], without.filled())
                });
            chart
                .draw_series(bars.iter().enumerate().map(|(i, b)| {
                    let x = i as f64;
                    Rectangle::new([(x + 0.52, 0.0), (x + 0.9, get(b).1)], with.filled())
                }))?
                .label("with experience")
                .legend(move |(x, y)| Rectangle::new([(x, y - 5), (x + 12, y + 5)], with.filled()));
            chart
                .configure_series_labels()
                .background_style(WHITE.mix(0.85))
                .border_style(BLACK)
                .position(SeriesLabelPosition::UpperRight)
                .draw()?;
        }
        root.present()?;
        Ok(())
    };
    draw()
        .map_err(|e| anyhow::anyhow!("{e}"))
        .with_context(|| format!("cannot draw {}", path.display()))
}
