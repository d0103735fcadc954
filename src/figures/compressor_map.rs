//! The compressor map (speed lines and surge line, pressure ratio against corrected mass
//! flow) with the transient's operating trajectory, one point per cycle (`cycles.csv`
//! columns `compressor_flow_kg_s`, `compressor_pr`).

use super::{BLUE, Figure, FigureError, GREEN, GREY, RED, Table, msg, tick};
use crate::engine::Engine;
use plotters::coord::Shift;
use plotters::prelude::*;

/// One speed line in map coordinates.
#[derive(Debug, Clone)]
pub struct SpeedLine {
    /// Corrected speed \[rpm\].
    pub n_corr_rpm: f64,
    /// (corrected mass flow \[kg/s\], pressure ratio \[-\]), surge → choke.
    pub points: Vec<(f64, f64)>,
}

/// Data of the compressor-map figure.
#[derive(Debug, Clone)]
pub struct CompressorMapFigure {
    /// Map name.
    pub name: String,
    /// Speed lines.
    pub lines: Vec<SpeedLine>,
    /// Per-cycle (corrected mass flow \[kg/s\], pressure ratio \[-\]); empty if the run's
    /// `cycles.csv` predates these columns.
    pub trajectory: Vec<(f64, f64)>,
}

impl CompressorMapFigure {
    /// The map as the model uses it (its calibration multipliers applied, like the
    /// recorded flows) and the trajectory from `cycles`.
    pub fn new(engine: &Engine, cycles: &Table) -> Result<Self, FigureError> {
        let comp = &engine.compressor;
        let s = comp.scale();
        let lines = comp
            .map()
            .speed_lines
            .iter()
            .map(|l| SpeedLine {
                n_corr_rpm: l.n_corr_rpm,
                points: l.points.iter().map(|p| (p.mdot_corr_kg_s * s.flow, 1.0 + (p.pr - 1.0) * s.pr)).collect(),
            })
            .collect();
        let trajectory = if cycles.has("compressor_flow_kg_s") || cycles.has("compressor_pr") {
            let m = cycles.column("compressor_flow_kg_s")?;
            let pr = cycles.column("compressor_pr")?;
            m.into_iter().zip(pr).filter(|(a, b)| a.is_finite() && b.is_finite()).collect()
        } else {
            Vec::new()
        };
        Ok(Self { name: comp.map().name.clone(), lines, trajectory })
    }

    /// The surge line: the first (lowest-flow) point of every speed line.
    pub fn surge_line(&self) -> Vec<(f64, f64)> {
        self.lines.iter().filter_map(|l| l.points.first().copied()).collect()
    }
}

impl Figure for CompressorMapFigure {
    fn size(&self) -> (u32, u32) {
        (900, 700)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String> {
        root.fill(&WHITE).map_err(msg)?;
        let all = self.lines.iter().flat_map(|l| l.points.iter()).chain(&self.trajectory);
        let (m_max, pr_max) = all.fold((0.0_f64, 1.0_f64), |(a, b), (m, p)| (a.max(*m), b.max(*p)));
        let title = format!("compressor map: {}, with the transient's operating points", self.name);
        let mut chart = ChartBuilder::on(root)
            .caption(title, ("sans-serif", 20))
            .margin(15)
            .x_label_area_size(50)
            .y_label_area_size(60)
            .build_cartesian_2d(0.0..m_max * 1.12, 1.0..1.0 + (pr_max - 1.0) * 1.08)
            .map_err(msg)?;
        chart
            .configure_mesh()
            .x_desc("corrected mass flow [kg/s]")
            .y_desc("pressure ratio [-]")
            .label_style(("sans-serif", 14))
            .x_label_formatter(&tick)
            .y_label_formatter(&tick)
            .axis_desc_style(("sans-serif", 16))
            .light_line_style(WHITE.mix(0.0))
            .draw()
            .map_err(msg)?;
        for (i, l) in self.lines.iter().enumerate() {
            let s = chart.draw_series(LineSeries::new(l.points.clone(), GREY.stroke_width(1))).map_err(msg)?;
            if i == 0 {
                s.label("speed lines (corrected)")
                    .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], GREY.stroke_width(1)));
            }
            if let Some(&(m, p)) = l.points.last() {
                let text = format!("{:.0} krpm", l.n_corr_rpm / 1000.0);
                chart
                    .draw_series(std::iter::once(Text::new(text, (m, p), ("sans-serif", 12).into_font().color(&GREY))))
                    .map_err(msg)?;
            }
        }
        chart
            .draw_series(DashedLineSeries::new(self.surge_line(), 8, 5, RED.stroke_width(2)))
            .map_err(msg)?
            .label("surge line")
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], RED.stroke_width(2)));
        if let (Some(&first), Some(&last)) = (self.trajectory.first(), self.trajectory.last()) {
            chart
                .draw_series(LineSeries::new(self.trajectory.clone(), BLUE.stroke_width(2)))
                .map_err(msg)?
                .label("transient, one point per cycle")
                .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLUE.stroke_width(2)));
            chart.draw_series(self.trajectory.iter().map(|p| Circle::new(*p, 2, BLUE.filled()))).map_err(msg)?;
            chart
                .draw_series(std::iter::once(Circle::new(first, 6, GREEN.filled())))
                .map_err(msg)?
                .label("first cycle")
                .legend(|(x, y)| Circle::new((x + 10, y), 5, GREEN.filled()));
            chart
                .draw_series(std::iter::once(TriangleMarker::new(last, 8, RED.filled())))
                .map_err(msg)?
                .label("last cycle")
                .legend(|(x, y)| TriangleMarker::new((x + 10, y), 6, RED.filled()));
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperLeft)
            .label_font(("sans-serif", 14))
            .border_style(BLACK)
            .background_style(WHITE)
            .draw()
            .map_err(msg)?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn map_lines_surge_line_and_trajectory() {
        let e = Engine::embedded_for_tests();
        let t = Table::parse("cycle,compressor_flow_kg_s,compressor_pr\n0,0.1,1.05\n1,0.2,1.2\n", "c.csv").unwrap();
        let f = CompressorMapFigure::new(&e, &t).unwrap();
        assert_eq!(f.lines.len(), e.compressor.map().speed_lines.len());
        assert_eq!(f.trajectory, vec![(0.1, 1.05), (0.2, 1.2)]);
        let surge = f.surge_line();
        assert_eq!(surge.len(), f.lines.len());
        // Surge points are the highest-PR points of their lines, rising with speed.
        assert!(surge.windows(2).all(|w| w[1].0 > w[0].0 && w[1].1 > w[0].1));
        // Old runs without the columns: map only. A damaged column: error naming it.
        assert!(
            CompressorMapFigure::new(&e, &Table::parse("cycle\n0\n", "c.csv").unwrap()).unwrap().trajectory.is_empty()
        );
        let bad = Table::parse("cycle,compressor_flow_kg_s\n0,0.1\n", "c.csv").unwrap();
        assert!(CompressorMapFigure::new(&e, &bad).unwrap_err().to_string().contains("`compressor_pr`"));
    }
}
