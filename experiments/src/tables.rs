//! The tables: trials classified and aggregated per cell, printed like the paper's Tables II and
//! III with the paper's numbers beside ours.
//!
//! - **Table II** cell (controller × push speed): success = not fallen (`fell`, `robot::fall`),
//!   success rate over the cell's trials, and the average over all its trials (fallen ones
//!   included, as the paper's 3.7 m for Instant QP implies) of the max lateral deviation.
//! - **Table III** classes, the and the paper's: **Success** = the body never touched the
//!   ground and it walks on; **Hit Ground** = the body touched the ground and it walks on;
//!   **Uncontrolled** = it does not walk on, or it toppled (|roll| or |pitch| over the fall limit,
//!   0.8 rad, at any time). A Success whose trunk went below the fall height (0.15 m) without a
//!   body contact is counted apart as *crouched* and printed beside the rates: until
//!   2026-12-25 such a trial was Uncontrolled, a rule of ours that neither the issue nor the
//!   paper has (every HiLQR MPC trial of the 2026-12-24 sweep was one). *Walks on* = upright at the scenario's end (the
//!   bridge's `success`) and the bridge's `mean_forward_speed_mps` (over the last half of the
//!   run, its default window: 5-10 s of a 10 s run, well after a block at 1 s) above half the
//!   gait's 0.2 m/s. The topple and upright checks are there because a simulator without trunk
//!   collision lets a robot that rolled over come back through the floor with its legs still
//!   trotting, at full forward speed. When the bridge does not report `body_hit_ground`, a trial
//!   that walked on without toppling is **unknown** (counted apart, never guessed): with `fell`
//!   alone a body contact cannot be told from a base below 0.15 m.

use serde::Serialize;

use crate::trial::{Controller, TrialResult, TrialRow};

/// The gait's forward speed, m/s (`baselines/config/walk.toml`).
pub const GAIT_SPEED_MPS: f64 = 0.2;

/// Walking on: forward speed over the judge's window above this, m/s.
pub const WALKS_ON_MPS: f64 = 0.5 * GAIT_SPEED_MPS;

/// The paper's Table II row: (1.0 m/s success, 1.5 m/s success, avg. max deviation at 1.5 m/s [m]).
pub fn paper_table2(c: Controller) -> (f64, f64, f64) {
    match c {
        Controller::Hilqr => (1.00, 0.88, 0.512),
        Controller::ConvexMpc => (0.88, 0.50, 1.032),
        Controller::InstantQp => (0.50, 0.25, 3.729),
    }
}

/// The paper's Table III row (Success, Hit Ground, Uncontrolled); it ran no Convex MPC.
pub fn paper_table3(c: Controller) -> Option<[f64; 3]> {
    match c {
        Controller::Hilqr => Some([1.0, 0.0, 0.0]),
        Controller::InstantQp => Some([0.0, 0.4, 0.6]),
        Controller::ConvexMpc => None,
    }
}

/// The paper's value of a Table II cell: (success rate, avg. max deviation if it gives one).
pub fn paper_table2_cell(c: Controller, push_mps: f64) -> Option<(f64, Option<f64>)> {
    let (s10, s15, dev15) = paper_table2(c);
    if (push_mps - 1.0).abs() < 1e-9 {
        Some((s10, None))
    } else if (push_mps - 1.5).abs() < 1e-9 {
        Some((s15, Some(dev15)))
    } else {
        None
    }
}

/// A Table III class.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum BlockClass {
    /// No body contact, no topple, walks on.
    Success,
    /// Body contact, walks on.
    HitGround,
    /// Did not walk on, or toppled.
    Uncontrolled,
    /// Walked on, but the bridge did not report body contact.
    Unknown,
}

impl BlockClass {
    /// The class of a finished motor-block trial (see the module docs).
    pub fn of(r: &TrialResult) -> Self {
        let walks_on = r.mean_forward_speed_mps > WALKS_ON_MPS && r.upright_at_end != Some(false);
        let toppled = r.max_tilt_rad.is_some_and(|t| t > robot::fall::FALL_TILT_RAD);
        if !walks_on || toppled {
            return BlockClass::Uncontrolled;
        }
        match r.body_hit_ground {
            None => BlockClass::Unknown,
            Some(true) => BlockClass::HitGround,
            Some(false) => BlockClass::Success,
        }
    }

    /// A Success whose trunk went below the fall height without a body contact (its `fell` is
    /// then the height rule alone: a topple is Uncontrolled, a contact Hit Ground).
    pub fn crouched(r: &TrialResult) -> bool {
        Self::of(r) == BlockClass::Success && r.fell
    }
}

/// One Table II cell.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Table2Cell {
    /// Controller.
    pub controller: Controller,
    /// Push speed, m/s.
    pub push_mps: f64,
    /// Trials the sweep defines for the cell.
    pub planned: usize,
    /// Trials finished.
    pub trials: usize,
    /// Trials without a fall.
    pub successes: usize,
    /// successes / trials (None: no trial).
    pub success_rate: Option<f64>,
    /// Mean over the trials of the max lateral deviation, m.
    pub avg_max_lateral_dev_m: Option<f64>,
    /// Mean contact changes after the push.
    pub avg_contact_changes: Option<f64>,
    /// The paper's success rate for the cell.
    pub paper_success_rate: Option<f64>,
    /// The paper's avg. max deviation (1.5 m/s only).
    pub paper_avg_max_lateral_dev_m: Option<f64>,
}

fn mean(xs: impl Iterator<Item = f64>) -> Option<f64> {
    let (s, n) = xs.fold((0.0, 0usize), |(s, n), x| (s + x, n + 1));
    (n > 0).then(|| s / n as f64)
}

/// Table II cells, rows in the order of `controllers` × `pushes`; `planned` = trials per cell.
pub fn table2_cells(rows: &[&TrialRow], controllers: &[Controller], pushes: &[f64], planned: usize) -> Vec<Table2Cell> {
    let mut cells = Vec::new();
    for &c in controllers {
        for &v in pushes {
            let r: Vec<&&TrialRow> = rows.iter().filter(|r| r.spec.controller == c && r.spec.push_mps == Some(v)).collect();
            let successes = r.iter().filter(|r| !r.result.fell).count();
            let paper = paper_table2_cell(c, v);
            cells.push(Table2Cell {
                controller: c,
                push_mps: v,
                planned,
                trials: r.len(),
                successes,
                success_rate: (!r.is_empty()).then(|| successes as f64 / r.len() as f64),
                avg_max_lateral_dev_m: mean(r.iter().map(|r| r.result.max_lateral_dev_m)),
                avg_contact_changes: mean(r.iter().map(|r| r.result.contact_changes_after_push as f64)),
                paper_success_rate: paper.map(|p| p.0),
                paper_avg_max_lateral_dev_m: paper.and_then(|p| p.1),
            });
        }
    }
    cells
}

/// One Table III row.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Table3Cell {
    /// Controller.
    pub controller: Controller,
    /// Trials the sweep defines.
    pub planned: usize,
    /// Trials finished.
    pub trials: usize,
    /// Counts: success, hit ground, uncontrolled, unknown.
    pub success: usize,
    /// See `success`.
    pub hit_ground: usize,
    /// See `success`.
    pub uncontrolled: usize,
    /// Walked on, body contact not reported.
    pub unknown: usize,
    /// Of the successes, those whose trunk went below the fall height ([`BlockClass::crouched`]).
    pub crouched: usize,
    /// The paper's rates (Success, Hit Ground, Uncontrolled).
    pub paper: Option<[f64; 3]>,
}

/// Table III rows in the order of `controllers`.
pub fn table3_cells(rows: &[&TrialRow], controllers: &[Controller], planned: usize) -> Vec<Table3Cell> {
    controllers
        .iter()
        .map(|&c| {
            let classes: Vec<BlockClass> = rows.iter().filter(|r| r.spec.controller == c).map(|r| BlockClass::of(&r.result)).collect();
            let n = |k: BlockClass| classes.iter().filter(|&&x| x == k).count();
            Table3Cell {
                controller: c,
                planned,
                trials: classes.len(),
                success: n(BlockClass::Success),
                hit_ground: n(BlockClass::HitGround),
                uncontrolled: n(BlockClass::Uncontrolled),
                unknown: n(BlockClass::Unknown),
                crouched: rows.iter().filter(|r| r.spec.controller == c && BlockClass::crouched(&r.result)).count(),
                paper: paper_table3(c),
            }
        })
        .collect()
}

/// A rate as the paper prints it: whole percent, halves rounded up (7/8 → 88 %, 1/8 → 13 %).
fn pct(x: Option<f64>) -> String {
    x.map(|v| format!("{}%", (100.0 * v).round())).unwrap_or_else(|| "—".into())
}

fn metres(x: Option<f64>) -> String {
    x.map(|v| format!("{v:.3} m")).unwrap_or_else(|| "—".into())
}

/// A speed as the paper writes it: 1.0, 1.5 (at least one decimal).
pub fn speed(v: f64) -> String {
    if v.fract() == 0.0 {
        format!("{v:.1}")
    } else {
        format!("{v}")
    }
}

fn status(trials: usize, planned: usize) -> String {
    match trials {
        0 => "not run".into(),
        n if n < planned => format!("{n}/{planned} trials"),
        1 => "1 trial".into(),
        n => format!("{n} trials"),
    }
}

/// Table II as Markdown: one row per controller, per push speed "ours (paper)" for the success
/// rate and the average max deviation.
pub fn format_table2(cells: &[Table2Cell]) -> String {
    let mut pushes: Vec<f64> = cells.iter().map(|c| c.push_mps).collect();
    pushes.dedup();
    pushes.sort_by(f64::total_cmp);
    pushes.dedup();
    let mut controllers: Vec<Controller> = cells.iter().map(|c| c.controller).collect();
    controllers.dedup();
    let mut s = String::from("| Controller |");
    for v in &pushes {
        s += &format!(" {0} m/s Succ. ours (paper) | {0} m/s Avg. max dev. ours (paper) |", speed(*v));
    }
    s += " trials |\n|---|";
    for _ in &pushes {
        s += "---|---|";
    }
    s += "---|\n";
    for c in controllers {
        s += &format!("| {} |", c.paper_name());
        let mut done = Vec::new();
        for v in &pushes {
            let Some(cell) = cells.iter().find(|x| x.controller == c && x.push_mps == *v) else {
                s += " — | — |";
                continue;
            };
            let paper = |x: Option<String>| x.map(|p| format!(" ({p})")).unwrap_or_default();
            s += &format!(
                " {}{} | {}{} |",
                pct(cell.success_rate),
                paper(cell.paper_success_rate.map(|p| pct(Some(p)))),
                metres(cell.avg_max_lateral_dev_m),
                paper(cell.paper_avg_max_lateral_dev_m.map(|p| metres(Some(p))))
            );
            done.push(status(cell.trials, cell.planned));
        }
        done.dedup();
        s += &format!(" {} |\n", done.join(", "));
    }
    s
}

/// Table III as Markdown: rates "ours (paper)" per class, counts, and the unknown column when
/// body contact was not reported.
pub fn format_table3(cells: &[Table3Cell]) -> String {
    let any_unknown = cells.iter().any(|c| c.unknown > 0);
    let mut s =
        String::from("| Controller | Success ours (paper) | Hit Ground ours (paper) | Uncontrolled ours (paper) | of the successes, trunk below 0.15 m |");
    if any_unknown {
        s += " walked on, body contact not reported |";
    }
    s += " trials |\n|---|---|---|---|---|";
    if any_unknown {
        s += "---|";
    }
    s += "---|\n";
    for c in cells {
        let rate = |k: usize| (c.trials > 0).then(|| k as f64 / c.trials as f64);
        let paper = |i: usize| c.paper.map(|p| format!(" ({})", pct(Some(p[i])))).unwrap_or_else(|| " (not in the paper)".into());
        s += &format!(
            "| {} | {}{} | {}{} | {}{} |",
            c.controller.paper_name(),
            pct(rate(c.success)),
            paper(0),
            pct(rate(c.hit_ground)),
            paper(1),
            pct(rate(c.uncontrolled)),
            paper(2)
        );
        s += &format!(" {} of {} |", c.crouched, c.success);
        if any_unknown {
            s += &format!(" {} |", pct(rate(c.unknown)));
        }
        s += &format!(" {} |\n", status(c.trials, c.planned));
    }
    if any_unknown {
        s += "\n`sim_bridge.body_hit_ground` was not in these runs' summaries: trials that walked on are \"body contact not reported\", not guessed as Success or Hit Ground.\n";
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::store::tests::row;
    use crate::trial::tests::push;
    use crate::trial::{Table, TrialSpec};

    #[test]
    fn motor_block_classes_follow_the_paper_and_never_guess_body_contact() {
        let base = row(&push(Controller::InstantQp, 0.0, 0.0), false, 0.05).result;
        let of =
            |fell: bool, hit: Option<bool>, fwd: f64| BlockClass::of(&TrialResult { fell, body_hit_ground: hit, mean_forward_speed_mps: fwd, ..base.clone() });
        assert_eq!(of(false, Some(false), 0.19), BlockClass::Success);
        assert_eq!(of(true, Some(true), 0.15), BlockClass::HitGround);
        assert_eq!(of(false, Some(true), 0.15), BlockClass::HitGround);
        assert_eq!(of(true, Some(true), 0.05), BlockClass::Uncontrolled, "did not walk on");
        assert_eq!(of(false, Some(false), 0.1), BlockClass::Uncontrolled, "half the gait speed is not above half");
        // Below the fall height without a body contact, walking on: the paper's Success, counted as crouched.
        assert_eq!(of(true, Some(false), 0.2), BlockClass::Success, "a crouch is no body contact");
        assert!(BlockClass::crouched(&TrialResult { fell: true, body_hit_ground: Some(false), mean_forward_speed_mps: 0.2, ..base.clone() }));
        assert!(!BlockClass::crouched(&TrialResult { fell: false, body_hit_ground: Some(false), mean_forward_speed_mps: 0.2, ..base.clone() }));
        assert!(!BlockClass::crouched(&TrialResult { fell: true, body_hit_ground: Some(true), mean_forward_speed_mps: 0.2, ..base.clone() }));
        assert_eq!(of(false, Some(false), f64::NAN), BlockClass::Uncontrolled);
        assert_eq!(of(false, None, 0.2), BlockClass::Unknown);
        assert_eq!(of(true, None, 0.2), BlockClass::Unknown);
        assert_eq!(of(true, None, 0.0), BlockClass::Uncontrolled, "not walking on is known without the flag");
        // Rolled over (and, without trunk collision, back through the floor), trotting on: not controlled.
        let rolled = TrialResult { fell: true, body_hit_ground: Some(true), mean_forward_speed_mps: 0.2, max_tilt_rad: Some(3.1), ..base.clone() };
        assert_eq!(BlockClass::of(&rolled), BlockClass::Uncontrolled);
        assert_eq!(BlockClass::of(&TrialResult { body_hit_ground: None, ..rolled.clone() }), BlockClass::Uncontrolled);
        // Lying at the end with the legs still paddling forward is no walking on either.
        let lying = TrialResult { upright_at_end: Some(false), max_tilt_rad: Some(0.5), ..rolled };
        assert_eq!(BlockClass::of(&lying), BlockClass::Uncontrolled);
        assert_eq!(BlockClass::of(&TrialResult { upright_at_end: Some(true), ..lying }), BlockClass::HitGround);
    }

    fn block(c: Controller, seed: u64) -> TrialSpec {
        TrialSpec { table: Table::Table3, push_mps: None, push_at_s: None, block_at_s: Some(1.0), block_ms: Some(150.0), seed, ..push(c, 0.0, 0.0) }
    }

    #[test]
    fn table2_cells_count_falls_and_average_every_trials_deviation() {
        let rows = [
            row(&push(Controller::ConvexMpc, 1.5, 0.601), false, 0.2),
            row(&push(Controller::ConvexMpc, 1.5, 0.801), true, 1.0),
            row(&push(Controller::ConvexMpc, 1.0, 0.601), false, 0.1),
            row(&push(Controller::InstantQp, 1.5, 0.601), true, 3.0),
        ];
        let refs: Vec<&TrialRow> = rows.iter().collect();
        let cells = table2_cells(&refs, &[Controller::ConvexMpc, Controller::InstantQp], &[1.0, 1.5], 8);
        let cmpc15 = &cells[1];
        assert_eq!((cmpc15.trials, cmpc15.successes, cmpc15.success_rate), (2, 1, Some(0.5)));
        assert!((cmpc15.avg_max_lateral_dev_m.unwrap() - 0.6).abs() < 1e-12, "fallen trials count in the average");
        assert_eq!((cmpc15.paper_success_rate, cmpc15.paper_avg_max_lateral_dev_m), (Some(0.5), Some(1.032)));
        assert_eq!((cells[0].paper_success_rate, cells[0].paper_avg_max_lateral_dev_m), (Some(0.88), None));
        assert_eq!((cells[2].trials, cells[2].success_rate), (0, None));
        let text = format_table2(&cells);
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines[0], "| Controller | 1.0 m/s Succ. ours (paper) | 1.0 m/s Avg. max dev. ours (paper) | 1.5 m/s Succ. ours (paper) | 1.5 m/s Avg. max dev. ours (paper) | trials |");
        assert_eq!(lines[2], "| Convex MPC | 100% (88%) | 0.100 m | 50% (50%) | 0.600 m (1.032 m) | 1/8 trials, 2/8 trials |");
        assert_eq!(lines[3], "| Instant QP | — (50%) | — | 0% (25%) | 3.000 m (3.729 m) | not run, 1/8 trials |");
        assert_eq!((pct(Some(7.0 / 8.0)), pct(Some(1.0 / 8.0)), pct(None)), ("88%".to_string(), "13%".to_string(), "—".to_string()));
    }

    #[test]
    fn table3_rows_give_rates_and_say_when_body_contact_is_unknown() {
        let mut rows: Vec<TrialRow> = (0..5).map(|s| row(&block(Controller::InstantQp, s), false, 0.05)).collect();
        rows[0].result.body_hit_ground = Some(true);
        rows[0].result.fell = true;
        rows[0].result.max_tilt_rad = Some(0.4);
        rows[1].result.mean_forward_speed_mps = 0.0;
        for r in &mut rows[2..] {
            r.result.body_hit_ground = Some(false);
        }
        // One success crouched below the fall height.
        rows[4].result.fell = true;
        let refs: Vec<&TrialRow> = rows.iter().collect();
        let cells = table3_cells(&refs, &[Controller::Hilqr, Controller::InstantQp], 5);
        let iqp = &cells[1];
        assert_eq!((iqp.trials, iqp.success, iqp.hit_ground, iqp.uncontrolled, iqp.unknown, iqp.crouched), (5, 3, 1, 1, 0, 1));
        let text = format_table3(&cells);
        assert!(text.contains("| HiLQR MPC | — (100%) | — (0%) | — (0%) | 0 of 0 | not run |"), "{text}");
        assert!(text.contains("| Instant QP | 60% (0%) | 20% (40%) | 20% (60%) | 1 of 3 | 5 trials |"), "{text}");
        assert!(!text.contains("not reported"), "{text}");
        // Without the bridge's flag: walked-on trials are unknown, and the table says so.
        for r in &mut rows {
            r.result.body_hit_ground = None;
        }
        let refs: Vec<&TrialRow> = rows.iter().collect();
        let cells = table3_cells(&refs, &[Controller::InstantQp], 5);
        assert_eq!((cells[0].success, cells[0].hit_ground, cells[0].uncontrolled, cells[0].unknown), (0, 0, 1, 4));
        let text = format_table3(&cells);
        assert!(
            text.contains("| Instant QP | 0% (0%) | 0% (40%) | 20% (60%) | 0 of 0 | 80% | 5 trials |") && text.contains("was not in these runs' summaries"),
            "{text}"
        );
    }
}
