//! The units the variants may use, with their SI base-unit exponents for `UnitDefinitions`.
//!
//! A variable whose unit is not in [`UNITS`] fails [`crate::xml::validate`], so an unknown unit
//! stops `build-fmu` and the tests instead of being silently dropped.

/// One unit: its name as written in `unit="..."` and the exponents of
/// `factor * kg^kg * m^m * s^s * A^a * K^k * mol^mol * cd^cd * rad^rad`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Unit {
    pub name: &'static str,
    pub kg: i8,
    pub m: i8,
    pub s: i8,
    pub a: i8,
    pub k: i8,
    pub mol: i8,
    pub cd: i8,
    pub rad: i8,
    pub factor: f64,
}

const fn si(name: &'static str, kg: i8, m: i8, s: i8, a: i8, rad: i8) -> Unit {
    Unit {
        name,
        kg,
        m,
        s,
        a,
        k: 0,
        mol: 0,
        cd: 0,
        rad,
        factor: 1.0,
    }
}

/// Every unit known to the layer.
pub const UNITS: &[Unit] = &[
    // Dimensionless: declared, not omitted, so tools can tell it from a forgotten unit.
    si("1", 0, 0, 0, 0, 0),
    si("rad", 0, 0, 0, 0, 1),
    si("rad/s", 0, 0, -1, 0, 1),
    si("V", 1, 2, -3, -1, 0),
    si("A", 0, 0, 0, 1, 0),
    si("N.m", 1, 2, -2, 0, 0),
    si("m/s2", 0, 1, -2, 0, 0),
    si("m/s3", 0, 1, -3, 0, 0),
    si("kg", 1, 0, 0, 0, 0),
    si("m", 0, 1, 0, 0, 0),
    si("kg.m2", 1, 2, 0, 0, 0),
    si("N.m/A", 1, 2, -2, -1, 0),
    si("V.s/rad", 1, 2, -2, -1, -1),
    si("Ohm", 1, 2, -3, -2, 0),
    si("H", 1, 2, -2, -2, 0),
    si("N.m/rad", 1, 2, -2, 0, -1),
    si("N.m.s/rad", 1, 2, -1, 0, -1),
    si("s", 0, 0, 1, 0, 0),
    si("Hz", 0, 0, -1, 0, 0),
    si("V/rad", 1, 2, -3, -1, -1),
    si("1/s", 0, 0, -1, 0, 0),
    si("V.s2/rad", 1, 2, -1, -1, -1),
    si("rad/s2", 0, 0, -2, 0, 1),
    si("A/s", 0, 0, -1, 1, 0),
    // Noise power spectral densities (gyro: (rad/s)^2/Hz, accelerometer: (m/s2)^2/Hz).
    si("rad2/s", 0, 0, -1, 0, 2),
    si("m2/s3", 0, 2, -3, 0, 0),
    // The power bus.
    si("W", 1, 2, -3, 0, 0),
    si("J", 1, 2, -2, 0, 0),
    // The navigation's velocities.
    si("m/s", 0, 1, -1, 0, 0),
];

/// The unit called `name`, if the layer knows it.
pub fn lookup(name: &str) -> Option<&'static Unit> {
    UNITS.iter().find(|u| u.name == name)
}

impl Unit {
    /// The non-zero exponents as `(attribute, exponent)` pairs, in `BaseUnit` attribute order.
    pub fn exponents(&self) -> impl Iterator<Item = (&'static str, i8)> {
        [
            ("kg", self.kg),
            ("m", self.m),
            ("s", self.s),
            ("A", self.a),
            ("K", self.k),
            ("mol", self.mol),
            ("cd", self.cd),
            ("rad", self.rad),
        ]
        .into_iter()
        .filter(|&(_, e)| e != 0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_are_unique_and_dimensions_consistent() {
        for (i, u) in UNITS.iter().enumerate() {
            assert!(
                UNITS[i + 1..].iter().all(|v| v.name != u.name),
                "duplicate unit {}",
                u.name
            );
            assert!(u.factor > 0.0);
        }
        // V = W/A, Ohm = V/A, N.m/A = V.s/rad (motor constants): spot-check the table.
        let v = lookup("V").unwrap();
        let ohm = lookup("Ohm").unwrap();
        assert_eq!((ohm.kg, ohm.m, ohm.s, ohm.a), (v.kg, v.m, v.s, v.a - 1));
        let kt = lookup("N.m/A").unwrap();
        let ke = lookup("V.s/rad").unwrap();
        assert_eq!((kt.kg, kt.m, kt.s, kt.a), (ke.kg, ke.m, ke.s, ke.a));
        assert!(lookup("furlong").is_none());
    }
}
