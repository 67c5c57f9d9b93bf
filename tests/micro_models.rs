//! Physics of the closed-form and dumbbell micro models (issue 3): Oldroyd-B start-up and
//! SAOS against their closed forms, Hookean dumbbells against Oldroyd-B within their
//! standard errors, FENE-P shear thinning, FENE extensibility, bit-identical save/restore and
//! seed determinism. Run optimised: `cargo test --release --test micro_models`.

use lhmm::micro::cell::Matrix;
use lhmm::micro::dumbbell::{DumbbellParams, Dumbbells, Spring};
use lhmm::micro::model::MicroModel;
use lhmm::micro::none::NoPolymer;
use lhmm::micro::oldroyd_b::OldroydB;
use lhmm::micro::saos::{amplitude_sweep, log_frequencies, oscillate};

fn shear<const D: usize>(rate: f64) -> Matrix<D> {
    let mut l = Matrix::<D>::zeros();
    l[(0, 1)] = rate;
    l
}

/// Exact span averages over [a, b] of Oldroyd-B start-up shear from rest:
/// tau_xy = eta_p rate (1 - e^{-t/l}), N1 = 2 eta_p l rate^2 [1 - (1 + t/l) e^{-t/l}].
fn startup_exact(eta_p: f64, lambda: f64, rate: f64, a: f64, b: f64) -> (f64, f64) {
    let (ea, eb) = ((-a / lambda).exp(), (-b / lambda).exp());
    let w = b - a;
    let txy = eta_p * rate * (w - lambda * (ea - eb)) / w;
    let n1 = 2.0
        * eta_p
        * lambda
        * rate
        * rate
        * (w - lambda * ((2.0 + a / lambda) * ea - (2.0 + b / lambda) * eb))
        / w;
    (txy, n1)
}

/// Maxwell moduli (G', G'').
fn maxwell(g: f64, lambda: f64, omega: f64) -> (f64, f64) {
    let wl = omega * lambda;
    (g * wl * wl / (1.0 + wl * wl), g * wl / (1.0 + wl * wl))
}

fn rel(a: f64, b: f64) -> f64 {
    ((a - b) / b).abs()
}

fn ob_startup<const D: usize>() -> f64 {
    let (eta_p, lambda) = (2.5, 0.7);
    let mut worst: f64 = 0.0;
    for wi in [0.5, 2.0] {
        let rate = wi / lambda;
        let mut m = OldroydB::<D>::new(eta_p, lambda);
        // Uneven spans, short and long, out to 8 lambda.
        let mut t = 0.0;
        let spans: Vec<f64> = (0..40)
            .map(|k| lambda * (0.05 + 0.35 * ((k * 7 % 11) as f64 / 10.0)))
            .collect();
        for span in spans {
            let avg = m.advance(&shear::<D>(rate), span).unwrap();
            let (txy, n1) = startup_exact(eta_p, lambda, rate, t, t + span);
            let s = avg.mean;
            let e_xy = rel(s[(0, 1)], txy);
            let e_n1 = rel(s[(0, 0)] - s[(1, 1)], n1);
            assert!(
                e_xy < 1e-6,
                "D={D} Wi={wi} t={t}: tau_xy {} vs {txy}",
                s[(0, 1)]
            );
            assert!(
                e_n1 < 1e-6,
                "D={D} Wi={wi} t={t}: N1 {} vs {n1}",
                s[(0, 0)] - s[(1, 1)]
            );
            assert_eq!(s[(0, 1)], s[(1, 0)]);
            assert!(
                s.trace().abs() < 1e-12 * (1.0 + n1),
                "deviatoric: trace {}",
                s.trace()
            );
            if D == 3 {
                // N2 = tau_yy - tau_zz = 0 for UCM, and no xz, yz stress.
                assert!((s[(1, 1)] - s[(2, 2)]).abs() < 1e-9 * (1.0 + n1));
                assert!(s[(0, 2)].abs() < 1e-12 && s[(1, 2)].abs() < 1e-12);
            }
            worst = worst.max(e_xy).max(e_n1);
            t += span;
        }
        assert!((m.time() - t).abs() < 1e-12);
    }
    worst
}

#[test]
fn oldroyd_b_startup_shear_is_exact() {
    let w2 = ob_startup::<2>();
    let w3 = ob_startup::<3>();
    eprintln!("oldroyd_b start-up: max relative error 2D {w2:.2e}, 3D {w3:.2e}");
}

fn ob_saos<const D: usize>() -> f64 {
    let (eta_p, lambda) = (1.5, 2.0);
    let g = eta_p / lambda;
    let mut worst: f64 = 0.0;
    for omega in log_frequencies(0.1 / lambda, 10.0 / lambda, 5) {
        let mut m = OldroydB::<D>::new(eta_p, lambda);
        let period = 2.0 * std::f64::consts::PI / omega;
        // Let the start-up transient e^{-t/lambda} decay below 1e-9.
        let transient = (21.0 * lambda / period).ceil() as usize;
        let p = oscillate(&mut m, 0.3, omega, transient, 3, 128).unwrap();
        let (gs, gl) = maxwell(g, lambda, omega);
        let (es, el) = (rel(p.g_storage, gs), rel(p.g_loss, gl));
        assert!(
            es < 1e-3 && el < 1e-3,
            "D={D} omega lambda={}: G' {} vs {gs}, G'' {} vs {gl}",
            omega * lambda,
            p.g_storage,
            p.g_loss
        );
        assert_eq!(p.cycles, 3);
        worst = worst.max(es).max(el);
    }
    worst
}

#[test]
fn oldroyd_b_saos_gives_maxwell_moduli() {
    let w2 = ob_saos::<2>();
    let w3 = ob_saos::<3>();
    eprintln!("oldroyd_b SAOS (w lambda = 0.1..10): max relative error 2D {w2:.2e}, 3D {w3:.2e}");
}

#[test]
fn oldroyd_b_shear_stress_is_linear_in_amplitude() {
    let mut m = OldroydB::<2>::new(1.0, 1.0);
    let sweep = amplitude_sweep(&mut m, &[0.01, 0.3, 3.0], 1.0, 4, 2, 64, 1e-6).unwrap();
    assert!(sweep.linear, "{sweep:?}");
    assert_eq!(sweep.points.len(), 3);
}

fn hookean(count: usize, lambda: f64, dt: f64) -> DumbbellParams {
    DumbbellParams {
        count,
        eta_p: 1.2,
        lambda,
        kbt: 0.8,
        spring: Spring::Hookean,
        dt,
        control_variate: false,
    }
}

/// Largest |difference|/stderr over the sampled points, and the largest stderr of tau_xy
/// relative to its steady value.
fn dumbbell_startup<const D: usize>(seed: u64, control_variate: bool) -> (f64, f64) {
    let lambda = 0.5;
    let mut worst: f64 = 0.0;
    let mut worst_se: f64 = 0.0;
    for wi in [0.5, 2.0] {
        let p = DumbbellParams {
            control_variate,
            ..hookean(20_000, lambda, lambda / 50.0)
        };
        let rate = wi / lambda;
        let mut m = Dumbbells::<D>::new(p, seed, 7);
        let span = 0.25 * lambda;
        let (steady_xy, steady_n1) = (p.eta_p * rate, 2.0 * p.eta_p * lambda * rate * rate);
        let mut t = 0.0;
        for k in 1..=20 {
            let avg = m.advance(&shear::<D>(rate), span).unwrap();
            let (txy, n1) = startup_exact(p.eta_p, lambda, rate, t, t + span);
            t += span;
            // Sampled times t/lambda = 1, 2, 3, 4, 5.
            if k % 4 != 0 {
                continue;
            }
            let s = avg.mean;
            let se_xy = avg.stderr[(0, 1)];
            // Dumbbells are independent: the N1 error adds the xx and yy errors at worst in
            // quadrature plus their covariance; bound it by their sum.
            let se_n1 = avg.stderr[(0, 0)] + avg.stderr[(1, 1)];
            assert!(se_xy < 0.05 * steady_xy, "D={D} Wi={wi}: stderr xy {se_xy}");
            assert!(se_n1 < 0.05 * steady_n1, "D={D} Wi={wi}: stderr N1 {se_n1}");
            let z_xy = (s[(0, 1)] - txy).abs() / se_xy;
            let z_n1 = (s[(0, 0)] - s[(1, 1)] - n1).abs() / se_n1;
            assert!(
                z_xy < 3.0,
                "D={D} Wi={wi} t={t}: tau_xy {} vs {txy} (stderr {se_xy})",
                s[(0, 1)]
            );
            assert!(
                z_n1 < 3.0,
                "D={D} Wi={wi} t={t}: N1 {} vs {n1} (stderr {se_n1})",
                s[(0, 0)] - s[(1, 1)]
            );
            worst = worst.max(z_xy).max(z_n1);
            worst_se = worst_se.max(se_xy / steady_xy);
        }
        assert_eq!(
            m.cost(),
            m.steps() * if control_variate { 40_000 } else { 20_000 }
        );
    }
    (worst, worst_se)
}

#[test]
fn hookean_dumbbells_reproduce_oldroyd_b_startup() {
    let z2 = dumbbell_startup::<2>(11, false);
    let z3 = dumbbell_startup::<3>(12, false);
    eprintln!(
        "Hookean dumbbell start-up: worst point {:.2} stderr (2D), {:.2} (3D); stderr(xy) up \
         to {:.2}% / {:.2}% of steady",
        z2.0,
        z3.0,
        100.0 * z2.1,
        100.0 * z3.1
    );
    let z2 = dumbbell_startup::<2>(13, true);
    let z3 = dumbbell_startup::<3>(14, true);
    eprintln!(
        "Hookean dumbbell start-up, control variate: worst point {:.2} stderr (2D), {:.2} (3D); \
         stderr(xy) up to {:.2}% / {:.2}% of steady",
        z2.0,
        z3.0,
        100.0 * z2.1,
        100.0 * z3.1
    );
}

fn dumbbell_saos<const D: usize>(seed: u64) -> f64 {
    let lambda = 1.0;
    let mut worst: f64 = 0.0;
    // gamma0 = 1: Weissenberg numbers gamma0 omega lambda = 0.5 and 2.
    for (wl, transient) in [(0.5, 1), (2.0, 3)] {
        let p = hookean(1_000, lambda, lambda / 40.0);
        let g = p.modulus();
        let omega = wl / lambda;
        let mut m = Dumbbells::<D>::new(p, seed, 3);
        let pt = oscillate(&mut m, 1.0, omega, transient, 64, 32).unwrap();
        let (gs, gl) = maxwell(g, lambda, omega);
        assert!(pt.g_storage_err < 0.05 * gs, "D={D} wl={wl}: {pt:?}");
        assert!(pt.g_loss_err < 0.05 * gl, "D={D} wl={wl}: {pt:?}");
        let zs = (pt.g_storage - gs).abs() / pt.g_storage_err;
        let zl = (pt.g_loss - gl).abs() / pt.g_loss_err;
        assert!(
            zs < 3.0,
            "D={D} wl={wl}: G' {} vs {gs}: {pt:?}",
            pt.g_storage
        );
        assert!(zl < 3.0, "D={D} wl={wl}: G'' {} vs {gl}: {pt:?}", pt.g_loss);
        worst = worst.max(zs).max(zl);
    }
    worst
}

#[test]
fn hookean_dumbbells_reproduce_maxwell_saos() {
    let z2 = dumbbell_saos::<2>(21);
    let z3 = dumbbell_saos::<3>(22);
    eprintln!("Hookean dumbbell SAOS: worst point {z2:.2} stderr (2D), {z3:.2} (3D)");
}

/// Steady shear viscosity and its standard error.
fn steady_eta<const D: usize>(p: DumbbellParams, wi: f64) -> (f64, f64) {
    let rate = wi / p.lambda;
    let mut m = Dumbbells::<D>::new(p, 5, 1);
    m.advance(&shear::<D>(rate), 10.0 * p.lambda).unwrap();
    let avg = m.advance(&shear::<D>(rate), 10.0 * p.lambda).unwrap();
    (avg.mean[(0, 1)] / rate, avg.stderr[(0, 1)] / rate)
}

#[test]
fn fene_p_shear_thins() {
    let b = 50.0;
    let p = DumbbellParams {
        count: 10_000,
        eta_p: 1.0,
        lambda: 1.0,
        kbt: 1.0,
        spring: Spring::FeneP { b },
        dt: 0.01,
        control_variate: false,
    };
    // Zero-shear viscosity of this Peterlin closure: eta_p b/(b + D).
    let eta0 = p.eta_p * b / (b + 2.0);
    for control_variate in [false, true] {
        let p = DumbbellParams {
            control_variate,
            ..p
        };
        let (eta_lo, se_lo) = steady_eta::<2>(p, 0.1);
        let (eta_hi, se_hi) = steady_eta::<2>(p, 10.0);
        eprintln!(
            "FENE-P b={b} (control variate {control_variate}): eta(Wi=0.1) = {eta_lo:.4} +- \
             {se_lo:.4} (eta0 {eta0:.4}), eta(Wi=10) = {eta_hi:.4} +- {se_hi:.4}"
        );
        assert!(
            (eta_lo - eta0).abs() < 4.0 * se_lo + 0.02 * eta0,
            "eta(0.1) = {eta_lo} vs {eta0}"
        );
        assert!(
            eta_hi + 4.0 * se_hi < 0.8 * (eta_lo - 4.0 * se_lo),
            "{eta_hi} vs {eta_lo}"
        );
    }
}

fn fene_bounded<const D: usize>() -> f64 {
    let b = 10.0;
    let p = DumbbellParams {
        count: 2_000,
        eta_p: 1.0,
        lambda: 1.0,
        kbt: 1.0,
        spring: Spring::Fene { b },
        dt: 0.05,
        control_variate: false,
    };
    let mut worst: f64 = 0.0;
    let mut ext = Matrix::<D>::zeros();
    ext[(0, 0)] = 5.0;
    ext[(1, 1)] = -5.0 / (D - 1) as f64;
    if D == 3 {
        ext[(2, 2)] = -2.5;
    }
    for grad in [shear::<D>(50.0), ext] {
        let mut m = Dumbbells::<D>::new(p, 9, 2);
        for _ in 0..10 {
            m.advance(&grad, 0.3).unwrap();
            for q in m.configurations() {
                assert!(q.norm_squared() < b, "|Q|^2 = {} >= b", q.norm_squared());
            }
        }
        let x = m.max_extension();
        assert!(x < 1.0, "max extension {x}");
        // The flow really stretched the springs to near full extension.
        assert!(x > 0.9, "max extension only {x}");
        worst = worst.max(x);
    }
    worst
}

#[test]
fn fene_never_exceeds_q0() {
    let x2 = fene_bounded::<2>();
    let x3 = fene_bounded::<3>();
    eprintln!("FENE b=10: max Q^2/Q0^2 = {x2:.6} (2D), {x3:.6} (3D)");
}

fn general_gradient<const D: usize>(k: usize) -> Matrix<D> {
    let mut l = Matrix::<D>::from_fn(|i, j| (((i * 3 + j * 5 + k) % 7) as f64 - 3.0) * 0.2);
    let tr = l.trace() / D as f64;
    for i in 0..D {
        l[(i, i)] -= tr;
    }
    l
}

/// Run A: k spans; run B: k/2 spans, save, fresh model, restore, k/2 spans.
fn check_restart<const D: usize, M: MicroModel<D>>(make: impl Fn() -> M, k: usize) {
    let span = 0.37;
    let mut a = make();
    let mut out_a = Vec::new();
    for s in 0..k {
        out_a.push(a.advance(&general_gradient::<D>(s), span).unwrap());
    }
    let mut b = make();
    let mut out_b = Vec::new();
    for s in 0..k / 2 {
        out_b.push(b.advance(&general_gradient::<D>(s), span).unwrap());
    }
    let state = b.save();
    drop(b);
    let mut c = make();
    c.restore(&state).unwrap();
    for s in k / 2..k {
        out_b.push(c.advance(&general_gradient::<D>(s), span).unwrap());
    }
    for (x, y) in out_a.iter().zip(&out_b) {
        for (p, q) in x.mean.iter().zip(y.mean.iter()) {
            assert_eq!(p, q);
        }
        for (p, q) in x.stderr.iter().zip(y.stderr.iter()) {
            assert_eq!(p.to_bits(), q.to_bits());
        }
        assert_eq!(x.samples, y.samples);
    }
    assert_eq!(a.time(), c.time());
    assert_eq!(a.cost(), c.cost());
    assert_eq!(a.save(), c.save());
}

#[test]
fn save_restore_is_bit_identical() {
    check_restart::<2, _>(|| OldroydB::<2>::new(1.3, 0.9), 10);
    check_restart::<3, _>(|| OldroydB::<3>::new(1.3, 0.9), 10);
    check_restart::<3, _>(NoPolymer::<3>::new, 4);
    for spring in [
        Spring::Hookean,
        Spring::FeneP { b: 20.0 },
        Spring::Fene { b: 20.0 },
    ] {
        for control_variate in [false, true] {
            let p = DumbbellParams {
                count: 300,
                eta_p: 1.0,
                lambda: 1.0,
                kbt: 1.0,
                spring,
                dt: 0.02,
                control_variate,
            };
            check_restart::<2, _>(|| Dumbbells::<2>::new(p, 4, 8), 6);
            check_restart::<3, _>(|| Dumbbells::<3>::new(p, 4, 8), 6);
        }
    }
}

#[test]
fn restore_rejects_a_foreign_state() {
    let a = OldroydB::<2>::new(1.0, 1.0);
    let mut b = OldroydB::<2>::new(1.0, 2.0);
    assert!(b.restore(&a.save()).is_err());
    let mut d = Dumbbells::<2>::new(hookean(10, 1.0, 0.01), 1, 1);
    assert!(d.restore(&a.save()).is_err());
    let other = Dumbbells::<2>::new(hookean(11, 1.0, 0.01), 1, 1);
    assert!(d.restore(&other.save()).is_err());
}

#[test]
fn dumbbell_streams_are_seeded() {
    let run = |seed: u64, id: u64| {
        let mut m = Dumbbells::<3>::new(hookean(500, 1.0, 0.02), seed, id);
        (0..3)
            .map(|k| m.advance(&general_gradient::<3>(k), 0.5).unwrap().mean)
            .collect::<Vec<_>>()
    };
    let a = run(42, 1);
    assert_eq!(a, run(42, 1));
    assert_ne!(a, run(43, 1));
    assert_ne!(a, run(42, 2));
}

#[test]
fn no_polymer_is_zero_and_keeps_time() {
    let mut m = NoPolymer::<2>::new();
    let avg = m.advance(&shear::<2>(3.0), 0.5).unwrap();
    assert_eq!(avg.mean, Matrix::<2>::zeros());
    assert_eq!(m.time(), 0.5);
    assert_eq!(m.cost(), 0);
    assert!(m.dt().is_infinite());
    let mut n = NoPolymer::<2>::new();
    n.restore(&m.save()).unwrap();
    assert_eq!(n.time(), 0.5);
}

#[test]
fn log_frequencies_span_the_range() {
    let w = log_frequencies(0.1, 10.0, 5);
    assert_eq!(w.len(), 5);
    assert_eq!(w[0], 0.1);
    assert_eq!(w[4], 10.0);
    assert!((w[2] - 1.0).abs() < 1e-12);
}

/// The exact propagator against a fine RK4 integration of dc/dt = L c + c L^T - (c - I)/l
/// (end state and Simpson time average) for a general, non-symmetric 3D gradient.
#[test]
fn oldroyd_b_general_gradient_matches_rk4() {
    use lhmm::micro::oldroyd_b::ucm_propagate;
    let lambda = 0.8;
    let l = general_gradient::<3>(2) * 1.7;
    let c0 = Matrix::<3>::new(1.3, 0.2, -0.1, 0.2, 0.9, 0.05, -0.1, 0.05, 1.1);
    let span = 1.3;
    let (end, mean) = ucm_propagate(&l, lambda, &c0, span);
    let rhs = |c: &Matrix<3>| l * c + c * l.transpose() - (c - Matrix::<3>::identity()) / lambda;
    let n = 20_000;
    let h = span / n as f64;
    let mut c = c0;
    let mut integral = c0 * (h / 3.0);
    for k in 1..=n {
        let k1 = rhs(&c);
        let k2 = rhs(&(c + k1 * (0.5 * h)));
        let k3 = rhs(&(c + k2 * (0.5 * h)));
        let k4 = rhs(&(c + k3 * h));
        c += (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (h / 6.0);
        let w = if k == n {
            1.0
        } else if k % 2 == 1 {
            4.0
        } else {
            2.0
        };
        integral += c * (w * h / 3.0);
    }
    let e_end = (end - c).abs().max() / c.abs().max();
    let e_mean = (mean - integral / span).abs().max() / mean.abs().max();
    eprintln!("oldroyd_b general 3D gradient vs RK4: end {e_end:.2e}, average {e_mean:.2e}");
    assert!(
        e_end < 1e-10 && e_mean < 1e-10,
        "end {e_end}, mean {e_mean}"
    );
    // And the model returns G dev(mean).
    let mut m = OldroydB::<3>::new(2.0, lambda);
    let avg = m.advance(&l, span).unwrap();
    let (_, mean_rest) = ucm_propagate(&l, lambda, &Matrix::<3>::identity(), span);
    let dev = mean_rest - Matrix::<3>::identity() * (mean_rest.trace() / 3.0);
    assert!((avg.mean - dev * (2.0 / lambda)).abs().max() < 1e-14);
}
