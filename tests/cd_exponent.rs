//! G' ~ c_d^b of the network box (`scripts/cd-exponent`, docs/cd-exponent.md, issue 20
//! item 3): the committed table is what its committed csv rows give, and the explanation
//! it rests on holds on a fresh box. The explanation: the bonds' affine (Born) modulus
//! G_aff = (1/V) sum [U'' r^2 nx^2 ny^2 + U' r ny^4] grows with c_d only as fast as the mean
//! coordination z does (sublinearly), and a network with z below the central-force
//! rigidity threshold 2D = 4 relaxes its floppy modes at frequencies below ~K_s/eta, so
//! the measured G'/G_aff there rises with c_d; the exponent is b_aff plus that rise.

mod common;

use lhmm::geometry::Matrix;
use lhmm::io::case_from_str;
use lhmm::micro::model::{MicroModel, ModelState, StressAverage};
use lhmm::micro::network::Network;
use lhmm::micro::saos::oscillate;
use lhmm::scene::registry;
use std::collections::BTreeMap;

/// The network box of docs/cd-exponent.md at 400 particles (one realization per c_d).
fn network(c_d: usize) -> Network<2> {
    let text = common::network_saos_case(20, 100.0, c_d, 1.0);
    let case = case_from_str(&text, "cd-exponent").unwrap();
    registry::network::<2>(&case, 0).unwrap().0
}

/// The bonds' affine shear modulus of the current configuration (module doc), for the
/// Morse U = K_s (1 - e^-(r - r0))^2: U' = -force, U'' = 2 K_s (2 e^-2x - e^-x).
fn affine_modulus(net: &Network<2>) -> f64 {
    let (b, cell, pos) = (net.bonds(), &net.system.cell, &net.system.particles.pos);
    let m = b.morse;
    let sum: f64 = (0..b.len())
        .map(|k| {
            let d = cell.minimum_image(&(pos[b.i[k] as usize] - pos[b.j[k] as usize]));
            let r = d.norm();
            let (nx, ny, e) = (d[0] / r, d[1] / r, (-(r - m.r0)).exp());
            let u2 = 2.0 * m.k_s * (2.0 * e * e - e);
            u2 * r * r * nx * nx * ny * ny - m.force(r) * r * ny.powi(4)
        })
        .sum();
    sum / cell.volume()
}

/// A network whose reported stress is its bond part alone, so that `oscillate` fits the
/// bonds' G' without the medium's.
struct BondPart(Network<2>);

impl MicroModel<2> for BondPart {
    fn name(&self) -> &'static str {
        "network bonds"
    }
    fn advance(&mut self, grad: &Matrix<2>, span: f64) -> lhmm::Result<StressAverage<2>> {
        let mut avg = self.0.advance(grad, span)?;
        avg.mean = avg.parts.iter().find(|p| p.0 == "bond").unwrap().1;
        Ok(avg)
    }
    fn time(&self) -> f64 {
        self.0.time()
    }
    fn cost(&self) -> u64 {
        self.0.cost()
    }
    fn dt(&self) -> f64 {
        self.0.dt()
    }
    fn save(&self) -> ModelState {
        self.0.save()
    }
    fn restore(&mut self, state: &ModelState) -> lhmm::Result<()> {
        self.0.restore(state)
    }
}

/// G' of the bonds at omega over G_aff (averaged before and after), and z.
fn bond_ratio(c_d: usize, omega: f64, cycles: usize) -> (f64, f64) {
    let net = network(c_d);
    let z = 2.0 * net.bonds().len() as f64 / net.gel.iter().filter(|&&g| g).count() as f64;
    let mut m = BondPart(net);
    let before = affine_modulus(&m.0);
    let g = oscillate(&mut m, 0.05, omega, 1, cycles, 16).unwrap();
    let aff = 0.5 * (before + affine_modulus(&m.0));
    let ratio = g.g_storage / aff;
    eprintln!(
        "c_d {c_d} (z {z:.3}), omega {omega}: G'_bonds {:.2} +- {:.2}, G_aff {aff:.2}, ratio {ratio:.3}",
        g.g_storage, g.g_storage_err
    );
    (ratio, g.g_storage_err / aff)
}

/// Far above every relaxation rate (omega eta/K_s = 60, omega 15x the bond vibration
/// sqrt(4 K_s/m) = 20) the particles follow the imposed shear, so the bonds carry their
/// affine modulus (closed form above): within 10% for a floppy (c_d 3, z < 4) and a
/// rigid-side (c_d 5, z > 4) network. At omega eta/K_s = 0.06 the floppy network keeps
/// well under half its affine modulus and less, relative to it, than the c_d 5 network.
#[test]
fn bonds_are_affine_at_high_frequency_and_floppy_below_k_s_over_eta() {
    let hi: Vec<(f64, f64)> = [3, 5].iter().map(|&c| bond_ratio(c, 300.0, 64)).collect();
    for (r, e) in &hi {
        assert!(
            (r - 1.0).abs() < 0.1 + 2.0 * e,
            "G'/G_aff = {r} +- {e} at omega 300"
        );
    }
    let lo: Vec<(f64, f64)> = [3, 5].iter().map(|&c| bond_ratio(c, 0.3, 4)).collect();
    assert!(lo[0].0 < 0.5, "c_d 3 at omega 0.3: G'/G_aff = {:?}", lo[0]);
    assert!(lo[1].0 > lo[0].0, "G'/G_aff at omega 0.3: {lo:?}");
}

/// Weighted least-squares slope of y on x with standard deviations s: (slope, its error).
fn weighted_slope(x: &[f64], y: &[f64], s: &[f64]) -> (f64, f64) {
    let w: Vec<f64> = s.iter().map(|s| 1.0 / (s * s)).collect();
    let sw: f64 = w.iter().sum();
    let mean = |v: &[f64]| v.iter().zip(&w).map(|(a, b)| a * b).sum::<f64>() / sw;
    let (mx, my) = (mean(x), mean(y));
    let sxx: f64 = x.iter().zip(&w).map(|(a, b)| b * (a - mx).powi(2)).sum();
    let sxy: f64 = (0..x.len()).map(|k| w[k] * (x[k] - mx) * (y[k] - my)).sum();
    (sxy / sxx, (1.0 / sxx).sqrt())
}

/// Every exponent of the committed table is the weighted fit of the committed per-c_d G'
/// rows (c_d 2..5), each z is at most c_d, the table lists every (setting, omega), and the
/// README quotes the base box's exponents.
#[test]
fn the_committed_table_is_what_its_csv_rows_give() {
    let root = env!("CARGO_MANIFEST_DIR");
    let rows = common::csv_rows(&format!("{root}/docs/cd-exponent.csv"));
    let md = std::fs::read_to_string(format!("{root}/docs/cd-exponent.md")).unwrap();
    let f = |r: &BTreeMap<String, String>, k: &str| r[k].parse::<f64>().unwrap();
    let mut groups: BTreeMap<(String, String), Vec<&BTreeMap<String, String>>> = BTreeMap::new();
    for r in &rows {
        assert!(f(r, "z") <= f(r, "c_d") + 1e-9, "z above c_d: {r:?}");
        if r["group"] != "medium" && (2.0..=5.0).contains(&f(r, "c_d")) {
            groups
                .entry((r["setting"].clone(), r["omega"].clone()))
                .or_default()
                .push(r);
        }
    }
    assert!(
        groups.len() >= 10,
        "only {} (setting, omega) groups",
        groups.len()
    );
    // Rows of the exponent table, by (setting, omega): its cells.
    let table = md.split("## Exponent against each factor").nth(1).unwrap();
    let table = table.split("\n## ").next().unwrap();
    let cells: BTreeMap<(String, String), Vec<String>> = table
        .lines()
        .filter(|l| l.starts_with("| ") && !l.starts_with("| group") && !l.contains("---"))
        .map(|l| {
            l.split('|')
                .map(|c| c.trim().to_string())
                .collect::<Vec<_>>()
        })
        .map(|c| ((c[2].clone(), c[8].clone()), c))
        .collect();
    assert_eq!(cells.len(), groups.len(), "table rows against csv groups");
    let readme = std::fs::read_to_string(format!("{root}/README.md")).unwrap();
    let readme = readme.split_whitespace().collect::<Vec<_>>().join(" ");
    for ((setting, omega), g) in &groups {
        let line = &cells[&(setting.clone(), omega.clone())];
        let cell = &line[10];
        if g.iter()
            .any(|r| f(r, "g_storage") <= 2.0 * f(r, "g_storage_err"))
        {
            assert!(cell.contains("not resolved"), "{line:?}");
            continue;
        }
        let x: Vec<f64> = g.iter().map(|r| f(r, "c_d").ln()).collect();
        let y: Vec<f64> = g.iter().map(|r| f(r, "g_storage").ln()).collect();
        let s: Vec<f64> = g
            .iter()
            .map(|r| f(r, "g_storage_err") / f(r, "g_storage"))
            .collect();
        let (b, se) = weighted_slope(&x, &y, &s);
        // The csv keeps 6 digits: allow one unit in the table's last digit.
        let (tb, tse) = cell.split_once(" ± ").unwrap();
        let (tb, tse): (f64, f64) = (tb.trim().parse().unwrap(), tse.trim().parse().unwrap());
        assert!(
            (tb - b).abs() <= 1.5e-3 && (tse - se).abs() <= 1.5e-3,
            "{setting} omega {omega}: table {cell}, csv gives {b:.3} ± {se:.3}"
        );
        // The README quotes the base box's frequency sweep.
        let quoted = format!("{b:.2} ± {se:.2}");
        assert!(
            setting != "base" || readme.contains(&quoted),
            "README does not quote b = {quoted} of the base box at omega {omega}"
        );
    }
}
