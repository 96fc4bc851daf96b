//! The integrator: order conditions and convergence, error control on a stiff problem, Newton
//! predictors and Jacobian reuse, bad input and blow-up.

use super::*;

fn full_a() -> [[f64; 5]; 5] {
    let mut a = [[0.0; 5]; 5];
    for i in 0..5 {
        for j in 0..i {
            a[i][j] = A[i][j];
        }
        a[i][i] = GAMMA;
    }
    a
}

#[test]
fn order_conditions() {
    let a = full_a();
    for i in 0..5 {
        let s: f64 = a[i].iter().sum();
        assert!((s - C[i]).abs() < 1e-15, "row sum {i}");
    }
    // stiffly accurate
    for j in 0..5 {
        assert_eq!(a[4][j], B[j]);
    }
    let ac = |i: usize, f: &dyn Fn(usize) -> f64| (0..5).map(|j| a[i][j] * f(j)).sum::<f64>();
    let conds = |b: &[f64; 5]| -> Vec<(f64, f64)> {
        let s = |f: &dyn Fn(usize) -> f64| (0..5).map(|i| b[i] * f(i)).sum::<f64>();
        vec![
            (s(&|_| 1.0), 1.0),
            (s(&|i| C[i]), 0.5),
            (s(&|i| C[i] * C[i]), 1.0 / 3.0),
            (s(&|i| ac(i, &|j| C[j])), 1.0 / 6.0),
            (s(&|i| C[i].powi(3)), 0.25),
            (s(&|i| C[i] * ac(i, &|j| C[j])), 1.0 / 8.0),
            (s(&|i| ac(i, &|j| C[j] * C[j])), 1.0 / 12.0),
            (s(&|i| ac(i, &|j| ac(j, &|k| C[k]))), 1.0 / 24.0),
        ]
    };
    for (n, (got, want)) in conds(&B).into_iter().enumerate() {
        assert!((got - want).abs() < 1e-13, "b condition {n}: {got} vs {want}");
    }
    let ch = conds(&BHAT);
    for (n, (got, want)) in ch.iter().take(4).enumerate() {
        assert!((got - want).abs() < 1e-13, "bhat condition {n}: {got} vs {want}");
    }
    // the embedded solution is genuinely of order 3 only
    assert!(ch[4..].iter().any(|(g, w)| (g - w).abs() > 1e-6));
    // L-stability: R(inf) = 1 - b^T A^{-1} 1 = 0 for stiffly accurate methods with invertible A
    let mut x = [0.0; 5]; // solve A x = 1 (lower triangular)
    for i in 0..5 {
        let s: f64 = (0..i).map(|j| a[i][j] * x[j]).sum();
        x[i] = (1.0 - s) / a[i][i];
    }
    let r_inf = 1.0 - (0..5).map(|i| B[i] * x[i]).sum::<f64>();
    assert!(r_inf.abs() < 1e-12, "R(inf) = {r_inf}");
}

/// Test problem: fast part (y, c, s) with y' = lambda (y - c) - s, c' = -s, s' = c, so that
/// y = cos t when y(0) = 1; angle' = s (angle = 1 - cos t); pos' = (angle, y) (pos = (t - sin t, sin t));
/// quadratures of (y, s^2, c s) (= (sin t, t/2 - sin 2t / 4, sin^2 t / 2)).
struct Prothero {
    lambda: f64,
}

impl SplitSystem for Prothero {
    fn fast_rate(&self, v: &Vector3<f64>) -> Vector3<f64> {
        Vector3::new(self.lambda * (v[0] - v[1]) - v[2], -v[2], v[1])
    }
    fn angle_rate(&self, v: &Vector3<f64>) -> f64 {
        v[2]
    }
    fn position_rate(&self, v: &Vector3<f64>, angle: f64) -> [f64; 2] {
        [angle, v[0]]
    }
    fn quadrature_rate(&self, v: &Vector3<f64>) -> [f64; 3] {
        [v[0], v[2] * v[2], v[1] * v[2]]
    }
}

/// The same problem without quadratures (the trait's default).
struct ProtheroNoQuad(Prothero);

impl SplitSystem for ProtheroNoQuad {
    fn fast_rate(&self, v: &Vector3<f64>) -> Vector3<f64> {
        self.0.fast_rate(v)
    }
    fn angle_rate(&self, v: &Vector3<f64>) -> f64 {
        self.0.angle_rate(v)
    }
    fn position_rate(&self, v: &Vector3<f64>, angle: f64) -> [f64; 2] {
        self.0.position_rate(v, angle)
    }
}

fn exact(t: f64) -> SplitState {
    SplitState {
        v: [t.cos(), t.cos(), t.sin()],
        angle: 1.0 - t.cos(),
        pos: [t - t.sin(), t.sin()],
        quad: [t.sin(), 0.5 * t - 0.25 * (2.0 * t).sin(), 0.5 * t.sin().powi(2)],
    }
}

fn max_quad_err(a: &SplitState, b: &SplitState) -> f64 {
    (0..3).map(|c| (a.quad[c] - b.quad[c]).abs()).fold(0.0, f64::max)
}

fn max_err(a: &SplitState, b: &SplitState) -> f64 {
    let mut m: f64 = (a.angle - b.angle).abs();
    for c in 0..3 {
        m = m.max((a.v[c] - b.v[c]).abs());
    }
    m.max((a.pos[0] - b.pos[0]).abs()).max((a.pos[1] - b.pos[1]).abs())
}

fn fixed_steps(sys: &Prothero, n: usize, t_end: f64) -> SplitState {
    let tol = Tolerances { rtol: 1e-6, atol: 1e-6, ..Default::default() };
    let h = t_end / n as f64;
    let mut y = exact(0.0);
    let mut eta = 1.0;
    let mut stats = StepStats::default();
    for _ in 0..n {
        let v = Vector3::from(y.v);
        let f0 = sys.fast_rate(&v);
        let (j, _) = sys.fast_jacobian(&v, &f0);
        let winv = (Matrix3::identity() - j * (h * GAMMA)).try_inverse().unwrap();
        // tight Newton: the problem is linear, so Newton is exact up to the FD Jacobian
        let att = attempt_step(
            sys,
            &y,
            &f0,
            &winv,
            h,
            &Tolerances { rtol: 1e-14, atol: 1e-14, ..tol },
            &mut eta,
            &mut stats,
            None,
        )
        .unwrap();
        y = att.y1;
    }
    y
}

#[test]
fn predictor_weights_are_lagrange_weights_at_the_stage_nodes() {
    let nodes = |i: usize| -> Vec<f64> {
        let c = [0.0, C[0], C[1], C[2], C[3], C[4]];
        PREDICTOR[i].iter().map(|&(p, _)| c[p]).collect()
    };
    for (i, row) in PREDICTOR.iter().enumerate() {
        assert!(row.iter().all(|&(p, _)| p <= i), "stage {i} uses only known points");
        let sum: f64 = row.iter().map(|&(_, w)| w).sum();
        assert!((sum - 1.0).abs() < 1e-14, "stage {i}: weights sum to {sum}");
        // exact for polynomials up to the degree the points allow
        let n = nodes(i);
        for degree in 0..row.len() {
            let got: f64 = row.iter().zip(&n).map(|(&(_, w), c)| w * c.powi(degree as i32)).sum();
            let want = C[i].powi(degree as i32);
            assert!((got - want).abs() < 1e-13, "stage {i} degree {degree}: {got} vs {want}");
        }
    }
    let w = lagrange3(0.25, [0.0, -0.3, -0.7]);
    for degree in 0..3 {
        let got: f64 = w.iter().zip([0.0, -0.3, -0.7]).map(|(w, c)| w * f64::powi(c, degree)).sum();
        assert!((got - 0.25f64.powi(degree)).abs() < 1e-14);
    }
}

#[test]
fn a_steady_state_takes_one_newton_iteration_per_stage_and_reuses_the_jacobian() {
    // y = c = s = 0 is an equilibrium of the test problem
    let sys = Prothero { lambda: -1e3 };
    let tol = Tolerances::default();
    let mut y = SplitState::default();
    let mut mem = Memory::new(1e-3);
    let mut total = StepStats::default();
    for _ in 0..50 {
        total.add(&integrate(&sys, &mut y, &mut mem, 1e-2, &tol).unwrap());
    }
    assert_eq!(y, SplitState::default());
    assert_eq!(total.newton_iterations, 5 * (total.steps + total.rejections));
    assert_eq!(total.jacobian_evals, 1, "{total:?}");
    assert!(mem.jacobian.is_some());
}

#[test]
fn a_wrong_reused_jacobian_is_replaced_after_a_newton_failure() {
    let sys = Prothero { lambda: -1e6 };
    let tol = Tolerances::default();
    let start = exact(0.3);
    let mut good = start;
    let mut mem_good = Memory::new(1e-3);
    integrate(&sys, &mut good, &mut mem_good, 0.1, &tol).unwrap();
    // the same call with a Jacobian of the wrong stiffness to start from
    let mut bad = start;
    let mut mem_bad =
        Memory { jacobian: Some([[1e6, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]]), ..Memory::new(1e-3) };
    let stats = integrate(&sys, &mut bad, &mut mem_bad, 0.1, &tol).unwrap();
    assert!(stats.newton_failures >= 1, "{stats:?}");
    assert!(max_err(&good, &bad) < 1e-8, "{good:?} vs {bad:?}");
    assert!(max_err(&bad, &exact(0.4)) < 1e-7);
}

#[test]
fn fixed_step_convergence_is_order_four() {
    let sys = Prothero { lambda: -1.0 };
    let errs: Vec<f64> = [10, 20, 40, 80].iter().map(|&n| max_err(&fixed_steps(&sys, n, 2.0), &exact(2.0))).collect();
    for w in errs.windows(2) {
        let order = (w[0] / w[1]).log2();
        assert!(order > 3.7 && order < 4.5, "observed order {order} from {errs:?}");
    }
    // the quadratures converge with the same order
    let errs: Vec<f64> =
        [10, 20, 40, 80].iter().map(|&n| max_quad_err(&fixed_steps(&sys, n, 2.0), &exact(2.0))).collect();
    for w in errs.windows(2) {
        let order = (w[0] / w[1]).log2();
        assert!(order > 3.7 && order < 4.5, "quadratures: observed order {order} from {errs:?}");
    }
}

#[test]
fn quadratures_leave_steps_and_state_bit_identical_and_track_the_tolerance() {
    // (lambda, initial y): smooth, stiff, stiff with a transient of area 1/|lambda| in the integral of y
    for (lambda, y0) in [(-1.0, 1.0), (-1e6, 1.0), (-1e6, 2.0)] {
        let tol = Tolerances { rtol: 1e-9, atol: 1e-9, ..Default::default() };
        let with = Prothero { lambda };
        let without = ProtheroNoQuad(Prothero { lambda });
        let mut a = exact(0.0);
        a.v[0] = y0;
        let mut b = SplitState { quad: [0.0; 3], ..a };
        let mut ma = Memory::new(1e-3);
        let mut mb = ma;
        for _ in 0..20 {
            let sa = integrate(&with, &mut a, &mut ma, 0.1, &tol).unwrap();
            let sb = integrate(&without, &mut b, &mut mb, 0.1, &tol).unwrap();
            assert_eq!(sa, sb, "lambda {lambda}: the quadratures must not change the steps");
            assert_eq!(ma, mb);
            assert_eq!((a.v, a.angle, a.pos), (b.v, b.angle, b.pos), "lambda {lambda}");
            assert_eq!(b.quad, [0.0; 3]);
        }
        let mut want = exact(2.0);
        want.quad[0] += (y0 - 1.0) / -lambda; // the transient's area, when there is one
        let e = max_quad_err(&a, &want);
        assert!(e < 1e-8, "lambda {lambda} y0 {y0}: quadrature error {e:e}");
    }
}

#[test]
fn error_controlled_on_stiff_problem_tracks_tolerance() {
    let mut prev_err = f64::INFINITY;
    for &lambda in &[-1e2, -1e6] {
        for &rt in &[1e-4, 1e-6, 1e-8, 1e-10] {
            let sys = Prothero { lambda };
            let tol = Tolerances { rtol: rt, atol: rt, ..Default::default() };
            let mut y = exact(0.0);
            let mut mem = Memory::new(1e-3);
            let mut total = StepStats::default();
            // many communication steps of 0.1 s
            for _ in 0..20 {
                let s = integrate(&sys, &mut y, &mut mem, 0.1, &tol).unwrap();
                total.add(&s);
            }
            let e = max_err(&y, &exact(2.0));
            assert!(e < 50.0 * rt, "lambda {lambda} rtol {rt}: error {e}");
            // stiffness does not force tiny steps
            assert!(total.steps < 2000, "lambda {lambda} rtol {rt}: {total:?}");
            if lambda == -1e6 {
                assert!(e <= 1.01 * prev_err, "error must not grow as the tolerance shrinks");
                prev_err = e;
            }
        }
    }
}

#[test]
fn stiff_transient_is_damped() {
    // y(0) = 2: transient e^{lambda t} with lambda = -1e6 must vanish (L-stability), no oscillation
    let sys = Prothero { lambda: -1e6 };
    let tol = Tolerances::default();
    let mut y = exact(0.0);
    y.v[0] = 2.0;
    let mut mem = Memory::new(1e-2);
    integrate(&sys, &mut y, &mut mem, 1.0, &tol).unwrap();
    // after the transient, y follows the slow solution (cos t) to within the tolerance; the pos[1]
    // integral picks up the transient's area 1/|lambda|.
    assert!((y.v[0] - 1f64.cos()).abs() < 1e-7, "{}", y.v[0]);
    assert!((y.pos[1] - (1f64.sin() + 1e-6)).abs() < 1e-7);
}

#[test]
fn rejects_bad_input_and_leaves_state() {
    let sys = Prothero { lambda: -1.0 };
    let tol = Tolerances::default();
    let mut y = exact(0.0);
    let mut mem = Memory::new(1e-3);
    assert!(integrate(&sys, &mut y, &mut mem, f64::NAN, &tol).is_err());
    assert!(integrate(&sys, &mut y, &mut mem, -1.0, &tol).is_err());
    let mut bad = y;
    bad.v[1] = f64::INFINITY;
    assert!(matches!(integrate(&sys, &mut bad, &mut mem, 0.1, &tol), Err(IntegratorError::NonFinite(_))));
    let tight = Tolerances { max_steps_per_call: 3, ..tol };
    let before = (y, mem);
    assert!(matches!(integrate(&sys, &mut y, &mut mem, 10.0, &tight), Err(IntegratorError::TooManySteps { .. })));
    assert_eq!(before, (y, mem));
    assert_eq!(integrate(&sys, &mut y, &mut mem, 0.0, &tol).unwrap(), StepStats::default());
}

#[test]
fn blow_up_fails_with_step_too_small_not_a_hang() {
    // v' = v^2 from v = 1 blows up at t = 1: the integrator must stop with an error.
    struct Blow;
    impl SplitSystem for Blow {
        fn fast_rate(&self, v: &Vector3<f64>) -> Vector3<f64> {
            Vector3::new(v[0] * v[0], 0.0, 0.0)
        }
        fn angle_rate(&self, _: &Vector3<f64>) -> f64 {
            0.0
        }
        fn position_rate(&self, _: &Vector3<f64>, _: f64) -> [f64; 2] {
            [0.0, 0.0]
        }
    }
    let mut y = SplitState { v: [1.0, 0.0, 0.0], ..Default::default() };
    let mut mem = Memory::new(1e-3);
    let r = integrate(&Blow, &mut y, &mut mem, 2.0, &Tolerances::default());
    assert!(r.is_err(), "{r:?}");
    assert_eq!(y.v[0], 1.0);
}
