//! Start-up plane Poiseuille flow of an Oldroyd-B fluid in closed form (Fourier series; Waters &
//! King 1970, "Unsteady flow of an elastico-viscous liquid", Rheol. Acta 9, 345–355): the
//! reference of the viscoelastic channel validation.
//!
//! Problem: walls at y = 0 and y = H, fluid at rest, body acceleration g along x from t = 0,
//! polymer shear stress tau:
//!   rho u_t = eta_s u_yy + tau_y + rho g,   lambda tau_t + tau = eta_p u_y,
//!   u(0, t) = u(H, t) = 0,   u(y, 0) = tau(y, 0) = 0.
//!
//! Numbers: eta_0 = eta_s + eta_p, nu_0 = eta_0/rho, nu_s = eta_s/rho,
//!   beta = eta_s/eta_0 (viscosity ratio, [`OldroydBPoiseuille::beta`]),
//!   E = lambda nu_0/H^2 (elasticity number on the full gap H,
//!   [`OldroydBPoiseuille::elasticity_number`]; used throughout here),
//!   E_WK = lambda nu_0/h^2 = 4 E on the half-width h = H/2
//!   ([`OldroydBPoiseuille::elasticity_number_half_width`]): the convention of the Waters–King
//!   channel series as usually quoted (e.g. the Basilisk test `poiseuille-oldroydb`), with
//!   Y = y/h - 1, T = t/lambda, u over the steady mean 2 u_max/3:
//!   U = 1.5 (1 - Y^2) - 48 sum_(k >= 1) sin((1 + Y) N/2)/N^3 e^(-a T/2) [cosh(b T/2) +
//!   (c/b) sinh(b T/2)], N = (2k - 1) pi, a = 1 + beta E_WK N^2/4, b = sqrt(a^2 - E_WK N^2),
//!   c = 1 - (2 - beta) E_WK N^2/4, which is the series below in other variables (the tests
//!   reproduce it to ~1e-13; renderings with e^(+a T/2), or cosh and sinh swapped, violate
//!   u(y, 0) = 0). Check which E a paper uses.
//!
//! Steady state: u_s = g y (H - y)/(2 nu_0), u_max = g H^2/(8 nu_0);
//!   tau_s = eta_p u_s' = (1 - beta) rho g (H/2 - y).
//!
//! Modes, k_n = n pi/H: u = sum_n a_n(t) sin(k_n y), tau = sum_n b_n(t) cos(k_n y),
//! g = sum_n g_n sin(k_n y) on (0, H), g_n = 4 g/(n pi) for odd n, 0 for even n (even modes and
//! the mean of tau stay zero):
//!   a_n' = g_n - nu_s k^2 a_n - k b_n/rho,   lambda b_n' + b_n = eta_p k a_n,
//!   a_n(0) = b_n(0) = 0 (k = k_n).
//! Eliminating b_n (differentiate the first, insert the second):
//!   lambda a'' + (1 + lambda nu_s k^2) a' + nu_0 k^2 a = g_n,   a(0) = 0,   a'(0) = g_n.
//! With a_inf = g_n/(nu_0 k^2) = 4 g H^2/(nu_0 pi^3 n^3) and w = a - a_inf:
//!   w'' + 2 alpha w' + omega^2 w = 0,   2 alpha = 1/lambda + nu_s k^2,
//!   omega^2 = nu_0 k^2/lambda,
//!   w(t) = e^(-alpha t) [w(0) C(t) + (w'(0) + alpha w(0)) S(t)],   w(0) = -a_inf,   w'(0) = g_n,
//!   C = cosh(sqrt(D) t),   S = sinh(sqrt(D) t)/sqrt(D),   D = alpha^2 - omega^2,
//! i.e. cos(sqrt(-D) t) and sin(sqrt(-D) t)/sqrt(-D) for complex roots (D < 0); for
//! |D t^2| <= 1 both are summed as Taylor series in D t^2, so critical damping (D = 0) and its
//! neighbourhood need no division by sqrt(D). For D t^2 > 1 the real roots are taken apart,
//! s_1 = -omega^2/(alpha + sqrt(D)) (slow, no cancellation) and s_2 = -(alpha + sqrt(D)).
//! b_n obeys the same equation: b_n = b_inf + e^(-alpha t) [-b_inf C - alpha b_inf S],
//! b_inf = eta_p k a_inf (b(0) = 0, b'(0) = (eta_p k a(0) - b(0))/lambda = 0).
//!
//! Root type: with x_n = lambda nu_0 k_n^2 = E pi^2 n^2, 4 lambda^2 D = (1 + beta x)^2 - 4 x, so
//! the roots are complex iff x_lo < x_n < x_hi, x_lo = 1/(1 + sqrt(1 - beta))^2,
//! x_hi = 1/(1 - sqrt(1 - beta))^2 (beta = 1/9: 0.265 and 305.6); below x_lo overdamped and
//! Newtonian-like (roots near -nu_0 k^2 and -1/lambda), above x_hi overdamped again (roots near
//! -nu_s k^2 and -1/(beta lambda)). Every odd mode is summed with the same kernel, whichever
//! type its roots are.
//!
//! Overshoot: the polymer stress lags the shear rate by ~lambda, so the fluid first accelerates
//! against the solvent stress alone (whose steady state is u_s/beta), overshoots u_s, and is
//! pulled back as the polymer stress builds up. The centre line follows mode 1:
//! - E pi^2 < x_lo (beta = 1/9: E < 0.0269): overdamped, Newtonian-like (no centre-line
//!   overshoot at E = 0.9 x_lo/pi^2, tested);
//! - x_lo < E pi^2 < x_hi: underdamped, a damped shear wave about u_s with frequency
//!   sqrt(omega_1^2 - alpha_1^2) and damping ratio alpha_1/omega_1 = (1 + beta E pi^2)/(2 pi
//!   sqrt(E)) (smallest, sqrt(beta), at E pi^2 = 1/beta): overshoot, then undershoot, ...;
//! - E pi^2 > x_hi (E > 31): overdamped again, a single overshoot: the rise to ~u_s/beta on the
//!   solvent time H^2/nu_s, then relaxation to u_s over ~beta lambda.
//!
//! The peak u(H/2)/u_s grows with E towards 1/beta (beta = 1/9, measured: 1.2374 at E = 0.1,
//! 2.7804 at E = 1, 7.2086 at E = 50; [`centreline_peak`]).
//!
//! Convergence: for n -> inf the roots tend to s_2 ~ -nu_s k^2 and s_1 -> -r, r = 1/(beta lambda)
//! (solvent diffusion, then the polymer stress relaxing behind a quasi-steady solvent):
//!   s_1 = -r - (1 - beta) r^2 kappa + O(kappa^2),   kappa = 1/(nu_s k^2),
//!   w_n = a_inf e^(-r t) [F + F kappa (2 r - (1 - beta) r^2 t)] + O(n^-7) + (fast) e^(s_2 t),
//!   b_n - b_inf = -b_inf e^(-r t) [1 + kappa (r - (1 - beta) r^2 t)] + O(n^-6) + (fast) e^(s_2 t),
//! with F = (1 - beta)/beta (the solvent-only steady state u_s/beta, relaxing), so the plain
//! series decays only like n^-3 (velocity) and n^-2 (stress) at every t. Those limits are summed
//! in closed form, with sum_(n odd) sin(n x)/n^3 = (pi/8) x (pi - x),
//! sum_(n odd) sin(n x)/n^5 = (pi x/96)(pi^3 - 2 pi x^2 + x^3),
//! sum_(n odd) cos(n x)/n^2 = (pi/8)(pi - 2x), sum_(n odd) cos(n x)/n^4 = pi^4/96 - pi^2 x^2/16 +
//! pi x^3/24 (0 <= x <= pi), i.e. for 0 <= y <= H:
//!   u = u_s (1 + F e^(-r t)) + cu(t) 4 g H^4/(nu_0 nu_s pi^5) S_5(pi y/H)
//!       + sum_(n odd) [w_n - a_inf (F e^(-r t) + kappa cu(t))] sin(k_n y),
//!   tau = tau_s (1 - e^(-r t)) + ct(t) 4 (1 - beta) rho g H^3/(nu_s pi^4) C_4(pi y/H)
//!       + sum_(n odd) [b_n - b_inf + b_inf (e^(-r t) - kappa ct(t))] cos(k_n y),
//!   cu = F e^(-r t) (2 r - (1 - beta) r^2 t),   ct = e^(-r t) ((1 - beta) r^2 t - r),
//! S_5 and C_4 the n^-5 and n^-4 sums above. The second-order parts (cu, ct) are large for the
//! low modes, kappa_1 r = 1/(beta^2 E pi^2), and cancel against the series; they are used only
//! while that amplification 2 F kappa_1 r <= 2e3 (beta = 1/9: E >= 0.0656), otherwise the
//! first-order parts alone (terms O(n^-5) and O(n^-4) then).
//!
//! Truncation: once x_n >= 2 x_hi (real, well separated roots) each term is bounded by its
//! pieces on e^(s_1 t), e^(s_2 t) and the lag e^(s_1 t) - e^(-r t); the sum stops when n times
//! that bound is below 1e-13 of the scale (u_max for u, rho g H/2 for tau), which bounds the
//! tail. A cap of MAX_TERMS odd modes applies; with solvent it is reached only for
//! t nu_s/H^2 <~ 1e-11, i.e. at t = 0 (where u = tau = 0 is returned anyway). beta = 1/9:
//! 5–600 modes for the velocity and 5–1300 for the stress at t >= 0.01 lambda for E = 0.1 and
//! 1; the first-order path (small E) takes 10–30 times more.
//!
//! Accuracy: truncation below 1e-13 of the scale; rounding ~1e-14 u_max on the first-order
//! path and up to ~1e-11 u_max on the second-order one near its threshold (measured 9e-12 at
//! E = 0.1, 4e-13 at E = 1, beta = 1/9).
//!
//! Special cases: lambda = 0 is the Newtonian series of [`super::newtonian`] with nu_0
//! (tau = eta_p u_y); eta_s = 0 (upper-convected Maxwell, beta = 0: no upper band, shear-wave
//! fronts) has no closed-form limit and runs to the cap (measured ~1e-11 u_max; ahead of the
//! fronts, which leave the walls at sqrt(nu_0/lambda), the fluid is exactly at u = g t). The
//! closed forms hold on 0 <= y <= H only (outside the walls the result is not the periodic
//! extension of the series).

use super::newtonian::poiseuille_startup;
use std::f64::consts::PI;

/// Hard cap on the odd modes summed.
const MAX_TERMS: usize = 200_000;
/// Truncation tolerance relative to the scale (u_max, rho g H/2).
const TOL: f64 = 1e-13;
/// Largest amplification of the rounding accepted for the second-order closed-form parts.
const MAX_AMPLIFICATION: f64 = 2e3;

/// Start-up plane Poiseuille flow of an Oldroyd-B fluid: walls at y = 0 and y = `height`, body
/// acceleration `g` along x from t = 0, density `rho`, solvent and polymer viscosities `eta_s`
/// and `eta_p`, relaxation time `lambda`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OldroydBPoiseuille {
    /// Gap H between the walls.
    pub height: f64,
    /// Body acceleration along x.
    pub g: f64,
    /// Density.
    pub rho: f64,
    /// Solvent viscosity (dynamic).
    pub eta_s: f64,
    /// Polymer viscosity (dynamic).
    pub eta_p: f64,
    /// Relaxation time.
    pub lambda: f64,
}

impl OldroydBPoiseuille {
    /// From the dimensionless numbers: gap `height`, density `rho`, total kinematic viscosity
    /// `nu0`, viscosity ratio `beta` = eta_s/eta_0, elasticity number `e` = lambda nu_0/H^2 (full
    /// gap) and the steady centre-line speed `u_max` (sets g = 8 nu_0 u_max/H^2).
    pub fn from_numbers(height: f64, rho: f64, nu0: f64, beta: f64, e: f64, u_max: f64) -> Self {
        let eta0 = rho * nu0;
        Self {
            height,
            g: 8.0 * nu0 * u_max / (height * height),
            rho,
            eta_s: beta * eta0,
            eta_p: (1.0 - beta) * eta0,
            lambda: e * height * height / nu0,
        }
    }

    /// Total viscosity eta_0 = eta_s + eta_p.
    pub fn eta0(&self) -> f64 {
        self.eta_s + self.eta_p
    }

    /// Total kinematic viscosity nu_0 = eta_0/rho.
    pub fn nu0(&self) -> f64 {
        self.eta0() / self.rho
    }

    /// Viscosity ratio beta = eta_s/(eta_s + eta_p).
    pub fn beta(&self) -> f64 {
        self.eta_s / self.eta0()
    }

    /// Elasticity number on the full gap, E = lambda (eta_s + eta_p)/(rho H^2).
    pub fn elasticity_number(&self) -> f64 {
        self.lambda * self.nu0() / (self.height * self.height)
    }

    /// Elasticity number on the half-width h = H/2, E_WK = lambda eta_0/(rho h^2) = 4 E (the
    /// convention of the Waters–King channel series as usually quoted).
    pub fn elasticity_number_half_width(&self) -> f64 {
        4.0 * self.elasticity_number()
    }

    /// Viscous time H^2/nu_0.
    pub fn viscous_time(&self) -> f64 {
        self.height * self.height / self.nu0()
    }

    /// Steady velocity u_s = g y (H - y)/(2 nu_0).
    pub fn steady_velocity(&self, y: f64) -> f64 {
        self.g * y * (self.height - y) / (2.0 * self.nu0())
    }

    /// Steady centre-line speed g H^2/(8 nu_0).
    pub fn steady_max(&self) -> f64 {
        self.g * self.height * self.height / (8.0 * self.nu0())
    }

    /// Steady polymer shear stress tau_s = (1 - beta) rho g (H/2 - y).
    pub fn steady_stress(&self, y: f64) -> f64 {
        self.eta_p / self.eta0() * self.rho * self.g * (0.5 * self.height - y)
    }

    fn check(&self) {
        assert!(
            self.height > 0.0
                && self.rho > 0.0
                && self.eta_s >= 0.0
                && self.eta_p >= 0.0
                && self.eta0() > 0.0
                && self.lambda >= 0.0,
            "Oldroyd-B Poiseuille: need H, rho, eta_0 > 0 and eta_s, eta_p, lambda >= 0: {self:?}"
        );
    }
}

/// e^(-alpha t) C(t) and e^(-alpha t) S(t) (module doc) for the damping `alpha` and the
/// stiffness `omega2`: C'' + 2 alpha C' + omega2 C = 0 with C = cosh(sqrt(D) t) and
/// S = sinh(sqrt(D) t)/sqrt(D), D = alpha^2 - omega2, continued to cos/sin for D < 0.
fn damped_kernel(alpha: f64, omega2: f64, t: f64) -> (f64, f64) {
    let omega = omega2.sqrt();
    // Factored to keep the relative accuracy near critical damping.
    let d = (alpha - omega) * (alpha + omega);
    let z = d * t * t;
    if z.abs() <= 1.0 {
        // cosh(sqrt(z)) = sum z^j/(2j)!, sinh(sqrt(z))/sqrt(z) = sum z^j/(2j+1)!; 12 terms
        // leave < 1e-20 at |z| = 1.
        let (mut c, mut s, mut tc, mut ts) = (1.0, 1.0, 1.0, 1.0);
        for j in 1..=12 {
            let jf = j as f64;
            tc *= z / ((2.0 * jf - 1.0) * (2.0 * jf));
            ts *= z / ((2.0 * jf) * (2.0 * jf + 1.0));
            c += tc;
            s += ts;
        }
        let e = (-alpha * t).exp();
        (e * c, e * s * t)
    } else if z > 0.0 {
        let gamma = d.sqrt();
        let e1 = (-omega2 / (alpha + gamma) * t).exp();
        let e2 = (-(alpha + gamma) * t).exp();
        (0.5 * (e1 + e2), 0.5 * (e1 - e2) / gamma)
    } else {
        let big_omega = (-d).sqrt();
        let e = (-alpha * t).exp();
        let (sin, cos) = (big_omega * t).sin_cos();
        (e * cos, e * sin / big_omega)
    }
}

/// Per-parameter constants of the series (lambda > 0).
struct Series {
    h: f64,
    g: f64,
    lambda: f64,
    nu_s: f64,
    nu0: f64,
    eta_p: f64,
    one_m_beta: f64,
    /// Whether eta_s > 0 (else no closed-form limit: beta = 0).
    with_solvent: bool,
    /// Whether the second-order closed-form parts are used (module doc).
    second_order: bool,
    /// F = (1 - beta)/beta, 0 without solvent.
    f: f64,
    /// r = 1/(beta lambda); 0 (unused) without solvent.
    r: f64,
    /// Terms may stop once x_n = lambda nu_0 k_n^2 >= x_stop = 2 x_hi (infinite without solvent).
    x_stop: f64,
}

/// The time factors of the closed-form parts: e_r = e^(-r t), and the second-order weights
/// cu = F e_r (2 r - (1 - beta) r^2 t), ct = e_r ((1 - beta) r^2 t - r) (module doc).
struct Clock {
    t: f64,
    e_r: f64,
    cu: f64,
    ct: f64,
}

/// One odd mode at one time: the remainders of the velocity and stress coefficients after the
/// closed-form parts, and bounds on them once the roots are well separated.
struct ModeTerm {
    k: f64,
    u_rem: f64,
    tau_rem: f64,
    bounds: Option<(f64, f64)>,
}

/// sum_(n odd) sin(n x)/n^5 = (pi x/96)(pi^3 - 2 pi x^2 + x^3) on 0 <= x <= pi.
fn odd_sine_5(x: f64) -> f64 {
    PI * x / 96.0 * (PI.powi(3) - 2.0 * PI * x * x + x.powi(3))
}

/// sum_(n odd) cos(n x)/n^4 = pi^4/96 - pi^2 x^2/16 + pi x^3/24 on 0 <= x <= pi.
fn odd_cosine_4(x: f64) -> f64 {
    PI.powi(4) / 96.0 - PI * PI * x * x / 16.0 + PI * x.powi(3) / 24.0
}

impl Series {
    fn new(p: &OldroydBPoiseuille) -> Self {
        let beta = p.beta();
        let with_solvent = p.eta_s > 0.0;
        // x_hi = 1/(1 - sqrt(1 - beta))^2, written without the cancellation at small beta.
        let x_hi = if with_solvent {
            let s = (1.0 - beta).sqrt();
            (1.0 + s) * (1.0 + s) / (beta * beta)
        } else {
            f64::INFINITY
        };
        // The second-order parts multiply mode n by 2 F r kappa_n = 2 F/(beta^2 E pi^2 n^2)
        // relative to a_inf, cancelled by the series: rounding ~1e-16 times that for mode 1.
        let amplification = 2.0 * (1.0 - beta) / (beta.powi(3) * p.elasticity_number() * PI * PI);
        Self {
            second_order: with_solvent && amplification <= MAX_AMPLIFICATION,
            h: p.height,
            g: p.g,
            lambda: p.lambda,
            nu_s: p.eta_s / p.rho,
            nu0: p.nu0(),
            eta_p: p.eta_p,
            one_m_beta: 1.0 - beta,
            with_solvent,
            f: if with_solvent {
                (1.0 - beta) / beta
            } else {
                0.0
            },
            r: if with_solvent {
                1.0 / (beta * p.lambda)
            } else {
                0.0
            },
            x_stop: 2.0 * x_hi,
        }
    }

    fn clock(&self, t: f64) -> Clock {
        let r = self.r;
        let e_r = if self.with_solvent {
            (-r * t).exp()
        } else {
            0.0
        };
        if !self.second_order {
            return Clock {
                t,
                e_r,
                cu: 0.0,
                ct: 0.0,
            };
        }
        let lag = self.one_m_beta * r * r * t;
        Clock {
            t,
            e_r,
            cu: self.f * e_r * (2.0 * r - lag),
            ct: e_r * (lag - r),
        }
    }

    fn term(&self, n: usize, c: &Clock) -> ModeTerm {
        let (t, e_r) = (c.t, c.e_r);
        let nf = n as f64;
        let k = nf * PI / self.h;
        let k2 = k * k;
        let g_n = 4.0 * self.g / (nf * PI);
        let a_inf = g_n / (self.nu0 * k2);
        let b_inf = self.eta_p * k * a_inf;
        let kappa = if self.second_order {
            1.0 / (self.nu_s * k2)
        } else {
            0.0
        };
        let alpha = 0.5 * (1.0 / self.lambda + self.nu_s * k2);
        let omega2 = self.nu0 * k2 / self.lambda;
        let (ec, es) = damped_kernel(alpha, omega2, t);
        // w(0) = -a_inf, w'(0) = g_n; b(0) - b_inf = -b_inf, b'(0) = 0.
        let w = -a_inf * ec + (g_n - alpha * a_inf) * es;
        let bw = -b_inf * (ec + alpha * es);
        let u_rem = w - self.f * a_inf * e_r - a_inf * kappa * c.cu;
        let tau_rem = bw + b_inf * e_r - b_inf * kappa * c.ct;
        let bounds = (self.lambda * self.nu0 * k2 >= self.x_stop).then(|| {
            // The same remainders split over e^(s_1 t), e^(s_2 t) and the lag
            // e^(s_1 t) - e^(-r t) (= -(1 - beta) r^2 kappa t e^(-r t) + O(kappa^2)).
            let gamma = (alpha * alpha - omega2).sqrt();
            let s1 = -omega2 / (alpha + gamma);
            let s2 = -(alpha + gamma);
            let (e1, e2) = ((s1 * t).exp(), (s2 * t).exp());
            let c1 = (g_n + s2 * a_inf) / (s1 - s2);
            let c2 = -a_inf - c1;
            let d2 = -s1 * b_inf / (s1 - s2);
            let (r, rk) = (self.r, self.r * kappa);
            let lag = self.one_m_beta * r * r * t * kappa * e_r;
            let fa = self.f * a_inf;
            (
                (c1 - fa * (1.0 + 2.0 * rk)).abs() * e1
                    + fa * ((1.0 + 2.0 * rk) * (e1 - e_r) + lag).abs()
                    + c2.abs() * e2,
                (d2 - rk * b_inf).abs() * e1
                    + b_inf * ((1.0 + rk) * (e1 - e_r) + lag).abs()
                    + d2.abs() * e2,
            )
        });
        ModeTerm {
            k,
            u_rem,
            tau_rem,
            bounds,
        }
    }

    /// The velocity series and the number of odd modes summed, any t (t = 0 included: the sum
    /// then runs to the cap).
    fn velocity(&self, p: &OldroydBPoiseuille, y: f64, t: f64) -> (f64, usize) {
        let c = self.clock(t);
        let scale = TOL * p.steady_max().abs();
        let mut sum = 0.0;
        let mut terms = MAX_TERMS;
        for j in 0..MAX_TERMS {
            let n = 2 * j + 1;
            let m = self.term(n, &c);
            sum += m.u_rem * (m.k * y).sin();
            if let Some((bu, _)) = m.bounds {
                if n as f64 * bu < scale {
                    terms = j + 1;
                    break;
                }
            }
        }
        let mut closed = p.steady_velocity(y) * (1.0 + self.f * c.e_r);
        if self.second_order {
            closed += c.cu * 4.0 * self.g * self.h.powi(4) / (self.nu0 * self.nu_s * PI.powi(5))
                * odd_sine_5(PI * y / self.h);
        }
        (closed + sum, terms)
    }

    /// The polymer shear stress series and the number of odd modes summed, any t.
    fn stress(&self, p: &OldroydBPoiseuille, y: f64, t: f64) -> (f64, usize) {
        let c = self.clock(t);
        let scale = TOL * (0.5 * p.rho * p.g * p.height).abs();
        let mut sum = 0.0;
        let mut terms = MAX_TERMS;
        for j in 0..MAX_TERMS {
            let n = 2 * j + 1;
            let m = self.term(n, &c);
            sum += m.tau_rem * (m.k * y).cos();
            if let Some((_, bt)) = m.bounds {
                if n as f64 * bt < scale {
                    terms = j + 1;
                    break;
                }
            }
        }
        let mut closed = p.steady_stress(y) * (1.0 - c.e_r);
        if self.second_order {
            closed += c.ct * self.one_m_beta * p.rho * self.g * 4.0 * self.h.powi(3)
                / (self.nu_s * PI.powi(4))
                * odd_cosine_4(PI * y / self.h);
        }
        (closed + sum, terms)
    }
}

/// Newtonian start-up shear rate u_y (the y-derivative of [`poiseuille_startup`]).
fn newtonian_shear_rate(y: f64, t: f64, h: f64, g: f64, nu: f64) -> f64 {
    let steady = g / (2.0 * nu) * (h - 2.0 * y);
    let k = PI * PI * nu * t / (h * h);
    let mut sum = 0.0;
    for n in (1..=2 * MAX_TERMS).step_by(2) {
        let nf = n as f64;
        let coef = (-nf * nf * k).exp() / (nf * nf);
        if coef * nf < 1e-14 {
            break;
        }
        sum += coef * (nf * PI * y / h).cos();
    }
    steady - 4.0 * g * h / (nu * PI * PI) * sum
}

/// Start-up velocity u(y, t) of the Oldroyd-B channel (module doc); 0 for t <= 0.
pub fn oldroyd_b_poiseuille_startup(y: f64, t: f64, p: &OldroydBPoiseuille) -> f64 {
    p.check();
    if t <= 0.0 {
        return 0.0;
    }
    if p.lambda == 0.0 {
        return poiseuille_startup(y, t, p.height, p.g, p.nu0());
    }
    Series::new(p).velocity(p, y, t).0
}

/// Start-up polymer shear stress tau_xy(y, t) of the Oldroyd-B channel (module doc); 0 for
/// t <= 0. The total shear stress is this plus eta_s u_y.
pub fn oldroyd_b_poiseuille_stress(y: f64, t: f64, p: &OldroydBPoiseuille) -> f64 {
    p.check();
    if t <= 0.0 {
        return 0.0;
    }
    if p.lambda == 0.0 {
        return p.eta_p * newtonian_shear_rate(y, t, p.height, p.g, p.nu0());
    }
    Series::new(p).stress(p, y, t).0
}

/// Centre-line velocity u(H/2, t) at each of `times`.
pub fn centreline_history(p: &OldroydBPoiseuille, times: &[f64]) -> Vec<f64> {
    times
        .iter()
        .map(|&t| oldroyd_b_poiseuille_startup(0.5 * p.height, t, p))
        .collect()
}

/// The first local maximum of the centre-line velocity above its steady value, as
/// (time, u(H/2, t)); `None` when the centre line does not overshoot (or lambda = 0).
///
/// Mode 1 sets the time scales: underdamped, the peak lies within its first half-period
/// pi/sqrt(omega_1^2 - alpha_1^2) (oscillation about u_s); overdamped at large E (E pi^2 >
/// x_hi), the centre line rises on the solvent time towards u_s/beta and relaxes over
/// ~beta lambda (a single overshoot). 600 samples log-spaced from 1e-3 of the fast time scale
/// to three half-periods, or to 10/|s_slow|, locate it; golden-section refinement follows (time
/// to ~1e-8 of the bracket; the value is flat there, so the time is good to ~1e-6 relative and
/// the value to the series accuracy).
pub fn centreline_peak(p: &OldroydBPoiseuille) -> Option<(f64, f64)> {
    p.check();
    if p.lambda == 0.0 {
        return None;
    }
    let k2 = (PI / p.height).powi(2);
    let alpha = 0.5 * (1.0 / p.lambda + p.eta_s / p.rho * k2);
    let omega2 = p.nu0() * k2 / p.lambda;
    let d = alpha * alpha - omega2;
    let (t_lo, t_hi) = if d < 0.0 {
        let half = PI / (-d).sqrt();
        (1e-3 * half.min(1.0 / alpha), 3.0 * half)
    } else {
        let gamma = d.sqrt();
        (1e-3 / (alpha + gamma), 10.0 * (alpha + gamma) / omega2)
    };
    let u = |t: f64| oldroyd_b_poiseuille_startup(0.5 * p.height, t, p);
    let steady = p.steady_max();
    let n = 600;
    let at = |i: usize| t_lo * (t_hi / t_lo).powf(i as f64 / (n - 1) as f64);
    let mut prev = (0.0, 0.0);
    let mut cur = (at(0), u(at(0)));
    for i in 1..n {
        let next = (at(i), u(at(i)));
        if cur.1 >= prev.1 && cur.1 > next.1 && cur.1 > steady {
            // Golden section on [prev.0, next.0].
            let r = 0.5 * (5f64.sqrt() - 1.0);
            let (mut a, mut b) = (prev.0, next.0);
            let tol = 1e-8 * (b - a);
            let mut x1 = b - r * (b - a);
            let mut x2 = a + r * (b - a);
            let (mut f1, mut f2) = (u(x1), u(x2));
            while b - a > tol {
                if f1 > f2 {
                    b = x2;
                    x2 = x1;
                    f2 = f1;
                    x1 = b - r * (b - a);
                    f1 = u(x1);
                } else {
                    a = x1;
                    x1 = x2;
                    f1 = f2;
                    x2 = a + r * (b - a);
                    f2 = u(x2);
                }
            }
            let tm = 0.5 * (a + b);
            return Some((tm, u(tm)));
        }
        prev = cur;
        cur = next;
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    const H: f64 = 1.3;
    const RHO: f64 = 1.7;
    const NU0: f64 = 0.6;
    const UMAX: f64 = 2.0;
    const BETA: f64 = 1.0 / 9.0;

    fn params(e: f64) -> OldroydBPoiseuille {
        OldroydBPoiseuille::from_numbers(H, RHO, NU0, BETA, e, UMAX)
    }

    /// Method of lines, independent of the series: u at the nodes y_i = i h (i = 0..=n, walls
    /// held at 0), tau at the midpoints y_(i+1/2) (second order in space), classical RK4 in time
    /// with steps well inside its stability limit (time error negligible next to O(h^2)).
    struct Fd {
        p: OldroydBPoiseuille,
        n: usize,
        h: f64,
        u: Vec<f64>,
        tau: Vec<f64>,
        t: f64,
        dt: f64,
        /// Largest centre-line sample so far: (time, value), parabola through the step samples.
        peak: (f64, f64),
        last3: [(f64, f64); 3],
    }

    impl Fd {
        fn new(p: OldroydBPoiseuille, n: usize) -> Self {
            assert!(n % 16 == 0);
            let h = p.height / n as f64;
            let stiff = 4.0 * p.eta_s / (p.rho * h * h) + 1.0 / p.lambda;
            Self {
                p,
                n,
                h,
                u: vec![0.0; n + 1],
                tau: vec![0.0; n],
                t: 0.0,
                dt: 1.2 / stiff,
                peak: (0.0, 0.0),
                last3: [(0.0, 0.0); 3],
            }
        }

        fn rhs(&self, u: &[f64], tau: &[f64], du: &mut [f64], dtau: &mut [f64]) {
            let p = &self.p;
            let (h, n) = (self.h, self.n);
            du[0] = 0.0;
            du[n] = 0.0;
            for i in 1..n {
                let visc = p.eta_s * (u[i + 1] - 2.0 * u[i] + u[i - 1]) / (h * h);
                du[i] = (visc + (tau[i] - tau[i - 1]) / h) / p.rho + p.g;
            }
            for i in 0..n {
                dtau[i] = (p.eta_p * (u[i + 1] - u[i]) / h - tau[i]) / p.lambda;
            }
        }

        fn step(&mut self, dt: f64) {
            let (nu, nt) = (self.n + 1, self.n);
            let mut ku = [vec![0.0; nu], vec![0.0; nu], vec![0.0; nu], vec![0.0; nu]];
            let mut kt = [vec![0.0; nt], vec![0.0; nt], vec![0.0; nt], vec![0.0; nt]];
            let mut us = self.u.clone();
            let mut ts = self.tau.clone();
            for s in 0..4 {
                let (ku_s, kt_s) = (&mut ku[s], &mut kt[s]);
                self.rhs(&us, &ts, ku_s, kt_s);
                if s < 3 {
                    let c = if s < 2 { 0.5 * dt } else { dt };
                    for i in 0..nu {
                        us[i] = self.u[i] + c * ku[s][i];
                    }
                    for i in 0..nt {
                        ts[i] = self.tau[i] + c * kt[s][i];
                    }
                }
            }
            for i in 0..nu {
                self.u[i] += dt / 6.0 * (ku[0][i] + 2.0 * ku[1][i] + 2.0 * ku[2][i] + ku[3][i]);
            }
            for i in 0..nt {
                self.tau[i] += dt / 6.0 * (kt[0][i] + 2.0 * kt[1][i] + 2.0 * kt[2][i] + kt[3][i]);
            }
            self.t += dt;
            let c = (self.t, self.u[self.n / 2]);
            self.last3 = [self.last3[1], self.last3[2], c];
            let [(t0, u0), (_, u1), (_, u2)] = self.last3;
            if u1 > self.peak.1 && u1 >= u0 && u1 > u2 {
                // Vertex of the parabola through three equally spaced samples.
                let den = u0 - 2.0 * u1 + u2;
                let s = 0.5 * (u0 - u2) / den;
                self.peak = (t0 + (1.0 + s) * dt, u1 - 0.25 * (u0 - u2) * s);
            }
        }

        fn advance_to(&mut self, t: f64) {
            let span = t - self.t;
            if span <= 0.0 {
                return;
            }
            let steps = (span / self.dt).ceil() as usize;
            let dt = span / steps as f64;
            for _ in 0..steps {
                self.step(dt);
            }
        }
    }

    /// FD and series at the nodes y = H/16, H/8, H/4, 3H/8, H/2 (velocity) and the midpoints
    /// next to the wall and the quarter (stress), at the given times: the largest deviations
    /// relative to u_max and to rho g H/2, and the FD centre-line peak.
    struct FdRun {
        du: f64,
        dtau: f64,
        peak: (f64, f64),
        u: Vec<f64>,
    }

    fn fd_run(p: &OldroydBPoiseuille, n: usize, times: &[f64]) -> FdRun {
        let mut fd = Fd::new(*p, n);
        let nodes = [n / 16, n / 8, n / 4, 3 * n / 8, n / 2];
        let mids = [0, n / 4];
        let (mut du, mut dtau) = (0.0f64, 0.0f64);
        let mut u = Vec::new();
        for &t in times {
            fd.advance_to(t);
            for &i in &nodes {
                let y = i as f64 * fd.h;
                let s = oldroyd_b_poiseuille_startup(y, t, p);
                du = du.max((fd.u[i] - s).abs() / p.steady_max());
                u.push(fd.u[i]);
            }
            for &i in &mids {
                let y = (i as f64 + 0.5) * fd.h;
                let s = oldroyd_b_poiseuille_stress(y, t, p);
                dtau = dtau.max((fd.tau[i] - s).abs() / (0.5 * p.rho * p.g * p.height));
            }
        }
        FdRun {
            du,
            dtau,
            peak: fd.peak,
            u,
        }
    }

    fn check_against_fd(e: f64, times_visc: &[f64]) {
        let p = params(e);
        let tv = p.viscous_time();
        let (tp, up) = centreline_peak(&p).expect("overshoot");
        let mut times: Vec<f64> = times_visc.iter().map(|&s| s * tv).collect();
        times.push(tp);
        times.sort_by(f64::total_cmp);
        let runs: Vec<FdRun> = [48, 96, 192]
            .iter()
            .map(|&n| fd_run(&p, n, &times))
            .collect();
        // Richardson extrapolation (4 u_h - u_2h)/3 of the two finest grids at the same nodes:
        // removes the O(h^2) error, so it must land much closer to the series.
        let mut drich = 0.0f64;
        let mut k = 0;
        for &t in &times {
            for f in [1.0 / 16.0, 0.125, 0.25, 0.375, 0.5] {
                let rich = (4.0 * runs[2].u[k] - runs[1].u[k]) / 3.0;
                let s = oldroyd_b_poiseuille_startup(f * H, t, &p);
                drich = drich.max((rich - s).abs() / p.steady_max());
                k += 1;
            }
        }
        for (n, r) in [48, 96, 192].iter().zip(&runs) {
            eprintln!(
                "E = {e}: FD n = {n}: max |u_FD - u|/u_max = {:.2e}, \
                 max |tau_FD - tau|/(rho g H/2) = {:.2e}, FD peak {:.6} at t = {:.5} H^2/nu_0",
                r.du,
                r.dtau,
                r.peak.1 / p.steady_max(),
                r.peak.0 / tv
            );
        }
        eprintln!(
            "E = {e} (E_WK = {:.4}): series peak u(H/2)/u_s = {:.6} at t = {:.5} H^2/nu_0 \
             = {:.5} lambda; Richardson(96, 192) deviation {drich:.2e} u_max",
            p.elasticity_number_half_width(),
            up / p.steady_max(),
            tp / tv,
            tp / p.lambda
        );
        let fine = &runs[2];
        assert!(fine.du < 1e-3 && fine.dtau < 1e-3, "fine grid off");
        // Second-order convergence onto the series: halving h divides the deviation by ~4.
        for w in runs.windows(2) {
            let ratio = w[0].du / w[1].du;
            assert!((3.0..5.5).contains(&ratio), "velocity ratio {ratio}");
            let ratio = w[0].dtau / w[1].dtau;
            assert!((3.0..5.5).contains(&ratio), "stress ratio {ratio}");
        }
        assert!(
            drich < 1e-6 && drich < 0.01 * fine.du,
            "Richardson {drich} vs {}",
            fine.du
        );
        // Overshoot: value and time against the finest grid (value error O(h^2) like above).
        assert!(up > 1.01 * p.steady_max(), "no visible overshoot");
        assert!((fine.peak.1 - up).abs() < 2.0 * fine.du * p.steady_max());
        assert!(
            (fine.peak.0 - tp).abs() < 1e-2 * tp,
            "peak time {} vs {tp}",
            fine.peak.0
        );
    }

    #[test]
    fn matches_finite_differences_e_0_1() {
        check_against_fd(0.1, &[0.01, 0.05, 0.1, 0.2, 0.35, 0.6, 1.0]);
    }

    #[test]
    fn matches_finite_differences_e_1() {
        check_against_fd(1.0, &[0.02, 0.1, 0.3, 0.6, 1.5, 2.5, 4.0]);
    }

    #[test]
    fn matches_finite_differences_e_50() {
        // Mode 1 overdamped (E pi^2 > x_hi = 305.6): a single overshoot towards u_s/beta.
        check_against_fd(50.0, &[0.01, 0.05, 0.2, 0.6, 1.5, 3.0]);
    }

    #[test]
    fn kernel_is_continuous_through_critical_damping() {
        use nalgebra::Complex;
        // Against e^(-alpha t) cosh(sqrt(D) t) and e^(-alpha t) sinh(sqrt(D) t)/sqrt(D) in
        // complex arithmetic, across the branches (|D t^2| = 1) and near D = 0.
        let (alpha, t) = (5.0, 0.9);
        for z in [
            -9.0, -1.0001, -1.0, -0.9999, -0.3, -1e-9, 1e-9, 0.3, 0.9999, 1.0, 1.0001, 9.0,
        ] {
            let d = z / (t * t);
            let omega2 = alpha * alpha - d;
            let (c, s) = damped_kernel(alpha, omega2, t);
            let r = Complex::new(d, 0.0).sqrt();
            let e = (-alpha * t).exp();
            let cr = (r * t).cosh().re * e;
            let sr = ((r * t).sinh() / r).re * e;
            assert!(
                (c - cr).abs() < 1e-14 && (s - sr).abs() < 1e-14,
                "z {z}: {c} {cr}, {s} {sr}"
            );
        }
        // Exactly critical: C = 1, S = t.
        let (c, s) = damped_kernel(alpha, alpha * alpha, t);
        let e = (-alpha * t).exp();
        assert!((c - e).abs() < 1e-16 && (s - e * t).abs() < 1e-16);
    }

    #[test]
    fn newtonian_limits() {
        let tv = H * H / NU0;
        let ys: Vec<f64> = (0..=8).map(|i| H * i as f64 / 8.0).collect();
        let ts = [0.003, 0.02, 0.1, 0.3, 1.0];
        // eta_p = 0: Newtonian with nu_s for any lambda, here with mode 1 and then mode 3
        // exactly critically damped (nu k_n^2 lambda = 1: a double root at -1/lambda).
        for n in [1.0, 3.0, 2.0] {
            let k2 = (n * PI / H).powi(2);
            let p = OldroydBPoiseuille {
                height: H,
                g: 3.0,
                rho: RHO,
                eta_s: RHO * NU0,
                eta_p: 0.0,
                lambda: 1.0 / (NU0 * k2),
            };
            for &s in &ts {
                for &y in &ys {
                    let u = oldroyd_b_poiseuille_startup(y, s * tv, &p);
                    let un = poiseuille_startup(y, s * tv, H, 3.0, NU0);
                    assert!(
                        (u - un).abs() < 1e-12 * p.steady_max(),
                        "n {n} t {s} y {y}: {u} {un}"
                    );
                    assert!(oldroyd_b_poiseuille_stress(y, s * tv, &p).abs() < 1e-14);
                }
            }
        }
        // lambda -> 0 at beta = 1/9: Newtonian with nu_0, the deviation shrinking like E.
        let mut dev = Vec::new();
        for e in [1e-4, 1e-5, 1e-6] {
            let p = params(e);
            let mut worst = 0.0f64;
            for &s in &ts {
                for &y in &ys {
                    let u = oldroyd_b_poiseuille_startup(y, s * tv, &p);
                    let un = poiseuille_startup(y, s * tv, H, p.g, NU0);
                    worst = worst.max((u - un).abs() / p.steady_max());
                }
            }
            eprintln!("E = {e}: max |u - u_Newtonian|/u_max = {worst:.3e}");
            dev.push(worst);
        }
        assert!(dev[2] < 1e-5, "E = 1e-6: {}", dev[2]);
        for w in dev.windows(2) {
            let ratio = w[0] / w[1];
            assert!((7.0..13.0).contains(&ratio), "not O(E): {ratio}");
        }
        // lambda = 0 exactly: the Newtonian series, tau = eta_p u_y.
        let p = params(0.0);
        for &s in &ts {
            for &y in &ys[1..8] {
                let t = s * tv;
                assert_eq!(
                    oldroyd_b_poiseuille_startup(y, t, &p),
                    poiseuille_startup(y, t, H, p.g, NU0)
                );
                let ey = 1e-4 * H;
                let uy = (poiseuille_startup(y + ey, t, H, p.g, NU0)
                    - poiseuille_startup(y - ey, t, H, p.g, NU0))
                    / (2.0 * ey);
                let tau = oldroyd_b_poiseuille_stress(y, t, &p);
                assert!(
                    (tau - p.eta_p * uy).abs() < 1e-7 * p.rho * p.g * H,
                    "{tau} {uy}"
                );
                // ... and continuous with a small lambda.
                let q = params(1e-7);
                let tq = oldroyd_b_poiseuille_stress(y, t, &q);
                assert!((tau - tq).abs() < 1e-5 * p.rho * p.g * H, "{tau} {tq}");
            }
        }
    }

    #[test]
    fn long_times_give_the_steady_state() {
        for e in [0.1, 1.0, 10.0] {
            let p = params(e);
            let t = 60.0 * (p.lambda + p.viscous_time());
            for i in 0..=10 {
                let y = H * i as f64 / 10.0;
                let u = oldroyd_b_poiseuille_startup(y, t, &p);
                assert!(
                    (u - p.steady_velocity(y)).abs() < 1e-12 * p.steady_max(),
                    "{e} {y}"
                );
                let tau = oldroyd_b_poiseuille_stress(y, t, &p);
                let scale = p.rho * p.g * H;
                assert!((tau - p.steady_stress(y)).abs() < 1e-12 * scale, "{e} {y}");
            }
        }
    }

    #[test]
    fn start_from_rest_and_satisfy_the_walls() {
        for e in [0.1, 1.0] {
            let p = params(e);
            let tv = p.viscous_time();
            let series = Series::new(&p);
            for i in [1, 3, 6, 8, 11, 15] {
                let y = H * i as f64 / 16.0;
                // t = 0 through the series itself (the public functions return 0 there): the
                // sum of (1 + F) u_s ~ 9 u_max cancels; it runs to the cap.
                let (u0, terms) = series.velocity(&p, y, 0.0);
                assert!(u0.abs() < 1e-9 * p.steady_max(), "u(y, 0) = {u0}");
                assert_eq!(terms, MAX_TERMS);
                let (tau0, _) = series.stress(&p, y, 0.0);
                assert!(tau0.abs() < 1e-12 * p.rho * p.g * H, "tau(y, 0) = {tau0}");
                // Just after the start the walls are felt only within ~sqrt(nu_s t) << H/16:
                // the fluid has been accelerated freely, u = g t.
                let t = 1e-6 * tv;
                let u = oldroyd_b_poiseuille_startup(y, t, &p);
                assert!(
                    (u - p.g * t).abs() < 3e-11 * p.steady_max(),
                    "u = {u}, g t = {}",
                    p.g * t
                );
                let tau = oldroyd_b_poiseuille_stress(y, t, &p);
                assert!(tau.abs() < 1e-12 * p.rho * p.g * H, "tau = {tau}");
            }
            for s in [1e-4, 0.01, 0.1, 0.5, 3.0] {
                let t = s * tv;
                assert!(oldroyd_b_poiseuille_startup(0.0, t, &p).abs() < 1e-14);
                assert!(oldroyd_b_poiseuille_startup(H, t, &p).abs() < 1e-12 * p.steady_max());
            }
        }
    }

    #[test]
    fn satisfy_the_governing_equations() {
        // Residuals of both equations by central differences of the series.
        for e in [0.1, 1.0] {
            let p = params(e);
            let tv = p.viscous_time();
            let u = |y: f64, t: f64| oldroyd_b_poiseuille_startup(y, t, &p);
            let tau = |y: f64, t: f64| oldroyd_b_poiseuille_stress(y, t, &p);
            let (ey, et) = (2.5e-4 * H, 1e-5 * tv);
            let mut worst = (0.0f64, 0.0f64);
            for s in [0.05, 0.2, 0.5, 1.5] {
                let t = s * tv;
                for i in 1..8 {
                    let y = H * i as f64 / 8.0;
                    let ut = (u(y, t + et) - u(y, t - et)) / (2.0 * et);
                    let uyy = (u(y + ey, t) - 2.0 * u(y, t) + u(y - ey, t)) / (ey * ey);
                    let uy = (u(y + ey, t) - u(y - ey, t)) / (2.0 * ey);
                    let tt = (tau(y, t + et) - tau(y, t - et)) / (2.0 * et);
                    let ty = (tau(y + ey, t) - tau(y - ey, t)) / (2.0 * ey);
                    let r1 = p.rho * ut - p.eta_s * uyy - ty - p.rho * p.g;
                    let r2 = p.lambda * tt + tau(y, t) - p.eta_p * uy;
                    worst.0 = worst.0.max(r1.abs() / (p.rho * p.g));
                    worst.1 = worst.1.max(r2.abs() / (p.rho * p.g * H));
                }
            }
            eprintln!(
                "E = {e}: residuals {:.1e} (momentum / rho g), {:.1e} (stress / rho g H)",
                worst.0, worst.1
            );
            assert!(worst.0 < 2e-6 && worst.1 < 2e-6, "E = {e}: {worst:?}");
        }
    }

    /// The Waters–King series as usually quoted, transcribed independently in complex
    /// arithmetic on the half-width: Y = y/h - 1, T = t/lambda, E_WK = lambda nu_0/h^2,
    ///   u/u_mean = 1.5 (1 - Y^2) - 48 sum_(k >= 1) sin((1 + Y) N/2)/N^3 e^(-a T/2)
    ///              [cosh(b T/2) + (c/b) sinh(b T/2)],   N = (2k - 1) pi,
    ///   a = 1 + beta E_WK N^2/4,   b = sqrt(a^2 - E_WK N^2),   c = 1 - (2 - beta) E_WK N^2/4,
    /// with u_mean = 2 u_max/3; summed plainly (tail ~ n^-3) to 40 000 modes.
    fn waters_king_quoted(p: &OldroydBPoiseuille, y: f64, t: f64) -> f64 {
        use nalgebra::Complex;
        let (e, beta) = (p.elasticity_number_half_width(), p.beta());
        let (yy, tt) = (2.0 * y / p.height - 1.0, t / p.lambda);
        let mut sum = 0.0;
        for k in 1..=40_000 {
            let n = (2 * k - 1) as f64 * PI;
            let a = 1.0 + beta * e * n * n / 4.0;
            let b = Complex::new(a * a - e * n * n, 0.0).sqrt();
            let c = 1.0 - (2.0 - beta) * e * n * n / 4.0;
            // e^(-aT/2) cosh(bT/2) and e^(-aT/2) sinh(bT/2) without overflow.
            let ep = ((b - a) * (0.5 * tt)).exp();
            let em = ((-b - a) * (0.5 * tt)).exp();
            let g = (ep + em) * 0.5 + (ep - em) * 0.5 * c / b;
            sum += ((1.0 + yy) * n / 2.0).sin() / (n * n * n) * g.re;
        }
        2.0 / 3.0 * p.steady_max() * (1.5 * (1.0 - yy * yy) - 48.0 * sum)
    }

    #[test]
    fn agrees_with_the_quoted_waters_king_form() {
        // (The last two take the first-order path: second-order amplification > 2e3.)
        for (e, beta) in [
            (0.1, BETA),
            (1.0, BETA),
            (0.5, 0.3),
            (0.005, BETA),
            (2.0, 0.02),
        ] {
            let p = OldroydBPoiseuille::from_numbers(H, RHO, NU0, beta, e, UMAX);
            let mut worst = 0.0f64;
            for s in [0.1, 0.7, 2.0] {
                for i in [1, 4, 8] {
                    let (y, t) = (H * i as f64 / 16.0, s * p.lambda);
                    let u = oldroyd_b_poiseuille_startup(y, t, &p);
                    worst = worst.max((u - waters_king_quoted(&p, y, t)).abs() / p.steady_max());
                }
            }
            eprintln!("E = {e}, beta = {beta}: max |u - u_WK|/u_max = {worst:.1e}");
            assert!(worst < 1e-8, "{worst}");
        }
    }

    #[test]
    fn upper_convected_maxwell_limit() {
        // eta_s = 0: no closed-form part, summed to the cap; against the quoted form.
        let p = OldroydBPoiseuille::from_numbers(H, RHO, NU0, 0.0, 0.2, UMAX);
        for s in [0.3, 1.1] {
            for i in [1, 3, 8] {
                let (y, t) = (H * i as f64 / 16.0, s * p.lambda);
                let u = oldroyd_b_poiseuille_startup(y, t, &p);
                let w = waters_king_quoted(&p, y, t);
                assert!(
                    (u - w).abs() < 1e-8 * p.steady_max(),
                    "t {t} y {y}: {u} {w}"
                );
            }
        }
        // Hyperbolic: ahead of the shear-wave fronts (speed sqrt(nu_0/lambda) from the walls)
        // the fluid has only been accelerated, u = g t.
        let c = (p.nu0() / p.lambda).sqrt();
        for (s, y) in [(0.3, 0.5 * H), (0.3, 0.3 * H), (1.0, 0.5 * H)] {
            let t = s * p.lambda;
            assert!(c * t < y - 0.05 * H);
            let u = oldroyd_b_poiseuille_startup(y, t, &p);
            assert!(
                (u - p.g * t).abs() < 1e-10 * p.steady_max(),
                "t {t} y {y}: {u}"
            );
        }
    }

    #[test]
    fn near_critical_mode_is_continuous() {
        // Mode 1 exactly at the lower edge of the oscillating band, E pi^2 = x_lo, and a hair
        // either side.
        let x_lo = 1.0 / (1.0 + (1.0 - BETA).sqrt()).powi(2);
        let e0 = x_lo / (PI * PI);
        for s in [0.01, 0.1, 1.0, 5.0] {
            let mut v = Vec::new();
            for de in [-1e-9, 0.0, 1e-9] {
                let p = params(e0 * (1.0 + de));
                v.push(oldroyd_b_poiseuille_startup(0.5 * H, s * p.lambda, &p) / p.steady_max());
            }
            assert!(
                (v[0] - v[1]).abs() < 1e-8 && (v[2] - v[1]).abs() < 1e-8,
                "{v:?}"
            );
        }
        // No overshoot when mode 1 is overdamped.
        assert!(centreline_peak(&params(0.9 * e0)).is_none());
    }

    #[test]
    fn history_and_truncation() {
        let p = params(1.0);
        let times: Vec<f64> = (1..=20).map(|i| 0.3 * i as f64 * p.lambda).collect();
        let h = centreline_history(&p, &times);
        for (&t, &u) in times.iter().zip(&h) {
            assert_eq!(u, oldroyd_b_poiseuille_startup(0.5 * H, t, &p));
        }
        // The truncation bound stops the sums well before the cap for t >~ 0.01 lambda.
        for e in [0.1, 1.0] {
            let p = params(e);
            let series = Series::new(&p);
            for s in [0.01, 0.1, 1.0, 10.0] {
                let (_, nu) = series.velocity(&p, 0.3 * H, s * p.lambda);
                let (_, nt) = series.stress(&p, 0.3 * H, s * p.lambda);
                eprintln!("E = {e}, t = {s} lambda: {nu} velocity modes, {nt} stress modes");
                assert!(nu < 20_000 && nt < 50_000, "{nu} {nt}");
            }
        }
    }

    #[test]
    fn first_and_second_order_closed_forms_agree() {
        // The second-order closed-form parts change only the split between closed form and
        // series, not the sum: both orders agree to rounding (amplified ~2 F/(beta^2 E pi^2)).
        for e in [0.07, 0.1, 1.0] {
            let p = params(e);
            let second = Series::new(&p);
            assert!(second.second_order);
            let first = Series {
                second_order: false,
                ..Series::new(&p)
            };
            let mut worst = (0.0f64, 0.0f64);
            for s in [1e-6, 1e-3, 0.05, 0.5, 3.0] {
                let t = s * p.lambda;
                for i in [0, 1, 3, 4, 8] {
                    let y = H * i as f64 / 8.0;
                    let du = second.velocity(&p, y, t).0 - first.velocity(&p, y, t).0;
                    let dt = second.stress(&p, y, t).0 - first.stress(&p, y, t).0;
                    worst.0 = worst.0.max(du.abs() / p.steady_max());
                    worst.1 = worst.1.max(dt.abs() / (0.5 * p.rho * p.g * H));
                }
            }
            eprintln!(
                "E = {e}: first vs second order: {:.1e} u_max, {:.1e} rho g H/2",
                worst.0, worst.1
            );
            assert!(worst.0 < 3e-11 && worst.1 < 3e-11, "E = {e}: {worst:?}");
        }
    }
}
