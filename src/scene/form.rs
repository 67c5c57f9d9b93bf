//! Scene `form`: build network realizations (one per replica, spread over the ranks) and
//! save each as `network-rK.json` (a model state that `micro.network.load` reuses) with its
//! statistics in `network-rK-stats.json`.

use crate::io::output::write_json;
use crate::io::Case;
use crate::micro::model::MicroModel;
use crate::micro::network::NetworkStats;
use crate::parallel::World;
use crate::scene::registry;
use crate::Result;
use std::path::Path;

/// Form and save every realization; rank 0 gets the summary's `final` figures (all
/// statistics in replica order).
pub fn run(case: &Case, world: &World, out: &Path) -> Result<Option<serde_json::Value>> {
    let stats = crate::parallel::distribute(world, case.run.replicas, |r| match case.dim {
        2 => form_one::<2>(case, r, out),
        _ => form_one::<3>(case, r, out),
    })?;
    Ok(stats.map(|s: Vec<NetworkStats>| serde_json::json!({ "realizations": s })))
}

fn form_one<const D: usize>(case: &Case, r: usize, out: &Path) -> Result<NetworkStats> {
    let (net, stats) = registry::network::<D>(case, r as u64)?;
    registry::write_state(&out.join(format!("network-r{r}.json")), &net.save())?;
    let value = serde_json::to_value(&stats).map_err(|e| crate::Error::Io(e.to_string()))?;
    write_json(&out.join(format!("network-r{r}-stats.json")), &value)?;
    log::info!(
        "realization {r}: {} bonds, {:.3} per gel particle, largest cluster {:.3}, percolates {:?}",
        stats.bonds,
        stats.mean_bonds_per_gel,
        stats.largest_cluster_fraction,
        stats.percolates
    );
    Ok(stats)
}
