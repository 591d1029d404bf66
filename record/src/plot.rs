//! SVG plots of a recorded run: base position, orientation and velocity (estimate against ground
//! truth where both exist), joint torques, foot forces, the gait (Hildebrand) diagram of the contact masks, and
//! the planner's solve time and iterations per plan, and loop-jitter histograms.

use std::path::{Path, PathBuf};

use plotters::prelude::*;

use msgs::{EstimatedState, GroundTruth, LoopStats, LowCmd, LowState, Trajectory};

use crate::kind::TopicKind;
use crate::reader::Recording;

type PlotResult<T> = Result<T, Box<dyn std::error::Error>>;

const PALETTE: [RGBColor; 6] =
    [RGBColor(31, 119, 180), RGBColor(214, 39, 40), RGBColor(44, 160, 44), RGBColor(255, 127, 14), RGBColor(148, 103, 189), RGBColor(120, 120, 120)];

struct Curve {
    label: String,
    points: Vec<(f64, f64)>,
}

struct Panel {
    title: String,
    y_label: String,
    curves: Vec<Curve>,
}

fn bounds(p: &Panel) -> Option<(f64, f64, f64, f64)> {
    let mut b = (f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY);
    for &(x, y) in p.curves.iter().flat_map(|c| c.points.iter()) {
        if x.is_finite() && y.is_finite() {
            b = (b.0.min(x), b.1.max(x), b.2.min(y), b.3.max(y));
        }
    }
    if !b.0.is_finite() {
        return None;
    }
    let pad = ((b.3 - b.2) * 0.05).max(1e-4);
    Some((b.0, b.1.max(b.0 + 1e-6), b.2 - pad, b.3 + pad))
}

/// Most points drawn per curve: longer series are decimated (every n-th sample), which keeps a
/// 10 s run at 1 kHz readable and the SVG small.
const MAX_POINTS: usize = 2000;

fn decimated(points: &[(f64, f64)]) -> impl Iterator<Item = (f64, f64)> + '_ {
    let step = points.len().div_ceil(MAX_POINTS).max(1);
    points.iter().copied().step_by(step)
}

fn line_plot(path: &Path, title: &str, panels: &[Panel]) -> PlotResult<()> {
    let root = SVGBackend::new(path, (1000, 260 * panels.len() as u32)).into_drawing_area();
    root.fill(&WHITE)?;
    let root = root.titled(title, ("sans-serif", 20))?;
    for (area, p) in root.split_evenly((panels.len(), 1)).iter().zip(panels) {
        let Some((x0, x1, y0, y1)) = bounds(p) else {
            continue;
        };
        let mut chart = ChartBuilder::on(area)
            .caption(&p.title, ("sans-serif", 15))
            .margin(8)
            .x_label_area_size(30)
            .y_label_area_size(60)
            .build_cartesian_2d(x0..x1, y0..y1)?;
        chart.configure_mesh().x_desc("robot time [s]").y_desc(p.y_label.as_str()).draw()?;
        for (i, c) in p.curves.iter().enumerate() {
            let col = PALETTE[i % PALETTE.len()];
            chart
                .draw_series(LineSeries::new(decimated(&c.points), col.stroke_width(2)))?
                .label(c.label.clone())
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], col.stroke_width(2)));
        }
        chart.configure_series_labels().background_style(WHITE.mix(0.8)).border_style(BLACK).draw()?;
    }
    root.present()?;
    Ok(())
}

/// Roll, pitch, yaw (rad) of an (x, y, z, w) quaternion.
fn rpy(q: &[f64; 4]) -> [f64; 3] {
    let (yaw, pitch, roll) = msgs::conventions::quat_from_xyzw(q).to_euler(glam::EulerRot::ZYX);
    [roll, pitch, yaw]
}

fn states(rec: &Recording) -> (Vec<Box<EstimatedState>>, Vec<EstimatedState>) {
    let est = rec.decode::<EstimatedState>(TopicKind::EstimatedState);
    let gt = rec.decode::<GroundTruth>(TopicKind::GroundTruth).into_iter().map(|g| g.state).collect();
    (est, gt)
}

fn state_curves(est: &[Box<EstimatedState>], gt: &[EstimatedState], f: impl Fn(&EstimatedState) -> [f64; 3], names: [&str; 3]) -> Vec<Panel> {
    (0..3)
        .map(|i| {
            let mut curves = Vec::new();
            if !est.is_empty() {
                curves.push(Curve { label: "estimate".into(), points: est.iter().map(|s| (s.robot_time_ns as f64 * 1e-9, f(s)[i])).collect() });
            }
            if !gt.is_empty() {
                curves.push(Curve { label: "ground truth".into(), points: gt.iter().map(|s| (s.robot_time_ns as f64 * 1e-9, f(s)[i])).collect() });
            }
            Panel { title: names[i].to_string(), y_label: names[i].to_string(), curves }
        })
        .collect()
}

fn gait_diagram(path: &Path, est: &[Box<EstimatedState>], gt: &[EstimatedState]) -> PlotResult<()> {
    // Rows: the estimator's contact mask per leg, and ground truth beneath it when recorded.
    let mut rows: Vec<(String, Vec<(f64, bool)>)> = Vec::new();
    for leg in robot::Leg::ALL {
        let bit = leg.mask_bit();
        if !est.is_empty() {
            rows.push((format!("{} est.", leg.prefix()), est.iter().map(|s| (s.robot_time_ns as f64 * 1e-9, s.contact_mask & bit != 0)).collect()));
        }
        if !gt.is_empty() {
            rows.push((format!("{} true", leg.prefix()), gt.iter().map(|s| (s.robot_time_ns as f64 * 1e-9, s.contact_mask & bit != 0)).collect()));
        }
    }
    let (t0, t1) = rows.iter().flat_map(|(_, r)| r.iter().map(|p| p.0)).fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), t| (a.min(t), b.max(t)));
    if !t0.is_finite() {
        return Ok(());
    }
    let root = SVGBackend::new(path, (1000, 60 + 36 * rows.len() as u32)).into_drawing_area();
    root.fill(&WHITE)?;
    let n = rows.len() as f64;
    let mut chart = ChartBuilder::on(&root)
        .caption("contact (gait) diagram: filled = stance", ("sans-serif", 18))
        .margin(10)
        .x_label_area_size(30)
        .y_label_area_size(80)
        .build_cartesian_2d(t0..t1.max(t0 + 1e-6), 0.0..n)?;
    let labels: Vec<String> = rows.iter().map(|r| r.0.clone()).collect();
    chart
        .configure_mesh()
        .disable_y_mesh()
        .y_labels(4 * rows.len() + 1)
        .y_label_formatter(&|y| {
            // Label only the tick nearest each row's centre (row i spans n−i−1 .. n−i).
            let idx = n - y - 0.5;
            if (idx - idx.round()).abs() < 0.13 {
                labels.get(idx.round() as usize).cloned().unwrap_or_default()
            } else {
                String::new()
            }
        })
        .x_desc("robot time [s]")
        .draw()?;
    for (i, (_, samples)) in rows.iter().enumerate() {
        let y_top = n - i as f64 - 0.15;
        let y_bot = n - i as f64 - 0.85;
        let col = PALETTE[(i / 2) % PALETTE.len()];
        let mut start: Option<f64> = None;
        for w in samples.windows(2) {
            match (start, w[0].1) {
                (None, true) => start = Some(w[0].0),
                (Some(s), false) => {
                    chart.draw_series(std::iter::once(Rectangle::new([(s, y_bot), (w[0].0, y_top)], col.filled())))?;
                    start = None;
                }
                _ => {}
            }
        }
        if let (Some(s), Some(last)) = (start, samples.last()) {
            chart.draw_series(std::iter::once(Rectangle::new([(s, y_bot), (last.0, y_top)], col.filled())))?;
        }
    }
    root.present()?;
    Ok(())
}

fn jitter_histogram(path: &Path, stats: &[Box<LoopStats>]) -> PlotResult<()> {
    let mut names: Vec<String> = stats.iter().map(|s| s.process_name()).collect();
    names.sort();
    names.dedup();
    if names.is_empty() {
        return Ok(());
    }
    let root = SVGBackend::new(path, (1000, 240 * names.len() as u32)).into_drawing_area();
    root.fill(&WHITE)?;
    let root = root.titled("loop jitter: p99 of each LoopStats window", ("sans-serif", 20))?;
    for (area, name) in root.split_evenly((names.len(), 1)).iter().zip(&names) {
        let values: Vec<f64> = stats.iter().filter(|s| &s.process_name() == name).map(|s| s.jitter_p99_us).collect();
        let max = values.iter().cloned().fold(1.0, f64::max);
        let bins = 30usize;
        let w = max / bins as f64;
        let mut counts = vec![0u32; bins];
        for v in &values {
            counts[((v / w) as usize).min(bins - 1)] += 1;
        }
        let top = *counts.iter().max().unwrap_or(&1) as f64;
        let mut chart = ChartBuilder::on(area)
            .caption(format!("{name} ({} windows)", values.len()), ("sans-serif", 15))
            .margin(8)
            .x_label_area_size(30)
            .y_label_area_size(50)
            .build_cartesian_2d(0.0..max, 0.0..top * 1.1)?;
        chart.configure_mesh().x_desc("jitter p99 [µs]").y_desc("windows").draw()?;
        chart
            .draw_series(counts.iter().enumerate().map(|(i, &c)| Rectangle::new([(i as f64 * w, 0.0), ((i + 1) as f64 * w, c as f64)], PALETTE[0].filled())))?;
    }
    root.present()?;
    Ok(())
}

/// Write every plot the recording has data for into `dir`; returns the files written.
pub fn plot_recording(rec: &Recording, dir: &Path) -> PlotResult<Vec<PathBuf>> {
    std::fs::create_dir_all(dir)?;
    let mut written = Vec::new();
    let (est, gt) = states(rec);
    if !est.is_empty() || !gt.is_empty() {
        let p = dir.join("base_position.svg");
        line_plot(&p, "base position (world) [m]", &state_curves(&est, &gt, |s| s.base_position, ["x [m]", "y [m]", "z [m]"]))?;
        written.push(p);
        let p = dir.join("base_orientation.svg");
        line_plot(&p, "base orientation [rad]", &state_curves(&est, &gt, |s| rpy(&s.base_orientation_xyzw), ["roll [rad]", "pitch [rad]", "yaw [rad]"]))?;
        written.push(p);
        let p = dir.join("base_velocity.svg");
        line_plot(&p, "base linear velocity (world) [m/s]", &state_curves(&est, &gt, |s| s.base_linear_velocity_world, ["vx [m/s]", "vy [m/s]", "vz [m/s]"]))?;
        written.push(p);
        let p = dir.join("gait.svg");
        gait_diagram(&p, &est, &gt)?;
        written.push(p);
    }
    let low_states = rec.decode::<LowState>(TopicKind::LowState);
    let cmds = rec.decode::<LowCmd>(TopicKind::LowCmd);
    if !low_states.is_empty() || !cmds.is_empty() {
        let panels: Vec<Panel> = robot::Leg::ALL
            .iter()
            .map(|leg| {
                let mut curves = Vec::new();
                for j in robot::JointKind::ALL {
                    let i = robot::motor_index(*leg, j);
                    if !low_states.is_empty() {
                        curves.push(Curve {
                            label: format!("{} tau_est", j.name()),
                            points: low_states.iter().map(|s| (s.robot_time_ns as f64 * 1e-9, s.motors[i].tau_est)).collect(),
                        });
                    } else {
                        curves.push(Curve {
                            label: format!("{} tau cmd", j.name()),
                            points: cmds.iter().map(|c| (c.robot_time_ns as f64 * 1e-9, c.motors[i].tau)).collect(),
                        });
                    }
                }
                Panel { title: format!("{} leg", leg.prefix()), y_label: "torque [N·m]".into(), curves }
            })
            .collect();
        let p = dir.join("joint_torques.svg");
        line_plot(&p, "joint torques [N·m]", &panels)?;
        written.push(p);
    }
    if !low_states.is_empty() {
        // The foot sensors as the robot reports them (what the estimator's contact detection sees).
        let curves = robot::Leg::ALL
            .iter()
            .enumerate()
            .map(|(i, leg)| Curve { label: leg.prefix().into(), points: low_states.iter().map(|s| (s.robot_time_ns as f64 * 1e-9, s.foot_force[i])).collect() })
            .collect();
        let panels = [Panel { title: "foot force sensors".into(), y_label: "force [N]".into(), curves }];
        let p = dir.join("foot_forces.svg");
        line_plot(&p, "foot forces (LowState) [N]", &panels)?;
        written.push(p);
    }
    let plans = rec.decode::<Trajectory>(TopicKind::Trajectory);
    if !plans.is_empty() {
        // Per plan, at its start time: the wall time its solve had taken when it was published,
        // and the iteration it came from (final plans and intermediate iterates apart).
        let curve = |label: &str, final_plan: u8, y: &dyn Fn(&Trajectory) -> f64| Curve {
            label: label.into(),
            points: plans.iter().filter(|p| p.final_plan == final_plan).map(|p| (p.t0_robot_ns as f64 * 1e-9, y(p))).collect(),
        };
        let ms = |p: &Trajectory| p.solve_duration_ns as f64 * 1e-6;
        let it = |p: &Trajectory| p.planner_iteration as f64;
        let mut times = vec![curve("final plan", 1, &ms)];
        let mut iters = vec![curve("final plan", 1, &it)];
        if plans.iter().any(|p| p.final_plan == 0) {
            times.push(curve("intermediate iterate", 0, &ms));
            iters.push(curve("intermediate iterate", 0, &it));
        }
        let panels = [
            Panel { title: "solve time at publication".into(), y_label: "wall time [ms]".into(), curves: times },
            Panel { title: "iterations".into(), y_label: "iteration".into(), curves: iters },
        ];
        let p = dir.join("planner_solve_times.svg");
        line_plot(&p, "planner: solve time and iterations per plan (x: plan start, robot time [s])", &panels)?;
        written.push(p);
    }
    let stats = rec.decode::<LoopStats>(TopicKind::LoopStats);
    if !stats.is_empty() {
        let p = dir.join("loop_jitter.svg");
        jitter_histogram(&p, &stats)?;
        written.push(p);
    }
    Ok(written)
}
