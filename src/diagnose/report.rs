//! Writing a diagnosis: `report.json`, `report.md`, `extended_model.json` (with its maps
//! beside it, so it loads from the output folder) and the figures.

use super::{Diagnosis, ModelInput, Report};
use crate::measured::{MeasuredData, cylinder_of};
use plotters::prelude::*;
use std::fmt::Write as _;
use std::path::Path;

fn io(path: &Path, e: impl std::fmt::Display) -> String {
    format!("cannot write {}: {e}", path.display())
}

/// Write everything into `dir`.
pub fn write(dir: &Path, base: &ModelInput, measured: &MeasuredData, d: &Diagnosis) -> Result<(), String> {
    std::fs::create_dir_all(dir).map_err(|e| io(dir, e))?;
    let json = serde_json::to_string_pretty(&d.report).map_err(|e| e.to_string())?;
    std::fs::write(dir.join("report.json"), json).map_err(|e| io(&dir.join("report.json"), e))?;
    std::fs::write(dir.join("report.md"), markdown(&d.report)).map_err(|e| io(&dir.join("report.md"), e))?;
    write_extended_model(dir, base, &d.extended)?;
    figures(dir, measured, d)
}

/// The extended model with its turbocharger maps copied to `dir/maps/`.
fn write_extended_model(dir: &Path, base: &ModelInput, m: &crate::config::ModelConfig) -> Result<(), String> {
    let mut m = m.clone();
    m.description = format!("{} | extended by dieselsim diagnose", m.description);
    crate::config::write_model_with_maps(dir, base.dir.as_deref(), &m, "extended_model.json")
}

/// `report.md`.
pub fn markdown(r: &Report) -> String {
    let mut s = String::from("# dieselsim diagnosis\n\n");
    let _ = writeln!(s, "**Verdict:** {}\n", r.verdict);
    if r.causes.is_empty() {
        let _ = writeln!(s, "No cause named.\n");
    }
    for (i, c) in r.causes.iter().enumerate() {
        let _ = writeln!(
            s,
            "**Cause {}:** `{}` with {} (±{:.3e} standard error), ΔBIC {:.1}\n",
            i + 1,
            c.label,
            c.parameters.iter().map(|(k, v)| format!("{k} = {v:.4}")).collect::<Vec<_>>().join(", "),
            c.std_err,
            c.delta_bic
        );
    }
    let _ = writeln!(
        s,
        "Reduced χ² (residual variance over noise variance, {} residuals): base {:.3}, extended {:.3}.\n",
        r.n_residuals, r.reduced_chi2_base, r.reduced_chi2_final
    );
    s.push_str("## What the base model gets wrong (fit data)\n\n| channel | RMSE | bias | worst | at t [s] | noise σ (data) |\n|---|---|---|---|---|---|\n");
    for e in &r.baseline {
        let _ = writeln!(
            s,
            "| {} | {:.4} | {:.4} | {:.4} | {:.3} | {:.4} |",
            e.channel, e.rmse, e.bias, e.worst, e.worst_t_s, e.noise
        );
    }
    let c = &r.concentration;
    s.push_str("\nWhere the residual sits:\n");
    let _ = writeln!(
        s,
        "- cycles with the largest residual (cycle: RMS in σ): {}",
        c.worst_cycles.iter().map(|(k, v)| format!("{k}: {v:.2}")).collect::<Vec<_>>().join(", ")
    );
    let _ = writeln!(
        s,
        "- crank-angle windows of the pressure residual (° after each cylinder's firing TDC: RMS in σ): {}",
        c.pressure_windows
            .iter()
            .map(|(a, v)| format!("{a:.0}–{:.0}: {v:.2}", a + 30.0))
            .collect::<Vec<_>>()
            .join(", ")
    );
    let _ = writeln!(
        s,
        "- pressure RMSE per cylinder [bar]: {}",
        c.per_cylinder_rmse_bar.iter().map(|(k, v)| format!("cyl {k}: {v:.3}")).collect::<Vec<_>>().join(", ")
    );
    let _ = writeln!(
        s,
        "- share of χ² per channel: {}\n",
        c.chi2_share.iter().map(|(k, v)| format!("{k} {:.1} %", 100.0 * v)).collect::<Vec<_>>().join(", ")
    );
    s.push_str("## Candidates\n\n| rank | candidate | stage | parameters | ± | screening Δχ² | ΔBIC | ΔAIC |\n|---|---|---|---|---|---|---|---|\n");
    let mut cands = r.candidates.clone();
    cands.sort_by_key(|c| c.rank);
    for c in &cands {
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} | {:.3e} | {:.1} | {:.1} | {:.1} |",
            c.rank,
            c.label,
            c.stage,
            c.parameters.iter().map(|(k, v)| format!("{k} = {v:.4}")).collect::<Vec<_>>().join(", "),
            c.std_err,
            c.screening_delta_chi2,
            c.delta_bic,
            c.delta_aic
        );
    }
    let g = &r.gain;
    let _ = writeln!(
        s,
        "\n## Gain on {}\n\n| channel | RMSE before | RMSE after | gain | noise σ |\n|---|---|---|---|---|",
        g.validation
    );
    for (k, b) in &g.validation_rmse_before {
        let _ = writeln!(
            s,
            "| {k} | {b:.4} | {:.4} | {:.1} % | {:.4} |",
            g.validation_rmse_after[k], g.gain_pct[k], g.noise[k]
        );
    }
    let _ = writeln!(s, "\n{} engine simulations, {:.1} s wall.", r.simulations, r.wall_time_s);
    s
}

/// `fit_<channel>.svg` for the two channels with the largest share of the base χ²: measured,
/// base and extended against time (pressure: the worst cycle of that cylinder against crank
/// angle), and the residuals.
fn figures(dir: &Path, data: &MeasuredData, d: &Diagnosis) -> Result<(), String> {
    let mut share: Vec<(&String, &f64)> = d.report.concentration.chi2_share.iter().collect();
    share.sort_by(|a, b| b.1.total_cmp(a.1));
    for (name, _) in share.into_iter().take(2) {
        let Some(c) = data.channels.iter().position(|(n, _)| n == name) else { continue };
        let meas = &data.channels[c].1;
        let (x, idx): (Vec<f64>, Vec<usize>) = if cylinder_of(name).is_some() && data.crank_deg.is_some() {
            // The 720° window around the largest base error.
            let u = super::align::unwrap_crank(data.crank_deg.as_deref().unwrap_or(&[]));
            let worst = (0..meas.len())
                .max_by(|&a, &b| (d.base_at[c][a] - meas[a]).abs().total_cmp(&(d.base_at[c][b] - meas[b]).abs()))
                .unwrap_or(0);
            let idx: Vec<usize> = (0..meas.len()).filter(|&i| (u[i] - u[worst]).abs() <= 360.0).collect();
            (idx.iter().map(|&i| u[i] - u[worst]).collect(), idx)
        } else {
            ((0..meas.len()).map(|i| data.t_s[i]).collect(), (0..meas.len()).collect())
        };
        let xlabel = if cylinder_of(name).is_some() { "crank angle from the worst sample [°CA]" } else { "t [s]" };
        let series = [
            ("measured", idx.iter().map(|&i| meas[i]).collect::<Vec<_>>(), BLACK),
            ("base model", idx.iter().map(|&i| d.base_at[c][i]).collect(), RED),
            ("extended model", idx.iter().map(|&i| d.ext_at[c][i]).collect(), BLUE),
        ];
        let path = dir.join(format!("fit_{name}.svg"));
        plot_series(&path, name, xlabel, &x, &series).map_err(|e| io(&path, e))?;
    }
    Ok(())
}

fn plot_series(
    path: &Path,
    name: &str,
    xlabel: &str,
    x: &[f64],
    series: &[(&str, Vec<f64>, RGBColor)],
) -> Result<(), Box<dyn std::error::Error>> {
    if x.is_empty() {
        return Ok(());
    }
    crate::figures::register_fonts();
    let root = SVGBackend::new(path, (900, 700)).into_drawing_area();
    root.fill(&WHITE)?;
    let (top, bottom) = root.split_vertically(430);
    let (x0, x1) = (x[0], x[x.len() - 1]);
    let mut lo = f64::INFINITY;
    let mut hi = f64::NEG_INFINITY;
    for (_, v, _) in series {
        for y in v {
            lo = lo.min(*y);
            hi = hi.max(*y);
        }
    }
    let pad = 0.05 * (hi - lo).max(1e-9);
    let mut chart = ChartBuilder::on(&top)
        .caption(format!("{name}: measured and simulated"), ("sans-serif", 20))
        .margin(10)
        .x_label_area_size(35)
        .y_label_area_size(60)
        .build_cartesian_2d(x0..x1, (lo - pad)..(hi + pad))?;
    chart.configure_mesh().x_desc(xlabel).y_desc(name).draw()?;
    for (label, v, color) in series {
        let color = *color;
        chart
            .draw_series(LineSeries::new(x.iter().copied().zip(v.iter().copied()), color))?
            .label(*label)
            .legend(move |(a, b)| PathElement::new(vec![(a, b), (a + 20, b)], color));
    }
    chart.configure_series_labels().background_style(WHITE.mix(0.8)).border_style(BLACK).draw()?;
    let res: Vec<(&str, Vec<f64>, RGBColor)> = series[1..]
        .iter()
        .map(|(l, v, c)| (*l, v.iter().zip(&series[0].1).map(|(s, m)| s - m).collect(), *c))
        .collect();
    let (mut rlo, mut rhi) = (f64::INFINITY, f64::NEG_INFINITY);
    for (_, v, _) in &res {
        for y in v {
            rlo = rlo.min(*y);
            rhi = rhi.max(*y);
        }
    }
    let rpad = 0.05 * (rhi - rlo).max(1e-9);
    let mut rc = ChartBuilder::on(&bottom)
        .caption("residual (simulated − measured)", ("sans-serif", 16))
        .margin(10)
        .x_label_area_size(35)
        .y_label_area_size(60)
        .build_cartesian_2d(x0..x1, (rlo - rpad)..(rhi + rpad))?;
    rc.configure_mesh().x_desc(xlabel).draw()?;
    for (_, v, color) in &res {
        rc.draw_series(LineSeries::new(x.iter().copied().zip(v.iter().copied()), *color))?;
    }
    root.present()?;
    Ok(())
}
