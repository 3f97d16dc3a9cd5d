//! The SVG plots, read back as XML: the Table 2 bars (24 bars, each cell labelled, our
//! value beside the paper's), the drives' frequency responses on a logarithmic axis in Hz
//! with every curve visible, and in every plot of every kind a legend outside the data's
//! area and no tick that reads "-0". The plots are drawn by the commands that write them
//! (`table2`, `report`, `characteristics`) and, for the identification and diagnosis
//! plots, by their library functions on made-up data.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;

use dbw_ident::data::{Drive, Excitation, Family, Test, VelocitySource};
use dbw_ident::metrics::{Side, TestMetrics};

mod common;
use common::TempDir;

// ---------------------------------------------------------------------------------------
// Reading an SVG
// ---------------------------------------------------------------------------------------

/// An axis-aligned box in the SVG's pixels.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Box2 {
    x0: f64,
    y0: f64,
    x1: f64,
    y1: f64,
}

impl Box2 {
    fn contains(&self, (x, y): (f64, f64), slack: f64) -> bool {
        x >= self.x0 - slack && x <= self.x1 + slack && y >= self.y0 - slack && y <= self.y1 + slack
    }

    fn contains_box(&self, b: &Box2, slack: f64) -> bool {
        self.contains((b.x0, b.y0), slack) && self.contains((b.x1, b.y1), slack)
    }

    fn intersects(&self, b: &Box2) -> bool {
        self.x0 < b.x1 && b.x0 < self.x1 && self.y0 < b.y1 && b.y0 < self.y1
    }

    fn area(&self) -> f64 {
        (self.x1 - self.x0) * (self.y1 - self.y0)
    }

    fn centre_x(&self) -> f64 {
        (self.x0 + self.x1) / 2.0
    }
}

#[derive(Debug, Clone)]
struct Rect {
    b: Box2,
    fill: String,
}

#[derive(Debug, Clone)]
struct Label {
    at: (f64, f64),
    text: String,
    rotated: bool,
}

#[derive(Debug, Clone)]
struct Poly {
    points: Vec<(f64, f64)>,
    stroke: String,
}

impl Poly {
    fn length(&self) -> f64 {
        self.points
            .windows(2)
            .map(|w| (w[1].0 - w[0].0).hypot(w[1].1 - w[0].1))
            .sum()
    }
}

/// What the tests look at in a plot.
#[derive(Debug)]
struct Svg {
    file: String,
    rects: Vec<Rect>,
    texts: Vec<Label>,
    polys: Vec<Poly>,
    dots: Vec<((f64, f64), String)>,
}

fn num(node: roxmltree::Node<'_, '_>, attr: &str, file: &str) -> f64 {
    let v = node
        .attribute(attr)
        .unwrap_or_else(|| panic!("{file}: a <{}> without {attr}", node.tag_name().name()));
    v.parse()
        .unwrap_or_else(|_| panic!("{file}: {attr}=\"{v}\" is not a number"))
}

/// Parses `path` as XML (the test fails when it is not) and collects its shapes.
fn read_svg(path: &Path) -> Svg {
    let file = path.display().to_string();
    let source =
        std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{file} should be written: {e}"));
    let doc = roxmltree::Document::parse(&source)
        .unwrap_or_else(|e| panic!("{file} does not parse as XML: {e}"));
    assert_eq!(doc.root_element().tag_name().name(), "svg", "{file}");
    let mut svg = Svg {
        file: file.clone(),
        rects: Vec::new(),
        texts: Vec::new(),
        polys: Vec::new(),
        dots: Vec::new(),
    };
    for n in doc.descendants().filter(|n| n.is_element()) {
        match n.tag_name().name() {
            "rect" => {
                let (x, y) = (num(n, "x", &file), num(n, "y", &file));
                svg.rects.push(Rect {
                    b: Box2 {
                        x0: x,
                        y0: y,
                        x1: x + num(n, "width", &file),
                        y1: y + num(n, "height", &file),
                    },
                    fill: n.attribute("fill").unwrap_or("").to_string(),
                });
            }
            "text" => svg.texts.push(Label {
                at: (num(n, "x", &file), num(n, "y", &file)),
                text: n.text().unwrap_or("").trim().to_string(),
                rotated: n.attribute("transform").is_some(),
            }),
            "polyline" => {
                let points = n
                    .attribute("points")
                    .unwrap_or("")
                    .split_whitespace()
                    .map(|p| {
                        let (x, y) = p
                            .split_once(',')
                            .unwrap_or_else(|| panic!("{file}: point {p}"));
                        (x.parse().expect("x"), y.parse().expect("y"))
                    })
                    .collect();
                svg.polys.push(Poly {
                    points,
                    stroke: n.attribute("stroke").unwrap_or("").to_string(),
                });
            }
            "circle" => svg.dots.push((
                (num(n, "cx", &file), num(n, "cy", &file)),
                n.attribute("fill").unwrap_or("").to_string(),
            )),
            _ => {}
        }
    }
    svg
}

/// A plot's two boxes: the frame of the plotting area and the legend's box.
#[derive(Debug, Clone, Copy)]
struct Layout {
    plot: Box2,
    legend: Box2,
}

impl Svg {
    /// The texts that print a number (tick labels, and numbers elsewhere).
    fn numbers(&self) -> impl Iterator<Item = &Label> {
        self.texts.iter().filter(|t| t.text.parse::<f64>().is_ok())
    }

    /// The texts exactly `s`.
    fn text(&self, s: &str) -> Vec<&Label> {
        self.texts.iter().filter(|t| t.text == s).collect()
    }

    /// The plot's layout: of the unfilled rectangles (frames), the smallest holding all of
    /// `legend` is the legend's box, the largest other one the plotting area.
    fn layout(&self, legend: &[&str]) -> Layout {
        let frames: Vec<Box2> = self
            .rects
            .iter()
            .filter(|r| r.fill == "none")
            .map(|r| r.b)
            .collect();
        let anchors: Vec<(f64, f64)> = legend
            .iter()
            .map(|l| {
                let found = self.text(l);
                assert_eq!(
                    found.len(),
                    1,
                    "{}: the legend label {l:?} should be written once",
                    self.file
                );
                found[0].at
            })
            .collect();
        // The smallest frame around them: a legend drawn over the data lies inside the
        // plotting area's frame too, and must then be found (and refused) as overlapping.
        let legend_box = frames
            .iter()
            .copied()
            .filter(|f| anchors.iter().all(|&a| f.contains(a, 0.0)))
            .min_by(|a, b| a.area().total_cmp(&b.area()))
            .unwrap_or_else(|| {
                panic!(
                    "{}: no box holds the legend {legend:?}; frames {frames:?}",
                    self.file
                )
            });
        let plot = frames
            .iter()
            .copied()
            .filter(|f| *f != legend_box)
            .max_by(|a, b| a.area().total_cmp(&b.area()))
            .unwrap_or_else(|| panic!("{}: no frame around the plotting area", self.file));
        Layout {
            plot,
            legend: legend_box,
        }
    }

    /// The tick labels under the plotting area, left to right.
    fn x_ticks(&self, plot: &Box2) -> Vec<(f64, String)> {
        let mut t: Vec<(f64, String)> = self
            .numbers()
            .filter(|t| t.at.1 > plot.y1 && t.at.0 >= plot.x0 - 2.0 && t.at.0 <= plot.x1 + 2.0)
            .map(|t| (t.at.0, t.text.clone()))
            .collect();
        t.sort_by(|a, b| a.0.total_cmp(&b.0));
        t
    }

    /// The colour of the legend swatch of `label`: the filled rectangle or line just left
    /// of its text in the legend's box.
    fn swatch_colour(&self, label: &str, legend: &Box2) -> String {
        let at = self.text(label)[0].at;
        let near = |(x, y): (f64, f64)| {
            legend.contains((x, y), 0.0) && x < at.0 && at.0 - x < 45.0 && (y - at.1).abs() < 9.0
        };
        self.rects
            .iter()
            .filter(|r| r.fill != "none" && near((r.b.centre_x(), (r.b.y0 + r.b.y1) / 2.0)))
            .map(|r| r.fill.clone())
            .chain(
                self.polys
                    .iter()
                    .filter(|p| p.points.iter().all(|&q| near(q)))
                    .map(|p| p.stroke.clone()),
            )
            .next()
            .unwrap_or_else(|| panic!("{}: no swatch beside {label:?}", self.file))
    }
}

/// What every plot must show, whatever its kind: it parses; its legend (the labels
/// `legend`) has a box that lies outside the plotting area; every line and dot outside
/// the legend lies inside the plotting area (so the frame is that area); no tick or other
/// text reads "-0", "-0.0", ...
fn check_common(svg: &Svg, legend: &[&str]) -> Layout {
    let layout = svg.layout(legend);
    assert!(
        !layout.plot.intersects(&layout.legend),
        "{}: the legend {:?} overlaps the plotting area {:?}",
        svg.file,
        layout.legend,
        layout.plot
    );
    // The data's colours are those of the legend's swatches; tick marks, drawn just
    // outside the frame, are in the axes' colour.
    let in_legend = |p: &Poly| p.points.iter().all(|&q| layout.legend.contains(q, 0.0));
    let data_colours: Vec<&str> = svg
        .polys
        .iter()
        .filter(|p| in_legend(p))
        .map(|p| p.stroke.as_str())
        .collect();
    for p in svg
        .polys
        .iter()
        .filter(|p| !in_legend(p) && data_colours.contains(&p.stroke.as_str()))
    {
        for &q in &p.points {
            assert!(
                layout.plot.contains(q, 2.0),
                "{}: a line leaves the plotting area at {q:?}",
                svg.file
            );
        }
    }
    for &(q, _) in &svg.dots {
        assert!(
            layout.plot.contains(q, 2.0) || layout.legend.contains(q, 0.0),
            "{}: a dot outside the plotting area at {q:?}",
            svg.file
        );
    }
    for t in &svg.texts {
        let negative_zero = t
            .text
            .strip_prefix('-')
            .is_some_and(|rest| !rest.is_empty() && rest.bytes().all(|b| b == b'0' || b == b'.'));
        assert!(!negative_zero, "{}: a text reads {:?}", svg.file, t.text);
    }
    assert!(
        svg.numbers().count() >= 3,
        "{}: a plot should have its ticks labelled",
        svg.file
    );
    layout
}

// ---------------------------------------------------------------------------------------
// Running the binary
// ---------------------------------------------------------------------------------------

fn run(args: &[&str]) {
    let out = Command::new(env!("CARGO_BIN_EXE_damp-by-wire"))
        .env_remove("DBW_PARAMS_DIR")
        .args(args)
        .output()
        .expect("run damp-by-wire");
    assert!(
        out.status.success(),
        "damp-by-wire {}\nstderr:\n{}",
        args.join(" "),
        String::from_utf8_lossy(&out.stderr)
    );
}

/// Short runs: the plots, not the numbers, are under test.
const SHORT: [&str; 8] = common::TABLE2_SHORT;

fn path_str(p: &Path) -> &str {
    p.to_str().expect("a UTF-8 temporary path")
}

// ---------------------------------------------------------------------------------------
// Table 2
// ---------------------------------------------------------------------------------------

/// The cells of table2.json: (label as the plot prints it, our comfort, the paper's, our
/// road holding, the paper's).
fn cells(dir: &Path) -> Vec<(String, [f64; 4])> {
    let json: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(dir.join("table2.json")).expect("table2.json"),
    )
    .expect("table2.json is JSON");
    json["cells"]
        .as_array()
        .expect("cells")
        .iter()
        .map(|c| {
            let system = match c["system"].as_str().expect("system") {
                "passive" => "passive",
                "mrd" => "MRD",
                "fd" => "FD",
                s => panic!("system {s}"),
            };
            let label = format!(
                "{system} {} {}",
                c["speed_kmh"].as_u64().expect("speed"),
                c["road"].as_str().expect("road")
            );
            let f = |k: &str| c[k].as_f64().unwrap_or_else(|| panic!("{k}"));
            (
                label,
                [
                    f("comfort_ms2"),
                    f("paper_comfort_ms2"),
                    f("road_holding_mm"),
                    f("paper_road_holding_mm"),
                ],
            )
        })
        .collect()
}

/// The bar plot of Table 2: 24 bars, two per labelled cell (ours and the paper's, told
/// apart by the legend's colours), each as high as its value.
fn check_table2_bars(svg: &Svg, cells: &[(String, [f64; 4])], ours: usize, paper: usize) {
    let layout = check_common(svg, &["ours", "paper"]);
    let plot = layout.plot;
    let bars: Vec<&Rect> = svg
        .rects
        .iter()
        .filter(|r| r.fill != "none" && plot.contains_box(&r.b, 0.5))
        .collect();
    assert_eq!(bars.len(), 24, "{}: bars {bars:?}", svg.file);
    let colour_ours = svg.swatch_colour("ours", &layout.legend);
    let colour_paper = svg.swatch_colour("paper", &layout.legend);
    assert_ne!(colour_ours, colour_paper, "{}", svg.file);
    // The group labels: the lines under the plotting area that share an x, top to bottom.
    let mut groups: BTreeMap<i64, Vec<&Label>> = BTreeMap::new();
    for t in svg.texts.iter().filter(|t| {
        t.at.1 > plot.y1 && t.at.1 < layout.legend.y0 && !t.text.is_empty() && !t.rotated
    }) {
        groups.entry(t.at.0.round() as i64).or_default().push(t);
    }
    let labels: BTreeMap<String, f64> = groups
        .values()
        .map(|lines| {
            let mut lines = lines.clone();
            lines.sort_by(|a, b| a.at.1.total_cmp(&b.at.1));
            let text: Vec<&str> = lines.iter().map(|l| l.text.as_str()).collect();
            (text.join(" "), lines[0].at.0)
        })
        .collect();
    assert_eq!(labels.len(), 12, "{}: labels {labels:?}", svg.file);
    let slot = (plot.x1 - plot.x0) / 12.0;
    // Pixels per unit, from the tallest bar: every bar must then match its value.
    let tallest = cells
        .iter()
        .flat_map(|(_, v)| [v[ours], v[paper]])
        .fold(0.0, f64::max);
    let top = bars.iter().map(|b| b.b.y1 - b.b.y0).fold(0.0, f64::max);
    let scale = top / tallest;
    for (label, values) in cells {
        let x = *labels
            .get(label)
            .unwrap_or_else(|| panic!("{}: no group labelled {label:?}: {labels:?}", svg.file));
        let under: Vec<&&Rect> = bars
            .iter()
            .filter(|b| (b.b.centre_x() - x).abs() < slot / 2.0)
            .collect();
        assert_eq!(under.len(), 2, "{}: {label} has bars {under:?}", svg.file);
        for (colour, value, whose) in [
            (&colour_ours, values[ours], "ours"),
            (&colour_paper, values[paper], "the paper's"),
        ] {
            let bar = under
                .iter()
                .find(|b| &b.fill == colour)
                .unwrap_or_else(|| panic!("{}: {label} has no bar for {whose}", svg.file));
            let height = bar.b.y1 - bar.b.y0;
            assert!(
                (height - value * scale).abs() <= 1.5,
                "{}: {label}, {whose}: a bar {height} px high for {value} ({scale} px per unit)",
                svg.file
            );
            assert!(
                (bar.b.y1 - plot.y1).abs() <= 1.5,
                "{}: {label}'s bar does not stand on the axis",
                svg.file
            );
        }
    }
}

#[test]
fn table2_plots_are_bars_of_ours_beside_the_papers_per_labelled_cell() {
    let tmp = TempDir::new("table2");
    let mut args = vec!["table2", "--out", path_str(tmp.path())];
    args.extend(SHORT);
    run(&args);
    let cells = cells(tmp.path());
    assert_eq!(cells.len(), 12);
    check_table2_bars(
        &read_svg(&tmp.path().join("table2-comfort.svg")),
        &cells,
        0,
        1,
    );
    check_table2_bars(
        &read_svg(&tmp.path().join("table2-road-holding.svg")),
        &cells,
        2,
        3,
    );
}

// ---------------------------------------------------------------------------------------
// The report: drives and characteristics
// ---------------------------------------------------------------------------------------

/// A frequency response: ticks 1, 10, 100 (the decades 1-100 Hz the data span) equally
/// spaced, no other tick under the axis, and each of the three curves visible: its own
/// colour, and the two drawn over the first broken into dashes of different lengths, so
/// that where the FD's two drives coincide the one under shows through.
fn check_frequency(svg: &Svg) {
    let legend = ["MRD coil", "FD linearised", "FD nonlinear"];
    let layout = check_common(svg, &legend);
    let ticks = svg.x_ticks(&layout.plot);
    let names: Vec<&str> = ticks.iter().map(|t| t.1.as_str()).collect();
    assert_eq!(names, ["1", "10", "100"], "{}: x ticks", svg.file);
    let (a, b) = (ticks[1].0 - ticks[0].0, ticks[2].0 - ticks[1].0);
    assert!(
        (a - b).abs() <= 2.0,
        "{}: decades {a} and {b} px wide: not a logarithmic axis",
        svg.file
    );
    assert_eq!(svg.text("frequency [Hz]").len(), 1, "{}", svg.file);
    assert!(
        !svg.texts.iter().any(|t| t.text.contains("log10")),
        "{}",
        svg.file
    );
    let colours: Vec<String> = legend
        .iter()
        .map(|l| svg.swatch_colour(l, &layout.legend))
        .collect();
    let pieces = |colour: &str| -> Vec<f64> {
        let mut v: Vec<f64> = svg
            .polys
            .iter()
            .filter(|p| p.stroke == colour && layout.plot.contains(p.points[0], 0.0))
            .map(Poly::length)
            .collect();
        v.sort_by(f64::total_cmp);
        v
    };
    let drawn: Vec<Vec<f64>> = colours.iter().map(|c| pieces(c)).collect();
    for (l, d) in legend.iter().zip(&drawn) {
        assert!(!d.is_empty(), "{}: {l} is not drawn", svg.file);
    }
    assert!(
        colours[0] != colours[1] && colours[1] != colours[2] && colours[0] != colours[2],
        "{}: colours {colours:?}",
        svg.file
    );
    for (l, d) in legend.iter().zip(&drawn).skip(1) {
        assert!(
            d.len() > 10,
            "{}: {l}, drawn over another curve, should be dashed: {} pieces",
            svg.file,
            d.len()
        );
    }
    let median = |v: &[f64]| v[v.len() / 2];
    let (m1, m2) = (median(&drawn[1]), median(&drawn[2]));
    assert!(
        (m1 - m2).abs() > 0.3 * m1.max(m2),
        "{}: the FD's two curves have the same dashes ({m1:.1} and {m2:.1} px)",
        svg.file
    );
}

/// The capacity sweep: its six series (two laws on two dampers, the paper's two ratios)
/// each drawn inside the plot in its own colour, the legend off the data, the capacity
/// factor on the x axis.
fn check_capacity(svg: &Svg) {
    let legend = [
        "MRD, Table 2's law",
        "FD, Table 2's law",
        "MRD, crisp VSC",
        "FD, crisp VSC",
        "paper, MRD",
        "paper, FD",
    ];
    let layout = check_common(svg, &legend);
    let colours: Vec<String> = legend
        .iter()
        .map(|l| svg.swatch_colour(l, &layout.legend))
        .collect();
    for (l, c) in legend.iter().zip(&colours) {
        let drawn = svg
            .polys
            .iter()
            .filter(|p| &p.stroke == c && layout.plot.contains(p.points[0], 0.0))
            .count();
        assert!(drawn > 0, "{}: {l} is not drawn", svg.file);
    }
    let mut distinct = colours.clone();
    distinct.sort();
    distinct.dedup();
    assert_eq!(
        distinct.len(),
        legend.len(),
        "{}: colours {colours:?}",
        svg.file
    );
    assert_eq!(
        svg.text("capacity factor s of the damper's controllable force [-]")
            .len(),
        1,
        "{}",
        svg.file
    );
}

#[test]
fn report_plots_frequency_responses_on_a_log_axis_in_hz_and_keeps_legends_off_the_data() {
    let tmp = TempDir::new("report");
    let out = tmp.path().join("report");
    let mut args = vec!["report", "--out", path_str(&out)];
    args.extend(SHORT);
    run(&args);
    check_frequency(&read_svg(&out.join("drive-frequency-gain.svg")));
    check_frequency(&read_svg(&out.join("drive-frequency-phase.svg")));
    let legends: [(&str, &[&str]); 6] = [
        ("drive-step-mrd.svg", &["coil current"]),
        (
            "drive-step-fd.svg",
            &[
                "linearised (105 Hz spool, 40 ms hydraulics)",
                "nonlinear (eqs 5-8)",
            ],
        ),
        (
            "mrd-force-velocity.svg",
            &["Bouc-Wen model (eq 1-4)", "Bingham"],
        ),
        (
            "mrd-force-displacement.svg",
            &["Bouc-Wen model (eq 1-4)", "Bingham"],
        ),
        (
            "fd-force-velocity.svg",
            &["Bouc-Wen model (eq 1-4)", "Coulomb"],
        ),
        (
            "fd-force-displacement.svg",
            &["Bouc-Wen model (eq 1-4)", "Coulomb"],
        ),
    ];
    for (file, legend) in legends {
        let svg = read_svg(&out.join(file));
        let layout = check_common(&svg, legend);
        // Linear time, velocity and stroke axes: several ticks, all numbers.
        assert!(svg.x_ticks(&layout.plot).len() >= 4, "{file}: x ticks");
    }
    // Every plot the report writes passed a check above.
    let mut svgs: Vec<PathBuf> = std::fs::read_dir(&out)
        .expect("the report directory")
        .map(|e| e.expect("an entry").path())
        .filter(|p| p.extension().is_some_and(|x| x == "svg"))
        .collect();
    svgs.sort();
    check_capacity(&read_svg(&out.join("capacity.svg")));
    let checked = [
        "capacity.svg",
        "drive-frequency-gain.svg",
        "drive-frequency-phase.svg",
        "table2-comfort.svg",
        "table2-road-holding.svg",
    ]
    .into_iter()
    .chain(legends.iter().map(|l| l.0))
    .collect::<Vec<_>>();
    for p in &svgs {
        let name = p.file_name().and_then(|n| n.to_str()).unwrap_or("");
        assert!(checked.contains(&name), "{name} is not checked here");
    }
    let cells = cells(&out);
    check_table2_bars(&read_svg(&out.join("table2-comfort.svg")), &cells, 0, 1);
}

#[test]
fn characteristics_plots_keep_the_legend_off_the_loop() {
    let tmp = TempDir::new("characteristics");
    run(&[
        "characteristics",
        "--damper",
        "mrd",
        "--out",
        path_str(tmp.path()),
    ]);
    for file in ["force-velocity.svg", "force-displacement.svg"] {
        let svg = read_svg(&tmp.path().join(file));
        let layout = check_common(&svg, &["model"]);
        let ticks = svg.x_ticks(&layout.plot);
        assert!(ticks.len() >= 4, "{file}: x ticks {ticks:?}");
        // The loop is one solid line.
        assert_eq!(
            svg.polys
                .iter()
                .filter(|p| p.points.len() > 100 && layout.plot.contains(p.points[0], 0.0))
                .count(),
            1,
            "{file}"
        );
    }
}

// ---------------------------------------------------------------------------------------
// Identification and diagnosis plots, on made-up data
// ---------------------------------------------------------------------------------------

fn metrics(name: &str, set: Side, nrmse: f64) -> TestMetrics {
    TestMetrics {
        name: name.to_string(),
        set,
        conditions: "1 Hz, 0.5 A".to_string(),
        nrmse,
        peak_force_error: 0.0,
        energy_measured_j: 1.0,
        energy_model_j: 1.0,
        energy_ratio: 1.0,
        nrmse_low_velocity: nrmse,
        nrmse_mid_velocity: nrmse,
        nrmse_high_velocity: nrmse,
        samples: 100,
        warmup_s: 0.0,
    }
}

#[test]
fn identification_plots_keep_legends_off_the_data_and_label_every_test() {
    let tmp = TempDir::new("ident");
    // NRMSE per test: a bar per test in its side's colour, labelled, with the target.
    let ms = vec![
        metrics("sine-1hz", Side::Train, 0.08),
        metrics("sine-2hz", Side::Train, 0.11),
        metrics("sine-4hz", Side::Validate, 0.14),
        metrics(
            "a-long-record-name-that-cannot-be-wrapped",
            Side::Validate,
            0.2,
        ),
    ];
    let summary = tmp.path().join("nrmse.svg");
    dbw_ident::plot::nrmse_summary(&summary, "NRMSE per test", &ms, 0.1).expect("drawn");
    let svg = read_svg(&summary);
    let legend = ["training", "validation", "target 0.1"];
    let layout = check_common(&svg, &legend);
    let bars: Vec<&Rect> = svg
        .rects
        .iter()
        .filter(|r| r.fill != "none" && layout.plot.contains_box(&r.b, 0.5))
        .collect();
    assert_eq!(bars.len(), ms.len(), "one bar per test");
    let train = svg.swatch_colour("training", &layout.legend);
    let validate = svg.swatch_colour("validation", &layout.legend);
    for m in &ms {
        let label = svg.text(&m.name);
        assert_eq!(label.len(), 1, "{} labelled once", m.name);
        let x = label[0].at.0;
        let bar = bars
            .iter()
            .min_by(|a, b| {
                (a.b.centre_x() - x)
                    .abs()
                    .total_cmp(&(b.b.centre_x() - x).abs())
            })
            .expect("a bar");
        assert!(
            (bar.b.centre_x() - x).abs() <= 2.0,
            "{}'s label is not under its bar",
            m.name
        );
        let colour = if m.set == Side::Train {
            &train
        } else {
            &validate
        };
        assert_eq!(&bar.fill, colour, "{}", m.name);
    }
    // Loops: measured dots and the model's line.
    let n = 400;
    let time_s: Vec<f64> = (0..n).map(|i| i as f64 * 0.005).collect();
    let w = 2.0 * std::f64::consts::PI;
    let displacement_m: Vec<f64> = time_s.iter().map(|t| 0.01 * (w * t).sin()).collect();
    let velocity_m_s: Vec<f64> = time_s.iter().map(|t| 0.01 * w * (w * t).cos()).collect();
    let force_n: Vec<f64> = velocity_m_s
        .iter()
        .map(|v| 800.0 * v.signum() + 500.0 * v)
        .collect();
    let model: Vec<f64> = velocity_m_s
        .iter()
        .map(|v| 750.0 * v.tanh() * 20.0)
        .collect();
    let test = Test {
        name: "sine-1hz".into(),
        file: PathBuf::from("sine-1hz.csv"),
        family: Family::Mrd,
        dataset: "made-up".into(),
        excitation: Excitation::Sinusoid {
            amplitude_m: 0.01,
            frequency_hz: 1.0,
        },
        drive: Drive::CurrentA(0.5),
        time_s,
        displacement_m,
        velocity_m_s,
        force_n,
        velocity_source: VelocitySource::Column,
        force_smoothing_samples: 1,
        drive_trace: None,
    };
    let files =
        dbw_ident::plot::loops(tmp.path(), "sine-1hz", &test, &model, &ms[0]).expect("loops drawn");
    for f in &files {
        let svg = read_svg(f);
        let layout = check_common(&svg, &["measured", "model"]);
        let inside = svg
            .dots
            .iter()
            .filter(|(q, _)| layout.plot.contains(*q, 0.0))
            .count();
        assert!(inside >= 100, "{}: {inside} measured dots", svg.file);
    }
}

#[test]
fn diagnosis_plots_keep_legends_off_the_data_and_print_no_negative_zero() {
    let tmp = TempDir::new("diagnose");
    let bars_path = tmp.path().join("blocks.svg");
    let groups = vec![
        ("damper".to_string(), vec![0.3, 0.35, 0.05]),
        ("plant".to_string(), vec![0.12, f64::NAN, 0.04]),
        ("sensors".to_string(), vec![0.02, 0.03, 0.01]),
    ];
    let series = ["training", "held out", "floor"];
    dbw_diagnose::plot::bars(&bars_path, "blocks", "NRMSE", &series, &groups).expect("drawn");
    let svg = read_svg(&bars_path);
    let layout = check_common(&svg, &series);
    let bars = svg
        .rects
        .iter()
        .filter(|r| r.fill != "none" && layout.plot.contains_box(&r.b, 0.5))
        .count();
    assert_eq!(bars, 8, "nine values, one not finite");
    for (label, _) in &groups {
        assert_eq!(svg.text(label).len(), 1, "{label}");
    }
    // Curves whose values straddle zero by tiny amounts: the ticks there read "0".
    let curves_path = tmp.path().join("traces.svg");
    let t: Vec<f64> = (0..200).map(|i| i as f64 * 0.01).collect();
    let pts = |a: f64, f: fn(f64) -> f64| t.iter().map(|&x| (x, a * f(x * 7.0))).collect();
    let cs = vec![
        dbw_diagnose::plot::Curve {
            name: "measured",
            points: pts(3e-4, f64::sin),
            dots: true,
        },
        dbw_diagnose::plot::Curve {
            name: "nominal model",
            points: pts(2.9e-4, f64::sin),
            dots: false,
        },
        dbw_diagnose::plot::Curve {
            name: "with the effects found",
            points: pts(3e-4, f64::sin),
            dots: false,
        },
    ];
    dbw_diagnose::plot::curves(&curves_path, "traces", "time [s]", "force [kN]", &cs)
        .expect("drawn");
    let svg = read_svg(&curves_path);
    let layout = check_common(
        &svg,
        &["measured", "nominal model", "with the effects found"],
    );
    let zero_ticks = svg
        .numbers()
        .filter(|l| l.at.0 < layout.plot.x0 && l.text.parse::<f64>() == Ok(0.0))
        .count();
    assert_eq!(zero_ticks, 1, "the y axis has one tick at zero, printed 0");
    assert_eq!(
        svg.numbers()
            .filter(|l| l.at.0 < layout.plot.x0 && l.text == "0")
            .count(),
        1
    );
}
