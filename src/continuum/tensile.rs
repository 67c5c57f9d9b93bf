//! The `tensile` scene's physics: a film of width d0 and gauge length L0 clamped between two
//! walls, the top wall pulled at constant speed V along +y (axis 1), free surfaces on the
//! sides (no periodic axis), built here ([`build`], the one entry point) and measured
//! ([`Film::measure`]). Running it (the driver, its targets and outputs) and the wiring to
//! cases/TOML live in `scene::film` and `scene::tensile`: this takes a plain parameter struct.
//!
//! # Geometry
//!
//! Fluid particles sit on a lattice of spacing dx = d0/nx across (axis 0, and axis 2 in 3D)
//! and dy = L0/ny along the pull (ny = round(L0/dx), so dy = dx when L0/dx is whole), at
//! x = (i + 1/2) dx, y = (k + 1/2) dy: the material fills [0, d0] x [0, L0] exactly (one
//! particle volume dx dy each, mass rho0 dx dy). Each wall has `wall_layers` layers continuing
//! the lattice below y = 0 and above y = L0 (at least a kernel radius thick) and is as wide as
//! the film. The bottom wall is at rest, the top wall moves at +V from t = 0 (impulsive
//! start, the fluid at rest). The scene logic is generic over D; only 2D is run and tested.
//!
//! # Measured quantities (per sample)
//!
//! - strain = (L - L0)/L0, with L = L0 + V t the distance between the wall surfaces;
//! - stress = -F_y / d0^(D-1), F the force of the material on the top wall (pressure,
//!   polymer stress, friction and remedy pair forces from fluid particles; tension positive);
//! - width_ratio = d/d0 at mid-height, d the mean width around mid-height: the particle
//!   volumes 1/d_i weighted by the hat window w(y) = max(0, 1 - |y - L/2|/H), divided by the
//!   window's integral H, with H = 3 dy L/L0 (six initial rows, ny even). At t = 0 the window
//!   weights of the lattice rows sum exactly to H/dy (midpoint rule on each linear piece), so
//!   d = d0; the window stretches with the gap; a particle entering or leaving does so with
//!   zero weight, so d has no jumps (a sharp band jumped by 1/6 whenever a whole lattice row
//!   crossed its edge). Why a volume and not an x-extent: particle shifting (the default
//!   remedy) mixes the rows, so a row's extreme particles are no longer on the surface, and
//!   the offset between the outermost particles and the surface (half a lateral spacing)
//!   depends on the arrangement: both the row extent times nx/(nx - 1) and the spread
//!   sqrt(12 var x) were measured 8-11% low at strain 1 (4-5 particles across the neck at
//!   nx = 10); a volume has no such offset;
//! - broken_bond_fraction: 0 (no micro model here).
//!
//! Diagnostics: `area_volume` = the material area, sum over fluid particles of their volumes
//! 1/d_i, over d0 L0 (3D: volume over d0^2 L0). That is the area the continuity equation
//! carries (d(1/d_i)/dt = (1/d_i) div v), so it changes only by compression; an outline of a
//! particle set (the rows' extents, or a band-by-band spread, integrated along y) has the
//! surface-offset ambiguity above, measured as an 8% "loss" at strain 1, which is a
//! measurement artefact and not a loss of material. `mid_stretch` lambda_mid is the stretch of
//! the material slice around mid-height (between the mean heights of the rows two below and
//! two above the middle, ny even; the mean height of a row is robust to shifting):
//! incompressible necking of the middle slice predicts d/d0 = 1/lambda_mid whatever the
//! clamps do to the ends. `stress_estimate` is the planar-extension estimate
//! 4 (eta + eta_p) (V/L) (d/d0) (3D, uniaxial: 3 (eta + eta_p) (V/L) (d/d0)^2).
//!
//! # Polymer stress for Newtonian validation
//!
//! With eta_p > 0 every fluid particle carries pi_i = eta_p (L_i + L_i^T), L_i the corrected
//! (Bonet–Lok) velocity gradient of [`super::gradient`] over all pairs (wall particles at
//! their wall's velocity), recomputed after every step from the pair list and velocities at
//! its end by the driver's constant-viscosity source (`coupling::source::NewtonianPolymer`;
//! so the force of a step uses the stress of the step before: a one-step lag, first order in
//! dt like the coupling's stress hold). The total deviatoric stress is then
//! 2 (eta + eta_p) D, i.e. 4 (eta + eta_p) times the stretch rate in planar extension. The
//! step limits include eta_p in the viscous limit ([`ContinuumSystem::polymer_viscosity`])
//! and the polymer-stress-gradient limit ([`super::system::StepLimits::polymer`]).

use super::comm::Comm;
use super::decomp::Record;
use super::remedy::{ArtificialStress, ClumpGuard, ClumpStats, Shifting};
use super::system::{ContinuumSystem, ImplicitPolymer, Material, Particles, Setup, Wall};
use crate::geometry::Vector;
use crate::sdpd::eos::Tait;
use crate::sdpd::kernel::KernelKind;
use crate::sdpd::kernel::{AnyKernel, Kernel};
use crate::{Error, Result};

/// Which tensile-instability remedy the film uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RemedyChoice {
    /// None.
    None,
    /// Monaghan's artificial stress ([`ArtificialStress`]).
    ArtificialStress,
    /// Particle shifting ([`Shifting`]).
    Shifting,
}

/// The share of the solvent viscosity a film carries in the SPH pair friction unless told
/// otherwise (`tensile.friction_share`). A solvent-only film carries the planar-extension
/// stress within 3% at nx = 10 and 20 with it (0.62-0.72 with all friction); 0.01 still runs
/// stably but its stress scatters by 4-5%, so a tenth is kept as pair damping.
pub const FRICTION_SHARE: f64 = 0.1;

/// Parameters of a tensile run.
#[derive(Debug, Clone, PartialEq)]
pub struct TensileParams {
    /// Initial film width d0 [length].
    pub width: f64,
    /// Gauge length L0 between the wall surfaces [length].
    pub length: f64,
    /// Fluid particles across the width (dx = d0/nx).
    pub nx: usize,
    /// Kernel support h in lattice spacings (h = h_factor dx).
    pub h_factor: f64,
    /// Kernel kind.
    pub kernel: KernelKind,
    /// Shear viscosity eta of the solvent [viscosity].
    pub eta: f64,
    /// Share of eta carried by the SPH pair friction, in (0, 1]; the rest is the stress form
    /// (1 - share) eta (L + L^T) of the corrected velocity gradient
    /// ([`ContinuumSystem::solvent_viscosity`]), whose free-surface traction is Newtonian.
    pub friction_share: f64,
    /// Bulk viscosity zeta [viscosity].
    pub zeta: f64,
    /// Constant polymer viscosity eta_p: pi = eta_p (L + L^T) (0: no polymer stress).
    pub eta_p: f64,
    /// Zero-shear polymer viscosity of a polymer stress from elsewhere (micro simulations),
    /// for the planar-extension estimate only [viscosity].
    pub eta_p_other: f64,
    /// That polymer stress's implicit part (`coupling.scheme = semi_implicit`), carried by
    /// the film ([`ContinuumSystem::implicit_polymer`]).
    pub implicit_polymer: Option<ImplicitPolymer>,
    /// Reference mass density rho0 [mass/length^D].
    pub rho0: f64,
    /// Artificial sound speed c [length/time].
    pub c: f64,
    /// Background pressure of the Tait equation [pressure].
    pub p_background: f64,
    /// Pull speed V of the top wall along +y [length/time].
    pub pull_speed: f64,
    /// Lattice layers per wall; 0 picks ceil(h/dy) (one kernel radius).
    pub wall_layers: usize,
    /// Tensile-instability remedy.
    pub remedy: RemedyChoice,
    /// Artificial-stress strength epsilon.
    pub epsilon: f64,
    /// Artificial-stress exponent n.
    pub exponent: i32,
    /// Particle-shifting coefficient A.
    pub shift_coefficient: f64,
    /// Strains at which the observer gets a snapshot, increasing, within [0, final_strain].
    pub snapshot_strains: Vec<f64>,
    /// Strain at which the run ends.
    pub final_strain: f64,
    /// Strain between samples.
    pub sample_strain: f64,
    /// Fraction of the smallest time-step limit used as the step, in (0, 1].
    pub safety: f64,
    /// Clumping guard: smallest pair distance in units of dx.
    pub min_distance: f64,
    /// Clumping guard: allowed fluid density range in units of d0.
    pub density_range: [f64; 2],
    /// Log progress at most every this many wall-clock seconds.
    pub progress_seconds: f64,
    /// Start the fluid in the homogeneous extension the walls impose (v_y = V y/L0, the
    /// cross-section contracting at constant volume) instead of at rest: no impulsive
    /// start-up against a fluid at rest.
    pub start_in_extension: bool,
}

impl Default for TensileParams {
    fn default() -> Self {
        TensileParams {
            width: 1.0,
            length: 4.0,
            nx: 10,
            h_factor: 3.0,
            kernel: KernelKind::WendlandC2,
            eta: 1.0,
            friction_share: FRICTION_SHARE,
            zeta: 0.0,
            eta_p: 0.0,
            eta_p_other: 0.0,
            implicit_polymer: None,
            rho0: 1.0,
            c: 10.0,
            p_background: 0.0,
            pull_speed: 0.25,
            wall_layers: 0,
            remedy: RemedyChoice::ArtificialStress,
            epsilon: 0.2,
            exponent: 4,
            shift_coefficient: 2.0,
            snapshot_strains: vec![],
            final_strain: 2.0,
            sample_strain: 0.01,
            safety: 1.0,
            min_distance: 0.3,
            density_range: [0.5, 2.0],
            progress_seconds: 10.0,
            start_in_extension: false,
        }
    }
}

/// One sample of the run.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Sample {
    /// Time [time].
    pub time: f64,
    /// Engineering strain (L - L0)/L0.
    pub strain: f64,
    /// Tensile stress averaged over the time since the previous sample (a load cell's
    /// reading; at the first sample, the instantaneous stress) [pressure].
    pub stress_mean: f64,
    /// Force of the material on the top wall per unit initial width (2D) [pressure].
    pub stress: f64,
    /// Width at mid-height over the initial width, d/d0 (volume in the mid-height window, see the module).
    pub width_ratio: f64,
    /// Broken bonds / initial bonds (0: no micro model).
    pub broken_bond_fraction: f64,
    /// RMS over the film of the coupled polymer stress |pi| of the last coupling interval
    /// (0: no micro model) [pressure].
    #[serde(default)]
    pub polymer_stress_rms: f64,
    /// RMS over the film of its noise e, from that interval's micro average to the one
    /// before (see `coupling::source::NoiseTally`), before any time filter (0: deterministic
    /// or no micro model) [pressure].
    #[serde(default)]
    pub polymer_noise_rms: f64,
    /// Planar-extension estimate 4 (eta + eta_p) (V/L) (d/d0) [pressure].
    pub stress_estimate: f64,
    /// Sum of particle volumes 1/d_i over d0 L0.
    pub area_volume: f64,
    /// Stretch of the material slice around mid-height.
    pub mid_stretch: f64,
    /// Smallest width over the gauge (windows as the mid-height one, centred every window
    /// half-width between the walls' first kernel radius), in particle spacings dx: below
    /// about 4 the neck is under-resolved and may pinch off numerically.
    pub min_width_particles: f64,
    /// Closest pair with a fluid particle, in units of dx.
    pub min_pair_distance: f64,
    /// Smallest and largest fluid density, in units of d0.
    pub density_range: [f64; 2],
}

/// A built film: the system plus the bookkeeping of its material rows.
#[derive(Debug, Clone)]
pub struct Film<const D: usize> {
    /// The particles.
    pub system: ContinuumSystem<D>,
    /// The parameters it was built from.
    pub params: TensileParams,
    /// Lattice spacing across (dx) and along the pull (dy) [length].
    pub spacing: [f64; 2],
    /// Lattice columns across (nx) and rows along the pull (ny).
    pub lattice: [usize; 2],
    /// Layers per wall.
    pub wall_layers: usize,
    /// Fluid particles on all ranks (their global ids are 0..n_fluid).
    pub n_fluid: usize,
    /// Global ids of the fluid particles of each material row, bottom to top.
    pub rows: Vec<Vec<u32>>,
    guard: ClumpGuard,
    /// Particle shifting after every step, when it is the remedy.
    shifting: Option<Shifting>,
    slice: [usize; 2],
}

/// Lattice spacing, rows and wall layers of `p` (checked).
fn lattice(p: &TensileParams) -> Result<(f64, f64, usize, usize, f64)> {
    let ok = p.width > 0.0 && p.length > 0.0 && p.nx >= 2 && p.h_factor > 1.0;
    if !ok {
        return Err(Error::case(
            "tensile",
            "needs width > 0, length > 0, nx >= 2 and h_factor > 1",
        ));
    }
    let dx = p.width / p.nx as f64;
    let ny = (p.length / dx).round().max(1.0) as usize;
    let dy = p.length / ny as f64;
    let h = p.h_factor * dx;
    Ok((dx, dy, ny, p.nx, h))
}

/// Layers per wall for `p` (0 = one kernel radius).
pub fn wall_layers(p: &TensileParams) -> Result<usize> {
    let (_, dy, _, _, h) = lattice(p)?;
    Ok(if p.wall_layers == 0 {
        (h / dy - 1e-9).ceil() as usize
    } else {
        p.wall_layers
    })
}

/// Build the film (bottom wall = wall 0 at rest, top wall = wall 1 at +V along y),
/// distributed over the macro ranks of `comm`.
pub fn build<const D: usize>(p: &TensileParams, comm: Comm) -> Result<Film<D>> {
    let (dx, dy, ny, nx, h) = lattice(p)?;
    if p.width < h {
        return Err(Error::case(
            "tensile.nx",
            format!(
                "the film (width {}) is thinner than one kernel radius h = h_factor x dx = {h}",
                p.width
            ),
        ));
    }
    if ny < 4 {
        return Err(Error::case(
            "tensile.length",
            format!("the film needs at least 4 rows along the pull, got {ny}"),
        ));
    }
    let nw = wall_layers(p)?;
    if (nw as f64) * dy < h * (1.0 - 1e-9) {
        return Err(Error::case(
            "tensile.wall_layers",
            format!(
                "{nw} layers of spacing {dy} are thinner than the kernel radius h = {h}; \
                 use at least {} (or 0 for the default)",
                (h / dy - 1e-9).ceil()
            ),
        ));
    }
    let vol = dx.powi(D as i32 - 1) * dy;
    let m = p.rho0 * vol;
    let mut particles = Particles::default();
    let mut rows = vec![Vec::new(); ny];
    for column in fluid_positions::<D>(p)?.chunks(ny) {
        for (row, &x) in rows.iter_mut().zip(column) {
            row.push(particles.fluid.len() as u32);
            particles.fluid.push((x, initial_velocity(p, &x), m));
        }
        particles.push_wall_layers(column[0], nw, dy, p.length, m);
    }
    let mut up = Vector::<D>::zeros();
    up[1] = 1.0;
    let wall_defs = vec![
        Wall {
            velocity: Vector::<D>::zeros(),
            normal: up,
            surface: 0.0,
        },
        Wall {
            velocity: up * p.pull_speed,
            normal: -up,
            surface: -p.length,
        },
    ];
    let material = Material {
        eos: Tait {
            c: p.c,
            rho0: p.rho0,
            p_background: p.p_background,
        },
        eta: p.eta * p.friction_share,
        zeta: p.zeta,
    };
    let kernel = AnyKernel::new(p.kernel, D, h);
    let n_fluid = particles.fluid.len();
    let setup = Setup {
        walls: wall_defs,
        material,
        kernel,
        periodic: [None; D],
        d0: 1.0 / vol,
        body: Vector::<D>::zeros(),
    };
    let mut system = ContinuumSystem::new(particles, setup, comm)?;
    if p.remedy == RemedyChoice::ArtificialStress {
        system.artificial_stress = Some(ArtificialStress::new(p.epsilon, p.exponent, &kernel, dx));
    }
    let shifting = (p.remedy == RemedyChoice::Shifting)
        .then(|| Shifting::new(p.shift_coefficient, &kernel, dx));
    system.polymer_viscosity = p.eta_p;
    system.solvent_viscosity = p.eta * (1.0 - p.friction_share);
    system.implicit_polymer = p.implicit_polymer;
    system.evaluate()?;
    if (system.solvent_viscosity > 0.0 || p.implicit_polymer.is_some()) && p.start_in_extension {
        // A film started in extension carries its solvent stress from the first step; one
        // at rest gets it after the first, as a constant eta_p does.
        system.update_solvent_stress();
        system.evaluate()?;
    }
    let slice = if ny % 2 == 0 {
        [ny / 2 - 2, ny / 2 + 1]
    } else {
        [ny / 2 - 1, ny / 2 + 1]
    };
    Ok(Film {
        system,
        params: p.clone(),
        spacing: [dx, dy],
        lattice: [nx, ny],
        wall_layers: nw,
        n_fluid,
        rows,
        guard: ClumpGuard {
            dx,
            min_distance: p.min_distance,
            density_min: p.density_range[0],
            density_max: p.density_range[1],
        },
        shifting,
        slice,
    })
}

impl<const D: usize> Film<D> {
    /// Distance L between the wall surfaces [length].
    pub fn gap(&self) -> f64 {
        let w = &self.system.walls;
        -w[1].surface - w[0].surface
    }

    /// Engineering strain (L - L0)/L0.
    pub fn strain(&self) -> f64 {
        (self.gap() - self.params.length) / self.params.length
    }

    /// Width of material row k (x-extent times nx/(nx - 1)) and its mean height, from the
    /// gathered fluid records `fluid` (indexed by global id).
    pub fn row_width(&self, fluid: &[Record<D>], k: usize) -> (f64, f64) {
        let (mut lo, mut hi, mut y) = (f64::INFINITY, f64::NEG_INFINITY, 0.0);
        for &i in &self.rows[k] {
            let x = fluid[i as usize].pos;
            lo = lo.min(x[0]);
            hi = hi.max(x[0]);
            y += x[1];
        }
        let nx = self.lattice[0] as f64;
        ((hi - lo) * nx / (nx - 1.0), y / self.rows[k].len() as f64)
    }

    /// The mid-height window: centre L/2 and half-width H = 3 dy L/L0 (see [`hat_width`]).
    pub fn mid_window(&self) -> (f64, f64) {
        let mid = self.system.walls[0].surface + 0.5 * self.gap();
        (mid, 3.0 * self.spacing[1] * self.gap() / self.params.length)
    }

    /// The fluid records of all ranks, indexed by global id (collective).
    pub fn gather_fluid(&self) -> Vec<Record<D>> {
        let mut all = self.system.gather();
        all.truncate(self.n_fluid);
        all
    }

    /// The planar (3D: uniaxial) extension estimate of the stress at the current state.
    fn estimate(&self, width_ratio: f64) -> f64 {
        let p = &self.params;
        let trouton = if D == 2 { 4.0 } else { 3.0 };
        let eta = p.eta + p.eta_p + p.eta_p_other;
        trouton * eta * p.pull_speed / self.gap() * width_ratio.powi(D as i32 - 1)
    }

    /// Measure the current state (the clumping statistics are passed in). Collective.
    pub fn measure(&self, clump: &ClumpStats) -> Sample {
        let s = &self.system;
        let p = &self.params;
        let fluid = self.gather_fluid();
        let (mid, half) = self.mid_window();
        let mid_width = hat_width(&fluid, mid, half);
        let width_ratio = mid_width / p.width;
        let section = |w: f64| w.powi(D as i32 - 1);
        let area0 = section(p.width) * p.length;
        let volume: f64 = fluid.iter().map(|r| 1.0 / r.density).sum();
        let [lo, hi] = self.slice;
        let mid_stretch = (self.row_width(&fluid, hi).1 - self.row_width(&fluid, lo).1)
            / ((hi - lo) as f64 * self.spacing[1]);
        let h = s.kernel().support();
        let bottom = s.walls[0].surface;
        let neck = narrowest(&fluid, bottom + h, bottom + self.gap() - h, h);
        let min_width_particles = neck.min(mid_width) / self.spacing[0];
        Sample {
            time: s.time,
            strain: self.strain(),
            stress: self.stress(),
            stress_mean: self.stress(),
            width_ratio,
            broken_bond_fraction: 0.0,
            polymer_stress_rms: 0.0,
            polymer_noise_rms: 0.0,
            stress_estimate: self.estimate(width_ratio),
            area_volume: volume / area0,
            mid_stretch,
            min_width_particles,
            min_pair_distance: clump.min_distance,
            density_range: clump.density_range,
        }
    }

    /// What a user can change when the film clumps or a step fails.
    fn advice(&self) -> String {
        let p = &self.params;
        let remedy = match p.remedy {
            RemedyChoice::None => "turn on the tensile-instability remedy (tensile.remedy = \
                                   \"shifting\"; it is \"none\" here)"
                .to_string(),
            RemedyChoice::ArtificialStress => format!(
                "raise the artificial stress (tensile.epsilon, now {}) or switch to \
                 tensile.remedy = \"shifting\"",
                p.epsilon
            ),
            RemedyChoice::Shifting => format!(
                "raise the shifting (tensile.shift_coefficient, now {})",
                p.shift_coefficient
            ),
        };
        format!(
            "To go on: {remedy}, lower the pull speed (tensile.pull_speed, now {}), or refine \
             the film (tensile.nx, now {}).",
            p.pull_speed, p.nx
        )
    }

    fn when(&self) -> String {
        format!("t = {:.6}, strain {:.4}", self.system.time, self.strain())
    }

    /// The tensile stress on the pulled wall at the last evaluation [pressure].
    pub fn stress(&self) -> f64 {
        -self.system.wall_force[1][1] / self.params.width.powi(D as i32 - 1)
    }

    /// Check for clumping at the current state.
    pub fn check(&self) -> Result<ClumpStats> {
        self.guard.check(&self.system, &self.when(), &self.advice())
    }

    /// Particle shifting after a step of `dt`, when it is the remedy. Collective.
    pub fn shift(&mut self, dt: f64) {
        if let Some(sh) = self.shifting {
            sh.apply(&mut self.system, dt);
        }
    }

    /// A failed step's numerical error with the strain and what to change.
    pub fn explain(&self, e: Error) -> Error {
        match e {
            Error::Numerics(m) => Error::numerics(format!(
                "{m} (tensile strain {:.4}). {}",
                self.strain(),
                self.advice()
            )),
            e => e,
        }
    }
}

/// The velocity a fluid particle at `x` starts with: at rest, or in the homogeneous
/// extension rate V/L0 along y that conserves volume, the D - 1 other axes contracting about
/// the film's centre line.
fn initial_velocity<const D: usize>(p: &TensileParams, x: &Vector<D>) -> Vector<D> {
    let mut v = Vector::<D>::zeros();
    if p.start_in_extension {
        let rate = p.pull_speed / p.length;
        for k in 0..D {
            v[k] = if k == 1 {
                rate * x[1]
            } else {
                -rate / (D as f64 - 1.0) * (x[k] - 0.5 * p.width)
            };
        }
    }
    v
}

/// Initial positions of the fluid particles of the film of `p`, indexed by global id:
/// column by column across (axis 0, then axis 2), row by row along the pull within a column,
/// at ((i + 1/2) dx, (k + 1/2) dy) from the film's bottom-left corner [length].
pub fn fluid_positions<const D: usize>(p: &TensileParams) -> Result<Vec<Vector<D>>> {
    let (dx, dy, ny, nx, _) = lattice(p)?;
    let across: Vec<usize> = (0..D).filter(|&k| k != 1).collect();
    let mut out = Vec::with_capacity(nx.pow(D as u32 - 1) * ny);
    for t in 0..nx.pow(D as u32 - 1) {
        let mut x = Vector::<D>::zeros();
        let mut rem = t;
        for &k in &across {
            x[k] = ((rem % nx) as f64 + 0.5) * dx;
            rem /= nx;
        }
        for k in 0..ny {
            x[1] = (k as f64 + 0.5) * dy;
            out.push(x);
        }
    }
    Ok(out)
}

/// Number of fluid particles of the film of `p` in D dimensions (global ids 0..count).
pub fn fluid_count<const D: usize>(p: &TensileParams) -> Result<usize> {
    let (_, _, ny, nx, _) = lattice(p)?;
    Ok(nx.pow(D as u32 - 1) * ny)
}

/// Mean width of the film around height `y0`: the particle volumes 1/d_i weighted by the hat
/// window w = max(0, 1 - |y - y0|/H), H = `half`, over the window's integral H (3D: the square
/// root of the cross-section), from the gathered fluid records (summed in id order).
fn hat_width<const D: usize>(fluid: &[Record<D>], y0: f64, half: f64) -> f64 {
    let volume: f64 = fluid
        .iter()
        .map(|r| (1.0 - (r.pos[1] - y0).abs() / half).max(0.0) / r.density)
        .sum();
    (volume / half).powf(1.0 / (D as f64 - 1.0))
}

/// The narrowest section between heights `lo` and `hi` (one kernel support `h` from each
/// wall): hat widths of half-height h, every h/2. The window stays h in the current frame,
/// not the mid window's 3 rows stretched with the film, so a neck shorter than the stretched
/// window is not averaged away, and the scan reaches a neck next to a clamp (a window
/// reaching a wall's surface only meets the gap of under a spacing left there).
fn narrowest<const D: usize>(fluid: &[Record<D>], lo: f64, hi: f64, h: f64) -> f64 {
    let steps = ((hi - lo) / (0.5 * h)).floor().max(0.0) as usize;
    (0..=steps)
        .map(|k| hat_width(fluid, lo + 0.5 * h * k as f64, h))
        .fold(f64::INFINITY, f64::min)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::{Matrix, Vector};

    /// A 2D film on a square lattice of spacing `dx`, `rows` rows from y = dx/2, each row
    /// `across(y)` particles wide, every particle of volume dx^2.
    fn lattice(dx: f64, rows: usize, across: impl Fn(f64) -> usize) -> Vec<Record<2>> {
        let mut out = Vec::new();
        for r in 0..rows {
            let y = (r as f64 + 0.5) * dx;
            for c in 0..across(y) {
                out.push(Record {
                    gid: out.len() as u64,
                    wall: None,
                    mass: 1.0,
                    pos: Vector::<2>::new((c as f64 + 0.5) * dx, y),
                    vel: Vector::<2>::zeros(),
                    density: 1.0 / (dx * dx),
                    polymer_stress: Matrix::<2>::zeros(),
                    solvent_stress: Matrix::<2>::zeros(),
                    implicit_stress: Matrix::<2>::zeros(),
                    implicit_shadow: Matrix::<2>::zeros(),
                    broken_fraction: 0.0,
                });
            }
        }
        out
    }

    #[test]
    fn the_narrowest_section_is_found_next_to_a_clamp() {
        // 60 rows of 8 (height 5 at dx 1/12, h = 3 dx) with 3 rows of 2 at 0.55 below the top,
        // where the AD1 film (seed 2) parted at strain 1.45. The old scan, stopping h plus the
        // stretched window (3 rows x 2.5) short of the wall and averaging over it, read 7.3
        // spacings on this film (and 4.4 on the AD1 film).
        let dx = 1.0 / 12.0;
        let (height, h) = (5.0, 3.0 * dx);
        let neck = |y: f64| (y - (height - 0.55)).abs() < 1.5 * dx;
        let film = lattice(dx, 60, |y| if neck(y) { 2 } else { 8 });
        let w = narrowest(&film, h, height - h, h) / dx;
        assert!(
            w < 4.0,
            "a 2-wide neck next to the clamp reads {w} spacings"
        );
        // The same film without the neck: its width, 8 spacings, to a few percent.
        let plain = lattice(dx, 60, |_| 8);
        let w = narrowest(&plain, h, height - h, h) / dx;
        assert!((w - 8.0).abs() < 0.3, "a uniform film reads {w} spacings");
    }
}
