//! The `channel` validation: start-up Couette and start-up Poiseuille profiles of the
//! macroscale SDPD with Morris no-slip walls against the analytic Fourier series, at three
//! times (early, middle, steady) and two resolutions; the error must stay within 2% of the
//! maximum velocity and decrease with resolution. In 3D (periodic along x and z) one
//! resolution is checked against the same series and the wall shear force.

use lhmm::continuum::channel::{run, ChannelParams, ChannelRun};
use lhmm::continuum::comm::Comm;
use lhmm::reference::newtonian::{couette_startup, poiseuille_max, poiseuille_startup};

const H: f64 = 1.0;
const ETA: f64 = 1.0;
const RHO: f64 = 1.0;
const TIMES: [f64; 3] = [0.05, 0.2, 1.5];
/// ny = 10 would pass too, but too narrowly to be a robust test: its steady Poiseuille error
/// is 1.97% of u_max (ny = 20: 0.76%).
const RESOLUTIONS: [usize; 2] = [16, 32];

/// Max |u_sph - u_exact| over the layers at each sample time, relative to `scale`.
fn errors<const D: usize>(
    run: &ChannelRun<D>,
    exact: impl Fn(f64, f64) -> f64,
    scale: f64,
) -> Vec<f64> {
    run.profiles
        .iter()
        .map(|p| {
            p.y.iter()
                .zip(&p.vx)
                .map(|(&y, &v)| (v - exact(y, p.time)).abs() / scale)
                .fold(0.0, f64::max)
        })
        .collect()
}

fn check(name: &str, errs: &[Vec<f64>]) {
    for (res, e) in RESOLUTIONS.iter().zip(errs) {
        eprintln!("{name} ny = {res}: max error / u_max at t = {TIMES:?}: {e:.5?}");
    }
    for (k, e) in errs.iter().enumerate() {
        for (t, err) in TIMES.iter().zip(e) {
            assert!(
                *err < 0.02,
                "{name} ny = {}: error {err} at t = {t}",
                RESOLUTIONS[k]
            );
        }
    }
    // Steady Couette is linear, which Morris' extrapolation reproduces exactly: there both
    // errors sit at a floor of ~2e-5 and need not decrease.
    for (t, (coarse, fine)) in TIMES.iter().zip(errs[0].iter().zip(&errs[1])) {
        assert!(
            fine < coarse || (*coarse < 1e-4 && *fine < 1e-4),
            "{name}: error does not decrease with resolution at t = {t}: {coarse} -> {fine}"
        );
    }
}

fn params(ny: usize) -> ChannelParams {
    ChannelParams {
        height: H,
        ny,
        eta: ETA,
        rho0: RHO,
        times: TIMES.to_vec(),
        ..ChannelParams::default()
    }
}

#[test]
fn startup_couette_matches_the_series() {
    let u = 0.1;
    let nu = ETA / RHO;
    let errs: Vec<Vec<f64>> = RESOLUTIONS
        .iter()
        .map(|&ny| {
            let p = ChannelParams {
                wall_speed: u,
                c: 10.0 * u,
                ..params(ny)
            };
            let r = run::<2>(&p, Comm::single()).unwrap();
            eprintln!(
                "couette ny = {ny}: wall forces bottom {:?} top {:?} ({} steps)",
                r.wall_force[0], r.wall_force[1], r.steps
            );
            // Steady: the fluid drags the top wall back and the bottom one forward by the
            // wall shear stress eta U/H times the length.
            let tau = ETA * u / H * r.length;
            assert!(
                (r.wall_force[1][0] + tau).abs() < 0.01 * tau,
                "{:?}",
                r.wall_force
            );
            assert!(
                (r.wall_force[0][0] - tau).abs() < 0.01 * tau,
                "{:?}",
                r.wall_force
            );
            errors(&r, |y, t| couette_startup(y, t, H, u, nu), u)
        })
        .collect();
    check("couette", &errs);
}

#[test]
fn startup_poiseuille_matches_the_series() {
    let nu = ETA / RHO;
    let g = 0.8;
    let umax = poiseuille_max(H, g, nu);
    let errs: Vec<Vec<f64>> = RESOLUTIONS
        .iter()
        .map(|&ny| {
            let p = ChannelParams {
                body: g,
                c: 10.0 * umax,
                ..params(ny)
            };
            let r = run::<2>(&p, Comm::single()).unwrap();
            eprintln!(
                "poiseuille ny = {ny}: wall forces bottom {:?} top {:?} ({} steps)",
                r.wall_force[0], r.wall_force[1], r.steps
            );
            // Steady: each wall carries half the body force rho g H Lx.
            let half = 0.5 * RHO * g * H * r.length;
            for f in r.wall_force {
                assert!((f[0] - half).abs() < 1e-3 * half, "{:?}", r.wall_force);
            }
            errors(&r, |y, t| poiseuille_startup(y, t, H, g, nu), umax)
        })
        .collect();
    check("poiseuille", &errs);
}

#[test]
fn three_dimensional_channel_matches_the_series() {
    let nu = ETA / RHO;
    let (u, g) = (0.1, 0.8);
    let umax = poiseuille_max(H, g, nu);
    let ny = 12;
    for (name, wall_speed, body, scale) in [("couette", u, 0.0, u), ("poiseuille", 0.0, g, umax)] {
        let p = ChannelParams {
            wall_speed,
            body,
            c: 10.0 * scale,
            ..params(ny)
        };
        let r = run::<3>(&p, Comm::single()).unwrap();
        let e = errors(
            &r,
            |y, t| couette_startup(y, t, H, wall_speed, nu) + poiseuille_startup(y, t, H, body, nu),
            scale,
        );
        eprintln!("3D {name} ny = {ny}: max error / u_max at t = {TIMES:?}: {e:.5?}");
        for (t, err) in TIMES.iter().zip(&e) {
            assert!(*err < 0.02, "3D {name}: error {err} at t = {t}");
        }
        // Steady wall force along x: eta U/H (Couette) or rho g H / 2 (Poiseuille) per unit
        // wall area, the area being Lx Lz. The Couette force comes out 1.0% low at ny = 12
        // and 16 alike: the lattice sum of the friction at h = 3 dx in 3D gives an effective
        // viscosity 0.99 eta (the profile, fixed by the walls, does not see it); hence 2%.
        let area = r.length * r.length;
        let expect = if body > 0.0 {
            0.5 * RHO * g * H
        } else {
            ETA * u / H
        } * area;
        let got = r.wall_force[0][0];
        assert!(
            (got - expect).abs() < 0.02 * expect,
            "3D {name}: bottom wall force {got} vs {expect}"
        );
    }
}
