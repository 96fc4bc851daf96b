//! Cost of one 1 ms communication step (`Plant::advance(1e-3)`) in three regimes.
//! Run with `cargo run -p vehicle --release --example step_timing`.

use std::time::Instant;

use vehicle::terramechanics::{slip_for_traction, sprocket_speed_for_slip};
use vehicle::{Drive, Plant, PlantParams, Pose, StepStats, Tolerances, Twist};

/// Sprocket speeds of the steady turn at body speed `v` (m/s) and yaw rate `omega` (rad/s).
fn turn_drive(p: &PlantParams, v: f64, omega: f64) -> Drive {
    let (m, g, l, b) = (p.vehicle.m, p.terrain.g, p.vehicle.l, p.vehicle.b);
    let (w, mu_t) = (p.weight(), p.terrain.mu_t);
    let u = v * omega.abs() * l / (2.0 * mu_t * g);
    let v_lat = -u * omega;
    let sum = p.terrain.mu_l * w - m * omega * v_lat;
    let diff = mu_t * w / l * (l * l / 4.0 - u * u) / (b / 2.0) * omega.signum();
    let (fm, k, r, e) = (p.max_traction(), p.terrain.k, p.vehicle.r, p.reg.v_eps);
    let sl = slip_for_traction((sum + diff) / 2.0, fm, l, k).slip;
    let sr = slip_for_traction((sum - diff) / 2.0, fm, l, k).slip;
    Drive::SprocketSpeeds {
        omega_l: sprocket_speed_for_slip(sl, v + b / 2.0 * omega, r, e),
        omega_r: sprocket_speed_for_slip(sr, v - b / 2.0 * omega, r, e),
    }
}

fn measure(name: &str, plant: &mut Plant, drive: Drive, n: usize) {
    let mut total = StepStats::default();
    let t0 = Instant::now();
    for _ in 0..n {
        let s = plant.advance(&drive, 1e-3).expect("advance");
        total.add(&s);
    }
    let dt = t0.elapsed();
    let per = n as f64;
    println!(
        "{name:<28} {:>8.0} ns/step   steps {:.3}  rejections {:.4}  newton failures {:.4}  newton its {:.2}  rhs {:.2}  jacobians {:.3}  (per 1 ms step)",
        dt.as_nanos() as f64 / per,
        total.steps as f64 / per,
        total.rejections as f64 / per,
        total.newton_failures as f64 / per,
        total.newton_iterations as f64 / per,
        total.rhs_evals as f64 / per,
        total.jacobian_evals as f64 / per,
    );
}

fn main() {
    let params = PlantParams::default();
    let tol = Tolerances::default();
    let straight = Drive::SprocketSpeeds { omega_l: 16.0, omega_r: 16.0 };
    let turn = turn_drive(&params, 8.0, 0.8);

    for _rep in 0..2 {
        let mut p = Plant::new(params, tol, Pose::default(), Twist::default());
        measure("straight from rest (0-1 s)", &mut p, straight, 1000);
        let mut p = Plant::new(params, tol, Pose::default(), Twist::default());
        measure("turn from rest (0-1 s)", &mut p, turn, 1000);

        let mut p = Plant::new(params, tol, Pose::default(), Twist::default());
        for _ in 0..5000 {
            p.advance(&straight, 1e-3).unwrap();
        }
        measure("steady straight 8 m/s", &mut p, straight, 20_000);

        let mut p = Plant::new(params, tol, Pose::default(), Twist::default());
        for _ in 0..15_000 {
            p.advance(&turn, 1e-3).unwrap();
        }
        let o = p.outputs(&turn);
        measure(
            &format!(
                "steady turn v={:.2} R={:.2}",
                o.planar.twist.v,
                o.planar.twist.v.hypot(o.planar.twist.v_lat) / o.planar.twist.omega
            ),
            &mut p,
            turn,
            20_000,
        );
        println!();
    }
}
