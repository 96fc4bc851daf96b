//! Declarations shared by the vehicle FMUs.
//!
//! The plant and the controller expose the same vehicle and terrain
//! parameters under the same names and defaults, so that a
//! mismatch between the plant and the controller's model is set on purpose,
//! never by accident. They are declared once, here, with the accepted ranges
//! of `vehicle::params::bounds` as their min and max: the very ranges
//! `PlantParams::validate` checks, so the declaration and the validation
//! cannot drift apart.

use fmi2::Variable;
use vehicle::params::{bounds, resolve_inertia, Bounds};
use vehicle::PlantParams;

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

/// Start value of `I`: derive the inertia from `m`, `l` and `b`.
pub const INERTIA_DERIVED: f64 = 0.0;

/// A Real parameter bound to a field of the model's `PlantParams`, with the accepted range `$bounds`.
macro_rules! param {
    ($name:literal, $unit:expr, $bounds:expr, $desc:literal, $($field:ident).+) => {
        ranged(
            Variable::parameter(
                $name,
                $desc,
                $unit,
                |s: &M| s.plant_params().$($field).+,
                |s: &mut M, v| {
                    s.plant_params_mut().$($field).+ = v;
                    s.sync_inertia();
                },
            ),
            $bounds,
        )
    };
}

fn ranged<M>(v: Variable<M>, b: Bounds) -> Variable<M> {
    v.range(Some(b.min), Some(b.max))
}

/// The vehicle (Table 1), terrain (Table 1) and regularisation parameters,
/// with the names users wire against, and the calculated parameter
/// `I_effective`. Each is checked against its range at set time;
/// `PlantParams::validate` checks them again, as a whole, against the same ranges.
pub fn plant_parameters<M: HasPlantParams + 'static>() -> Vec<Variable<M>> {
    let m = Some("m");
    vec![
        param!("m", Some("kg"), bounds::M, "Vehicle mass (Table 1)", vehicle.m),
        ranged(
            Variable::parameter(
                "I",
                "Yaw moment of inertia about C. 0 (the default): derived from m, l and b as a uniform box over the footprint, m (l^2 + b^2)/12 (8081.4 kg m^2 with Table 1); any positive value (at least 1e-3) is used as is. I_effective shows the value in force",
                Some("kg.m2"),
                |s: &M| s.inertia_setting(),
                |s: &mut M, v| {
                    *s.inertia_setting_mut() = v;
                    s.sync_inertia();
                },
            ),
            Bounds { min: INERTIA_DERIVED, max: bounds::INERTIA.max },
        ),
        Variable::calculated_parameter(
            "I_effective",
            "Yaw moment of inertia in force: I if it is set (> 0), else m (l^2 + b^2)/12",
            Some("kg.m2"),
            |s: &M| s.plant_params().vehicle.inertia,
        ),
        param!("r", m, bounds::R, "Sprocket pitch radius (Table 1)", vehicle.r),
        param!("l", m, bounds::L, "Track contact length (Table 1)", vehicle.l),
        param!("h", m, bounds::H, "Track width (Table 1)", vehicle.h),
        param!("b", m, bounds::B, "Tread: distance between the track centre lines (Table 1)", vehicle.b),
        param!("K", m, bounds::K, "Soil shear deformation modulus (eq. 23, Table 1)", terrain.k),
        param!("c", Some("Pa"), bounds::C, "Apparent cohesion of the terrain (eq. 22, Table 1)", terrain.c),
        param!(
            "phi",
            Some("rad"),
            bounds::PHI,
            "Angle of internal shearing resistance (eq. 22, Table 1)",
            terrain.phi
        ),
        param!(
            "mu_l",
            None,
            bounds::MU_L,
            "Coefficient of longitudinal motion resistance (eq. 24, Table 1)",
            terrain.mu_l
        ),
        param!(
            "mu_t",
            None,
            bounds::MU_T,
            "Coefficient of lateral motion resistance (eqs. 25, 27, Table 1)",
            terrain.mu_t
        ),
        param!("g", Some("m/s2"), bounds::G, "Gravitational acceleration", terrain.g),
        param!(
            "v_eps",
            Some("m/s"),
            bounds::V_EPS,
            "Floor of the slip-ratio denominator, which keeps the slip defined at standstill",
            reg.v_eps
        ),
        param!(
            "v_fric",
            Some("m/s"),
            bounds::V_FRIC,
            "Half-width of the linear ramp that regularises Coulomb friction near zero velocity",
            reg.v_fric
        ),
    ]
}

/// Replaces the declared range of the shared parameter `name` by the narrower `b` (a model that
/// accepts less than the plant, such as the controller, which divides by `mu_t`).
pub fn narrow<M>(variables: &mut [Variable<M>], name: &str, b: Bounds) {
    let v = variables.iter_mut().find(|v| v.name == name).unwrap_or_else(|| panic!("no parameter '{name}'"));
    v.set_range(Some(b.min), Some(b.max));
}
