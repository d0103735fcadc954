//! The transient's history against engine cycle, stacked as in the source papers' figures:
//! speed, rack, boost, turbocharger speed, peak cylinder pressure, smoke (`cycles.csv`).

use super::{BLUE, Figure, FigureError, RED, Table, msg, padded_range, tick};
use plotters::coord::Shift;
use plotters::prelude::*;

/// One stacked panel: a quantity per cycle, with its axis label.
#[derive(Debug, Clone)]
struct Panel {
    label: &'static str,
    values: Vec<f64>,
}

/// Data of the transient figure.
#[derive(Debug, Clone)]
pub struct Transient {
    title: String,
    cycle: Vec<f64>,
    panels: Vec<Panel>,
    /// Peak pressure per cylinder \[bar\], drawn as cylinder 1 plus the range over cylinders
    /// (six crossing lines in one panel cannot be told apart).
    pmax_bar: Vec<Vec<f64>>,
    smoke_bsn: Vec<f64>,
}

impl Transient {
    /// Reads the columns from a `cycles.csv` table; errors name the missing or bad column.
    pub fn from_table(t: &Table, title: &str) -> Result<Self, FigureError> {
        let panel = |label, col| -> Result<Panel, FigureError> { Ok(Panel { label, values: t.column(col)? }) };
        Ok(Self {
            title: format!("{title}: transient response"),
            cycle: t.column("cycle")?,
            panels: vec![
                panel("speed [rpm]", "speed_rpm")?,
                panel("rack [%]", "rack_pct")?,
                panel("boost [bar]", "boost_bar")?,
                panel("turbocharger speed [rpm]", "tc_speed_rpm")?,
            ],
            pmax_bar: t.numbered("pmax_bar_cyl")?,
            smoke_bsn: t.column("smoke_bsn")?,
        })
    }
}

const N_PANELS: usize = 6;

impl Figure for Transient {
    fn size(&self) -> (u32, u32) {
        (900, 1500)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String> {
        root.fill(&WHITE).map_err(msg)?;
        let body = root.titled(&self.title, ("sans-serif", 22)).map_err(msg)?;
        let areas = body.split_evenly((N_PANELS, 1));
        let x = padded_range(&self.cycle);
        for (i, p) in self.panels.iter().enumerate() {
            let mut chart = panel_chart(&areas[i], x, padded_range(&p.values), p.label, false)?;
            let pts = points(&self.cycle, &p.values);
            chart.draw_series(LineSeries::new(pts, BLUE.stroke_width(2))).map_err(msg)?;
        }
        // Peak pressure: the band between the lowest and highest cylinder, cylinder 1 on top.
        let n = self.cycle.len();
        let lo: Vec<f64> = (0..n).map(|i| self.pmax_bar.iter().map(|c| c[i]).fold(f64::INFINITY, f64::min)).collect();
        let hi: Vec<f64> =
            (0..n).map(|i| self.pmax_bar.iter().map(|c| c[i]).fold(f64::NEG_INFINITY, f64::max)).collect();
        let label = "max. cylinder pressure [bar]";
        let mut chart = panel_chart(&areas[4], x, padded_range(lo.iter().chain(&hi)), label, false)?;
        let mut band = points(&self.cycle, &hi);
        band.extend(points(&self.cycle, &lo).into_iter().rev());
        let nc = self.pmax_bar.len();
        chart
            .draw_series(std::iter::once(Polygon::new(band, RED.mix(0.2).filled())))
            .map_err(msg)?
            .label(format!("range of cylinders 1–{nc}"))
            .legend(|(x, y)| Rectangle::new([(x, y - 5), (x + 20, y + 5)], RED.mix(0.2).filled()));
        chart
            .draw_series(LineSeries::new(points(&self.cycle, &self.pmax_bar[0]), BLUE.stroke_width(2)))
            .map_err(msg)?
            .label("cylinder 1")
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLUE.stroke_width(2)));
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::LowerRight)
            .label_font(("sans-serif", 13))
            .border_style(BLACK)
            .background_style(WHITE.mix(0.8))
            .draw()
            .map_err(msg)?;
        let mut chart = panel_chart(&areas[5], x, padded_range(&self.smoke_bsn), "smoke [BSN]", true)?;
        chart.draw_series(LineSeries::new(points(&self.cycle, &self.smoke_bsn), BLUE.stroke_width(2))).map_err(msg)?;
        Ok(())
    }
}

type Panel2d<'a, DB> =
    ChartContext<'a, DB, Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>>;

/// One panel's axes; only the bottom one names the shared abscissa.
fn panel_chart<'a, DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    x: (f64, f64),
    y: (f64, f64),
    y_label: &str,
    bottom: bool,
) -> Result<Panel2d<'a, DB>, String> {
    let mut chart = ChartBuilder::on(area)
        .margin_left(10)
        .margin_right(20)
        .margin_top(6)
        .x_label_area_size(if bottom { 45 } else { 25 })
        .y_label_area_size(85)
        .build_cartesian_2d(x.0..x.1, y.0..y.1)
        .map_err(msg)?;
    let mut mesh = chart.configure_mesh();
    mesh.y_desc(y_label)
        .y_labels(5)
        .x_labels(10)
        .label_style(("sans-serif", 13))
        .x_label_formatter(&tick)
        .y_label_formatter(&tick)
        .axis_desc_style(("sans-serif", 15))
        .light_line_style(WHITE.mix(0.0));
    if bottom {
        mesh.x_desc("engine cycle");
    }
    mesh.draw().map_err(msg)?;
    Ok(chart)
}

/// (x, y) pairs with both finite (an `inf` AFR-derived value is left out, not drawn).
fn points(x: &[f64], y: &[f64]) -> Vec<(f64, f64)> {
    x.iter().zip(y).filter(|(a, b)| a.is_finite() && b.is_finite()).map(|(a, b)| (*a, *b)).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_a_cycles_table_and_names_a_missing_column() {
        let head = "cycle,speed_rpm,rack_pct,boost_bar,tc_speed_rpm,smoke_bsn,pmax_bar_cyl1,pmax_bar_cyl2";
        let t =
            Table::parse(&format!("{head}\n0,1180,30,1.06,17000,0.1,70,71\n1,1175,40,1.07,17500,0.5,80,82\n"), "c.csv")
                .unwrap();
        let tr = Transient::from_table(&t, "m").unwrap();
        assert_eq!(tr.pmax_bar.len(), 2);
        assert_eq!(tr.panels[2].values, vec![1.06, 1.07]);
        let t = Table::parse("cycle,speed_rpm\n0,1\n", "c.csv").unwrap();
        let e = Transient::from_table(&t, "m").unwrap_err().to_string();
        assert!(e.contains("c.csv") && e.contains("`rack_pct`"), "{e}");
    }

    #[test]
    fn points_skip_non_finite_values() {
        assert_eq!(points(&[0.0, 1.0, 2.0], &[1.0, f64::INFINITY, 3.0]), vec![(0.0, 1.0), (2.0, 3.0)]);
    }
}
