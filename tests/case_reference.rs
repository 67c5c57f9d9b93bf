//! The key schema derived from the case structs (`src/io/case.rs`, `#[derive(Keys)]`)
//! covers every key they accept with the defaults serde fills in, enforces every declared
//! range naming the key, and is what `docs/case-reference.md` shows.

use lhmm::io::case::*;
use lhmm::io::reference;
use lhmm::keys::{KeyType, Keys};
use std::collections::BTreeSet;
use toml::{Table, Value};

const REGENERATE: &str =
    "regenerate with: cargo run --release --bin lhmm-mpi -- --keys > docs/case-reference.md \
                          (i.e. `lhmm-mpi --keys > docs/case-reference.md`)";

/// A case with every optional key set and one flow segment.
fn full_case() -> Case {
    Case {
        scene: SceneKind::Shear,
        dim: 2,
        seed: 7,
        box_: BoxSpec {
            cells: vec![8, 8],
            spacing: 1.0,
            orientation: BoxOrientation::KraynikReinelt,
        },
        sdpd: SdpdSpec {
            kernel: KernelKind::WendlandC2,
            h: 3.0,
            mass: 1.0,
            eta: 2.0,
            zeta: 0.5,
            kbt: 1.0,
            c: 10.0,
            rho0: Some(1.0),
            p_background: 0.1,
        },
        time: TimeSpec {
            dt: Some(0.01),
            dt_factor: 0.5,
            allow_dt_above_limit: true,
            steps: Some(10),
            t_end: Some(1.0),
            t_average_from: 0.0,
        },
        flow: FlowSpec {
            shear_rate: Some(0.1),
            gradient: Some(vec![vec![0.0, 0.1], vec![0.0, 0.0]]),
            segments: vec![FlowSegment {
                duration: 1.0,
                gradient: vec![vec![0.0, 0.1], vec![0.0, 0.0]],
            }],
        },
        output: OutputSpec {
            thermo_every: 1,
            stress_every: 1,
            progress_seconds: 1.0,
            fields: FieldFormat::Both,
            micro_boxes: vec![0, 3],
            micro_box_every: Some(0.5),
        },
        run: RunSpec {
            replicas: 2,
            macro_ranks: Some(1),
        },
        micro: Some(MicroSpec {
            model: ModelKind::Network,
            oldroyd_b: Some(OldroydBSpec {
                eta_p: 1.0,
                lambda: 2.0,
            }),
            dumbbell: Some(DumbbellSpec {
                count: 100,
                eta_p: 1.0,
                lambda: 2.0,
                kbt: 1.0,
                spring: SpringKind::FeneP,
                b: 20.0,
                dt: Some(0.01),
            }),
            network: Some(NetworkSpec {
                phi_gel: 0.5,
                c_d: 4,
                k_s: 10.0,
                r0: 1.0,
                r_c: 1.5,
                capture: Some(1.2),
                target_bonds_per_gel: Some(3.0),
                equilibration_time: 1.0,
                formation_time: 10.0,
                load: Some("runs/form/network-r{r}.json".to_string()),
            }),
            maxwell: Some(MaxwellSpec {
                saos: Some("saos.csv".to_string()),
                g: vec![1.0, 2.0],
                lambda: vec![0.1, 1.0],
                eta_s: 0.5,
            }),
            regions: vec![RegionSpec {
                model: RegionModel::Maxwell,
                y_min: 0.0,
                y_max: 0.5,
                x_min: Some(0.0),
                x_max: Some(1.0),
            }],
        }),
        saos: Some(SaosSpec {
            gamma0: 0.1,
            omegas: Some(vec![0.1, 1.0]),
            omega_min: Some(0.1),
            omega_max: Some(10.0),
            n_omega: Some(5),
            cycles: 3,
            transient_cycles: 1,
            spans_per_cycle: 20,
            amplitudes: Some(vec![0.01, 0.1]),
        }),
        calibrate: Some(CalibrateSpec {
            measured: "measured.csv".to_string(),
            k_s: vec![25.0, 50.0],
            c_d: vec![2, 3],
            phi_gel: Some(vec![0.6, 0.7]),
            eta: Some(vec![2.0]),
            g_scale: Some(0.5),
            sweep_from: Some("cal/calibration-realizations.csv".into()),
            omega_scale: Some(0.1),
            tensile_case: Some("tensile.toml".to_string()),
        }),
        channel: Some(ChannelSpec {
            height: 2.0,
            ny: 12,
            wall_speed: 0.1,
            body_force: 0.5,
            times: vec![0.1, 1.0],
        }),
        macro_: Some(MacroSpec {
            kernel: Some(KernelKind::Lucy),
            eta: Some(100.0),
            zeta: Some(0.0),
            c: Some(20.0),
            rho0: Some(1.0),
            p_background: Some(0.0),
        }),
        coupling: Some(CouplingSpec {
            t_coupling: 0.01,
            alpha: Some(2.0),
            beta: Some(0.5),
            eta_p_micro: Some(1.5),
            eta_p_micro_for: Some("k_s = 1".into()),
            tau_m: Some(0.5),
            gamma_dot_max: Some(2.0),
            micro_gamma_dot_max: Some(4.0),
            realizations: 3,
            filter_time: 0.25,
            scheme: CouplingScheme::SemiImplicit,
            lambda_micro: Some(0.75),
            fail_particle: Some(4),
            fail_time: 0.5,
            adaptive: Some(AdaptiveSpec {
                strain: Some(0.5),
                rate: Some(2.0),
            }),
        }),
        tensile: Some(TensileSpec {
            width: 1.0,
            length: 4.0,
            nx: 12,
            h_factor: 3.0,
            pull_speed: 0.2,
            start: StartKind::Extension,
            friction_share: 0.2,
            eta_p: 0.5,
            wall_layers: 4,
            remedy: RemedyKind::ArtificialStress,
            epsilon: 0.3,
            exponent: 4,
            shift_coefficient: 1.0,
            final_strain: 1.5,
            sample_strain: 0.05,
            snapshot_strains: vec![0.5, 1.0],
            min_distance: 0.25,
            density_min: 0.6,
            density_max: 1.5,
            measured: Some("tensile-measured.csv".into()),
        }),
        checkpoint: CheckpointSpec {
            every: Some(0.5),
            every_wall: Some(600.0),
            keep: 3,
            at_end: false,
        },
        units: Some(UnitsSpec {
            length: Some(1e-4),
            time: Some(0.01),
            stress: Some(2.0e4),
        }),
    }
}

/// Dotted paths of the leaf keys of a table; entries of an array of tables are written
/// `a.b[].c`. Matrices and plain arrays are leaves.
fn flatten(table: &Table, prefix: &str, out: &mut BTreeSet<String>) {
    for (k, v) in table {
        let path = if prefix.is_empty() {
            k.clone()
        } else {
            format!("{prefix}.{k}")
        };
        match v {
            Value::Table(t) => flatten(t, &path, out),
            Value::Array(items) if !items.is_empty() && items.iter().all(Value::is_table) => {
                for item in items {
                    if let Value::Table(t) = item {
                        flatten(t, &format!("{path}[]"), out);
                    }
                }
            }
            _ => {
                out.insert(path);
            }
        }
    }
}

fn leaf_paths(case: &Case) -> BTreeSet<String> {
    let table = Table::try_from(case).expect("a case serialises to a TOML table");
    let mut out = BTreeSet::new();
    flatten(&table, "", &mut out);
    out
}

#[test]
fn committed_doc_is_the_current_rendering() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/docs/case-reference.md");
    let committed = std::fs::read_to_string(path)
        .unwrap_or_else(|e| panic!("cannot read {path}: {e}; {REGENERATE}"));
    let rendered = reference::markdown();
    assert!(
        committed == rendered,
        "docs/case-reference.md is out of date with the case structs; {REGENERATE}"
    );
}

#[test]
fn reference_lists_exactly_the_keys_the_struct_accepts() {
    let from_struct = leaf_paths(&full_case());
    let keys = &reference::schema().keys;
    let from_reference: BTreeSet<String> = keys.iter().map(|k| k.path.clone()).collect();
    let missing: Vec<_> = from_struct.difference(&from_reference).collect();
    let extra: Vec<_> = from_reference.difference(&from_struct).collect();
    assert!(
        missing.is_empty(),
        "keys accepted by Case but missing from the derived schema: {missing:?}"
    );
    assert!(
        extra.is_empty(),
        "keys in the derived schema that Case does not accept: {extra:?}"
    );
    // Every key's table is a listed section.
    for k in keys {
        let parent = reference::parent(&k.path);
        assert!(
            parent.is_empty() || reference::find_section(parent).is_some(),
            "key {} lives in table {parent}, which the schema does not list",
            k.path
        );
    }
}

#[test]
fn a_fully_populated_case_passes_the_schema_check_and_round_trips() {
    let case = full_case();
    let table = Table::try_from(&case).unwrap();
    lhmm::io::validate::check_table(&table).expect("schema check accepts every key of Case");
    let back: Case = table.try_into().unwrap();
    assert_eq!(back, case);
}

#[test]
fn reference_defaults_are_the_serde_defaults() {
    // Every optional table present with only its required keys, so each optional key
    // takes its serde default (the tables need not be consistent: no value check here).
    let minimal = "scene = \"equilibrium\"\n[box]\ncells = [8, 8, 8]\n[time]\nsteps = 1\n\
                   [micro]\nmodel = \"none\"\n\
                   [micro.oldroyd_b]\neta_p = 1.0\nlambda = 1.0\n\
                   [micro.dumbbell]\neta_p = 1.0\nlambda = 1.0\n\
                   [micro.network]\nphi_gel = 0.5\nc_d = 4\nk_s = 10.0\nr_c = 1.5\n\
                   [micro.maxwell]\n\
                   [saos]\n\
                   [calibrate]\nmeasured = \"m.csv\"\nk_s = [1.0, 2.0]\nc_d = [2]\n\
                   [channel]\ntimes = [1.0]\n\
                   [coupling]\nt_coupling = 0.1\n\
                   [coupling.adaptive]\n\
                   [tensile]\npull_speed = 0.1\n\
                   [units]\n";
    let case: Case = toml::from_str(minimal).unwrap();
    let table = Table::try_from(&case).unwrap();
    let lookup = |path: &str| -> Option<Value> {
        let mut v = Value::Table(table.clone());
        for part in path.split('.') {
            v = v.get(part)?.clone();
        }
        Some(v)
    };
    for k in &reference::schema().keys {
        if k.required || k.path.contains("[]") || k.path == "time.steps" {
            continue;
        }
        let actual = lookup(&k.path).map(|v| v.to_string());
        let expected = k.default.clone();
        assert_eq!(
            actual, expected,
            "default of `{}`: serde fills in {actual:?}, the schema says {expected:?}",
            k.path
        );
    }
}

#[test]
fn every_key_and_table_says_what_it_is() {
    let s = reference::schema();
    for k in &s.keys {
        assert!(k.doc.len() > 8, "key `{}` has no doc comment", k.path);
        assert!(
            !k.allowed.is_empty(),
            "key `{}` says nothing of its values",
            k.path
        );
    }
    for t in &s.sections {
        assert!(t.doc.len() > 8, "table [{}] has no doc comment", t.path);
    }
}

/// The user's path of a schema key in `full_case()` (entry 0 of an array of tables).
fn shown(path: &str) -> String {
    path.replace("[]", "[0]")
}

/// The TOML value at a dotted path (through entry 0 of arrays of tables), mutably.
fn value_at<'a>(table: &'a mut Table, path: &str) -> &'a mut Value {
    let mut parts = path.split('.');
    let first = parts.next().unwrap().trim_end_matches("[]");
    let mut v = table
        .get_mut(first)
        .unwrap_or_else(|| panic!("{path} not in full_case"));
    let mut array = path.split('.').next().unwrap().ends_with("[]");
    for part in parts {
        if array {
            v = &mut v.as_array_mut().unwrap()[0];
        }
        array = part.ends_with("[]");
        v = v.get_mut(part.trim_end_matches("[]")).unwrap();
    }
    if array {
        v = &mut v.as_array_mut().unwrap()[0];
    }
    v
}

/// Put `x` where the key's value is (entry 0 of an array value).
fn set_number(table: &mut Table, k: &lhmm::keys::KeyDoc, x: f64) -> String {
    let v = value_at(table, &k.path);
    let (slot, path) = match v {
        Value::Array(items) if k.ty == KeyType::Matrix => (
            items[0].as_array_mut().unwrap().get_mut(0).unwrap(),
            format!("{}[0][0]", shown(&k.path)),
        ),
        Value::Array(items) => (&mut items[0], format!("{}[0]", shown(&k.path))),
        other => (other, shown(&k.path)),
    };
    *slot = match k.ty {
        KeyType::UInt | KeyType::UIntArray => Value::Integer(x as i64),
        _ => Value::Float(x),
    };
    path
}

/// Every range declared on a field is checked, just beyond each bound, with an error that
/// names the key as the user wrote it; every float refuses infinity. Derived from the
/// schema, so a new key is covered the day it is declared.
#[test]
fn every_declared_range_is_enforced_naming_the_key() {
    let case = full_case();
    case.check("").expect("full_case is within every range");
    let base = Table::try_from(&case).unwrap();
    let mut tried = 0;
    for k in &reference::schema().keys {
        let float = matches!(k.ty, KeyType::Float | KeyType::FloatArray | KeyType::Matrix);
        let int = matches!(k.ty, KeyType::UInt | KeyType::UIntArray);
        let mut outside = Vec::new();
        if let Some((a, open)) = k.range.lo {
            let x = if open {
                a
            } else if int {
                a - 1.0
            } else {
                a - 1e-9 * a.abs().max(1.0)
            };
            if !(int && x < 0.0) {
                outside.push(x);
            }
        }
        if let Some((b, open)) = k.range.hi {
            outside.push(if open {
                b
            } else if int {
                b + 1.0
            } else {
                b + 1e-9 * b.abs().max(1.0)
            });
        }
        if float {
            outside.push(f64::INFINITY);
        }
        for x in outside {
            let mut table = base.clone();
            let path = set_number(&mut table, k, x);
            let bad: Case = table.try_into().unwrap();
            let err = bad
                .check("")
                .expect_err(&format!(
                    "{path} = {x} is outside `{}` but passes",
                    k.allowed
                ))
                .to_string();
            assert!(
                err.contains(&path) && err.contains("must be"),
                "{path} = {x}: the error does not name the key and its range: {err}"
            );
            tried += 1;
        }
    }
    assert!(tried > 120, "only {tried} out-of-range values tried");
}

#[test]
fn resolved_case_loads_back_to_the_same_case() {
    let dir = std::env::temp_dir().join(format!("lhmm-case-reference-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("shear.toml");
    std::fs::write(
        &path,
        "scene = \"shear\"\ndim = 2\n[box]\ncells = [8, 8]\n[time]\nsteps = 10\ndt = 0.01\n\
         [[flow.segments]]\nduration = 0.05\ngradient = [[0, 0.1], [0, 0]]\n",
    )
    .unwrap();
    let sets = vec![
        "sdpd.eta=2.5".to_string(),
        "sdpd.kernel=wendland_c2".to_string(),
    ];
    let (case, resolved) = lhmm::io::load_case(&path, &sets).unwrap();
    assert_eq!(case.sdpd.eta, 2.5);
    assert_eq!(case.sdpd.kernel, KernelKind::WendlandC2);
    assert!(resolved.contains("eta = 2.5"), "{resolved}");
    assert!(
        resolved.contains("dt_factor"),
        "defaults are filled in: {resolved}"
    );
    let again = lhmm::io::case_from_str(&resolved, "resolved").unwrap();
    assert_eq!(again, case);
    std::fs::remove_dir_all(&dir).ok();
}

/// Valid cases for the new scenes pass the schema and value checks (`--check` also needs
/// `scene::plan`, which is tested in `tests/bad_input.rs`).
#[test]
fn saos_form_and_shear_with_micro_validate() {
    let cases = [
        (
            "saos, explicit frequencies, no [time]",
            "scene = \"saos\"\ndim = 2\n[box]\ncells = [8, 8]\n\
             [micro]\nmodel = \"oldroyd_b\"\n[micro.oldroyd_b]\neta_p = 1.0\nlambda = 1.0\n\
             [saos]\nomegas = [0.1, 1.0]\namplitudes = [0.01, 0.1]\n",
        ),
        (
            "saos, log range, dumbbells, dt given",
            "scene = \"saos\"\ndim = 2\n[box]\ncells = [8, 8]\n[time]\ndt = 0.01\n\
             [micro]\nmodel = \"dumbbell\"\n[micro.dumbbell]\neta_p = 1.0\nlambda = 1.0\n\
             spring = \"fene_p\"\nb = 10\n\
             [saos]\nomega_min = 0.1\nomega_max = 10.0\nn_omega = 5\n",
        ),
        (
            "form",
            "scene = \"form\"\ndim = 2\n[box]\ncells = [8, 8]\n\
             [micro]\nmodel = \"network\"\n[micro.network]\nphi_gel = 0.5\nc_d = 4\n\
             k_s = 10.0\nr_c = 1.5\ncapture = 1.2\ntarget_bonds_per_gel = 3.0\n",
        ),
        (
            "shear with a loaded network",
            "scene = \"shear\"\ndim = 2\n[box]\ncells = [8, 8]\n[time]\nsteps = 10\n\
             [flow]\nshear_rate = 0.1\n\
             [micro]\nmodel = \"network\"\n[micro.network]\nphi_gel = 0.5\nc_d = 4\n\
             k_s = 10.0\nr_c = 1.5\nload = \"runs/form/network-r{r}.json\"\n",
        ),
    ];
    for (name, text) in cases {
        let case = lhmm::io::case_from_str(text, name)
            .unwrap_or_else(|e| panic!("{name}: valid case rejected: {e}"));
        let resolved = lhmm::io::resolved_toml(&case).unwrap();
        let again = lhmm::io::case_from_str(&resolved, name)
            .unwrap_or_else(|e| panic!("{name}: resolved case rejected: {e}\n{resolved}"));
        assert_eq!(again, case, "{name}");
    }
}
