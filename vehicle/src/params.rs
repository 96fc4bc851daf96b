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

    /// Checks every parameter is finite and in its physical range; the error names the parameter and its range.
    pub fn validate(&self) -> Result<(), String> {
        let v = &self.vehicle;
        let t = &self.terrain;
        let g = &self.reg;
        // The plant checks at every step: the values alone first (NaN fails every comparison), the
        // names only to report.
        let positive = |x: f64| x > 0.0 && x <= f64::MAX;
        let nonneg = |x: f64| (0.0..=f64::MAX).contains(&x);
        if positive(v.m)
            && positive(v.inertia)
            && positive(v.r)
            && positive(v.l)
            && positive(v.h)
            && positive(v.b)
            && positive(t.k)
            && positive(t.g)
            && positive(g.v_eps)
            && positive(g.v_fric)
            && nonneg(t.c)
            && nonneg(t.mu_l)
            && nonneg(t.mu_t)
            && t.phi >= 0.0
            && t.phi < std::f64::consts::FRAC_PI_2
        {
            return Ok(());
        }
        let positive = [
            ("vehicle.m (mass, kg)", v.m),
            ("vehicle.inertia (I, kg m^2)", v.inertia),
            ("vehicle.r (sprocket radius, m)", v.r),
            ("vehicle.l (contact length, m)", v.l),
            ("vehicle.h (track width, m)", v.h),
            ("vehicle.b (tread, m)", v.b),
            ("terrain.k (shear deformation modulus K, m)", t.k),
            ("terrain.g (gravity, m/s^2)", t.g),
            ("reg.v_eps (slip-ratio floor, m/s)", g.v_eps),
            ("reg.v_fric (Coulomb ramp half-width, m/s)", g.v_fric),
        ];
        for (name, x) in positive {
            if !(x.is_finite() && x > 0.0) {
                return Err(format!("{name} = {x} must be finite and > 0"));
            }
        }
        let nonneg = [
            ("terrain.c (cohesion, Pa)", t.c),
            ("terrain.mu_l (longitudinal resistance coefficient)", t.mu_l),
            ("terrain.mu_t (lateral friction coefficient)", t.mu_t),
        ];
        for (name, x) in nonneg {
            if !(x.is_finite() && x >= 0.0) {
                return Err(format!("{name} = {x} must be finite and >= 0"));
            }
        }
        if !(t.phi.is_finite() && t.phi >= 0.0 && t.phi < std::f64::consts::FRAC_PI_2) {
            return Err(format!("terrain.phi (shearing angle, rad) = {} must be in [0, pi/2)", t.phi));
        }
        Ok(())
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
        let mut p = PlantParams::default();
        p.terrain.c = 0.0;
        p.terrain.mu_l = 0.0;
        p.terrain.mu_t = 0.0;
        p.terrain.phi = 0.0;
        assert!(p.validate().is_ok());
    }
}
