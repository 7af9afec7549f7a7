//! Render a plot spec (default: tests/data/example_spec.json) into a directory (default:
//! /tmp/glider-plots-out/), timing the rendering on 2 threads and on 1, and of each figure
//! alone.
//!
//! cargo run --release -p glider-plots --example render_example [-- SPEC [OUT_DIR]]

use std::path::PathBuf;
use std::time::Instant;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let spec_path = args.next().map(PathBuf::from).unwrap_or_else(|| {
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/data/example_spec.json")
    });
    let out = PathBuf::from(
        args.next()
            .unwrap_or_else(|| "/tmp/glider-plots-out".to_string()),
    );
    let json = std::fs::read_to_string(&spec_path)?;
    let t = Instant::now();
    let spec = glider_plots::parse_spec(&json)?;
    let parse_s = t.elapsed().as_secs_f64();
    // a first render: font registration and the allocator warmed up
    let pngs = glider_plots::render(&spec)?;
    std::fs::create_dir_all(&out)?;
    for (name, png) in &pngs {
        std::fs::write(out.join(name), png)?;
    }
    println!(
        "{} figures from {} ({} bytes of JSON, parsed in {:.1} ms) written to {}",
        pngs.len(),
        spec_path.display(),
        json.len(),
        parse_s * 1e3,
        out.display()
    );
    const REPEATS: usize = 10;
    for threads in [2, 1] {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()?;
        let mut walls = Vec::with_capacity(REPEATS);
        let cpu0 = cpu_seconds();
        pool.install(|| {
            for _ in 0..REPEATS {
                let t = Instant::now();
                let again = glider_plots::render(&spec).expect("rendered once already");
                walls.push(t.elapsed().as_secs_f64() * 1e3);
                assert_eq!(again, pngs, "the same spec drew different bytes");
            }
        });
        // (the comparisons with the first PNGs are in it too: a few ms)
        let cpu = (cpu_seconds() - cpu0) * 1e3 / REPEATS as f64;
        println!(
            "render, {threads} thread{}: wall {} ms, CPU {cpu:.0} ms per run (all figures, {REPEATS} runs)",
            if threads == 1 { "" } else { "s" },
            min_median(&mut walls),
        );
    }
    let t = Instant::now();
    let _ = glider_plots::render_json(&json)?;
    println!(
        "render_json (parse + render, default pool): {:.1} ms",
        t.elapsed().as_secs_f64() * 1e3
    );
    // each figure alone, on one thread
    for (k, (name, png)) in pngs.iter().enumerate() {
        let one = glider_plots::PlotSpec {
            dpi: spec.dpi,
            figures: vec![spec.figures[k].clone()],
        };
        let mut walls = Vec::with_capacity(REPEATS);
        for _ in 0..REPEATS {
            let t = Instant::now();
            let _ = glider_plots::render(&one)?;
            walls.push(t.elapsed().as_secs_f64() * 1e3);
        }
        println!(
            "  {name}: {} bytes, {} ms",
            png.len(),
            min_median(&mut walls)
        );
    }
    Ok(())
}

/// "min (median)" of some timings.
fn min_median(v: &mut [f64]) -> String {
    v.sort_by(f64::total_cmp);
    format!("{:.1} (median {:.1})", v[0], v[v.len() / 2])
}

/// This process's CPU time (user + system), seconds, from /proc (0 where there is none).
fn cpu_seconds() -> f64 {
    let Ok(stat) = std::fs::read_to_string("/proc/self/stat") else {
        return 0.0;
    };
    // the fields after the command name (which is in parentheses)
    let Some(rest) = stat.rsplit(')').next() else {
        return 0.0;
    };
    let f: Vec<&str> = rest.split_whitespace().collect();
    let ticks = |i: usize| f.get(i).and_then(|v| v.parse::<f64>().ok()).unwrap_or(0.0);
    // utime and stime are fields 14 and 15 of the line: 12 and 13 after the name
    (ticks(11) + ticks(12)) / 100.0
}
