//! `thermo` against Cantera 3.2.0 with NASA TM-4513 (`nasa_gas.yaml`) data
//! (`$DIESELSIM_DATA/cantera/`, see its README).
//!
//! Same polynomials, so species properties must agree to round-off and the reference files'
//! print precision (10 significant digits). Mixture properties must agree to 1e-8 relative,
//! which also checks the burned-fraction composition of physics.md §1.3 against Cantera's
//! mole-number construction of the λ products.

mod common;

use dieselsim::thermo::{CO, CO2, GasModel, H2O, N2, Nasa7, O2, R_U};
use std::collections::HashMap;
use std::path::Path;

/// One CSV table: header names and rows of raw fields (the files have no quoted commas).
struct Table {
    col: HashMap<String, usize>,
    rows: Vec<Vec<String>>,
}

impl Table {
    fn read(path: &Path) -> Self {
        let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("cannot read {}: {e}", path.display()));
        let mut lines = text.lines().filter(|l| !l.trim().is_empty());
        let header = lines.next().expect("empty CSV");
        let col = header.split(',').enumerate().map(|(i, h)| (h.trim().to_string(), i)).collect();
        let rows = lines.map(|l| l.split(',').map(|f| f.trim().to_string()).collect()).collect();
        Self { col, rows }
    }

    fn str<'a>(&self, row: &'a [String], name: &str) -> &'a str {
        let i = *self.col.get(name).unwrap_or_else(|| panic!("no column {name}"));
        &row[i]
    }

    fn f(&self, row: &[String], name: &str) -> f64 {
        let s = self.str(row, name);
        s.parse().unwrap_or_else(|e| panic!("column {name}: cannot parse {s:?}: {e}"))
    }
}

fn rel(ours: f64, reference: f64) -> f64 {
    (ours - reference).abs() / reference.abs()
}

/// Half a unit in the last place of `v` printed with `digits` significant digits: the
/// rounding error of the reference file's value.
fn print_half_ulp(v: f64, digits: i32) -> f64 {
    if v == 0.0 {
        return 0.0;
    }
    0.5 * 10f64.powi(v.abs().log10().floor() as i32 - (digits - 1))
}

/// Largest error seen for one quantity, as a multiple of its tolerance and as relative error.
#[derive(Default)]
struct Worst {
    rel: f64,
    ratio: f64,
    at: String,
}

impl Worst {
    /// Record |ours − reference| against the tolerance `tol` (absolute); `what` names the point.
    fn add(&mut self, ours: f64, reference: f64, tol: f64, what: impl Fn() -> String) {
        let err = (ours - reference).abs();
        assert!(
            err <= tol,
            "{}: ours {ours:.12e}, Cantera {reference:.12e}, rel {:.2e} (tol {:.2e})",
            what(),
            err / reference.abs(),
            tol / reference.abs()
        );
        // Relative error; absolute where the reference is 0 (O2 at λ = 1).
        let r = if reference == 0.0 { err } else { err / reference.abs() };
        self.rel = self.rel.max(r);
        if err / tol > self.ratio {
            self.ratio = err / tol;
            self.at = what();
        }
    }
}

fn report(name: &str, w: &Worst) {
    println!("  {name:<34} max rel err {:.2e}  ({:.0} % of tolerance, at {})", w.rel, 100.0 * w.ratio, w.at);
}

fn species(name: &str) -> Nasa7 {
    match name {
        "O2" => O2,
        "N2" => N2,
        "CO2" => CO2,
        "H2O" => H2O,
        "CO" => CO,
        other => panic!("unexpected species {other}"),
    }
}

/// The 14 numbers of `"data"` (low set, then high set) of species `name` in the
/// `"nasa_gas.yaml"` section of `nasa7_coefficients.json`, parsed from their digits.
fn raw_data_numbers(text: &str, name: &str) -> Vec<f64> {
    let section = &text[text.find("\"nasa_gas.yaml\"").expect("nasa_gas.yaml section")..];
    let entry = &section[section.find(&format!("\"{name}\": {{")).unwrap_or_else(|| panic!("no {name}"))..];
    let data = &entry[entry.find("\"data\":").expect("data") + 7..];
    let mut depth = 0;
    let mut end = data.len();
    for (i, ch) in data.char_indices() {
        match ch {
            '[' => depth += 1,
            ']' => {
                depth -= 1;
                if depth == 0 {
                    end = i;
                    break;
                }
            }
            _ => {}
        }
    }
    data[..end]
        .split(|ch: char| ch == '[' || ch == ']' || ch == ',' || ch.is_whitespace())
        .filter(|tok| !tok.is_empty())
        .map(|tok| tok.parse().unwrap_or_else(|e| panic!("{name}: {tok:?}: {e}")))
        .collect()
}

#[test]
fn embedded_coefficients_are_the_nasa_gas_yaml_ones() {
    let Some(path) = common::data_file("cantera/nasa7_coefficients.json") else {
        return;
    };
    let text = std::fs::read_to_string(&path).expect("read nasa7_coefficients.json");
    let json: serde_json::Value = serde_json::from_str(&text).expect("parse JSON");
    let set = &json["nasa_gas.yaml"];
    for sp in [O2, N2, CO2, H2O, CO] {
        let d = &set[sp.name];
        let num = |v: &serde_json::Value| v.as_f64().expect("number");
        let ranges: Vec<f64> = d["temperature_ranges"].as_array().expect("ranges").iter().map(num).collect();
        assert_eq!(ranges.len(), 3, "{}", sp.name);
        assert_eq!(ranges[1].to_bits(), sp.t_mid.to_bits(), "{} t_mid", sp.name);
        // serde_json's default float parser (without its `float_roundtrip` feature) may be
        // 1 ulp off (it is for N2 high a5), so the exact check parses the raw digits with
        // Rust's correctly rounded `str::parse`; serde_json's values confirm the scan found
        // the right numbers.
        let raw = raw_data_numbers(&text, sp.name);
        assert_eq!(raw.len(), 14, "{}", sp.name);
        for (k, ours) in [(0, sp.low), (1, sp.high)] {
            let parsed: Vec<f64> = d["data"][k].as_array().expect("data").iter().map(num).collect();
            assert_eq!(parsed.len(), 7);
            for j in 0..7 {
                let exact = raw[7 * k + j];
                assert_eq!(
                    exact.to_bits(),
                    ours[j].to_bits(),
                    "{} set {k} a{}: JSON {exact:e} vs embedded {:e}",
                    sp.name,
                    j + 1,
                    ours[j]
                );
                assert!(rel(parsed[j], exact) < 1e-15);
            }
        }
        // Cantera sums atomic weights (CO: 12.011 + 15.999 = 28.009999999999998 in f64);
        // the embedded 28.01 is the same number to 1 ulp.
        let m = num(&d["molar_mass_kg_per_kmol"]);
        assert!(rel(sp.molar_mass, m) < 1e-15, "{} M {m}", sp.name);
    }
}

#[test]
fn species_properties_match_cantera() {
    let Some(path) = common::data_file("cantera/cantera_props_nasa_gas.csv") else {
        return;
    };
    let tab = Table::read(&path);
    // 1e-9 relative: the file prints 10 significant digits (≤ 5e-10 rounding); our
    // arithmetic differs from Cantera's by round-off only (~1e-14 after cancellation in h).
    const TOL: f64 = 1e-9;
    let names = [
        ("cp_J_per_kmol_K", "cp molar"),
        ("h_J_per_kmol", "h molar"),
        ("u_J_per_kmol", "u molar"),
        ("s0_J_per_kmol_K", "s° molar"),
        ("cp_J_per_kg_K", "cp mass"),
        ("h_J_per_kg", "h mass"),
        ("u_J_per_kg", "u mass"),
        ("s0_J_per_kg_K", "s° mass"),
    ];
    let mut worst: Vec<Worst> = names.iter().map(|_| Worst::default()).collect();
    let mut n = 0;
    for row in &tab.rows {
        assert_eq!(tab.str(row, "mechanism"), "nasa_gas.yaml");
        let sp = species(tab.str(row, "species"));
        let t = tab.f(row, "T_K");
        assert!(rel(sp.molar_mass, tab.f(row, "M_kg_per_kmol")) < 1e-10);
        let ours = [
            sp.cp_molar(t),
            sp.h_molar(t),
            sp.h_molar(t) - R_U * t,
            sp.s_molar(t),
            sp.cp_mass(t),
            sp.h_mass(t),
            sp.u_mass(t),
            sp.s_molar(t) / sp.molar_mass,
        ];
        for (k, (col, _)) in names.iter().enumerate() {
            let reference = tab.f(row, col);
            worst[k].add(ours[k], reference, TOL * reference.abs(), || format!("{} {t} K {col}", sp.name));
        }
        n += 1;
    }
    assert_eq!(n, 140, "expected 5 species × 28 temperatures");
    println!("species vs Cantera nasa_gas.yaml ({n} rows, tolerance {TOL:e} relative):");
    for (k, (_, label)) in names.iter().enumerate() {
        report(label, &worst[k]);
    }
}

#[test]
fn mixture_properties_match_cantera() {
    let Some(path) = common::data_file("cantera/cantera_mixtures_nasa_gas.csv") else {
        return;
    };
    let tab = Table::read(&path);
    // The reference mixtures use O2:N2 = 1:3.76 air, which is GasModel::diesel().
    let gas = GasModel::diesel();
    const TOL: f64 = 1e-8;

    // Rows grouped per mixture, in file order (300 K first).
    let mut mixtures: Vec<(String, Vec<&Vec<String>>)> = Vec::new();
    for row in &tab.rows {
        let name = tab.str(row, "mixture").to_string();
        match mixtures.iter_mut().find(|(n, _)| *n == name) {
            Some((_, rows)) => rows.push(row),
            None => mixtures.push((name, vec![row])),
        }
    }
    assert_eq!(mixtures.len(), 5, "air + 4 lambdas");

    let labels = [
        "mole fractions (X column)",
        "M (8 digits printed)",
        "R",
        "cp",
        "cv",
        "gamma (8 digits printed)",
        "gamma vs cp/cv of the file",
        "h(T) - h(300 K)",
        "u(T) - u(300 K)",
        "absolute h = h_s + sum Y_i h_i(298.15)",
        "absolute u",
    ];
    let mut worst: Vec<Worst> = labels.iter().map(|_| Worst::default()).collect();
    for (name, rows) in &mixtures {
        // Products at λ: fuel/air ratio F = F_st/λ, so x = F/(1 + F).
        let x = if name == "air" {
            0.0
        } else {
            let lambda: f64 = name
                .strip_prefix("burned_C12H26_lambda")
                .unwrap_or_else(|| panic!("unexpected mixture {name}"))
                .parse()
                .expect("lambda");
            gas.x_from_lambda(lambda)
        };
        // Mole numbers given in the file, e.g. "CO2:12 H2O:13 O2:9.25 N2:104.34".
        let moles: HashMap<&str, f64> = tab
            .str(rows[0], "X")
            .split_whitespace()
            .map(|kv| {
                let (k, v) = kv.split_once(':').expect("species:moles");
                (k, v.parse::<f64>().expect("moles"))
            })
            .collect();
        let total: f64 = moles.values().sum();
        let y = gas.mass_fractions(x);
        let sp = gas.species();
        let r_mix = gas.r_gas(x);
        for (i, s) in sp.iter().enumerate() {
            let x_ref = moles.get(s.name).copied().unwrap_or(0.0) / total;
            let x_ours = y[i] * s.r_specific() / r_mix;
            worst[0].add(x_ours, x_ref, 1e-12 * x_ref + 1e-15, || format!("{name} X_{}", s.name));
        }
        let x_o2 = moles.get("O2").copied().unwrap_or(0.0) / total;
        assert!((gas.o2_mole_fraction(x) - x_o2).abs() < 1e-14, "{name}");

        let h_formation: f64 = (0..4).map(|i| y[i] * sp[i].h_mass(298.15)).sum();
        let t0 = tab.f(rows[0], "T_K");
        assert_eq!(t0, 300.0);
        let (h0_ref, u0_ref) = (tab.f(rows[0], "h_J_per_kg"), tab.f(rows[0], "u_J_per_kg"));
        let (h0, u0) = (gas.h_sensible(t0, x), gas.u_sensible(t0, x));
        for row in rows {
            let t = tab.f(row, "T_K");
            let at = || format!("{name} {t} K");
            let m_ref = tab.f(row, "M_kg_per_kmol");
            worst[1].add(gas.molar_mass(x), m_ref, TOL * m_ref + print_half_ulp(m_ref, 8), at);
            let r_ref = tab.f(row, "R_J_per_kg_K");
            worst[2].add(gas.r_gas(x), r_ref, TOL * r_ref, at);
            let cp_ref = tab.f(row, "cp_J_per_kg_K");
            worst[3].add(gas.cp(t, x), cp_ref, TOL * cp_ref, at);
            let cv_ref = tab.f(row, "cv_J_per_kg_K");
            worst[4].add(gas.cv(t, x), cv_ref, TOL * cv_ref, at);
            let g_ref = tab.f(row, "gamma");
            let g = gas.gamma(t, x);
            worst[5].add(g, g_ref, TOL * g_ref + print_half_ulp(g_ref, 8), at);
            worst[6].add(g, cp_ref / cv_ref, TOL * g, at);

            // Cantera's h, u are absolute; ours sensible: compare changes from 300 K, with
            // the file's rounding of both ends added to the tolerance.
            let (h_ref, u_ref) = (tab.f(row, "h_J_per_kg"), tab.f(row, "u_J_per_kg"));
            let (h, u) = (gas.h_sensible(t, x), gas.u_sensible(t, x));
            if t > t0 {
                let dh_ref = h_ref - h0_ref;
                let tol = TOL * dh_ref.abs() + print_half_ulp(h_ref, 10) + print_half_ulp(h0_ref, 10);
                worst[7].add(h - h0, dh_ref, tol, at);
                let du_ref = u_ref - u0_ref;
                let tol = TOL * du_ref.abs() + print_half_ulp(u_ref, 10) + print_half_ulp(u0_ref, 10);
                worst[8].add(u - u0, du_ref, tol, at);
            }
            // Datum check: adding back the formation enthalpies gives Cantera's absolute values.
            worst[9].add(h + h_formation, h_ref, TOL * h_ref.abs(), at);
            worst[10].add(u + h_formation, u_ref, TOL * u_ref.abs(), at);
        }
    }
    println!(
        "mixtures vs Cantera (air 1:3.76 and C12H26 products at lambda 1, 1.5, 2, 3; \
         tolerance {TOL:e} relative plus the file's print rounding):"
    );
    for (k, label) in labels.iter().enumerate() {
        report(label, &worst[k]);
    }
}
