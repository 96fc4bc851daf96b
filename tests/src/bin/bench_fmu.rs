//! Times the packaged FMUs through their C ABI (figures, not assertions:
//! machines are shared and noisy).
//!
//! `bench-fmu dist` prints, as the median of 7 runs, the wall time per 1 ms
//! communication step of `fmi2DoStep` of the plant alone (straight run, steady
//! turn, start from rest), and of each FMU in the closed loop plant ->
//! controller -> plant of the paper's scenario (engineered controller). For
//! the three-FMU loop plant -> estimator -> controller -> plant with noisy sensors, each FMU's
//! `fmi2DoStep` timed apart, and the estimator's again alone on the readings the loop gave it. For
//! the plant it also prints the work of its internal integrator per
//! communication step, read from its `diag_*` local variables: accepted and
//! rejected internal steps, Newton failures and iterations, Jacobian
//! evaluations and factorisations of the Newton matrix.

use fmu_tests::{Instance, PackagedFmu};
use std::path::Path;
use std::time::Instant;

const H: f64 = 1e-3;
const RUNS: usize = 7;

/// The plant's work counters (Integer local variables), in this order.
const DIAGNOSTICS: [&str; 6] = [
    "diag_steps",
    "diag_rejections",
    "diag_newton_failures",
    "diag_newton_iterations",
    "diag_jacobian_evals",
    "diag_factorisations",
];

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

/// The plant's work counters now.
fn work(plant: &Instance) -> [f64; 6] {
    DIAGNOSTICS.map(|name| f64::from(plant.get_integer(name)))
}

/// Work per communication step between two readings of [`work`], as a table cell.
fn per_step(before: &[f64; 6], after: &[f64; 6], steps: usize) -> String {
    let d: Vec<f64> = (0..6).map(|i| (after[i] - before[i]) / steps as f64).collect();
    format!(
        "steps {:.3}  rejected {:.4}  newton failures {:.4}  newton its {:.2}  jacobians {:.3}  LU {:.3}",
        d[0], d[1], d[2], d[3], d[4], d[5]
    )
}

/// Median ns per step of the plant alone in the steady cases.
fn plant_alone(plant: &PackagedFmu) -> f64 {
    let cases = [
        Case { name: "straight run, steady 8 m/s", omega_l: 16.0, omega_r: 16.0, warm_up: 10.0, steps: 10_000 },
        Case { name: "steady turn, 8 m/s on 10 m", omega_l: 16.88, omega_r: 15.12, warm_up: 10.0, steps: 10_000 },
        Case { name: "start from rest, first 1 s (turn)", omega_l: 16.88, omega_r: 15.12, warm_up: 0.0, steps: 1_000 },
    ];
    println!("plant fmi2DoStep at h = 1 ms, median of {RUNS} runs; integrator work per communication step");
    let mut steady = Vec::new();
    for case in &cases {
        let mut times = Vec::new();
        let mut counters = String::new();
        for _ in 0..RUNS {
            let mut inst = plant.instance(&[], &[]);
            inst.set("omega_l_cmd", case.omega_l);
            inst.set("omega_r_cmd", case.omega_r);
            for _ in 0..(case.warm_up / H).round() as usize {
                inst.step(H);
            }
            let before = work(&inst);
            let start = Instant::now();
            for _ in 0..case.steps {
                inst.step(H);
            }
            times.push(start.elapsed().as_secs_f64() / case.steps as f64);
            std::hint::black_box(inst.get("x"));
            counters = per_step(&before, &work(&inst), case.steps);
        }
        let t = median(times) * 1e9;
        if case.warm_up > 0.0 {
            steady.push(t);
        }
        println!("  {:<36} {:>8.0} ns/step   {counters}", case.name, t);
    }
    steady.into_iter().fold(0.0, f64::max)
}

/// Median ns per step of the plant's `fmi2DoStep` in the closed loop.
fn closed_loop(plant: &PackagedFmu, controller: &PackagedFmu) -> f64 {
    let state = ["x", "y", "theta", "v", "v_lat", "omega"];
    let commands = ["omega_l_cmd", "omega_r_cmd", "F_l_cmd", "F_r_cmd"];
    let plant_out: Vec<u32> = state.iter().map(|n| plant.vr(n)).collect();
    let ctl_in: Vec<u32> = state.iter().map(|n| controller.vr(n)).collect();
    let ctl_out: Vec<u32> = commands.iter().map(|n| controller.vr(n)).collect();
    let plant_in: Vec<u32> = commands.iter().map(|n| plant.vr(n)).collect();
    let (mut t_plant, mut t_ctl, mut t_total) = (Vec::new(), Vec::new(), Vec::new());
    let mut counters = String::new();
    let n = 10_000;
    for _ in 0..RUNS {
        let mut p = plant.instance(&[("x0", -1.0), ("y0", -2.0)], &[]);
        let mut c = controller.instance(&[], &[]);
        let (mut xs, mut us) = ([0.0; 6], [0.0; 4]);
        let (mut dp, mut dc) = (0.0, 0.0);
        let before = work(&p);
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
        counters = per_step(&before, &work(&p), n);
    }
    let t = median(t_plant) * 1e9;
    println!(
        "closed loop, paper's scenario (engineered controller, real plant), 10 s at h = 1 ms, median of {RUNS} runs"
    );
    println!("  {:<36} {:>8.0} ns/step   {counters}", "plant fmi2DoStep", t);
    println!("  {:<36} {:>8.0} ns/step", "controller fmi2GetReal + fmi2DoStep", median(t_ctl) * 1e9);
    println!("  {:<36} {:>8.0} ns/step", "whole loop (with get/set)", median(t_total) * 1e9);
    t
}

/// Median ns per step of each FMU's `fmi2DoStep` in the three-FMU loop with noisy sensors
/// (acc 0.02 m/s^2, GPS 0.02 m at 10 Hz, encoders 0.01 rad/s), the paper's scenario: plant,
/// estimator, controller.
fn three_unit_loop(plant: &PackagedFmu, estimator: &PackagedFmu, controller: &PackagedFmu) -> [f64; 3] {
    // the learnt ground too, where both ends have it (FMUs of version 0.6 on)
    let all = ["x", "y", "theta", "v", "v_lat", "omega", "mu_t_est"];
    let state: Vec<&str> = all.into_iter().filter(|n| estimator.has(n) && controller.has(n)).collect();
    let sensors = ["acc1_x", "acc1_y", "acc2_x", "acc2_y", "acc3_x", "acc3_y", "gps_x", "gps_y", "enc_l", "enc_r"];
    let commands = ["omega_l_cmd", "omega_r_cmd", "F_l_cmd", "F_r_cmd"];
    let vrs = |fmu: &PackagedFmu, names: &[&str]| -> Vec<u32> { names.iter().map(|n| fmu.vr(n)).collect() };
    let (plant_sensors, est_sensors) = (vrs(plant, &sensors), vrs(estimator, &sensors));
    let (est_state, ctl_state) = (vrs(estimator, &state), vrs(controller, &state));
    let (ctl_commands, plant_commands) = (vrs(controller, &commands), vrs(plant, &commands));
    let noise = [("acc_noise_std", 0.02), ("gps_noise_std", 0.02), ("gps_period", 0.1), ("enc_noise_std", 0.01)];
    let plant_parameters: Vec<(&str, f64)> = [("x0", -1.0), ("y0", -2.0)].into_iter().chain(noise).collect();
    let (mut t_plant, mut t_est, mut t_ctl) = (Vec::new(), Vec::new(), Vec::new());
    let n = 10_000;
    // the estimator's inputs of the first run, replayed below to the estimator alone
    let mut recorded = Vec::with_capacity(n);
    for run in 0..RUNS {
        let mut p = plant.instance(&plant_parameters, &[("seed", run as i32 + 1)]);
        let mut e = estimator.instance(&noise, &[]);
        let mut c = controller.instance(&[], &[]);
        let (mut readings, mut estimate, mut us) = ([0.0; 10], vec![0.0; state.len()], [0.0; 4]);
        let (mut dp, mut de, mut dc) = (0.0, 0.0, 0.0);
        for _ in 0..n {
            p.get_many(&plant_sensors, &mut readings);
            let fixes = p.get_integer("gps_fix_count");
            if run == 0 {
                recorded.push((readings, fixes));
            }
            e.set_many(&est_sensors, &readings);
            e.set_integer("gps_fix_count", fixes);
            e.get_many(&est_state, &mut estimate);
            c.set_many(&ctl_state, &estimate);
            c.get_many(&ctl_commands, &mut us);
            p.set_many(&plant_commands, &us);
            let s = Instant::now();
            e.step(H);
            de += s.elapsed().as_secs_f64();
            let s = Instant::now();
            c.step(H);
            dc += s.elapsed().as_secs_f64();
            let s = Instant::now();
            p.step(H);
            dp += s.elapsed().as_secs_f64();
        }
        t_plant.push(dp / n as f64);
        t_est.push(de / n as f64);
        t_ctl.push(dc / n as f64);
    }
    let t = [median(t_plant) * 1e9, median(t_est) * 1e9, median(t_ctl) * 1e9];
    println!("three-FMU loop with noisy sensors, paper's scenario, 10 s at h = 1 ms, median of {RUNS} runs");
    for (name, ns) in ["plant", "estimator", "controller"].iter().zip(t) {
        println!("  {:<36} {:>8.0} ns/step", format!("{name} fmi2DoStep"), ns);
    }
    // The same steps of the estimator without the other two units between them: what the filter
    // and the FMI layer cost, apart from what the loop's other code does to the caches.
    let mut alone = Vec::new();
    for _ in 0..RUNS {
        let mut e = estimator.instance(&noise, &[]);
        let mut de = 0.0;
        for (readings, fixes) in &recorded {
            e.set_many(&est_sensors, readings);
            e.set_integer("gps_fix_count", *fixes);
            let s = Instant::now();
            e.step(H);
            de += s.elapsed().as_secs_f64();
        }
        alone.push(de / recorded.len() as f64);
    }
    println!("  {:<36} {:>8.0} ns/step", "estimator alone, the loop's readings", median(alone) * 1e9);
    t
}

fn main() {
    let dist = std::env::args().nth(1).unwrap_or_else(|| "dist".into());
    let load = |name: &str| {
        let path = Path::new(&dist).join(format!("{name}.fmu"));
        PackagedFmu::load(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
    };
    let plant = load("TrackedVehiclePlant");
    let steady = plant_alone(&plant);
    let controller = load("TrackedVehicleController");
    let closed = closed_loop(&plant, &controller);
    let [_, estimator, _] = three_unit_loop(&plant, &load("TrackedVehicleEstimator"), &controller);
    println!(
        "summary: plant fmi2DoStep median, steady run (slower case) {steady:.0} ns/step, closed loop {closed:.0} ns/step; \
         estimator fmi2DoStep in the three-FMU loop {estimator:.0} ns/step"
    );
}
