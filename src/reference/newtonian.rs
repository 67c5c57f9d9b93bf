//! Closed-form start-up solutions of plane channel flow (Fourier series), the reference of
//! the `channel` validation.
//!
//! Both solve u_t = nu u_yy (+ g) on 0 < y < H with u(0, t) = 0, u(y, 0) = 0 inside:
//! - start-up Couette, top wall at U from t = 0:
//!   u = U y/H - (2U/pi) sum_n ((-1)^(n+1)/n) e^(-n^2 pi^2 nu t/H^2) sin(n pi y/H),
//!   whose series at t = 0 is the sine series of U y/H (so u(y, 0) = 0 inside) and vanishes
//!   at y = H (so u(H, t) = U);
//! - start-up Poiseuille, body acceleration g along x, both walls at rest:
//!   u = g y (H - y)/(2 nu) - (4 g H^2/(nu pi^3)) sum_{n odd} n^-3 e^(-n^2 pi^2 nu t/H^2)
//!   sin(n pi y/H).
//!
//! Terms are summed until the next term's bound (its exponential times its coefficient) is
//! below 1e-14 of the scale; at t = 0 the Couette series converges only like 1/n, so a hard
//! cap of 200 000 terms applies (u(y, 0) is then accurate to ~1e-5 U; for t > 0 the
//! exponential makes a few dozen terms enough for 1e-10).

use std::f64::consts::PI;

const MAX_TERMS: usize = 200_000;

/// Start-up Couette velocity u(y, t): gap `h`, top wall speed `u_top`, kinematic viscosity
/// `nu`.
pub fn couette_startup(y: f64, t: f64, h: f64, u_top: f64, nu: f64) -> f64 {
    let steady = u_top * y / h;
    let k = PI * PI * nu * t / (h * h);
    let mut sum = 0.0;
    for n in 1..=MAX_TERMS {
        let nf = n as f64;
        let decay = (-nf * nf * k).exp();
        let coef = decay / nf;
        if coef < 1e-14 {
            break;
        }
        let sign = if n % 2 == 1 { 1.0 } else { -1.0 };
        sum += sign * coef * (nf * PI * y / h).sin();
    }
    steady - 2.0 * u_top / PI * sum
}

/// Start-up Poiseuille velocity u(y, t): gap `h`, body acceleration `g`, kinematic viscosity
/// `nu`.
pub fn poiseuille_startup(y: f64, t: f64, h: f64, g: f64, nu: f64) -> f64 {
    let steady = g / (2.0 * nu) * y * (h - y);
    let k = PI * PI * nu * t / (h * h);
    let mut sum = 0.0;
    for n in (1..=MAX_TERMS).step_by(2) {
        let nf = n as f64;
        let coef = (-nf * nf * k).exp() / (nf * nf * nf);
        if coef < 1e-14 {
            break;
        }
        sum += coef * (nf * PI * y / h).sin();
    }
    steady - 4.0 * g * h * h / (nu * PI.powi(3)) * sum
}

/// Steady Poiseuille centre-line speed g H^2/(8 nu).
pub fn poiseuille_max(h: f64, g: f64, nu: f64) -> f64 {
    g * h * h / (8.0 * nu)
}

#[cfg(test)]
mod tests {
    use super::*;

    const H: f64 = 1.3;
    const NU: f64 = 0.7;

    #[test]
    fn long_times_give_the_steady_profiles() {
        for i in 0..=10 {
            let y = H * i as f64 / 10.0;
            let c = couette_startup(y, 1e3, H, 2.0, NU);
            assert!((c - 2.0 * y / H).abs() < 1e-12, "couette {y}: {c}");
            let p = poiseuille_startup(y, 1e3, H, 3.0, NU);
            assert!((p - 3.0 / (2.0 * NU) * y * (H - y)).abs() < 1e-12);
        }
    }

    #[test]
    fn start_from_rest_and_satisfy_the_walls() {
        for i in 1..10 {
            let y = H * i as f64 / 10.0;
            assert!(couette_startup(y, 0.0, H, 2.0, NU).abs() < 1e-4);
            assert!(poiseuille_startup(y, 0.0, H, 3.0, NU).abs() < 1e-10);
        }
        for t in [1e-3, 0.1, 1.0] {
            assert!(couette_startup(0.0, t, H, 2.0, NU).abs() < 1e-12);
            assert!((couette_startup(H, t, H, 2.0, NU) - 2.0).abs() < 1e-12);
            assert!(poiseuille_startup(0.0, t, H, 3.0, NU).abs() < 1e-12);
            assert!(poiseuille_startup(H, t, H, 3.0, NU).abs() < 1e-12);
        }
    }

    #[test]
    fn satisfy_the_diffusion_equation() {
        let (g, u) = (3.0, 2.0);
        let (ey, et) = (1e-3, 1e-5);
        for t in [0.02, 0.1, 0.5] {
            for i in 1..10 {
                let y = H * i as f64 / 10.0;
                let c = |y: f64, t: f64| couette_startup(y, t, H, u, NU);
                let ut = (c(y, t + et) - c(y, t - et)) / (2.0 * et);
                let res = ut - NU * (c(y + ey, t) - 2.0 * c(y, t) + c(y - ey, t)) / (ey * ey);
                // Relative to the size of u_t (finite differences are O(1e-6) accurate).
                assert!(
                    res.abs() < 1e-5 * (1.0 + ut.abs()),
                    "couette t {t} y {y}: residual {res}, u_t {ut}"
                );
                let p = |y: f64, t: f64| poiseuille_startup(y, t, H, g, NU);
                let ut = (p(y, t + et) - p(y, t - et)) / (2.0 * et);
                let res = ut - NU * (p(y + ey, t) - 2.0 * p(y, t) + p(y - ey, t)) / (ey * ey) - g;
                assert!(
                    res.abs() < 1e-5 * (1.0 + ut.abs() + g),
                    "poiseuille t {t} y {y}: residual {res}, u_t {ut}"
                );
            }
        }
    }
}
