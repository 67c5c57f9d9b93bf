//! The case-key schema: what `#[derive(Keys)]` and `#[derive(Choice)]` (crate
//! `lhmm-derive`) generate for the structs of `io::case`. Each key's type, default,
//! allowed range and doc are read from its field, so the reference (`lhmm-mpi --keys`),
//! the raw-table check and the range validation cannot disagree.
//!
//! A leaf below the physics: it knows TOML text and key paths, not what the keys mean.

use crate::{Error, Result};

/// The TOML type a key takes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum KeyType {
    /// A number (TOML integer or float), stored as `f64`.
    Float,
    /// A non-negative TOML integer.
    UInt,
    /// `true` or `false`.
    Bool,
    /// A string naming one of a fixed set of choices.
    Choice(&'static [&'static str]),
    /// Free text (a path, a name).
    Str,
    /// An array of non-negative integers.
    UIntArray,
    /// An array of numbers, stored as `f64`.
    FloatArray,
    /// An array of arrays of numbers (a D x D matrix, row by row).
    Matrix,
}

impl KeyType {
    /// How the type is written in the reference.
    pub fn name(&self) -> &'static str {
        match self {
            KeyType::Float => "float",
            KeyType::UInt => "integer",
            KeyType::Bool => "bool",
            KeyType::Choice(_) | KeyType::Str => "string",
            KeyType::UIntArray => "array of integers",
            KeyType::FloatArray => "array of floats",
            KeyType::Matrix => "D x D array of floats",
        }
    }
}

/// One key of the case file.
#[derive(Debug, Clone)]
pub struct KeyDoc {
    /// Dotted path; entries of an array of tables are written `flow.segments[].duration`.
    pub path: String,
    /// Its TOML type.
    pub ty: KeyType,
    /// The default as TOML text; `None` if the key is required or optional without default.
    pub default: Option<String>,
    /// Whether the key must be given.
    pub required: bool,
    /// Allowed values, as a user reads them (the range, then what other keys constrain).
    pub allowed: String,
    /// The range every value is checked against (`Bounds::NONE` if only its type is).
    pub range: Bounds,
    /// What the key means: the doc comment of its field.
    pub doc: &'static str,
}

/// A table (section) of the case file.
#[derive(Debug, Clone)]
pub struct SectionDoc {
    /// Dotted path of the table; `flow.segments[]` is an array of tables.
    pub path: String,
    /// Whether the table must be present.
    pub required: bool,
    /// Whether it is an array of tables (`[[flow.segments]]`).
    pub array: bool,
    /// What the table holds: the doc comment of the field that holds it.
    pub doc: &'static str,
}

/// Every key and table, in declaration order.
#[derive(Debug, Clone, Default)]
pub struct Schema {
    /// The tables.
    pub sections: Vec<SectionDoc>,
    /// The keys.
    pub keys: Vec<KeyDoc>,
}

impl Schema {
    /// The schema of the table type `T` at the top level.
    pub fn of<T: Keys>() -> Schema {
        let mut s = Schema::default();
        T::describe("", &mut s);
        s
    }

    /// Add a key.
    pub fn key(&mut self, k: KeyDoc) {
        self.keys.push(k);
    }

    /// Add a table.
    pub fn section(&mut self, path: &str, doc: &'static str, required: bool, array: bool) {
        self.sections.push(SectionDoc {
            path: path.to_string(),
            required,
            array,
            doc,
        });
    }
}

/// A table of the case file (derived with `#[derive(Keys)]`).
pub trait Keys {
    /// Add this table's keys and sub-tables, under the dotted `path`, to `out`.
    fn describe(path: &str, out: &mut Schema);
    /// Check every declared range; `path` is the table's path as the user sees it.
    fn check(&self, path: &str) -> Result<()>;
}

/// A key's value type.
pub trait Leaf {
    /// Its TOML type.
    const TYPE: KeyType;
    /// Check the value (finite, within `b`); `key` names it in the error.
    fn check(&self, key: &str, b: &Bounds) -> Result<()>;
}

/// An allowed range, as written in `#[key(range = "...")]`.
#[derive(Debug, Clone, Copy)]
pub struct Bounds {
    /// Lower bound and whether it is excluded.
    pub lo: Option<(f64, bool)>,
    /// Upper bound and whether it is excluded.
    pub hi: Option<(f64, bool)>,
    /// The range as written: `> 0`, `(0, 1]`, `1 to 12`.
    pub text: &'static str,
}

impl Bounds {
    /// No range (a float is still checked to be finite).
    pub const NONE: Bounds = Bounds {
        lo: None,
        hi: None,
        text: "",
    };

    fn holds(&self, v: f64) -> bool {
        let lo = self
            .lo
            .is_none_or(|(a, open)| if open { v > a } else { v >= a });
        let hi = self
            .hi
            .is_none_or(|(b, open)| if open { v < b } else { v <= b });
        lo && hi
    }

    /// The range in an error: `> 0`, `in (0, 1]`, `between 1 and 12`.
    fn phrase(&self) -> String {
        let t = self.text;
        if let Some((a, b)) = t.split_once(" to ") {
            format!("between {a} and {b}")
        } else if t.starts_with('(') || t.starts_with('[') {
            format!("in {t}")
        } else {
            t.to_string()
        }
    }

    fn check(&self, key: &str, v: f64, shown: &dyn std::fmt::Display) -> Result<()> {
        if self.holds(v) {
            Ok(())
        } else {
            Err(Error::case(
                key,
                format!("must be {}, got {shown}", self.phrase()),
            ))
        }
    }
}

impl Leaf for f64 {
    const TYPE: KeyType = KeyType::Float;
    fn check(&self, key: &str, b: &Bounds) -> Result<()> {
        if !self.is_finite() {
            return Err(Error::case(
                key,
                format!("must be a finite number, got {self}"),
            ));
        }
        b.check(key, *self, self)
    }
}

macro_rules! uint_leaf {
    ($($t:ty),*) => {$(
        impl Leaf for $t {
            const TYPE: KeyType = KeyType::UInt;
            fn check(&self, key: &str, b: &Bounds) -> Result<()> {
                b.check(key, *self as f64, self)
            }
        }
    )*};
}
uint_leaf!(u64, usize);

impl Leaf for bool {
    const TYPE: KeyType = KeyType::Bool;
    fn check(&self, _: &str, _: &Bounds) -> Result<()> {
        Ok(())
    }
}

impl Leaf for String {
    const TYPE: KeyType = KeyType::Str;
    fn check(&self, _: &str, _: &Bounds) -> Result<()> {
        Ok(())
    }
}

impl<T: Leaf> Leaf for Option<T> {
    const TYPE: KeyType = T::TYPE;
    fn check(&self, key: &str, b: &Bounds) -> Result<()> {
        self.as_ref().map_or(Ok(()), |v| v.check(key, b))
    }
}

/// Arrays: every entry within the range, named `key[i]`.
fn check_each<T: Leaf>(items: &[T], key: &str, b: &Bounds) -> Result<()> {
    items
        .iter()
        .enumerate()
        .try_for_each(|(i, v)| v.check(&format!("{key}[{i}]"), b))
}

impl Leaf for Vec<f64> {
    const TYPE: KeyType = KeyType::FloatArray;
    fn check(&self, key: &str, b: &Bounds) -> Result<()> {
        check_each(self, key, b)
    }
}

impl Leaf for Vec<usize> {
    const TYPE: KeyType = KeyType::UIntArray;
    fn check(&self, key: &str, b: &Bounds) -> Result<()> {
        check_each(self, key, b)
    }
}

impl Leaf for Vec<u64> {
    const TYPE: KeyType = KeyType::UIntArray;
    fn check(&self, key: &str, b: &Bounds) -> Result<()> {
        check_each(self, key, b)
    }
}

impl Leaf for Vec<Vec<f64>> {
    const TYPE: KeyType = KeyType::Matrix;
    fn check(&self, key: &str, b: &Bounds) -> Result<()> {
        check_each(self, key, b)
    }
}

/// `path.key`, or `key` at the top level.
pub fn join(path: &str, key: &str) -> String {
    if path.is_empty() {
        key.to_string()
    } else {
        format!("{path}.{key}")
    }
}

/// A default value as TOML text (`None` for an absent optional value).
pub fn toml_text<T: serde::Serialize>(v: &T) -> Option<String> {
    toml::Value::try_from(v).ok().map(|v| v.to_string())
}

/// The allowed values of a key as the reference shows them: its range (or, without one,
/// what its type allows), then `note`, what other keys constrain.
pub fn allowed(ty: KeyType, b: &Bounds, note: Option<&str>) -> String {
    let array = matches!(ty, KeyType::FloatArray | KeyType::UIntArray);
    let base = if !b.text.is_empty() {
        format!("{}{}", if array { "each " } else { "" }, b.text)
    } else {
        match ty {
            KeyType::Choice(names) => names
                .iter()
                .map(|n| format!("`{n}`"))
                .collect::<Vec<_>>()
                .join(", "),
            KeyType::Bool => "`true`, `false`".into(),
            KeyType::Float | KeyType::FloatArray | KeyType::Matrix => "finite".into(),
            KeyType::UInt | KeyType::UIntArray => "any integer >= 0".into(),
            KeyType::Str => "any text".into(),
        }
    };
    // "any text" / "any integer" says nothing a note does not say better.
    let uninformative =
        b.text.is_empty() && matches!(ty, KeyType::Str | KeyType::UInt | KeyType::UIntArray);
    match note {
        Some(n) if uninformative => n.to_string(),
        Some(n) => format!("{base}; {n}"),
        None => base,
    }
}
