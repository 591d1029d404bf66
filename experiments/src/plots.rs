//! SVG plots of a sweep, into `<out>/plots/`, from the trials' `trace.csv` (see [`crate::trace`]):
//!
//! - Table II (the paper's Figs. 9-10): per push speed and push time, the base's lateral position
//!   against time, one curve per controller, the push marked; a grey circle where a robot fell
//!   (first trunk contact if the bridge reported it, else the first sample below 0.15 m, else the
//!   end of the run); `lateral_<speed>.svg` puts all push times of a speed on one page.
//! - Table III (Fig. 14): per controller, base height, lateral and forward position against time,
//!   one curve per seed, the block window shaded: `motor_block_<controller>.svg`.
//! - Table II (Figs. 11-12): per push speed and push time, the contact sequence of each
//!   controller's first plan after the push against the gait reference's: `gait_<speed>.svg`.

use std::path::{Path, PathBuf};

use plotters::prelude::*;

use crate::tables::speed;
use crate::trace::{read_trace, Sample};
use crate::trial::{Controller, TrialRow};

type PlotResult<T> = Result<T, Box<dyn std::error::Error>>;

const PALETTE: [RGBColor; 6] =
    [RGBColor(31, 119, 180), RGBColor(214, 39, 40), RGBColor(44, 160, 44), RGBColor(255, 127, 14), RGBColor(148, 103, 189), RGBColor(120, 120, 120)];

/// Trunk height below which a robot counts as fallen (`robot::fall`), m.
const FALL_HEIGHT_M: f64 = 0.15;

fn colour(c: Controller) -> RGBColor {
    match c {
        Controller::Hilqr => PALETTE[0],
        Controller::ConvexMpc => PALETTE[1],
        Controller::InstantQp => PALETTE[2],
    }
}

fn trace_of(row: &TrialRow) -> Option<Vec<Sample>> {
    read_trace(&Path::new(&row.dir).join("trace.csv")).ok().filter(|t| !t.is_empty())
}

/// Where a fallen trial is marked: (t, lateral) at its first body contact, else at its first
/// sample under the fall height, else at its end.
fn fall_point(row: &TrialRow, tr: &[Sample]) -> Option<(f64, f64)> {
    if !row.result.fell {
        return None;
    }
    let y0 = tr[0].p[1];
    let at = row.result.first_body_contact_s.and_then(|t| tr.iter().find(|s| s.t >= t)).or_else(|| tr.iter().find(|s| s.p[2] < FALL_HEIGHT_M)).or(tr.last())?;
    Some((at.t, at.p[1] - y0))
}

struct Series {
    label: String,
    colour: RGBColor,
    points: Vec<(f64, f64)>,
    fell_at: Option<(f64, f64)>,
}

fn range(series: &[Series], extra: &[f64]) -> (f64, f64, f64, f64) {
    let mut b = (f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY);
    for &(x, y) in series.iter().flat_map(|s| s.points.iter()) {
        if x.is_finite() && y.is_finite() {
            b = (b.0.min(x), b.1.max(x), b.2.min(y), b.3.max(y));
        }
    }
    for &y in extra {
        b = (b.0, b.1, b.2.min(y), b.3.max(y));
    }
    if !b.0.is_finite() {
        return (0.0, 1.0, -1.0, 1.0);
    }
    let pad = ((b.3 - b.2) * 0.05).max(1e-3);
    (b.0, b.1.max(b.0 + 1e-3), b.2 - pad, b.3 + pad)
}

/// Draws one panel of curves (with a shaded window and a vertical marker, if given).
fn panel(
    area: &DrawingArea<SVGBackend, plotters::coord::Shift>,
    title: &str,
    y_label: &str,
    series: &[Series],
    shade: Option<(f64, f64)>,
    mark: Option<f64>,
) -> PlotResult<()> {
    let (x0, x1, y0, y1) = range(series, &[]);
    let mut chart =
        ChartBuilder::on(area).caption(title, ("sans-serif", 15)).margin(8).x_label_area_size(30).y_label_area_size(60).build_cartesian_2d(x0..x1, y0..y1)?;
    chart.configure_mesh().x_desc("robot time [s]").y_desc(y_label).draw()?;
    if let Some((a, b)) = shade {
        chart.draw_series(std::iter::once(Rectangle::new([(a, y0), (b, y1)], RGBColor(200, 200, 200).mix(0.5).filled())))?;
    }
    if let Some(t) = mark {
        chart.draw_series(std::iter::once(PathElement::new(vec![(t, y0), (t, y1)], BLACK.stroke_width(1))))?;
    }
    for s in series {
        let col = s.colour;
        chart
            .draw_series(LineSeries::new(s.points.iter().copied(), col.stroke_width(2)))?
            .label(s.label.clone())
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], col.stroke_width(2)));
        if let Some(p) = s.fell_at {
            chart.draw_series(std::iter::once(Circle::new(p, 7, RGBColor(128, 128, 128).filled())))?;
        }
    }
    chart.configure_series_labels().background_style(WHITE.mix(0.8)).border_style(BLACK).draw()?;
    Ok(())
}

/// The push speeds of `rows`, ascending, each with its push times, ascending.
fn pushes(rows: &[&TrialRow]) -> Vec<(f64, Vec<f64>)> {
    let sorted = |mut v: Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v.dedup();
        v
    };
    let speeds = sorted(rows.iter().filter_map(|r| r.spec.push_mps).collect());
    speeds.into_iter().map(|v| (v, sorted(rows.iter().filter(|r| r.spec.push_mps == Some(v)).filter_map(|r| r.spec.push_at_s).collect()))).collect()
}

/// Table II plots: one page per push speed, one panel per push time (lateral position from the
/// start against time, one curve per controller, and the unpushed gait reference's as
/// "nominal" as in the paper's figures). Returns the files written.
pub fn table2_plots(rows: &[&TrialRow], nominal: Option<&[(f64, f64)]>, out: &Path) -> PlotResult<Vec<PathBuf>> {
    std::fs::create_dir_all(out)?;
    let mut files = Vec::new();
    for (v, times) in pushes(rows) {
        let path = out.join(format!("lateral_{}.svg", speed(v).replace('.', "p")));
        files.push(path.clone());
        let root = SVGBackend::new(&path, (1000, 240 * times.len().max(1) as u32)).into_drawing_area();
        root.fill(&WHITE)?;
        let root = root.titled(&format!("Lateral push {} m/s (world +y): base lateral position, grey circle = fell", speed(v)), ("sans-serif", 20))?;
        for (area, t) in root.split_evenly((times.len().max(1), 1)).iter().zip(&times) {
            let mut series = Vec::new();
            if let Some(n) = nominal {
                series.push(Series { label: "nominal (gait reference, no push)".into(), colour: BLACK, points: n.to_vec(), fell_at: None });
            }
            let mut trials: Vec<&&TrialRow> = rows.iter().filter(|r| r.spec.push_mps == Some(v) && r.spec.push_at_s == Some(*t)).collect();
            trials.sort_by_key(|r| (r.spec.controller, r.spec.seed));
            for r in trials {
                let Some(tr) = trace_of(r) else { continue };
                let y0 = tr[0].p[1];
                series.push(Series {
                    label: format!("{}{}", r.spec.controller.paper_name(), if r.result.fell { " (fell)" } else { "" }),
                    colour: colour(r.spec.controller),
                    points: tr.iter().map(|s| (s.t, s.p[1] - y0)).collect(),
                    fell_at: fall_point(r, &tr),
                });
            }
            panel(area, &format!("push at {t} s"), "lateral y [m]", &series, None, Some(*t))?;
        }
        root.present()?;
    }
    Ok(files)
}

/// Table III plots: one page per controller, panels base height, lateral and forward position
/// (from the start), one curve per seed, the block window shaded. Returns the files written.
pub fn table3_plots(rows: &[&TrialRow], out: &Path) -> PlotResult<Vec<PathBuf>> {
    std::fs::create_dir_all(out)?;
    let mut files = Vec::new();
    for c in Controller::ALL {
        let mut trials: Vec<&&TrialRow> = rows.iter().filter(|r| r.spec.controller == c).collect();
        if trials.is_empty() {
            continue;
        }
        trials.sort_by_key(|r| r.spec.seed);
        let traces: Vec<(&&TrialRow, Vec<Sample>)> = trials.iter().filter_map(|r| trace_of(r).map(|t| (*r, t))).collect();
        let window = trials[0].spec.block_at_s.zip(trials[0].spec.block_ms).map(|(a, ms)| (a, a + ms * 1e-3));
        let path = out.join(format!("motor_block_{}.svg", c.name()));
        files.push(path.clone());
        let root = SVGBackend::new(&path, (1000, 720)).into_drawing_area();
        root.fill(&WHITE)?;
        let root = root.titled(&format!("{}: motor block (shaded), one curve per seed", c.paper_name()), ("sans-serif", 20))?;
        let panels: [(&str, &str, usize, bool); 3] =
            [("base height", "z [m]", 2, false), ("lateral position", "y [m]", 1, true), ("forward position", "x [m]", 0, true)];
        for (area, (title, label, axis, relative)) in root.split_evenly((3, 1)).iter().zip(panels) {
            let series: Vec<Series> = traces
                .iter()
                .enumerate()
                .map(|(i, (r, tr))| {
                    let base = if relative { tr[0].p[axis] } else { 0.0 };
                    Series {
                        label: format!("seed {}", r.spec.seed),
                        colour: PALETTE[i % PALETTE.len()],
                        points: tr.iter().map(|s| (s.t, s.p[axis] - base)).collect(),
                        fell_at: None,
                    }
                })
                .collect();
            panel(area, title, label, &series, window, None)?;
        }
        root.present()?;
    }
    Ok(files)
}

/// Leg names in SDK order (bit i of a contact mask).
const LEGS: [&str; 4] = ["FR", "FL", "RR", "RL"];

/// The gait's planned contact masks: (robot time, mask) per knot of the gait reference file,
/// robot time = reference time + [`crate::push_times::GAIT_CLOCK_OFFSET_S`].
pub fn reference_masks(reference_json: &str) -> Result<Vec<(f64, u8)>, String> {
    #[derive(serde::Deserialize)]
    struct Knot {
        t: f64,
        mask: u8,
    }
    #[derive(serde::Deserialize)]
    struct Reference {
        knots: Vec<Knot>,
    }
    let r: Reference = serde_json::from_str(reference_json).map_err(|e| format!("gait reference: {e}"))?;
    Ok(r.knots.iter().map(|k| (k.t + crate::push_times::GAIT_CLOCK_OFFSET_S, k.mask)).collect())
}

/// Gait (Hildebrand) diagrams, the paper's Figs. 11-12: per push speed one page, per push time one
/// panel with, for each leg, the gait reference's contact sequence and each controller's first
/// final plan after the push (`first_plan.csv`) over that plan's horizon; a bar is stance.
/// HiLQR MPC may change the sequence; the baselines plan the gait's fixed schedule. Returns the
/// files written (none without plans).
pub fn gait_plots(rows: &[&TrialRow], reference: &[(f64, u8)], out: &Path) -> PlotResult<Vec<PathBuf>> {
    std::fs::create_dir_all(out)?;
    let mut files = Vec::new();
    for (v, times) in pushes(rows) {
        // Per push time: the controllers' first plans.
        let panels: Vec<(f64, Vec<(Controller, Vec<(f64, u8)>)>)> = times
            .iter()
            .map(|&t| {
                let mut plans: Vec<(Controller, Vec<(f64, u8)>)> = rows
                    .iter()
                    .filter(|r| r.spec.push_mps == Some(v) && r.spec.push_at_s == Some(t))
                    .filter_map(|r| {
                        crate::trace::read_first_plan(&Path::new(&r.dir).join("first_plan.csv")).ok().filter(|p| !p.is_empty()).map(|p| (r.spec.controller, p))
                    })
                    .collect();
                plans.sort_by_key(|(c, _)| *c);
                (t, plans)
            })
            .filter(|(_, p)| !p.is_empty())
            .collect();
        if panels.is_empty() {
            continue;
        }
        let path = out.join(format!("gait_{}.svg", speed(v).replace('.', "p")));
        files.push(path.clone());
        let root = SVGBackend::new(&path, (1000, 260 * panels.len() as u32)).into_drawing_area();
        root.fill(&WHITE)?;
        let root =
            root.titled(&format!("Lateral push {} m/s: contact sequence of the first plan after the push (bar = stance)", speed(v)), ("sans-serif", 20))?;
        for (area, (t, plans)) in root.split_evenly((panels.len(), 1)).iter().zip(&panels) {
            gait_panel(area, *t, plans, reference)?;
        }
        root.present()?;
    }
    Ok(files)
}

fn gait_panel(
    area: &DrawingArea<SVGBackend, plotters::coord::Shift>,
    push_at: f64,
    plans: &[(Controller, Vec<(f64, u8)>)],
    reference: &[(f64, u8)],
) -> PlotResult<()> {
    let x0 = plans.iter().filter_map(|(_, p)| p.first().map(|k| k.0)).fold(f64::INFINITY, f64::min);
    let x1 = plans.iter().filter_map(|(_, p)| p.last().map(|k| k.0)).fold(f64::NEG_INFINITY, f64::max) + 0.01;
    // Rows, top to bottom: per leg the reference, then each controller's plan.
    let per_leg = 1 + plans.len();
    let n_rows = LEGS.len() * per_leg;
    let label = |row: usize| -> String {
        let (leg, i) = (row / per_leg, row % per_leg);
        if i == 0 {
            format!("{} gait", LEGS[leg])
        } else {
            format!("{} {}", LEGS[leg], plans[i - 1].0.paper_name())
        }
    };
    let mut chart = ChartBuilder::on(area)
        .caption(format!("push at {push_at} s"), ("sans-serif", 15))
        .margin(8)
        .x_label_area_size(30)
        .y_label_area_size(130)
        .build_cartesian_2d(x0..x1, -0.5..n_rows as f64 - 0.5)?;
    chart
        .configure_mesh()
        .x_desc("robot time [s]")
        .y_labels(n_rows)
        .y_label_formatter(&|y| {
            // Row centres are the integers, the top row highest.
            let row = n_rows as f64 - 1.0 - y;
            if (row - row.round()).abs() < 0.05 && row > -0.5 && (row.round() as usize) < n_rows {
                label(row.round() as usize)
            } else {
                String::new()
            }
        })
        .disable_y_mesh()
        .draw()?;
    let y_of = |row: usize| (n_rows - row - 1) as f64 - 0.5;
    let bars = |knots: &[(f64, u8)], leg: usize, row: usize, colour: RGBColor| -> Vec<Rectangle<(f64, f64)>> {
        knots
            .windows(2)
            .filter(|w| w[0].0 >= x0 - 1e-9 && w[0].0 < x1 && w[0].1 & (1 << leg) != 0)
            .map(|w| Rectangle::new([(w[0].0, y_of(row) + 0.15), (w[1].0, y_of(row) + 0.85)], colour.filled()))
            .collect()
    };
    for leg in 0..LEGS.len() {
        chart.draw_series(bars(reference, leg, leg * per_leg, RGBColor(90, 90, 90)))?;
        for (i, (c, plan)) in plans.iter().enumerate() {
            let mut knots = plan.clone();
            if let Some(&(t, m)) = plan.last() {
                knots.push((t + 0.01, m));
            }
            chart.draw_series(bars(&knots, leg, leg * per_leg + 1 + i, colour(*c)))?;
        }
    }
    Ok(())
}
