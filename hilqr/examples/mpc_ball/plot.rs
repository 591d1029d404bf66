//! A Fig. 8-like SVG: rows = without / with the hybrid cost update; columns = state space
//! (z, ż) and input over time; the target in black, the MPC closed loop in blue, unconverged
//! steps marked in green.

use hilqr::systems::ball_mpc::BallMpcRun;
use hilqr::SolveStatus;
use plotters::prelude::*;

const BLUE: RGBColor = RGBColor(31, 119, 180);
const GREEN: RGBColor = RGBColor(44, 160, 44);

fn range(points: impl Iterator<Item = f64> + Clone) -> (f64, f64) {
    let lo = points.clone().fold(f64::INFINITY, f64::min);
    let hi = points.fold(f64::NEG_INFINITY, f64::max);
    let pad = ((hi - lo) * 0.05).max(1e-3);
    (lo - pad, hi + pad)
}

/// Writes the 2×2 figure.
pub fn fig8(path: &std::path::Path, without: &BallMpcRun, with: &BallMpcRun) -> Result<(), Box<dyn std::error::Error>> {
    let root = SVGBackend::new(path, (1200, 900)).into_drawing_area();
    root.fill(&WHITE)?;
    let root = root.titled("HiLQR MPC, bouncing ball (Sec. VI-A, Fig. 8): top without, bottom with the hybrid cost update", ("sans-serif", 20))?;
    let areas = root.split_evenly((2, 2));
    for (row, (name, run)) in [("without update", without), ("with update", with)].into_iter().enumerate() {
        let target = &run.target;
        // State space.
        let (z0, z1) = range(run.xs.iter().chain(target.xs.iter()).map(|x| x[0]));
        let (v0, v1) = range(run.xs.iter().chain(target.xs.iter()).map(|x| x[1]));
        let mut c = ChartBuilder::on(&areas[2 * row])
            .caption(format!("{name}: state space"), ("sans-serif", 16))
            .margin(10)
            .x_label_area_size(35)
            .y_label_area_size(50)
            .build_cartesian_2d(z0..z1, v0..v1)?;
        c.configure_mesh().x_desc("z [m]").y_desc("ż [m/s]").draw()?;
        c.draw_series(LineSeries::new(target.xs.iter().map(|x| (x[0], x[1])), BLACK.stroke_width(2)))?.label("target").legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLACK));
        c.draw_series(LineSeries::new(run.xs.iter().map(|x| (x[0], x[1])), BLUE.stroke_width(2)))?.label("MPC").legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLUE));
        let last = run.xs[run.xs.len() - 1];
        c.draw_series(std::iter::once(Circle::new((last[0], last[1]), 5, BLUE.filled())))?;
        c.draw_series(run.solves.iter().enumerate().filter(|(_, s)| s.status != SolveStatus::Converged).map(|(i, _)| Circle::new((run.xs[i][0], run.xs[i][1]), 6, GREEN.filled())))?;
        c.configure_series_labels().background_style(WHITE.mix(0.8)).border_style(BLACK).draw()?;
        // Input over time.
        let (u0, u1) = range(run.us.iter().copied().chain(target.us.iter().map(|u| u[0])));
        let t_end = run.t[run.t.len() - 1];
        let mut c = ChartBuilder::on(&areas[2 * row + 1])
            .caption(format!("{name}: input"), ("sans-serif", 16))
            .margin(10)
            .x_label_area_size(35)
            .y_label_area_size(50)
            .build_cartesian_2d(0.0..t_end, u0..u1)?;
        c.configure_mesh().x_desc("t [s]").y_desc("u [N]").draw()?;
        c.draw_series(run.solves.iter().enumerate().filter(|(_, s)| s.status != SolveStatus::Converged).map(|(i, _)| {
            Rectangle::new([(run.t[i] - 0.001, u0), (run.t[i] + 0.001, u1)], GREEN.mix(0.4).filled())
        }))?;
        c.draw_series(LineSeries::new(target.us.iter().enumerate().map(|(i, u)| (i as f64 * target.dt, u[0])), BLACK.stroke_width(2)))?.label("target").legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLACK));
        c.draw_series(LineSeries::new(run.us.iter().enumerate().map(|(i, u)| (run.t[i], *u)), BLUE.stroke_width(2)))?.label("MPC").legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLUE));
        c.configure_series_labels().background_style(WHITE.mix(0.8)).border_style(BLACK).draw()?;
    }
    root.present()?;
    Ok(())
}
