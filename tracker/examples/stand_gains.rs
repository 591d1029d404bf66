//! Prints the stand reference's gain structure (board gains and the largest base feedback terms)
//! for a stand config file: a quick look before running a push scenario.
//!
//! `cargo run -p tracker --example stand_gains -- [config.toml]`

use tracker::split::{q_col, v_col};
use tracker::{StandConfig, StandPlanner};

fn main() {
    let cfg: StandConfig = match std::env::args().nth(1) {
        Some(p) => {
            #[derive(serde::Deserialize, Default)]
            #[serde(default, rename_all = "kebab-case")]
            struct File {
                stand: StandConfig,
            }
            let f: File = toml::from_str(&std::fs::read_to_string(p).expect("read")).expect("toml");
            f.stand
        }
        None => StandConfig::default(),
    };
    let sp = StandPlanner::new(&cfg).expect("stand");
    let r = sp.canonical();
    println!("u_stand = {:?}", r.u.map(|x| (x * 100.0).round() / 100.0));
    println!("grf = {:?}", r.grf.map(|f| f.map(|x| (x * 10.0).round() / 10.0)));
    for i in 0..12 {
        let row = &r.k[i * 36..(i + 1) * 36];
        let base_pos = row[0..3].iter().map(|x| x.abs()).fold(0.0, f64::max);
        let base_rot = row[3..6].iter().map(|x| x.abs()).fold(0.0, f64::max);
        let base_vel = row[18..21].iter().map(|x| x.abs()).fold(0.0, f64::max);
        let base_ang = row[21..24].iter().map(|x| x.abs()).fold(0.0, f64::max);
        println!(
            "{:<14} kp {:7.2} kd {:6.2} | max |K| base pos {:8.1} rot {:8.1} lin vel {:7.1} ang vel {:7.1}",
            robot::MOTOR_NAMES[i],
            -row[q_col(i)],
            -row[v_col(i)],
            base_pos,
            base_rot,
            base_vel,
            base_ang
        );
    }
}
