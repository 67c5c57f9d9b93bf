//! A 256-layer ziggurat sampler for the standard normal (Marsaglia & Tsang 2000, in the
//! form of Doornik 2005), inlined into the pair-noise loop: the noise draws D normals per
//! pair per step, and a generic out-of-line sampler was a quarter of the run time.

use rand::Rng;
use std::sync::LazyLock;

/// Number of layers.
const N: usize = 256;
/// Start of the tail, R.
const R: f64 = 3.654_152_885_361_009;
/// Area of each layer, V.
const V: f64 = 0.004_928_673_233_99;

/// Ziggurat tables: layer edges x and the ratios x[i+1]/x[i].
pub struct Ziggurat {
    x: [f64; N + 1],
    ratio: [f64; N],
}

static TABLES: LazyLock<Ziggurat> = LazyLock::new(Ziggurat::build);

#[inline(always)]
fn pdf(x: f64) -> f64 {
    (-0.5 * x * x).exp()
}

impl Ziggurat {
    fn build() -> Self {
        let mut x = [0.0; N + 1];
        x[0] = V / pdf(R);
        x[1] = R;
        for i in 1..N - 1 {
            x[i + 1] = (-2.0 * (V / x[i] + pdf(x[i])).ln()).sqrt();
        }
        x[N] = 0.0;
        let ratio = std::array::from_fn(|i| x[i + 1] / x[i]);
        Ziggurat { x, ratio }
    }

    /// The shared tables (built once).
    pub fn get() -> &'static Ziggurat {
        &TABLES
    }

    /// One standard normal variate.
    #[inline(always)]
    pub fn sample<G: Rng + Clone>(&self, rng: &mut G) -> f64 {
        loop {
            let bits = rng.next_u64();
            let i = (bits & 0xff) as usize;
            // 53 high bits -> u uniform in [-1, 1).
            let u = 2.0 * ((bits >> 11) as f64 * (1.0 / (1u64 << 53) as f64)) - 1.0;
            if u.abs() < self.ratio[i] {
                return u * self.x[i];
            }
            // The rare slow path works on a copy, so the caller's stream is never passed
            // by address: in [`Self::fill`]'s loop its state then stays in registers.
            let mut copy = rng.clone();
            let z = self.slow(i, u, &mut copy);
            *rng = copy;
            if let Some(z) = z {
                return z;
            }
        }
    }

    /// Fill `out` with standard normals, the same numbers as `out.len()` calls of
    /// [`Self::sample`]. The stream is copied into a local for the loop: through `&mut`
    /// each draw waited on the stores of the last.
    pub fn fill<G: Rng + Clone>(&self, rng: &mut G, out: &mut [f64]) {
        let mut local = rng.clone();
        for z in out.iter_mut() {
            *z = self.sample(&mut local);
        }
        *rng = local;
    }

    #[cold]
    #[inline(never)]
    fn slow<G: Rng>(&self, i: usize, u: f64, rng: &mut G) -> Option<f64> {
        let uniform = |g: &mut G| ((g.next_u64() >> 11) as f64 + 0.5) * (1.0 / (1u64 << 53) as f64);
        if i == 0 {
            // Tail beyond R (Marsaglia 1964).
            loop {
                let xt = -uniform(rng).ln() / R;
                let yt = -uniform(rng).ln();
                if 2.0 * yt > xt * xt {
                    return Some(if u < 0.0 { -(R + xt) } else { R + xt });
                }
            }
        }
        let x = u * self.x[i];
        let (f0, f1) = (pdf(self.x[i]), pdf(self.x[i + 1]));
        (f1 + uniform(rng) * (f0 - f1) < pdf(x)).then_some(x)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sdpd::noise::stream;

    /// Phi(x) through erfc (Numerical Recipes erfcc, |error| < 1.2e-7).
    fn phi(x: f64) -> f64 {
        let z = x.abs() / std::f64::consts::SQRT_2;
        let t = 1.0 / (1.0 + 0.5 * z);
        let p = [
            -1.26551223,
            1.00002368,
            0.37409196,
            0.09678418,
            -0.18628806,
            0.27886807,
            -1.13520398,
            1.48851587,
            -0.82215223,
            0.17087277,
        ];
        let poly = p.iter().rev().fold(0.0, |acc, c| acc * t + c);
        let erfc = t * (-z * z + poly).exp();
        if x >= 0.0 {
            1.0 - 0.5 * erfc
        } else {
            0.5 * erfc
        }
    }

    #[test]
    fn tables_close_at_the_top_layer() {
        let z = Ziggurat::get();
        // The recursion must land near 0 at the last computed edge for consistent V, R.
        assert!(
            z.x[N - 1] > 0.0 && z.x[N - 1] < 0.3,
            "x[N-1] = {}",
            z.x[N - 1]
        );
    }

    #[test]
    fn moments_tails_and_distribution_match_the_standard_normal() {
        let z = Ziggurat::get();
        let mut rng = stream(42, 0);
        let n = 2_000_000;
        let mut xs: Vec<f64> = (0..n).map(|_| z.sample(&mut rng)).collect();
        let m = xs.iter().sum::<f64>() / n as f64;
        let v = xs.iter().map(|x| (x - m).powi(2)).sum::<f64>() / n as f64;
        let k = xs.iter().map(|x| (x - m).powi(4)).sum::<f64>() / n as f64 / (v * v);
        assert!(m.abs() < 0.003, "mean {m}");
        assert!((v - 1.0).abs() < 0.004, "variance {v}");
        assert!((k - 3.0).abs() < 0.03, "kurtosis {k}");
        let tail = xs.iter().filter(|x| x.abs() > 3.0).count() as f64 / n as f64;
        assert!((tail - 0.0026998).abs() < 0.0003, "P(|x|>3) = {tail}");
        let far = xs.iter().filter(|x| x.abs() > R).count() as f64 / n as f64;
        assert!(
            (far - 2.0 * (1.0 - phi(R))).abs() < 6e-5,
            "P(|x|>R) = {far}"
        );
        // Kolmogorov–Smirnov: sup |F_n - Phi| < 1.63/sqrt(n) (1% level).
        xs.sort_by(f64::total_cmp);
        let d = xs
            .iter()
            .enumerate()
            .map(|(i, &x)| {
                let f = phi(x);
                (f - i as f64 / n as f64)
                    .abs()
                    .max(((i + 1) as f64 / n as f64 - f).abs())
            })
            .fold(0.0, f64::max);
        assert!(d < 1.63 / (n as f64).sqrt(), "KS distance {d}");
    }
}
