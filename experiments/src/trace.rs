//! The base trace of a trial for the plots: `record export run.mcap` (CSV per topic), from its
//! `ground_truth.csv` (the true state: `robot_time_s`, base position `px, py, pz`, and per leg
//! `<LEG>_contact`) every 10th sample, kept as `trace.csv` in the trial directory; and from its
//! `trajectory_knots.csv` the first final plan that starts at or after the push, kept as
//! `first_plan.csv` (knot time and planned contact mask: the paper's Figs. 11-12 compare its
//! contact sequence with the gait's). The full export is deleted (70 MB per 10 s trial), the
//! recording stays.

use std::path::Path;
use std::process::{Command, Stdio};

/// Ground-truth samples kept: one in this many (1 kHz → 100 Hz).
pub const DECIMATION: usize = 10;

/// One trace sample.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sample {
    /// Robot time, s.
    pub t: f64,
    /// Base position, world, m.
    pub p: [f64; 3],
    /// True contact mask, bit i = SDK leg i.
    pub mask: u8,
}

/// Picks the columns out of `ground_truth.csv`'s text.
pub fn parse_ground_truth(text: &str, every: usize) -> Result<Vec<Sample>, String> {
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().ok_or("ground_truth.csv is empty")?.split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name).ok_or_else(|| format!("ground_truth.csv has no column `{name}`"));
    let (t, x, y, z) = (col("robot_time_s")?, col("px")?, col("py")?, col("pz")?);
    let contact = [col("FR_contact")?, col("FL_contact")?, col("RR_contact")?, col("RL_contact")?];
    let mut out = Vec::new();
    for (k, line) in lines.enumerate() {
        if k % every.max(1) != 0 {
            continue;
        }
        let f: Vec<&str> = line.split(',').collect();
        let num = |i: usize| f.get(i).and_then(|s| s.parse::<f64>().ok()).ok_or_else(|| format!("ground_truth.csv row {}: column {i}", k + 2));
        let mut mask = 0u8;
        for (leg, &c) in contact.iter().enumerate() {
            if num(c)? > 0.5 {
                mask |= 1 << leg;
            }
        }
        out.push(Sample { t: num(t)?, p: [num(x)?, num(y)?, num(z)?], mask });
    }
    Ok(out)
}

/// Writes samples as `t,x,y,z,mask`.
pub fn to_csv(samples: &[Sample]) -> String {
    let mut s = String::from("t,x,y,z,mask\n");
    for p in samples {
        s += &format!("{},{},{},{},{}\n", p.t, p.p[0], p.p[1], p.p[2], p.mask);
    }
    s
}

/// Reads `trace.csv`.
pub fn read_trace(path: &Path) -> Result<Vec<Sample>, String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
    text.lines()
        .skip(1)
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            let n = |i: usize| f.get(i).and_then(|s| s.parse::<f64>().ok()).ok_or_else(|| format!("{}: bad row `{l}`", path.display()));
            Ok(Sample { t: n(0)?, p: [n(1)?, n(2)?, n(3)?], mask: n(4)? as u8 })
        })
        .collect()
}

/// The nominal (unpushed) lateral base position of the gait reference: (robot time, y − y₀) per
/// knot, robot time = reference time + [`crate::push_times::GAIT_CLOCK_OFFSET_S`].
pub fn nominal_lateral(reference_json: &str) -> Result<Vec<(f64, f64)>, String> {
    #[derive(serde::Deserialize)]
    struct Knot {
        t: f64,
        q: Vec<f64>,
    }
    #[derive(serde::Deserialize)]
    struct Reference {
        knots: Vec<Knot>,
    }
    let r: Reference = serde_json::from_str(reference_json).map_err(|e| format!("gait reference: {e}"))?;
    let y0 = r.knots.first().and_then(|k| k.q.get(1).copied()).ok_or("gait reference: no knots")?;
    Ok(r.knots.iter().filter_map(|k| k.q.get(1).map(|y| (k.t + crate::push_times::GAIT_CLOCK_OFFSET_S, y - y0))).collect())
}

/// The knots (robot time, planned contact mask) of the first final plan in `trajectory_knots.csv`'s
/// text that starts at or after `after_s`; empty if there is none.
pub fn first_plan_after(text: &str, after_s: f64) -> Result<Vec<(f64, u8)>, String> {
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().ok_or("trajectory_knots.csv is empty")?.split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name).ok_or_else(|| format!("trajectory_knots.csv has no column `{name}`"));
    let (id, fin, t0, t, mask) = (col("trajectory_id")?, col("final_plan")?, col("t0_robot_s")?, col("t_robot_s")?, col("contact_mask")?);
    let mut chosen: Option<&str> = None;
    let mut out = Vec::new();
    for (k, line) in lines.enumerate() {
        let f: Vec<&str> = line.split(',').collect();
        let get = |i: usize| f.get(i).copied().ok_or_else(|| format!("trajectory_knots.csv row {}: column {i}", k + 2));
        let num = |i: usize| get(i).and_then(|s| s.parse::<f64>().map_err(|e| format!("trajectory_knots.csv row {}: {e}", k + 2)));
        match chosen {
            None if get(fin)? == "1" && num(t0)? >= after_s - 1e-9 => chosen = Some(get(id)?),
            Some(c) if c != get(id)? => break,
            _ => {}
        }
        if chosen.is_some() {
            out.push((num(t)?, num(mask)? as u8));
        }
    }
    Ok(out)
}

/// Reads `first_plan.csv` (`t,mask`).
pub fn read_first_plan(path: &Path) -> Result<Vec<(f64, u8)>, String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
    text.lines()
        .skip(1)
        .map(|l| {
            let (t, m) = l.split_once(',').ok_or_else(|| format!("{}: bad row `{l}`", path.display()))?;
            Ok((t.parse().map_err(|e| format!("{}: {e}", path.display()))?, m.parse().map_err(|e| format!("{}: {e}", path.display()))?))
        })
        .collect()
}

/// Exports `dir/run.mcap` with `record export` and keeps `dir/trace.csv` and, with a push at
/// `push_at_s`, `dir/first_plan.csv`.
pub fn export_trace(bin_dir: &Path, dir: &Path, push_at_s: Option<f64>) -> Result<(), String> {
    let mcap = dir.join("run.mcap");
    if !mcap.is_file() {
        return Err(format!("{} does not exist", mcap.display()));
    }
    let csv_dir = dir.join("csv");
    let status = Command::new(bin_dir.join("record"))
        .arg("export")
        .arg(&mcap)
        .arg("--out")
        .arg(&csv_dir)
        .stdout(Stdio::null())
        .stderr(Stdio::inherit())
        .status()
        .map_err(|e| format!("cannot run record: {e}"))?;
    if !status.success() {
        return Err(format!("record export failed ({status})"));
    }
    let text = std::fs::read_to_string(csv_dir.join("ground_truth.csv")).map_err(|e| format!("ground_truth.csv: {e}"))?;
    let samples = parse_ground_truth(&text, DECIMATION)?;
    std::fs::write(dir.join("trace.csv"), to_csv(&samples)).map_err(|e| e.to_string())?;
    if let Some(at) = push_at_s {
        // Plans are optional (a run without a planner has none).
        if let Ok(text) = std::fs::read_to_string(csv_dir.join("trajectory_knots.csv")) {
            let plan = first_plan_after(&text, at)?;
            let rows: String = plan.iter().map(|(t, m)| format!("{t},{m}\n")).collect();
            std::fs::write(dir.join("first_plan.csv"), format!("t,mask\n{rows}")).map_err(|e| e.to_string())?;
        }
    }
    let _ = std::fs::remove_dir_all(&csv_dir);
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_first_final_plan_at_or_after_the_push_is_picked_whole() {
        let text = "trajectory_id,final_plan,t0_robot_s,knot,t_robot_s,contact_mask,px,py,pz\n\
                    4,1,0.6,0,0.6,9,0,0,0\n4,1,0.6,1,0.61,9,0,0,0\n\
                    5,0,0.61,0,0.61,1,0,0,0\n5,0,0.61,1,0.62,1,0,0,0\n\
                    6,1,0.61,0,0.61,8,0,0,0\n6,1,0.61,1,0.62,10,0,0,0\n\
                    7,1,0.62,0,0.62,15,0,0,0\n";
        // Plan 4 starts before the push, plan 5 is an intermediate iterate: plan 6.
        assert_eq!(first_plan_after(text, 0.601).unwrap(), [(0.61, 8), (0.62, 10)]);
        assert_eq!(first_plan_after(text, 0.6).unwrap(), [(0.6, 9), (0.61, 9)]);
        assert!(first_plan_after(text, 1.0).unwrap().is_empty());
        assert!(first_plan_after("trajectory_id,t0_robot_s\n", 0.0).unwrap_err().contains("final_plan"));
    }

    #[test]
    fn the_ground_truth_columns_are_found_by_name_and_round_trip() {
        let text = "stamp_s,seq,robot_time_s,px,py,pz,FR_contact,FR_probability,FL_contact,RR_contact,RL_contact\n\
                    0.1,0,0.001,0.0,0.01,0.28,1,1,1,0,1\n\
                    0.2,1,0.002,0.0,0.02,0.27,0,1,1,1,1\n\
                    0.3,2,0.003,0.1,0.03,0.26,0,1,0,0,0\n";
        let s = parse_ground_truth(text, 2).unwrap();
        assert_eq!(s, [Sample { t: 0.001, p: [0.0, 0.01, 0.28], mask: 0b1011 }, Sample { t: 0.003, p: [0.1, 0.03, 0.26], mask: 0 }]);
        let dir = std::env::temp_dir().join(format!("exp_trace_{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        std::fs::write(dir.join("trace.csv"), to_csv(&s)).unwrap();
        assert_eq!(read_trace(&dir.join("trace.csv")).unwrap(), s);
        std::fs::remove_dir_all(&dir).unwrap();
        assert!(parse_ground_truth("robot_time_s,px\n", 1).unwrap_err().contains("py"));
        let nominal = nominal_lateral(r#"{"knots": [{"t": 0.0, "q": [0.0, 0.5, 0.3]}, {"t": 0.01, "q": [0.0, 0.52, 0.3]}]}"#).unwrap();
        assert_eq!(nominal.len(), 2);
        assert!((nominal[1].0 - 0.011).abs() < 1e-12 && (nominal[1].1 - 0.02).abs() < 1e-12, "{nominal:?}");
    }
}
