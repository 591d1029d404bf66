//! The per-trial scenario file: the walk's scenario (`sim_bridge/scenarios/walk_10s.toml`) with
//! the trial's perturbation and plant written into it, in the format of `sim::scenario`.
//!
//! Everything a trial varies lives in this one file, which the trial directory keeps
//! (`scenario.toml`), so a trial can be rerun by hand with `launch --scenario` and the same stack.

use serde::{Deserialize, Serialize};

/// The simulator's default Coulomb friction (`sim::SimParams::default().contact.friction`;
/// a test checks it against the simulator). Used when `[randomize]` must pin μ.
pub const DEFAULT_FRICTION: f64 = 0.8;

/// What a trial changes in the base scenario.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct ScenarioChanges {
    /// One lateral push (world +y, to the robot's left as in the paper): (speed m/s, robot time s).
    /// Replaces the base scenario's pushes.
    pub push: Option<(f64, f64)>,
    /// One motor block: (robot time s, length s). Replaces the base scenario's blocks.
    pub motor_block: Option<(f64, f64)>,
    /// Ground friction μ (`[plant.contact] friction`).
    pub friction: Option<f64>,
    /// Body mass/inertia randomisation ±S (`[randomize] mass-scale`).
    pub mass_scale: Option<f64>,
    /// Input delay, s (`input-delay-s`).
    pub input_delay_s: Option<f64>,
    /// Noise and randomisation seed.
    pub seed: Option<u64>,
    /// Initial joint angles, SDK order (`[initial] joints`).
    pub initial_joints: Option<[f64; robot::NUM_MOTORS]>,
    /// Scenario length, s (`duration-s`).
    pub duration_s: Option<f64>,
}

fn table<'a>(doc: &'a mut toml::Table, key: &str) -> Result<&'a mut toml::Table, String> {
    doc.entry(key.to_string())
        .or_insert_with(|| toml::Value::Table(toml::Table::new()))
        .as_table_mut()
        .ok_or_else(|| format!("scenario: `{key}` is not a table"))
}

fn floats(v: &[f64]) -> toml::Value {
    toml::Value::Array(v.iter().map(|&x| toml::Value::Float(x)).collect())
}

/// The base scenario's text with `changes` applied.
pub fn write_scenario(base: &str, changes: &ScenarioChanges) -> Result<String, String> {
    let mut doc: toml::Table = toml::from_str(base).map_err(|e| format!("base scenario: {e}"))?;
    let mut what = Vec::new();
    if let Some(d) = changes.duration_s {
        doc.insert("duration-s".into(), toml::Value::Float(d));
    }
    let duration = doc.get("duration-s").and_then(|v| v.as_float().or(v.as_integer().map(|i| i as f64)));
    if let Some(seed) = changes.seed {
        doc.insert("seed".into(), toml::Value::Integer(seed as i64));
        what.push(format!("seed {seed}"));
    }
    if let Some(d) = changes.input_delay_s {
        doc.insert("input-delay-s".into(), toml::Value::Float(d));
        what.push(format!("delay {} ms", d * 1e3));
    }
    if let Some((speed, at)) = changes.push {
        if duration.is_some_and(|d| at >= d) {
            return Err(format!("push at {at} s is after the scenario's end ({} s)", duration.unwrap_or_default()));
        }
        let mut p = toml::Table::new();
        p.insert("time-s".into(), toml::Value::Float(at));
        p.insert("speed-mps".into(), toml::Value::Float(speed));
        p.insert("direction".into(), floats(&[0.0, 1.0, 0.0]));
        doc.insert("push".into(), toml::Value::Array(vec![toml::Value::Table(p)]));
        what.push(format!("lateral push {speed} m/s at {at} s"));
    }
    if let Some((at, len)) = changes.motor_block {
        if duration.is_some_and(|d| at >= d) {
            return Err(format!("motor block at {at} s is after the scenario's end ({} s)", duration.unwrap_or_default()));
        }
        let mut b = toml::Table::new();
        b.insert("time-s".into(), toml::Value::Float(at));
        b.insert("duration-s".into(), toml::Value::Float(len));
        doc.insert("motor-block".into(), toml::Value::Array(vec![toml::Value::Table(b)]));
        what.push(format!("motor block {} ms at {at} s", len * 1e3));
    }
    if let Some(mu) = changes.friction {
        let contact = table(table(&mut doc, "plant")?, "contact")?;
        contact.insert("friction".into(), toml::Value::Float(mu));
        what.push(format!("μ {mu}"));
    }
    if let Some(s) = changes.mass_scale {
        // `[randomize]` also draws μ ~ U[0.5, 1.0] unless told otherwise: pin it to the plant's.
        let mu = doc.get("plant").and_then(|p| p.get("contact")).and_then(|c| c.get("friction")).and_then(|f| f.as_float()).unwrap_or(DEFAULT_FRICTION);
        let r = table(&mut doc, "randomize")?;
        r.insert("mass-scale".into(), toml::Value::Float(s));
        r.insert("friction".into(), floats(&[mu, mu]));
        what.push(format!("mass ±{s}"));
    }
    if let Some(q) = changes.initial_joints {
        table(&mut doc, "initial")?.insert("joints".into(), floats(&q));
        what.push("perturbed initial joints".into());
    }
    let name = doc.get("name").and_then(|v| v.as_str()).unwrap_or("scenario").to_string();
    if !what.is_empty() {
        doc.insert("name".into(), toml::Value::String(format!("{name} [experiments: {}]", what.join(", "))));
    }
    toml::to_string(&doc).map_err(|e| e.to_string())
}

/// SplitMix64: a tiny, fixed generator, so that a seed gives the same perturbation on every
/// machine and in every version of this crate (no dependence on a random-number crate's streams).
fn splitmix64(state: &mut u64) -> u64 {
    *state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
    let mut z = *state;
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// The stand pose with every joint moved by U[−amplitude, amplitude] rad, drawn from `seed`.
pub fn perturbed_stand(seed: u64, amplitude_rad: f64) -> [f64; robot::NUM_MOTORS] {
    let mut state = seed ^ 0x6A09_E667_F3BC_C909;
    let mut q = robot::STAND_POSE;
    for x in &mut q {
        let u = (splitmix64(&mut state) >> 11) as f64 / (1u64 << 53) as f64;
        *x += amplitude_rad * (2.0 * u - 1.0);
    }
    q
}

#[cfg(test)]
mod tests {
    use super::*;

    fn walk() -> String {
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../sim_bridge/scenarios/walk_10s.toml")).unwrap()
    }

    #[test]
    fn every_change_lands_where_the_simulator_reads_it() {
        let q = perturbed_stand(7, 0.02);
        let changes = ScenarioChanges {
            push: Some((1.5, 0.801)),
            motor_block: Some((1.0, 0.15)),
            friction: Some(0.6),
            mass_scale: Some(0.1),
            input_delay_s: Some(0.01),
            seed: Some(7),
            initial_joints: Some(q),
            duration_s: Some(3.0),
        };
        let text = write_scenario(&walk(), &changes).unwrap();
        // The simulator's own parser and range checks accept it and see every value.
        let s = sim::Scenario::from_toml(&text).unwrap_or_else(|e| panic!("{e}\n{text}"));
        assert_eq!((s.seed, s.duration_s, s.input_delay_s), (7, Some(3.0), 0.01));
        assert_eq!((s.push.len(), s.push[0].time_s, s.push[0].delta_v()), (1, 0.801, [0.0, 1.5, 0.0]));
        assert_eq!((s.motor_block.len(), s.motor_block[0].time_s, s.motor_block[0].duration_s), (1, 1.0, 0.15));
        assert_eq!(s.plant.contact.friction, 0.6);
        let r = s.randomize.unwrap();
        assert_eq!((r.mass_scale, r.friction), (0.1, [0.6, 0.6]), "mass randomisation must not also randomise μ");
        assert_eq!(s.initial.joints, q);
        assert!(s.noise.enabled, "the walk's sensor noise is kept");
        assert_eq!(s.delay_steps(), 10);
    }

    #[test]
    fn mass_randomisation_alone_pins_the_simulators_default_friction() {
        assert_eq!(DEFAULT_FRICTION, sim::SimParams::default().contact.friction);
        let text = write_scenario(&walk(), &ScenarioChanges { mass_scale: Some(0.2), ..Default::default() }).unwrap();
        let s = sim::Scenario::from_toml(&text).unwrap();
        assert_eq!(s.randomize.unwrap().friction, [DEFAULT_FRICTION; 2]);
        // No change: the same scenario, name and all.
        assert_eq!(
            sim::Scenario::from_toml(&write_scenario(&walk(), &ScenarioChanges::default()).unwrap()).unwrap(),
            sim::Scenario::from_toml(&walk()).unwrap()
        );
    }

    #[test]
    fn perturbations_are_small_seeded_and_distinct() {
        let a = perturbed_stand(4, 0.02);
        assert_eq!(a, perturbed_stand(4, 0.02), "same seed, same pose");
        assert_ne!(a, perturbed_stand(5, 0.02));
        let d: Vec<f64> = a.iter().zip(robot::STAND_POSE).map(|(x, s)| x - s).collect();
        assert!(d.iter().all(|x| x.abs() <= 0.02) && d.iter().any(|x| x.abs() > 0.005), "{d:?}");
        assert_eq!(perturbed_stand(4, 0.0), robot::STAND_POSE);
    }

    #[test]
    fn events_after_the_end_are_refused() {
        let e = write_scenario(&walk(), &ScenarioChanges { push: Some((1.0, 3.2)), duration_s: Some(3.0), ..Default::default() }).unwrap_err();
        assert!(e.contains("after the scenario's end"), "{e}");
        assert!(write_scenario(&walk(), &ScenarioChanges { motor_block: Some((11.0, 0.15)), ..Default::default() }).is_err());
    }
}
