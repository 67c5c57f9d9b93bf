//! Physical units of the model units: what one model length, time and stress unit is in
//! metres, seconds and pascals (the case's optional `[units]` table, see
//! [`crate::io::case::UnitsSpec`]). Each conversion returns `None` when a unit it needs is
//! not given, so a caller writes a physical column only when it can.
//!
//! Plain numbers in, plain numbers out: physics and output code use [`Units`] without
//! seeing TOML. Model to SI multiplies by the unit (divides for rates and frequencies);
//! the `*_model` inverses divide, so a round trip is exact to a rounding or two.

/// The SI value of one model unit of length [m], time [s] and stress [Pa]; `None`: not given.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Units {
    /// Metres per model length unit.
    pub length: Option<f64>,
    /// Seconds per model time unit.
    pub time: Option<f64>,
    /// Pascals per model stress unit.
    pub stress: Option<f64>,
}

impl Units {
    /// Whether no unit is given (the outputs stay in model units only).
    pub fn is_empty(&self) -> bool {
        self.length.is_none() && self.time.is_none() && self.stress.is_none()
    }

    /// A stress (or modulus) in Pa.
    pub fn stress_pa(&self, x: f64) -> Option<f64> {
        self.stress.map(|u| x * u)
    }

    /// A time in s.
    pub fn time_s(&self, t: f64) -> Option<f64> {
        self.time.map(|u| t * u)
    }

    /// An angular frequency in rad/s: omega_model / (s per model time).
    pub fn omega_rad_s(&self, w: f64) -> Option<f64> {
        self.time.map(|u| w / u)
    }

    /// A rate (strain rate, velocity gradient) in 1/s.
    pub fn rate_per_s(&self, r: f64) -> Option<f64> {
        self.time.map(|u| r / u)
    }

    /// A length in m.
    pub fn length_m(&self, x: f64) -> Option<f64> {
        self.length.map(|u| x * u)
    }

    /// A velocity in m/s: (m per model length) / (s per model time).
    pub fn velocity_m_s(&self, v: f64) -> Option<f64> {
        Some(v * self.length? / self.time?)
    }

    /// A stress in Pa back in model units.
    pub fn stress_model(&self, pa: f64) -> Option<f64> {
        self.stress.map(|u| pa / u)
    }

    /// A time in s back in model units.
    pub fn time_model(&self, s: f64) -> Option<f64> {
        self.time.map(|u| s / u)
    }

    /// An angular frequency in rad/s back in model units.
    pub fn omega_model(&self, w: f64) -> Option<f64> {
        self.time.map(|u| w * u)
    }

    /// A rate in 1/s back in model units.
    pub fn rate_model(&self, r: f64) -> Option<f64> {
        self.time.map(|u| r * u)
    }

    /// A length in m back in model units.
    pub fn length_model(&self, m: f64) -> Option<f64> {
        self.length.map(|u| m / u)
    }

    /// A velocity in m/s back in model units.
    pub fn velocity_model(&self, v: f64) -> Option<f64> {
        Some(v * self.time? / self.length?)
    }

    /// The given units as a JSON object (`length`, `time`, `stress`; absent ones left out),
    /// for `summary.json`.
    pub fn to_json(&self) -> serde_json::Value {
        let mut m = serde_json::Map::new();
        for (k, v) in [
            ("length", self.length),
            ("time", self.time),
            ("stress", self.stress),
        ] {
            if let Some(v) = v {
                m.insert(k.into(), serde_json::json!(v));
            }
        }
        serde_json::Value::Object(m)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rel(a: f64, b: f64) -> f64 {
        (a - b).abs() / b.abs().max(f64::MIN_POSITIVE)
    }

    const ALL: Units = Units {
        length: Some(2.5e-4),
        time: Some(3.7e-3),
        stress: Some(1.3e5),
    };

    /// Every conversion, model -> SI -> model, over values across many decades.
    #[test]
    fn every_conversion_round_trips_to_1e_12() {
        type Pair = (
            fn(&Units, f64) -> Option<f64>,
            fn(&Units, f64) -> Option<f64>,
        );
        let pairs: [(&str, Pair); 6] = [
            ("stress", (Units::stress_pa, Units::stress_model)),
            ("time", (Units::time_s, Units::time_model)),
            ("omega", (Units::omega_rad_s, Units::omega_model)),
            ("rate", (Units::rate_per_s, Units::rate_model)),
            ("length", (Units::length_m, Units::length_model)),
            ("velocity", (Units::velocity_m_s, Units::velocity_model)),
        ];
        let units = [
            ALL,
            Units {
                length: Some(1e-9),
                time: Some(1e6),
                stress: Some(1e-3),
            },
        ];
        for u in units {
            for (name, (to_si, back)) in pairs {
                for k in -12..=12 {
                    let x = -1.234_567_89 * 10f64.powi(k);
                    let si = to_si(&u, x).unwrap();
                    let again = back(&u, si).unwrap();
                    assert!(rel(again, x) <= 1e-12, "{name}: {x} -> {si} -> {again}");
                }
            }
        }
    }

    #[test]
    fn conversions_are_the_unit_as_written() {
        let u = ALL;
        assert_eq!(u.stress_pa(2.0), Some(2.0 * 1.3e5));
        assert_eq!(u.time_s(4.0), Some(4.0 * 3.7e-3));
        assert_eq!(u.omega_rad_s(10.0), Some(10.0 / 3.7e-3));
        assert_eq!(u.length_m(4.0), Some(4.0 * 2.5e-4));
        assert_eq!(u.velocity_m_s(0.5), Some(0.5 * 2.5e-4 / 3.7e-3));
        assert_eq!(u.rate_per_s(0.5), Some(0.5 / 3.7e-3));
    }

    #[test]
    fn a_missing_unit_gives_none() {
        let none = Units::default();
        assert!(none.is_empty());
        assert_eq!(none.stress_pa(1.0), None);
        assert_eq!(none.omega_rad_s(1.0), None);
        assert_eq!(none.to_json(), serde_json::json!({}));
        let only_length = Units {
            length: Some(1e-3),
            ..Units::default()
        };
        assert!(!only_length.is_empty());
        assert_eq!(only_length.velocity_m_s(1.0), None, "needs time too");
        assert_eq!(only_length.length_m(2.0), Some(2e-3));
        assert_eq!(only_length.to_json(), serde_json::json!({"length": 1e-3}));
        assert_eq!(
            ALL.to_json(),
            serde_json::json!({"length": 2.5e-4, "time": 3.7e-3, "stress": 1.3e5})
        );
    }
}
