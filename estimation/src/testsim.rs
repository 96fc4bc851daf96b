//! Test-only synthetic truth: a smooth planar manoeuvre like the paper's scenario (section 4) and
//! the plant's sensor models, exact or with seeded white noise.

use crate::filter::{GpsFix, Readings, SensorGeometry};
use nalgebra::Vector2;
use vehicle::{rotate, PlanarState, Pose, Twist};

/// Truth at one instant.
#[derive(Clone, Copy, Debug)]
pub struct Truth {
    pub t: f64,
    pub planar: PlanarState,
    pub theta_ddot: f64,
    pub a_c: [f64; 2],
}

/// A twist profile: (v, v', omega, omega', theta) as functions of t; v_lat = -k v omega.
pub trait Profile {
    fn v(&self, t: f64) -> (f64, f64);
    fn omega(&self, t: f64) -> (f64, f64);
    fn theta(&self, t: f64) -> f64;
    fn k_lat(&self) -> f64;
}

/// The paper-like manoeuvre: from rest to 8 m/s, yaw rate through zero onto a 10 m circle
/// (omega -> -0.8 rad/s), CG sliding outward up to 1.6 m/s.
pub struct Paper;

impl Profile for Paper {
    fn v(&self, t: f64) -> (f64, f64) {
        let th = (t / 1.5).tanh();
        (8.0 * th * th, 8.0 * 2.0 * th * (1.0 - th * th) / 1.5)
    }
    fn omega(&self, t: f64) -> (f64, f64) {
        let th = (t / 1.2).tanh();
        let e = (-0.5 * t).exp();
        (
            -0.8 * th * th + 0.6 * (2.0 * t).sin() * e,
            -0.8 * 2.0 * th * (1.0 - th * th) / 1.2 + 0.6 * e * (2.0 * (2.0 * t).cos() - 0.5 * (2.0 * t).sin()),
        )
    }
    fn theta(&self, t: f64) -> f64 {
        let (a, b) = (-0.5f64, 2.0f64);
        let int_es = ((a * t).exp() * (a * (b * t).sin() - b * (b * t).cos()) + b) / (a * a + b * b);
        -0.8 * (t - 1.2 * (t / 1.2).tanh()) + 0.6 * int_es
    }
    fn k_lat(&self) -> f64 {
        0.25
    }
}

/// A slalom: yaw rate 0.6 sin(1.3 t) (several sign changes) at speed rising to 5 m/s.
pub struct Slalom;

impl Profile for Slalom {
    fn v(&self, t: f64) -> (f64, f64) {
        let th = (t / 1.0).tanh();
        (5.0 * th * th, 5.0 * 2.0 * th * (1.0 - th * th))
    }
    fn omega(&self, t: f64) -> (f64, f64) {
        (0.6 * (1.3 * t).sin(), 0.6 * 1.3 * (1.3 * t).cos())
    }
    fn theta(&self, t: f64) -> f64 {
        0.6 * (1.0 - (1.3 * t).cos()) / 1.3
    }
    fn k_lat(&self) -> f64 {
        0.2
    }
}

fn twist<P: Profile>(p: &P, t: f64) -> (f64, f64, f64, f64, f64, f64) {
    let (v, dv) = p.v(t);
    let (w, dw) = p.omega(t);
    let k = p.k_lat();
    let vl = -k * v * w;
    let dvl = -k * (dv * w + v * dw);
    (v, dv, vl, dvl, w, dw)
}

/// Truth sampled every `h` for `n + 1` points from rest at the origin heading +x
/// (position by 3-point Gauss-Legendre quadrature per interval, heading analytic).
pub fn trajectory<P: Profile>(p: &P, h: f64, n: usize) -> Vec<Truth> {
    let vel = |t: f64| {
        let (v, _, vl, _, _, _) = twist(p, t);
        rotate(p.theta(t), Vector2::new(v, vl))
    };
    let gl = [(-(0.6f64).sqrt(), 5.0 / 9.0), (0.0, 8.0 / 9.0), ((0.6f64).sqrt(), 5.0 / 9.0)];
    let (mut x, mut y) = (0.0, 0.0);
    let mut out = Vec::with_capacity(n + 1);
    for k in 0..=n {
        let t = k as f64 * h;
        if k > 0 {
            let t0 = t - h;
            for (xi, wi) in gl {
                let vv = vel(t0 + h / 2.0 * (1.0 + xi));
                x += h / 2.0 * wi * vv[0];
                y += h / 2.0 * wi * vv[1];
            }
        }
        let (v, dv, vl, dvl, w, dw) = twist(p, t);
        out.push(Truth {
            t,
            planar: PlanarState { pose: Pose { x, y, theta: p.theta(t) }, twist: Twist { v, v_lat: vl, omega: w } },
            theta_ddot: dw,
            a_c: [dv - w * vl, dvl + w * v],
        });
    }
    out
}

/// Seeded Gaussian generator (xorshift64* + Box-Muller).
pub struct Rng(u64, Option<f64>);

impl Rng {
    pub fn new(seed: u64) -> Self {
        Rng(seed.wrapping_mul(0x9E3779B97F4A7C15) | 1, None)
    }
    fn uniform(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        ((self.0.wrapping_mul(0x2545F4914F6CDD1D) >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    }
    pub fn gauss(&mut self) -> f64 {
        if let Some(g) = self.1.take() {
            return g;
        }
        let (u1, u2) = (self.uniform(), self.uniform());
        let r = (-2.0 * u1.ln()).sqrt();
        self.1 = Some(r * (2.0 * std::f64::consts::PI * u2).sin());
        r * (2.0 * std::f64::consts::PI * u2).cos()
    }
}

/// Sensor noise figures (the plant's parameters).
#[derive(Clone, Copy, Debug, Default)]
pub struct Noise {
    pub acc: f64,
    pub gps: f64,
    pub enc: f64,
}

/// Exact accelerometer readings at one instant: `a_i = a_C + theta_ddot E r_i - omega^2 r_i`.
pub fn point_acc(g: &SensorGeometry, tr: &Truth) -> [[f64; 2]; 3] {
    let w = tr.planar.twist.omega;
    vehicle::sensors::specific_force(tr.a_c, tr.theta_ddot, w * w, &g.mounting.acc_positions)
}

/// Exact mean accelerometer readings over `[t - h, t]` (5-point Gauss-Legendre quadrature of the
/// point readings of the analytic profile; the point readings at `t` when `h` is 0).
pub fn mean_acc<P: Profile>(p: &P, g: &SensorGeometry, t: f64, h: f64) -> [[f64; 2]; 3] {
    let at = |t: f64| {
        let (v, dv, vl, dvl, w, dw) = twist(p, t);
        let tr = Truth {
            t,
            planar: PlanarState { pose: Pose::default(), twist: Twist { v, v_lat: vl, omega: w } },
            theta_ddot: dw,
            a_c: [dv - w * vl, dvl + w * v],
        };
        point_acc(g, &tr)
    };
    if h == 0.0 {
        return at(t);
    }
    let (a, b) = (0.5384693101056831, 0.906179845938664);
    let nodes = [
        (-b, 0.2369268850561891),
        (-a, 0.4786286704993665),
        (0.0, 0.5688888888888889),
        (a, 0.4786286704993665),
        (b, 0.2369268850561891),
    ];
    let mut m = [[0.0; 2]; 3];
    for (xi, wi) in nodes {
        let f = at(t - h / 2.0 * (1.0 - xi));
        for i in 0..3 {
            for k in 0..2 {
                m[i][k] += wi / 2.0 * f[i][k];
            }
        }
    }
    m
}

/// Slip ratio of the synthetic tracks: grows with turning and acceleration.
pub fn slip(tr: &Truth) -> f64 {
    0.001 + 0.005 * tr.planar.twist.omega.abs() + 0.005 * tr.a_c[0].abs()
}

/// Plant-like sensor readings of a truth sample, with the exact accelerometer readings `acc` (point
/// or mean), a GPS fix when `gps_new` (taken now), and encoders reading the tracks through the slip
/// of [`slip`] (the right track slips 80 % as much).
pub fn readings(
    g: &SensorGeometry,
    tr: &Truth,
    acc: [[f64; 2]; 3],
    noise: &Noise,
    rng: &mut Rng,
    gps_new: bool,
) -> Readings {
    let acc = acc.map(|a| [a[0] + noise.acc * rng.gauss(), a[1] + noise.acc * rng.gauss()]);
    let antenna = tr.planar.pose.point(g.mounting.gps_lever_arm.into());
    let fix = [antenna.x + noise.gps * rng.gauss(), antenna.y + noise.gps * rng.gauss()];
    let sigma = slip(tr);
    let Twist { v, omega, .. } = tr.planar.twist;
    let vl = v + g.tread / 2.0 * omega;
    let vr = v - g.tread / 2.0 * omega;
    let r = g.sprocket_radius;
    let enc =
        [vl / (r * (1.0 - sigma)) + noise.enc * rng.gauss(), vr / (r * (1.0 - sigma * 0.8)) + noise.enc * rng.gauss()];
    Readings { acc, gps: gps_new.then_some(GpsFix { position: fix, age: 0.0 }), enc }
}
