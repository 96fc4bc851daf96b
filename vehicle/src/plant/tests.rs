//! The plant's dynamics: closed forms, symmetry, energy, step-size independence, state round
//! trips and bad input.

use super::*;
use crate::dynamics::{kinetic_energy, twist_rate};
use crate::terramechanics::slip_for_traction;

pub(super) fn plant_at(twist: Twist) -> Plant {
    Plant::new(PlantParams::default(), Tolerances::default(), Pose::default(), twist)
}

pub(super) fn run(p: &mut Plant, drive: Drive, t_end: f64, h: f64) -> StepStats {
    let n = (t_end / h).round() as usize;
    let mut total = StepStats::default();
    for _ in 0..n {
        total.add(&p.advance(&drive, h).unwrap());
    }
    total
}

pub(super) fn sprockets(l: f64, r: f64) -> Drive {
    Drive::SprocketSpeeds { omega_l: l, omega_r: r }
}

/// Eq. (23) as printed (driving, i > 0).
pub(super) fn naive_eq23(i: f64, fm: f64, l: f64, k: f64) -> f64 {
    fm * (1.0 - k / (i * l) * (1.0 - (-i * l / k).exp()))
}

pub(super) fn bisect(f: impl Fn(f64) -> f64, mut lo: f64, mut hi: f64) -> f64 {
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if f(mid) > 0.0 {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    0.5 * (lo + hi)
}

#[test]
fn t1_straight_run_settles_at_traction_equal_resistance() {
    let mut p = plant_at(Twist::default());
    let w = 16.0;
    run(&mut p, sprockets(w, w), 5.0, 1e-3);
    let pr = PlantParams::default();
    let (fm, l, k) = (pr.max_traction(), pr.vehicle.l, pr.terrain.k);
    let target = pr.terrain.mu_l * pr.weight() / 2.0;
    let s_star = bisect(|s| naive_eq23(s, fm, l, k) - target, 1e-12, 1.0);
    let v_star = pr.vehicle.r * w * (1.0 - s_star);
    let tw = p.state.twist;
    eprintln!("t1: v {} vs closed form {v_star} (s* = {s_star}), rel {:e}", tw.v, (tw.v - v_star) / v_star);
    assert!(((tw.v - v_star) / v_star).abs() < 1e-6, "v {} vs {v_star}", tw.v);
    assert!(tw.v_lat.abs() < 1e-12 && tw.omega.abs() < 1e-12, "{tw:?}");
    assert!(p.state.pose.y.abs() < 1e-9 && p.state.pose.theta.abs() < 1e-12);
}

#[test]
fn t2_spin_in_place_moment_balance() {
    let mut p = plant_at(Twist::default());
    let d = sprockets(4.0, -4.0);
    run(&mut p, d, 5.0, 1e-3);
    let o = p.outputs(&d);
    let pr = PlantParams::default();
    let (w, l, b) = (pr.weight(), pr.vehicle.l, pr.vehicle.b);
    let want = pr.terrain.mu_t * w * l / 4.0 + pr.terrain.mu_l * w * b / 2.0;
    let got = (o.forces.f_l - o.forces.f_r) * b / 2.0;
    eprintln!("t2: (F_l - F_r) b/2 = {got} vs {want}, rel {:e}; omega {}", (got - want) / want, o.planar.twist.omega);
    assert!(((got - want) / want).abs() < 1e-3, "{got} vs {want}");
    assert!(o.planar.twist.v.abs() < 1e-9 && o.planar.twist.v_lat.abs() < 1e-9 && o.u_icr.abs() < 1e-6, "{o:?}");
    assert!(o.planar.twist.omega > 0.0, "left forward, right backward turns towards +theta");
}

/// Sprocket speeds for the steady turn at v, omega (chosen with the crate's inverses; the checks
/// below do not depend on how the input was found).
pub(super) fn turn_drive(v: f64, omega: f64) -> Drive {
    let pr = PlantParams::default();
    let (m, g, l, b) = (pr.vehicle.m, pr.terrain.g, pr.vehicle.l, pr.vehicle.b);
    let (w, mu_t) = (pr.weight(), pr.terrain.mu_t);
    let u = v * omega.abs() * l / (2.0 * mu_t * g);
    let v_lat = -u * omega;
    let sum = pr.terrain.mu_l * w - m * omega * v_lat;
    let diff = mu_t * w / l * (l * l / 4.0 - u * u) / (b / 2.0) * omega.signum();
    let (fl, fr) = ((sum + diff) / 2.0, (sum - diff) / 2.0);
    let (fm, k, r, e) = (pr.max_traction(), pr.terrain.k, pr.vehicle.r, pr.reg.v_eps);
    let (vl, vr) = (v + b / 2.0 * omega, v - b / 2.0 * omega);
    let sl = slip_for_traction(fl, fm, l, k).slip;
    let sr = slip_for_traction(fr, fm, l, k).slip;
    sprockets(sprocket_speed_for_slip(sl, vl, r, e), sprocket_speed_for_slip(sr, vr, r, e))
}

#[test]
fn t3_steady_turn_icr_offset_slip_angle_lateral_balance() {
    let d = turn_drive(8.0, 0.8);
    let mut p = plant_at(Twist::default());
    run(&mut p, d, 15.0, 1e-3);
    let o = p.outputs(&d);
    let pr = PlantParams::default();
    let (m, g, l, mu_t) = (pr.vehicle.m, pr.terrain.g, pr.vehicle.l, pr.terrain.mu_t);
    assert!((o.planar.twist.v - 8.0).abs() < 0.1 && (o.planar.twist.omega - 0.8).abs() < 0.02, "{o:?}");
    let radius = o.planar.twist.v.hypot(o.planar.twist.v_lat) / o.planar.twist.omega.abs();
    assert!((radius - 10.0).abs() < 0.5, "R = {radius}");
    let u_want = o.planar.twist.v * o.planar.twist.omega.abs() * l / (2.0 * mu_t * g);
    eprintln!(
        "t3: v {} omega {} R {radius}: u {} vs {u_want} rel {:e}; F_y {} vs m omega v {}",
        o.planar.twist.v,
        o.planar.twist.omega,
        o.u_icr,
        (o.u_icr - u_want) / u_want,
        o.forces.f_y,
        m * o.planar.twist.omega * o.planar.twist.v
    );
    assert!(((o.u_icr - u_want) / u_want).abs() < 1e-3, "u {} vs {u_want}", o.u_icr);
    assert!(o.u_icr > 0.0 && o.u_icr < l / 2.0, "ICR ahead of C, inside the footprint");
    assert!((o.alpha - (o.planar.twist.v_lat / o.planar.twist.v).atan()).abs() < 1e-12);
    assert!(o.alpha < 0.0, "CG slides outward (to -y for a left turn)");
    let fy_want = m * o.planar.twist.omega * o.planar.twist.v;
    assert!(((o.forces.f_y - fy_want) / fy_want).abs() < 1e-6, "{} vs {fy_want}", o.forces.f_y);
    // the path follows the rotation matrix of eq. (4): position increments over a short step match
    // (v cos th - v_lat sin th, v sin th + v_lat cos th) at the mid-step heading, course angle theta + alpha
    let before = p.state;
    let hh = 1e-4;
    p.advance(&d, hh).unwrap();
    let after = p.state;
    let th = 0.5 * (before.pose.theta + after.pose.theta);
    let (v, v_lat) = (before.twist.v, before.twist.v_lat);
    let xd = (after.pose.x - before.pose.x) / hh;
    let yd = (after.pose.y - before.pose.y) / hh;
    assert!((xd - (v * th.cos() - v_lat * th.sin())).abs() < 1e-6, "x rate {xd}");
    assert!((yd - (v * th.sin() + v_lat * th.cos())).abs() < 1e-6, "y rate {yd}");
    let course = yd.atan2(xd);
    let beta = th + o.alpha;
    let dc = (course - beta + std::f64::consts::PI).rem_euclid(2.0 * std::f64::consts::PI) - std::f64::consts::PI;
    assert!(dc.abs() < 1e-6, "course {course} vs beta {beta}");
    // settled
    let rate = twist_rate(&pr, &p.state.twist, &forces(&pr, &p.state.twist, &d));
    assert!(rate.v.abs() < 1e-6 && rate.v_lat.abs() < 1e-6 && rate.omega.abs() < 1e-6, "{rate:?}");
}

#[test]
fn t4_rest_with_zero_commands_stays_exactly_zero() {
    for d in [sprockets(0.0, 0.0), Drive::TractiveForces { f_l: 0.0, f_r: 0.0 }] {
        let mut p = plant_at(Twist::default());
        run(&mut p, d, 10.0, 1e-3);
        let s = p.state;
        for x in [s.pose.x, s.pose.y, s.pose.theta, s.twist.v, s.twist.v_lat, s.twist.omega] {
            assert_eq!(x, 0.0);
        }
        assert!(s.h_next.is_finite() && s.h_next <= p.tol.h_max);
    }
}

#[test]
fn t5_mirror_image() {
    let mut a = plant_at(Twist::default());
    let mut b = plant_at(Twist::default());
    run(&mut a, sprockets(17.0, 13.0), 2.0, 1e-3);
    run(&mut b, sprockets(13.0, 17.0), 2.0, 1e-3);
    let (sa, sb) = (a.state, b.state);
    let close = |x: f64, y: f64| (x - y).abs() <= 1e-9 * x.abs().max(1.0);
    assert!(close(sa.pose.x, sb.pose.x));
    assert!(close(sa.pose.y, -sb.pose.y));
    assert!(close(sa.pose.theta, -sb.pose.theta));
    assert!(close(sa.twist.v, sb.twist.v));
    assert!(close(sa.twist.v_lat, -sb.twist.v_lat));
    assert!(close(sa.twist.omega, -sb.twist.omega));
    assert!(sa.pose.theta.abs() > 0.1, "the run must actually turn");
}

#[test]
fn t6_left_faster_turns_towards_positive_theta() {
    let mut p = plant_at(Twist::default());
    let d = sprockets(12.0, 8.0);
    run(&mut p, d, 1.0, 1e-3);
    assert!(p.state.twist.omega > 0.0 && p.state.pose.theta > 0.0);
    assert!(p.state.pose.y > 0.0, "a left turn (theta increasing) bends the path towards +y");
    let o = p.outputs(&d);
    assert!(o.v_l > o.v_r && o.forces.f_l > o.forces.f_r);
}

#[test]
fn t7_coasting_dissipates_energy() {
    let pr = PlantParams::default();
    let mut p = plant_at(Twist { v: 5.0, v_lat: 1.0, omega: 0.7 });
    let d = Drive::TractiveForces { f_l: 0.0, f_r: 0.0 };
    let mut e_prev = kinetic_energy(&pr, &p.state.twist);
    let e0 = e_prev;
    for _ in 0..3000 {
        p.advance(&d, 1e-3).unwrap();
        let e = kinetic_energy(&pr, &p.state.twist);
        assert!(e <= e_prev * (1.0 + 1e-12) + 1e-12, "energy grew: {e_prev} -> {e}");
        e_prev = e;
    }
    assert!(e_prev < 1e-3 * e0, "the vehicle should (nearly) stop: {e_prev}");
}

pub(super) fn rel_close(a: &PlantState, b: &PlantState, tol: f64) -> Result<(), String> {
    let va = [a.pose.x, a.pose.y, a.pose.theta, a.twist.v, a.twist.v_lat, a.twist.omega];
    let vb = [b.pose.x, b.pose.y, b.pose.theta, b.twist.v, b.twist.v_lat, b.twist.omega];
    let dev = va.iter().zip(vb.iter()).map(|(x, y)| (x - y).abs() / x.abs().max(1.0)).fold(0.0, f64::max);
    eprintln!("max relative deviation {dev:e}");
    for (x, y) in va.iter().zip(vb.iter()) {
        if (x - y).abs() > tol * x.abs().max(1.0) {
            return Err(format!("{va:?} vs {vb:?}"));
        }
    }
    Ok(())
}

#[test]
fn t8_communication_step_independence() {
    let scenarios = [
        ("straight", Twist::default(), sprockets(16.0, 16.0)),
        ("turn", Twist::default(), turn_drive(8.0, 0.8)),
        ("spin", Twist::default(), sprockets(4.0, -4.0)),
    ];
    for (name, tw, d) in scenarios {
        let mut reference = plant_at(tw);
        run(&mut reference, d, 2.0, 1e-3);
        for h in [1e-4, 1e-2, 0.1] {
            let mut p = plant_at(tw);
            run(&mut p, d, 2.0, h);
            rel_close(&reference.state, &p.state, 1e-6).unwrap_or_else(|e| panic!("{name} h={h}: {e}"));
        }
        // 1e-5 over a shorter run
        let mut a = plant_at(tw);
        let mut b = plant_at(tw);
        run(&mut a, d, 0.2, 1e-3);
        run(&mut b, d, 0.2, 1e-5);
        rel_close(&a.state, &b.state, 1e-6).unwrap_or_else(|e| panic!("{name} h=1e-5: {e}"));
    }
}

#[test]
fn t10_a_held_drive_continues_the_step_sequence_a_changed_one_restarts_it() {
    let d = turn_drive(8.0, 0.8);
    let mut p = plant_at(Twist::default());
    run(&mut p, d, 15.0, 1e-3);
    // steady: one internal step per communication step, its proposal beyond 1 ms
    assert_eq!(p.advance(&d, 1e-3).unwrap().steps, 1);
    assert!(p.state.h_next > 1e-3 && p.state.h_restart > 1e-3, "{:?}", p.state);
    p.state.h_restart = 1e-5;
    let mut held = p.clone();
    assert_eq!(held.advance(&d, 1e-3).unwrap().steps, 1, "held: continues with h_next");
    let Drive::SprocketSpeeds { omega_l, omega_r } = d else { unreachable!() };
    let nudged = sprockets(omega_l + 1e-9, omega_r);
    let stats = p.advance(&nudged, 1e-3).unwrap();
    assert!(stats.steps >= 3, "changed: restarts from h_restart = 1e-5 ({stats:?})");
    assert!(p.state.h_restart > 1e-5);
}

#[test]
fn t12_a_reused_jacobian_never_changes_the_result_beyond_the_tolerance() {
    // Jacobians carried over communication steps, also across changes of the model under them
    let mut p = plant_at(Twist::default());
    let d = sprockets(17.0, 13.0);
    run(&mut p, d, 2.0, 1e-3);
    assert!(p.state.jacobian.is_some());
    for change in 0..3 {
        let mut a = p.clone();
        match change {
            0 => {}
            1 => a.lateral_slip = false,
            _ => a.params.vehicle.m *= 2.0,
        }
        let mut b = a.clone();
        b.state.jacobian = None;
        let (sa, sb) = (run(&mut a, d, 0.2, 1e-3), run(&mut b, d, 0.2, 1e-3));
        eprintln!("t12 change {change}: with the reused Jacobian {sa:?}, without {sb:?}");
        rel_close(&a.state, &b.state, 1e-8).unwrap_or_else(|e| panic!("change {change}: {e}"));
    }
}

#[test]
fn t9_clone_and_serde_round_trip_continue_bit_identically() {
    let d = turn_drive(8.0, 0.8);
    let mut p = plant_at(Twist::default());
    run(&mut p, d, 0.5, 1e-3);
    let bytes = postcard::to_stdvec(&p).unwrap();
    let mut restored: Plant = postcard::from_bytes(&bytes).unwrap();
    let mut cloned = p.clone();
    assert_eq!(restored, p);
    for _ in 0..500 {
        let s1 = p.advance(&d, 1e-3).unwrap();
        let s2 = restored.advance(&d, 1e-3).unwrap();
        let s3 = cloned.advance(&d, 1e-3).unwrap();
        assert_eq!(s1, s2);
        assert_eq!(s1, s3);
    }
    let bits = |s: &PlantState| {
        let m = s.last_step.expect("a step was taken").means;
        [
            s.pose.x,
            s.pose.y,
            s.pose.theta,
            s.twist.v,
            s.twist.v_lat,
            s.twist.omega,
            s.h_next,
            s.h_restart,
            s.newton_eta,
            m.h,
            m.a_c[0],
            m.a_c[1],
            m.omega_dot,
            m.omega_sq,
        ]
        .map(f64::to_bits)
    };
    assert_eq!(bits(&p.state), bits(&restored.state));
    assert_eq!(bits(&p.state), bits(&cloned.state));
    assert_eq!(p.state.last_step.map(|l| l.drive), Some(d));
}

#[test]
fn t11_ideal_loop_acceleration_and_work() {
    let pr = PlantParams::default();
    // the moment (F_l - F_r) b/2 must beat Wong's mu_t W l/4 = 36 kN m, or the yaw sticks
    let (fl, fr) = (80_000.0, 5_000.0);
    let d = Drive::TractiveForces { f_l: fl, f_r: fr };
    // direct: at a state with omega = 0, v' = (F_l + F_r - R_l - R_r)/m
    let tw0 = Twist { v: 3.0, v_lat: 0.0, omega: 0.0 };
    let mut p = plant_at(tw0);
    let hh = 1e-6;
    p.advance(&d, hh).unwrap();
    let r = pr.terrain.mu_l * pr.weight() / 2.0;
    let ax = (fl + fr - 2.0 * r) / pr.vehicle.m;
    let ax_num = (p.state.twist.v - tw0.v) / hh;
    assert!((ax_num - ax).abs() < 1e-4 * ax.abs(), "{ax_num} vs {ax}");
    let o = p.outputs(&d);
    assert_eq!((o.forces.f_l, o.forces.f_r), (fl, fr));
    // work: kinetic energy change equals the integrated power of all external forces
    let mut p = plant_at(tw0);
    let dt = 1e-4;
    let power = |p: &Plant| {
        let o = p.outputs(&d);
        o.forces.f_l * o.v_l + o.forces.f_r * o.v_r - o.forces.r_l * o.v_l - o.forces.r_r * o.v_r
            + o.forces.f_y * o.planar.twist.v_lat
            + o.forces.m_z * o.planar.twist.omega
    };
    let e0 = kinetic_energy(&pr, &p.state.twist);
    let mut work = 0.0;
    let mut p_prev = power(&p);
    for _ in 0..20_000 {
        p.advance(&d, dt).unwrap();
        let pw = power(&p);
        work += 0.5 * (p_prev + pw) * dt;
        p_prev = pw;
    }
    let de = kinetic_energy(&pr, &p.state.twist) - e0;
    assert!(p.state.twist.omega.abs() > 0.1, "the unequal forces must turn the vehicle");
    assert!((de - work).abs() < 1e-5 * work.abs(), "dE {de} vs work {work}");
}

#[test]
fn bad_input_is_rejected_and_state_unchanged() {
    let mut p = plant_at(Twist { v: 1.0, v_lat: 0.0, omega: 0.0 });
    run(&mut p, sprockets(3.0, 3.0), 0.1, 1e-3);
    let before = p.clone();
    assert!(matches!(p.advance(&sprockets(f64::NAN, 1.0), 1e-3), Err(PlantError::InvalidInput(_))));
    assert!(matches!(
        p.advance(&Drive::TractiveForces { f_l: f64::INFINITY, f_r: 0.0 }, 1e-3),
        Err(PlantError::InvalidInput(_))
    ));
    assert!(matches!(p.advance(&sprockets(1.0, 1.0), f64::NAN), Err(PlantError::InvalidInput(_))));
    assert!(matches!(p.advance(&sprockets(1.0, 1.0), -1e-3), Err(PlantError::InvalidInput(_))));
    assert_eq!(p, before);
    let mut q = p.clone();
    q.params.vehicle.m = -1.0;
    assert!(matches!(q.advance(&sprockets(1.0, 1.0), 1e-3), Err(PlantError::InvalidParameters(_))));
    let mut q = p.clone();
    q.state.twist.v = f64::NAN;
    let q0 = q.clone();
    assert!(q.advance(&sprockets(1.0, 1.0), 1e-3).is_err());
    assert_eq!(format!("{q:?}"), format!("{q0:?}"));
    let mut q = p.clone();
    q.tol.rtol = 0.0;
    assert!(matches!(q.advance(&sprockets(1.0, 1.0), 1e-3), Err(PlantError::InvalidParameters(_))));
    let mut q = p.clone();
    q.tol.max_steps_per_call = 1;
    let q0 = q.clone();
    assert!(matches!(q.advance(&sprockets(100.0, -100.0), 10.0), Err(PlantError::Integration(_))));
    assert_eq!(q, q0);
}

#[test]
fn extreme_but_finite_inputs_stay_finite() {
    for d in [sprockets(1e4, -1e4), sprockets(-300.0, 300.0), Drive::TractiveForces { f_l: 1e7, f_r: -1e7 }] {
        let mut p = plant_at(Twist::default());
        for _ in 0..100 {
            if p.advance(&d, 1e-2).is_err() {
                break;
            }
        }
        let o = p.outputs(&d);
        for x in [
            o.planar.pose.x,
            o.planar.pose.y,
            o.planar.pose.theta,
            o.planar.twist.v,
            o.planar.twist.v_lat,
            o.planar.twist.omega,
            o.alpha,
            o.beta,
            o.u_icr,
            o.forces.f_y,
            o.forces.m_z,
        ] {
            assert!(x.is_finite(), "{o:?}");
        }
    }
}

#[test]
fn a_terrain_change_acts_from_the_next_step_on() {
    // Coasting straight at 10 m/s: each track slides faster than the Coulomb ramp, so
    // m v' = -2 mu_l W/2 (eq. 24), v' = -mu_l g, before and after the change.
    let coast = Drive::TractiveForces { f_l: 0.0, f_r: 0.0 };
    let mut p = plant_at(Twist { v: 10.0, v_lat: 0.0, omega: 0.0 });
    run(&mut p, coast, 0.2, 1e-3);
    let g = p.params.terrain.g;
    let v0 = p.state.twist.v;
    run(&mut p, coast, 0.1, 1e-3);
    assert!(((v0 - p.state.twist.v) / 0.1 - 0.6 * g).abs() < 1e-6 * g);
    assert!(p.state.jacobian.is_some());
    let before = p.state;
    p.set_terrain(TerrainParams { mu_l: 0.25, ..p.params.terrain }).unwrap();
    assert_eq!(p.params.terrain.mu_l, 0.25);
    // the state is kept; the integrator restarts as after a jump of the drive, with a fresh Jacobian
    assert_eq!((p.state.pose, p.state.twist, p.state.last_step), (before.pose, before.twist, before.last_step));
    assert_eq!((p.state.h_next, p.state.jacobian), (before.h_restart, None));
    let f = p.outputs(&coast).forces;
    assert_eq!((f.r_l, f.r_r), (0.25 * p.params.weight() / 2.0, 0.25 * p.params.weight() / 2.0));
    let v1 = p.state.twist.v;
    run(&mut p, coast, 0.1, 1e-3);
    assert!(((v1 - p.state.twist.v) / 0.1 - 0.25 * g).abs() < 1e-6 * g, "{}", p.state.twist.v);
}

#[test]
fn a_refused_or_unchanged_terrain_leaves_the_plant_as_it_was() {
    let d = turn_drive(8.0, 0.8);
    let mut p = plant_at(Twist::default());
    run(&mut p, d, 0.3, 1e-3);
    let kept = p.clone();
    type Edit = fn(&mut TerrainParams);
    for (edit, name) in [
        ((|t| t.mu_l = -0.1) as Edit, "terrain.mu_l"),
        (|t| t.mu_t = f64::NAN, "terrain.mu_t"),
        (|t| t.c = 2e7, "terrain.c"),
        (|t| t.phi = 1.6, "terrain.phi"),
        (|t| t.k = 0.0, "terrain.k"),
    ] {
        let mut t = p.params.terrain;
        edit(&mut t);
        let e = p.set_terrain(t).unwrap_err();
        assert!(e.contains(name), "{e} should name {name}");
        assert_eq!(p, kept);
    }
    // the terrain in force: not even the integrator's memory changes, so the run continues bit for bit
    p.set_terrain(kept.params.terrain).unwrap();
    assert_eq!(p, kept);
    let mut q = kept.clone();
    run(&mut p, d, 0.1, 1e-3);
    run(&mut q, d, 0.1, 1e-3);
    assert_eq!(p, q);
}
