//! Tests of the map files, the compressor and the turbine.

use super::compressor::{HEAD_GRID, On};
use super::pchip::locate;
use super::synthetic_maps as generator;
use super::*;
use crate::scalar::Dual64;

pub(super) const COMP_JSON: &str = include_str!("../../models/maps/kkk_m4b_compressor.json");
pub(super) const TURB_JSON: &str = include_str!("../../models/maps/kkk_m4b_turbine.json");

// ----------------------------------------------------------------------------------
// helpers
// ----------------------------------------------------------------------------------

fn comp() -> Compressor {
    Compressor::from_json_str(COMP_JSON, MapScale::default()).expect("compressor map")
}

fn turb() -> Turbine {
    Turbine::from_json_str(TURB_JSON, MapScale::default()).expect("turbine map")
}

pub(super) fn comp_map() -> CompressorMap {
    CompressorMap::from_json_str(COMP_JSON).expect("compressor map")
}

pub(super) fn turb_map() -> TurbineMap {
    TurbineMap::from_json_str(TURB_JSON).expect("turbine map")
}

const CP_EXH: f64 = 1150.0;
const GAMMA_EXH: f64 = 1.333;

fn rpm(x: f64) -> f64 {
    x * RPM_TO_RAD_S
}

fn issues_of(r: Result<(), MapError>) -> Vec<String> {
    match r {
        Err(e) => {
            println!("{e}");
            e.issues().to_vec()
        }
        Ok(()) => Vec::new(),
    }
}

fn any_contains(v: &[String], parts: &[&str]) -> bool {
    v.iter().any(|s| parts.iter().all(|p| s.contains(p)))
}

#[test]
fn map_files_load_and_validate() {
    let cm = comp_map();
    assert_eq!(cm.speed_lines.len(), 9);
    assert!(cm.source.contains("SYNTHETIC"));
    let tm = turb_map();
    assert_eq!(tm.n_entries, 2);
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("models/maps");
    assert!(Compressor::from_file(dir.join("kkk_m4b_compressor.json"), MapScale::default()).is_ok());
    assert!(Turbine::from_file(dir.join("kkk_m4b_turbine.json"), MapScale::default()).is_ok());
    let missing = CompressorMap::from_file(dir.join("does_not_exist.json"));
    assert!(matches!(missing, Err(MapError::Io { .. })));
    // generator sanity: surge law anchors, efficiency cubic peak
    let (a, b) = generator::surge_law();
    assert!((a * 0.15f64.powf(b) - (1.3f64.powf(K_MAP) - 1.0)).abs() < 1e-12);
    let (b1, c2, d) = generator::turbine_eta_coeffs();
    let e = |x: f64| b1 * x + c2 * x * x + d * x * x * x;
    assert!((e(0.67) - 0.715).abs() < 1e-12 && e(1.2).abs() < 1e-12);
    for k in 1..120 {
        let x = k as f64 * 0.01;
        assert!(e(x) > 0.0 && e(x) <= 0.715 + 1e-12, "cubic at {x}: {}", e(x));
    }
}

// ----------------------------------------------------------------------------------
// validation
// ----------------------------------------------------------------------------------

#[test]
fn non_monotone_compressor_line_is_rejected_naming_the_field() {
    let mut m = comp_map();
    let prev = m.speed_lines[3].points[1].pr;
    m.speed_lines[3].points[2].pr = prev + 0.01;
    let v = issues_of(m.validate());
    assert!(
        any_contains(&v, &["speed_lines[3].points[2].pr", "is not below the previous point's", "PR must decrease"]),
        "{v:?}"
    );
    let mut m = comp_map();
    m.speed_lines[1].points[4].mdot_corr_kg_s = m.speed_lines[1].points[3].mdot_corr_kg_s;
    let v = issues_of(m.validate());
    assert!(any_contains(&v, &["speed_lines[1].points[4].mdot_corr_kg_s", "not above"]), "{v:?}");
}

#[test]
fn nan_and_negative_values_are_rejected_naming_the_field() {
    let mut m = comp_map();
    m.speed_lines[0].points[1].eta = f64::NAN;
    m.speed_lines[2].points[0].mdot_corr_kg_s = -0.1;
    m.t_ref_k = f64::INFINITY;
    let v = issues_of(m.validate());
    assert!(any_contains(&v, &["speed_lines[0].points[1].eta", "not a finite number"]), "{v:?}");
    assert!(any_contains(&v, &["speed_lines[2].points[0].mdot_corr_kg_s", "must be > 0"]), "{v:?}");
    assert!(any_contains(&v, &["t_ref_K"]), "{v:?}");
    let mut t = turb_map();
    t.speed_lines[1].points[3].mdot_red_kg_sqrtk_per_s_bar = f64::NAN;
    t.efficiency[4].eta = 1.5;
    let v = issues_of(t.validate());
    assert!(any_contains(&v, &["speed_lines[1].points[3].mdot_red_kg_sqrtK_per_s_bar", "finite"]), "{v:?}");
    assert!(any_contains(&v, &["efficiency[4].eta", "<= 1"]), "{v:?}");
}

#[test]
fn unsorted_speeds_are_rejected_and_all_issues_are_reported() {
    let mut m = comp_map();
    m.speed_lines.swap(2, 3);
    m.speed_lines[5].points.truncate(2);
    m.schema_version = 2;
    let v = issues_of(m.validate());
    assert!(any_contains(&v, &["speed_lines[3].n_corr_rpm", "not above the previous line's", "sorted"]), "{v:?}");
    assert!(any_contains(&v, &["speed_lines[5].points", "at least 3"]), "{v:?}");
    assert!(any_contains(&v, &["schema_version"]), "{v:?}");
    assert!(v.len() >= 3);
    let mut t = turb_map();
    t.speed_lines.swap(0, 1);
    t.speed_lines[2].points[4].er = 1.01;
    t.efficiency[0].eta = 0.1;
    let v = issues_of(t.validate());
    assert!(any_contains(&v, &["speed_lines[1].n_red_rpm_per_sqrtK", "sorted"]), "{v:?}");
    assert!(any_contains(&v, &["speed_lines[2].points[4].er", "not above"]), "{v:?}");
    assert!(any_contains(&v, &["efficiency[0]", "(0, 0)"]), "{v:?}");
}

#[test]
fn json_errors_name_the_path_and_unknown_fields_are_rejected() {
    let bad = COMP_JSON.replacen("\"pr\": ", "\"pr\": \"x\", \"dummy\": ", 1);
    match CompressorMap::from_json_str(&bad) {
        Err(MapError::Parse { path, message, .. }) => {
            assert_eq!(path, "speed_lines[0].points[0].pr", "{message}");
        }
        other => panic!("expected parse error, got {other:?}"),
    }
    let unknown = COMP_JSON.replacen("\"p_ref_bar\"", "\"p_ref_kPa\": 100, \"p_ref_bar\"", 1);
    match CompressorMap::from_json_str(&unknown) {
        Err(e @ MapError::Parse { .. }) => assert!(e.to_string().contains("p_ref_kPa"), "{e}"),
        other => panic!("expected parse error, got {other:?}"),
    }
    let unknown = TURB_JSON.replacen("\"er\": 1.0,", "\"er\": 1.0, \"T\": 3,", 1);
    assert!(matches!(TurbineMap::from_json_str(&unknown), Err(MapError::Parse { .. })));
    let r = Compressor::new(comp_map(), MapScale { flow: 0.0, eta: f64::NAN, pr: 1.0 });
    let v = match r {
        Err(e) => e.issues().to_vec(),
        Ok(_) => Vec::new(),
    };
    assert!(any_contains(&v, &["scale.flow"]) && any_contains(&v, &["scale.eta"]), "{v:?}");
}

// ----------------------------------------------------------------------------------
// compressor evaluation
// ----------------------------------------------------------------------------------

#[test]
fn head_grid_reproduces_line_heads_and_the_inversion_converges_from_its_start() {
    // The start of the inversion reads the tabulated grid: it must be the line head there,
    // bit for bit, at every speed (below, inside and above the map's speed range).
    let cmp = comp();
    for nu in [0.1, cmp.nu[0], 0.33, 0.5, 0.77, 1.0, 1.1] {
        let i = locate(&cmp.nu, nu);
        for m in [0, 1, 17, 32, 63, HEAD_GRID] {
            let b = m as f64 / HEAD_GRID as f64;
            assert_eq!(cmp.line_head_on_grid(nu, i, m), cmp.line_head(nu, On::Beta(b)), "nu {nu} m {m}");
        }
        // Inside the line: the root found reproduces the target head to round-off after
        // the closing Newton step, and the iteration's last residual is already small.
        let (hs, hc) = (cmp.line_head(nu, On::Surge), cmp.line_head(nu, On::Choke));
        for q in [0.03, 0.3, 0.5, 0.8, 0.97] {
            let target = hs + q * (hc - hs);
            let (b, g, dg) = cmp.invert_beta(nu, target, hs, hc);
            let beta = b - g / dg;
            let h = cmp.line_head(nu, On::Beta(beta));
            assert!((h - target).abs() < 1e-13 * (1.0 + target.abs()), "nu {nu} q {q}: {h} vs {target}");
            assert!(g.abs() < 1e-6 * (hs - hc).abs(), "nu {nu} q {q}: last residual {g}");
        }
    }
}

#[test]
fn line_ends_and_shared_lookups_are_exact() {
    // On::Surge / On::Choke read the end nodes; they must equal the PCHIPs at β = 0, 1
    // bit for bit, and the shared-basis evaluation must equal the separate ones.
    let cmp = comp();
    for nu in [0.1, cmp.nu[0], 0.5, 0.77, 1.0, 1.1] {
        for (end, b) in [(On::Surge, 0.0), (On::Choke, 1.0)] {
            assert_eq!(cmp.line_point(nu, end), cmp.line_point(nu, On::Beta(b)), "nu {nu} beta {b}");
            assert_eq!(cmp.line_head(nu, end), cmp.line_head(nu, On::Beta(b)), "nu {nu} beta {b}");
        }
        for b in [0.0, 0.13, 0.5, 0.91, 1.0] {
            for l in &cmp.lines {
                let all = l.eval_all(On::Beta(b));
                assert_eq!(all, [l.q_flow.eval(b), l.q_head.eval(b), l.eta.eval(b)]);
            }
        }
    }
}

#[test]
fn compressor_reproduces_tabulated_points() {
    let c = comp();
    let cnt = ExtrapCounter::new();
    let mut worst: f64 = 0.0;
    for line in &c.map().speed_lines {
        for p in &line.points {
            let r = c.compressor_point(line.n_corr_rpm, p.pr, &cnt);
            let em = (r.mdot_corr - p.mdot_corr_kg_s).abs() / p.mdot_corr_kg_s;
            let ee = (r.eta - p.eta).abs();
            worst = worst.max(em).max(ee);
            assert!(em < 1e-10 && ee < 1e-10, "N {} {p:?}: got {r:?}", line.n_corr_rpm);
        }
    }
    assert_eq!(cnt.total(), 0, "{cnt}");
    println!("max deviation at tabulated points: {worst:e}");
}

#[test]
fn compressor_design_point() {
    let c = comp();
    let cnt = ExtrapCounter::new();
    let r = c.compressor_point(44_000.0, 1.75, &cnt);
    let ((ms, ps), (mc, pc)) = c.line_ends(44_000.0);
    println!(
        "compressor 44 krpm, PR 1.75: mdot_corr = {:.4} kg/s, eta = {:.4}; line surge ({ms:.4}, {ps:.4}) choke ({mc:.4}, {pc:.4})",
        r.mdot_corr, r.eta
    );
    assert!((0.33..=0.40).contains(&r.mdot_corr), "{r:?}");
    assert!((0.74..=0.78).contains(&r.eta), "{r:?}");
    let r = c.compressor_point(42_000.0, 1.7, &cnt);
    println!("compressor 42 krpm, PR 1.70: mdot_corr = {:.4} kg/s, eta = {:.4}", r.mdot_corr, r.eta);
    assert!((0.33..=0.40).contains(&r.mdot_corr), "{r:?}");
    assert_eq!(cnt.total(), 0);
    // peak efficiency of the map ~0.78
    let peak = c.map().speed_lines.iter().flat_map(|l| l.points.iter().map(|p| p.eta)).fold(0.0, f64::max);
    assert!((0.77..=0.785).contains(&peak), "{peak}");
    // surge line passes roughly through (0.15, 1.3) and (0.30, 2.1)
    let m = c.map();
    let surge: Vec<(f64, f64)> = m.speed_lines.iter().map(|l| (l.points[0].mdot_corr_kg_s, l.points[0].pr)).collect();
    for (mt, pt) in [(0.15, 1.3), (0.30, 2.1)] {
        let k = surge.partition_point(|(mm, _)| *mm < mt).clamp(1, surge.len() - 1);
        let (m0, p0) = surge[k - 1];
        let (m1, p1) = surge[k];
        let p = p0 + (p1 - p0) * (mt - m0) / (m1 - m0);
        assert!((p - pt).abs() < 0.03, "surge PR at {mt}: {p}");
    }
}

#[test]
fn compressor_similarity_below_lowest_line_and_openwam_above_highest() {
    let c = comp();
    let cnt = ExtrapCounter::new();
    let l0 = &c.map().speed_lines[0];
    let r = 0.5;
    for p in &l0.points {
        let h = p.pr.powf(K_MAP) - 1.0;
        let pr = (1.0 + h * r * r).powf(1.0 / K_MAP);
        let q = c.compressor_point(l0.n_corr_rpm * r, pr, &cnt);
        assert!((q.mdot_corr - p.mdot_corr_kg_s * r).abs() < 1e-10, "{q:?} {p:?}");
        // η blended towards the zero-speed mean with w = smoothstep(0.5) = 0.5
        assert!((q.eta - (0.5 * p.eta + 0.5 * c.eta_zero_speed)).abs() < 1e-10);
    }
    let top = c.map().speed_lines.last().expect("lines").clone();
    let s: f64 = 1.1;
    for p in &top.points {
        let pr = 1.0 + (p.pr - 1.0) * s.powf(1.2);
        let q = c.compressor_point(top.n_corr_rpm * s, pr, &cnt);
        assert!((q.mdot_corr - p.mdot_corr_kg_s * s.powf(1.2)).abs() < 1e-10, "{q:?}");
        assert!((q.eta - p.eta * (-0.1f64).exp()).abs() < 1e-10);
    }
    assert_eq!(cnt.below_min_speed.get(), l0.points.len() as u64);
    assert_eq!(cnt.above_max_speed.get(), top.points.len() as u64);
    assert_eq!(cnt.left_of_surge.get() + cnt.right_of_choke.get(), 0);
    // N = 0: passage only, PR = 1 gives zero flow; flow >= 0 for PR <= 1
    let z = c.compressor_point(0.0, 1.0, &cnt);
    assert_eq!(z.mdot_corr, 0.0);
    let z = c.compressor_point(-5000.0, 0.9, &cnt);
    assert!((z.mdot_corr - K_PASSAGE * 0.1).abs() < 1e-12, "{z:?}");
    let z = c.compressor_point(0.0, 1.1, &cnt);
    assert!((z.mdot_corr + K_PASSAGE * 0.1).abs() < 1e-12, "{z:?}");
    for k in 0..=100 {
        let n = 15_000.0 * k as f64 / 100.0;
        let ((ms, ps), (mc, pc)) = c.line_ends(n);
        assert!(ms >= 0.0 && mc >= ms && ps >= pc && pc >= 1.0);
        let q = c.compressor_point(n, 0.5 * (ps + pc), &cnt);
        assert!(q.mdot_corr >= 0.0);
    }
}

#[test]
fn compressor_surge_and_choke_extrapolation() {
    let c = comp();
    let cnt = ExtrapCounter::new();
    let n = 44_000.0;
    let ((ms, ps), (mc, pc)) = c.line_ends(n);
    // left of surge: monotone decrease to zero at a shut-off PR slightly above surge
    let dp_so = SURGE_SHUTOFF_FRAC * (ps - 1.0) + DPR_MIN;
    let at = |pr: f64| c.compressor_point(n, pr, &cnt).mdot_corr;
    assert!((at(ps) - ms).abs() < 1e-9);
    assert!(at(ps + 0.5 * dp_so) > 0.0 && at(ps + 0.5 * dp_so) < ms);
    assert!(at(ps + dp_so) <= 0.0);
    assert!(at(ps + 0.3) < -0.5, "back-flow {}", at(ps + 0.3));
    // right of choke: flow rises beyond choke flow as PR falls
    assert!((at(pc) - mc).abs() < 1e-9);
    assert!(at(pc - 0.05) > mc && at(pc - 0.1) > at(pc - 0.05));
    assert!(at(0.8).is_finite() && at(-1.0).is_finite() && at(1e6).is_finite());
    assert!(cnt.left_of_surge.get() >= 4 && cnt.right_of_choke.get() >= 4);
    let (mut lo, mut hi) = (ps, ps + dp_so);
    for _ in 0..100 {
        let mid = 0.5 * (lo + hi);
        if at(mid) > 0.0 {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    println!(
        "44 krpm: surge ({ms:.4} kg/s, PR {ps:.4}), shut-off PR {lo:.4}, choke ({mc:.4}, {pc:.4}), mdot(PR=1) = {:.4}",
        at(1.0)
    );
}

#[test]
fn compressor_is_continuous_on_fine_grids() {
    let c = comp();
    let cnt = ExtrapCounter::new();
    // along PR at fixed speeds (including below/above the map and at line speeds)
    let speeds = [
        0.0, 2_000.0, 7_500.0, 14_999.0, 15_000.0, 17_500.0, 20_000.0, 27_300.0, 35_000.0, 43_700.0, 50_000.0,
        54_999.0, 55_000.0, 55_001.0, 62_000.0, 75_000.0,
    ];
    let (mut max_dm, mut max_de): (f64, f64) = (0.0, 0.0);
    for &n in &speeds {
        let mut prev = c.compressor_point(n, 0.8, &cnt);
        let steps = 28_000;
        for k in 1..=steps {
            let pr = 0.8 + 2.8 * k as f64 / steps as f64;
            let q = c.compressor_point(n, pr, &cnt);
            max_dm = max_dm.max((q.mdot_corr - prev.mdot_corr).abs());
            max_de = max_de.max((q.eta - prev.eta).abs());
            prev = q;
        }
    }
    println!("PR sweep (step 1e-4): max |dmdot| = {max_dm:.3e} kg/s, max |deta| = {max_de:.3e}");
    assert!(max_dm < 3e-3 && max_de < 5e-3);
    // very low speed: the similarity-scaled line is short (ΔPR ∝ N²) and steep
    // (dṁ/dPR ∝ 1/N) but continuous: finer steps give proportionally smaller changes
    for n in [100.0, 500.0] {
        let mut prev = c.compressor_point(n, 0.9999, &cnt);
        let (mut dm, mut de): (f64, f64) = (0.0, 0.0);
        for k in 1..=40_000 {
            let q = c.compressor_point(n, 0.9999 + 4e-4 * k as f64 / 40_000.0, &cnt);
            dm = dm.max((q.mdot_corr - prev.mdot_corr).abs());
            de = de.max((q.eta - prev.eta).abs());
            prev = q;
        }
        println!("N {n} rpm, PR step 1e-8: max |dmdot| = {dm:.3e}, max |deta| = {de:.3e}");
        assert!(dm < 1e-5 && de < 1e-5);
    }
    // along N at fixed PR
    let (mut max_dm, mut max_de): (f64, f64) = (0.0, 0.0);
    for &pr in &[0.9, 1.0, 1.02, 1.05, 1.1, 1.3, 1.5, 1.75, 2.0, 2.3, 2.8, 3.2] {
        let mut prev = c.compressor_point(0.0, pr, &cnt);
        for k in 1..=70_000 {
            let q = c.compressor_point(k as f64, pr, &cnt);
            max_dm = max_dm.max((q.mdot_corr - prev.mdot_corr).abs());
            max_de = max_de.max((q.eta - prev.eta).abs());
            prev = q;
        }
    }
    println!("N sweep (step 1 rpm): max |dmdot| = {max_dm:.3e} kg/s, max |deta| = {max_de:.3e}");
    assert!(max_dm < 3e-3 && max_de < 5e-3);
    // no jump at the boundaries themselves
    let eps = 1e-9;
    for line in &c.map().speed_lines {
        let n = line.n_corr_rpm;
        for pr in [1.05, 1.3, 1.6, 2.0, 2.5] {
            let a = c.compressor_point(n - eps * n, pr, &cnt);
            let b = c.compressor_point(n + eps * n, pr, &cnt);
            assert!((a.mdot_corr - b.mdot_corr).abs() < 1e-6 && (a.eta - b.eta).abs() < 1e-6);
        }
    }
    for n in [5_000.0, 15_000.0, 31_000.0, 44_000.0, 55_000.0, 60_000.0] {
        let ((_, ps), (_, pc)) = c.line_ends(n);
        for pr in [ps, pc] {
            let a = c.compressor_point(n, pr * (1.0 - eps), &cnt);
            let b = c.compressor_point(n, pr * (1.0 + eps), &cnt);
            assert!(
                (a.mdot_corr - b.mdot_corr).abs() < 1e-6 && (a.eta - b.eta).abs() < 1e-6,
                "N {n} PR {pr}: {a:?} {b:?}"
            );
        }
    }
}

fn check_deriv(name: &str, ad: f64, fd: f64, abs_floor: f64) {
    let err = (ad - fd).abs();
    assert!(err <= 1e-6 * ad.abs().max(fd.abs()) + abs_floor, "{name}: dual {ad:e} vs finite difference {fd:e}");
}

#[test]
fn compressor_dual_derivatives_match_finite_differences() {
    let c = comp();
    let cnt = ExtrapCounter::new();
    let mut n_checked = 0;
    for n in [9_000.0, 17_300.0, 27_300.0, 43_700.0, 52_100.0, 61_000.0] {
        let ((_, ps), (_, pc)) = c.line_ends(n);
        for pr in [ps + 0.3 * (pc - ps), ps + 0.71 * (pc - ps), ps + 0.013, ps + 0.4, pc - 0.021, 0.93] {
            let f = |nn: f64, pp: f64| c.compressor_point(nn, pp, &cnt);
            let dn = c.compressor_point(Dual64::new(n, 1.0), Dual64::from(pr), &cnt);
            let dp = c.compressor_point(Dual64::from(n), Dual64::new(pr, 1.0), &cnt);
            let hn = 1e-2;
            let hp = 1e-6;
            let fdn_m = (f(n + hn, pr).mdot_corr - f(n - hn, pr).mdot_corr) / (2.0 * hn);
            let fdn_e = (f(n + hn, pr).eta - f(n - hn, pr).eta) / (2.0 * hn);
            let fdp_m = (f(n, pr + hp).mdot_corr - f(n, pr - hp).mdot_corr) / (2.0 * hp);
            let fdp_e = (f(n, pr + hp).eta - f(n, pr - hp).eta) / (2.0 * hp);
            let tag = format!("N {n} PR {pr:.4}");
            check_deriv(&format!("{tag} dm/dN"), dn.mdot_corr.eps, fdn_m, 1e-13);
            check_deriv(&format!("{tag} deta/dN"), dn.eta.eps, fdn_e, 1e-13);
            check_deriv(&format!("{tag} dm/dPR"), dp.mdot_corr.eps, fdp_m, 1e-9);
            check_deriv(&format!("{tag} deta/dPR"), dp.eta.eps, fdp_e, 1e-9);
            assert!((dn.mdot_corr.re - f(n, pr).mdot_corr).abs() < 1e-12);
            n_checked += 1;
        }
    }
    assert_eq!(n_checked, 36);
    // the derivative stays finite at the line ends and at N = 0
    for (n, pr) in [(0.0, 1.0), (44_000.0, c.line_ends(44_000.0).0.1), (44_000.0, c.line_ends(44_000.0).1.1)] {
        let d = c.compressor_point(Dual64::new(n, 1.0), Dual64::new(pr, 1.0), &cnt);
        assert!(d.mdot_corr.eps.is_finite() && d.eta.eps.is_finite());
    }
}

#[test]
fn extrapolation_counters_count() {
    let c = comp();
    let t = turb();
    let cnt = ExtrapCounter::new();
    let _ = c.compressor_point(10_000.0, 1.02, &cnt);
    assert_eq!(cnt.below_min_speed.get(), 1);
    let _ = c.compressor_point(60_000.0, 2.0, &cnt);
    assert_eq!(cnt.above_max_speed.get(), 1);
    let _ = c.compressor_point(40_000.0, 2.5, &cnt);
    assert_eq!(cnt.left_of_surge.get(), 1);
    let _ = c.compressor_point(40_000.0, 1.05, &cnt);
    assert_eq!(cnt.right_of_choke.get(), 1);
    let before = cnt.total();
    let _ = c.compressor_point(40_000.0, 1.6, &cnt);
    assert_eq!(cnt.total(), before);
    // usable through & from an Fn closure
    let f = |pr: f64| c.compressor_point(40_000.0, pr, &cnt).mdot_corr;
    let _ = f(3.0) + f(3.1);
    assert_eq!(cnt.left_of_surge.get(), 3);
    let tp = |p03: f64, t03: f64, n: f64| t.turbine_entry(p03, t03, 1e5, rpm(n), CP_EXH, GAMMA_EXH, &cnt);
    let _ = tp(1.6e5, 830.0, 5_000.0);
    assert_eq!(cnt.turbine_below_min_speed.get(), 1);
    let _ = tp(1.6e5, 830.0, 80_000.0);
    assert_eq!(cnt.turbine_above_max_speed.get(), 1);
    let _ = tp(3.5e5, 830.0, 44_000.0);
    assert_eq!(cnt.turbine_er_above_table.get(), 1);
    let _ = tp(0.9e5, 830.0, 44_000.0);
    assert_eq!(cnt.turbine_reverse_flow.get(), 1);
    let _ = tp(1.02e5, 830.0, 44_000.0);
    assert_eq!(cnt.turbine_bsr_above_table.get(), 2);
    assert_eq!(cnt.turbine_er_below_table.get(), 0);
    println!("{cnt}");
    cnt.reset();
    assert_eq!(cnt.total(), 0);
}

#[test]
fn map_scale_is_applied_consistently() {
    let s = MapScale { flow: 1.1, eta: 0.95, pr: 1.05 };
    let c0 = comp();
    let c1 = Compressor::from_json_str(COMP_JSON, s).expect("map");
    let mut c2 = comp();
    assert!(c2.set_scale(MapScale { flow: -1.0, ..s }).is_err());
    assert!(c2.set_scale(s).is_ok() && c2.scale() == c1.scale());
    let cnt = ExtrapCounter::new();
    for (n, pr) in [(30_000.0, 1.35), (44_000.0, 1.75), (44_000.0, 2.5), (10_000.0, 1.01)] {
        let a = c0.compressor_point(n, pr, &cnt);
        let b = c1.compressor_point(n, 1.0 + s.pr * (pr - 1.0), &cnt);
        assert!((b.mdot_corr - s.flow * a.mdot_corr).abs() < 1e-12);
        assert!((b.eta - (s.eta * a.eta).max(ETA_C_MIN)).abs() < 1e-12);
    }
    let t0 = turb();
    let t1 = Turbine::from_json_str(TURB_JSON, s).expect("map");
    let a = t0.turbine_entry(1.6e5, 830.0, 1e5, rpm(44_000.0), CP_EXH, GAMMA_EXH, &cnt);
    let er1 = 1.0 + s.pr * 0.6;
    let b = t1.turbine_entry(er1 * 1e5, 830.0, 1e5, rpm(44_000.0), CP_EXH, GAMMA_EXH, &cnt);
    assert!((b.mdot / er1 * 1.6 - s.flow * a.mdot).abs() < 1e-12);
}

#[test]
fn compressor_never_returns_nan() {
    let c = comp();
    let cnt = ExtrapCounter::new();
    let ns = [-1e5, -1.0, 0.0, 1e-6, 1.0, 1e3, 14_999.9, 15_000.0, 3e4, 55_000.0, 1e5, 1e6];
    let prs = [-5.0, -1.0, 0.0, 1e-9, 0.5, 0.99, 1.0, 1.0001, 1.2, 2.0, 3.0, 10.0, 1e3];
    for &n in &ns {
        for &pr in &prs {
            let q = c.compressor_point(Dual64::new(n, 1.0), Dual64::new(pr, 1.0), &cnt);
            assert!(
                q.mdot_corr.re.is_finite()
                    && q.mdot_corr.eps.is_finite()
                    && q.eta.re.is_finite()
                    && q.eta.eps.is_finite(),
                "N {n} PR {pr}: {q:?}"
            );
            assert!(q.eta.re >= ETA_C_MIN && q.eta.re <= 1.0);
            let st = c.operating_point(rpm(n), 1e5, 298.0, pr * 1e5, 1005.0, 1.4, &cnt);
            assert!(st.mdot.is_finite() && st.t02.is_finite() && st.t02 > 0.0 && st.power.is_finite());
        }
    }
}

#[test]
fn compressor_thermodynamics_helpers() {
    let t02 = compressor_outlet_temperature(300.0_f64, 2.0, 0.75, 1.4);
    let expect = 300.0 * (1.0 + (2.0f64.powf(0.4 / 1.4) - 1.0) / 0.75);
    assert!((t02 - expect).abs() < 1e-10);
    assert!((compressor_outlet_temperature(300.0_f64, 1.0, 0.7, 1.4) - 300.0).abs() < 1e-12);
    let t_low = compressor_outlet_temperature(300.0_f64, 0.9, 0.7, 1.4);
    assert!(t_low < 300.0 && t_low > 300.0 * 0.3);
    // Second law on both sides of PR = 1: the outlet is never colder than the isentropic
    // T01 PR^((γ−1)/γ) (an expansion through the wheel with η < 1 recovers less than the
    // isentropic drop; the compression form T01 (1 + ψ/η) would fall below it for PR < 1).
    for pr in [0.5, 0.8, 0.95, 0.999, 1.0, 1.2, 2.5] {
        for eta in [0.3, 0.7, 1.0] {
            let t = compressor_outlet_temperature(300.0_f64, pr, eta, 1.4);
            let t_s = 300.0 * pr.powf(0.4 / 1.4);
            assert!(t >= t_s - 1e-9, "PR {pr}, η {eta}: {t} below isentropic {t_s}");
            let wrong = 300.0 * (1.0 + (pr.powf(0.4 / 1.4) - 1.0) / eta);
            if pr < 1.0 && eta < 1.0 {
                assert!(wrong < t_s, "the compression form would break the second law here");
            }
        }
    }
    assert!((compressor_power(0.35_f64, 1005.0, 300.0, 380.0) - 0.35 * 1005.0 * 80.0).abs() < 1e-9);
    let c = comp();
    let n = c.corrected_speed_rpm(rpm(44_000.0), 310.0);
    assert!((n - 44_000.0 / (310.0f64 / 298.0).sqrt()).abs() < 1e-9);
    let m = c.actual_mass_flow(0.35, 0.97e5, 310.0);
    assert!((m - 0.35 * 0.97 / (310.0f64 / 298.0).sqrt()).abs() < 1e-12);
    // Far above the floor: the unfloored balance, to the floor's ε²/(4(ω − ω_min)) (1.2e-8
    // relative here).
    let w = rpm(44_000.0);
    let a = shaft_acceleration(30e3_f64, 25e3, w, TC_INERTIA_KG_M2, 0.97, 100.0);
    let exact = (0.97 * 30e3 - 25e3) / (TC_INERTIA_KG_M2 * w);
    assert!(((a - exact) / exact).abs() < 2e-8, "{a} vs {exact}");
    // At standstill the floor holds the speed at ω_min (the smooth maximum of 0 and ω_min
    // exceeds ω_min by ε²/(4 ω_min) = 2.5e-3 rad/s): finite, with the sign of the net power.
    let a0 = shaft_acceleration(0.0_f64, 10.0, 0.0, TC_INERTIA_KG_M2, 0.97, 100.0);
    let floored = -10.0 / (TC_INERTIA_KG_M2 * 100.0);
    assert!(((a0 - floored) / floored).abs() < 1e-4, "{a0} vs {floored}");
    // C¹ through the floor: the AD derivative in ω equals a central difference there.
    let at = |w: f64| shaft_acceleration(10.0_f64, 0.0, w, 1.0, 1.0, 100.0);
    let da = shaft_acceleration(Dual64::from(10.0), Dual64::from(0.0), Dual64::new(100.0, 1.0), 1.0, 1.0, 100.0);
    let h = 1e-4;
    let fd = (at(100.0 + h) - at(100.0 - h)) / (2.0 * h);
    assert!((da.eps - fd).abs() < 1e-6 * fd.abs(), "{} vs {fd}", da.eps);
}

// ----------------------------------------------------------------------------------
// turbine
// ----------------------------------------------------------------------------------

#[test]
fn turbine_reproduces_tabulated_points_and_eta_curve() {
    let t = turb();
    let cnt = ExtrapCounter::new();
    let t03: f64 = 900.0;
    for line in &t.map().speed_lines {
        let omega = rpm(line.n_red_rpm_per_sqrtk * t03.sqrt());
        for p in &line.points {
            let r = t.turbine_entry(p.er * 1e5, t03, 1e5, omega, CP_EXH, GAMMA_EXH, &cnt);
            let red = r.mdot * t03.sqrt() / (p.er * 1e5) * 1e5;
            assert!(
                (red - p.mdot_red_kg_sqrtk_per_s_bar).abs() <= 1e-12 * p.mdot_red_kg_sqrtk_per_s_bar.max(1.0),
                "{p:?}: {red}"
            );
        }
    }
    for p in &t.map().efficiency {
        let e = t.eta_from_bsr(p.bsr, &cnt);
        assert!((e - p.eta).abs() < 1e-14);
    }
    // low ER points are beyond the BSR table (η = 0 there); no flow extrapolation
    assert_eq!(cnt.total(), cnt.turbine_bsr_above_table.get(), "{cnt}");
}

#[test]
fn turbine_design_point_and_power_balance() {
    let t = turb();
    let c = comp();
    let cnt = ExtrapCounter::new();
    let om = rpm(44_000.0);
    let r = t.turbine_entry(1.6e5, 830.0, 1e5, om, CP_EXH, GAMMA_EXH, &cnt);
    let bsr = t.blade_speed_ratio(om, 830.0, 1.6, CP_EXH, GAMMA_EXH);
    println!(
        "turbine entry p03 1.6 bar, T03 830 K, ER 1.6, 44 krpm: mdot = {:.4} kg/s, eta = {:.4}, BSR = {bsr:.3}, power = {:.2} kW, T04 = {:.1} K",
        r.mdot,
        r.eta,
        r.power / 1e3,
        r.t04
    );
    assert!((0.17..=0.19).contains(&r.mdot), "{r:?}");
    assert!((0.67..=0.73).contains(&r.eta), "{r:?}");
    assert!((r.t04 - (830.0 - r.power / (r.mdot * CP_EXH))).abs() < 1e-9);
    let cs = c.operating_point(om, 1e5, 298.0, 1.75e5, 1005.0, 1.4, &cnt);
    let pt = 2.0 * r.power * 0.97;
    println!(
        "power balance: 2 entries x eta_m 0.97 = {:.2} kW vs compressor (1 bar, 298 K, PR 1.75) {:.2} kW (mdot {:.4} kg/s, T02 {:.1} K)",
        pt / 1e3,
        cs.power / 1e3,
        cs.mdot,
        cs.t02
    );
    assert!(pt > cs.power, "turbine must drive the compressor design point");
    assert!(pt < 1.4 * cs.power, "but not by a wide margin");
    for er in [1.5, 1.8] {
        let r = t.turbine_entry(er * 1e5, 830.0, 1e5, om, CP_EXH, GAMMA_EXH, &cnt);
        println!("  ER {er}: per entry mdot = {:.4} kg/s, eta = {:.4}", r.mdot, r.eta);
    }
    assert_eq!(cnt.total(), 0);
}

#[test]
fn turbine_is_smooth_through_er_one_and_reverse_flow_is_bounded() {
    let t = turb();
    let cnt = ExtrapCounter::new();
    let om = rpm(40_000.0);
    let f = |p03: f64| t.turbine_entry(p03, 800.0, 1e5, om, CP_EXH, GAMMA_EXH, &cnt);
    let z = f(1e5);
    assert!(z.mdot.abs() < 1e-15 && z.power == 0.0 && z.t04 == 800.0);
    let d = t.turbine_entry(
        Dual64::new(1e5, 1.0),
        Dual64::from(800.0),
        Dual64::from(1e5),
        Dual64::from(om),
        Dual64::from(CP_EXH),
        Dual64::from(GAMMA_EXH),
        &cnt,
    );
    assert!(d.mdot.eps.is_finite() && d.mdot.eps > 0.0);
    println!("turbine dmdot/dp03 at ER = 1: {:.3e} kg/s/Pa", d.mdot.eps);
    let mut prev = f(0.5e5);
    let mut max_d: f64 = 0.0;
    for k in 1..=40_000 {
        let p = 0.5e5 + 2.5e5 * k as f64 / 40_000.0;
        let q = f(p);
        max_d = max_d.max((q.mdot - prev.mdot).abs());
        assert!(q.mdot >= prev.mdot, "flow must increase with p03");
        assert!((q.power - prev.power).abs() < 50.0, "power jump at p03 {p}");
        prev = q;
    }
    assert!(max_d < 2e-3, "{max_d}");
    let rev = f(0.3e5);
    assert!(rev.mdot < 0.0 && rev.power == 0.0 && rev.eta == 0.0);
    // continuity across reduced-speed lines and the table edges
    for nr in [500.0, 800.0, 1100.0, 1400.0, 1700.0, 2000.0] {
        let om = rpm(nr * 830.0f64.sqrt());
        let a = t.turbine_entry(1.7e5, 830.0, 1e5, om * (1.0 - 1e-9), CP_EXH, GAMMA_EXH, &cnt);
        let b = t.turbine_entry(1.7e5, 830.0, 1e5, om * (1.0 + 1e-9), CP_EXH, GAMMA_EXH, &cnt);
        assert!((a.mdot - b.mdot).abs() < 1e-9 && (a.power - b.power).abs() < 1e-3);
    }
}

#[test]
fn turbine_dual_derivatives_match_finite_differences() {
    let t = turb();
    let cnt = ExtrapCounter::new();
    let cases = [
        (1.6e5, 830.0, 1.0e5, rpm(44_000.0)),
        (1.27e5, 760.0, 1.02e5, rpm(31_000.0)),
        (2.13e5, 905.0, 1.05e5, rpm(52_000.0)),
        (3.6e5, 950.0, 1.0e5, rpm(60_000.0)),
        (1.0013e5, 700.0, 1.0e5, rpm(30_000.0)),
        (0.93e5, 700.0, 1.0e5, rpm(30_000.0)),
        (1.4e5, 800.0, 1.0e5, rpm(9_000.0)),
        (1.4e5, 800.0, 1.0e5, rpm(70_000.0)),
    ];
    for (p03, t03, p4, om) in cases {
        let x = [p03, t03, p4, om];
        let hs = [1e-3 * p03 * 1e-3, 1e-5 * t03, 1e-3 * p4 * 1e-3, 1e-5 * om];
        for k in 0..4 {
            let dual = |i: usize| {
                if i == k { Dual64::new(x[i], 1.0) } else { Dual64::from(x[i]) }
            };
            let d = t.turbine_entry(
                dual(0),
                dual(1),
                dual(2),
                dual(3),
                Dual64::from(CP_EXH),
                Dual64::from(GAMMA_EXH),
                &cnt,
            );
            let ev = |s: f64| {
                let mut y = x;
                y[k] += s * hs[k];
                t.turbine_entry(y[0], y[1], y[2], y[3], CP_EXH, GAMMA_EXH, &cnt)
            };
            let (a, b) = (ev(1.0), ev(-1.0));
            let h2 = 2.0 * hs[k];
            let tag = format!("p03 {p03} T03 {t03} p4 {p4} w {om:.1} var {k}");
            let sc = [1e-5 / 1e5, 1e-5, 1e-5 / 1e5, 1e-5];
            check_deriv(&format!("{tag} mdot"), d.mdot.eps, (a.mdot - b.mdot) / h2, 1e-9 * sc[k]);
            check_deriv(&format!("{tag} power"), d.power.eps, (a.power - b.power) / h2, 1e-3 * sc[k]);
            check_deriv(&format!("{tag} eta"), d.eta.eps, (a.eta - b.eta) / h2, 1e-9 * sc[k]);
            check_deriv(&format!("{tag} t04"), d.t04.eps, (a.t04 - b.t04) / h2, 1e-7 * sc[k]);
        }
    }
}

#[test]
fn turbine_never_returns_nan() {
    let t = turb();
    let cnt = ExtrapCounter::new();
    let ps = [-1e5, 0.0, 1.0, 1e3, 0.99e5, 1e5, 1.00001e5, 2e5, 3e5, 1e7];
    let ts = [-10.0, 0.0, 1.0, 300.0, 830.0, 2000.0];
    let oms = [-1e3, 0.0, 1.0, 1e3, 5e3, 1e5];
    for &p03 in &ps {
        for &p4 in &[0.0, 1e3, 1e5, 3e5] {
            for &t03 in &ts {
                for &om in &oms {
                    let d = |v: f64| Dual64::new(v, 1.0);
                    let r = t.turbine_entry(
                        d(p03),
                        d(t03),
                        d(p4),
                        d(om),
                        Dual64::from(CP_EXH),
                        Dual64::from(GAMMA_EXH),
                        &cnt,
                    );
                    for v in [r.mdot, r.power, r.eta, r.t04] {
                        assert!(v.re.is_finite() && v.eps.is_finite(), "{p03} {p4} {t03} {om}: {r:?}");
                    }
                    assert!(r.power.re >= 0.0 && (0.0..=1.0).contains(&r.eta.re) && r.t04.re > 0.0);
                }
            }
        }
    }
}
