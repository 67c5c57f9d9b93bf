//! The macroscale SDPD system: deterministic SPH particles (no thermal noise) with continuity
//! density, Tait pressure, Español–Revenga friction, a per-particle polymeric stress and a
//! body force, bounded by rigid walls made of wall particles (no-slip after Morris et al.
//! 1997).
//!
//! Storage is structure-of-arrays, fluid particles first, then wall particles; `wall[i]` is
//! `None` for fluid and `Some(w)` for a particle of wall w. The force on particle i is
//!
//!   f_i = sum_j [ (p_i/d_i^2 + p_j/d_j^2) F_ij r_ij                       (pressure)
//!                - (pi_i/d_i^2 + pi_j/d_j^2) . r_ij F_ij                    (polymer stress)
//!                - (a v_ij + b (v_ij . e_ij) e_ij) F_ij/(d_i d_j) ]         (friction)
//!         + m_i g                                                          (body force, fluid)
//!
//! with the conventions of DESIGN §8 (r_ij = r_i - r_j, F_ij = -W'/r >= 0) and the friction
//! coefficients a, b of [`Friction`] (shear and bulk viscosity). pi is a stress (tension
//! positive: pi = -p I reproduces the pressure term).
//!
//! Walls. Wall particles move rigidly with their wall's velocity; their number density is held
//! at d0 (the lattice value), so their pressure is the reference p(rho0) and they never
//! compress. Wall–wall pairs are skipped. For a fluid–wall pair the friction uses Morris'
//! extrapolated wall-particle velocity v_j = -(d_B/d_A) v_i + (1 + d_B/d_A) v_wall, d_A the
//! distance of the fluid particle to the wall surface and d_B that of the wall particle, i.e.
//! v_i - v_j = beta (v_i - v_wall) with beta = min(1 + d_B/d_A, beta_max) (Morris capped at
//! 1.5; the default here is 4, see `beta_max`). The
//! continuity rate uses the real wall velocity. In the pressure term of a fluid–wall pair the
//! wall particle takes the fluid particle's p/d^2 (a mirror, i.e. zeroth-order extrapolation
//! into the wall, as Adami et al. 2012 do without their hydrostatic term); in the polymer
//! term it takes the fluid particle's pi extrapolated linearly to its position,
//! pi_j = pi_i - r_ij . grad pi_i, with the Bonet–Lok corrected gradient of pi over the fluid
//! neighbours, divided by d_i^2. A uniform stress then exerts no force on the fluid next to a
//! wall and the full traction pi . n on the wall (a wall at zero stress would give half the
//! traction and a spurious force on the first fluid layers), and a linear stress has the
//! right divergence up to the wall (tested): the mirror alone transmits the stress averaged
//! over the first kernel radius, which made a coupled Oldroyd-B channel 3% too fast at 16
//! layers. Each wall is a plane (unit normal into the fluid, surface offset) moving with the
//! wall.
//!
//! The force the material exerts on wall w, `wall_force[w]`, is the sum of the pair forces
//! between its particles and the fluid (= minus the force the wall exerts on the fluid),
//! recomputed at every force evaluation by the owners of the fluid particles and summed over
//! all ranks in global-id order.
//!
//! Time integration: velocity Verlet in the DPD form (velocity-dependent friction evaluated
//! with the half-step velocity): v += dt/2 a, d += dt/2 dd/dt, x += dt v; forces and rates at
//! the new positions; v += dt/2 a, d += dt/2 dd/dt. Walls are translated by dt v_wall.
//!
//! Tensile-instability remedy. [`ContinuumSystem::artificial_stress`] (default none) adds the
//! pair force of [`super::remedy::artificial_stress`] to every non-wall–wall pair, from
//! per-particle tensors R_i computed at each evaluation from the particle's own density,
//! pressure and polymer stress (so ghosts compute their own); a wall particle mirrors the
//! fluid particle's R_i like p/d^2. Particle shifting, the other remedy, acts between steps
//! ([`super::remedy::shifting`]), from outside the system.
//!
//! Polymer-stress step limit. The polymer-stress part of the pair force is also summed per
//! particle ([`ContinuumSystem::polymer_force`]), giving [`StepLimits::polymer`]
//! = 0.25 sqrt(h m_i/|f_pi,i|) (the force limit applied to the largest stress gradient,
//! |f_pi| ~ m |div pi|/rho). When the polymer stress is itself a Newtonian viscous stress
//! recomputed from the velocity (the tensile validation's eta_p), the binding stability limit
//! is the diffusive one: [`ContinuumSystem::polymer_viscosity`] adds eta_p to eta in
//! [`StepLimits::viscous`].
//!
//! Decomposition. The particles are spread over the macro ranks in slabs along y
//! ([`super::decomp`]); each rank stores its owned particles first (`0..n_owned`), then the
//! ghosts it received. The pair list is rebuilt at every evaluation by [`PairGrid`], whose pair
//! order does not depend on the decomposition, and the wall forces are summed in global-id
//! order, so a run is bit-identical on any number of macro ranks. Any axis may be periodic
//! except axis 1. Failures (a density out of range, a step above its limit) are agreed on by
//! all ranks, so a bad step stops every rank instead of hanging the others.

use super::comm::Comm;
use super::decomp::{Record, Slabs};
use super::gradient::{apply_correction, GradientOptions, GradientStats};
use super::grid::{PairGrid, SKIP_TOGETHER, WANTED};
use super::remedy::ArtificialStress;
use crate::geometry::{Matrix, Vector};
use crate::sdpd::eos::Tait;
use crate::sdpd::kernel::{AnyKernel, Kernel};
use crate::sdpd::neighbor::PairList;
use crate::sdpd::viscous::Friction;
use crate::{Error, Result};

/// A planar rigid wall.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Wall<const D: usize> {
    /// Rigid velocity of the wall and all its particles [length/time].
    pub velocity: Vector<D>,
    /// Unit normal of the wall surface, pointing into the fluid.
    pub normal: Vector<D>,
    /// Surface offset s: the signed distance of x into the fluid is normal . x - s [length].
    pub surface: f64,
}

impl<const D: usize> Wall<D> {
    /// Signed distance of `x` from the wall surface, positive on the fluid side.
    pub fn distance(&self, x: &Vector<D>) -> f64 {
        self.normal.dot(x) - self.surface
    }

    /// Height of the surface along y when the wall is normal to y (`None` otherwise).
    pub fn height(&self) -> Option<f64> {
        let tangential: f64 = (0..D)
            .filter(|&k| k != 1)
            .map(|k| self.normal[k].abs())
            .sum();
        (tangential == 0.0 && self.normal[1] != 0.0).then(|| self.surface / self.normal[1])
    }
}

/// Material parameters of the macroscale fluid.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Material {
    /// Tait equation of state (its rho0 is the reference mass density).
    pub eos: Tait,
    /// Shear viscosity eta [viscosity].
    pub eta: f64,
    /// Bulk viscosity zeta [viscosity].
    pub zeta: f64,
}

/// The time-step limits of the macroscale system [time].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepLimits {
    /// 0.125 h/(c + |v|max).
    pub cfl: f64,
    /// 0.03125 h^2 rho0/max(eta + eta_p, zeta), eta_p = [`ContinuumSystem::polymer_viscosity`].
    pub viscous: f64,
    /// 0.25 sqrt(h/|a|max) (infinite when nothing accelerates).
    pub force: f64,
    /// 0.25 sqrt(h m_i/|f_pi,i|) over fluid particles, f_pi the polymer-stress force
    /// (infinite without polymer stress).
    pub polymer: f64,
}

impl StepLimits {
    /// The smallest limit and its name.
    pub fn min(&self) -> (f64, &'static str) {
        let mut best = (self.cfl, "cfl");
        if self.viscous < best.0 {
            best = (self.viscous, "viscous");
        }
        if self.force < best.0 {
            best = (self.force, "force");
        }
        if self.polymer < best.0 {
            best = (self.polymer, "polymer stress");
        }
        best
    }
}

/// The particles of a system before it is distributed: fluid `(position, velocity, mass)` and
/// wall particles `(position, wall index, mass)`. Global ids follow this order, fluid first.
#[derive(Debug, Clone, Default)]
pub struct Particles<const D: usize> {
    /// Fluid particles.
    pub fluid: Vec<(Vector<D>, Vector<D>, f64)>,
    /// Wall particles.
    pub wall: Vec<(Vector<D>, usize, f64)>,
}

impl<const D: usize> Particles<D> {
    /// Wall layers under a lattice column at `x` (its y ignored): `layers` particles of mass
    /// `m` at y = -(k + 1/2) dy for the bottom wall 0 and `top` + (k + 1/2) dy for wall 1.
    pub fn push_wall_layers(&mut self, mut x: Vector<D>, layers: usize, dy: f64, top: f64, m: f64) {
        for k in 0..layers {
            let d = (k as f64 + 0.5) * dy;
            x[1] = -d;
            self.wall.push((x, 0, m));
            x[1] = top + d;
            self.wall.push((x, 1, m));
        }
    }
}

/// The geometry and material of a macroscale system.
#[derive(Debug, Clone)]
pub struct Setup<const D: usize> {
    /// The walls.
    pub walls: Vec<Wall<D>>,
    /// Fluid material.
    pub material: Material,
    /// Kernel (its support is the cutoff h).
    pub kernel: AnyKernel,
    /// Period of each axis (`None`: open); axis 1 must be open.
    pub periodic: [Option<f64>; D],
    /// Initial number density d0, also the wall density [1/length^D].
    pub d0: f64,
    /// Body acceleration on the fluid [length/time^2].
    pub body: Vector<D>,
}

/// Macroscale SDPD particles of one macro rank, owned then ghosts (see the module
/// documentation).
#[derive(Debug, Clone)]
pub struct ContinuumSystem<const D: usize> {
    /// Positions [length]; periodic components are kept in [0, L).
    pub pos: Vec<Vector<D>>,
    /// Velocities [length/time] (wall particles: their wall's velocity).
    pub vel: Vec<Vector<D>>,
    /// Masses m [mass].
    pub mass: Vec<f64>,
    /// Number densities d [1/length^D] (continuity equation; walls fixed at d0).
    pub density: Vec<f64>,
    /// Tait pressures p(m d) [pressure].
    pub pressure: Vec<f64>,
    /// Polymeric stress pi per particle [pressure] (zero for walls).
    pub polymer_stress: Vec<Matrix<D>>,
    /// Solvent stress in stress form, [`Self::solvent_viscosity`] (L + L^T) of the corrected
    /// velocity gradient, per particle [pressure] (zero for walls and without it).
    pub solvent_stress: Vec<Matrix<D>>,
    /// The polymer stress's implicit part per particle [pressure]: a linear Maxwell element
    /// [`Self::implicit_polymer`] driven by the corrected velocity gradient at every step
    /// (zero for walls and without it).
    pub implicit_stress: Vec<Matrix<D>>,
    /// The same element driven as the micro boxes are, by the gradient sent at the start of
    /// each interval and held over it [pressure]: it lags as they do, so the micro stress less
    /// its interval mean is what the element does not describe (set by the coupling).
    pub implicit_shadow: Vec<Matrix<D>>,
    /// Broken-bond fraction of each particle's micro simulation (zero for walls and without
    /// micro simulations).
    pub broken_fraction: Vec<f64>,
    /// `None` for fluid particles, `Some(w)` for particles of wall `w`.
    pub wall: Vec<Option<usize>>,
    /// Global particle ids (fluid first, in the order of [`Particles`]).
    pub gid: Vec<u64>,
    /// Forces of the last evaluation [force] (valid on owned particles).
    pub force: Vec<Vector<D>>,
    /// Continuity rates dd/dt of the last evaluation (valid on owned particles).
    pub density_rate: Vec<f64>,
    /// The walls (identical on every rank).
    pub walls: Vec<Wall<D>>,
    /// Force the material exerts on each wall at the last evaluation, all ranks [force].
    pub wall_force: Vec<Vector<D>>,
    /// Body acceleration on fluid particles [length/time^2].
    pub body: Vector<D>,
    /// Wall density d0 (also the initial fluid density) [1/length^D].
    pub d0: f64,
    /// Cap of Morris' velocity extrapolation factor 1 + d_B/d_A (default 4: it guards
    /// d_A -> 0 only; Morris' 1.5 lets a lattice wall slip, see [`super::channel`]).
    pub beta_max: f64,
    /// Time [time].
    pub time: f64,
    /// Monaghan's artificial stress, the remedy the evaluation applies (default none).
    pub artificial_stress: Option<ArtificialStress>,
    /// Polymer-stress part of `force` at the last evaluation [force] (for the step limit).
    pub polymer_force: Vec<Vector<D>>,
    /// Viscosity of a polymer stress that is itself Newtonian, pi = eta_p (L + L^T), added to
    /// eta in the viscous step limit (0 otherwise) [viscosity].
    pub polymer_viscosity: f64,
    /// The share of the solvent viscosity carried in stress form [viscosity]: the pair
    /// friction's traction at a free surface is about two thirds of the Newtonian one, the
    /// stress form's is the Newtonian one (README, "Physics notes"). Set by the builder, kept
    /// up to date by [`Self::update_solvent_stress`] after every step; 0: all friction.
    pub solvent_viscosity: f64,
    /// The semi-implicit coupling's linear Maxwell element (`None`: explicit coupling).
    pub implicit_polymer: Option<ImplicitPolymer>,
    material: Material,
    friction: Friction,
    kernel: AnyKernel,
    periodic: [Option<f64>; D],
    n_owned: usize,
    n_global: usize,
    comm: Comm,
    /// Decomposed y range when no wall is normal to y.
    static_range: (f64, f64),
    grid: PairGrid<D>,
    mask: Vec<u8>,
    remedy_r: Vec<Matrix<D>>,
    pairs: PairList<D>,
    /// Corrected gradient d pi/d x_k of owned fluid particles (for the wall extrapolation).
    grad_pi: Vec<[Matrix<D>; D]>,
    /// (fluid gid, wall, force on the wall) of each fluid–wall pair of the evaluation.
    wall_rows: Vec<f64>,
    /// Owned particles sent as ghosts to the rank below and above at the last exchange.
    sent: [Vec<usize>; 2],
    kernel_f: Vec<f64>,
    /// W of each pair of the last evaluation.
    kernel_w: Vec<f64>,
    /// 1/d of every particle (scratch of the gradient loops).
    inv_density: Vec<f64>,
    p_d2: Vec<f64>,
    pi_d2: Vec<Matrix<D>>,
    /// Scratch: the stress each evaluation applies, polymer plus solvent stress form.
    stress: Vec<Matrix<D>>,
}

/// Refuse a periodic axis 1 (it carries the walls and the slabs) and periodic lengths below
/// three kernel radii.
fn check_periodic<const D: usize>(setup: &Setup<D>) -> Result<()> {
    let h = setup.kernel.support();
    if setup.periodic.get(1).copied().flatten().is_some() {
        return Err(Error::numerics(
            "continuum: axis 1 (y) carries the walls and the slabs and cannot be periodic",
        ));
    }
    for (k, p) in setup.periodic.iter().enumerate() {
        if let Some(l) = *p {
            if l < 3.0 * h {
                return Err(Error::numerics(format!(
                    "continuum: periodic length {l} along axis {k} is below three kernel \
                     radii {}",
                    3.0 * h
                )));
            }
        }
    }
    Ok(())
}

impl<const D: usize> ContinuumSystem<D> {
    /// Distribute `particles` over the macro ranks of `comm` (every rank passes the same
    /// list), all at number density d0, and evaluate the forces once so that [`Self::limits`]
    /// is meaningful right away.
    pub fn new(particles: Particles<D>, setup: Setup<D>, comm: Comm) -> Result<Self> {
        check_periodic(&setup)?;
        let (mut ylo, mut yhi) = (f64::INFINITY, f64::NEG_INFINITY);
        for (x, _, _) in &particles.fluid {
            ylo = ylo.min(x[1]);
            yhi = yhi.max(x[1]);
        }
        let n_global = particles.fluid.len() + particles.wall.len();
        let mut s = Self::empty(setup, comm, (ylo, yhi), n_global);
        s.place(particles)?;
        s.exchange()?;
        s.evaluate()?;
        Ok(s)
    }

    /// The system of `setup` with no particle yet (`n_global` to come; `static_range` the
    /// y range decomposed when no wall is normal to y).
    fn empty(setup: Setup<D>, comm: Comm, static_range: (f64, f64), n_global: usize) -> Self {
        ContinuumSystem {
            pos: Vec::new(),
            vel: Vec::new(),
            mass: Vec::new(),
            density: Vec::new(),
            pressure: Vec::new(),
            polymer_stress: Vec::new(),
            solvent_stress: Vec::new(),
            implicit_stress: Vec::new(),
            implicit_shadow: Vec::new(),
            broken_fraction: Vec::new(),
            wall: Vec::new(),
            gid: Vec::new(),
            force: Vec::new(),
            density_rate: Vec::new(),
            wall_force: vec![Vector::<D>::zeros(); setup.walls.len()],
            walls: setup.walls,
            body: setup.body,
            d0: setup.d0,
            beta_max: 4.0,
            time: 0.0,
            artificial_stress: None,
            polymer_force: Vec::new(),
            polymer_viscosity: 0.0,
            solvent_viscosity: 0.0,
            implicit_polymer: None,
            friction: Friction::new(D, setup.material.eta, setup.material.zeta),
            material: setup.material,
            kernel: setup.kernel,
            periodic: setup.periodic,
            n_owned: 0,
            n_global,
            comm,
            static_range,
            grid: PairGrid::default(),
            mask: Vec::new(),
            remedy_r: Vec::new(),
            grad_pi: Vec::new(),
            wall_rows: Vec::new(),
            sent: [Vec::new(), Vec::new()],
            pairs: PairList::default(),
            kernel_f: Vec::new(),
            kernel_w: Vec::new(),
            inv_density: Vec::new(),
            p_d2: Vec::new(),
            pi_d2: Vec::new(),
            stress: Vec::new(),
        }
    }

    /// Take the particles of `particles` this rank's slab owns (global ids: fluid first,
    /// then walls), at density d0, wall particles at their wall's velocity.
    fn place(&mut self, particles: Particles<D>) -> Result<()> {
        let slabs = self.slabs()?;
        let me = self.comm.rank();
        let fluid = particles.fluid.into_iter().map(|(x, v, m)| (x, v, m, None));
        let wall = particles
            .wall
            .into_iter()
            .map(|(x, w, m)| (x, Vector::zeros(), m, Some(w)));
        for (gid, (mut x, mut v, m, w)) in fluid.chain(wall).enumerate() {
            if let Some(w) = w {
                if w >= self.walls.len() {
                    return Err(Error::numerics(format!(
                        "continuum: wall index {w} out of range"
                    )));
                }
                v = self.walls[w].velocity;
            }
            self.wrap(&mut x);
            if slabs.owner(x[1]) == me {
                self.push(Record {
                    gid: gid as u64,
                    wall: w,
                    mass: m,
                    pos: x,
                    vel: v,
                    density: self.d0,
                    polymer_stress: Matrix::<D>::zeros(),
                    solvent_stress: Matrix::<D>::zeros(),
                    implicit_stress: Matrix::<D>::zeros(),
                    implicit_shadow: Matrix::<D>::zeros(),
                    broken_fraction: 0.0,
                });
            }
        }
        self.n_owned = self.pos.len();
        let counts = self.comm.all_gather(&[self.n_owned as f64]);
        if me == 0 && slabs.count > 1 {
            log::info!(
                "macro decomposition: {} slab(s) along y, {:.4} thick; particles per rank {:?}",
                slabs.count,
                slabs.thickness(),
                counts.iter().map(|&c| c as usize).collect::<Vec<_>>()
            );
        }
        Ok(())
    }

    fn push(&mut self, r: Record<D>) {
        self.pos.push(r.pos);
        self.vel.push(r.vel);
        self.mass.push(r.mass);
        self.density.push(r.density);
        self.pressure.push(0.0);
        self.polymer_stress.push(r.polymer_stress);
        self.solvent_stress.push(r.solvent_stress);
        self.implicit_stress.push(r.implicit_stress);
        self.implicit_shadow.push(r.implicit_shadow);
        self.broken_fraction.push(r.broken_fraction);
        self.wall.push(r.wall);
        self.gid.push(r.gid);
        self.force.push(Vector::<D>::zeros());
        self.density_rate.push(0.0);
    }

    fn record(&self, i: usize) -> Record<D> {
        Record {
            gid: self.gid[i],
            wall: self.wall[i],
            mass: self.mass[i],
            pos: self.pos[i],
            vel: self.vel[i],
            density: self.density[i],
            polymer_stress: self.polymer_stress[i],
            solvent_stress: self.solvent_stress[i],
            implicit_stress: self.implicit_stress[i],
            implicit_shadow: self.implicit_shadow[i],
            broken_fraction: self.broken_fraction[i],
        }
    }

    /// Copy particle `from` over particle `to` (every per-particle field).
    fn move_particle(&mut self, from: usize, to: usize) {
        self.pos[to] = self.pos[from];
        self.vel[to] = self.vel[from];
        self.mass[to] = self.mass[from];
        self.density[to] = self.density[from];
        self.pressure[to] = self.pressure[from];
        self.polymer_stress[to] = self.polymer_stress[from];
        self.solvent_stress[to] = self.solvent_stress[from];
        self.implicit_stress[to] = self.implicit_stress[from];
        self.implicit_shadow[to] = self.implicit_shadow[from];
        self.broken_fraction[to] = self.broken_fraction[from];
        self.wall[to] = self.wall[from];
        self.gid[to] = self.gid[from];
        self.force[to] = self.force[from];
        self.density_rate[to] = self.density_rate[from];
    }

    fn truncate(&mut self, n: usize) {
        self.pos.truncate(n);
        self.vel.truncate(n);
        self.mass.truncate(n);
        self.density.truncate(n);
        self.pressure.truncate(n);
        self.polymer_stress.truncate(n);
        self.solvent_stress.truncate(n);
        self.implicit_stress.truncate(n);
        self.implicit_shadow.truncate(n);
        self.broken_fraction.truncate(n);
        self.wall.truncate(n);
        self.gid.truncate(n);
        self.force.truncate(n);
        self.density_rate.truncate(n);
    }

    fn wrap(&self, x: &mut Vector<D>) {
        for k in 0..D {
            if let Some(l) = self.periodic[k] {
                x[k] = x[k].rem_euclid(l);
            }
        }
    }

    /// Number of particles this rank owns (they come first; the rest are ghosts).
    pub fn n_owned(&self) -> usize {
        self.n_owned
    }

    /// Number of particles on all ranks, fluid and walls.
    pub fn n_global(&self) -> usize {
        self.n_global
    }

    /// Owned fluid particles.
    pub fn owned_fluid(&self) -> impl Iterator<Item = usize> + '_ {
        (0..self.n_owned).filter(move |&i| self.wall[i].is_none())
    }

    /// Period of each axis (`None`: open).
    pub fn periodic(&self) -> [Option<f64>; D] {
        self.periodic
    }

    /// The pair list of the last evaluation (half list, no wall–wall pairs; every pair has an
    /// owned particle) and the kernel F of each pair.
    pub fn pairs(&self) -> (&PairList<D>, &[f64]) {
        (&self.pairs, &self.kernel_f)
    }

    /// The kernel W of each pair of [`Self::pairs`].
    pub fn pair_kernel_w(&self) -> &[f64] {
        &self.kernel_w
    }

    /// Whether particle `i` belongs to a wall.
    pub fn is_wall(&self, i: usize) -> bool {
        self.wall[i].is_some()
    }

    /// The kernel.
    pub fn kernel(&self) -> &AnyKernel {
        &self.kernel
    }

    /// The fluid material.
    pub fn material(&self) -> &Material {
        &self.material
    }

    /// The macro group's communicator.
    pub fn comm(&self) -> &Comm {
        &self.comm
    }

    /// The current slabs (they follow the walls normal to y).
    pub fn slabs(&self) -> Result<Slabs> {
        let heights: Vec<f64> = self.walls.iter().filter_map(|w| w.height()).collect();
        let (lo, hi) = if heights.len() >= 2 {
            (
                heights.iter().copied().fold(f64::INFINITY, f64::min),
                heights.iter().copied().fold(f64::NEG_INFINITY, f64::max),
            )
        } else {
            self.static_range
        };
        let slabs = Slabs {
            lo,
            hi,
            count: self.comm.size(),
        };
        let h = self.kernel.support();
        if slabs.count > 1 && (slabs.thickness() < h || slabs.thickness().is_nan()) {
            return Err(Error::numerics(format!(
                "continuum: {} macro ranks cut the height {} into slabs of {} < the kernel \
                 radius {h}; use fewer macro ranks (run.macro_ranks) or a finer resolution",
                slabs.count,
                hi - lo,
                slabs.thickness()
            )));
        }
        Ok(slabs)
    }

    /// Time-step limits at the current state (forces of the last evaluation), agreed over
    /// all ranks.
    pub fn limits(&self) -> StepLimits {
        let h = self.kernel.support();
        // Maxima of |v|, |a| and |f_pi|/m over the owned particles, then over the ranks.
        let mut m = [0.0f64; 3];
        for i in 0..self.n_owned {
            m[0] = m[0].max(self.vel[i].norm());
            if self.wall[i].is_none() {
                m[1] = m[1].max((self.force[i] / self.mass[i]).norm());
                m[2] = m[2].max(self.polymer_force[i].norm() / self.mass[i]);
            }
        }
        self.comm.max(&mut m);
        let [vmax, amax, pmax] = m;
        let implicit = self.implicit_polymer.map_or(0.0, |m| m.eta);
        let visc = (self.material.eta + self.polymer_viscosity + self.solvent_viscosity + implicit)
            .max(self.material.zeta);
        StepLimits {
            cfl: 0.125 * h / (self.material.eos.c + vmax),
            viscous: 0.03125 * h * h * self.material.eos.rho0 / visc,
            force: if amax > 0.0 {
                0.25 * (h / amax).sqrt()
            } else {
                f64::INFINITY
            },
            polymer: if pmax > 0.0 {
                0.25 * (h / pmax).sqrt()
            } else {
                f64::INFINITY
            },
        }
    }

    /// Advance by `dt` (velocity Verlet, see the module documentation). A `dt` above any limit
    /// is an error and leaves the state untouched.
    pub fn step(&mut self, dt: f64) -> Result<()> {
        let (lim, name) = self.limits().min();
        if !(dt > 0.0 && dt <= lim) {
            return Err(Error::numerics(format!(
                "continuum: time step {dt} exceeds the {name} limit {lim} at t = {}",
                self.time
            )));
        }
        self.half_kick(dt);
        for i in 0..self.n_owned {
            let v = match self.wall[i] {
                Some(w) => self.walls[w].velocity,
                None => self.vel[i],
            };
            let mut x = self.pos[i] + v * dt;
            self.wrap(&mut x);
            self.pos[i] = x;
        }
        for w in self.walls.iter_mut() {
            w.surface += dt * w.normal.dot(&w.velocity);
        }
        self.time += dt;
        self.exchange()?;
        self.evaluate()?;
        self.half_kick(dt);
        let bad = self.density[..self.n_owned]
            .iter()
            .zip(&self.wall)
            .position(|(d, w)| w.is_none() && !(d.is_finite() && *d > 0.0));
        self.agree(bad.map_or(Ok(()), |i| {
            Err(Error::numerics(format!(
                "continuum: density {} of particle {} at {:?} at t = {}",
                self.density[i], self.gid[i], self.pos[i], self.time
            )))
        }))
    }

    /// One step towards `stop`, the one rule for reaching a target time: `safety` times the
    /// smallest limit, except that the last two steps before `stop` split what remains
    /// evenly (no sliver step at the end) and the time lands exactly on `stop` once within
    /// rounding of it. Returns the step taken.
    pub fn step_toward(&mut self, stop: f64, safety: f64) -> Result<f64> {
        let remaining = stop - self.time;
        let dt = safety * self.limits().min().0;
        let dt = if remaining <= dt {
            remaining
        } else if remaining < 2.0 * dt {
            0.5 * remaining
        } else {
            dt
        };
        self.step(dt)?;
        if (stop - self.time).abs() <= 1e-12 * stop.max(1.0) {
            self.time = stop;
        }
        self.update_stress_forms(dt);
        Ok(dt)
    }

    /// Step until `time` is reached exactly ([`Self::step_toward`]). Returns the steps taken.
    pub fn advance_to(&mut self, time: f64, safety: f64) -> Result<u64> {
        let mut steps = 0;
        while self.time < time {
            self.step_toward(time, safety)?;
            steps += 1;
        }
        Ok(steps)
    }

    /// Move the polymer stress of owned particles by global id a fraction `w` in (0, 1]
    /// towards the given stresses (an exponential time filter; `w` = 1 sets them exactly).
    /// Ids not owned here are ignored.
    pub fn filter_polymer_stress(
        &mut self,
        stresses: impl IntoIterator<Item = (u64, Matrix<D>)>,
        w: f64,
    ) {
        let index = self.owned_index();
        for (id, pi) in stresses {
            if let Some(&i) = index.get(&id) {
                let old = &mut self.polymer_stress[i];
                *old = filter_step(old, &pi, w);
            }
        }
    }

    /// Set the micro broken-bond fraction of owned particles by global id (ids not owned
    /// here are ignored).
    pub fn set_broken_fraction(&mut self, fractions: impl IntoIterator<Item = (u64, f64)>) {
        let index = self.owned_index();
        for (id, f) in fractions {
            if let Some(&i) = index.get(&id) {
                self.broken_fraction[i] = f;
            }
        }
    }

    /// Local index of each owned particle by global id.
    fn owned_index(&self) -> std::collections::HashMap<u64, usize> {
        (0..self.n_owned).map(|i| (self.gid[i], i)).collect()
    }

    /// Turn a rank-local outcome into one every rank shares: if any rank failed, all fail
    /// (the failing ranks with their own message).
    pub fn agree(&self, local: Result<()>) -> Result<()> {
        if self.comm.any(local.is_err()) {
            crate::error::mark_shared();
            local?;
            return Err(Error::numerics(format!(
                "continuum: stopped at t = {} because another macro rank failed (its message \
                 is above)",
                self.time
            )));
        }
        Ok(())
    }

    fn half_kick(&mut self, dt: f64) {
        for i in 0..self.n_owned {
            match self.wall[i] {
                None => {
                    self.vel[i] += self.force[i] * (0.5 * dt / self.mass[i]);
                    self.density[i] += 0.5 * dt * self.density_rate[i];
                }
                Some(w) => self.vel[i] = self.walls[w].velocity,
            }
        }
    }

    /// Migrate owned particles that left their slab and refresh the ghosts.
    fn exchange(&mut self) -> Result<()> {
        self.truncate(self.n_owned);
        if self.comm.size() == 1 {
            return Ok(());
        }
        // The slabs follow the walls, which every rank moves identically: a too-thin slab
        // is an error on every rank at once, no agreement needed.
        let slabs = self.slabs()?;
        let me = self.comm.rank();
        // Migration.
        let (mut down, mut up) = (Vec::new(), Vec::new());
        let mut keep = Vec::with_capacity(self.n_owned);
        let mut far = None;
        for i in 0..self.n_owned {
            let k = slabs.owner(self.pos[i][1]);
            if k == me {
                keep.push(i);
            } else if k + 1 == me {
                self.record(i).pack(&mut down);
            } else if k == me + 1 {
                self.record(i).pack(&mut up);
            } else {
                far = Some(i);
            }
        }
        self.agree(far.map_or(Ok(()), |i| {
            Err(Error::numerics(format!(
                "continuum: particle {} at {:?} crossed more than one slab in one step at t = \
                 {}; the step is too large or the slabs too thin",
                self.gid[i], self.pos[i], self.time
            )))
        }))?;
        let (from_below, from_above) = self.comm.shift(&down, &up);
        // Compact the kept particles in place, in their order (no copy of the whole slab).
        if keep.len() < self.n_owned {
            for (w, &i) in keep.iter().enumerate() {
                if w != i {
                    self.move_particle(i, w);
                }
            }
            self.truncate(keep.len());
        }
        for r in Record::<D>::unpack_all(&from_below)
            .into_iter()
            .chain(Record::<D>::unpack_all(&from_above))
        {
            self.push(r);
        }
        self.n_owned = self.pos.len();
        // Ghosts: owned particles within h (plus round-off) of a slab boundary.
        let band = self.kernel.support() * (1.0 + 1e-9);
        let (lower, upper) = (slabs.lower(me), slabs.upper(me));
        let (mut down, mut up) = (Vec::new(), Vec::new());
        self.sent = [Vec::new(), Vec::new()];
        for i in 0..self.n_owned {
            let y = self.pos[i][1];
            if y < lower + band {
                self.record(i).pack(&mut down);
                self.sent[0].push(i);
            }
            if y >= upper - band {
                self.record(i).pack(&mut up);
                self.sent[1].push(i);
            }
        }
        let (from_below, from_above) = self.comm.shift(&down, &up);
        for r in Record::<D>::unpack_all(&from_below)
            .into_iter()
            .chain(Record::<D>::unpack_all(&from_above))
        {
            self.push(r);
        }
        Ok(())
    }

    /// Send the ghosts' owners' current velocities and densities again (the ghosts keep those
    /// of the last exchange, i.e. of the half step, while the owners completed the step).
    /// Collective; the ghosts are in the order of the last exchange.
    pub fn refresh_ghosts(&mut self) {
        if self.comm.size() == 1 {
            return;
        }
        let pack = |list: &[usize]| -> Vec<f64> {
            list.iter()
                .flat_map(|&i| self.vel[i].iter().copied().chain([self.density[i]]))
                .collect()
        };
        let (down, up) = (pack(&self.sent[0]), pack(&self.sent[1]));
        let (from_below, from_above) = self.comm.shift(&down, &up);
        let fresh = from_below
            .chunks_exact(D + 1)
            .chain(from_above.chunks_exact(D + 1));
        for (i, v) in (self.n_owned..self.pos.len()).zip(fresh) {
            self.vel[i] = Vector::<D>::from_column_slice(&v[..D]);
            self.density[i] = v[D];
        }
    }

    /// Rebuild the pair list and evaluate pressures, forces, continuity rates and wall forces
    /// at the current state (owned particles; ghosts must be current).
    pub fn evaluate(&mut self) -> Result<()> {
        // The three parts stay out of line (#[inline(never)]): inlined into one body, the pair
        // loop compiled to ~4% more instructions (cachegrind, the Newtonian tensile film).
        self.find_pairs()?;
        self.particle_terms();
        self.pair_forces();
        self.sum_wall_forces();
        Ok(())
    }

    /// The pairs within the kernel support (agreed on by all ranks) and their kernel values.
    #[inline(never)]
    fn find_pairs(&mut self) -> Result<()> {
        let h = self.kernel.support();
        let n = self.pos.len();
        self.mask.clear();
        for i in 0..n {
            let owned = if i < self.n_owned { WANTED } else { 0 };
            let wall = if self.wall[i].is_some() {
                SKIP_TOGETHER
            } else {
                0
            };
            self.mask.push(owned | wall);
        }
        let found = self.grid.pairs(
            &self.pos,
            &self.gid,
            &self.mask,
            &self.periodic,
            h,
            &mut self.pairs,
        );
        self.agree(found)?;
        self.kernel_f.clear();
        self.kernel_w.clear();
        let kernel = self.kernel;
        for &r in &self.pairs.r {
            let (w, f) = kernel.w_f(r);
            self.kernel_w.push(w);
            self.kernel_f.push(f);
        }
        Ok(())
    }

    /// Per-particle terms of the pair forces (pressure, p/d^2, pi/d^2, the artificial
    /// stress, the polymer-stress gradients of the wall extrapolation), the forces reset to
    /// the body force and the rates to zero.
    #[inline(never)]
    fn particle_terms(&mut self) {
        let n = self.pos.len();
        self.p_d2.clear();
        self.pi_d2.clear();
        self.stress.clear();
        if self.solvent_viscosity == 0.0 && self.implicit_polymer.is_none() {
            self.stress.extend_from_slice(&self.polymer_stress);
        } else {
            let parts = self.polymer_stress.iter().zip(&self.solvent_stress);
            let all = parts.zip(&self.implicit_stress);
            self.stress.extend(all.map(|((p, s), i)| p + s + i));
        }
        for i in 0..n {
            if self.wall[i].is_some() {
                self.density[i] = self.d0;
            }
            self.pressure[i] = self.material.eos.pressure(self.mass[i] * self.density[i]);
            let d2 = self.density[i] * self.density[i];
            self.p_d2.push(self.pressure[i] / d2);
            self.pi_d2.push(self.stress[i] / d2);
        }
        // Artificial stress: per-particle tensors R_i from each particle's own density,
        // pressure and polymer (and solvent) stress.
        match &self.artificial_stress {
            Some(a) => a.particle_terms(
                &self.density,
                &self.pressure,
                &self.stress,
                &mut self.remedy_r,
            ),
            None => self.remedy_r.clear(),
        }
        for i in 0..n {
            self.force[i] = match self.wall[i] {
                None => self.body * self.mass[i],
                Some(_) => Vector::<D>::zeros(),
            };
        }
        self.polymer_force.clear();
        self.polymer_force.resize(n, Vector::<D>::zeros());
        self.density_rate.fill(0.0);
        self.polymer_stress_gradients();
    }

    /// The pair loop: pressure, polymer, friction and artificial-stress forces, continuity
    /// rates, and the rows of the wall forces.
    #[inline(never)]
    fn pair_forces(&mut self) {
        self.wall_rows.clear();
        let (a, b) = (self.friction.a, self.friction.b);
        for k in 0..self.pairs.len() {
            let (i, j, rij) = self.fluid_first(k);
            // A fluid–wall pair is the business of the fluid particle's owner.
            if self.wall[j].is_some() && i >= self.n_owned {
                continue;
            }
            let r = self.pairs.r[k];
            let f = self.kernel_f[k];
            let e = if r > 0.0 {
                rij * (1.0 / r)
            } else {
                Vector::<D>::zeros()
            };
            let real_vij = self.vel[i] - self.vel[j];
            let vij = self.relative_velocity(i, j);
            // Fluid–wall pairs mirror the fluid particle's p/d^2 onto the wall particle and
            // extrapolate its pi linearly (see the module documentation).
            let (pj, pij) = match self.wall[j] {
                None => (self.p_d2[j], self.pi_d2[j]),
                Some(_) => {
                    let mut pi = self.stress[i];
                    for (q, g) in self.grad_pi[i].iter().enumerate() {
                        pi -= g * rij[q];
                    }
                    (self.p_d2[i], pi / (self.density[i] * self.density[i]))
                }
            };
            let fp = rij * ((self.p_d2[i] + pj) * f);
            let fs = (self.pi_d2[i] + pij) * rij * (-f);
            let w = f / (self.density[i] * self.density[j]);
            let fv = (vij * a + e * (b * e.dot(&vij))) * (-w);
            // Artificial-stress pair force; a wall particle takes the fluid particle's R_i
            // (mirror).
            let rj = if self.wall[j].is_some() { i } else { j };
            let fa = match &self.artificial_stress {
                Some(stress) => stress.pair_force(&self.remedy_r, i, rj, &self.kernel, r, f, &rij),
                None => Vector::<D>::zeros(),
            };
            let total = fp + fs + fv + fa;
            self.force[i] += total;
            self.force[j] -= total;
            self.polymer_force[i] += fs;
            self.polymer_force[j] -= fs;
            let rate = -f * rij.dot(&real_vij);
            self.density_rate[i] += rate;
            self.density_rate[j] += rate;
            if let Some(w) = self.wall[j] {
                self.wall_rows.push(self.gid[i] as f64);
                self.wall_rows.push(w as f64);
                self.wall_rows.extend((-total).iter());
            }
        }
    }

    /// Pair k as (i, j, r_ij) with the fluid particle first in a fluid–wall pair (wall–wall
    /// pairs are not in the list).
    #[inline(always)]
    fn fluid_first(&self, k: usize) -> (usize, usize, Vector<D>) {
        let (i, j) = (self.pairs.i[k] as usize, self.pairs.j[k] as usize);
        if self.wall[i].is_some() {
            (j, i, -self.pairs.rij[k])
        } else {
            (i, j, self.pairs.rij[k])
        }
    }

    /// v_i - v_j of a pair with i fluid, with Morris' extrapolated velocity for a wall
    /// particle j (see the module documentation).
    #[inline(always)]
    fn relative_velocity(&self, i: usize, j: usize) -> Vector<D> {
        match self.wall[j] {
            None => self.vel[i] - self.vel[j],
            Some(w) => {
                let wall = &self.walls[w];
                let h = self.kernel.support();
                let d_a = wall.distance(&self.pos[i]).max(1e-12 * h);
                let d_b = (-wall.distance(&self.pos[j])).max(0.0);
                let beta = (1.0 + d_b / d_a).min(self.beta_max);
                (self.vel[i] - wall.velocity) * beta
            }
        }
    }

    /// Recompute the stress-form solvent stress [`Self::solvent_viscosity`] (L + L^T) of the
    /// owned fluid particles from the corrected velocity gradient (no-op at 0): after every
    /// step, so the next step's force uses it (a one-step lag, first order in dt like the
    /// coupling's stress hold). Returns the particles whose gradient fell back to the plain
    /// one. Collective.
    pub fn update_solvent_stress(&mut self) -> usize {
        self.update_stress_forms(0.0)
    }

    /// [`Self::update_solvent_stress`], and the implicit Maxwell element advanced by `dt`
    /// (0: only its instantaneous, lambda = 0, form), from one velocity gradient. Returns the
    /// gradient fallbacks. Collective.
    pub fn update_stress_forms(&mut self, dt: f64) -> usize {
        let eta = self.solvent_viscosity;
        let implicit = self.implicit_polymer;
        if eta == 0.0 && implicit.is_none() {
            return 0;
        }
        let (grad, stats) = self.velocity_gradients(&GradientOptions::default());
        for i in 0..self.n_owned {
            if self.wall[i].is_none() {
                let d = grad[i] + grad[i].transpose();
                self.solvent_stress[i] = d * eta;
                if let Some(m) = implicit {
                    self.implicit_stress[i] = m.advanced(&self.implicit_stress[i], &grad[i], dt);
                }
            }
        }
        stats.fallbacks
    }

    /// Velocity gradient L_ab = dv_a/dx_b of every owned fluid particle (zero for wall
    /// particles), from the pairs of the last evaluation and the current velocities, with the
    /// Bonet–Lok correction of [`super::gradient`] where it is well conditioned. Wall
    /// neighbours enter with Morris' extrapolated velocity, as in the friction, so a linear
    /// profile is exact up to the wall. Collective (it refreshes the ghosts' velocities and densities).
    pub fn velocity_gradients(
        &mut self,
        opts: &GradientOptions,
    ) -> (Vec<Matrix<D>>, GradientStats) {
        self.refresh_ghosts();
        let n = self.n_owned;
        let mut g = vec![Matrix::<D>::zeros(); n];
        let mut moment = vec![Matrix::<D>::zeros(); n];
        // Volumes 1/d once per particle rather than once per pair (the same bits).
        self.inv_density.clear();
        self.inv_density
            .extend(self.density.iter().map(|d| 1.0 / d));
        for k in 0..self.pairs.len() {
            let (i, j, rij) = self.fluid_first(k);
            let fr = rij * self.kernel_f[k];
            let gij = self.relative_velocity(i, j) * fr.transpose();
            let mij = rij * fr.transpose();
            for (a, b) in [(i, j), (j, i)] {
                if a < n && self.wall[a].is_none() {
                    let vb = self.inv_density[b];
                    g[a] += gij * vb;
                    moment[a] += mij * vb;
                }
            }
        }
        if !opts.correct {
            return (g, GradientStats::default());
        }
        // Wall particles keep a zero gradient and are not counted.
        let mut stats = apply_correction(&mut g, &moment, opts);
        for i in (0..n).filter(|&i| self.wall[i].is_some()) {
            g[i] = Matrix::<D>::zeros();
        }
        let walls = stats
            .fallback_ids
            .iter()
            .filter(|&&i| self.wall[i as usize].is_some())
            .count();
        stats
            .fallback_ids
            .retain(|&i| self.wall[i as usize].is_none());
        stats.fallbacks -= walls;
        (g, stats)
    }

    /// Wall forces: the fluid–wall pair forces, computed by the ranks owning the fluid
    /// particles, gathered and summed in order of fluid global id (stable, so in pair order
    /// for one particle): the same sum on any number of ranks.
    fn sum_wall_forces(&mut self) {
        for i in 0..self.n_owned {
            if self.wall[i].is_some() {
                self.density_rate[i] = 0.0;
            }
        }
        let all = self.comm.all_gather(&self.wall_rows);
        let mut rows: Vec<&[f64]> = all.chunks_exact(2 + D).collect();
        rows.sort_by(|a, b| a[0].total_cmp(&b[0]));
        self.wall_force.fill(Vector::<D>::zeros());
        for r in rows {
            self.wall_force[r[1] as usize] += Vector::<D>::from_column_slice(&r[2..]);
        }
    }

    /// d pi/d x_k of every owned fluid particle from its fluid neighbours, Bonet–Lok
    /// corrected (exact for a linear stress field, also next to a wall or a free surface,
    /// where half the support is empty); zero where the correction is ill conditioned or
    /// no particle carries polymer stress.
    fn polymer_stress_gradients(&mut self) {
        let n = self.pos.len();
        self.grad_pi.clear();
        self.grad_pi.resize(n, [Matrix::<D>::zeros(); D]);
        let zero = Matrix::<D>::zeros();
        if self.stress.iter().all(|p| *p == zero) {
            return;
        }
        let mut moment = vec![zero; n];
        self.inv_density.clear();
        self.inv_density
            .extend(self.density.iter().map(|d| 1.0 / d));
        for k in 0..self.pairs.len() {
            let (i, j) = (self.pairs.i[k] as usize, self.pairs.j[k] as usize);
            if self.wall[i].is_some() || self.wall[j].is_some() {
                continue;
            }
            let fr = self.pairs.rij[k] * self.kernel_f[k];
            let dpi = self.stress[i] - self.stress[j];
            let m = self.pairs.rij[k] * fr.transpose();
            for (a, b) in [(i, j), (j, i)] {
                if a < self.n_owned {
                    let vb = self.inv_density[b];
                    moment[a] += m * vb;
                    for q in 0..D {
                        self.grad_pi[a][q] += dpi * (fr[q] * vb);
                    }
                }
            }
        }
        let opts = GradientOptions::default();
        for i in 0..self.n_owned {
            let inverse = (super::gradient::spd_condition(&moment[i]) <= opts.max_condition)
                .then(|| moment[i].try_inverse())
                .flatten();
            let g = self.grad_pi[i];
            self.grad_pi[i] = match inverse {
                // grad_k pi = sum_q (M^-1)_kq g_q, g_q = sum_j V_j (pi_i - pi_j) F r_ij,q.
                Some(b) => {
                    std::array::from_fn(|kk| (0..D).fold(zero, |acc, q| acc + g[q] * b[(kk, q)]))
                }
                None => [zero; D],
            };
        }
    }

    /// Every rank's owned particles, sorted by global id, on every rank (for output).
    pub fn gather(&self) -> Vec<Record<D>> {
        let mut local = Vec::with_capacity(self.n_owned * Record::<D>::LEN);
        for i in 0..self.n_owned {
            self.record(i).pack(&mut local);
        }
        let mut all = Record::<D>::unpack_all(&self.comm.all_gather(&local));
        all.sort_by_key(|r| r.gid);
        all
    }

    /// Numbers per row of [`Self::checkpoint_part`]'s dynamics: gid, force, continuity rate,
    /// polymer-stress force.
    const DYNAMICS: usize = 2 + 2 * D;

    /// This rank's part of a checkpoint: the packed records of its owned particles, their
    /// forces and rates of the last evaluation (a velocity-Verlet step starts from them, and
    /// they are not recomputed on restart: the polymer stress and the shifting changed the
    /// state since they were evaluated), and on macro rank 0 the globals: time, then per wall
    /// velocity, normal, surface offset and the force on it.
    pub fn checkpoint_part(&self) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
        let mut records = Vec::with_capacity(self.n_owned * Record::<D>::LEN);
        let mut dynamics = Vec::with_capacity(self.n_owned * Self::DYNAMICS);
        for i in 0..self.n_owned {
            self.record(i).pack(&mut records);
            dynamics.push(self.gid[i] as f64);
            dynamics.extend(self.force[i].iter());
            dynamics.push(self.density_rate[i]);
            dynamics.extend(self.polymer_force[i].iter());
        }
        let mut globals = Vec::new();
        if self.comm.rank() == 0 {
            globals.push(self.time);
            for (w, f) in self.walls.iter().zip(&self.wall_force) {
                globals.extend(w.velocity.iter());
                globals.extend(w.normal.iter());
                globals.push(w.surface);
                globals.extend(f.iter());
            }
        }
        (records, dynamics, globals)
    }

    /// Continue from a checkpoint: every rank passes all ranks' parts of
    /// [`Self::checkpoint_part`] (concatenated, from any number of ranks) and keeps the
    /// particles of its own slab. The system continues bit for bit as the one that wrote
    /// the parts. Collective.
    pub fn restore(&mut self, records: &[f64], dynamics: &[f64], globals: &[f64]) -> Result<()> {
        let bad = |why: String| Error::Io(format!("checkpoint does not fit this system: {why}"));
        let per_wall = 3 * D + 1;
        if globals.len() != 1 + self.walls.len() * per_wall {
            return Err(bad(format!(
                "{} wall values for {} walls",
                globals.len(),
                self.walls.len()
            )));
        }
        let all = Record::<D>::unpack_all(records);
        if records.len() % Record::<D>::LEN != 0
            || all.len() != self.n_global
            || dynamics.len() != all.len() * Self::DYNAMICS
        {
            return Err(bad(format!(
                "{} particles saved, {} here (the case's resolution differs?)",
                records.len() / Record::<D>::LEN,
                self.n_global
            )));
        }
        let values = records.iter().chain(dynamics).chain(globals);
        if let Some(x) = values.copied().find(|x| !x.is_finite()) {
            return Err(bad(format!("a saved value is not finite ({x})")));
        }
        if let Some(r) = all
            .iter()
            .find(|r| r.wall.is_some_and(|w| w >= self.walls.len()))
        {
            return Err(bad(format!(
                "particle {} is on wall {:?}, of {} walls",
                r.gid,
                r.wall,
                self.walls.len()
            )));
        }
        let mut seen = vec![false; self.n_global];
        for r in &all {
            match seen.get_mut(r.gid as usize) {
                Some(s) if !*s => *s = true,
                _ => {
                    return Err(bad(format!(
                        "particle id {} repeated or out of range",
                        r.gid
                    )))
                }
            }
        }
        self.time = globals[0];
        for (k, (w, f)) in self.walls.iter_mut().zip(&mut self.wall_force).enumerate() {
            let g = &globals[1 + k * per_wall..1 + (k + 1) * per_wall];
            w.velocity = Vector::<D>::from_column_slice(&g[..D]);
            w.normal = Vector::<D>::from_column_slice(&g[D..2 * D]);
            w.surface = g[2 * D];
            *f = Vector::<D>::from_column_slice(&g[2 * D + 1..]);
        }
        let saved_wall_force = self.wall_force.clone();
        let slabs = self.slabs()?;
        let me = self.comm.rank();
        self.truncate(0);
        let mut mine: Vec<&Record<D>> =
            all.iter().filter(|r| slabs.owner(r.pos[1]) == me).collect();
        mine.sort_by_key(|r| r.gid);
        for r in mine {
            self.push(*r);
        }
        self.n_owned = self.pos.len();
        self.exchange()?;
        self.evaluate()?;
        // The saved forces and rates, not those of the current state (see checkpoint_part).
        let rows: std::collections::HashMap<u64, &[f64]> = dynamics
            .chunks_exact(Self::DYNAMICS)
            .map(|c| (c[0] as u64, c))
            .collect();
        for i in 0..self.n_owned {
            let c = rows
                .get(&self.gid[i])
                .ok_or_else(|| bad(format!("no forces saved for particle {}", self.gid[i])))?;
            self.force[i] = Vector::<D>::from_column_slice(&c[1..1 + D]);
            self.density_rate[i] = c[1 + D];
            self.polymer_force[i] = Vector::<D>::from_column_slice(&c[2 + D..]);
        }
        self.wall_force = saved_wall_force;
        Ok(())
    }
}

/// One filter step: `old` moved the fraction `w` towards `new` (exactly `new` for w = 1).
pub fn filter_step<const D: usize>(old: &Matrix<D>, new: &Matrix<D>, w: f64) -> Matrix<D> {
    if w >= 1.0 {
        *new
    } else {
        old + (new - old) * w
    }
}

/// The semi-implicit coupling's linear Maxwell element (`coupling.scheme = semi_implicit`):
/// the part of the polymer stress the macroscale evaluates itself, from the current
/// gradient at every step, d sigma/dt = (eta (L_d + L_d^T) - sigma)/lambda with L_d the
/// deviatoric gradient the micro boxes are driven with; the micro stress supplies the rest
/// (its nonlinearity, its other modes) as the remainder held over the interval. lambda = 0:
/// sigma = eta (L_d + L_d^T), the viscous limit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ImplicitPolymer {
    /// Viscosity eta = alpha eta'_p [viscosity].
    pub eta: f64,
    /// Relaxation time lambda [time] (0: instantaneous).
    pub lambda: f64,
}

impl ImplicitPolymer {
    /// `sigma` advanced by `dt` under the gradient `l` held over it (exact for a constant
    /// gradient); `dt = 0` changes only the instantaneous (lambda = 0) element.
    pub fn advanced<const D: usize>(&self, sigma: &Matrix<D>, l: &Matrix<D>, dt: f64) -> Matrix<D> {
        let target = viscous(l) * self.eta;
        if self.lambda == 0.0 {
            return target;
        }
        let e = (-dt / self.lambda).exp();
        sigma * e + target * (1.0 - e)
    }

    /// The mean of the element over an interval `span` from `sigma` under the gradient `l`
    /// held over it: phi sigma + (1 - phi) eta (L_d + L_d^T), phi = (lambda/span)
    /// (1 - exp(-span/lambda)). What the element predicts for the interval a micro box was
    /// driven over; the box's stress less this is the remainder the macroscale holds.
    pub fn interval_mean<const D: usize>(
        &self,
        sigma: &Matrix<D>,
        l: &Matrix<D>,
        span: f64,
    ) -> Matrix<D> {
        let target = viscous(l) * self.eta;
        if self.lambda == 0.0 {
            return target;
        }
        let x = span / self.lambda;
        let phi = -(-x).exp_m1() / x;
        sigma * phi + target * (1.0 - phi)
    }
}

/// L_d + L_d^T of the deviatoric part of a gradient (the rate the micro boxes see).
fn viscous<const D: usize>(l: &Matrix<D>) -> Matrix<D> {
    let dev = l - Matrix::<D>::identity() * (l.trace() / D as f64);
    dev + dev.transpose()
}

#[cfg(test)]
mod tests {
    use super::super::channel::{build, ChannelParams};
    use super::super::comm::Comm;
    use super::*;

    fn channel() -> ContinuumSystem<2> {
        build::<2>(
            &ChannelParams {
                ny: 8,
                body: 0.3,
                wall_speed: 0.05,
                c: 1.0,
                ..ChannelParams::default()
            },
            Comm::single(),
        )
        .unwrap()
    }

    #[test]
    fn step_above_a_limit_is_an_error() {
        let mut s = channel();
        let (lim, _) = s.limits().min();
        assert!(s.step(1.01 * lim).is_err());
        assert_eq!(s.time, 0.0);
        assert!(s.step(lim).is_ok());
    }

    #[test]
    fn fluid_momentum_balance_closes_with_the_wall_forces() {
        let mut s = channel();
        for _ in 0..20 {
            let dt = 0.9 * s.limits().min().0;
            s.step(dt).unwrap();
        }
        let mut fluid = Vector::<2>::zeros();
        let mut mass = 0.0;
        for i in s.owned_fluid() {
            fluid += s.force[i];
            mass += s.mass[i];
        }
        let wall: Vector<2> = s.wall_force.iter().sum();
        let residual = fluid - (s.body * mass - wall);
        assert!(
            residual.norm() < 1e-12 * (s.body * mass).norm(),
            "{residual}"
        );
    }

    #[test]
    fn uniform_polymer_stress_gives_the_traction_and_no_force_on_the_fluid() {
        let mut s = channel();
        s.body = Vector::<2>::zeros();
        s.walls[1].velocity = Vector::<2>::zeros();
        for i in 0..s.n_owned() {
            if s.is_wall(i) {
                s.vel[i] = Vector::<2>::zeros();
            }
        }
        let (tau, normal) = (0.7, -0.2);
        let fluid: Vec<usize> = s.owned_fluid().collect();
        for &i in &fluid {
            s.polymer_stress[i] = Matrix::<2>::new(normal, tau, tau, normal);
        }
        s.evaluate().unwrap();
        let fmax = fluid.iter().map(|&i| s.force[i].norm()).fold(0.0, f64::max);
        assert!(fmax < 1e-12, "spurious force {fmax}");
        // Force of the fluid on a wall = pi . n_wall * Lx, n_wall the wall's outward normal
        // (into the fluid): bottom (tau, normal), top -(tau, normal).
        let lx = s.periodic()[0].unwrap();
        let expect = Vector::<2>::new(tau, normal) * lx;
        for (w, sign) in [(0, 1.0), (1, -1.0)] {
            let err = (s.wall_force[w] - expect * sign).norm();
            assert!(err < 1e-2 * expect.norm(), "wall {w}: {}", s.wall_force[w]);
        }
    }

    #[test]
    fn linear_couette_gradient_is_exact_up_to_the_walls() {
        let mut s = channel();
        let (u, height) = (s.walls[1].velocity[0], 1.0);
        for i in s.owned_fluid().collect::<Vec<_>>() {
            s.vel[i] = Vector::<2>::new(u * s.pos[i][1] / height, 0.0);
        }
        let (g, stats) = s.velocity_gradients(&GradientOptions::default());
        assert_eq!(stats.fallbacks, 0);
        let expect = Matrix::<2>::new(0.0, u / height, 0.0, 0.0);
        for i in s.owned_fluid() {
            assert!((g[i] - expect).norm() < 1e-12 * u, "{i}: {}", g[i]);
        }
        // The plain estimate is off next to the walls' missing normalisation: the
        // correction matters.
        let (plain, _) = s.velocity_gradients(&GradientOptions::plain());
        let worst = s
            .owned_fluid()
            .map(|i| (plain[i] - expect).norm())
            .fold(0.0, f64::max);
        assert!(worst > 1e-3 * u, "{worst}");
    }

    #[test]
    fn linear_polymer_stress_has_the_right_divergence_up_to_the_walls() {
        // Steady-Poiseuille-like shear stress tau_xy = tau0 (1 - 2y/H): the force density on
        // the fluid is d tau_xy/dy = -2 tau0/H along x everywhere, walls included.
        let mut s = channel();
        s.body = Vector::<2>::zeros();
        s.walls[1].velocity = Vector::<2>::zeros();
        for i in 0..s.n_owned() {
            s.vel[i] = Vector::<2>::zeros();
        }
        let (tau0, height) = (0.3, 1.0);
        let fluid: Vec<usize> = s.owned_fluid().collect();
        for &i in &fluid {
            let t = tau0 * (1.0 - 2.0 * s.pos[i][1] / height);
            s.polymer_stress[i] = Matrix::<2>::new(0.0, t, t, 0.0);
        }
        s.evaluate().unwrap();
        let expect = -2.0 * tau0 / height;
        // force per particle = (d tau/dy) * volume = expect / d_i.
        let worst_rel = fluid
            .iter()
            .map(|&i| (s.force[i][0] * s.density[i] - expect).abs() / expect.abs())
            .fold(0.0, f64::max);
        eprintln!("linear stress: worst relative force error {worst_rel:.2e}");
        assert!(worst_rel < 0.02, "worst relative error {worst_rel}");
        // And the walls carry the traction tau(0) and -tau(H) times the length.
        let lx = s.periodic()[0].unwrap();
        assert!(
            (s.wall_force[0][0] - tau0 * lx).abs() < 0.02 * tau0 * lx,
            "{:?}",
            s.wall_force
        );
        assert!(
            (s.wall_force[1][0] - tau0 * lx).abs() < 0.02 * tau0 * lx,
            "{:?}",
            s.wall_force
        );
    }
}
