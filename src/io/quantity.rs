//! Case values given in the units of an experiment: `tensile.width = "5 mm"`,
//! `tensile.pull_speed = "0.01 mm/s"`, or the pull as a strain rate, `"0.002 1/s"` (V = rate
//! L0). Before the case is typed each such string becomes a model number through the case's
//! `[units]` (which must then give the units it needs), so the physics sees model numbers
//! only and the resolved case (`case.toml`, a checkpoint's identity) records them.

use crate::{Error, Result};
use toml::{Table, Value};

/// What a physical value measures.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Dim {
    /// A length [m].
    Length,
    /// A velocity [m/s], or a strain rate [1/s] over the gauge length.
    Velocity,
}

/// The keys that take a physical value, in the order they are resolved (`tensile.length`
/// before the pull speed that may be a strain rate over it).
pub const KEYS: [(&str, Dim); 3] = [
    ("tensile.width", Dim::Length),
    ("tensile.length", Dim::Length),
    ("tensile.pull_speed", Dim::Velocity),
];

/// Metres per length unit.
fn metres(unit: &str) -> Option<f64> {
    Some(match unit {
        "m" => 1.0,
        "cm" => 1e-2,
        "mm" => 1e-3,
        "um" | "µm" => 1e-6,
        "nm" => 1e-9,
        _ => return None,
    })
}

/// Seconds per time unit.
fn seconds(unit: &str) -> Option<f64> {
    Some(match unit {
        "s" => 1.0,
        "ms" => 1e-3,
        "min" => 60.0,
        "h" => 3600.0,
        _ => return None,
    })
}

/// `"5 mm"` as (5, "mm"); the space is optional (`"5mm"`).
fn split(text: &str) -> Option<(f64, &str)> {
    let text = text.trim();
    let (number, unit) = match text.split_once(char::is_whitespace) {
        Some(parts) => parts,
        None => text.split_at(text.find(|c: char| c.is_alphabetic() || c == '/')?),
    };
    Some((number.trim().parse::<f64>().ok()?, unit.trim()))
}

/// The model unit `units.<name>` of the case, or an error saying `key` needs it.
fn unit_of(table: &Table, name: &str, key: &str, text: &str) -> Result<f64> {
    let given = table
        .get("units")
        .and_then(|u| u.get(name))
        .and_then(|v| v.as_float().or_else(|| v.as_integer().map(|i| i as f64)));
    given.filter(|u| u.is_finite() && *u > 0.0).ok_or_else(|| {
        Error::case(
            key,
            format!(
                "`{text}` is a physical value, so the case must say what one model unit is: \
                 give units.{name} in [units] (SI per model unit), or give {key} as a model \
                 number"
            ),
        )
    })
}

/// One physical value of `key` as a model number (`l0` the resolved gauge length).
fn to_model(table: &Table, key: &str, dim: Dim, text: &str, l0: Option<f64>) -> Result<f64> {
    let bad = |why: &str| Error::case(key, format!("`{text}`: {why}"));
    let (x, unit) = split(text).ok_or_else(|| bad("expected a number and a unit, as \"5 mm\""))?;
    if !(x.is_finite() && x > 0.0) {
        return Err(bad("must be > 0"));
    }
    let length = |t: &Table| unit_of(t, "length", key, text);
    let time = |t: &Table| unit_of(t, "time", key, text);
    match (dim, unit.split_once('/')) {
        (Dim::Length, None) => {
            let m = metres(unit).ok_or_else(|| bad("not a length unit (m, cm, mm, um, nm)"))?;
            Ok(x * m / length(table)?)
        }
        (Dim::Velocity, Some(("1" | "", per))) => {
            let s = seconds(per).ok_or_else(|| bad("not a rate unit (1/s, 1/min)"))?;
            let l0 = l0.ok_or_else(|| bad("a strain rate needs tensile.length"))?;
            Ok(x / s * time(table)? * l0)
        }
        (Dim::Velocity, Some((len, per))) => {
            let m = metres(len).ok_or_else(|| bad("not a length unit before `/`"))?;
            let s = seconds(per).ok_or_else(|| bad("not a time unit after `/` (s, min, h)"))?;
            Ok(x * m / s / length(table)? * time(table)?)
        }
        _ => Err(bad(match dim {
            Dim::Length => "not a length (m, cm, mm, um, nm)",
            Dim::Velocity => "not a velocity (mm/s, m/min, ...) or a strain rate (1/s)",
        })),
    }
}

/// Replace every physical value of [`KEYS`] in `table` by its model number.
pub fn resolve(table: &mut Table) -> Result<()> {
    for (key, dim) in KEYS {
        let (section, name) = key.split_once('.').expect("dotted key");
        let text = match table.get(section).and_then(|s| s.get(name)) {
            Some(Value::String(t)) => t.clone(),
            _ => continue,
        };
        let l0 = table
            .get("tensile")
            .and_then(|t| t.get("length"))
            .and_then(|v| v.as_float().or_else(|| v.as_integer().map(|i| i as f64)));
        let model = to_model(table, key, dim, &text, l0)?;
        if let Some(Value::Table(s)) = table.get_mut(section) {
            s.insert(name.to_string(), Value::Float(model));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn case(tensile: &str) -> Table {
        let text = format!("[units]\nlength = 1e-3\ntime = 0.5\n[tensile]\n{tensile}\n");
        text.parse::<Table>().unwrap()
    }

    fn get(t: &Table, name: &str) -> f64 {
        t["tensile"][name].as_float().unwrap()
    }

    #[test]
    fn lengths_speeds_and_rates_become_model_numbers() {
        // 1 model length = 1 mm, 1 model time = 0.5 s.
        let mut t = case("width = \"5 mm\"\nlength = \"0.6 cm\"\npull_speed = \"0.01 mm/s\"");
        resolve(&mut t).unwrap();
        assert!((get(&t, "width") - 5.0).abs() < 1e-12);
        assert!((get(&t, "length") - 6.0).abs() < 1e-12);
        assert!((get(&t, "pull_speed") - 0.005).abs() < 1e-15);
        // A strain rate 0.002 1/s over L0 = 6 mm: V = 0.012 mm/s = 0.006 model.
        let mut t = case("length = \"6mm\"\npull_speed = \"0.002 1/s\"");
        resolve(&mut t).unwrap();
        assert!((get(&t, "pull_speed") - 0.006).abs() < 1e-15);
        let mut t = case("width = 2.0\npull_speed = \"0.6 mm/min\"");
        resolve(&mut t).unwrap();
        assert_eq!(get(&t, "width"), 2.0);
        assert!((get(&t, "pull_speed") - 0.005).abs() < 1e-15);
    }

    #[test]
    fn bad_physical_values_name_the_key_and_what_is_missing() {
        for (tensile, needle) in [
            ("width = \"5 furlong\"", "not a length"),
            ("width = \"-5 mm\"", "> 0"),
            ("width = \"mm\"", "a number and a unit"),
            ("pull_speed = \"1 mm\"", "not a velocity"),
            ("pull_speed = \"1 1/s\"", "needs tensile.length"),
            ("width = \"5 mm/s\"", "not a length"),
        ] {
            let e = resolve(&mut case(tensile)).unwrap_err().to_string();
            assert!(
                e.contains("tensile.") && e.contains(needle),
                "{tensile}: {e}"
            );
        }
        let mut t: Table = "[tensile]\nwidth = \"5 mm\"\n".parse().unwrap();
        let e = resolve(&mut t).unwrap_err().to_string();
        assert!(
            e.contains("tensile.width") && e.contains("units.length"),
            "{e}"
        );
    }
}
