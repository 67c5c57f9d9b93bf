//! Micro models by region (`[[micro.regions]]`): which model each macro particle runs,
//! decided once from its initial position, so it depends neither on the ranks nor on how
//! the particle moves. Every rank computes the same assignment from the case.

use crate::io::case::{ModelKind, RegionModel, RegionSpec};

/// Estimated cost of a particle on a cheap (closed-form) model relative to a full micro
/// simulation, for the placement: about nothing, but not zero so that ties still spread.
pub const CHEAP_COST: f64 = 0.01;

/// The region of every macro fluid particle, by global id.
#[derive(Debug, Clone, Default)]
pub struct Assignment {
    /// Region index of each particle (None: outside every region), by id.
    region: Vec<Option<usize>>,
    /// The model of each region.
    models: Vec<RegionModel>,
}

impl Assignment {
    /// No regions: every particle runs micro.model.
    pub fn uniform() -> Self {
        Assignment::default()
    }

    /// The particles at initial `positions` (x, y) [length] (index = global id) in
    /// `regions`, the first holding a position winning. A region holding no particle is
    /// logged as a warning when `log` is set.
    pub fn new(regions: &[RegionSpec], positions: &[[f64; 2]], log: bool) -> Self {
        let region: Vec<Option<usize>> = positions
            .iter()
            .map(|&[x, y]| regions.iter().position(|r| r.contains(x, y)))
            .collect();
        let a = Assignment {
            region,
            models: regions.iter().map(|r| r.model).collect(),
        };
        let counts = a.counts();
        let empty = counts.iter().enumerate().filter(|(_, &n)| n == 0 && log);
        for (k, _) in empty {
            log::warn!(
                "micro.regions[{k}] ({}) selects no particle: check its bounds against the \
                 film's initial coordinates (x in [0, width], y in [0, length]){}",
                regions[k].model.name(),
                if k > 0 {
                    "; the first matching region wins"
                } else {
                    ""
                }
            );
        }
        a
    }

    /// The cheap model of particle `id`; None when it runs micro.model (region `full` or
    /// outside every region).
    pub fn cheap(&self, id: u64) -> Option<ModelKind> {
        self.region(id).and_then(|k| self.models[k].cheap())
    }

    /// The region of particle `id` (None: outside every region).
    pub fn region(&self, id: u64) -> Option<usize> {
        self.region.get(id as usize).copied().flatten()
    }

    /// Estimated cost of particle `id`'s model for the placement: 1 for micro.model,
    /// [`CHEAP_COST`] for a cheap one.
    pub fn cost(&self, id: u64) -> f64 {
        match self.cheap(id) {
            Some(_) => CHEAP_COST,
            None => 1.0,
        }
    }

    /// Particles per region, in region order.
    pub fn counts(&self) -> Vec<usize> {
        let mut n = vec![0; self.models.len()];
        for k in self.region.iter().flatten() {
            n[*k] += 1;
        }
        n
    }

    /// How many of particles `0..n` run micro.model.
    pub fn full_count(&self, n: u64) -> usize {
        (0..n).filter(|&id| self.cheap(id).is_none()).count()
    }

    /// How many of particles `0..n` lie outside every region.
    pub fn outside(&self, n: u64) -> usize {
        (0..n).filter(|&id| self.region(id).is_none()).count()
    }

    /// For `summary.json`: each region's model and particle count, in region order.
    pub fn summary(&self) -> serde_json::Value {
        self.models
            .iter()
            .zip(self.counts())
            .map(|(m, n)| serde_json::json!({"model": m.name(), "particles": n}))
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn region(model: RegionModel, y: [f64; 2], x: Option<[f64; 2]>) -> RegionSpec {
        RegionSpec {
            model,
            y_min: y[0],
            y_max: y[1],
            x_min: x.map(|x| x[0]),
            x_max: x.map(|x| x[1]),
        }
    }

    #[test]
    fn the_first_matching_region_wins_and_the_rest_run_the_full_model() {
        let regions = [
            region(RegionModel::Full, [0.0, 1.0], Some([0.0, 0.5])),
            region(RegionModel::None, [0.0, 1.0], None),
            region(RegionModel::Maxwell, [3.0, 4.0], None),
            region(RegionModel::OldroydB, [10.0, 11.0], None),
        ];
        let pos = [[0.25, 0.5], [0.75, 0.5], [0.75, 3.0], [0.25, 2.0]];
        let a = Assignment::new(&regions, &pos, false);
        assert_eq!(a.region(0), Some(0));
        assert_eq!(a.cheap(0), None);
        assert_eq!(a.cheap(1), Some(ModelKind::None));
        assert_eq!(a.cheap(2), Some(ModelKind::Maxwell), "bounds are inclusive");
        assert_eq!((a.region(3), a.cheap(3)), (None, None));
        assert_eq!(a.counts(), vec![1, 1, 1, 0]);
        assert_eq!(a.full_count(4), 2);
        assert_eq!((a.cost(0), a.cost(1)), (1.0, CHEAP_COST));
        assert_eq!(a.summary()[2]["model"], "maxwell");
        assert_eq!(Assignment::uniform().cheap(7), None);
    }
}
