//! The saved state of a micro simulation as plain named arrays (the checkpoint format of
//! every micro model and of the SDPD system), below both the SDPD engine and the micro
//! models. Re-exported as `crate::micro::model::ModelState`.

use crate::Result;

/// The complete state of a model as plain named arrays, for checkpoints: restoring it and
/// continuing must give bit-identical results to not stopping.
#[derive(Debug, Clone, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct ModelState {
    /// Model name (must match the model restoring it).
    pub model: String,
    /// Named f64 arrays.
    pub reals: Vec<(String, Vec<f64>)>,
    /// Named u64 arrays (counters, indices, RNG words).
    pub words: Vec<(String, Vec<u64>)>,
}

impl ModelState {
    /// Refuse a state saved by another model.
    pub fn expect_model(&self, name: &str) -> Result<()> {
        if self.model == name {
            Ok(())
        } else {
            Err(crate::Error::Io(format!(
                "cannot restore a `{}` state into model `{name}`",
                self.model
            )))
        }
    }

    /// Refuse the state if an array in `names` holds a value that is not finite (a saved
    /// state is checked before it is used).
    pub fn check_finite(&self, names: &[&str]) -> Result<()> {
        for name in names {
            let v = self.real(name)?;
            if let Some(k) = v.iter().position(|x| !x.is_finite()) {
                return Err(crate::Error::Io(format!(
                    "model state `{}`: `{name}`[{k}] = {} is not finite",
                    self.model, v[k]
                )));
            }
        }
        Ok(())
    }

    /// The f64 array called `name`.
    pub fn real(&self, name: &str) -> Result<&[f64]> {
        self.reals
            .iter()
            .find(|(n, _)| n == name)
            .map(|(_, v)| v.as_slice())
            .ok_or_else(|| crate::Error::Io(format!("model state `{}` lacks `{name}`", self.model)))
    }
    /// The state as bytes (little-endian, f64 bits exact): `LMS1`, the model name, then
    /// each named array as name, length, values. For checkpoints.
    pub fn to_bytes(&self) -> Vec<u8> {
        fn text(b: &mut Vec<u8>, s: &str) {
            b.extend((s.len() as u64).to_le_bytes());
            b.extend(s.as_bytes());
        }
        let mut b = b"LMS1".to_vec();
        text(&mut b, &self.model);
        b.extend((self.reals.len() as u64).to_le_bytes());
        for (name, v) in &self.reals {
            text(&mut b, name);
            b.extend((v.len() as u64).to_le_bytes());
            v.iter().for_each(|x| b.extend(x.to_le_bytes()));
        }
        b.extend((self.words.len() as u64).to_le_bytes());
        for (name, v) in &self.words {
            text(&mut b, name);
            b.extend((v.len() as u64).to_le_bytes());
            v.iter().for_each(|x| b.extend(x.to_le_bytes()));
        }
        b
    }

    /// Decode [`Self::to_bytes`]; a truncated or garbled buffer is an error, never a panic.
    pub fn from_bytes(bytes: &[u8]) -> Result<Self> {
        let mut c = Cursor { bytes, at: 0 };
        if c.take(4)? != b"LMS1" {
            return Err(Cursor::bad());
        }
        let mut st = ModelState {
            model: c.text()?,
            ..Default::default()
        };
        for _ in 0..c.count()? {
            let name = c.text()?;
            let v = c.words()?.into_iter().map(f64::from_bits).collect();
            st.reals.push((name, v));
        }
        for _ in 0..c.count()? {
            let name = c.text()?;
            st.words.push((name, c.words()?));
        }
        if c.at != bytes.len() {
            return Err(Cursor::bad());
        }
        Ok(st)
    }

    /// The u64 array called `name`.
    pub fn word(&self, name: &str) -> Result<&[u64]> {
        self.words
            .iter()
            .find(|(n, _)| n == name)
            .map(|(_, v)| v.as_slice())
            .ok_or_else(|| crate::Error::Io(format!("model state `{}` lacks `{name}`", self.model)))
    }
}

/// Reads [`ModelState::to_bytes`] back, refusing anything beyond the buffer.
struct Cursor<'a> {
    bytes: &'a [u8],
    at: usize,
}

impl<'a> Cursor<'a> {
    fn bad() -> crate::Error {
        crate::Error::Io("a saved micro state is truncated or garbled".into())
    }
    fn take(&mut self, n: usize) -> Result<&'a [u8]> {
        let end = self
            .at
            .checked_add(n)
            .filter(|&e| e <= self.bytes.len())
            .ok_or_else(Self::bad)?;
        let s = &self.bytes[self.at..end];
        self.at = end;
        Ok(s)
    }
    fn word(&mut self) -> Result<u64> {
        let b = self.take(8)?;
        Ok(u64::from_le_bytes(b.try_into().map_err(|_| Self::bad())?))
    }
    /// A length, which can never exceed the buffer (no huge allocation on garbage).
    fn count(&mut self) -> Result<usize> {
        let n = self.word()?;
        usize::try_from(n)
            .ok()
            .filter(|&n| n <= self.bytes.len())
            .ok_or_else(Self::bad)
    }
    fn text(&mut self) -> Result<String> {
        let n = self.count()?;
        String::from_utf8(self.take(n)?.to_vec()).map_err(|_| Self::bad())
    }
    fn words(&mut self) -> Result<Vec<u64>> {
        let n = self.count()?;
        (0..n).map(|_| self.word()).collect()
    }
}

/// Saved micro simulations: (macro particle id, state bytes).
pub type MicroStates = Vec<(u64, Vec<u8>)>;
