//! Closed-cycle cases A (motored, adiabatic) and B (Wiebe heat addition) against Cantera 3.2
//! reactor-network solutions (`$DIESELSIM_DATA/cantera/closed_cycle_*`): p and T within
//! 1e-4 relative over the whole cycle; case A peaks at TDC.

mod common;

use dieselsim::solver::closed_cycle::{ClosedCycleCase, solve_closed_cycle};

/// (θ \[° ATDC\], p \[Pa\], T \[K\]) rows of a reference file.
fn read_reference(rel: &str) -> Option<Vec<(f64, f64, f64)>> {
    let path = common::data_file(rel)?;
    let text = std::fs::read_to_string(&path).expect("reference file readable");
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().expect("header").split(',').collect();
    let col =
        |name: &str| header.iter().position(|h| *h == name).unwrap_or_else(|| panic!("{rel} lacks column {name}"));
    let (ith, ip, it) = (col("theta_deg_ATDC"), col("p_Pa"), col("T_K"));
    Some(
        lines
            .filter(|l| !l.trim().is_empty())
            .map(|l| {
                let f: Vec<f64> = l.split(',').map(|x| x.trim().parse().expect("number")).collect();
                (f[ith], f[ip], f[it])
            })
            .collect(),
    )
}

fn case(q_total: f64) -> ClosedCycleCase {
    // Inputs from closed_cycle_summary.json (the Yanmar L100V geometry).
    ClosedCycleCase {
        bore: 0.086,
        stroke: 0.075,
        conrod: 0.118,
        compression_ratio: 21.2,
        p_ivc: 1.0e5,
        t_ivc: 330.0,
        ivc_deg: -122.0,
        q_total,
        soc_deg: -5.0,
        duration_deg: 50.0,
        wiebe_a: 6.908,
        wiebe_m: 2.0,
    }
}

fn compare(rel: &str, q: f64) -> Option<(f64, f64, f64)> {
    let r = read_reference(rel)?;
    let angles: Vec<f64> = r.iter().map(|x| x.0).collect();
    let sol = solve_closed_cycle(&case(q), &angles, 1e-10).expect("closed cycle solves");
    let mut ep: f64 = 0.0;
    let mut et: f64 = 0.0;
    let mut pmax = (f64::MIN, 0.0);
    for ((th, p_ref, t_ref), (p, t)) in r.iter().zip(&sol) {
        ep = ep.max((p / p_ref - 1.0).abs());
        et = et.max((t / t_ref - 1.0).abs());
        if *p > pmax.0 {
            pmax = (*p, *th);
        }
    }
    println!("{rel}: max rel error p {ep:.2e}, T {et:.2e}; peak {:.3} bar at {:.1} deg", pmax.0 * 1e-5, pmax.1);
    Some((ep, et, pmax.1))
}

#[test]
fn case_a_motored_adiabatic_matches_cantera() {
    let Some((ep, et, th_peak)) = compare("cantera/closed_cycle_A_motored_adiabatic.csv", 0.0) else { return };
    assert!(ep < 1e-4, "pressure error {ep:.2e}");
    assert!(et < 1e-4, "temperature error {et:.2e}");
    assert!(th_peak.abs() < 1e-9, "case A must peak at TDC, peaked at {th_peak}");
}

#[test]
fn case_b_wiebe_heat_addition_matches_cantera() {
    let Some((ep, et, _)) = compare("cantera/closed_cycle_B_wiebe_heat_adiabatic.csv", 800.0) else { return };
    assert!(ep < 1e-4, "pressure error {ep:.2e}");
    assert!(et < 1e-4, "temperature error {et:.2e}");
}
