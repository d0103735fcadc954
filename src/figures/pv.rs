//! Cylinder 1's p–V diagram for the first and the last complete transient cycle, log–log
//! (polytropic compression and expansion are straight lines there, gas exchange visible)
//! and linear (the loop area is the indicated work), from `traces.csv`.

use super::{BLUE, Figure, FigureError, RED, Table, msg, padded_range, tick};
use crate::physics::kinematics::CrankGeometry;
use plotters::coord::Shift;
use plotters::coord::ranged1d::ValueFormatter;
use plotters::prelude::*;

/// A cycle of the traces: samples from 180 °CA before cylinder 1's firing TDC onwards.
#[derive(Debug, Clone)]
pub struct PvCycle {
    /// Cycle number (0 = first transient cycle).
    pub cycle: i64,
    /// Main-chamber volume \[m³\].
    pub v_m3: Vec<f64>,
    /// Main-chamber pressure \[bar\].
    pub p_bar: Vec<f64>,
}

/// Data of the p–V figure.
#[derive(Debug, Clone)]
pub struct PvFigure {
    /// First and last complete cycle (one entry if the traces hold one cycle).
    pub cycles: Vec<PvCycle>,
}

/// Samples a complete cycle has at least (the traces are every 1 °CA, 720 a cycle; a
/// boundary sample may fall on either side).
const MIN_SAMPLES: usize = 715;

impl PvFigure {
    /// From `traces.csv` (`crank_deg`, `p_cyl1_bar`) and the model's geometry. `crank_deg`
    /// is 0 at cylinder 1's firing TDC of the first cycle and cycles start at its intake BDC
    /// (−180 °CA), so the crank angle is cylinder 1's own. `p_cyl1_bar` is the main-chamber
    /// pressure, so the volume is the main chamber's: V(θ) − V_prechamber (0 for DI).
    pub fn from_table(t: &Table, geom: &CrankGeometry, v_prechamber_m3: f64) -> Result<Self, FigureError> {
        let deg = t.column("crank_deg")?;
        let p = t.column("p_cyl1_bar")?;
        let mut cycles: Vec<PvCycle> = Vec::new();
        for (d, p) in deg.iter().zip(&p) {
            if !(d.is_finite() && p.is_finite()) {
                continue;
            }
            let k = ((d + 180.0) / 720.0).floor() as i64;
            if cycles.last().is_none_or(|c| c.cycle != k) {
                cycles.push(PvCycle { cycle: k, v_m3: Vec::new(), p_bar: Vec::new() });
            }
            let c = cycles.last_mut().expect("pushed above");
            c.v_m3.push(geom.volume(d.to_radians()) - v_prechamber_m3);
            c.p_bar.push(*p);
        }
        cycles.retain(|c| c.p_bar.len() >= MIN_SAMPLES);
        if cycles.is_empty() {
            return Err(FigureError::Csv {
                file: t.file.clone(),
                message: format!("no complete cycle ({MIN_SAMPLES} or more 1 °CA samples) to draw a p–V diagram from"),
            });
        }
        let last = cycles.len() - 1;
        let keep = if last == 0 { vec![cycles.swap_remove(0)] } else { vec![cycles[0].clone(), cycles[last].clone()] };
        Ok(Self { cycles: keep })
    }
}

impl Figure for PvFigure {
    fn size(&self) -> (u32, u32) {
        (1200, 560)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String> {
        root.fill(&WHITE).map_err(msg)?;
        let names: Vec<String> = self.cycles.iter().map(|c| format!("cycle {}", c.cycle)).collect();
        let title = format!("cylinder 1 p–V diagram, first and last transient cycle ({})", names.join(", "));
        let body = root.titled(&title, ("sans-serif", 20)).map_err(msg)?;
        let halves = body.split_evenly((1, 2));
        let v_dm3: Vec<Vec<f64>> = self.cycles.iter().map(|c| c.v_m3.iter().map(|v| v * 1e3).collect()).collect();
        let (v0, v1) = padded_range(v_dm3.iter().flatten());
        let (p0, p1) = padded_range(self.cycles.iter().flat_map(|c| c.p_bar.iter()));
        let vmin = v_dm3.iter().flatten().copied().fold(f64::INFINITY, f64::min);
        let pmin = self.cycles.iter().flat_map(|c| c.p_bar.iter()).copied().fold(f64::INFINITY, f64::min);
        let pmax = self.cycles.iter().flat_map(|c| c.p_bar.iter()).copied().fold(0.0, f64::max);
        // Per cycle: its (V, p) points and legend name. The log–log panel drops p ≤ 0.
        let loops: Vec<(Vec<(f64, f64)>, &String)> = v_dm3
            .iter()
            .zip(&self.cycles)
            .zip(&names)
            .map(|((v, c), name)| (v.iter().copied().zip(c.p_bar.iter().copied()).collect(), name))
            .collect();
        let positive: Vec<(Vec<(f64, f64)>, &String)> =
            loops.iter().map(|(pts, name)| (pts.iter().copied().filter(|(_, p)| *p > 0.0).collect(), *name)).collect();
        let log_log = ChartBuilder::on(&halves[0])
            .caption("log–log", ("sans-serif", 16))
            .margin(12)
            .x_label_area_size(45)
            .y_label_area_size(60)
            .build_cartesian_2d((vmin * 0.9..v1.max(vmin * 1.1)).log_scale(), (pmin * 0.8..pmax * 1.3).log_scale())
            .map_err(msg)?;
        draw_loops(log_log, &positive)?;
        let linear = ChartBuilder::on(&halves[1])
            .caption("linear", ("sans-serif", 16))
            .margin(12)
            .x_label_area_size(45)
            .y_label_area_size(60)
            .build_cartesian_2d(v0.min(0.0)..v1, p0.min(0.0)..p1)
            .map_err(msg)?;
        draw_loops(linear, &loops)?;
        Ok(())
    }
}

/// One panel of the p–V figure: axes, mesh and legend, and each cycle's loop (blue, then
/// red) on whatever axis scales `chart` was built with (log–log or linear).
fn draw_loops<'a, DB, X, Y>(
    mut chart: ChartContext<'a, DB, Cartesian2d<X, Y>>,
    loops: &[(Vec<(f64, f64)>, &String)],
) -> Result<(), String>
where
    DB: DrawingBackend + 'a,
    X: Ranged<ValueType = f64> + ValueFormatter<f64>,
    Y: Ranged<ValueType = f64> + ValueFormatter<f64>,
{
    chart
        .configure_mesh()
        .x_desc("cylinder 1 volume [dm³]")
        .y_desc("cylinder pressure [bar]")
        .label_style(("sans-serif", 13))
        .axis_desc_style(("sans-serif", 15))
        .x_label_formatter(&tick)
        .y_label_formatter(&tick)
        .light_line_style(WHITE.mix(0.0))
        .draw()
        .map_err(msg)?;
    for (i, (pts, name)) in loops.iter().enumerate() {
        let col = [BLUE, RED][i % 2];
        chart
            .draw_series(LineSeries::new(pts.iter().copied(), col.stroke_width(2)))
            .map_err(msg)?
            .label(name.as_str())
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], col.stroke_width(2)));
    }
    chart
        .configure_series_labels()
        .label_font(("sans-serif", 14))
        .border_style(BLACK)
        .background_style(WHITE)
        .draw()
        .map_err(msg)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn traces(n_cycles: usize) -> String {
        let mut s = String::from("t_s,crank_deg,p_cyl1_bar\n");
        for i in 0..(720 * n_cycles + 100) {
            let d = -180.0 + i as f64;
            let _ = std::fmt::Write::write_fmt(&mut s, format_args!("{},{d},{}\n", i as f64 * 1e-4, 1.0 + i as f64));
        }
        s
    }

    #[test]
    fn takes_the_first_and_last_complete_cycle_with_main_chamber_volume() {
        let g = CrankGeometry::new(0.140, 0.180, 0.350, 17.7);
        let t = Table::parse(&traces(3), "traces.csv").unwrap();
        let f = PvFigure::from_table(&t, &g, 1e-5).unwrap();
        assert_eq!(f.cycles.iter().map(|c| c.cycle).collect::<Vec<_>>(), vec![0, 2]);
        // Sample 180 of cycle 0 is firing TDC: clearance volume less the prechamber.
        assert!((f.cycles[0].v_m3[180] - (g.v_clearance - 1e-5)).abs() < 1e-12);
        assert!((f.cycles[0].v_m3[0] - (g.v_clearance + g.swept_volume() - 1e-5)).abs() < 1e-12);
    }

    #[test]
    fn too_short_traces_are_an_error_naming_the_file() {
        let g = CrankGeometry::new(0.140, 0.180, 0.350, 17.7);
        let t = Table::parse("crank_deg,p_cyl1_bar\n-180,1\n-179,1\n", "x/traces.csv").unwrap();
        let e = PvFigure::from_table(&t, &g, 0.0).unwrap_err().to_string();
        assert!(e.contains("x/traces.csv") && e.contains("complete cycle"), "{e}");
        let t = Table::parse("crank_deg\n-180\n", "x/traces.csv").unwrap();
        assert!(PvFigure::from_table(&t, &g, 0.0).unwrap_err().to_string().contains("`p_cyl1_bar`"));
    }
}
