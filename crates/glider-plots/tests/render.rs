//! Rendering whole specs: determinism, the PNGs' sizes, what is drawn for missing values, and
//! the errors a bad spec gets.

use glider_plots::{render, render_json, PlotSpec};
use serde_json::{json, Value};

const EXAMPLE: &str = include_str!("data/example_spec.json");

fn png_size(png: &[u8]) -> (u32, u32) {
    assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n", "not a PNG signature");
    assert_eq!(&png[12..16], b"IHDR");
    let w = u32::from_be_bytes(png[16..20].try_into().unwrap());
    let h = u32::from_be_bytes(png[20..24].try_into().unwrap());
    (w, h)
}

/// Decoded RGB pixels.
fn decode(png: &[u8]) -> (u32, u32, Vec<u8>) {
    let decoder = png::Decoder::new(std::io::Cursor::new(png));
    let mut reader = decoder.read_info().unwrap();
    let mut buf = vec![0; reader.output_buffer_size().unwrap()];
    let info = reader.next_frame(&mut buf).unwrap();
    assert_eq!(info.color_type, png::ColorType::Rgb);
    buf.truncate(info.buffer_size());
    (info.width, info.height, buf)
}

fn pixel(img: &(u32, u32, Vec<u8>), x: u32, y: u32) -> [u8; 3] {
    let i = ((y * img.0 + x) * 3) as usize;
    [img.2[i], img.2[i + 1], img.2[i + 2]]
}

fn bars(values: Value) -> Value {
    let n = values.as_array().unwrap().len();
    json!({"kind": "bars", "name": "b.png", "size_in": [4.0, 3.0], "title": "t", "ylabel": "y",
           "ticks": vec!["a"; n], "values": values, "colors": vec![[31, 119, 180]; n],
           "value_labels": vec![Value::Null; n], "hline": null, "log_y": false})
}

fn panel(lines: Value) -> Value {
    json!({"title": "p", "xlabel": "x", "ylabel": "y", "invert_y": false, "ylim": null,
           "band": null, "hline": null, "lines": lines, "markers": [], "annotations": []})
}

fn panels_fig(name: &str, panels: Value) -> Value {
    json!({"kind": "panels", "name": name, "size_in": [6.0, 4.0], "suptitle": "s", "rows": 1,
           "cols": 2, "panels": panels, "legend": [], "legend_cols": 1})
}

fn spec(figures: Value) -> String {
    json!({"dpi": 90, "figures": figures}).to_string()
}

fn err(spec_json: &str) -> String {
    render_json(spec_json).unwrap_err().to_string()
}

#[test]
fn the_example_renders_the_same_bytes_every_time() {
    let a = render_json(EXAMPLE).unwrap();
    // again, on one thread instead of many
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    let c = pool.install(|| render_json(EXAMPLE).unwrap());
    assert_eq!(a, c);
    // a figure drawn alone is the one drawn among others
    let parsed: PlotSpec = serde_json::from_str(EXAMPLE).unwrap();
    let alone = PlotSpec {
        dpi: parsed.dpi,
        figures: vec![parsed.figures[3].clone()],
    };
    assert_eq!(render(&alone).unwrap()[0], a[3]);
}

#[test]
fn pngs_are_named_in_order_and_sized_from_size_in_and_dpi() {
    let parsed: PlotSpec = serde_json::from_str(EXAMPLE).unwrap();
    let out = render(&parsed).unwrap();
    assert_eq!(out.len(), parsed.figures.len());
    for ((name, png), fig) in out.iter().zip(&parsed.figures) {
        assert_eq!(name, fig.name());
        let [w, h] = fig.size_in();
        let expect = ((w * 90.0).round() as u32, (h * 90.0).round() as u32);
        assert_eq!(png_size(png), expect, "{name}");
    }
    let names: Vec<&str> = out.iter().map(|(n, _)| n.as_str()).collect();
    assert_eq!(names[0], "score.png");
    assert!(names.contains(&"depth_traces.png") && names.contains(&"error_traces.png"));
    // the real figures' sizes: 7.4 x 3.8 in and 12 x 10.5 in at 90 dpi
    assert_eq!(png_size(&out[0].1), (666, 342));
    let depth = out.iter().find(|(n, _)| n == "depth_traces.png").unwrap();
    assert_eq!(png_size(&depth.1), (1080, 945));
    // another dpi: 4 x 3 in at 100 dpi, and a size that rounds
    let mut s: Value = serde_json::from_str(&spec(json!([bars(json!([1.0]))]))).unwrap();
    s["dpi"] = json!(100);
    s["figures"][0]["size_in"] = json!([4.004, 2.996]);
    let out = render_json(&s.to_string()).unwrap();
    assert_eq!(png_size(&out[0].1), (400, 300));
}

#[test]
fn a_null_bar_is_no_bar() {
    let out = render_json(&spec(json!([bars(json!([null, 2.0, 1.5]))]))).unwrap();
    let img = decode(&out[0].1);
    // axes from x = 90.5 to 346.5 px (4 in wide, 1.0 in left and 0.15 in right margins),
    // bars at 0, 1, 2 over [-0.54, 2.54] (5% margins), their bottom at y = 207.5 (3 in high,
    // 0.7 in bottom margin)
    let x_at = |v: f64| (90.5 + (v + 0.54) / 3.08 * 256.0) as u32;
    let y = 195;
    assert_eq!(
        pixel(&img, x_at(0.0), y),
        [255, 255, 255],
        "a null bar drew something"
    );
    assert_eq!(pixel(&img, x_at(1.0), y), [31, 119, 180]);
    assert_eq!(pixel(&img, x_at(2.0), y), [31, 119, 180]);
}

#[test]
fn non_finite_values_and_empty_data_still_draw() {
    let boxes = json!({"kind": "boxes", "name": "x.png", "size_in": [4.0, 3.0], "title": "t",
                       "ylabel": "y", "ticks": ["empty", "nulls", "ok"],
                       "data": [[], [null, null], [1.0, null, 2.0, 3.0]],
                       "log_y": true, "legend": []});
    let empty_boxes = json!({"kind": "boxes", "name": "y.png", "size_in": [4.0, 3.0],
                             "title": "", "ylabel": "", "ticks": [], "data": [],
                             "log_y": false, "legend": []});
    let line = json!({"x": [0.0, 1.0, null, 3.0, 4.0], "y": [1.0, null, 2.0, 3.0, 1.0],
                      "color": [0, 0, 0], "dash": "dashdot", "width": 2.0});
    let lonely = json!({"x": [null], "y": [null], "color": [0, 0, 0], "dash": "solid",
                        "width": 1.0});
    let figures = json!([
        boxes,
        empty_boxes,
        bars(json!([null, null])),
        panels_fig(
            "p.png",
            json!([panel(json!([line, lonely])), panel(json!([]))])
        ),
    ]);
    let out = render_json(&spec(figures)).unwrap();
    assert_eq!(out.len(), 4);
}

#[test]
fn pythons_nan_and_infinity_are_missing_values() {
    // json.dumps writes float("nan") as NaN: read as null
    let with_null = spec(json!([bars(json!([null, 2.0, null]))]));
    let with_nan = with_null
        .replacen("null", "NaN", 1)
        .replacen("null", "-Infinity", 1);
    assert!(with_nan.contains("NaN") && with_nan.contains("-Infinity"));
    assert_eq!(
        render_json(&with_nan).unwrap(),
        render_json(&with_null).unwrap()
    );
    // where a number is required, a NaN is an error naming the field
    let mut b = bars(json!([1.0]));
    b["size_in"] = json!([4.0, 3.0]);
    let s = spec(json!([b])).replace("[4.0,3.0]", "[NaN,3.0]");
    assert!(s.contains("[NaN,3.0]"), "{s}");
    let e = err(&s);
    assert!(
        e.starts_with("figure 0 (b.png): size_in[0]: invalid type: null, expected f64"),
        "{e}"
    );
}

#[test]
fn extreme_values_do_not_break_the_drawing() {
    let mut log_bars = bars(json!([1e-300, 1e300, 0.0, -5.0]));
    log_bars["log_y"] = json!(true);
    log_bars["value_labels"] = json!(["tiny", "huge", "zero", "negative"]);
    let line = |x: Value, y: Value, w: f64| json!({"x": x, "y": y, "color": [1, 2, 3], "dash": "dotted", "width": w});
    let mut p = panel(json!([
        line(json!([-1e308, 1e308]), json!([1e308, -1e308]), 3.0),
        line(json!([0.0, 1e-9, 2e-9]), json!([5.0, 5.0, 5.0]), 0.001),
        line(json!([0.0, 1.0]), json!([0.0, 100.0]), 100.0),
    ]));
    p["ylim"] = json!([1.0, -1.0]);
    p["markers"] = json!([{"x": 1e300, "y": 0.0, "color": [0, 0, 0]}]);
    p["annotations"] = json!([{"x": 0.5, "y": 0.0, "text": "a\nb", "color": [0, 0, 0],
                              "offset_px": [1e6, -1e6]}]);
    let figures = json!([
        log_bars,
        bars(json!([1e308, -1e308])),
        bars(json!([5.0, 5.0])),
        panels_fig(
            "p.png",
            json!([p, panel(json!([line(json!([3.0]), json!([3.0]), 1.0)]))])
        ),
    ]);
    let out = render_json(&spec(figures)).unwrap();
    assert_eq!(out.len(), 4);
}

#[test]
fn errors_name_the_figure_and_the_field() {
    // x and y of different lengths: figure, panel and line by index
    let line = json!({"x": [1.0, 2.0, 3.0], "y": [1.0, 2.0], "color": [0, 0, 0],
                      "dash": "solid", "width": 1.0});
    let good = json!({"x": [1.0], "y": [1.0], "color": [0, 0, 0], "dash": "solid",
                      "width": 1.0});
    let s = spec(json!([
        bars(json!([1.0])),
        panels_fig(
            "cost_x.png",
            json!([panel(json!([])), panel(json!([good, line]))])
        )
    ]));
    assert_eq!(
        err(&s),
        "figure 1 (cost_x.png): panel 1: line 1: x and y have different lengths (3, 2)"
    );

    // an unknown field, with its path
    let mut bad = good.clone();
    bad["colour"] = json!([0, 0, 0]);
    let s = spec(json!([panels_fig(
        "d.png",
        json!([panel(json!([good, bad]))])
    )]));
    let e = err(&s);
    assert!(e.starts_with(
        "figure 0 (d.png): panels[0].lines[1].colour: unknown field `colour`, expected one of `x`"
    ), "{e}");

    // a wrong type, with its path
    let mut bad = good.clone();
    bad["color"] = json!([0, 0]);
    let s = spec(json!([
        bars(json!([1.0])),
        panels_fig("e.png", json!([panel(json!([bad]))]))
    ]));
    let e = err(&s);
    assert!(
        e.starts_with("figure 1 (e.png): panels[0].lines[0].color: invalid length 2"),
        "{e}"
    );

    // a colour component out of range
    let mut b = bars(json!([1.0]));
    b["colors"] = json!([[0, 300, 0]]);
    let e = err(&spec(json!([b])));
    assert!(
        e.starts_with("figure 0 (b.png): colors[0][1]: invalid value: integer `300`"),
        "{e}"
    );

    // an unknown kind lists the valid ones
    let mut b = bars(json!([1.0]));
    b["kind"] = json!("bar");
    assert_eq!(
        err(&spec(json!([b]))),
        "figure 0 (b.png): unknown kind \"bar\" (valid kinds: bars, boxes, panels)"
    );
    let mut b = bars(json!([1.0]));
    b.as_object_mut().unwrap().remove("kind");
    assert_eq!(
        err(&spec(json!([b]))),
        "figure 0 (b.png): missing field `kind` (valid kinds: bars, boxes, panels)"
    );

    // a missing field
    let mut b = bars(json!([1.0]));
    b.as_object_mut().unwrap().remove("log_y");
    assert_eq!(
        err(&spec(json!([b]))),
        "figure 0 (b.png): missing field `log_y`"
    );

    // one value per bar
    let mut b = bars(json!([1.0, 2.0]));
    b["colors"] = json!([[0, 0, 0]]);
    assert_eq!(
        err(&spec(json!([b]))),
        "figure 0 (b.png): colors has 1 entries but ticks has 2 (one per bar)"
    );

    // the top level
    let e = err(r#"{"dpi": 90, "figures": [], "dpl": 3}"#);
    assert!(
        e.starts_with("spec: unknown field `dpl`, expected `dpi` or `figures`"),
        "{e}"
    );
    let e = err(r#"{"dpi": -1, "figures": []}"#);
    assert_eq!(e, "spec: dpi must be a number in (0, 2400], got -1");
    let e = err("{\"dpi\": 90, \"figures\": [");
    assert!(
        e.starts_with("spec: invalid JSON: EOF while parsing"),
        "{e}"
    );

    // too big
    let mut b = bars(json!([1.0]));
    b["size_in"] = json!([1000.0, 3.0]);
    let e = err(&spec(json!([b])));
    assert!(
        e.starts_with("figure 0 (b.png): size_in: width must be"),
        "{e}"
    );

    // too many panels for the grid
    let s = spec(json!([panels_fig(
        "g.png",
        json!([panel(json!([])), panel(json!([])), panel(json!([]))])
    )]));
    assert_eq!(
        err(&s),
        "figure 0 (g.png): 3 panels do not fit in rows 1 x cols 2"
    );
}

#[test]
fn the_spec_round_trips_through_serde() {
    let parsed: PlotSpec = serde_json::from_str(EXAMPLE).unwrap();
    let again: PlotSpec = serde_json::from_str(&serde_json::to_string(&parsed).unwrap()).unwrap();
    // NaN (null) points compare unequal: compare the JSON
    assert_eq!(
        serde_json::to_value(&parsed).unwrap(),
        serde_json::to_value(&again).unwrap()
    );
}
