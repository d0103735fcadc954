//! `dieselsim plot`: figures from a real (short) run's output directory, and clear errors
//! for damaged inputs. Release mode (`cargo test --release --test figures`).

mod common;

use dieselsim::config;
use dieselsim::figures::{FigureError, plot_run};
use dieselsim::sim::{Simulation, output};
use std::path::{Path, PathBuf};

fn temp_dir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("dieselsim_figures_{tag}_{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).expect("temp dir");
    d
}

/// Width and height from a PNG's IHDR chunk, after checking the signature.
fn png_size(path: &Path) -> (u32, u32) {
    let b = std::fs::read(path).expect("png readable");
    assert_eq!(&b[..8], b"\x89PNG\r\n\x1a\n", "{} has no PNG signature", path.display());
    assert_eq!(&b[12..16], b"IHDR");
    let be = |i: usize| u32::from_be_bytes([b[i], b[i + 1], b[i + 2], b[i + 3]]);
    (be(16), be(20))
}

#[test]
fn plot_makes_every_figure_from_a_short_run_with_traces() {
    let model_path = common::repo_file("models/mwm_tbrhs518s.json");
    let m = config::load_model(&model_path).expect("model loads");
    let mut s = config::load_scenario(&common::repo_file("scenarios/load_10_75_1180rpm.json")).expect("scenario");
    s.duration_s = 0.5; // four cycles after the load step at 0.2 s
    let mut sim = Simulation::new(&m, &s, Some(&common::repo_file("models"))).expect("simulation builds");
    sim.traces = true;
    let r = sim.run();
    assert!(r.error.is_none(), "{:?}", r.error);
    let dir = temp_dir("run");
    output::write_outputs(&dir, &sim, &r).expect("outputs written");

    // The compressor columns come last and hold a plausible operating point every cycle.
    let csv = std::fs::read_to_string(dir.join("cycles.csv")).unwrap();
    let header = csv.lines().next().unwrap();
    assert!(header.starts_with("cycle,t_s,speed_rpm,rack_pct,boost_bar,tc_speed_rpm,imep_bar"));
    assert!(header.ends_with(",friction_torque_nm,energy_rel_error,compressor_flow_kg_s,compressor_pr"), "{header}");
    for c in &r.cycles {
        assert!(c.compressor_flow_kg_s > 0.05 && c.compressor_flow_kg_s < 1.0, "{}", c.compressor_flow_kg_s);
        assert!(c.compressor_pr > 1.0 && c.compressor_pr < 3.0, "{}", c.compressor_pr);
    }

    let rep = plot_run(&dir, Some(&model_path)).expect("figures made");
    println!("cycles {}; notes {:?}", r.cycles.len(), rep.notes);
    assert!(rep.notes.is_empty(), "{:?}", rep.notes);
    assert_eq!(rep.written.len(), 6);
    let expect = [
        (
            "transient",
            (900, 1500),
            &[
                "speed [rpm]",
                "rack [%]",
                "boost [bar]",
                "turbocharger speed [rpm]",
                "max. cylinder pressure [bar]",
                "smoke [BSN]",
                "engine cycle",
            ][..],
        ),
        ("pv", (1200, 560), &["cylinder 1 volume [dm³]", "cylinder pressure [bar]", "log–log", "cycle 0"][..]),
        (
            "compressor_map",
            (900, 700),
            &["corrected mass flow [kg/s]", "pressure ratio [-]", "surge line", "15 krpm"][..],
        ),
    ];
    for (stem, size, labels) in expect {
        let png = dir.join(format!("{stem}.png"));
        let svg = dir.join(format!("{stem}.svg"));
        let (np, ns) = (std::fs::metadata(&png).unwrap().len(), std::fs::metadata(&svg).unwrap().len());
        println!("{stem}: png {np} bytes, svg {ns} bytes");
        assert!(np > 20_000 && ns > 10_000, "{stem}: png {np} bytes, svg {ns} bytes");
        assert_eq!(png_size(&png), size, "{stem}.png size");
        let text = std::fs::read_to_string(&svg).unwrap();
        assert!(text.starts_with("<svg") || text.contains("<svg"), "{stem}.svg is not SVG");
        for l in labels {
            assert!(text.contains(l), "{stem}.svg lacks the label {l:?}");
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// A small valid `cycles.csv` (two cycles, two cylinders) with `edit` applied to its text.
fn synthetic_cycles(dir: &Path, edit: impl Fn(String) -> String) {
    let text = "cycle,speed_rpm,rack_pct,boost_bar,tc_speed_rpm,smoke_bsn,pmax_bar_cyl1,pmax_bar_cyl2,compressor_flow_kg_s,compressor_pr\n\
                0,1180,30,1.06,17000,0.1,70,72,0.15,1.08\n\
                1,1170,45,1.08,19000,0.6,80,83,0.17,1.12\n";
    std::fs::write(dir.join("cycles.csv"), edit(text.to_string())).unwrap();
}

#[test]
fn damaged_inputs_give_errors_naming_the_file_and_column_and_missing_traces_only_a_note() {
    let dir = temp_dir("bad");
    // Valid, no traces.csv: the p–V diagram is skipped with a note, the rest is drawn.
    synthetic_cycles(&dir, |t| t);
    let rep = plot_run(&dir, None).expect("plots without traces");
    println!("notes: {:?}", rep.notes);
    assert_eq!(rep.written.len(), 4);
    assert!(rep.notes.iter().any(|n| n.contains("traces.csv") && n.contains("--traces")), "{:?}", rep.notes);

    // A column missing from the header.
    synthetic_cycles(&dir, |t| t.replacen("boost_bar", "boost", 1));
    let e = plot_run(&dir, None).unwrap_err();
    println!("{e}");
    assert!(matches!(&e, FigureError::Column { column, .. } if column == "boost_bar"), "{e:?}");
    assert!(e.to_string().contains("cycles.csv") && e.to_string().contains("`boost_bar`"), "{e}");

    // A value that is not a number.
    synthetic_cycles(&dir, |t| t.replacen(",45,", ",forty,", 1));
    let e = plot_run(&dir, None).unwrap_err().to_string();
    println!("{e}");
    assert!(e.contains("cycles.csv") && e.contains("`rack_pct`") && e.contains("forty"), "{e}");

    // A row cut short.
    synthetic_cycles(&dir, |t| t.trim_end().rsplit_once(',').unwrap().0.to_string() + "\n");
    let e = plot_run(&dir, None).unwrap_err().to_string();
    println!("{e}");
    assert!(e.contains("cycles.csv") && e.contains("line 3"), "{e}");

    // No cycles.csv at all.
    std::fs::remove_file(dir.join("cycles.csv")).unwrap();
    let e = plot_run(&dir, None).unwrap_err().to_string();
    println!("{e}");
    assert!(e.contains("cycles.csv") && e.contains("cannot read"), "{e}");

    // A run of another model: the embedded model's geometry and map would be wrong.
    synthetic_cycles(&dir, |t| t);
    std::fs::write(dir.join("summary.json"), r#"{"model": "some other engine"}"#).unwrap();
    let e = plot_run(&dir, None).unwrap_err().to_string();
    println!("{e}");
    assert!(e.contains("some other engine") && e.contains("--model"), "{e}");
    let _ = std::fs::remove_dir_all(&dir);
}
