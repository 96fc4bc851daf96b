//! Declarations shared by the vehicle FMUs.
//!
//! The plant and the controller expose the same vehicle and terrain
//! parameters under the same names and defaults, so that a
//! mismatch between the plant and the controller's model is set on purpose,
//! never by accident. They are declared once, here.

use fmi2::Variable;
use vehicle::PlantParams;

/// A model that carries vehicle and terrain parameters.
pub trait HasPlantParams {
    fn plant_params(&self) -> &PlantParams;
    fn plant_params_mut(&mut self) -> &mut PlantParams;
}

const POSITIVE: Option<f64> = Some(0.0);
const NONE: Option<f64> = None;

/// A Real parameter bound to a field of the model's `PlantParams`.
macro_rules! param {
    ($name:literal, $unit:expr, $lo:expr, $hi:expr, $desc:literal, $($field:ident).+) => {
        Variable::parameter(
            $name,
            $desc,
            $unit,
            |s: &M| s.plant_params().$($field).+,
            |s: &mut M, v| s.plant_params_mut().$($field).+ = v,
        )
        .range($lo, $hi)
    };
}

/// The vehicle (Table 1), terrain (Table 1) and regularisation parameters,
/// with the names users wire against. Each is checked against its range at set
/// time; `PlantParams::validate` checks them as a whole.
pub fn plant_parameters<M: HasPlantParams + 'static>() -> Vec<Variable<M>> {
    let m = Some("m");
    vec![
        param!("m", Some("kg"), POSITIVE, NONE, "Vehicle mass (Table 1)", vehicle.m),
        param!(
            "I",
            Some("kg.m2"),
            POSITIVE,
            NONE,
            "Yaw moment of inertia about C (default: uniform box over the footprint, m (l^2 + b^2)/12)",
            vehicle.inertia
        ),
        param!("r", m, POSITIVE, NONE, "Sprocket pitch radius (Table 1)", vehicle.r),
        param!("l", m, POSITIVE, NONE, "Track contact length (Table 1)", vehicle.l),
        param!("h", m, POSITIVE, NONE, "Track width (Table 1)", vehicle.h),
        param!("b", m, POSITIVE, NONE, "Tread: distance between the track centre lines (Table 1)", vehicle.b),
        param!("K", m, POSITIVE, NONE, "Soil shear deformation modulus (eq. 23, Table 1)", terrain.k),
        param!("c", Some("Pa"), POSITIVE, NONE, "Apparent cohesion of the terrain (eq. 22, Table 1)", terrain.c),
        param!(
            "phi",
            Some("rad"),
            POSITIVE,
            Some(std::f64::consts::FRAC_PI_2),
            "Angle of internal shearing resistance (eq. 22, Table 1)",
            terrain.phi
        ),
        param!(
            "mu_l",
            None,
            POSITIVE,
            NONE,
            "Coefficient of longitudinal motion resistance (eq. 24, Table 1)",
            terrain.mu_l
        ),
        param!(
            "mu_t",
            None,
            POSITIVE,
            NONE,
            "Coefficient of lateral motion resistance (eqs. 25, 27, Table 1)",
            terrain.mu_t
        ),
        param!("g", Some("m/s2"), POSITIVE, NONE, "Gravitational acceleration", terrain.g),
        param!(
            "v_eps",
            Some("m/s"),
            POSITIVE,
            NONE,
            "Floor of the slip-ratio denominator, which keeps the slip defined at standstill",
            reg.v_eps
        ),
        param!(
            "v_fric",
            Some("m/s"),
            POSITIVE,
            NONE,
            "Half-width of the linear ramp that regularises Coulomb friction near zero velocity",
            reg.v_fric
        ),
    ]
}
