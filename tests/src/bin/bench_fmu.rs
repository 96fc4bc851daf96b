//! Times `fmi2DoStep` of the packaged plant through its C ABI.
//!
//! `bench-fmu dist/TrackedVehiclePlant.fmu` prints, for each case, the median
//! over several runs of the wall time per 1 ms communication step. Figures,
//! not assertions: machines are shared and noisy.

use fmu_tests::PackagedFmu;
use std::time::Instant;

const H: f64 = 1e-3;

struct Case {
    name: &'static str,
    omega_l: f64,
    omega_r: f64,
    /// Time run before timing starts (to reach the steady state), s.
    warm_up: f64,
    /// Steps timed per run.
    steps: usize,
}

fn median(mut xs: Vec<f64>) -> f64 {
    xs.sort_by(f64::total_cmp);
    xs[xs.len() / 2]
}

fn main() {
    let path = std::env::args().nth(1).unwrap_or_else(|| "dist/TrackedVehiclePlant.fmu".into());
    let fmu = PackagedFmu::load(path.as_ref()).unwrap_or_else(|e| panic!("{path}: {e}"));
    let cases = [
        Case { name: "straight run, steady 8 m/s", omega_l: 16.0, omega_r: 16.0, warm_up: 10.0, steps: 10_000 },
        Case { name: "steady turn, 8 m/s on 10 m", omega_l: 16.88, omega_r: 15.12, warm_up: 10.0, steps: 10_000 },
        Case { name: "start from rest, first 1 s (turn)", omega_l: 16.88, omega_r: 15.12, warm_up: 0.0, steps: 1_000 },
    ];
    println!("plant fmi2DoStep at h = 1 ms, median of 7 runs");
    for case in &cases {
        let mut per_step = Vec::new();
        for _ in 0..7 {
            let mut inst = fmu.instance(&[], &[]);
            inst.set("omega_l_cmd", case.omega_l);
            inst.set("omega_r_cmd", case.omega_r);
            for _ in 0..(case.warm_up / H).round() as usize {
                inst.step(H);
            }
            let start = Instant::now();
            for _ in 0..case.steps {
                inst.step(H);
            }
            per_step.push(start.elapsed().as_secs_f64() / case.steps as f64);
            std::hint::black_box(inst.get("x"));
        }
        println!("  {:<36} {:>8.0} ns/step", case.name, median(per_step) * 1e9);
    }
}
