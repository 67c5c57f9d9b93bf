//! Macroscale SPH operators (src/continuum): velocity gradient (plain and Bonet–Lok
//! corrected) and the continuity rate, on square / cubic lattices of spacing 1 in an open
//! (non-periodic) box, h = 3 spacings, Lucy and Wendland C2 kernels.

use lhmm::continuum::density::continuity_rate;
use lhmm::continuum::gradient::{
    spd_condition, velocity_gradients, GradientOptions, GradientStats,
};
use lhmm::io::case::KernelKind;
use lhmm::micro::cell::{Matrix, Vector};
use lhmm::sdpd::kernel::{AnyKernel, Kernel};
use lhmm::sdpd::neighbor::PairList;
use rand::{RngExt, SeedableRng};

const H: f64 = 3.0;
const KINDS: [KernelKind; 2] = [KernelKind::Lucy, KernelKind::WendlandC2];

/// n^D lattice points of spacing 1, with each point's layer: its distance in spacings to
/// the nearest face of the cloud (0 = the free surface).
fn lattice<const D: usize>(n: usize) -> (Vec<Vector<D>>, Vec<usize>) {
    let total = n.pow(D as u32);
    let mut pos = Vec::with_capacity(total);
    let mut layer = Vec::with_capacity(total);
    for idx in 0..total {
        let mut rest = idx;
        let mut p = Vector::<D>::zeros();
        let mut l = usize::MAX;
        for a in 0..D {
            let c = rest % n;
            rest /= n;
            p[a] = c as f64;
            l = l.min(c.min(n - 1 - c));
        }
        pos.push(p);
        layer.push(l);
    }
    (pos, layer)
}

/// Brute-force half pair list (open box: no images) and F per pair.
fn pairs<const D: usize>(k: &AnyKernel, pos: &[Vector<D>]) -> (PairList<D>, Vec<f64>) {
    let mut pl = PairList::default();
    let mut f = Vec::new();
    for i in 0..pos.len() {
        for j in i + 1..pos.len() {
            let rij = pos[i] - pos[j];
            let r = rij.norm();
            if r < k.support() {
                pl.i.push(i as u32);
                pl.j.push(j as u32);
                pl.rij.push(rij);
                pl.r.push(r);
                f.push(k.w_f(r).1);
            }
        }
    }
    (pl, f)
}

fn summation_density<const D: usize>(k: &AnyKernel, pos: &[Vector<D>]) -> Vec<f64> {
    let (pl, _) = pairs(k, pos);
    let mut d = vec![k.w0(); pos.len()];
    for p in 0..pl.len() {
        let w = k.w_f(pl.r[p]).0;
        d[pl.i[p] as usize] += w;
        d[pl.j[p] as usize] += w;
    }
    d
}

/// A general (non-symmetric, non-traceless) velocity gradient.
fn a_matrix<const D: usize>() -> Matrix<D> {
    let vals = [0.3, -1.1, 0.45, 0.7, 0.2, -0.35, -0.6, 0.9, -0.15];
    Matrix::<D>::from_fn(|r, c| vals[r * 3 + c])
}

fn rel_err<const D: usize>(l: &Matrix<D>, a: &Matrix<D>) -> f64 {
    (l - a).norm() / a.norm()
}

/// Max relative error of `grads` over the particles `pick` selects.
fn max_err<const D: usize>(
    grads: &[Matrix<D>],
    a: &Matrix<D>,
    pick: impl Fn(usize) -> bool,
) -> f64 {
    (0..grads.len())
        .filter(|&i| pick(i))
        .map(|i| rel_err(&grads[i], a))
        .fold(0.0, f64::max)
}

fn run<const D: usize>(
    pl: &PairList<D>,
    f: &[f64],
    vol: &[f64],
    vel: &[Vector<D>],
    opts: &GradientOptions,
) -> (Vec<Matrix<D>>, GradientStats) {
    let mut out = Vec::new();
    let stats = velocity_gradients(pl, f, vol, vel, opts, &mut out);
    (out, stats)
}

fn lattice_case<const D: usize>(n: usize) {
    let (pos, layer) = lattice::<D>(n);
    let a = a_matrix::<D>();
    let vel: Vec<Vector<D>> = pos.iter().map(|x| a * x).collect();
    let vol = vec![1.0; pos.len()]; // spacing 1: V = 1 exactly
                                    // Full kernel support: no lattice plane missing within r < h = 3.
    let interior = |i: usize| layer[i] >= 2;
    let surface = |i: usize| layer[i] == 0;
    for kind in KINDS {
        let k = AnyKernel::new(kind, D, H);
        let (pl, f) = pairs(&k, &pos);

        let (plain, st) = run(&pl, &f, &vol, &vel, &GradientOptions::plain());
        assert_eq!((st.corrected, st.fallbacks), (0, 0));
        let (corr, st) = run(&pl, &f, &vol, &vel, &GradientOptions::default());
        assert_eq!(
            st.corrected,
            pos.len(),
            "{kind:?} {D}D: corrected everywhere"
        );
        assert_eq!(st.fallbacks, 0);
        assert!(st.fallback_ids.is_empty());

        let (pi, ps) = (max_err(&plain, &a, interior), max_err(&plain, &a, surface));
        let (ci, cs) = (max_err(&corr, &a, interior), max_err(&corr, &a, surface));
        let call = max_err(&corr, &a, |_| true);
        println!(
            "{D}D {kind:?}: max rel error plain interior {pi:.3e} surface {ps:.3e}; \
             corrected interior {ci:.3e} surface {cs:.3e} all {call:.3e}"
        );
        // Corrected: exact for linear fields wherever B is invertible (here: everywhere).
        assert!(call < 1e-10, "{kind:?} {D}D corrected error {call:e}");
        // Plain: first-order consistent, so right up to the lattice sum error inside ...
        assert!(pi < 2e-2, "{kind:?} {D}D plain interior error {pi:e}");
        // ... but off by O(1) at the free surface, where half the support is empty.
        assert!(ps > 0.2, "{kind:?} {D}D plain surface error only {ps:e}");
        // The requirement at the surface for the automatic choice.
        assert!(cs < 0.05);

        // Conditioning of M_i: ~1 inside, larger but modest at the surface.
        let mut moment = vec![Matrix::<D>::zeros(); pos.len()];
        for p in 0..pl.len() {
            let m = f[p] * pl.rij[p] * pl.rij[p].transpose();
            moment[pl.i[p] as usize] += m;
            moment[pl.j[p] as usize] += m;
        }
        let cond: Vec<f64> = moment.iter().map(spd_condition).collect();
        let cmax_in = (0..pos.len())
            .filter(|&i| interior(i))
            .map(|i| cond[i])
            .fold(0.0, f64::max);
        let cmax = cond.iter().copied().fold(0.0, f64::max);
        println!("{D}D {kind:?}: condition of M interior <= {cmax_in:.6}, anywhere <= {cmax:.3}");
        assert!(cmax_in < 1.0 + 1e-9);

        // A strict threshold: the fallbacks are exactly the particles with incomplete
        // support (layers 0 and 1), none in the interior, and they get the plain estimate.
        let strict = GradientOptions {
            correct: true,
            max_condition: 1.0 + 1e-6,
        };
        let (mixed, st) = run(&pl, &f, &vol, &vel, &strict);
        let expect: Vec<u32> = (0..pos.len())
            .filter(|&i| !interior(i))
            .map(|i| i as u32)
            .collect();
        assert_eq!(st.fallback_ids, expect, "{kind:?} {D}D strict fallbacks");
        assert_eq!(st.fallbacks, expect.len());
        assert_eq!(st.corrected + st.fallbacks, pos.len());
        for &i in &st.fallback_ids {
            assert_eq!(mixed[i as usize], plain[i as usize]);
        }
        assert!(max_err(&mixed, &a, interior) < 1e-10);
    }
}

#[test]
fn linear_field_on_a_square_lattice_2d() {
    lattice_case::<2>(16);
}

#[test]
fn linear_field_on_a_cubic_lattice_3d() {
    lattice_case::<3>(10);
}

fn jittered_case<const D: usize>(n: usize, seed: u64) {
    let (mut pos, _) = lattice::<D>(n);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    for p in pos.iter_mut() {
        for a in 0..D {
            p[a] += 0.2 * (2.0 * rng.random::<f64>() - 1.0);
        }
    }
    let a = a_matrix::<D>();
    // A linear field with an offset: v = A x + c.
    let c = Vector::<D>::from_fn(|r, _| 0.5 - r as f64);
    let vel: Vec<Vector<D>> = pos.iter().map(|x| a * x + c).collect();
    for kind in KINDS {
        let k = AnyKernel::new(kind, D, H);
        let (pl, f) = pairs(&k, &pos);
        let vol: Vec<f64> = summation_density(&k, &pos)
            .iter()
            .map(|d| 1.0 / d)
            .collect();
        let (corr, st) = run(&pl, &f, &vol, &vel, &GradientOptions::default());
        assert_eq!(st.fallbacks, 0);
        let e = max_err(&corr, &a, |_| true);
        let (plain, _) = run(&pl, &f, &vol, &vel, &GradientOptions::plain());
        let ep = max_err(&plain, &a, |_| true);
        println!("{D}D {kind:?} jitter 0.2: max rel error corrected {e:.3e}, plain {ep:.3e}");
        assert!(e < 1e-10, "{kind:?} {D}D jittered corrected error {e:e}");
    }
}

#[test]
fn linear_field_on_a_disordered_cloud() {
    jittered_case::<2>(16, 11);
    jittered_case::<3>(9, 12);
}

#[test]
fn degenerate_neighbourhoods_fall_back() {
    // Particles on a line in 2D: M_i has rank 1 everywhere, so no correction is possible.
    let pos: Vec<Vector<2>> = (0..6).map(|i| Vector::<2>::new(i as f64, 0.0)).collect();
    let a = a_matrix::<2>();
    let vel: Vec<Vector<2>> = pos.iter().map(|x| a * x).collect();
    let k = AnyKernel::new(KernelKind::Lucy, 2, H);
    let (pl, f) = pairs(&k, &pos);
    let vol = vec![1.0; pos.len()];
    let (out, st) = run(&pl, &f, &vol, &vel, &GradientOptions::default());
    assert_eq!((st.corrected, st.fallbacks), (0, pos.len()));
    let (plain, _) = run(&pl, &f, &vol, &vel, &GradientOptions::plain());
    assert_eq!(out, plain);
    // An isolated particle: zero gradient, counted as a fallback.
    let one = [Vector::<2>::zeros()];
    let (out, st) = run(&PairList::default(), &[], &[1.0], &one, &Default::default());
    assert_eq!(st.fallback_ids, vec![0]);
    assert_eq!(out[0], Matrix::<2>::zeros());
}

fn dilatation_case<const D: usize>(n: usize) {
    let (pos, layer) = lattice::<D>(n);
    let e = 0.01;
    let vel: Vec<Vector<D>> = pos.iter().map(|x| e * x).collect();
    for kind in KINDS {
        let k = AnyKernel::new(kind, D, H);
        let (pl, f) = pairs(&k, &pos);
        let d = summation_density(&k, &pos);
        let mut rate = vec![0.0; pos.len()];
        continuity_rate(&pl, &f, &vel, &mut rate);
        let worst = (0..pos.len())
            .filter(|&i| layer[i] >= 2)
            .map(|i| (rate[i] + D as f64 * e * d[i]).abs() / (D as f64 * e * d[i]))
            .fold(0.0, f64::max);
        println!("{D}D {kind:?}: dd/dt vs -D e d, max rel error interior {worst:.3e}");
        assert!(worst < 2e-2, "{kind:?} {D}D dilatation error {worst:e}");
        // Compression everywhere, surface included.
        assert!(rate.iter().all(|&r| r < 0.0));
    }
}

#[test]
fn continuity_rate_under_uniform_dilatation() {
    dilatation_case::<2>(16);
    dilatation_case::<3>(10);
}

/// The continuity rate is the exact time derivative of the summation density: compare with
/// a central difference of d(x + t v) on a disordered cloud with a non-linear velocity.
fn summation_derivative_case<const D: usize>(n: usize, seed: u64) {
    let (mut pos, _) = lattice::<D>(n);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    for p in pos.iter_mut() {
        for a in 0..D {
            p[a] += 0.2 * (2.0 * rng.random::<f64>() - 1.0);
        }
    }
    let vel: Vec<Vector<D>> = pos
        .iter()
        .map(|x| Vector::<D>::from_fn(|a, _| (0.3 * x[(a + 1) % D]).sin() + 0.1 * x[a] * x[a]))
        .collect();
    let dt = 1e-5;
    let moved =
        |s: f64| -> Vec<Vector<D>> { pos.iter().zip(&vel).map(|(x, v)| x + s * dt * v).collect() };
    for kind in KINDS {
        let k = AnyKernel::new(kind, D, H);
        let (pl, f) = pairs(&k, &pos);
        let mut rate = vec![0.0; pos.len()];
        continuity_rate(&pl, &f, &vel, &mut rate);
        let dp = summation_density(&k, &moved(1.0));
        let dm = summation_density(&k, &moved(-1.0));
        let scale = rate.iter().map(|r| r.abs()).fold(0.0, f64::max);
        let worst = (0..pos.len())
            .map(|i| ((dp[i] - dm[i]) / (2.0 * dt) - rate[i]).abs())
            .fold(0.0, f64::max);
        println!(
            "{D}D {kind:?}: continuity rate vs d/dt of summation density: {:.3e}",
            worst / scale
        );
        assert!(
            worst < 1e-6 * scale,
            "{kind:?} {D}D: {worst:e} vs scale {scale:e}"
        );
        // Pair symmetry: each pair adds the same amount to i and j, so the total is twice
        // the pair sum.
        let total: f64 = rate.iter().sum();
        let pair_sum: f64 = (0..pl.len())
            .map(|p| -f[p] * pl.rij[p].dot(&(vel[pl.i[p] as usize] - vel[pl.j[p] as usize])))
            .sum();
        assert!((total - 2.0 * pair_sum).abs() < 1e-12 * (1.0 + total.abs()));
    }
}

#[test]
fn continuity_rate_is_the_derivative_of_summation_density() {
    summation_derivative_case::<2>(12, 21);
    summation_derivative_case::<3>(7, 22);
}
