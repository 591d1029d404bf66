//! Timings of the hot-path algorithms on the A1.
//!
//! `cargo run --release -p dynamics --example bench -- [--json] [--calls N] [--runs R] [--pinocchio] [--only NAME]`
//!
//! Each figure is the median over R runs (default 7) of the mean time of N calls (default 20 000)
//! cycling through 64 random states. `--pinocchio` also runs `scripts/pin_bench.py` (PyPI `pin`,
//! Python call overhead subtracted) interleaved with our runs and prints the ratios. Prints a
//! readable table; with `--json`, ONE JSON object on the last line.

use dynamics::*;
use nalgebra::DVector;
use std::hint::black_box;
use std::time::Instant;

struct Xorshift(u64);

impl Xorshift {
    fn next(&mut self) -> f64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
    fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.next()
    }
}

struct State {
    q: DVector<f64>,
    v: DVector<f64>,
    a: DVector<f64>,
    tau: DVector<f64>,
}

fn states(model: &Model, n: usize) -> Vec<State> {
    let mut r = Xorshift(0x9e3779b97f4a7c15);
    (0..n)
        .map(|_| {
            let mut q = neutral(model);
            for i in 0..3 {
                q[i] = r.range(-1.0, 1.0);
            }
            let quat = nalgebra::Vector4::from_fn(|_, _| r.range(-1.0, 1.0)).normalize();
            q.rows_mut(3, 4).copy_from(&quat);
            for j in 0..model.njoints() {
                q[7 + j] = r.range(model.lower_limit[j], model.upper_limit[j]);
            }
            let v = DVector::from_fn(model.nv, |_, _| r.range(-2.0, 2.0));
            let a = DVector::from_fn(model.nv, |_, _| r.range(-5.0, 5.0));
            let tau = DVector::from_fn(
                model.nv,
                |i, _| if i < 6 { 0.0 } else { r.range(-20.0, 20.0) },
            );
            State { q, v, a, tau }
        })
        .collect()
}

fn median(mut x: Vec<f64>) -> f64 {
    x.sort_by(|a, b| a.partial_cmp(b).unwrap());
    x[x.len() / 2]
}

/// Mean µs per call of `f` over `calls` calls.
fn run(calls: usize, st: &[State], mut f: impl FnMut(&State)) -> f64 {
    for s in st.iter().take(16) {
        f(s);
    }
    let t = Instant::now();
    for i in 0..calls {
        f(black_box(&st[i % st.len()]));
    }
    t.elapsed().as_secs_f64() * 1e6 / calls as f64
}

type Bench<'a> = (&'static str, Box<dyn FnMut(&State) + 'a>);

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let json = args.iter().any(|a| a == "--json");
    let with_pin = args.iter().any(|a| a == "--pinocchio");
    let arg = |name: &str, default: usize| {
        args.iter()
            .position(|a| a == name)
            .and_then(|i| args.get(i + 1))
            .and_then(|s| s.parse().ok())
            .unwrap_or(default)
    };
    let (calls, runs) = (arg("--calls", 20_000), arg("--runs", 7));
    let model = Model::a1().expect("A1 model");
    let st = states(&model, 64);
    let all4 = StanceSet::ALL4;
    let two = StanceSet::from_mask(0b1001);
    let mut d: Vec<Data> = (0..14).map(|_| Data::new(&model)).collect();
    let mut it = d.iter_mut();
    let m = &model;
    let mut benches: Vec<Bench> = vec![
        ("rnea_us", {
            let d = it.next().unwrap();
            Box::new(move |s: &State| {
                black_box(rnea(m, d, &s.q, &s.v, &s.a).unwrap());
            })
        }),
        ("crba_us", {
            let d = it.next().unwrap();
            Box::new(move |s: &State| {
                black_box(crba(m, d, &s.q).unwrap());
            })
        }),
        ("crba_cholesky_us", {
            let d = it.next().unwrap();
            Box::new(move |s: &State| {
                crba(m, d, &s.q).unwrap();
                cholesky(m, d).unwrap();
                black_box(&d.crba.ltdl);
            })
        }),
        ("aba_us", {
            let d = it.next().unwrap();
            Box::new(move |s: &State| {
                black_box(aba(m, d, &s.q, &s.v, &s.tau).unwrap());
            })
        }),
        ("fk_feet_us", {
            let d = it.next().unwrap();
            Box::new(move |s: &State| {
                black_box(foot_positions(m, d, &s.q).unwrap());
            })
        }),
        ("foot_kinematics_us", {
            let d = it.next().unwrap();
            Box::new(move |s: &State| {
                foot_kinematics(m, d, &s.q, &s.v).unwrap();
                black_box(&d.feet);
            })
        }),
        ("stance_dynamics_us", {
            let d = it.next().unwrap();
            Box::new(move |s: &State| {
                black_box(stance_dynamics(m, d, &s.q, &s.v, &s.tau, all4).unwrap().ddq);
            })
        }),
        ("stance_dynamics_2feet_us", {
            let d = it.next().unwrap();
            Box::new(move |s: &State| {
                black_box(stance_dynamics(m, d, &s.q, &s.v, &s.tau, two).unwrap().ddq);
            })
        }),
        ("impact_map_us", {
            let d = it.next().unwrap();
            Box::new(move |s: &State| {
                black_box(impact_map(m, d, &s.q, &s.v, all4).unwrap().v_plus);
            })
        }),
        ("rnea_derivatives_us", {
            let d = it.next().unwrap();
            Box::new(move |s: &State| {
                black_box(rnea_derivatives(m, d, &s.q, &s.v, &s.a).unwrap().dtau_dq);
            })
        }),
        ("aba_derivatives_us", {
            let d = it.next().unwrap();
            Box::new(move |s: &State| {
                black_box(aba_derivatives(m, d, &s.q, &s.v, &s.tau).unwrap().ddq_dq);
            })
        }),
        ("stance_dynamics_derivatives_us", {
            let d = it.next().unwrap();
            Box::new(move |s: &State| {
                black_box(stance_dynamics_derivatives(m, d, &s.q, &s.v, &s.tau, two).unwrap().ddq_dq);
            })
        }),
        ("saltation_touchdown_us", {
            let d = it.next().unwrap();
            // Touchdown of foot 1 (FL) from the trot pair {FR, RL}; the state's velocity is
            // flipped where needed so that the foot approaches the ground.
            Box::new(move |s: &State| {
                let pre = StanceSet::from_mask(0b1001);
                match hybrid::touchdown_saltation(m, d, &s.q, &s.v, &s.tau, pre, 1) {
                    Ok(x) => black_box(x[(0, 0)]),
                    Err(_) => {
                        let v = -&s.v; // allocation outside the library call; rare
                        black_box(hybrid::touchdown_saltation(m, d, &s.q, &v, &s.tau, pre, 1).unwrap()[(0, 0)])
                    }
                };
            })
        }),
        ("nle_us", {
            let d = it.next().unwrap();
            Box::new(move |s: &State| {
                black_box(nonlinear_effects(m, d, &s.q, &s.v).unwrap());
            })
        }),
    ];
    if let Some(only) = args
        .iter()
        .position(|a| a == "--only")
        .and_then(|i| args.get(i + 1))
    {
        benches.retain(|(n, _)| n.trim_end_matches("_us") == only.as_str());
    }
    let mut samples: Vec<Vec<f64>> = vec![Vec::new(); benches.len()];
    let mut pin_samples: Vec<serde_json::Value> = Vec::new();
    for r in 0..runs {
        for (i, (_, f)) in benches.iter_mut().enumerate() {
            samples[i].push(run(calls, &st, f));
        }
        if with_pin && r % 2 == 0 {
            let script = concat!(env!("CARGO_MANIFEST_DIR"), "/scripts/pin_bench.py");
            match std::process::Command::new("python3")
                .arg(script)
                .arg("5000")
                .output()
            {
                Ok(out) if out.status.success() => {
                    let text = String::from_utf8_lossy(&out.stdout);
                    if let Some(v) = text
                        .lines()
                        .last()
                        .and_then(|l| serde_json::from_str(l).ok())
                    {
                        pin_samples.push(v);
                    }
                }
                _ => eprintln!("pin_bench.py failed (pip install pin)"),
            }
        }
    }
    let medians: Vec<(&str, f64)> = benches
        .iter()
        .map(|(n, _)| *n)
        .zip(samples.into_iter().map(median))
        .collect();
    // RECORDED figures, not measured by this bench: Pinocchio 4.0.0 native (g++ -O3 -march=native)
    // on the A1 URDF of example-robot-data 5.0.0, 1000 random states, medians in a quiet phase, on a
    // 2-core x86-64 VM of the project's kind — from the project's reference notes
    // (shared/reference/dynamics.md, gathered before this crate was written, 2026-12-12 at the
    // latest; exact date not recorded). Ratios against them are across runs and machines of one
    // kind, ±20-30 %: only the "pin python" column (--pinocchio) is measured in this run.
    const NATIVE_PROVENANCE: &str = "Pinocchio 4.0.0 native figures are RECORDED constants (g++ -O3 -march=native, example-robot-data 5.0.0 A1, 2-core x86-64 VM of this kind, recorded by 2026-12-12; shared/reference/dynamics.md), not measured in this run";
    let native = [
        ("rnea_us", 1.97),
        ("crba_us", 0.94),
        ("aba_us", 4.09),
        ("fk_feet_us", 0.77),
        ("rnea_derivatives_us", 7.34),
        ("aba_derivatives_us", 10.90),
    ];
    println!(
        "dynamics bench: A1 nq {} nv {}, {} runs x {} calls, median of run means",
        model.nq, model.nv, runs, calls
    );
    println!("note: {NATIVE_PROVENANCE}; \"pin python\" is measured in this run when --pinocchio is given");
    println!(
        "{:<26}{:>10}{:>16}{:>16}",
        "algorithm", "us/call", "pin native*", "pin python"
    );
    let mut obj = serde_json::Map::new();
    for (name, t) in &medians {
        let nat = native.iter().find(|(n, _)| n == name).map(|(_, x)| *x);
        let py = if pin_samples.is_empty() {
            None
        } else {
            let xs: Vec<f64> = pin_samples
                .iter()
                .filter_map(|v| v.get(*name).and_then(|x| x.as_f64()))
                .collect();
            if xs.is_empty() {
                None
            } else {
                Some(median(xs))
            }
        };
        let fmt = |x: Option<f64>| x.map_or("-".to_string(), |x| format!("{x:.3} ({:.2}x)", t / x));
        println!("{:<26}{:>10.3}{:>16}{:>16}", name, t, fmt(nat), fmt(py));
        obj.insert(
            name.to_string(),
            serde_json::json!((t * 1000.0).round() / 1000.0),
        );
        if let Some(n) = nat {
            obj.insert(
                format!("{}_ratio_native", name.trim_end_matches("_us")),
                serde_json::json!(((t / n) * 1000.0).round() / 1000.0),
            );
        }
        if let Some(p) = py {
            obj.insert(
                format!("{}_pin_python_us", name.trim_end_matches("_us")),
                serde_json::json!((p * 1000.0).round() / 1000.0),
            );
            obj.insert(
                format!("{}_ratio_pin_python", name.trim_end_matches("_us")),
                serde_json::json!(((t / p) * 1000.0).round() / 1000.0),
            );
        }
    }
    obj.insert("native_figures".into(), serde_json::json!(NATIVE_PROVENANCE));
    obj.insert("calls".into(), serde_json::json!(calls));
    obj.insert("runs".into(), serde_json::json!(runs));
    if json {
        println!("{}", serde_json::Value::Object(obj));
    }
}
