//! The heat-release figure of `dieselsim heat-release`: pressure and the net, wall and gross
//! release rates against crank angle (top), and the cumulative releases with CA10/50/90
//! (bottom), over the analysis window.

use super::{BLUE, Figure, GREEN, GREY, RED, msg, padded_range};
use crate::pressure::heat_release::{HeatReleaseSummary, HeatReleaseTrace};
use plotters::coord::Shift;
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;

/// Data of the heat-release figure.
#[derive(Debug, Clone)]
pub struct HeatReleaseFigure {
    /// Title (the measured file and the corrections).
    pub title: String,
    /// The analysed trace.
    pub trace: HeatReleaseTrace,
    /// Its summary (the CA markers are drawn when `fired`).
    pub summary: HeatReleaseSummary,
    /// Whether to mark CA10/50/90 (a motored trace has no burn).
    pub fired: bool,
}

impl Figure for HeatReleaseFigure {
    fn size(&self) -> (u32, u32) {
        (1000, 820)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String> {
        let t = &self.trace;
        if t.theta_deg.len() < 2 {
            return Err("the heat-release trace has fewer than 2 points".into());
        }
        root.fill(&WHITE).map_err(msg)?;
        let body = root.titled(&self.title, ("sans-serif", 18)).map_err(msg)?;
        let (top, bottom) = body.split_vertically(400);
        let (x0, x1) = (t.theta_deg[0], t.theta_deg[t.theta_deg.len() - 1]);
        let (r0, r1) = padded_range(t.net_j_per_deg.iter().chain(&t.gross_j_per_deg).chain(&t.wall_j_per_deg));
        let pmax = t.p_bar.iter().copied().fold(0.0_f64, f64::max) * 1.05;
        let mut c = ChartBuilder::on(&top)
            .caption("release rates (left) and pressure (right, grey)", ("sans-serif", 15))
            .margin(10)
            .x_label_area_size(35)
            .y_label_area_size(60)
            .right_y_label_area_size(55)
            .build_cartesian_2d(x0..x1, r0..r1)
            .map_err(msg)?
            .set_secondary_coord(x0..x1, 0.0..pmax.max(1.0));
        c.configure_mesh().x_desc("crank angle [° ATDC]").y_desc("rate [J/°]").draw().map_err(msg)?;
        c.configure_secondary_axes().y_desc("p [bar]").draw().map_err(msg)?;
        c.draw_secondary_series(LineSeries::new(
            t.theta_deg.iter().copied().zip(t.p_bar.iter().copied()),
            GREY.stroke_width(1),
        ))
        .map_err(msg)?
        .label("pressure")
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], GREY.stroke_width(2)));
        let rates: [(&str, &Vec<f64>, RGBColor); 3] = [
            ("net", &t.net_j_per_deg, BLUE),
            ("wall (Woschni)", &t.wall_j_per_deg, GREEN),
            ("gross", &t.gross_j_per_deg, RED),
        ];
        draw_lines(&mut c, &t.theta_deg, &rates)?;
        c.configure_series_labels().border_style(BLACK).background_style(WHITE).draw().map_err(msg)?;
        let (q0, q1) = padded_range(t.net_cum_j.iter().chain(&t.gross_cum_j));
        let mut c = ChartBuilder::on(&bottom)
            .caption("cumulative release", ("sans-serif", 15))
            .margin(10)
            // The top panel's right axis takes 55 px: the same space keeps the x axes aligned.
            .margin_right(65)
            .x_label_area_size(35)
            .y_label_area_size(60)
            .build_cartesian_2d(x0..x1, q0..q1)
            .map_err(msg)?;
        c.configure_mesh().x_desc("crank angle [° ATDC]").y_desc("Q [J]").draw().map_err(msg)?;
        draw_lines(&mut c, &t.theta_deg, &[("net", &t.net_cum_j, BLUE), ("gross", &t.gross_cum_j, RED)])?;
        if self.fired {
            let s = &self.summary;
            // Labels at staggered heights: CA10 and CA50 are often a few degrees apart.
            for (k, (name, ca)) in
                [("CA10", s.ca10_deg), ("CA50", s.ca50_deg), ("CA90", s.ca90_deg)].into_iter().enumerate()
            {
                if ca.is_finite() && ca > x0 && ca < x1 {
                    c.draw_series(std::iter::once(PathElement::new(vec![(ca, q0), (ca, q1)], BLACK.stroke_width(1))))
                        .map_err(msg)?;
                    c.draw_series(std::iter::once(Text::new(
                        format!("{name} {ca:.1}°"),
                        (ca + 0.005 * (x1 - x0), q1 - (0.08 + 0.08 * k as f64) * (q1 - q0)),
                        ("sans-serif", 13),
                    )))
                    .map_err(msg)?;
                }
            }
        }
        c.configure_series_labels()
            .position(SeriesLabelPosition::UpperLeft)
            .border_style(BLACK)
            .background_style(WHITE)
            .draw()
            .map_err(msg)?;
        Ok(())
    }
}

/// Draw each `(name, y, colour)` of `lines` against `theta` as a 2 px line with its legend
/// entry.
fn draw_lines<DB: DrawingBackend>(
    c: &mut ChartContext<'_, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>,
    theta: &[f64],
    lines: &[(&str, &Vec<f64>, RGBColor)],
) -> Result<(), String> {
    for &(name, y, col) in lines {
        c.draw_series(LineSeries::new(theta.iter().copied().zip(y.iter().copied()), col.stroke_width(2)))
            .map_err(msg)?
            .label(name)
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], col.stroke_width(2)));
    }
    Ok(())
}
