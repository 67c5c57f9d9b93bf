//! The measured cost model behind the plan's wall-time estimates (`--check`, and the job
//! sizing of `scripts/size-job.awk`, which reads the plan's "cost model" line): one place
//! for the constants, each measured on one idle core of the development machine kind.

/// Particle-steps per second and core of a 2D network box (`scripts/bench-network`).
pub const MICRO_RATE_2D: f64 = 1.3e6;
/// The same for a 3D box.
pub const MICRO_RATE_3D: f64 = 2.4e5;
/// Macro particle-steps per second per macro rank (`scripts/bench-macro`).
pub const MACRO_RATE: f64 = 8.25e5;
/// Wall time of the coupling exchange per worker and interval [s] (`scripts/bench-coupling`).
pub const EXCHANGE_SECONDS: f64 = 2e-6;

/// Micro particle-steps per second and core in dimension `dim`.
pub fn micro_rate(dim: usize) -> f64 {
    if dim == 3 {
        MICRO_RATE_3D
    } else {
        MICRO_RATE_2D
    }
}

/// The plan's line of the model, in the words `scripts/size-job.awk` parses.
pub fn plan_line(dim: usize) -> (String, String) {
    (
        "cost model".into(),
        format!(
            "micro {:.3e} particle-steps/s per core, macro {MACRO_RATE:.3e} particle-steps/s \
             per macro rank, exchange {EXCHANGE_SECONDS:.1e} s per worker and interval",
            micro_rate(dim)
        ),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The line carries each constant so that parsing it back gives the same numbers.
    #[test]
    fn plan_line_round_trips() {
        for dim in [2, 3] {
            let (_, v) = plan_line(dim);
            let num = |after: &str| -> f64 {
                let rest = &v[v.find(after).unwrap() + after.len()..];
                rest.split_whitespace().next().unwrap().parse().unwrap()
            };
            assert_eq!(num("micro "), micro_rate(dim));
            assert_eq!(num("macro "), MACRO_RATE);
            assert_eq!(num("exchange "), EXCHANGE_SECONDS);
        }
    }
}
