//! `adaptive`: a macro particle's polymer stress from a cheap linear-viscoelastic surrogate
//! ([`crate::micro::maxwell`], fitted to the full model's own SAOS curve) until the particle
//! is deformed enough for the nonlinear response to matter, then from its full micro
//! simulation, which is only created at that moment.
//!
//! **Rule** ([`SwitchRule`]): with D = sym(L') the micro rate of strain, the equivalent rate
//! is sqrt(2 D:D) (the shear rate in simple shear, 2 eps_dot in planar extension) and the
//! accumulated strain is its time integral. A span is advanced by the full model (created
//! at its start) when the strain accumulated by its end would exceed `strain`, or when its
//! rate exceeds `rate`; from then on always (the switch is one-way). So a particle whose
//! accumulated strain stays at or below `strain` and whose rate stays at or below `rate`
//! never creates its micro simulation.
//!
//! **Hand-over** (Boltzmann superposition): at the switch the fresh micro box starts at rest
//! and the surrogate's modes [`fade`](crate::micro::maxwell::Maxwell::fade): they keep
//! convecting and relaxing without a source, and their stress, the memory of the strain
//! before the switch, is added to the box's stress. In the linear regime the sum is the
//! stress of the whole history, so the stress passed up is continuous at the switch
//! instead of dropping to that of a box at rest.
//!
//! Thresholds come in macro units in cases (`coupling.adaptive`); the micro ones are those
//! divided by tau_m (L' = dev(L)/tau_m).

use crate::geometry::Matrix;
use crate::micro::maxwell::Maxwell;
use crate::micro::model::{BoxSnapshot, MicroModel, ModelState, StressAverage, SwitchStatus};
use crate::{Error, Result};
use std::sync::Arc;

/// Creates the full model of a macro particle from (seed, id) when it switches.
pub type Factory<const D: usize> =
    Arc<dyn Fn(u64, u64) -> Result<Box<dyn MicroModel<D>>> + Send + Sync>;

/// When a particle switches to its micro simulation (micro units).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SwitchRule {
    /// Accumulated equivalent strain int sqrt(2 D':D') dt beyond which it switches.
    pub strain: f64,
    /// Equivalent rate sqrt(2 D':D') [1/micro time] beyond which it switches.
    pub rate: f64,
}

impl SwitchRule {
    /// The micro rule of macro thresholds `strain` and `rate` [1/time] (None: no such
    /// threshold) under the rate scale `tau_m`: both divided by tau_m.
    pub fn from_macro(strain: Option<f64>, rate: Option<f64>, tau_m: f64) -> Self {
        SwitchRule {
            strain: strain.map_or(f64::INFINITY, |s| s / tau_m),
            rate: rate.map_or(f64::INFINITY, |r| r / tau_m),
        }
    }
}

/// The equivalent rate sqrt(2 D:D) of a velocity gradient, D = (L + L^T)/2.
pub fn equivalent_rate<const D: usize>(grad: &Matrix<D>) -> f64 {
    let d = (grad + grad.transpose()) * 0.5;
    (2.0 * d.component_mul(&d).sum()).sqrt()
}

/// Surrogate first, full micro simulation from the switch on.
pub struct Adaptive<const D: usize> {
    surrogate: Maxwell<D>,
    full: Option<Box<dyn MicroModel<D>>>,
    factory: Factory<D>,
    rule: SwitchRule,
    seed: u64,
    id: u64,
    /// Accumulated equivalent micro strain.
    strain: f64,
    /// Micro time of the switch.
    switched_at: Option<f64>,
    /// The full model's cost when it was created (a template's formation, not this
    /// particle's work).
    cost0: u64,
    time: f64,
}

impl<const D: usize> Adaptive<D> {
    /// Macro particle `id` of a run with `seed`: `surrogate` until `rule` says otherwise,
    /// then the model `factory(seed, id)` creates.
    pub fn new(
        surrogate: Maxwell<D>,
        factory: Factory<D>,
        rule: SwitchRule,
        seed: u64,
        id: u64,
    ) -> Self {
        Adaptive {
            surrogate,
            full: None,
            factory,
            rule,
            seed,
            id,
            strain: 0.0,
            switched_at: None,
            cost0: 0,
            time: 0.0,
        }
    }

    fn create(&mut self) -> Result<()> {
        let full = (self.factory)(self.seed, self.id)?;
        self.cost0 = full.cost();
        self.full = Some(full);
        self.surrogate.fade();
        Ok(())
    }
}

impl<const D: usize> MicroModel<D> for Adaptive<D> {
    fn name(&self) -> &'static str {
        "adaptive"
    }

    fn advance(&mut self, grad: &Matrix<D>, span: f64) -> Result<StressAverage<D>> {
        let rate = equivalent_rate(grad);
        let strain = self.strain + rate * span;
        if self.full.is_none() && (strain > self.rule.strain || rate > self.rule.rate) {
            self.create()?;
            self.switched_at = Some(self.time);
        }
        let memory = self.surrogate.advance(grad, span)?;
        let avg = match self.full.as_mut() {
            None => memory,
            Some(full) => {
                let mut avg = full.advance(grad, span)?;
                avg.mean += memory.mean;
                if !avg.parts.is_empty() {
                    avg.parts.push(("memory", memory.mean));
                }
                avg
            }
        };
        self.strain = strain;
        self.time += span;
        Ok(avg)
    }

    fn time(&self) -> f64 {
        self.time
    }

    /// Particle-steps of the full model since this particle created it.
    fn cost(&self) -> u64 {
        self.full
            .as_ref()
            .map_or(0, |m| m.cost().saturating_sub(self.cost0))
    }

    fn dt(&self) -> f64 {
        self.full.as_ref().map_or(f64::INFINITY, |m| m.dt())
    }

    fn broken_bond_fraction(&self) -> f64 {
        self.full.as_ref().map_or(0.0, |m| m.broken_bond_fraction())
    }

    fn timings(&self) -> Option<crate::sdpd::system::Timings> {
        self.full.as_ref().and_then(|m| m.timings())
    }

    fn snapshot(&self) -> Option<BoxSnapshot<D>> {
        self.full.as_ref().and_then(|m| m.snapshot())
    }

    fn switch(&self) -> Option<SwitchStatus> {
        Some(SwitchStatus {
            strain: self.strain,
            switched_at: self.switched_at,
        })
    }

    fn reseed(&mut self, seed: u64, id: u64) {
        (self.seed, self.id) = (seed, id);
        if let Some(m) = self.full.as_mut() {
            m.reseed(seed, id);
        }
    }

    fn save(&self) -> ModelState {
        let mut words = vec![
            ("key".into(), vec![self.seed, self.id, self.cost0]),
            ("surrogate".into(), pack(&self.surrogate.save().to_bytes())),
        ];
        if let Some(m) = &self.full {
            words.push(("full".into(), pack(&m.save().to_bytes())));
        }
        ModelState {
            model: "adaptive".into(),
            reals: vec![
                ("time".into(), vec![self.time]),
                ("strain".into(), vec![self.strain]),
                ("switched_at".into(), self.switched_at.into_iter().collect()),
            ],
            words,
        }
    }

    fn restore(&mut self, state: &ModelState) -> Result<()> {
        state.expect_model("adaptive")?;
        let (t, s, at) = (
            state.real("time")?,
            state.real("strain")?,
            state.real("switched_at")?,
        );
        let key = state.word("key")?;
        if t.len() != 1 || s.len() != 1 || at.len() > 1 || key.len() != 3 {
            return Err(Error::Io(
                "model state `adaptive`: wrong array lengths".into(),
            ));
        }
        state.check_finite(&["time", "strain", "switched_at"])?;
        self.surrogate
            .restore(&ModelState::from_bytes(&unpack(state.word("surrogate")?)?)?)?;
        (self.seed, self.id) = (key[0], key[1]);
        self.full = None;
        if let Ok(full) = state.word("full") {
            self.create()?;
            if let Some(m) = self.full.as_mut() {
                m.restore(&ModelState::from_bytes(&unpack(full)?)?)?;
            }
        }
        self.cost0 = key[2];
        self.time = t[0];
        self.strain = s[0];
        self.switched_at = at.first().copied();
        Ok(())
    }
}

/// Bytes as u64 words: the length, then the bytes little-endian, zero-padded.
fn pack(bytes: &[u8]) -> Vec<u64> {
    let mut w = vec![bytes.len() as u64];
    w.extend(bytes.chunks(8).map(|c| {
        let mut b = [0u8; 8];
        b[..c.len()].copy_from_slice(c);
        u64::from_le_bytes(b)
    }));
    w
}

/// The inverse of [`pack`]; a garbled array is an error.
fn unpack(words: &[u64]) -> Result<Vec<u8>> {
    let bad = || Error::Io("model state `adaptive`: a nested state is garbled".into());
    let (&len, rest) = words.split_first().ok_or_else(bad)?;
    let len = usize::try_from(len).map_err(|_| bad())?;
    if len.div_ceil(8) != rest.len() {
        return Err(bad());
    }
    let mut b: Vec<u8> = rest.iter().flat_map(|w| w.to_le_bytes()).collect();
    b.truncate(len);
    Ok(b)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::micro::maxwell::Spectrum;
    use crate::micro::oldroyd_b::OldroydB;
    use std::sync::atomic::{AtomicUsize, Ordering};

    fn spectrum() -> Spectrum {
        Spectrum {
            eta_s: 0.0,
            modes: vec![(2.0, 0.5)],
        }
    }

    /// A factory of Oldroyd-B models with the surrogate's spectrum, counting creations.
    fn counting(count: Arc<AtomicUsize>) -> Factory<2> {
        Arc::new(move |_, _| {
            count.fetch_add(1, Ordering::SeqCst);
            Ok(Box::new(OldroydB::<2>::new(1.0, 0.5)) as Box<dyn MicroModel<2>>)
        })
    }

    #[test]
    fn particles_below_the_thresholds_never_create_their_simulation() {
        let count = Arc::new(AtomicUsize::new(0));
        let rule = SwitchRule {
            strain: 0.3,
            rate: 2.0,
        };
        let h = 0.01;
        // Particle k shears at rate 0.055 k for 100 spans: strain 0.055 k.
        let mut switched = 0;
        for k in 0..10u64 {
            let mut m = Adaptive::new(
                Maxwell::new(spectrum()).unwrap(),
                counting(count.clone()),
                rule,
                1,
                k,
            );
            let l = Matrix::<2>::new(0.0, 0.055 * k as f64, 0.0, 0.0);
            for _ in 0..100 {
                m.advance(&l, h).unwrap();
            }
            let st = m.switch().unwrap();
            assert!((st.strain - 0.055 * k as f64).abs() < 1e-12);
            assert_eq!(
                st.switched_at.is_some(),
                st.strain > rule.strain + 1e-12,
                "{k}"
            );
            if let Some(at) = st.switched_at {
                // The first span whose end passes the threshold.
                let expect = (rule.strain / (0.055 * k as f64 * h)).floor() * h;
                assert!((at - expect).abs() < 1e-9, "{k}: {at} vs {expect}");
                switched += 1;
            }
        }
        assert_eq!(count.load(Ordering::SeqCst), switched);
        assert_eq!(switched, 4);
        // A rate above the threshold switches at once.
        let mut m = Adaptive::new(
            Maxwell::new(spectrum()).unwrap(),
            counting(count.clone()),
            rule,
            1,
            99,
        );
        m.advance(&Matrix::<2>::new(0.0, 2.5, 0.0, 0.0), 1e-4)
            .unwrap();
        assert_eq!(m.switch().unwrap().switched_at, Some(0.0));
    }

    #[test]
    fn the_memory_hand_over_reproduces_the_linear_response() {
        // Surrogate and full model the same UCM: switched or not, the stress is the same
        // (Boltzmann superposition), up to the nonlinear convection of the memory.
        let count = Arc::new(AtomicUsize::new(0));
        let rule = SwitchRule {
            strain: 0.05,
            rate: f64::INFINITY,
        };
        let mut a = Adaptive::new(
            Maxwell::new(spectrum()).unwrap(),
            counting(count.clone()),
            rule,
            1,
            0,
        );
        let mut reference = Maxwell::<2>::new(spectrum()).unwrap();
        let l = Matrix::<2>::new(0.1, 0.0, 0.0, -0.1);
        for _ in 0..100 {
            let s = a.advance(&l, 0.01).unwrap().mean;
            let r = reference.advance(&l, 0.01).unwrap().mean;
            assert!((s - r).norm() < 1e-12 * r.norm().max(1e-3), "{s} vs {r}");
        }
        assert_eq!(count.load(Ordering::SeqCst), 1);
        // Save and restore continue bit for bit.
        let mut b = Adaptive::new(
            Maxwell::new(spectrum()).unwrap(),
            counting(count.clone()),
            rule,
            7,
            7,
        );
        b.restore(&ModelState::from_bytes(&a.save().to_bytes()).unwrap())
            .unwrap();
        for _ in 0..10 {
            assert_eq!(a.advance(&l, 0.01).unwrap(), b.advance(&l, 0.01).unwrap());
        }
        assert_eq!(unpack(&pack(b"abcdefghij")).unwrap(), b"abcdefghij");
        assert!(unpack(&[17, 0]).is_err());
    }
}
