use lhmm::io::case::KernelKind;
use lhmm::micro::cell::{Cell, Vector};
use lhmm::sdpd::{
    eos::Tait,
    fluid::Fluid,
    kernel::AnyKernel,
    noise,
    particles::{lattice, Particles},
    system::System,
};
use rand::RngExt;
use rand_distr::StandardNormal;

fn run<const D: usize>(n: usize, dt: f64, steps: usize, kind: KernelKind, zeta: f64) {
    let cells = [n; D];
    let pos = lattice::<D>(&cells, 1.0);
    let mut p = Particles::new(pos, 1.0);
    let mut rng = noise::stream(1, 0);
    for u in p.vel.iter_mut() {
        *u = Vector::<D>::from_fn(|_, _| rng.sample::<f64, _>(StandardNormal));
    }
    let pm = p.momentum() / p.len() as f64;
    for u in p.vel.iter_mut() {
        *u -= pm;
    }
    let cell = Cell::orthorhombic([n as f64; D]);
    let eta: f64 = std::env::var("ETA")
        .map(|x| x.parse().unwrap())
        .unwrap_or(1.0);
    let fluid = Fluid::new(
        D,
        AnyKernel::new(kind, D, 3.0),
        Tait {
            c: 10.0,
            rho0: 1.0,
            p_background: 0.0,
        },
        eta,
        zeta,
        1.0,
    );
    let mut s = System::new(p, cell, fluid, rng, dt).unwrap();
    let lim = s.limits().unwrap();
    let t0 = std::time::Instant::now();
    let mut sum = 0.0;
    let mut cnt = 0;
    for k in 0..steps {
        s.step(false).unwrap();
        if k > steps / 5 {
            sum += s.particles.kinetic_temperature();
            cnt += 1;
        }
    }
    let el = t0.elapsed().as_secs_f64();
    let dm: f64 = s.particles.density.iter().sum::<f64>() / s.particles.len() as f64;
    println!("mean d = {dm:.5}");
    println!("D={D} n={n} dt={dt} {kind:?} zeta={zeta}: T={:.4} pairs/particle={:.1} {:.0} p-steps/s | limits {lim} | P={:?}", sum / cnt as f64, s.pairs.len() as f64 / s.particles.len() as f64, (steps * s.particles.len()) as f64 / el, s.particles.momentum().norm());
}

fn main() {
    let a: Vec<String> = std::env::args().collect();
    let dt: f64 = a[1].parse().unwrap();
    let steps: usize = a[2].parse().unwrap();
    let d: usize = a[3].parse().unwrap();
    let n: usize = a[4].parse().unwrap();
    let zeta: f64 = a.get(5).map(|x| x.parse().unwrap()).unwrap_or(0.0);
    if d == 3 {
        run::<3>(n, dt, steps, KernelKind::Lucy, zeta)
    } else {
        run::<2>(n, dt, steps, KernelKind::Lucy, zeta)
    }
}
