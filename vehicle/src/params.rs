//! Vehicle, terrain and regularisation parameters (paper Table 1) and derived quantities.

use serde::{Deserialize, Serialize};

/// Moment of inertia (kg m^2) of a uniform box of mass `m` (kg) over an `l` x `b` footprint (m): `m (l^2 + b^2) / 12` (docs/model.md §2).
pub fn box_inertia(m: f64, l: f64, b: f64) -> f64 {
    m * (l * l + b * b) / 12.0
}

/// Vehicle design parameters (paper Table 1), SI units.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct VehicleParams {
    /// Mass m, kg.
    pub m: f64,
    /// Yaw moment of inertia I about the centre of mass C, kg m^2.
    pub inertia: f64,
    /// Sprocket pitch radius r, m.
    pub r: f64,
    /// Track contact length l, m.
    pub l: f64,
    /// Track width h, m.
    pub h: f64,
    /// Tread b (distance between the track centre lines), m.
    pub b: f64,
}

impl Default for VehicleParams {
    fn default() -> Self {
        let (m, l, b) = (3700.0, 5.0, 1.1);
        Self { m, inertia: box_inertia(m, l, b), r: 0.5, l, h: 0.3, b }
    }
}

/// Terrain parameters (paper Table 1), SI units.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct TerrainParams {
    /// Shear deformation modulus K, m.
    pub k: f64,
    /// Apparent cohesion c, Pa.
    pub c: f64,
    /// Angle of internal shearing resistance phi, rad.
    pub phi: f64,
    /// Longitudinal motion-resistance coefficient mu_l (eq. 24), dimensionless.
    pub mu_l: f64,
    /// Lateral friction coefficient mu_t (eqs. 25, 27), dimensionless.
    pub mu_t: f64,
    /// Gravitational acceleration g, m/s^2.
    pub g: f64,
}

impl Default for TerrainParams {
    fn default() -> Self {
        Self { k: 0.02, c: 70_000.0, phi: 0.67, mu_l: 0.6, mu_t: 0.8, g: 9.81 }
    }
}

/// Regularisation widths that make the model continuous at standstill (docs/model.md §5, §7).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Regularisation {
    /// Floor of the slip-ratio denominator, m/s.
    pub v_eps: f64,
    /// Half-width of the linear Coulomb ramp, m/s.
    pub v_fric: f64,
}

impl Default for Regularisation {
    fn default() -> Self {
        Self { v_eps: 0.01, v_fric: 0.01 }
    }
}

/// All parameters of the plant.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct PlantParams {
    pub vehicle: VehicleParams,
    pub terrain: TerrainParams,
    pub reg: Regularisation,
}

impl PlantParams {
    /// Vehicle weight W = m g, N.
    pub fn weight(&self) -> f64 {
        self.vehicle.m * self.terrain.g
    }

    /// Maximum tractive force per track F_m = h l c + (W/2) tan(phi), N (eq. 22).
    pub fn max_traction(&self) -> f64 {
        let v = &self.vehicle;
        let t = &self.terrain;
        v.h * v.l * t.c + 0.5 * self.weight() * t.phi.tan()
    }

    /// Radius of gyration L = sqrt(I/m), m (section 2.2).
    pub fn gyration_length(&self) -> f64 {
        (self.vehicle.inertia / self.vehicle.m).sqrt()
    }

    /// Checks every parameter against its accepted range ([`bounds`]); the error names the
    /// parameter and its range. The FMUs declare the same ranges as the variables' min and max.
    pub fn validate(&self) -> Result<(), String> {
        // The plant checks at every step: the values alone first (NaN fails every comparison), the
        // names only to report.
        let values = self.bounded_values();
        if values.iter().all(|(_, x, b)| b.contains(*x)) {
            return Ok(());
        }
        for (name, x, b) in values {
            if !b.contains(x) {
                return Err(format!("{name} = {x:?} must be in [{:?}, {:?}]", b.min, b.max));
            }
        }
        Ok(())
    }

    /// Every bounded parameter: (name in messages, value, accepted range).
    fn bounded_values(&self) -> [(&'static str, f64, Bounds); 14] {
        let v = &self.vehicle;
        let t = &self.terrain;
        let g = &self.reg;
        [
            ("vehicle.m (mass m, kg)", v.m, bounds::M),
            ("vehicle.inertia (yaw inertia I, kg m^2)", v.inertia, bounds::INERTIA),
            ("vehicle.r (sprocket radius r, m)", v.r, bounds::R),
            ("vehicle.l (contact length l, m)", v.l, bounds::L),
            ("vehicle.h (track width h, m)", v.h, bounds::H),
            ("vehicle.b (tread b, m)", v.b, bounds::B),
            ("terrain.k (shear deformation modulus K, m)", t.k, bounds::K),
            ("terrain.c (cohesion c, Pa)", t.c, bounds::C),
            ("terrain.phi (shearing angle phi, rad)", t.phi, bounds::PHI),
            ("terrain.mu_l (longitudinal resistance coefficient mu_l)", t.mu_l, bounds::MU_L),
            ("terrain.mu_t (lateral friction coefficient mu_t)", t.mu_t, bounds::MU_T),
            ("terrain.g (gravity g, m/s^2)", t.g, bounds::G),
            ("reg.v_eps (slip-ratio floor v_eps, m/s)", g.v_eps, bounds::V_EPS),
            ("reg.v_fric (Coulomb ramp half-width v_fric, m/s)", g.v_fric, bounds::V_FRIC),
        ]
    }
}

/// An accepted range, both ends included (as FMI's `min` and `max`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Bounds {
    pub min: f64,
    pub max: f64,
}

impl Bounds {
    /// Whether `x` lies in the range (false for NaN).
    pub fn contains(&self, x: f64) -> bool {
        x >= self.min && x <= self.max
    }
}

/// The accepted range of each parameter, declared once: [`PlantParams::validate`] checks against
/// these and the FMUs declare them as the variables' `min` and `max`. Physically generous, but
/// finite and away from zero where the model divides by the value, so that nothing accepted
/// overflows (every product and quotient of the model stays far inside f64).
pub mod bounds {
    use super::Bounds;

    const fn b(min: f64, max: f64) -> Bounds {
        Bounds { min, max }
    }

    /// m, kg: a small robot to a large mining machine.
    pub const M: Bounds = b(1.0, 1e6);
    /// I, kg m^2, once resolved (the FMUs' `I = 0` means "derive it from m, l and b").
    pub const INERTIA: Bounds = b(1e-3, 1e9);
    /// r, m.
    pub const R: Bounds = b(0.01, 10.0);
    /// l, m.
    pub const L: Bounds = b(0.1, 100.0);
    /// h, m.
    pub const H: Bounds = b(0.01, 10.0);
    /// b, m.
    pub const B: Bounds = b(0.1, 100.0);
    /// K, m.
    pub const K: Bounds = b(1e-4, 10.0);
    /// c, Pa.
    pub const C: Bounds = b(0.0, 1e7);
    /// phi, rad: below pi/2, where tan(phi) diverges.
    pub const PHI: Bounds = b(0.0, 1.5);
    /// mu_l.
    pub const MU_L: Bounds = b(0.0, 10.0);
    /// mu_t.
    pub const MU_T: Bounds = b(0.0, 10.0);
    /// g, m/s^2.
    pub const G: Bounds = b(0.1, 100.0);
    /// v_eps, m/s.
    pub const V_EPS: Bounds = b(1e-6, 10.0);
    /// v_fric, m/s.
    pub const V_FRIC: Bounds = b(1e-6, 10.0);
}

/// The yaw inertia in force for the setting `inertia` (kg m^2): the setting itself if it is not
/// zero, else the uniform box over the footprint, [`box_inertia`]`(m, l, b)` (docs/model.md §2).
pub fn resolve_inertia(inertia: f64, m: f64, l: f64, b: f64) -> f64 {
    if inertia == 0.0 {
        box_inertia(m, l, b)
    } else {
        inertia
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_table_1() {
        let p = PlantParams::default();
        assert_eq!(p.vehicle.m, 3700.0);
        assert_eq!(p.vehicle.r, 0.5);
        assert_eq!(p.vehicle.l, 5.0);
        assert_eq!(p.vehicle.h, 0.3);
        assert_eq!(p.vehicle.b, 1.1);
        assert!((p.vehicle.inertia - 8_081.416_666_666_667).abs() < 1e-9);
        assert_eq!(p.terrain, TerrainParams { k: 0.02, c: 70000.0, phi: 0.67, mu_l: 0.6, mu_t: 0.8, g: 9.81 });
        assert_eq!(p.reg, Regularisation { v_eps: 0.01, v_fric: 0.01 });
        assert!(p.validate().is_ok());
    }

    #[test]
    fn zero_inertia_means_the_box_of_m_l_b() {
        let d = VehicleParams::default();
        // the default is the derived value, bit for bit
        assert_eq!(resolve_inertia(0.0, d.m, d.l, d.b).to_bits(), d.inertia.to_bits());
        assert_eq!(resolve_inertia(0.0, 4440.0, 5.0, 1.1), 4440.0 * (25.0 + 1.21) / 12.0);
        assert_eq!(resolve_inertia(9000.0, 4440.0, 5.0, 1.1), 9000.0);
    }

    #[test]
    fn derived_quantities() {
        let p = PlantParams::default();
        let w = 3700.0 * 9.81;
        assert!((p.weight() - w).abs() < 1e-9);
        let fm = 0.3 * 5.0 * 70000.0 + w / 2.0 * 0.67f64.tan();
        assert!((p.max_traction() - fm).abs() < 1e-9);
        assert!((p.gyration_length() - (8_081.416_666_666_667_f64 / 3700.0).sqrt()).abs() < 1e-12);
    }

    #[test]
    fn validate_rejects_out_of_range() {
        type Edit = fn(&mut PlantParams);
        let cases: &[(Edit, &str)] = &[
            (|p| p.vehicle.m = 0.0, "vehicle.m"),
            (|p| p.vehicle.inertia = -1.0, "vehicle.inertia"),
            (|p| p.vehicle.r = f64::NAN, "vehicle.r"),
            (|p| p.vehicle.l = f64::INFINITY, "vehicle.l"),
            (|p| p.vehicle.h = 0.0, "vehicle.h"),
            (|p| p.vehicle.b = -0.1, "vehicle.b"),
            (|p| p.terrain.k = 0.0, "terrain.k"),
            (|p| p.terrain.g = 0.0, "terrain.g"),
            (|p| p.reg.v_eps = 0.0, "reg.v_eps"),
            (|p| p.reg.v_fric = -1.0, "reg.v_fric"),
            (|p| p.terrain.c = -1.0, "terrain.c"),
            (|p| p.terrain.mu_l = -0.1, "terrain.mu_l"),
            (|p| p.terrain.mu_t = f64::NAN, "terrain.mu_t"),
            (|p| p.terrain.phi = std::f64::consts::FRAC_PI_2, "terrain.phi"),
            (|p| p.terrain.phi = -0.1, "terrain.phi"),
        ];
        for (edit, name) in cases {
            let mut p = PlantParams::default();
            edit(&mut p);
            let e = p.validate().unwrap_err();
            assert!(e.contains(name), "{e} should name {name}");
        }
        for (edit, name) in [
            ((|p| p.vehicle.m = 1e308) as Edit, "vehicle.m"),
            (|p| p.vehicle.l = 5e-324, "vehicle.l"),
            (|p| p.terrain.k = 5e-324, "terrain.k"),
            (|p| p.terrain.g = 1e308, "terrain.g"),
            (|p| p.terrain.mu_t = 1e308, "terrain.mu_t"),
        ] {
            let mut p = PlantParams::default();
            edit(&mut p);
            assert!(p.validate().unwrap_err().contains(name), "{name}");
        }
        let mut p = PlantParams::default();
        p.terrain.c = 0.0;
        p.terrain.mu_l = 0.0;
        p.terrain.mu_t = 0.0;
        p.terrain.phi = 0.0;
        assert!(p.validate().is_ok());
    }
}
