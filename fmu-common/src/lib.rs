//! Declarations shared by the vehicle FMUs.
//!
//! A parameter that more than one FMU carries is declared once, here: its name, unit, accepted
//! range and description ([`RealParam`]), or a whole group of them bound to a struct the model
//! holds through a small accessor trait ([`HasPlantParams`], [`HasSensors`]). Each FMU binds the
//! declaration to its own storage; its start value is that storage's default, taken from the same
//! `Default` in every FMU. So a mismatch between the plant and the models the controller and the
//! estimator hold is set on purpose, never by accident.
//!
//! The vehicle and terrain parameters take their ranges from `vehicle::params::bounds`: the very
//! ranges `PlantParams::validate` checks, so the declaration and the validation cannot drift apart
//! (the controller and the estimator accept a narrower `mu_t`, see [`MU_T_DIVISOR`]).

mod binding;
mod sensors;

pub use binding::{model_info, AUTHOR, DEFAULT_EXPERIMENT};
pub use sensors::{acc_point_sample, sensor_figures, sensor_geometry, HasSensors};

use fmi2::Variable;
use vehicle::params::{bounds, resolve_inertia, Bounds};
use vehicle::PlantParams;

/// The declaration of one Real parameter, without its storage: what every FMU that carries the
/// parameter declares alike.
#[derive(Clone, Copy, Debug)]
pub struct RealParam {
    pub name: &'static str,
    pub unit: Option<&'static str>,
    /// Accepted range (the description's min and max, inclusive).
    pub bounds: Bounds,
    pub description: &'static str,
}

impl RealParam {
    /// A fixed Real parameter of model `M` with this declaration, read and written by `get`, `set`.
    pub fn bind<M>(&self, get: fn(&M) -> f64, set: fn(&mut M, f64)) -> Variable<M> {
        Variable::parameter(self.name, self.description, self.unit, get, set)
            .range(Some(self.bounds.min), Some(self.bounds.max))
    }
}

const fn real(name: &'static str, unit: Option<&'static str>, bounds: Bounds, description: &'static str) -> RealParam {
    RealParam { name, unit, bounds, description }
}

const METRE: Option<&str> = Some("m");

pub const MASS: RealParam = real("m", Some("kg"), bounds::M, "Vehicle mass (Table 1)");
pub const R: RealParam = real("r", METRE, bounds::R, "Sprocket pitch radius (Table 1)");
pub const L: RealParam = real("l", METRE, bounds::L, "Track contact length (Table 1)");
pub const H: RealParam = real("h", METRE, bounds::H, "Track width (Table 1)");
pub const B: RealParam = real("b", METRE, bounds::B, "Tread: distance between the track centre lines (Table 1)");
pub const K: RealParam = real("K", METRE, bounds::K, "Soil shear deformation modulus (eq. 23, Table 1)");
pub const C: RealParam = real("c", Some("Pa"), bounds::C, "Apparent cohesion of the terrain (eq. 22, Table 1)");
pub const PHI: RealParam =
    real("phi", Some("rad"), bounds::PHI, "Angle of internal shearing resistance (eq. 22, Table 1)");
pub const MU_L: RealParam =
    real("mu_l", None, bounds::MU_L, "Coefficient of longitudinal motion resistance (eq. 24, Table 1)");
pub const MU_T: RealParam = real(
    "mu_t",
    None,
    bounds::MU_T,
    "Coefficient of lateral motion resistance (eqs. 25, 27, Table 1); the controller and the estimator accept it from 1e-3 on, since the law's gain limit and the lateral aid divide by it",
);
/// `mu_t` as the controller and the estimator accept it: the same declaration from 1e-3 on (the
/// controller's law divides by the zero `a = 2 mu_t g / (l |omega|)` of the sliding vehicle, the
/// estimator's lateral aid by `2 mu_t g`), while the plant also takes a frictionless terrain.
pub const MU_T_DIVISOR: RealParam = RealParam { bounds: Bounds { min: 1e-3, max: bounds::MU_T.max }, ..MU_T };
pub const G: RealParam = real("g", Some("m/s2"), bounds::G, "Gravitational acceleration");
pub const V_EPS: RealParam = real(
    "v_eps",
    Some("m/s"),
    bounds::V_EPS,
    "Floor of the slip-ratio denominator, which keeps the slip defined at standstill",
);
pub const V_FRIC: RealParam = real(
    "v_fric",
    Some("m/s"),
    bounds::V_FRIC,
    "Half-width of the linear ramp that regularises Coulomb friction near zero velocity",
);

/// The initial heading, forward velocity and yaw rate (the plant's initial state, the estimator's
/// initial belief).
pub const THETA0: RealParam = real("theta0", Some("rad"), Bounds { min: -1e3, max: 1e3 }, "Initial heading");
pub const V0: RealParam = real("v0", Some("m/s"), Bounds { min: -100.0, max: 100.0 }, "Initial forward velocity");
pub const OMEGA0: RealParam = real("omega0", Some("rad/s"), Bounds { min: -100.0, max: 100.0 }, "Initial yaw rate");

/// Narrows the declared range of the shared parameter `decl.name` in `variables` to `decl.bounds`
/// (a model that accepts less than the plant, such as [`MU_T_DIVISOR`]). Panics if `decl` does
/// not narrow it, or names no variable of the list.
pub fn narrow<M>(variables: &mut [Variable<M>], decl: &RealParam) {
    let v =
        variables.iter_mut().find(|v| v.name == decl.name).unwrap_or_else(|| panic!("no parameter '{}'", decl.name));
    if let fmi2::variables::Access::Real { min, max, .. } = &v.access {
        let (lo, hi) = (min.unwrap_or(f64::NEG_INFINITY), max.unwrap_or(f64::INFINITY));
        assert!(lo <= decl.bounds.min && decl.bounds.max <= hi, "'{}': {:?} is not narrower", decl.name, decl.bounds);
    }
    v.set_range(Some(decl.bounds.min), Some(decl.bounds.max));
}

/// A model that carries vehicle and terrain parameters.
///
/// The yaw inertia is a setting of its own (parameter `I`): `0` means "derive it from `m`, `l`
/// and `b`", any positive value is used as is. `plant_params().vehicle.inertia` always holds the
/// inertia in force ([`HasPlantParams::sync_inertia`] keeps it so whenever a parameter is set).
pub trait HasPlantParams {
    fn plant_params(&self) -> &PlantParams;
    fn plant_params_mut(&mut self) -> &mut PlantParams;
    /// The value of parameter `I` as set (0: derived).
    fn inertia_setting(&self) -> f64;
    fn inertia_setting_mut(&mut self) -> &mut f64;

    /// Sets `plant_params().vehicle.inertia` to the inertia in force for the current settings.
    fn sync_inertia(&mut self) {
        let setting = self.inertia_setting();
        let v = &mut self.plant_params_mut().vehicle;
        v.inertia = resolve_inertia(setting, v.m, v.l, v.b);
    }
}

/// The values of parameter `I` beyond its declared range [0, 1e9] that are refused where they are
/// set: a positive inertia below `bounds::INERTIA.min` (the description's range cannot exclude
/// them, since 0 means "derived"; `PlantParams::validate` would refuse them only at
/// `fmi2ExitInitializationMode`, and the controller's law divides by sqrt(I/m) before that).
fn inertia_setting(i: f64) -> Result<(), String> {
    if i == INERTIA_DERIVED || i >= bounds::INERTIA.min {
        Ok(())
    } else {
        Err(format!(
            "a positive yaw inertia I must be at least {:e} kg m^2 (0 derives it from m, l and b)",
            bounds::INERTIA.min
        ))
    }
}

/// Start value of `I`: derive the inertia from `m`, `l` and `b`.
pub const INERTIA_DERIVED: f64 = 0.0;

/// The parameter declared by `$decl` bound to a field of the model's `PlantParams`.
macro_rules! param {
    ($decl:expr, $($field:ident).+) => {
        $decl.bind(
            |s: &M| s.plant_params().$($field).+,
            |s: &mut M, v| {
                s.plant_params_mut().$($field).+ = v;
                s.sync_inertia();
            },
        )
    };
}

/// The vehicle (Table 1), terrain (Table 1) and regularisation parameters,
/// with the names users wire against, and the calculated parameter
/// `I_effective`. Each is checked against its range at set time;
/// `PlantParams::validate` checks them again, as a whole, against the ranges of `bounds`.
pub fn plant_parameters<M: HasPlantParams + 'static>() -> Vec<Variable<M>> {
    vec![
        param!(MASS, vehicle.m),
        Variable::parameter(
            "I",
            "Yaw moment of inertia about C. 0 (the default): derived from m, l and b as a uniform box over the footprint, m (l^2 + b^2)/12 (8081.4 kg m^2 with Table 1); any positive value (at least 1e-3) is used as is. I_effective shows the value in force",
            Some("kg.m2"),
            |s: &M| s.inertia_setting(),
            |s: &mut M, v| {
                *s.inertia_setting_mut() = v;
                s.sync_inertia();
            },
        )
        .range(Some(INERTIA_DERIVED), Some(bounds::INERTIA.max))
        .accepting(inertia_setting),
        Variable::calculated_parameter(
            "I_effective",
            "Yaw moment of inertia in force: I if it is set (> 0), else m (l^2 + b^2)/12",
            Some("kg.m2"),
            |s: &M| s.plant_params().vehicle.inertia,
        ),
        param!(R, vehicle.r),
        param!(L, vehicle.l),
        param!(H, vehicle.h),
        param!(B, vehicle.b),
        param!(K, terrain.k),
        param!(C, terrain.c),
        param!(PHI, terrain.phi),
        param!(MU_L, terrain.mu_l),
        param!(MU_T, terrain.mu_t),
        param!(G, terrain.g),
        param!(V_EPS, reg.v_eps),
        param!(V_FRIC, reg.v_fric),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;
    use vehicle::SensorParams;

    /// A model that carries every shared group, as the plant does.
    struct Both {
        params: PlantParams,
        inertia: f64,
        sensors: SensorParams,
    }

    impl HasPlantParams for Both {
        fn plant_params(&self) -> &PlantParams {
            &self.params
        }
        fn plant_params_mut(&mut self) -> &mut PlantParams {
            &mut self.params
        }
        fn inertia_setting(&self) -> f64 {
            self.inertia
        }
        fn inertia_setting_mut(&mut self) -> &mut f64 {
            &mut self.inertia
        }
    }

    impl HasSensors for Both {
        fn sensors(&self) -> &SensorParams {
            &self.sensors
        }
        fn sensors_mut(&mut self) -> &mut SensorParams {
            &mut self.sensors
        }
    }

    #[test]
    fn every_shared_declaration_has_one_name_and_a_range_that_holds_its_default() {
        let mut vars = plant_parameters::<Both>();
        vars.extend(sensor_geometry::<Both>());
        vars.extend(sensor_figures::<Both>());
        vars.push(acc_point_sample::<Both>());
        let both = Both { params: PlantParams::default(), inertia: INERTIA_DERIVED, sensors: SensorParams::default() };
        let mut names: Vec<&str> = vars.iter().map(|v| v.name).collect();
        names.sort_unstable();
        let n = names.len();
        names.dedup();
        assert_eq!(names.len(), n, "a name declared twice");
        for v in &vars {
            if let fmi2::variables::Access::Real { min, max, get, .. } = &v.access {
                let x = get(&both);
                let (lo, hi) = (min.unwrap_or(f64::NEG_INFINITY), max.unwrap_or(f64::INFINITY));
                assert!(lo <= x && x <= hi, "{} = {x}", v.name);
            }
        }
        for p in [THETA0, V0, OMEGA0, MU_T] {
            assert!(p.bounds.min < p.bounds.max, "{}", p.name);
        }
        // mu_t for the controller and the estimator: narrower than the plant's, never wider
        const { assert!(MU_T_DIVISOR.bounds.min > MU_T.bounds.min && MU_T_DIVISOR.bounds.max == MU_T.bounds.max) };
    }

    #[test]
    fn a_positive_inertia_below_the_minimum_is_refused_where_it_is_set() {
        let vars = plant_parameters::<Both>();
        let i = vars.iter().find(|v| v.name == "I").unwrap();
        let check = i.accepts.expect("I has a check beyond its range");
        for ok in [INERTIA_DERIVED, bounds::INERTIA.min, 8081.4, bounds::INERTIA.max] {
            assert_eq!(check(ok), Ok(()), "{ok}");
        }
        for bad in [5e-324, 1e-6, 0.999e-3] {
            assert!(check(bad).unwrap_err().contains("at least 1e-3"), "{bad}");
        }
    }

    #[test]
    fn a_bound_parameter_writes_the_group_through_the_accessor() {
        let vars = sensor_geometry::<Both>();
        let mut both = Both { params: PlantParams::default(), inertia: 0.0, sensors: SensorParams::default() };
        for (i, v) in vars.iter().enumerate() {
            let fmi2::variables::Access::Real { set: Some(set), .. } = &v.access else { panic!("{}", v.name) };
            set(&mut both, i as f64);
        }
        assert_eq!(both.sensors.mounting.acc_positions, [[0.0, 1.0], [2.0, 3.0], [4.0, 5.0]]);
        assert_eq!(both.sensors.mounting.gps_lever_arm, [6.0, 7.0]);
    }
}
