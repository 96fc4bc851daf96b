//! Unit tests of the plant FMU: its declaration, and runs through `fmi2::harness` and the C ABI.

use super::*;
use fmi2::harness::Harness;
use fmi2::model_description::{rules, Causality, StartValue, TypeAttributes};

fn fresh() -> Harness<TrackedVehiclePlant> {
    Harness::new(<TrackedVehiclePlant as Model>::new())
}

#[test]
fn description_reads_back_and_writes_the_same_bytes() {
    let md = fmi2::description::model_description::<TrackedVehiclePlant>();
    assert_eq!(fmi2::model_description::check_round_trip(&md), Ok(()));
}

#[test]
fn description_is_valid_and_has_the_interface_names() {
    let md = fmi2::description::model_description::<TrackedVehiclePlant>();
    assert_eq!(rules::check(&md), Vec::<String>::new());
    let names: Vec<(&str, Causality)> = md.variables.iter().map(|v| (v.name.as_str(), v.causality)).collect();
    for (name, causality) in [
        ("omega_l_cmd", Causality::Input),
        ("omega_r_cmd", Causality::Input),
        ("F_l_cmd", Causality::Input),
        ("F_r_cmd", Causality::Input),
        ("actuation", Causality::Parameter),
        ("m", Causality::Parameter),
        ("I", Causality::Parameter),
        ("r", Causality::Parameter),
        ("l", Causality::Parameter),
        ("h", Causality::Parameter),
        ("b", Causality::Parameter),
        ("K", Causality::Parameter),
        ("c", Causality::Parameter),
        ("phi", Causality::Parameter),
        ("mu_l", Causality::Parameter),
        ("mu_t", Causality::Parameter),
        ("g", Causality::Parameter),
        ("x0", Causality::Parameter),
        ("y0", Causality::Parameter),
        ("theta0", Causality::Parameter),
        ("v0", Causality::Parameter),
        ("omega0", Causality::Parameter),
        ("x", Causality::Output),
        ("y", Causality::Output),
        ("theta", Causality::Output),
        ("v", Causality::Output),
        ("v_lat", Causality::Output),
        ("omega", Causality::Output),
        ("alpha", Causality::Output),
        ("beta", Causality::Output),
        ("u_icr", Causality::Output),
        ("sigma_l", Causality::Output),
        ("sigma_r", Causality::Output),
        ("F_l", Causality::Output),
        ("F_r", Causality::Output),
    ] {
        assert!(names.contains(&(name, causality)), "{name} ({causality:?}) missing");
    }
}

#[test]
fn table_1_defaults_are_the_start_values() {
    let md = fmi2::model_description::to_xml(&fmi2::description::model_description::<TrackedVehiclePlant>());
    for needle in [
        r#"name="m" valueReference"#,
        r#"start="3700""#,
        r#"start="0.67""#,
        r#"start="70000""#,
        r#"<Real unit="kg.m2" start="0" min="0" max="1000000000"/>"#,
        r#"copyright="Copyright (c) 2026 the tracked-vehicle-fmu contributors""#,
        r#"license="MIT OR Apache-2.0""#,
        r#"<Enumeration declaredType="Actuation" start="0"/>"#,
        r#"<Item name="sprocket_speed" value="0""#,
        r#"<Item name="force" value="1""#,
    ] {
        assert!(md.contains(needle), "{needle}");
    }
    // I = 0 derives the inertia: with Table 1 it is the 8081.4 kg m^2 of before, bit for bit
    let s = fresh();
    assert_eq!(s.params.vehicle.inertia.to_bits(), 8_081.416_666_666_667_f64.to_bits());
    assert_eq!(s.params, PlantParams::default());
}

/// Sets a Real variable by name through its declared setter, as `fmi2SetReal` does.
fn set(s: &mut TrackedVehiclePlant, name: &str, value: f64) {
    let vars = TrackedVehiclePlant::variables();
    let v = vars.iter().find(|v| v.name == name).unwrap_or_else(|| panic!("{name} missing"));
    match v.access {
        fmi2::variables::Access::Real { set: Some(set), .. } => set(s, value),
        _ => panic!("{name} is not a settable Real"),
    }
}

fn get(s: &TrackedVehiclePlant, name: &str) -> f64 {
    let vars = TrackedVehiclePlant::variables();
    let v = vars.iter().find(|v| v.name == name).unwrap_or_else(|| panic!("{name} missing"));
    match v.access {
        fmi2::variables::Access::Real { get, .. } => get(s),
        _ => panic!("{name} is not a Real"),
    }
}

#[test]
fn the_yaw_inertia_follows_m_l_b_unless_set() {
    let mut s = fresh();
    assert_eq!(get(&s, "I"), 0.0);
    set(&mut s, "m", 4440.0);
    let derived = 4440.0 * (5.0f64 * 5.0 + 1.1 * 1.1) / 12.0;
    assert_eq!(get(&s, "I_effective"), derived);
    set(&mut s, "l", 4.0); // in any order
    assert_eq!(get(&s, "I_effective"), 4440.0 * (16.0 + 1.21) / 12.0);
    set(&mut s, "I", 9000.0);
    assert_eq!(get(&s, "I_effective"), 9000.0);
    set(&mut s, "m", 3000.0);
    assert_eq!(get(&s, "I_effective"), 9000.0, "a set inertia is used as is");
    set(&mut s, "I", 0.0);
    assert_eq!(get(&s, "I_effective"), 3000.0 * (16.0 + 1.21) / 12.0);
    // below the accepted positive inertia (but not 0): refused at initialisation, naming I
    set(&mut s, "I", 1e-6);
    assert!(s.exit_initialization(0.0).unwrap_err().contains("yaw inertia I"));
}

/// Yaw rate after `t` s of a pure turning moment from rest (tractive forces, no friction).
fn yaw_rate_under_a_moment(edit: impl Fn(&mut TrackedVehiclePlant)) -> f64 {
    let mut s = fresh();
    s.actuation = ACTUATION_TRACTIVE_FORCES;
    s.cmd = Commands { omega_l: 0.0, omega_r: 0.0, f_l: 1e4, f_r: -1e4 };
    set(&mut s, "mu_t", 0.0);
    set(&mut s, "mu_l", 0.0);
    edit(&mut s);
    s.exit_initialization(0.0).unwrap();
    for k in 0..10 {
        s.do_step(k as f64 * 1e-3, 1e-3).unwrap();
    }
    s.update_outputs();
    s.out.planar.twist.omega
}

#[test]
fn a_heavier_vehicle_turns_slower_under_the_same_moment() {
    // omega(t) = (F_l - F_r) (b/2) t / I: the yaw acceleration scales with 1/I = 12/(m (l^2 + b^2))
    let light = yaw_rate_under_a_moment(|_| {});
    let heavy = yaw_rate_under_a_moment(|s| set(s, "m", 4440.0));
    let want = 2e4 * 0.55 * 0.01 / (3700.0 * (25.0 + 1.21) / 12.0);
    assert!((light - want).abs() < 1e-9 * want, "{light} vs {want}");
    assert!((heavy / light - 3700.0 / 4440.0).abs() < 1e-9, "{heavy} / {light}");
    let fixed = yaw_rate_under_a_moment(|s| {
        set(s, "I", 8_081.416_666_666_667);
        set(s, "m", 4440.0);
    });
    assert!((fixed - light).abs() < 1e-9 * light, "I set: the mass does not change it");
}

#[test]
fn sensor_variables_are_declared_with_their_dependencies() {
    let md = fmi2::description::model_description::<TrackedVehiclePlant>();
    let find = |name: &str| md.variables.iter().find(|v| v.name == name).unwrap_or_else(|| panic!("{name} missing"));
    let cmds: Vec<u32> =
        ["omega_l_cmd", "omega_r_cmd", "F_l_cmd", "F_r_cmd"].iter().map(|n| find(n).value_reference).collect();
    let states: Vec<u32> = crate::CONTINUOUS_STATES.iter().map(|c| find(c.state).value_reference).collect();
    assert_eq!(cmds.len(), 4);
    for name in ["acc1_x", "acc1_y", "acc2_x", "acc2_y", "acc3_x", "acc3_y", "enc_l", "enc_r", "gps_x", "gps_y"] {
        let v = find(name);
        assert_eq!(v.causality, Causality::Output, "{name}");
        // Read under the drive of the last step: no direct feedthrough; under Model Exchange a
        // function of the continuous states (which ones: tests/test_model_exchange.py probes them)
        let deps = v.output_dependencies.as_ref().unwrap_or_else(|| panic!("{name}: every known"));
        assert!(!deps.is_empty() && deps.iter().all(|d| states.contains(d)), "{name}: {deps:?}");
    }
    // Mean over the step by default; the description says what each value means.
    let point = find("acc_point_sample");
    assert_eq!(point.causality, Causality::Parameter);
    assert!(matches!(point.attributes, TypeAttributes::Boolean));
    assert_eq!(point.start, Some(StartValue::Boolean(false)));
    for needle in ["false", "true", "mean", "real IMU", "divided by its length", "point sample"] {
        assert!(point.description.contains(needle), "{needle}: {}", point.description);
    }
    assert!(!fresh().sensors.acc_point_sample);
    for name in [
        "acc_noise_std",
        "gps_noise_std",
        "gps_period",
        "enc_noise_std",
        "seed",
        "acc1_px",
        "acc1_py",
        "acc2_px",
        "acc2_py",
        "acc3_px",
        "acc3_py",
        "gps_px",
        "gps_py",
    ] {
        assert_eq!(find(name).causality, Causality::Parameter, "{name}");
    }
    let xml = fmi2::model_description::to_xml(&md);
    for needle in
        [r#"start="0.4330127018922193""#, r#"start="-0.4330127018922193""#, r#"start="-0.25""#, r#"unit="m/s2""#]
    {
        assert!(xml.contains(needle), "{needle}");
    }
}

fn initialised(f: impl Fn(&mut TrackedVehiclePlant)) -> Result<Harness<TrackedVehiclePlant>, String> {
    let mut s = fresh();
    f(&mut s);
    s.exit_initialization(0.0).map(|_| s)
}

#[test]
fn degenerate_accelerometer_geometry_is_rejected_at_initialization() {
    type Case = (fn(&mut TrackedVehiclePlant), &'static str);
    let cases: [Case; 3] = [
        (|s| s.sensors.mounting.acc_positions[1] = s.sensors.mounting.acc_positions[0], "coincide"),
        (|s| s.sensors.mounting.acc_positions = [[0.0, 0.0], [1.0, 0.0], [2.0, 0.0]], "collinear"),
        (|s| s.sensors.gps_period = -1.0, "gps_period"),
    ];
    for (f, what) in cases {
        let e = initialised(f).err().expect("must be rejected");
        assert!(e.contains(what) && (e.contains("acc") || e.contains("gps")), "{e}");
    }
    assert!(initialised(|_| {}).is_ok());
}

/// The sensor outputs (accelerometers, encoders) as bits.
fn sensor_bits(s: &TrackedVehiclePlant) -> ([[u64; 2]; 3], [u64; 2]) {
    (s.out.acc.map(|a| a.map(f64::to_bits)), s.out.enc.map(f64::to_bits))
}

/// Command sets that must not move the sensor outputs at a given instant: (actuation, commands).
const COMMANDS: [(i32, Commands); 4] = [
    (ACTUATION_SPROCKET_SPEEDS, Commands { omega_l: 17.0, omega_r: 13.0, f_l: 0.0, f_r: 0.0 }),
    (ACTUATION_SPROCKET_SPEEDS, Commands { omega_l: -30.0, omega_r: 4.0, f_l: 5e4, f_r: 0.0 }),
    (ACTUATION_TRACTIVE_FORCES, Commands { omega_l: 0.0, omega_r: 0.0, f_l: 1e5, f_r: -1e5 }),
    (ACTUATION_TRACTIVE_FORCES, Commands { omega_l: 9.0, omega_r: 9.0, f_l: 0.0, f_r: 0.0 }),
];

#[test]
fn sensor_readings_before_the_first_step_do_not_depend_on_the_commands() {
    for point in [false, true] {
        for (v0, omega0) in [(0.0, 0.0), (5.0, 0.7), (-2.0, -1.2)] {
            let mut s = fresh();
            s.initial.v0 = v0;
            s.initial.omega0 = omega0;
            s.sensors.acc_point_sample = point;
            // in initialization mode (no plant yet), then initialised but before the first step
            for initialised in [false, true] {
                if initialised {
                    s.exit_initialization(0.0).unwrap();
                }
                let mut first = None;
                for (actuation, cmd) in COMMANDS {
                    (s.actuation, s.cmd) = (actuation, cmd);
                    s.update_outputs();
                    let bits = sensor_bits(&s);
                    assert_eq!(*first.get_or_insert(bits), bits, "v0 {v0} omega0 {omega0} {cmd:?}");
                }
                // the initial twist held steady: a_i = (0, omega v0) - omega^2 r_i, enc = V_track / r
                let p = &s.params.vehicle;
                for (a, r) in s.out.acc.iter().zip(s.sensors.mounting.acc_positions.iter()) {
                    let want = [-omega0 * omega0 * r[0], omega0 * v0 - omega0 * omega0 * r[1]];
                    assert!((a[0] - want[0]).abs() < 1e-14 && (a[1] - want[1]).abs() < 1e-14, "{a:?} vs {want:?}");
                }
                let enc = [(v0 + 0.5 * p.b * omega0) / p.r, (v0 - 0.5 * p.b * omega0) / p.r];
                assert!((s.out.enc[0] - enc[0]).abs() < 1e-14 && (s.out.enc[1] - enc[1]).abs() < 1e-14);
            }
            // after a step, the readings are those of the step, whatever is commanded next
            s.cmd = COMMANDS[0].1;
            s.actuation = ACTUATION_SPROCKET_SPEEDS;
            s.do_step(0.0, 1e-3).unwrap();
            s.update_outputs();
            let after = sensor_bits(&s);
            assert_eq!(s.out.enc, [17.0, 13.0]);
            for (actuation, cmd) in COMMANDS {
                (s.actuation, s.cmd) = (actuation, cmd);
                s.update_outputs();
                assert_eq!(sensor_bits(&s), after, "{cmd:?}");
            }
        }
    }
}

#[test]
fn diagnostics_count_the_integrator_work_since_initialisation() {
    let md = fmi2::description::model_description::<TrackedVehiclePlant>();
    let names = [
        "diag_steps",
        "diag_rejections",
        "diag_newton_failures",
        "diag_newton_iterations",
        "diag_jacobian_evals",
        "diag_factorisations",
        "diag_rhs_evals",
    ];
    for name in names {
        let v = md.variables.iter().find(|v| v.name == name).unwrap_or_else(|| panic!("{name} missing"));
        assert_eq!(v.causality, Causality::Local, "{name}");
        assert!(matches!(v.attributes, TypeAttributes::Integer { .. }), "{name}: a count, without a unit");
        assert!(v.description.starts_with("Diagnostic"), "{name}");
    }
    let mut s = initialised(|s| {
        s.cmd.omega_l = 17.0;
        s.cmd.omega_r = 14.0;
    })
    .unwrap();
    assert_eq!(s.work, StepStats::default());
    for k in 0..100 {
        s.do_step(k as f64 * 1e-3, 1e-3).unwrap();
    }
    let w = s.work;
    assert!(w.steps >= 100 && w.newton_iterations >= 5 * w.steps, "{w:?}");
    assert!(w.rhs_evals >= w.newton_iterations && w.factorisations >= w.steps, "{w:?}");
    s.exit_initialization(0.0).unwrap();
    assert_eq!(s.work, StepStats::default(), "a new run counts from zero");
}

/// Category and message of every message the instances of `the_integrator_work_is_logged...` log.
static LOGGED: std::sync::Mutex<Vec<(String, String)>> = std::sync::Mutex::new(Vec::new());

/// A logger callback (see `fmi2/tests/abi/common.rs`: the layer never passes variadic arguments, so a
/// five-argument function is called correctly).
unsafe extern "C" fn collect(
    _env: fmi2::ctypes::fmi2ComponentEnvironment,
    _instance: fmi2::ctypes::fmi2String,
    _status: fmi2::ctypes::fmi2Status,
    category: fmi2::ctypes::fmi2String,
    message: fmi2::ctypes::fmi2String,
) {
    let text = |p: fmi2::ctypes::fmi2String| std::ffi::CStr::from_ptr(p).to_string_lossy().into_owned();
    LOGGED.lock().unwrap().push((text(category), text(message)));
}

#[test]
fn the_integrator_work_is_logged_at_debug_level() {
    use fmi2::ctypes::*;
    use fmi2::ffi::*;
    type Plain = unsafe extern "C" fn(fmi2ComponentEnvironment, fmi2String, fmi2Status, fmi2String, fmi2String);
    // SAFETY: see `collect`.
    let logger = unsafe { std::mem::transmute::<Plain, fmi2CallbackLogger>(collect as Plain) };
    let functions = fmi2CallbackFunctions {
        logger: Some(logger),
        allocate_memory: None,
        free_memory: None,
        step_finished: None,
        component_environment: std::ptr::null_mut(),
    };
    let written = fmi2::description::written::<TrackedVehiclePlant>();
    let guid = std::ffi::CString::new(written.as_ref().as_ref().unwrap().guid.clone()).unwrap();
    let category = [c"logIntegrator".as_ptr()];
    // SAFETY: valid arguments, as an importer passes them; the instance is freed at the end.
    unsafe {
        let c =
            instantiate::<TrackedVehiclePlant>(c"plant".as_ptr(), 1, guid.as_ptr(), std::ptr::null(), &functions, 0, 1);
        assert!(!c.is_null());
        assert_eq!(setup_experiment::<TrackedVehiclePlant>(c, 0, 0.0, 0.0, 0, 0.0), fmi2Status::OK);
        assert_eq!(enter_initialization_mode::<TrackedVehiclePlant>(c), fmi2Status::OK);
        assert_eq!(exit_initialization_mode::<TrackedVehiclePlant>(c), fmi2Status::OK);
        for k in 0..2 {
            assert_eq!(do_step::<TrackedVehiclePlant>(c, k as f64 * 1e-3, 1e-3, 1), fmi2Status::OK);
        }
        assert_eq!(set_debug_logging::<TrackedVehiclePlant>(c, 0, 1, category.as_ptr()), fmi2Status::OK);
        assert_eq!(do_step::<TrackedVehiclePlant>(c, 2e-3, 1e-3, 1), fmi2Status::OK);
        free_instance::<TrackedVehiclePlant>(c);
    }
    let logged = LOGGED.lock().unwrap();
    let steps: Vec<&str> = logged.iter().filter(|(c, _)| c == LOG_INTEGRATOR).map(|(_, m)| m.as_str()).collect();
    assert_eq!(steps.len(), 2, "one message per step while the category is on: {logged:#?}");
    assert!(steps[0].starts_with("step from t = 0 by 0.001 s: ") && steps[1].contains("t = 0.001"), "{steps:?}");
    for needle in ["internal steps", "rejected", "Newton iterations", "factorisations", "evaluations"] {
        assert!(steps[0].contains(needle), "{needle}: {}", steps[0]);
    }
}

#[test]
fn steps_produce_sensor_outputs_and_state_round_trips() {
    let mut s = initialised(|s| {
        s.cmd.omega_l = 17.0;
        s.cmd.omega_r = 14.0;
        s.sensors.gps_period = 0.1;
        s.sensors.gps_noise_std = 0.2;
        s.sensors.acc_noise_std = 0.05;
        s.sensors.seed = 4;
    })
    .unwrap();
    let mut t = 0.0;
    for _ in 0..500 {
        s.do_step(t, 1e-3).unwrap();
        t += 1e-3;
    }
    s.update_outputs();
    let plant = s.running.as_ref().unwrap();
    assert!((plant.state.time - 0.5).abs() < 1e-12);
    assert_eq!(plant.state.gps_hold.index, 5);
    let o = s.out;
    assert_eq!(o.gps_fixes, 6, "the fix of the start and those at 0.1 ... 0.5 s");
    assert_eq!(o.enc, [17.0, 14.0]);
    for x in o.acc.iter().flatten().chain(o.gps.iter()) {
        assert!(x.is_finite());
    }
    let mut copy = s.clone();
    for _ in 0..50 {
        s.do_step(t, 1e-3).unwrap();
        copy.do_step(t, 1e-3).unwrap();
        t += 1e-3;
    }
    s.update_outputs();
    copy.update_outputs();
    assert_eq!(s.out, copy.out);
}

#[test]
fn gps_fix_count_is_the_last_variable_before_the_state_derivatives_and_counts_the_fixes() {
    let md = fmi2::description::model_description::<TrackedVehiclePlant>();
    // (the six derivatives of Model Exchange were appended after it, so that its value reference stays)
    let n_der = crate::CONTINUOUS_STATES.len();
    let last = &md.variables[md.variables.len() - 1 - n_der];
    assert_eq!((last.name.as_str(), last.causality), ("gps_fix_count", Causality::Output));
    assert_eq!(last.variability, fmi2::model_description::Variability::Discrete);
    assert!(matches!(last.attributes, TypeAttributes::Integer { .. }));
    assert_eq!(last.output_dependencies, Some(vec![]));
    let vr = (md.variables.len() - 1 - n_der) as u32;
    let count = |s: &Harness<TrackedVehiclePlant>| match &TrackedVehiclePlant::variables()[vr as usize].access {
        fmi2::variables::Access::Integer { get, .. } => get(s),
        _ => unreachable!(),
    };
    // (gps_period, step, steps, the count after each step): 0.033 s is not a multiple of 10 ms
    for (period, h, counts) in [
        (0.0, 1e-3, &[2, 3, 4, 5][..]),
        (0.1, 0.03, &[1, 1, 1, 2, 2, 2, 3][..]),
        (0.033, 0.01, &[1, 1, 1, 2, 2, 2, 3, 3, 3, 4][..]),
    ] {
        let mut s = initialised(|s| s.sensors.gps_period = period).unwrap();
        s.update_outputs();
        assert_eq!(count(&s), 1, "the fix of the start");
        let mut t = 0.0;
        let mut gps = s.out.gps;
        for (k, &want) in counts.iter().enumerate() {
            s.do_step(t, h).unwrap();
            t += h;
            s.update_outputs();
            assert_eq!(count(&s), want, "period {period}, after step {k}");
            let fresh = count(&s) != if k == 0 { 1 } else { counts[k - 1] };
            assert_eq!(s.out.gps != gps, fresh, "period {period}, step {k}: the reading changes with the count");
            gps = s.out.gps;
        }
        // a step of length 0 takes no fix
        let before = count(&s);
        s.do_step(t, 0.0).unwrap();
        s.update_outputs();
        assert_eq!(count(&s), before, "period {period}");
    }
}

#[test]
fn exactly_the_terrain_parameters_are_tunable() {
    let md = fmi2::description::model_description::<TrackedVehiclePlant>();
    let tunable: Vec<&str> = md
        .variables
        .iter()
        .filter(|v| v.variability == fmi2::model_description::Variability::Tunable)
        .map(|v| v.name.as_str())
        .collect();
    assert_eq!(tunable, ["K", "c", "phi", "mu_l", "mu_t"]);
    for v in md.variables.iter().filter(|v| tunable.contains(&v.name.as_str())) {
        assert_eq!(v.causality, Causality::Parameter, "{}", v.name);
    }
}

#[test]
fn a_tunable_terrain_parameter_reaches_the_running_plant() {
    // coasting straight at 5 m/s: each track's resistance is mu_l W/2 (eq. 24)
    let mut s = initialised(|s| {
        s.actuation = ACTUATION_TRACTIVE_FORCES;
        s.initial.v0 = 5.0;
    })
    .unwrap();
    let mut t = 0.0;
    for _ in 0..10 {
        s.do_step(t, 1e-3).unwrap();
        t += 1e-3;
    }
    let before = s.model.clone();
    set(&mut s, "mu_l", 0.3);
    set(&mut s, "K", 0.05);
    s.retune(t, before).unwrap();
    let plant = s.running.as_ref().unwrap();
    assert_eq!((plant.params.terrain.mu_l, plant.params.terrain.k), (0.3, 0.05));
    assert_eq!(plant.params, s.params);
    s.validate_state().unwrap();
    s.update_outputs();
    assert_eq!((s.out.forces.r_l, s.out.forces.r_r), (0.3 * s.params.weight() / 2.0, 0.3 * s.params.weight() / 2.0));
    s.do_step(t, 1e-3).unwrap();

    // a value the plant's own checks refuse (the layer's range check bypassed): nothing changes
    let (model, plant) = (s.model.clone(), s.running.clone());
    set(&mut s, "phi", 1.57);
    let e = s.retune(t, model.clone()).unwrap_err();
    assert!(matches!(&e, ModelError::Error(m) if m.contains("terrain.phi")), "{e:?}");
    assert_eq!(s.params, model.params);
    assert_eq!(s.running, plant);
}
