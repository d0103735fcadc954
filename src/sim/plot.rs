//! Plots of study results (SVG, plotters).

use super::study::StudyRow;
use plotters::prelude::*;
use std::path::Path;

/// Work-precision plot: per-cycle speed error against `x` (wall time or rhs evaluations),
/// log–log, one line per method. Rows with a failed run or zero error are left out.
pub fn work_precision_svg(rows: &[StudyRow], x_is_wall_time: bool, path: &Path) -> Result<(), String> {
    let x_of = |r: &StudyRow| if x_is_wall_time { r.wall_time_s } else { r.rhs_evals as f64 };
    let pts: Vec<(&StudyRow, f64, f64)> = rows
        .iter()
        .filter(|r| r.error.is_none() && r.errors.speed_rpm > 0.0 && x_of(r) > 0.0)
        .map(|r| (r, x_of(r), r.errors.speed_rpm))
        .collect();
    if pts.is_empty() {
        return Err("no successful run to plot".into());
    }
    let (mut x0, mut x1, mut y0, mut y1) = (f64::INFINITY, 0.0_f64, f64::INFINITY, 0.0_f64);
    for (_, x, y) in &pts {
        x0 = x0.min(*x);
        x1 = x1.max(*x);
        y0 = y0.min(*y);
        y1 = y1.max(*y);
    }
    crate::figures::register_fonts();
    let root = SVGBackend::new(path, (800, 560)).into_drawing_area();
    let err = |e: &dyn std::fmt::Display| e.to_string();
    root.fill(&WHITE).map_err(|e| err(&e))?;
    let xlabel = if x_is_wall_time { "wall time [s]" } else { "right-hand-side evaluations" };
    let mut chart = ChartBuilder::on(&root)
        .caption("work-precision: per-cycle speed error against cost", ("sans-serif", 18))
        .margin(12)
        .x_label_area_size(45)
        .y_label_area_size(70)
        .build_cartesian_2d((x0 / 1.5..x1 * 1.5).log_scale(), (y0 / 3.0..y1 * 3.0).log_scale())
        .map_err(|e| err(&e))?;
    chart.configure_mesh().x_desc(xlabel).y_desc("max per-cycle speed error [rpm]").draw().map_err(|e| err(&e))?;
    let mut methods: Vec<&str> = pts.iter().map(|p| p.0.case.method.name()).collect();
    methods.dedup();
    for (i, m) in methods.iter().enumerate() {
        let color = Palette99::pick(i).to_rgba();
        let line: Vec<(f64, f64)> = pts.iter().filter(|p| p.0.case.method.name() == *m).map(|p| (p.1, p.2)).collect();
        chart
            .draw_series(LineSeries::new(line.clone(), color.stroke_width(2)))
            .map_err(|e| err(&e))?
            .label(*m)
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2)));
        chart.draw_series(line.iter().map(|p| Circle::new(*p, 3, color.filled()))).map_err(|e| err(&e))?;
    }
    chart.configure_series_labels().border_style(BLACK).background_style(WHITE).draw().map_err(|e| err(&e))?;
    root.present().map_err(|e| err(&e))?;
    Ok(())
}
