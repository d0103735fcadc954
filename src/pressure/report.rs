//! Outputs of the pressure diagnosis: `report.md`, `report.json`, `extended_model.json`,
//! `pressure_fit.svg`, and the command-line summary.

use super::diagnose::PressureReport;
use super::error::PressureError;
use plotters::prelude::*;
use std::fmt::Write as _;
use std::path::Path;

fn io(path: &Path, e: std::io::Error) -> PressureError {
    PressureError::Io { path: path.display().to_string(), action: "cannot write", source: e }
}

/// Write the four output files into `out_dir` (created if missing).
pub fn write_outputs(r: &PressureReport, out_dir: &Path) -> Result<(), PressureError> {
    std::fs::create_dir_all(out_dir).map_err(|e| io(out_dir, e))?;
    let json = serde_json::to_string_pretty(r).map_err(|e| PressureError::Analysis(e.to_string()))?;
    let p = out_dir.join("report.json");
    std::fs::write(&p, json + "\n").map_err(|e| io(&p, e))?;
    let model = serde_json::to_string_pretty(&r.extended_model).map_err(|e| PressureError::Analysis(e.to_string()))?;
    let p = out_dir.join("extended_model.json");
    std::fs::write(&p, model + "\n").map_err(|e| io(&p, e))?;
    let p = out_dir.join("report.md");
    std::fs::write(&p, markdown(r)).map_err(|e| io(&p, e))?;
    let p = out_dir.join("pressure_fit.svg");
    figure(r, &p).map_err(|e| PressureError::Analysis(format!("{}: cannot draw: {e}", p.display())))?;
    Ok(())
}

fn params(c: &super::diagnose::Cause) -> String {
    c.parameters
        .iter()
        .map(|(k, v)| {
            format!(
                "{k} = {v:.4} ± {:.4} (± {:.4} scaled by √χ²_red)",
                c.std_errors.get(k).copied().unwrap_or(f64::NAN),
                c.std_errors_scaled.get(k).copied().unwrap_or(f64::NAN)
            )
        })
        .collect::<Vec<_>>()
        .join(", ")
}

/// The human summary printed by `dieselsim diagnose`.
pub fn summary(r: &PressureReport, out: &Path) -> String {
    let ch = &r.channel;
    let mut s = String::new();
    let _ = writeln!(
        s,
        "pressure diagnosis: {} against {} (cycles {}–{}), validated on {}",
        r.model_file,
        r.measured_file,
        r.fit_cycles.first().unwrap_or(&0),
        r.fit_cycles.last().unwrap_or(&0),
        r.validation_file
    );
    let _ = writeln!(
        s,
        "  base model: RMSE {:.3} bar, bias {:+.3} bar, worst {:.3} bar at {:.1}°; peak {:.2} bar at {:.1}° (measured {:.2} bar at {:.1}°)",
        r.baseline.rmse_bar,
        r.baseline.bias_bar,
        r.baseline.worst_bar,
        r.baseline.worst_deg,
        r.metrics.base.peak_bar,
        r.metrics.base.peak_deg,
        r.metrics.measured.peak_bar,
        r.metrics.measured.peak_deg
    );
    let _ = writeln!(
        s,
        "  noise: σ_white {:.3} bar, σ_offset {:.3} bar per cycle (high-frequency estimator {:.3} bar)",
        r.noise.white_bar, r.noise.offset_bar, r.noise.hf_bar
    );
    for c in &r.causes {
        let _ = writeln!(s, "  cause: {} ({})", c.mechanism, params(c));
    }
    let _ = writeln!(s, "  verdict: {}", r.verdict);
    let _ = writeln!(
        s,
        "  held-out ({} cycles): RMSE {:.3} → {:.3} bar ({:.1} % better)",
        r.gain.validation_cycles.len(),
        r.gain.validation_rmse_before[ch],
        r.gain.validation_rmse_after[ch],
        r.gain.percent[ch]
    );
    let _ = write!(s, "  wrote {}/report.md, report.json, extended_model.json, pressure_fit.svg", out.display());
    s
}

fn markdown(r: &PressureReport) -> String {
    let ch = &r.channel;
    let mut s = String::new();
    let _ = writeln!(s, "# Pressure-only diagnosis\n");
    let _ = writeln!(
        s,
        "* model: `{}`\n* fit data: `{}` (cycles {}–{}, {} cycles)\n* validation: `{}` ({} cycles)",
        r.model_file,
        r.measured_file,
        r.fit_cycles.first().unwrap_or(&0),
        r.fit_cycles.last().unwrap_or(&0),
        r.fit_cycles.len(),
        r.validation_file,
        r.gain.validation_cycles.len()
    );
    let _ = writeln!(
        s,
        "* window {:.1}…{:.1}° ATDC ({} points); the open part of the cycle (EVO → IVC) is not modelled",
        r.window_deg[0], r.window_deg[1], r.n_points
    );
    let c = &r.conditions;
    let _ = writeln!(
        s,
        "* conditions: {:.1} rpm, p_IVC = intake {:.5} bar, T_IVC {:.1} K (model estimate), wall {:.1} K ({})\n",
        c.speed_rpm, c.p_ivc_bar, c.t_ivc_k, c.t_wall_k, c.t_wall_source
    );
    let _ = writeln!(s, "**Verdict:** {}\n", r.verdict);
    let _ = writeln!(s, "## What the base model gets wrong (fit cycles)\n");
    let b = &r.baseline;
    let _ = writeln!(
        s,
        "RMSE {:.4} bar, bias {:+.4} bar, worst {:.4} bar at {:.1}° ATDC.\n",
        b.rmse_bar, b.bias_bar, b.worst_bar, b.worst_deg
    );
    let _ = writeln!(s, "| metric | measured | base | extended |\n|---|---|---|---|");
    let m = &r.metrics;
    let rows: [(&str, f64, f64, f64); 6] = [
        ("peak pressure [bar]", m.measured.peak_bar, m.base.peak_bar, m.extended.peak_bar),
        ("peak angle, grid [° ATDC]", m.measured.peak_deg, m.base.peak_deg, m.extended.peak_deg),
        ("peak angle, parabola [° ATDC]", m.measured.peak_deg_fit, m.base.peak_deg_fit, m.extended.peak_deg_fit),
        ("thermodynamic loss angle [°]", m.measured.loss_angle_deg, m.base.loss_angle_deg, m.extended.loss_angle_deg),
        (
            "polytropic n, compression −100…−30°",
            m.measured.n_compression,
            m.base.n_compression,
            m.extended.n_compression,
        ),
        ("polytropic n, expansion +30…+100°", m.measured.n_expansion, m.base.n_expansion, m.extended.n_expansion),
    ];
    for (k, a, bb, e) in rows {
        let _ = writeln!(s, "| {k} | {a:.4} | {bb:.4} | {e:.4} |");
    }
    let _ = writeln!(
        s,
        "\nWhere the residual sits (20° bins):\n\n| bin [° ATDC] | base RMSE [bar] | base bias [bar] | share | extended RMSE [bar] | extended bias [bar] |\n|---|---|---|---|---|---|"
    );
    for (x, y) in r.baseline.bins.iter().zip(&r.extended_error.bins) {
        let _ = writeln!(
            s,
            "| {:.0}…{:.0} | {:.4} | {:+.4} | {:.1} % | {:.4} | {:+.4} |",
            x.from_deg,
            x.to_deg,
            x.rmse_bar,
            x.bias_bar,
            x.share * 100.0,
            y.rmse_bar,
            y.bias_bar
        );
    }
    let n = &r.noise;
    let _ = writeln!(
        s,
        "\n## Noise\n\n{}: σ_white {:.4} bar, σ_offset {:.4} bar per cycle (total {:.4} bar); high-frequency estimator {:.4} bar. {}.\n",
        n.method, n.white_bar, n.offset_bar, n.total_bar, n.hf_bar, r.noise_model
    );
    let _ = writeln!(
        s,
        "## Candidates\n\nχ² of the base model {:.1}. Each mechanism alone:\n\n| mechanism | parameter | std error | χ² | BIC | ΔBIC | validation RMSE [bar] |\n|---|---|---|---|---|---|---|",
        r.chi2_base
    );
    for c in &r.candidates {
        let (k, v) = c.parameters.iter().next().map(|(k, v)| (k.clone(), *v)).unwrap_or_default();
        let se = c.std_errors.get(&k).copied().unwrap_or(f64::NAN);
        let vr = c.validation_rmse.unwrap_or(f64::NAN);
        let _ = writeln!(
            s,
            "| {} | {k} = {v:.4} | {se:.4} | {:.1} | {:.1} | {:.1} | {vr:.4} |",
            c.mechanism, c.chi2, c.bic, c.delta_bic
        );
    }
    let _ = writeln!(
        s,
        "\nStepwise selection (forward: add the candidate with the lowest BIC while that lowers the BIC; then backward: remove a mechanism while that lowers the BIC):\n"
    );
    for st in &r.selection {
        let best =
            st.tried.iter().filter(|c| c.error.is_none() && !c.at_neutral).min_by(|a, b| a.bic.total_cmp(&b.bic));
        let neutral: Vec<&str> = st.tried.iter().filter(|c| c.at_neutral).map(|c| c.mechanism.as_str()).collect();
        let neutral = if neutral.is_empty() {
            String::new()
        } else {
            format!(" ({} fitted at its neutral value: not a new model)", neutral.join(", "))
        };
        let after = match (st.fit_rmse_after, st.validation_rmse_after) {
            (Some(f), Some(v)) => format!("; RMSE fit {f:.4} bar, validation {v:.4} bar"),
            _ => String::new(),
        };
        let verb = if st.kind == "add" { "add" } else { "remove" };
        let _ = writeln!(
            s,
            "{}. {verb}: model [{}] BIC {:.1}: best {verb} {} (ΔBIC {:.1}) → {}{after}",
            st.step,
            st.base.join(", "),
            st.base_bic,
            best.map(|b| b.mechanism.as_str()).unwrap_or("none"),
            best.map(|b| b.delta_bic).unwrap_or(f64::NAN),
            st.accepted
                .as_deref()
                .map(|a| format!("{} {a}", if st.kind == "add" { "added" } else { "removed" }))
                .unwrap_or("stop".into())
                + &neutral
        );
    }
    let _ = writeln!(s, "\n## Causes\n");
    if r.causes.is_empty() {
        let _ = writeln!(s, "None: no significant discrepancy by the BIC.");
    }
    for c in &r.causes {
        let _ = writeln!(
            s,
            "* {}: {}{}; BIC rises by {:.1} if it is removed",
            c.mechanism,
            params(c),
            if c.at_bound { " (on the catalogue bound)" } else { "" },
            c.delta_bic_if_removed
        );
    }
    let _ = writeln!(
        s,
        "\nReduced χ² of the extended model {:.2}; residual RMS {:.4} bar = {:.1} × the noise. Criterion: {}.\n",
        r.reduced_chi2, r.extended_error.rmse_bar, r.residual_to_noise, r.criterion
    );
    let corr = |s: &mut String, c: &super::diagnose::Correlation| {
        let _ = writeln!(s, "| | {} |\n|---|{}", c.parameters.join(" | "), "---|".repeat(c.parameters.len()));
        for (i, row) in c.matrix.iter().enumerate() {
            let _ = writeln!(
                s,
                "| {} | {} |",
                c.parameters[i],
                row.iter().map(|v| format!("{v:+.3}")).collect::<Vec<_>>().join(" | ")
            );
        }
    };
    if let Some(c) = &r.correlation {
        let _ = writeln!(s, "Correlation of the fitted parameters (from (JᵀJ)⁻¹ at the fit):\n");
        corr(&mut s, c);
    }
    let _ = writeln!(
        s,
        "\nCorrelation of all five parameters, linearised at the extended model (what could trade off against what; |r| near 1 = not separable from these data):\n"
    );
    corr(&mut s, &r.catalogue_correlation);
    let _ = writeln!(
        s,
        "\n## Held-out gain\n\nValidation ensemble mean of {} cycles: RMSE {:.4} bar (base) → {:.4} bar (extended), {:.1} % better.\n",
        r.gain.validation_cycles.len(),
        r.gain.validation_rmse_before[ch],
        r.gain.validation_rmse_after[ch],
        r.gain.percent[ch]
    );
    let _ = writeln!(s, "Figure: `pressure_fit.svg`. Extended model: `extended_model.json`.");
    s
}

fn figure(r: &PressureReport, path: &Path) -> Result<(), String> {
    let t = &r.traces;
    if t.theta_deg.is_empty() {
        return Err("no data".into());
    }
    let err = |e: &dyn std::fmt::Display| e.to_string();
    crate::figures::register_fonts();
    let root = SVGBackend::new(path, (900, 760)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| err(&e))?;
    let (top, bottom) = root.split_vertically(460);
    let (x0, x1) = (t.theta_deg[0], t.theta_deg[t.theta_deg.len() - 1]);
    let pmax = t.measured.iter().chain(&t.base).chain(&t.extended).fold(0.0_f64, |a, &b| a.max(b));
    let mut c = ChartBuilder::on(&top)
        .caption("cylinder pressure: measured (fit ensemble mean) vs base and extended model", ("sans-serif", 16))
        .margin(10)
        .x_label_area_size(35)
        .y_label_area_size(55)
        .build_cartesian_2d(x0..x1, 0.0..pmax * 1.05)
        .map_err(|e| err(&e))?;
    c.configure_mesh().x_desc("crank angle [° ATDC]").y_desc("p [bar]").draw().map_err(|e| err(&e))?;
    let series: [(&str, &Vec<f64>, RGBColor); 3] =
        [("measured", &t.measured, BLACK), ("base model", &t.base, RED), ("extended model", &t.extended, BLUE)];
    for (name, y, col) in series {
        c.draw_series(LineSeries::new(t.theta_deg.iter().copied().zip(y.iter().copied()), col.stroke_width(2)))
            .map_err(|e| err(&e))?
            .label(name)
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], col.stroke_width(2)));
    }
    c.configure_series_labels().border_style(BLACK).background_style(WHITE).draw().map_err(|e| err(&e))?;
    let res_b: Vec<f64> = t.base.iter().zip(&t.measured).map(|(m, d)| m - d).collect();
    let res_e: Vec<f64> = t.extended.iter().zip(&t.measured).map(|(m, d)| m - d).collect();
    let res_v: Vec<f64> = t.extended.iter().zip(&t.validation).map(|(m, d)| m - d).collect();
    let rmax = res_b.iter().chain(&res_e).chain(&res_v).fold(1e-3_f64, |a, &b| a.max(b.abs()));
    let mut c = ChartBuilder::on(&bottom)
        .caption("residual model − measured", ("sans-serif", 16))
        .margin(10)
        .x_label_area_size(35)
        .y_label_area_size(55)
        .build_cartesian_2d(x0..x1, -rmax * 1.1..rmax * 1.1)
        .map_err(|e| err(&e))?;
    c.configure_mesh().x_desc("crank angle [° ATDC]").y_desc("Δp [bar]").draw().map_err(|e| err(&e))?;
    let grey = RGBColor(150, 150, 150);
    let series: [(&str, &Vec<f64>, RGBColor); 3] = [
        ("base − fit data", &res_b, RED),
        ("extended − fit data", &res_e, BLUE),
        ("extended − validation data", &res_v, grey),
    ];
    for (name, y, col) in series {
        c.draw_series(LineSeries::new(t.theta_deg.iter().copied().zip(y.iter().copied()), col.stroke_width(1)))
            .map_err(|e| err(&e))?
            .label(name)
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], col.stroke_width(2)));
    }
    c.configure_series_labels().border_style(BLACK).background_style(WHITE).draw().map_err(|e| err(&e))?;
    root.present().map_err(|e| err(&e))?;
    Ok(())
}
