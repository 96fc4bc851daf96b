//! SI unit definitions (`UnitDefinitions/Unit/BaseUnit`).

/// Exponents of the SI base units (and `rad`), with factor and offset.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct BaseUnit {
    pub kg: i32,
    pub m: i32,
    pub s: i32,
    pub a: i32,
    pub k: i32,
    pub mol: i32,
    pub cd: i32,
    pub rad: i32,
}

/// One unit definition.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Unit {
    pub name: &'static str,
    pub base: BaseUnit,
}

const fn unit(name: &'static str, kg: i32, m: i32, s: i32, rad: i32) -> Unit {
    Unit { name, base: BaseUnit { kg, m, s, a: 0, k: 0, mol: 0, cd: 0, rad } }
}

/// Every unit the models may name: (name, kg, m, s, rad exponents).
const UNITS: &[Unit] = &[
    unit("s", 0, 0, 1, 0),
    unit("1/s", 0, 0, -1, 0),
    unit("m", 0, 1, 0, 0),
    unit("kg", 1, 0, 0, 0),
    unit("rad", 0, 0, 0, 1),
    unit("m/s", 0, 1, -1, 0),
    unit("m/s2", 0, 1, -2, 0),
    unit("rad/s", 0, 0, -1, 1),
    unit("rad/s2", 0, 0, -2, 1),
    unit("N", 1, 1, -2, 0),
    unit("N.m", 1, 2, -2, 0),
    unit("J", 1, 2, -2, 0),
    unit("Pa", 1, -1, -2, 0),
    unit("kg.m2", 1, 2, 0, 0),
    unit("m2", 0, 2, 0, 0),
    unit("m.rad", 0, 1, 0, 1),
];

/// The definition of a unit name used by the models, or `None` if unknown.
///
/// Names follow the FMI/Modelica convention (`m/s2`, `kg.m2`, `N.m`).
pub fn si_unit(name: &str) -> Option<Unit> {
    UNITS.iter().find(|u| u.name == name).copied()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn derived_units_are_consistent_with_their_names() {
        // N = kg m s^-2; N.m = N * m; Pa = N / m^2.
        let n = si_unit("N").unwrap().base;
        let nm = si_unit("N.m").unwrap().base;
        let pa = si_unit("Pa").unwrap().base;
        assert_eq!((n.kg, n.m, n.s), (1, 1, -2));
        assert_eq!((nm.kg, nm.m, nm.s), (n.kg, n.m + 1, n.s));
        assert_eq!((pa.kg, pa.m, pa.s), (n.kg, n.m - 2, n.s));
        assert_eq!(si_unit("rad/s").unwrap().base.rad, 1);
        assert!(si_unit("furlong").is_none());
    }
}
