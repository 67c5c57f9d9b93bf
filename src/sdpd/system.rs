//! One periodic SDPD system: particles in a deforming cell, advanced by velocity Verlet in
//! SLLOD form (peculiar velocities; the affine flow L r is carried by the cell).

use super::bonds::Bonds;
use super::density;
use super::fluid::Fluid;
use super::forces::{self, PairVirial};
use super::kernel::Kernel;
use super::neighbor::{ListState, PairList, VerletList};
use super::noise::Stream;
use super::particles::Particles;
use super::timestep::Limits;
use crate::geometry::{expm, Cell, Matrix, Vector};
use crate::state::ModelState;
use crate::{Error, Result};
use std::time::Instant;

/// Verlet skin as a fraction of the cutoff.
pub const SKIN_FRACTION: f64 = 0.15;

/// Steps between in-run checks of the CFL limit.
pub const CFL_CHECK_EVERY: u64 = 8;
/// How far above the CFL limit (with the actual speeds) dt may drift before the run stops.
pub const CFL_TOLERANCE: f64 = 2.0;

/// Densities outside this band (rho/rho0) stop the run.
pub const DENSITY_BAND: (f64, f64) = (0.5, 2.0);

/// A kinetic temperature above this multiple of kBT stops the run: the friction holds an
/// SDPD box within a few percent of kBT, so this is energy pouring in (stiff bonds formed
/// off their rest length, a step above a limit), caught before it wrecks the densities.
pub const TEMPERATURE_LIMIT: f64 = 100.0;

/// A speed above this fraction of the sound speed is named when a run stops (Mach number).
pub const MACH_HINT: f64 = 0.3;

/// Wall-clock seconds spent in each phase of the step.
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Timings {
    /// Neighbour-list rebuilds and pair selection.
    pub neighbours: f64,
    /// Summation density, density check and pressures.
    pub density: f64,
    /// The fused pair loop (pressure, friction, noise).
    pub pairs: f64,
    /// Bond breaking and bond forces.
    pub bonds: f64,
    /// Kicks and drift (with the cell deformation).
    pub integrate: f64,
}

/// Seconds since `clock`, restarting it.
fn lap(clock: &mut Instant) -> f64 {
    let now = Instant::now();
    let dt = now.duration_since(*clock).as_secs_f64();
    *clock = now;
    dt
}

/// A periodic SDPD system and its integrator state.
#[derive(Debug, Clone)]
pub struct System<const D: usize> {
    /// Particle storage.
    pub particles: Particles<D>,
    /// The periodic cell.
    pub cell: Cell<D>,
    /// The medium.
    pub fluid: Fluid,
    /// Current pairs.
    pub pairs: PairList<D>,
    /// F_ij per pair.
    pub kernel_f: Vec<f64>,
    /// Pair virial of the last force evaluation (when requested).
    pub virial: PairVirial<D>,
    /// Random stream of this system.
    pub rng: Stream,
    /// Breakable bonds (gel networks); `None` for a plain fluid.
    pub bonds: Option<Bonds>,
    /// Stop when dt exceeds the in-run CFL limit (off when the case allowed dt above limits).
    pub strict_dt: bool,
    /// Wall time spent per phase (diagnostics; not part of the saved state).
    pub timings: Timings,
    /// Simulated time.
    pub time: f64,
    /// Steps taken.
    pub step: u64,
    list: VerletList<D>,
    grad: Matrix<D>,
    exp_grad: Matrix<D>,
    dt: f64,
}

impl<const D: usize> System<D> {
    /// A system at rest in the imposed flow `grad` = 0, forces evaluated.
    pub fn new(
        particles: Particles<D>,
        cell: Cell<D>,
        fluid: Fluid,
        rng: Stream,
        dt: f64,
    ) -> Result<Self> {
        let mut s = System {
            particles,
            cell,
            fluid,
            pairs: PairList::default(),
            kernel_f: Vec::new(),
            virial: PairVirial::default(),
            rng,
            bonds: None,
            strict_dt: true,
            timings: Timings::default(),
            time: 0.0,
            step: 0,
            list: VerletList::new(SKIN_FRACTION * fluid.kernel.support()),
            grad: Matrix::<D>::zeros(),
            exp_grad: Matrix::<D>::identity(),
            dt,
        };
        for r in s.particles.pos.iter_mut() {
            s.cell.wrap(r);
        }
        s.cell.check_width(s.fluid.kernel.support(), 0.0)?;
        s.compute_forces(true, true)?;
        Ok(s)
    }

    /// Time step.
    pub fn dt(&self) -> f64 {
        self.dt
    }

    /// Change the time step (recomputes the cell propagator).
    pub fn set_dt(&mut self, dt: f64) {
        self.dt = dt;
        self.exp_grad = expm(&(self.grad * dt));
    }

    /// The sound limit CFL_FACTOR h / (c + |L| h) under an imposed gradient `grad` [time]:
    /// the imposed flow adds its relative speed across h to the sound speed, as the in-run
    /// check does ([`Self::step`]). A box driven by a steep macro gradient (a clamp corner)
    /// must step below its at-rest step.
    pub fn flow_cfl(&self, grad: &Matrix<D>) -> f64 {
        self.sound_limit(grad, 0.0)
    }

    /// CFL_FACTOR h / (c + umax + |L| h): the sound limit with a peculiar speed `umax` and the
    /// imposed gradient `grad` [time].
    fn sound_limit(&self, grad: &Matrix<D>, umax: f64) -> f64 {
        let h = self.fluid.kernel.support();
        super::timestep::CFL_FACTOR * h / (self.fluid.eos.c + umax + grad.norm() * h)
    }

    /// Imposed velocity gradient L (L_ab = d v_a / d x_b).
    pub fn gradient(&self) -> &Matrix<D> {
        &self.grad
    }

    /// Impose a (piecewise-constant) velocity gradient from now on.
    pub fn set_gradient(&mut self, grad: Matrix<D>) {
        self.grad = grad;
        self.exp_grad = expm(&(grad * self.dt));
    }

    /// Time-step limits of the current state (deterministic forces only).
    pub fn limits(&self) -> Result<Limits> {
        let mut probe = self.clone();
        probe.compute_forces(false, false)?;
        let amax = probe
            .particles
            .force
            .iter()
            .zip(&probe.particles.mass)
            .map(|(f, m)| f.norm() / m)
            .fold(0.0, f64::max);
        Ok(Limits::of(
            &self.fluid,
            &self.particles,
            &self.pairs,
            &self.kernel_f,
            amax,
        ))
    }

    /// One velocity-Verlet step. `want_virial`: keep the pair virial for the stress.
    pub fn step(&mut self, want_virial: bool) -> Result<()> {
        let dt = self.dt;
        let mut clock = Instant::now();
        self.kick(0.5 * dt);
        self.drift(dt)?;
        self.timings.integrate += lap(&mut clock);
        self.compute_forces(want_virial, true)?;
        let mut clock = Instant::now();
        self.kick(0.5 * dt);
        self.timings.integrate += lap(&mut clock);
        self.time += dt;
        self.step += 1;
        self.check_finite()?;
        self.check_temperature()?;
        if self.strict_dt && self.step % CFL_CHECK_EVERY == 0 {
            self.check_cfl()?;
        }
        Ok(())
    }

    /// u += h (f/m - L u): the SLLOD half kick.
    fn kick(&mut self, h: f64) {
        let p = &mut self.particles;
        let l = self.grad;
        for ((u, f), m) in p.vel.iter_mut().zip(&p.force).zip(&p.mass) {
            let lu = l * *u;
            *u += (f / *m - lu) * h;
        }
    }

    /// r <- E (r + dt u) with E = exp(L dt); the cell deforms with the same E.
    fn drift(&mut self, dt: f64) -> Result<()> {
        self.cell.deform(&self.exp_grad);
        self.cell
            .check_width(self.fluid.kernel.support(), self.time + dt)?;
        let e = self.exp_grad;
        let p = &mut self.particles;
        for (r, u) in p.pos.iter_mut().zip(&p.vel) {
            *r = e * (*r + u * dt);
        }
        self.list.note_drift(&p.vel, dt, &e);
        Ok(())
    }

    /// Neighbours, densities, pressures and pair forces at the current positions.
    pub fn compute_forces(&mut self, want_virial: bool, noise: bool) -> Result<()> {
        let h = self.fluid.kernel.support();
        let mut clock = Instant::now();
        if self.list.needs_rebuild(&self.cell, h) {
            for r in self.particles.pos.iter_mut() {
                self.cell.wrap(r);
            }
            self.list.rebuild(&self.cell, &self.particles.pos, h);
        }
        self.list
            .select(&self.cell, &self.particles.pos, h, &mut self.pairs);
        self.timings.neighbours += lap(&mut clock);
        density::summation(
            &self.fluid.kernel,
            &self.pairs,
            &mut self.particles.density,
            &mut self.kernel_f,
        );
        self.check_density()?;
        forces::pressures(&self.fluid, &mut self.particles);
        self.timings.density += lap(&mut clock);
        forces::pair_forces(
            &self.fluid,
            &self.pairs,
            &self.kernel_f,
            &mut self.particles,
            &self.grad,
            self.dt,
            noise.then_some(&mut self.rng),
            want_virial.then_some(&mut self.virial),
        );
        self.timings.pairs += lap(&mut clock);
        if let Some(b) = self.bonds.as_mut() {
            b.break_stretched(&self.cell, &self.particles.pos);
            b.add_forces(
                &self.cell,
                &self.particles.pos,
                &mut self.particles.force,
                want_virial.then_some(&mut self.virial.bond),
            );
            self.timings.bonds += lap(&mut clock);
        }
        Ok(())
    }

    /// Stop on runaway heating (see [`TEMPERATURE_LIMIT`]), naming the hottest particle and,
    /// in a network, the bond that stores the most energy.
    fn check_temperature(&self) -> Result<()> {
        let kbt = self.fluid.kbt;
        let p = &self.particles;
        if kbt <= 0.0 || p.len() < 2 {
            return Ok(());
        }
        let temp = p.kinetic_temperature();
        if temp <= TEMPERATURE_LIMIT * kbt {
            return Ok(());
        }
        let hottest = (0..p.len())
            .max_by(|&a, &b| {
                let e = |i: usize| p.mass[i] * p.vel[i].norm_squared();
                e(a).total_cmp(&e(b))
            })
            .unwrap_or(0);
        Err(Error::numerics(format!(
            "runaway heating at step {}, time {:.4}: kinetic temperature {temp:.4e} is above \
             {TEMPERATURE_LIMIT} kBT = {:.4e} (hottest particle {hottest}, speed {:.4e}){}",
            self.step,
            self.time,
            TEMPERATURE_LIMIT * kbt,
            p.vel[hottest].norm(),
            self.stability_hints(true)
        )))
    }

    /// What in the state can break it, with the keys to change: an imposed flow or thermal
    /// speeds that are not small against the sound speed, bonds storing many kBT; without
    /// any, "lower time.dt_factor" when `fallback` (a message that says it already passes
    /// false, so that it is not said twice).
    fn stability_hints(&self, fallback: bool) -> String {
        let h = self.fluid.kernel.support();
        let c = self.fluid.eos.c;
        let mut hints = Vec::new();
        let flow = self.grad.norm() * h;
        if flow > MACH_HINT * c {
            hints.push(format!(
                "the imposed flow moves neighbours apart at |L| h = {flow:.4}, {:.2} x the sound \
                 speed sdpd.c = {c} (lower the rate, flow.*, or raise sdpd.c)",
                flow / c
            ));
        }
        let m = self
            .particles
            .mass
            .iter()
            .cloned()
            .fold(f64::INFINITY, f64::min);
        let thermal = (self.fluid.kbt / m).sqrt();
        if thermal > MACH_HINT * c {
            hints.push(format!(
                "the thermal speed sqrt(kBT/m) = {thermal:.4} is {:.2} x the sound speed \
                 sdpd.c = {c} (raise sdpd.c)",
                thermal / c
            ));
        }
        if let Some((e, i, j, r)) = self.most_loaded_bond() {
            if e > TEMPERATURE_LIMIT * self.fluid.kbt.max(f64::MIN_POSITIVE) {
                let b = self.bonds.as_ref().expect("a bond was found").morse;
                hints.push(format!(
                    "the Morse bonds (micro.network.k_s = {}, stiffness 2 K_s = {:.4e}) hold \
                     the energy: bond {i}-{j} at r = {:.4} r0 stores {e:.4e} (kBT = {}) above its minimum \
                     (a bond captured anywhere within micro.network.capture, off its rest \
                     length, releases such energy; lower micro.network.k_s)",
                    b.k_s,
                    2.0 * b.k_s,
                    r / b.r0,
                    self.fluid.kbt
                ));
            }
        }
        if hints.is_empty() && fallback {
            hints.push("lower time.dt_factor".into());
        }
        hints.iter().map(|h| format!("; {h}")).collect()
    }

    /// The bond with the most energy above the Morse minimum: (energy, i, j, r).
    fn most_loaded_bond(&self) -> Option<(f64, usize, usize, f64)> {
        let b = self.bonds.as_ref()?;
        (0..b.len())
            .map(|k| {
                let (i, j) = (b.i[k] as usize, b.j[k] as usize);
                let d = self.particles.pos[i] - self.particles.pos[j];
                let r = self.cell.minimum_image(&d).norm();
                (b.morse.energy_above_minimum(r), i, j, r)
            })
            .max_by(|a, b| a.0.total_cmp(&b.0))
    }

    fn check_density(&self) -> Result<()> {
        let rho0 = self.fluid.eos.rho0;
        let p = &self.particles;
        for (i, (d, m)) in p.density.iter().zip(&p.mass).enumerate() {
            let x = d * m / rho0;
            if !(DENSITY_BAND.0..=DENSITY_BAND.1).contains(&x) {
                return Err(Error::numerics(format!(
                    "density out of range at step {}, time {:.4}: particle {i} has rho/rho0 = {x:.4} \
                     (allowed {}..{}). The time step is too large, the sound speed too low for the \
                     flow, or particles are clumping; lower time.dt_factor or raise sdpd.c{}",
                    self.step,
                    self.time,
                    DENSITY_BAND.0,
                    DENSITY_BAND.1,
                    self.stability_hints(false)
                )));
            }
        }
        Ok(())
    }

    /// The sound-speed limit with the speeds actually present: the largest peculiar speed
    /// plus the imposed flow's relative speed across one kernel radius.
    fn check_cfl(&self) -> Result<()> {
        let h = self.fluid.kernel.support();
        let umax = self
            .particles
            .vel
            .iter()
            .map(|u| u.norm())
            .fold(0.0, f64::max);
        let limit = self.sound_limit(&self.grad, umax);
        if self.dt > CFL_TOLERANCE * limit {
            return Err(Error::numerics(format!(
                "time step {:.4e} is above the CFL limit {limit:.4e} at step {}, time {:.4} \
                 (sound speed {} + fastest particle {umax:.3} + imposed flow across h {:.3}); \
                 lower time.dt (or time.dt_factor), or raise sdpd.c",
                self.dt,
                self.step,
                self.time,
                self.fluid.eos.c,
                self.grad.norm() * h
            )));
        }
        Ok(())
    }

    fn check_finite(&self) -> Result<()> {
        let p = &self.particles;
        for (i, (r, u)) in p.pos.iter().zip(&p.vel).enumerate() {
            if !(r.iter().all(|x| x.is_finite()) && u.iter().all(|x| x.is_finite())) {
                return Err(Error::numerics(format!(
                    "non-finite position or velocity of particle {i} at step {}, time {:.4}; the \
                     time step is above the stability limit for this state (lower time.dt_factor)",
                    self.step, self.time
                )));
            }
        }
        Ok(())
    }

    /// Kinetic part sum m u (x) u [energy].
    pub fn kinetic_tensor(&self) -> Matrix<D> {
        let p = &self.particles;
        p.vel
            .iter()
            .zip(&p.mass)
            .fold(Matrix::<D>::zeros(), |acc, (u, m)| {
                acc + u * u.transpose() * *m
            })
    }

    /// Rebuild the neighbour list at the next force evaluation (a state changed from outside,
    /// e.g. a network formed; the saved state carries the list, see [`Self::save_into`]).
    pub fn invalidate_neighbours(&mut self) {
        self.list.invalidate();
    }

    /// Append the dynamic state (positions, velocities, forces, cell, bonds, stream, clock,
    /// gradient and step size, and the neighbour list's last build) to `st`. Together with
    /// the construction parameters it continues bit for bit.
    pub fn save_into(&self, st: &mut ModelState) {
        let flat = |v: &[Vector<D>]| {
            v.iter()
                .flat_map(|x| x.iter().copied())
                .collect::<Vec<f64>>()
        };
        let p = &self.particles;
        st.reals.push(("pos".into(), flat(&p.pos)));
        st.reals.push(("vel".into(), flat(&p.vel)));
        st.reals.push(("force".into(), flat(&p.force)));
        st.reals
            .push(("cell".into(), self.cell.matrix().iter().copied().collect()));
        st.reals.push((
            "deformation".into(),
            self.cell.deformation().iter().copied().collect(),
        ));
        st.reals
            .push(("grad".into(), self.grad.iter().copied().collect()));
        st.reals.push(("clock".into(), vec![self.time, self.dt]));
        st.words
            .push(("counters".into(), vec![self.step, self.cell.remaps()]));
        st.words
            .push(("rng".into(), super::noise::stream_state(&self.rng).to_vec()));
        if let Some(b) = &self.bonds {
            st.words
                .push(("bond_i".into(), b.i.iter().map(|&x| x as u64).collect()));
            st.words
                .push(("bond_j".into(), b.j.iter().map(|&x| x as u64).collect()));
            st.words
                .push(("bond_tally".into(), vec![b.formed, b.broken]));
        }
        if let Some(l) = self.list.saved() {
            st.reals.push(("list_pos".into(), flat(&l.built_pos)));
            st.reals.push(("list_disp".into(), flat(&l.disp)));
            st.reals
                .push(("list_cell".into(), l.built_cell.iter().copied().collect()));
            st.reals
                .push(("list_deform".into(), l.deform.iter().copied().collect()));
            st.words
                .push(("list_counters".into(), vec![l.remaps, l.builds]));
        }
    }

    /// Restore what [`System::save_into`] wrote into a system built with the same
    /// parameters and particle count. The state is checked completely first
    /// ([`System::check_saved`]); a refused one leaves the system as it was.
    pub fn restore_from(&mut self, st: &ModelState) -> Result<()> {
        let saved = self.check_saved(st)?;
        self.apply(saved);
        Ok(())
    }

    /// Check a saved state against this system before any of it is used: every array of
    /// the right length and finite, the counters, clock (time >= 0, a positive normal dt)
    /// and random stream (four words, not all zero) present, the cell invertible and at
    /// least two cutoffs wide, each particle within one cell of it, and the bonds valid
    /// ([`Bonds::from_saved`]) when this system has them.
    pub fn check_saved(&self, st: &ModelState) -> Result<Saved<D>> {
        let n = self.particles.len();
        let vectors = |name: &str| -> Result<Vec<Vector<D>>> {
            let v = saved_reals(st, name, n * D)?;
            Ok(v.chunks(D).map(Vector::<D>::from_column_slice).collect())
        };
        let matrix = |name: &str| saved_reals(st, name, D * D).map(Matrix::<D>::from_column_slice);
        let [step, remaps] = saved_words(st, "counters")?;
        let cell = Cell::from_parts(matrix("cell")?, matrix("deformation")?, remaps)?;
        let h = self.fluid.kernel.support();
        if cell.min_width() < 2.0 * h {
            return Err(saved_error(format!(
                "the cell {:?} is {:.4e} wide, less than two cutoffs 2 h = {}",
                cell.matrix().as_slice(),
                cell.min_width(),
                2.0 * h
            )));
        }
        let pos = vectors("pos")?;
        if let Some(k) = pos.iter().position(|r| {
            let s = cell.to_fractional(r);
            s.iter().any(|x| !(-1.0..=2.0).contains(x))
        }) {
            return Err(saved_error(format!(
                "particle {k} at {:?} is more than one cell away from the cell",
                pos[k].as_slice()
            )));
        }
        let clock = saved_reals(st, "clock", 2)?;
        let (time, dt) = (clock[0], clock[1]);
        if !(time >= 0.0 && dt > 0.0 && dt.is_normal()) {
            return Err(saved_error(format!(
                "`clock` time {time}, dt {dt}: needs time >= 0 and a positive normal dt"
            )));
        }
        let rng: [u64; 4] = saved_words(st, "rng")?;
        if rng == [0; 4] {
            return Err(saved_error(
                "`rng` is all zero, not the state of a random stream".into(),
            ));
        }
        let bonds = match &self.bonds {
            Some(b) => Some(Bonds::from_saved(
                b.morse,
                n,
                st.word("bond_i")?,
                st.word("bond_j")?,
                st.word("bond_tally")?,
            )?),
            None => None,
        };
        // The neighbour list of the last build, when the state has one (else it is rebuilt,
        // and the run continues correctly but not bit for bit).
        let list = match st.reals.iter().any(|(k, _)| k == "list_pos") {
            true => {
                let [remaps, builds] = saved_words(st, "list_counters")?;
                let built_cell = matrix("list_cell")?;
                // The list's bins scale with the built cell's volume: bounded by the cell's.
                let (v_built, v) = (crate::linalg::determinant(&built_cell).abs(), cell.volume());
                if !(v_built >= 0.5 * v && v_built <= 2.0 * v) {
                    return Err(saved_error(format!(
                        "`list_cell` has volume {v_built:.4e}, not within a factor 2 of the \
                         cell's {v:.4e}"
                    )));
                }
                Some(ListState {
                    built_cell,
                    built_pos: vectors("list_pos")?,
                    disp: vectors("list_disp")?,
                    deform: matrix("list_deform")?,
                    remaps,
                    builds,
                })
            }
            false => None,
        };
        Ok(Saved {
            list,
            vel: vectors("vel")?,
            force: vectors("force")?,
            grad: matrix("grad")?,
            pos,
            cell,
            step,
            time,
            dt,
            rng,
            bonds,
        })
    }

    /// Take a state [`System::check_saved`] accepted.
    pub fn apply(&mut self, saved: Saved<D>) {
        self.particles.pos = saved.pos;
        self.particles.vel = saved.vel;
        self.particles.force = saved.force;
        self.cell = saved.cell;
        self.step = saved.step;
        self.time = saved.time;
        self.set_dt(saved.dt);
        self.set_gradient(saved.grad);
        self.rng = super::noise::stream_from_state(saved.rng);
        if saved.bonds.is_some() {
            self.bonds = saved.bonds;
        }
        match saved.list {
            Some(l) => self.list.restore(l, self.fluid.kernel.support()),
            None => self.invalidate_neighbours(),
        }
    }

    /// Neighbour-list builds so far.
    pub fn list_builds(&self) -> u64 {
        self.list.builds()
    }

    /// Streaming velocity L r at a position.
    pub fn streaming_velocity(&self, r: &Vector<D>) -> Vector<D> {
        self.grad * r
    }
}

/// A saved state checked by [`System::check_saved`], ready for [`System::apply`].
#[derive(Debug, Clone)]
pub struct Saved<const D: usize> {
    /// The neighbour list, to be rebuilt as it was (absent: rebuilt from the positions).
    pub list: Option<ListState<D>>,
    /// Particle positions [length].
    pub pos: Vec<Vector<D>>,
    /// Peculiar velocities [length/time].
    pub vel: Vec<Vector<D>>,
    /// Forces of the last evaluation [force].
    pub force: Vec<Vector<D>>,
    /// The cell.
    pub cell: Cell<D>,
    /// Steps taken.
    pub step: u64,
    /// Simulated time.
    pub time: f64,
    /// Time step.
    pub dt: f64,
    /// Imposed velocity gradient.
    pub grad: Matrix<D>,
    /// Random stream words.
    pub rng: [u64; 4],
    /// The bonds (when the system has them).
    pub bonds: Option<Bonds>,
}

/// An error about a saved state.
fn saved_error(what: String) -> Error {
    Error::Io(format!("saved state: {what}"))
}

/// The f64 array `name` of a saved state: `len` values, all finite.
fn saved_reals<'a>(st: &'a ModelState, name: &str, len: usize) -> Result<&'a [f64]> {
    let v = st.real(name)?;
    if v.len() != len {
        return Err(saved_error(format!(
            "`{name}` has {} values, expected {len}",
            v.len()
        )));
    }
    match v.iter().position(|x| !x.is_finite()) {
        Some(k) => Err(saved_error(format!(
            "`{name}`[{k}] = {} is not finite",
            v[k]
        ))),
        None => Ok(v),
    }
}

/// The u64 array `name` of a saved state, exactly `N` words.
fn saved_words<const N: usize>(st: &ModelState, name: &str) -> Result<[u64; N]> {
    let v = st.word(name)?;
    v.try_into()
        .map_err(|_| saved_error(format!("`{name}` has {} values, expected {N}", v.len())))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sdpd::kernel::KernelKind;
    use crate::sdpd::{eos::Tait, kernel::AnyKernel, noise};

    fn lone_particle<const D: usize>(r0: Vector<D>, l: Matrix<D>, dt: f64) -> System<D> {
        // A lone particle's density is its self term W(0): use that as rho0.
        let kernel = AnyKernel::new(KernelKind::Lucy, D, 3.0);
        let fluid = Fluid::new(
            D,
            kernel,
            Tait {
                c: 10.0,
                rho0: kernel.w0(),
                p_background: 0.0,
            },
            1.0,
            0.0,
            1.0,
        );
        let cell = Cell::orthorhombic([10.0; D]);
        let mut s = System::new(
            Particles::new(vec![r0], 1.0),
            cell,
            fluid,
            noise::stream(1, 0),
            dt,
        )
        .unwrap();
        s.set_gradient(l);
        s
    }

    #[test]
    fn the_fallback_hint_is_said_once() {
        // At rest, no bonds: nothing in the state to blame, so the only hint is the fallback,
        // and a message that already says it (the density stop) gets none.
        let s = lone_particle(Vector::<2>::new(5.0, 5.0), Matrix::<2>::zeros(), 0.01);
        assert_eq!(s.stability_hints(true), "; lower time.dt_factor");
        assert_eq!(s.stability_hints(false), "");
    }

    #[test]
    fn a_particle_moving_with_the_affine_flow_stays_at_rest_in_cell_coordinates() {
        // Mixed gradient: extension + shear + rotation, traceless.
        let l = Matrix::<3>::new(0.02, 0.3, 0.0, -0.1, -0.05, 0.05, 0.0, 0.1, 0.03);
        let r0 = Vector::<3>::new(2.0, 7.0, 4.0);
        let mut s = lone_particle(r0, l, 0.01);
        let s0 = s.cell.to_fractional(&s.particles.pos[0]);
        for _ in 0..100 {
            s.step(false).unwrap();
        }
        assert_eq!(s.cell.remaps(), 0);
        let s1 = s.cell.to_fractional(&s.particles.pos[0]);
        assert!(
            (s1 - s0).norm() < 1e-13,
            "moved in cell coordinates: {}",
            (s1 - s0).norm()
        );
        // Long enough to remap: still the affine image of r0, modulo the lattice.
        for _ in 0..2000 {
            s.step(false).unwrap();
        }
        assert!(s.cell.remaps() > 0);
        let d = s
            .cell
            .minimum_image(&(s.particles.pos[0] - s.cell.deformation() * r0));
        assert!(d.norm() < 1e-10, "left the affine path by {}", d.norm());
    }
}
