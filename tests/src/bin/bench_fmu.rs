//! Times the packaged FMUs through their C ABI (figures, not assertions:
//! machines are shared and noisy).
//!
//! `bench-fmu dist` prints, as the median of 7 runs, the wall time per 1 ms
//! communication step of `fmi2DoStep` of the plant alone (straight run, steady
//! turn, start from rest), and of each FMU in the closed loop plant ->
//! controller -> plant of the paper's scenario (engineered controller).

use fmu_tests::PackagedFmu;
use std::path::Path;
use std::time::Instant;

const H: f64 = 1e-3;
const RUNS: usize = 7;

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

fn plant_alone(plant: &PackagedFmu) {
    let cases = [
        Case { name: "straight run, steady 8 m/s", omega_l: 16.0, omega_r: 16.0, warm_up: 10.0, steps: 10_000 },
        Case { name: "steady turn, 8 m/s on 10 m", omega_l: 16.88, omega_r: 15.12, warm_up: 10.0, steps: 10_000 },
        Case { name: "start from rest, first 1 s (turn)", omega_l: 16.88, omega_r: 15.12, warm_up: 0.0, steps: 1_000 },
    ];
    println!("plant fmi2DoStep at h = 1 ms, median of {RUNS} runs");
    for case in &cases {
        let mut per_step = Vec::new();
        for _ in 0..RUNS {
            let mut inst = plant.instance(&[], &[]);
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

fn closed_loop(plant: &PackagedFmu, controller: &PackagedFmu) {
    let state = ["x", "y", "theta", "v", "v_lat", "omega"];
    let commands = ["omega_l_cmd", "omega_r_cmd", "F_l_cmd", "F_r_cmd"];
    let plant_out: Vec<u32> = state.iter().map(|n| plant.vr(n)).collect();
    let ctl_in: Vec<u32> = state.iter().map(|n| controller.vr(n)).collect();
    let ctl_out: Vec<u32> = commands.iter().map(|n| controller.vr(n)).collect();
    let plant_in: Vec<u32> = commands.iter().map(|n| plant.vr(n)).collect();
    let (mut t_plant, mut t_ctl, mut t_total) = (Vec::new(), Vec::new(), Vec::new());
    let n = 10_000;
    for _ in 0..RUNS {
        let mut p = plant.instance(&[("x0", -1.0), ("y0", -2.0)], &[]);
        let mut c = controller.instance(&[], &[]);
        let (mut xs, mut us) = ([0.0; 6], [0.0; 4]);
        let (mut dp, mut dc) = (0.0, 0.0);
        let start = Instant::now();
        for _ in 0..n {
            p.get_many(&plant_out, &mut xs);
            c.set_many(&ctl_in, &xs);
            let s = Instant::now();
            c.get_many(&ctl_out, &mut us); // evaluates the law
            c.step(H);
            dc += s.elapsed().as_secs_f64();
            p.set_many(&plant_in, &us);
            let s = Instant::now();
            p.step(H);
            dp += s.elapsed().as_secs_f64();
        }
        t_total.push(start.elapsed().as_secs_f64() / n as f64);
        t_plant.push(dp / n as f64);
        t_ctl.push(dc / n as f64);
    }
    println!(
        "closed loop, paper's scenario (engineered controller, real plant), 10 s at h = 1 ms, median of {RUNS} runs"
    );
    println!("  {:<36} {:>8.0} ns/step", "plant fmi2DoStep", median(t_plant) * 1e9);
    println!("  {:<36} {:>8.0} ns/step", "controller fmi2GetReal + fmi2DoStep", median(t_ctl) * 1e9);
    println!("  {:<36} {:>8.0} ns/step", "whole loop (with get/set)", median(t_total) * 1e9);
}

fn main() {
    let dist = std::env::args().nth(1).unwrap_or_else(|| "dist".into());
    let load = |name: &str| {
        let path = Path::new(&dist).join(format!("{name}.fmu"));
        PackagedFmu::load(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
    };
    let plant = load("TrackedVehiclePlant");
    plant_alone(&plant);
    closed_loop(&plant, &load("TrackedVehicleController"));
}
