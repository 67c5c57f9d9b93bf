//! The paper's micro model: gel (G) and sol (S) SDPD particles, phi_gel = N_G/N, all in the
//! same viscous, thermally fluctuating SDPD medium, gel particles joined by breakable Morse
//! bonds with at most c_d bonds each. Formation follows Zohravi et al.: gel particles that
//! come within a capture distance bond while both have fewer than c_d bonds.

use crate::geometry::Matrix;
use crate::micro::model::{BoxSnapshot, MicroModel, ModelState, StressAverage};
use crate::micro::stress::{batch_mean_stderr, deviatoric, StressMean, StressParts};
use crate::sdpd::bonds::{Bonds, Morse};
use crate::sdpd::noise;
use crate::sdpd::system::System;
use crate::{Error, Result};
use rand::RngExt;
use serde::{Deserialize, Serialize};

/// Batches for the standard error of a span average.
const BATCHES: usize = 10;

/// Network parameters (paper names; lengths in the micro unit).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct NetworkParams {
    /// Gel fraction N_G / N, in [0, 1].
    pub phi_gel: f64,
    /// Crosslinking degree: most bonds per gel particle.
    pub c_d: usize,
    /// Morse bond strength K_s [energy].
    pub k_s: f64,
    /// Morse equilibrium length r0 [length].
    pub r0: f64,
    /// Breaking distance in units of r0 (> 1).
    pub r_c: f64,
    /// Gel particles closer than this bond during formation [length] (<= r_c r0).
    pub capture: f64,
    /// Formation stops when the mean bonds per gel particle reaches this (<= c_d).
    pub target_bonds_per_gel: f64,
    /// Fluid equilibration before bonding starts [time].
    pub equilibration_time: f64,
    /// Formation stops after this long even if the target is not reached [time].
    pub formation_time: f64,
}

impl NetworkParams {
    /// The Morse potential these parameters define.
    pub fn morse(&self) -> Morse {
        Morse {
            k_s: self.k_s,
            r0: self.r0,
            r_break: self.r_c * self.r0,
        }
    }
}

/// What a formed network looks like.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct NetworkStats {
    /// Particles.
    pub particles: usize,
    /// Gel particles.
    pub gel: usize,
    /// Intact bonds.
    pub bonds: usize,
    /// Bonds formed and broken so far.
    pub formed: u64,
    /// Bonds broken so far.
    pub broken: u64,
    /// Broken / formed (0 when none formed).
    pub broken_fraction: f64,
    /// histogram[k] = gel particles with k bonds, k = 0..=c_d.
    pub bonds_per_gel_histogram: Vec<usize>,
    /// Mean bonds per gel particle.
    pub mean_bonds_per_gel: f64,
    /// Gel particles in the largest bonded cluster / all gel particles.
    pub largest_cluster_fraction: f64,
    /// Whether the largest cluster connects to its own periodic image along each axis.
    pub percolates: Vec<bool>,
    /// Longest intact bond / r0.
    pub max_bond_length: f64,
}

/// A gel/sol network in a periodic SDPD box: a persistent micro simulation.
#[derive(Debug, Clone)]
pub struct Network<const D: usize> {
    /// The SDPD box with its bonds.
    pub system: System<D>,
    /// Which particles are gel.
    pub gel: Vec<bool>,
    /// Parameters.
    pub params: NetworkParams,
    dt_max: f64,
    cost: u64,
}

impl<const D: usize> Network<D> {
    /// Turn an (equilibrated or fresh) SDPD system into an unbonded gel/sol mixture:
    /// exactly round(phi_gel N) gel particles, chosen by a stream keyed by (seed, id) apart
    /// from the dynamics' stream.
    pub fn new(mut system: System<D>, params: NetworkParams, seed: u64, id: u64) -> Result<Self> {
        let n = system.particles.len();
        let n_gel = (params.phi_gel * n as f64).round() as usize;
        let mut order: Vec<usize> = (0..n).collect();
        let mut rng = noise::stream(seed ^ 0x6765_6c5f_7479_7065, id);
        // Partial Fisher–Yates: the first n_gel entries are a uniform random subset.
        for k in 0..n_gel {
            let r = k + (rng.random::<u64>() % (n - k) as u64) as usize;
            order.swap(k, r);
        }
        let mut gel = vec![false; n];
        for &k in &order[..n_gel] {
            gel[k] = true;
        }
        system.bonds = Some(Bonds::new(params.morse(), n));
        let dt_max = system.dt();
        let m = system
            .particles
            .mass
            .iter()
            .cloned()
            .fold(f64::INFINITY, f64::min);
        let limit = params.morse().dt_limit(m);
        if dt_max > limit * (1.0 + 1e-12) {
            return Err(Error::case(
                "time.dt",
                format!(
                    "dt = {dt_max:.4e} is above the bond limit {limit:.4e} (Morse stiffness \
                     2 K_s = {}, mass {m}); lower it or let the code choose",
                    2.0 * params.k_s
                ),
            ));
        }
        Ok(Network {
            system,
            gel,
            params,
            dt_max,
            cost: 0,
        })
    }

    /// Bonds of the network.
    pub fn bonds(&self) -> &Bonds {
        self.system
            .bonds
            .as_ref()
            .expect("a network always has a bond list")
    }

    /// Equilibrate, then grow bonds between gel particles closer than the capture distance
    /// while both have fewer than c_d, until the target connectivity or the formation time.
    /// The gel forms at rest: a box built for a scene with a flow (`shear` with
    /// `flow.gradient`) gets that flow back only once the network is formed, as in the
    /// paper's protocol (formation, then deformation); formed under the flow, its cell would
    /// be strained and its bonds loaded before the measurement starts.
    pub fn form(&mut self) -> Result<NetworkStats> {
        let flow = *self.system.gradient();
        self.system.set_gradient(Matrix::<D>::zeros());
        let stats = self.form_at_rest()?;
        self.system.set_gradient(flow);
        Ok(stats)
    }

    fn form_at_rest(&mut self) -> Result<NetworkStats> {
        let p = self.params;
        let dt = self.system.dt();
        self.system.invalidate_neighbours();
        let eq_steps = (p.equilibration_time / dt).ceil() as u64;
        for _ in 0..eq_steps {
            self.system.step(false)?;
        }
        let n_gel = self.gel.iter().filter(|&&g| g).count();
        let target = p.target_bonds_per_gel * n_gel as f64 / 2.0;
        let form_steps = (p.formation_time / dt).ceil() as u64;
        let capture2 = p.capture * p.capture;
        for _ in 0..form_steps {
            if self.bonds().len() as f64 >= target {
                break;
            }
            self.system.step(false)?;
            let sys = &mut self.system;
            let bonds = sys.bonds.as_mut().expect("network bonds");
            for k in 0..sys.pairs.len() {
                let (a, b) = (sys.pairs.i[k], sys.pairs.j[k]);
                if !(self.gel[a as usize] && self.gel[b as usize]) {
                    continue;
                }
                if sys.pairs.rij[k].norm_squared() >= capture2
                    || bonds.count(a as usize) >= p.c_d
                    || bonds.count(b as usize) >= p.c_d
                    || bonds.bonded(a, b)
                {
                    continue;
                }
                bonds.add(a, b);
            }
        }
        self.cost += (eq_steps + form_steps) * self.system.particles.len() as u64;
        // Start the measured dynamics from a clean bond tally.
        let b = self.system.bonds.as_mut().expect("network bonds");
        b.formed = b.len() as u64;
        b.broken = 0;
        self.system.time = 0.0;
        Ok(self.stats())
    }

    /// Bond statistics, cluster sizes and percolation of the current network.
    pub fn stats(&self) -> NetworkStats {
        let b = self.bonds();
        let p = &self.system.particles;
        let n = p.len();
        let c_d = self.params.c_d;
        let mut hist = vec![0usize; c_d.max(1) + 1];
        let mut n_gel = 0;
        for (k, &g) in self.gel.iter().enumerate() {
            if g {
                n_gel += 1;
                let top = hist.len() - 1;
                hist[b.count(k).min(top)] += 1;
            }
        }
        // Clusters by breadth-first search over bonds, carrying unwrapped positions: a bond
        // that closes a loop through a periodic image means the cluster percolates.
        let cell = &self.system.cell;
        let mut seen = vec![false; n];
        let mut unwrapped = p.pos.clone();
        let mut best = (0usize, vec![false; D]);
        for start in 0..n {
            if !self.gel[start] || seen[start] {
                continue;
            }
            seen[start] = true;
            let mut queue = vec![start];
            let mut size = 0;
            let mut wraps = vec![false; D];
            while let Some(u) = queue.pop() {
                size += 1;
                for &v in &b.partners[u] {
                    let v = v as usize;
                    let d = cell.minimum_image(&(p.pos[v] - p.pos[u]));
                    let there = unwrapped[u] + d;
                    if seen[v] {
                        let shift = cell.to_fractional(&(there - unwrapped[v]));
                        for k in 0..D {
                            wraps[k] |= shift[k].round() != 0.0;
                        }
                    } else {
                        seen[v] = true;
                        unwrapped[v] = there;
                        queue.push(v);
                    }
                }
            }
            if size > best.0 {
                best = (size, wraps);
            }
        }
        let max_len = (0..b.len())
            .map(|k| {
                let (x, y) = (b.i[k] as usize, b.j[k] as usize);
                cell.minimum_image(&(p.pos[x] - p.pos[y])).norm()
            })
            .fold(0.0, f64::max);
        NetworkStats {
            particles: n,
            gel: n_gel,
            bonds: b.len(),
            formed: b.formed,
            broken: b.broken,
            broken_fraction: if b.formed > 0 {
                b.broken as f64 / b.formed as f64
            } else {
                0.0
            },
            bonds_per_gel_histogram: hist,
            mean_bonds_per_gel: if n_gel > 0 {
                2.0 * b.len() as f64 / n_gel as f64
            } else {
                0.0
            },
            largest_cluster_fraction: if n_gel > 0 {
                best.0 as f64 / n_gel as f64
            } else {
                0.0
            },
            percolates: best.1,
            max_bond_length: max_len / self.params.r0,
        }
    }
}

impl<const D: usize> MicroModel<D> for Network<D> {
    fn name(&self) -> &'static str {
        "network"
    }

    fn advance(&mut self, grad: &Matrix<D>, span: f64) -> Result<StressAverage<D>> {
        if !(span > 0.0 && span.is_finite()) {
            return Err(Error::numerics(format!(
                "network: span must be positive, got {span}"
            )));
        }
        // Whole steps no longer than the stable dt, exactly filling the span; under a steep
        // gradient the imposed flow's sound limit is the lower one.
        let dt_max = self.dt_max.min(self.system.flow_cfl(grad));
        let steps = ((span / dt_max) * (1.0 - 1e-12)).ceil().max(1.0);
        let n = crate::sdpd::timestep::step_count(steps).ok_or_else(|| {
            Error::numerics(format!(
                "network: a span of {span:.4e} needs {steps:.3e} steps of dt = {dt_max:.4e}, \
                 above the limit of {} steps",
                crate::sdpd::timestep::MAX_STEPS
            ))
        })? as usize;
        let h = span / n as f64;
        let sys = &mut self.system;
        if h != sys.dt() {
            sys.set_dt(h);
        }
        if grad != sys.gradient() {
            sys.set_gradient(*grad);
        }
        // The neighbour list carries over from the last interval (it is part of the saved
        // state): a box stepped once per interval would otherwise spend half its time
        // rebuilding it.
        let mut mean = StressMean::<D>::default();
        let mut series: Vec<Matrix<D>> = Vec::with_capacity(n.min(1 << 16));
        for _ in 0..n {
            sys.step(true)?;
            let s = StressParts::new(&sys.kinetic_tensor(), &sys.virial, sys.cell.volume());
            series.push(deviatoric(&s.total()));
            mean.push(&s);
        }
        self.cost = self
            .cost
            .saturating_add((n as u64).saturating_mul(sys.particles.len() as u64));
        let m = mean.mean();
        let stderr = Matrix::<D>::from_fn(|a, b| {
            let x: Vec<f64> = series.iter().map(|s| s[(a, b)]).collect();
            let e = batch_mean_stderr(&x, BATCHES).1;
            if e.is_finite() {
                e
            } else {
                0.0
            }
        });
        Ok(StressAverage {
            mean: deviatoric(&m.total()),
            stderr,
            samples: n,
            parts: vec![
                ("kinetic", deviatoric(&m.kinetic)),
                ("pair", deviatoric(&(m.pressure + m.viscous + m.noise))),
                ("bond", deviatoric(&m.bond)),
            ],
        })
    }

    fn time(&self) -> f64 {
        self.system.time
    }

    fn cost(&self) -> u64 {
        self.cost
    }

    fn dt(&self) -> f64 {
        self.dt_max
    }

    fn timings(&self) -> Option<crate::sdpd::system::Timings> {
        Some(self.system.timings)
    }

    fn snapshot(&self) -> Option<BoxSnapshot<D>> {
        let p = &self.system.particles;
        let b = self.bonds();
        Some(BoxSnapshot {
            time: self.system.time,
            cell: *self.system.cell.matrix(),
            positions: p.pos.clone(),
            velocity: p.vel.clone(),
            kind: self
                .gel
                .iter()
                .map(|&g| if g { 1.0 } else { 0.0 })
                .collect(),
            bonds: b.i.iter().zip(&b.j).map(|(&i, &j)| [i, j]).collect(),
        })
    }

    /// Bonds broken since formation / bonds present after formation.
    fn reseed(&mut self, seed: u64, id: u64) {
        self.system.rng = crate::sdpd::noise::stream(seed, id);
    }

    fn broken_bond_fraction(&self) -> f64 {
        let b = self.bonds();
        if b.formed == 0 {
            0.0
        } else {
            b.broken as f64 / b.formed as f64
        }
    }

    fn save(&self) -> ModelState {
        let mut st = ModelState {
            model: "network".into(),
            ..Default::default()
        };
        self.system.save_into(&mut st);
        st.words
            .push(("gel".into(), self.gel.iter().map(|&g| g as u64).collect()));
        st.words.push(("cost".into(), vec![self.cost]));
        st
    }

    /// Restore a saved network after checking all of it ([`System::check_saved`], the gel
    /// flags, the cost, and bonds only between gel particles, at most c_d each).
    fn restore(&mut self, st: &ModelState) -> Result<()> {
        st.expect_model("network")?;
        let saved = self.system.check_saved(st)?;
        let gel = saved_gel(st, self.gel.len())?;
        let &[cost] = st.word("cost")? else {
            return Err(Error::Io(
                "saved network: `cost` must hold one value".into(),
            ));
        };
        if let Some(b) = &saved.bonds {
            check_bonds_on_gel(b, &gel, self.params.c_d)?;
        }
        self.system.apply(saved);
        self.gel = gel;
        self.cost = cost;
        Ok(())
    }
}

/// The gel flags of a saved network of `n` particles: `n` words, each 0 (sol) or 1 (gel).
fn saved_gel(st: &ModelState, n: usize) -> Result<Vec<bool>> {
    let gel = st.word("gel")?;
    if gel.len() != n {
        return Err(Error::Io(format!(
            "saved network has {} particles, this one {n}",
            gel.len()
        )));
    }
    match gel.iter().position(|&g| g > 1) {
        Some(k) => Err(Error::Io(format!(
            "saved network: `gel`[{k}] = {} is neither 0 (sol) nor 1 (gel)",
            gel[k]
        ))),
        None => Ok(gel.iter().map(|&g| g == 1).collect()),
    }
}

/// Bonds join gel particles only, at most `c_d` on each.
fn check_bonds_on_gel(b: &Bonds, gel: &[bool], c_d: usize) -> Result<()> {
    if let Some(k) = (0..b.len()).find(|&k| !(gel[b.i[k] as usize] && gel[b.j[k] as usize])) {
        return Err(Error::Io(format!(
            "saved network: bond {k} ({}-{}) joins a sol particle",
            b.i[k], b.j[k]
        )));
    }
    match (0..gel.len()).find(|&a| b.count(a) > c_d) {
        Some(a) => Err(Error::Io(format!(
            "saved network: particle {a} has {} bonds, more than micro.network.c_d = {c_d}",
            b.count(a)
        ))),
        None => Ok(()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::{Cell, Vector};
    use crate::sdpd::eos::Tait;
    use crate::sdpd::fluid::Fluid;
    use crate::sdpd::gauss::Ziggurat;
    use crate::sdpd::kernel::AnyKernel;
    use crate::sdpd::kernel::KernelKind;
    use crate::sdpd::particles::{lattice, Particles};

    fn fluid_box(n: usize, seed: u64, dt: f64) -> System<2> {
        let fluid = Fluid::new(
            2,
            AnyKernel::new(KernelKind::Lucy, 2, 3.0),
            Tait {
                c: 10.0,
                rho0: 1.0,
                p_background: 0.0,
            },
            1.0,
            0.0,
            1.0,
        );
        let mut p = Particles::new(lattice::<2>(&[n, n], 1.0), 1.0);
        let mut rng = noise::stream(seed, 0);
        for u in p.vel.iter_mut() {
            *u = Vector::<2>::from_fn(|_, _| Ziggurat::get().sample(&mut rng));
        }
        let cell = Cell::orthorhombic([n as f64; 2]);
        System::new(p, cell, fluid, rng, dt).unwrap()
    }

    fn params() -> NetworkParams {
        NetworkParams {
            phi_gel: 0.69,
            c_d: 3,
            k_s: 50.0,
            r0: 1.0,
            r_c: 1.8,
            capture: 1.0,
            target_bonds_per_gel: 3.0,
            equilibration_time: 1.0,
            formation_time: 10.0,
        }
    }

    #[test]
    fn a_network_forms_at_rest_and_gets_its_flow_back() {
        // A box built for planar extension at rate 0.5: formed under the flow, 11 time units
        // of formation would strain it by 5.5 (and the cell could not survive it).
        let mut sys = fluid_box(20, 1, 0.01);
        let flow = Matrix::<2>::new(-0.5, 0.0, 0.0, 0.5);
        sys.set_gradient(flow);
        let cell = *sys.cell.matrix();
        let mut net = Network::new(sys, params(), 5, 0).unwrap();
        net.form().unwrap();
        assert_eq!(
            *net.system.cell.matrix(),
            cell,
            "the cell deformed during formation"
        );
        assert_eq!(*net.system.gradient(), flow);
    }

    #[test]
    fn formed_network_respects_c_d_and_r_c() {
        let mut net = Network::new(fluid_box(20, 1, 0.01), params(), 5, 0).unwrap();
        let st = net.form().unwrap();
        eprintln!("{st:?}");
        assert_eq!(st.gel, 276);
        assert!(st.bonds > 0);
        let b = net.bonds();
        for k in 0..net.gel.len() {
            assert!(b.count(k) <= 3);
            if !net.gel[k] {
                assert_eq!(b.count(k), 0, "a sol particle is bonded");
            }
        }
        assert!(st.max_bond_length <= 1.8);
        assert_eq!(st.bonds_per_gel_histogram.iter().sum::<usize>(), 276);
    }

    #[test]
    fn snapshot_shows_the_particles_kinds_and_intact_bonds() {
        let mut net = Network::new(fluid_box(12, 4, 0.01), params(), 5, 0).unwrap();
        net.form().unwrap();
        net.advance(&Matrix::<2>::new(0.0, 0.5, 0.0, 0.0), 0.1)
            .unwrap();
        let snap = net.snapshot().unwrap();
        let n = net.system.particles.len();
        assert_eq!(snap.positions, net.system.particles.pos);
        assert_eq!(snap.velocity.len(), n);
        assert_eq!(snap.cell, *net.system.cell.matrix());
        assert_eq!(snap.time, net.time());
        let gel = net.gel.iter().filter(|&&g| g).count();
        assert_eq!(snap.kind.iter().filter(|&&k| k == 1.0).count(), gel);
        assert_eq!(snap.bonds.len(), net.bonds().len());
        assert!(!snap.bonds.is_empty());
        for [i, j] in &snap.bonds {
            assert!((*i as usize) < n && (*j as usize) < n);
            assert!(net.gel[*i as usize] && net.gel[*j as usize]);
        }
    }

    #[test]
    fn save_restore_continues_bit_for_bit() {
        let mut a = Network::new(fluid_box(12, 2, 0.01), params(), 5, 1).unwrap();
        a.form().unwrap();
        let l = Matrix::<2>::new(0.0, 0.5, 0.0, 0.0);
        let mut b = a.clone();
        let ra: Vec<_> = (0..6).map(|_| a.advance(&l, 0.1).unwrap().mean).collect();
        let mut rb: Vec<_> = (0..3).map(|_| b.advance(&l, 0.1).unwrap().mean).collect();
        let saved = b.save();
        let mut c = Network::new(fluid_box(12, 99, 0.01), params(), 77, 3).unwrap();
        c.restore(&saved).unwrap();
        rb.extend((0..3).map(|_| c.advance(&l, 0.1).unwrap().mean));
        assert_eq!(ra, rb);
        assert_eq!(a.system.particles.pos, c.system.particles.pos);
    }

    fn real<'a>(st: &'a mut ModelState, name: &str) -> &'a mut Vec<f64> {
        &mut st.reals.iter_mut().find(|(n, _)| n == name).unwrap().1
    }

    fn word<'a>(st: &'a mut ModelState, name: &str) -> &'a mut Vec<u64> {
        &mut st.words.iter_mut().find(|(n, _)| n == name).unwrap().1
    }

    /// A box under a macro gradient steep enough that its at-rest step breaks the sound
    /// limit with the imposed flow (at a production film's clamp corner: |L| h = 46 against
    /// c = 10) steps below it instead of stopping.
    #[test]
    fn a_steep_gradient_shortens_the_boxs_step() {
        let mut net = Network::new(fluid_box(12, 2, 0.01), params(), 5, 1).unwrap();
        net.form().unwrap();
        let steep = Matrix::<2>::new(0.0, 25.0, 0.0, 0.0);
        let limit = net.system.flow_cfl(&steep);
        // At dt 0.01 the in-run check (dt <= 2 x the limit with the speeds present) fails.
        assert!(
            net.dt_max > crate::sdpd::system::CFL_TOLERANCE * limit,
            "{limit}"
        );
        let (span, before) = (0.08, net.cost());
        net.advance(&steep, span)
            .expect("the box steps within its flow's limit");
        let steps = (span / limit).ceil() as u64;
        assert_eq!(
            net.cost() - before,
            steps * net.system.particles.len() as u64
        );
        assert!(net.system.dt() <= limit);
        // At rest it keeps its own step.
        let rest = Matrix::<2>::zeros();
        net.advance(&rest, span).unwrap();
        assert_eq!(net.system.dt(), span / (span / net.dt_max).round());
    }

    #[test]
    fn a_hostile_saved_state_is_refused_and_changes_nothing() {
        let mut net = Network::new(fluid_box(12, 2, 0.01), params(), 5, 1).unwrap();
        net.form().unwrap();
        let good = net.save();
        type Edit = fn(&mut ModelState);
        let cases: &[(&str, Edit)] = &[
            ("`pos`[5] = NaN", |st| real(st, "pos")[5] = f64::NAN),
            ("`vel`[0] = inf", |st| real(st, "vel")[0] = f64::INFINITY),
            ("`force` has 3 values", |st| real(st, "force").truncate(3)),
            ("not a finite invertible", |st| real(st, "cell").fill(0.0)),
            ("`deformation`", |st| real(st, "deformation")[1] = f64::NAN),
            ("`grad`[2] = NaN", |st| real(st, "grad")[2] = f64::NAN),
            ("positive normal dt", |st| real(st, "clock")[1] = 1e-320),
            ("`rng` has 0 values", |st| word(st, "rng").clear()),
            ("all zero", |st| word(st, "rng").fill(0)),
            ("`counters`", |st| word(st, "counters").truncate(1)),
            ("only 144", |st| word(st, "bond_i")[0] = 1 << 40),
            ("`bond_j` 1;", |st| word(st, "bond_j").truncate(1)),
            ("`bond_tally`", |st| word(st, "bond_tally").clear()),
            ("has 3 particles", |st| word(st, "gel").truncate(3)),
            ("`cost`", |st| word(st, "cost").clear()),
            ("`gel`[0] = 7", |st| word(st, "gel")[0] = 7),
        ];
        for (needle, edit) in cases {
            let mut st = good.clone();
            edit(&mut st);
            let err = net.restore(&st).expect_err(needle).to_string();
            assert!(err.contains(needle), "{needle}: {err}");
            assert_eq!(net.save(), good, "a refused state changed the network");
        }
        // A bond on a sol particle; more bonds on one particle than c_d.
        let mut st = good.clone();
        word(&mut st, "bond_i")[0] = net.gel.iter().position(|&g| !g).unwrap() as u64;
        let err = net.restore(&st).unwrap_err().to_string();
        assert!(
            err.contains("joins a sol particle") || err.contains("repeats a bond"),
            "{err}"
        );
        let mut tight = params();
        tight.c_d = 1;
        let mut strict = Network::new(fluid_box(12, 2, 0.01), tight, 5, 1).unwrap();
        let err = strict.restore(&good).unwrap_err().to_string();
        assert!(err.contains("more than micro.network.c_d = 1"), "{err}");
        net.restore(&good).unwrap();
    }

    #[test]
    fn without_gel_it_is_the_plain_fluid() {
        let mut p = params();
        p.phi_gel = 0.0;
        let mut net = Network::new(fluid_box(12, 3, 0.01), p, 5, 0).unwrap();
        let mut plain = fluid_box(12, 3, 0.01);
        let l = Matrix::<2>::new(0.0, 0.2, 0.0, 0.0);
        plain.set_gradient(l);
        for _ in 0..4 {
            net.advance(&l, 0.25).unwrap();
            for _ in 0..25 {
                plain.step(true).unwrap();
            }
        }
        assert_eq!(net.bonds().len(), 0);
        assert_eq!(net.system.particles.pos, plain.particles.pos);
    }
}
