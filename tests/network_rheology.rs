//! Linear rheology of the gel/sol network (the paper's calibration trends): at the top
//! frequency G' grows linearly with the bond strength K_s at fixed c_d, and increases with
//! the crosslinking degree c_d at fixed K_s.
//!
//! The regime matters: the network is formed from the thermalised (disordered) fluid at
//! kBT = 1 (bonds along an unperturbed square lattice would carry no linear shear modulus), and
//! the top frequency (omega = 30 with eta = 20) is above the relaxation rate of the
//! network's floppy modes (mean coordination < 2D, so a static network would relax), where
//! the response is close to affine.

mod common;

use lhmm::io::case_from_str;
use lhmm::micro::saos::oscillate;
use lhmm::scene::registry;

/// The top frequency [1/time].
const OMEGA: f64 = 30.0;

fn case(k_s: f64, c_d: usize) -> String {
    common::network_saos_case(40, k_s, c_d, OMEGA)
}

/// G' at the top frequency OMEGA averaged over `replicas` realizations, with its standard error.
fn g_storage(k_s: f64, c_d: usize, replicas: usize) -> (f64, f64) {
    let c = case_from_str(&case(k_s, c_d), "test").unwrap();
    let g: Vec<f64> = (0..replicas)
        .map(|r| {
            let mut m = registry::build::<2>(&c, r as u64).unwrap();
            oscillate(m.as_mut(), 0.05, OMEGA, 1, 16, 16)
                .unwrap()
                .g_storage
        })
        .collect();
    let n = g.len() as f64;
    let mean = g.iter().sum::<f64>() / n;
    let var = g.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0);
    (mean, (var / n).sqrt())
}

/// Least-squares line y = a + b x and its R^2.
fn line(x: &[f64], y: &[f64]) -> (f64, f64, f64) {
    let n = x.len() as f64;
    let (mx, my) = (x.iter().sum::<f64>() / n, y.iter().sum::<f64>() / n);
    let sxy: f64 = x.iter().zip(y).map(|(a, b)| (a - mx) * (b - my)).sum();
    let sxx: f64 = x.iter().map(|a| (a - mx).powi(2)).sum();
    let slope = sxy / sxx;
    let icpt = my - slope * mx;
    let ss_res: f64 = x
        .iter()
        .zip(y)
        .map(|(a, b)| (b - icpt - slope * a).powi(2))
        .sum();
    let ss_tot: f64 = y.iter().map(|b| (b - my).powi(2)).sum();
    (icpt, slope, 1.0 - ss_res / ss_tot)
}

#[test]
fn g_storage_is_linear_in_k_s() {
    let ks = [25.0, 50.0, 100.0, 200.0];
    let g: Vec<(f64, f64)> = ks.iter().map(|&k| g_storage(k, 3, 3)).collect();
    for (k, (m, e)) in ks.iter().zip(&g) {
        eprintln!("K_s = {k}: G' = {m:.3} +- {e:.3}");
    }
    let y: Vec<f64> = g.iter().map(|p| p.0).collect();
    let (a, b, r2) = line(&ks, &y);
    eprintln!("G' = {a:.3} + {b:.4} K_s, R^2 = {r2:.4}");
    assert!(b > 0.0);
    assert!(r2 >= 0.98, "R^2 = {r2}");
}

#[test]
fn g_storage_grows_with_c_d() {
    let cds = [2usize, 3, 4, 5];
    let g: Vec<(f64, f64)> = cds.iter().map(|&c| g_storage(100.0, c, 3)).collect();
    for (c, (m, e)) in cds.iter().zip(&g) {
        eprintln!("c_d = {c}: G' = {m:.3} +- {e:.3}");
    }
    let lx: Vec<f64> = cds.iter().map(|&c| (c as f64).ln()).collect();
    let ly: Vec<f64> = g.iter().map(|p| p.0.max(1e-9).ln()).collect();
    let (_, b, _) = line(&lx, &ly);
    eprintln!("G' ~ c_d^{b:.2}");
    assert!(
        g.windows(2).all(|w| w[1].0 > w[0].0),
        "not monotonic: {g:?}"
    );
}
