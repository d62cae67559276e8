//! Tests of the SVG figures in `qpgen_workspace::plot`: document shape, determinism, robustness against
//! NaN and empty inputs, escaping, well-formedness, polytope faces, depth order and file size.
//! The 2-D charts are drawn by plotters, which writes text on its own line inside `<text>`, so
//! texts are compared trimmed ([`texts`]).

use qpgen_workspace::plot::{
    chart_svg, charts_svg, nice_ticks, polytope_faces, scene_svg, scenes_svg, Chart, Marker, Path3,
    PointSet3, Polytope3, Scene3, Series, Style, View, PALETTE,
};

// ---------------------------------------------------------------------------------------------
// A minimal XML well-formedness checker
// ---------------------------------------------------------------------------------------------

/// Checks that `doc` is one well-formed XML element: every start tag is closed by a matching
/// end tag (or is self-closing), attribute values are quoted and contain no `<`, attribute
/// names are unique per tag, `&` only starts a known entity, and there is no text outside the
/// root. Returns the root element's name.
fn check_xml(doc: &str) -> Result<String, String> {
    let mut stack: Vec<String> = Vec::new();
    let mut root: Option<String> = None;
    let mut rest = doc;
    while !rest.is_empty() {
        if let Some(after) = rest.strip_prefix("<!--") {
            let end = after.find("-->").ok_or("unterminated comment")?;
            rest = &after[end + 3..];
        } else if let Some(after) = rest.strip_prefix("<?") {
            let end = after
                .find("?>")
                .ok_or("unterminated processing instruction")?;
            rest = &after[end + 2..];
        } else if let Some(after) = rest.strip_prefix("</") {
            let end = after.find('>').ok_or("unterminated end tag")?;
            let name = after[..end].trim();
            match stack.pop() {
                Some(open) if open == name => {}
                Some(open) => return Err(format!("</{name}> closes <{open}>")),
                None => return Err(format!("</{name}> without a start tag")),
            }
            rest = &after[end + 1..];
        } else if let Some(after) = rest.strip_prefix('<') {
            let (tag_len, self_closing) = scan_tag(after)?;
            let body = &after[..tag_len];
            let body = if self_closing {
                &body[..body.len() - 1]
            } else {
                body
            };
            let name = check_tag_body(body)?;
            if stack.is_empty() {
                if root.is_some() {
                    return Err(format!("second root element <{name}>"));
                }
                root = Some(name.clone());
            }
            if !self_closing {
                stack.push(name);
            }
            rest = &after[tag_len + 1..];
        } else {
            let end = rest.find('<').unwrap_or(rest.len());
            let text = &rest[..end];
            if stack.is_empty() && !text.trim().is_empty() {
                return Err(format!("text outside the root: {text:?}"));
            }
            check_entities(text)?;
            rest = &rest[end..];
        }
    }
    if let Some(open) = stack.pop() {
        return Err(format!("<{open}> is never closed"));
    }
    root.ok_or_else(|| "no root element".to_owned())
}

/// The length of a tag's body up to its closing `>` (quotes respected) and whether it ends
/// with `/>`.
fn scan_tag(after: &str) -> Result<(usize, bool), String> {
    let mut quote: Option<char> = None;
    for (i, c) in after.char_indices() {
        match (quote, c) {
            (Some(q), c) if c == q => quote = None,
            (Some(_), '<') => return Err("`<` inside an attribute value".to_owned()),
            (None, '"' | '\'') => quote = Some(c),
            (None, '<') => return Err("`<` inside a tag".to_owned()),
            (None, '>') => return Ok((i, after[..i].ends_with('/'))),
            (Some(_) | None, _) => {}
        }
    }
    Err("unterminated tag".to_owned())
}

/// Checks `name attr="value" ...` and returns the name.
fn check_tag_body(body: &str) -> Result<String, String> {
    let body = body.trim_end();
    let name_end = body.find(char::is_whitespace).unwrap_or(body.len());
    let name = &body[..name_end];
    if name.is_empty()
        || !name
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == ':')
    {
        return Err(format!("bad tag name {name:?}"));
    }
    let mut seen = Vec::new();
    let mut rest = body[name_end..].trim_start();
    while !rest.is_empty() {
        let eq = rest
            .find('=')
            .ok_or_else(|| format!("attribute without value in <{name}>"))?;
        let attr = rest[..eq].trim();
        if attr.is_empty() || attr.contains(char::is_whitespace) {
            return Err(format!("bad attribute name {attr:?} in <{name}>"));
        }
        if seen.contains(&attr) {
            return Err(format!("duplicate attribute {attr} in <{name}>"));
        }
        seen.push(attr);
        let after = rest[eq + 1..].trim_start();
        let quote = after.chars().next().filter(|c| *c == '"' || *c == '\'');
        let quote = quote.ok_or_else(|| format!("unquoted attribute {attr} in <{name}>"))?;
        let close = after[1..]
            .find(quote)
            .ok_or("unterminated attribute value")?;
        check_entities(&after[1..=close])?;
        rest = after[close + 2..].trim_start();
    }
    Ok(name.to_owned())
}

/// Checks that every `&` starts a predefined or numeric entity.
fn check_entities(text: &str) -> Result<(), String> {
    for (i, _) in text.match_indices('&') {
        let tail = &text[i..];
        let end = tail
            .find(';')
            .ok_or_else(|| format!("bare & in {text:?}"))?;
        let entity = &tail[1..end];
        let ok = matches!(entity, "amp" | "lt" | "gt" | "quot" | "apos")
            || (entity.starts_with('#') && entity.len() > 1);
        if !ok {
            return Err(format!("unknown entity &{entity};"));
        }
    }
    Ok(())
}

/// Asserts what every document must satisfy: it starts with `<svg`, declares the SVG
/// namespace, is well-formed with `svg` as root, ends with a newline and contains no
/// non-finite numbers.
fn assert_valid_svg(svg: &str) {
    assert!(
        svg.starts_with("<svg"),
        "does not start with <svg: {:?}",
        &svg[..svg.len().min(80)]
    );
    assert!(svg.contains(r#"xmlns="http://www.w3.org/2000/svg""#));
    assert_eq!(check_xml(svg), Ok("svg".to_owned()));
    assert!(svg.ends_with("</svg>\n"));
    for bad in ["NaN", "inf"] {
        assert!(!svg.contains(bad), "output contains {bad}");
    }
}

/// Every number in every `d` attribute, `points` attribute and `x`/`y`/`cx`/`cy` coordinate.
fn all_coordinates(svg: &str) -> Vec<f64> {
    let mut out = Vec::new();
    for attr in [" d=\"", " points=\"", " x=\"", " y=\"", " cx=\"", " cy=\""] {
        for (i, _) in svg.match_indices(attr) {
            let value = &svg[i + attr.len()..];
            let value = &value[..value.find('"').unwrap_or(0)];
            let numbers = value
                .split(|c: char| !(c.is_ascii_digit() || c == '.' || c == '-' || c == 'e'))
                .filter(|s| !s.is_empty() && *s != "e");
            out.extend(numbers.map(|s| s.parse::<f64>().unwrap_or(f64::NAN)));
        }
    }
    out
}

/// The contents of every `<text>` element, trimmed, in document order.
fn texts(svg: &str) -> Vec<String> {
    svg.match_indices("<text")
        .filter_map(|(i, _)| {
            let rest = &svg[i..];
            let start = rest.find('>')? + 1;
            let end = rest.find("</text>")?;
            Some(rest[start..end].trim().to_owned())
        })
        .collect()
}

/// Whether some `<text>` element of `svg` says exactly `text`.
fn has_text(svg: &str, text: &str) -> bool {
    texts(svg).iter().any(|t| t == text)
}

/// The `points` of every `<polyline>` drawn in `stroke`, each as its list of points.
fn polylines(svg: &str, stroke: &str) -> Vec<Vec<(f64, f64)>> {
    svg.lines()
        .filter(|l| l.starts_with("<polyline") && l.contains(&format!(r#"stroke="{stroke}""#)))
        .filter_map(|l| {
            let at = l.find(r#"points=""#)? + 8;
            let value = &l[at..at + l[at..].find('"')?];
            let pts = value.split_whitespace().map(|p| {
                let (x, y) = p.split_once(',').unwrap_or((p, ""));
                (x.parse().unwrap_or(f64::NAN), y.parse().unwrap_or(f64::NAN))
            });
            Some(pts.collect())
        })
        .collect()
}

#[test]
fn the_checker_rejects_broken_documents() {
    assert_eq!(
        check_xml(r#"<svg a="1"><g/><text>a &amp; b</text></svg>"#),
        Ok("svg".into())
    );
    for bad in [
        "<svg><g></svg>",
        "<svg>",
        "<svg></svg><svg></svg>",
        r#"<svg a="<"/>"#,
        "<svg>a & b</svg>",
        r#"<svg a="1" a="2"/>"#,
        "<svg a=1/>",
        "<svg></g>",
        "text<svg/>",
    ] {
        assert!(check_xml(bad).is_err(), "accepted {bad:?}");
    }
}

// ---------------------------------------------------------------------------------------------
// Fixtures
// ---------------------------------------------------------------------------------------------

fn time_chart() -> Chart {
    let t: Vec<f64> = (0..200).map(|i| f64::from(i) * 0.05).collect();
    let series = (0u8..3)
        .map(|k| {
            let y = t
                .iter()
                .map(|s| 60.0 + 20.0 * (s + f64::from(k)).sin())
                .collect();
            Series::new(
                &format!("theta{}", k + 1),
                t.clone(),
                y,
                Style::palette(usize::from(k)),
            )
        })
        .collect();
    Chart {
        title: "Joint angles".into(),
        x_label: "time [s]".into(),
        y_label: "angle [deg]".into(),
        series,
        hlines: vec![(85.0, Style::dashed("#d62728"), "limit".into())],
        ..Chart::default()
    }
}

fn cube(lo: f64, hi: f64) -> (Vec<[f64; 3]>, Vec<f64>, Vec<[f64; 3]>) {
    let mut normals = Vec::new();
    let mut offsets = Vec::new();
    for k in 0..3 {
        let mut n = [0.0; 3];
        n[k] = 1.0;
        normals.push(n);
        offsets.push(hi);
        n[k] = -1.0;
        normals.push(n);
        offsets.push(-lo);
    }
    let vertices = (0..8)
        .map(|i| [0, 1, 2].map(|k| if (i >> k) & 1 == 1 { hi } else { lo }))
        .collect();
    (normals, offsets, vertices)
}

/// A deterministic pseudo-random sequence in `[0, 1)`.
fn lcg(state: &mut u64) -> f64 {
    *state = state
        .wrapping_mul(6_364_136_223_846_793_005)
        .wrapping_add(1_442_695_040_888_963_407);
    f64::from(u32::try_from(*state >> 40).unwrap_or(0)) / f64::from(1u32 << 24)
}

fn cube_scene(n_points: usize) -> Scene3 {
    let (normals, offsets, vertices) = cube(0.0, 1.0);
    let faces = polytope_faces(&normals, &offsets, &vertices, 1e-9);
    let mut state = 42;
    let (mut inside, mut outside) = (Vec::new(), Vec::new());
    for _ in 0..n_points {
        let p = [0, 1, 2].map(|_| -0.5 + 2.0 * lcg(&mut state));
        if p.iter().all(|v| (0.0..=1.0).contains(v)) {
            inside.push(p);
        } else {
            outside.push(p);
        }
    }
    Scene3 {
        title: "cube".into(),
        axis_labels: ["theta1".into(), "theta2".into(), "theta3".into()],
        points: vec![
            PointSet3::new("feasible", inside, "#2ca02c"),
            PointSet3::new("forbidden", outside, "#d62728"),
        ],
        polytopes: vec![Polytope3::new("P", faces, "#1f77b4")],
        paths: vec![Path3::new(
            "path",
            vec![[0.1, 0.1, 0.1], [0.9, 0.5, 0.2], [0.5, 0.9, 0.9]],
            Style::line("#000000").with_marker(Marker::Square),
        )],
    }
}

// ---------------------------------------------------------------------------------------------
// Charts
// ---------------------------------------------------------------------------------------------

#[test]
fn a_chart_is_a_valid_svg_document_with_its_texts() {
    let svg = chart_svg(&time_chart(), 640.0, 400.0);
    assert_valid_svg(&svg);
    for text in [
        "Joint angles",
        "time [s]",
        "angle [deg]",
        "theta1",
        "theta3",
        "limit",
    ] {
        assert!(has_text(&svg, text), "missing {text}");
    }
    // Tick labels of both axes: the time runs from 0 to 9.95 s.
    assert!(
        has_text(&svg, "0.0") && has_text(&svg, "8.0"),
        "{:?}",
        texts(&svg)
    );
    assert!(svg.contains(r#"width="640" height="400" viewBox="0 0 640 400""#));
    // The three series, each one unbroken line, and the dashed limit.
    for color in ["#1F77B4", "#FF7F0E", "#2CA02C"] {
        let lines = polylines(&svg, color);
        assert!(lines.iter().any(|l| l.len() == 200), "{color}: {lines:?}");
    }
    assert!(polylines(&svg, "#D62728").len() > 10, "the limit is dashed");
}

#[test]
fn a_grid_of_charts_is_valid_and_sized_by_its_cells() {
    let charts = vec![time_chart(), Chart::new("second", "x", "y"), time_chart()];
    let svg = charts_svg(&charts, 2, 300.0, 200.0, "Grid");
    assert_valid_svg(&svg);
    // 2 columns, 2 rows and a title band.
    assert!(svg.contains(r#"width="600" height="432""#));
    assert!(has_text(&svg, "Grid") && has_text(&svg, "second"));
    let all = texts(&svg);
    assert_eq!(all.iter().filter(|t| *t == "Joint angles").count(), 2);
    // The third chart is drawn in the second row, below the first.
    let first_line = |svg: &str, color: &str| polylines(svg, color)[0][0];
    let single = chart_svg(&time_chart(), 300.0, 200.0);
    let (x1, y1) = first_line(&single, "#1F77B4");
    let rows: Vec<(f64, f64)> = polylines(&svg, "#1F77B4")
        .iter()
        .filter(|l| l.len() == 200)
        .map(|l| l[0])
        .collect();
    assert_eq!(rows.len(), 2, "{rows:?}");
    assert!((rows[0].0 - x1).abs() <= 1.0 && (rows[0].1 - y1 - 32.0).abs() <= 1.0);
    assert!((rows[1].0 - x1).abs() <= 1.0 && (rows[1].1 - y1 - 232.0).abs() <= 1.0);
}

#[test]
fn nice_ticks_are_multiples_of_one_two_or_five() {
    let close = |a: &[f64], b: &[f64]| {
        a.len() == b.len() && a.iter().zip(b).all(|(x, y)| (x - y).abs() < 1e-9)
    };
    assert!(close(
        &nice_ticks(0.0, 10.0, 5),
        &[0.0, 2.0, 4.0, 6.0, 8.0, 10.0]
    ));
    assert!(close(
        &nice_ticks(-0.3, 0.7, 5),
        &[-0.2, 0.0, 0.2, 0.4, 0.6]
    ));
    assert!(close(&nice_ticks(0.0, 100.0, 2), &[0.0, 50.0, 100.0]));
    assert!(close(&nice_ticks(3.0, 3.0, 5), &[3.0]));
    assert!(nice_ticks(f64::NAN, 1.0, 5).is_empty());
    assert!(nice_ticks(2.0, 1.0, 5).is_empty());
    for (lo, hi) in [(0.001, 0.0123), (-7e5, 3e6), (59.5, 60.25), (-1e-9, 1e-9)] {
        let ticks = nice_ticks(lo, hi, 5);
        assert!(
            ticks.len() >= 2 && ticks.len() <= 11,
            "{lo} {hi}: {ticks:?}"
        );
        let step = ticks[1] - ticks[0];
        let mantissa = step / 10f64.powf(step.log10().floor());
        assert!(
            [1.0, 2.0, 5.0].iter().any(|m| (mantissa - m).abs() < 1e-6),
            "step {step} of {lo}..{hi}"
        );
        assert!(ticks
            .iter()
            .all(|t| *t >= lo - 1e-12 * hi.abs() && *t <= hi + 1e-12 * hi.abs()));
    }
}

#[test]
fn nan_empty_and_absurd_chart_inputs_do_not_panic() {
    let mut nan = time_chart();
    nan.series[0].y[5] = f64::NAN;
    nan.series[0].x[9] = f64::INFINITY;
    nan.series[1].y = vec![f64::NAN; 200];
    nan.series[2].x.truncate(3); // lengths differ
    nan.series.push(Series::new(
        "empty",
        vec![],
        vec![],
        Style::points("#000000"),
    ));
    nan.hlines
        .push((f64::NAN, Style::line("red"), "nan".into()));
    nan.x_range = Some((f64::NAN, 1.0));
    let mut huge = Chart::new("huge", "", "");
    huge.series.push(Series::new(
        "s",
        vec![0.0, 1.0, 2.0, 3.0],
        vec![1e300, -1e300, f64::MAX, 0.5],
        Style::line("black").with_marker(Marker::Cross),
    ));
    huge.y_range = Some((0.0, 1.0));
    let mut flat = Chart::new("flat", "x", "y");
    flat.series.push(Series::new(
        "c",
        vec![1.0, 1.0],
        vec![5.0, 5.0],
        Style::default(),
    ));
    flat.y_range = Some((3.0, 3.0));
    let mut extreme = Chart::new("extreme", "", "");
    extreme.series.push(Series::new(
        "s",
        vec![-f64::MAX, f64::MAX, 0.0],
        vec![f64::MAX, -f64::MAX, f64::MIN_POSITIVE],
        Style::points("black"),
    ));
    let empty = Chart::default();
    for chart in [&nan, &huge, &flat, &extreme, &empty] {
        for (w, h) in [
            (640.0, 400.0),
            (f64::NAN, -1.0),
            (1.0, 1e12),
            (0.0, f64::INFINITY),
        ] {
            let svg = chart_svg(chart, w, h);
            assert_valid_svg(&svg);
        }
    }
    assert_valid_svg(&charts_svg(&[], 0, 100.0, 100.0, ""));
    assert_valid_svg(&charts_svg(
        std::slice::from_ref(&empty),
        0,
        f64::NAN,
        100.0,
        "t",
    ));
    assert_valid_svg(&charts_svg(
        &[nan, huge, flat, empty],
        7,
        200.0,
        150.0,
        "all",
    ));
}

#[test]
fn lines_are_clipped_to_the_plot_area() {
    let mut chart = Chart::new("clip", "x", "y");
    chart.series.push(Series::new(
        "s",
        vec![0.0, 1.0, 2.0, 3.0, 4.0],
        vec![0.5, 1e300, -1e300, 0.5, 1e9],
        Style::line("black"),
    ));
    chart.y_range = Some((0.0, 1.0));
    let svg = chart_svg(&chart, 400.0, 300.0);
    assert_valid_svg(&svg);
    let coords = all_coordinates(&svg);
    assert!(!coords.is_empty());
    for c in coords {
        assert!(
            (-20.0..=420.0).contains(&c),
            "coordinate {c} outside the document"
        );
    }
    // The pieces leave and re-enter through the top and bottom of the plot area, which all
    // share two heights.
    let pieces = polylines(&svg, "#000000");
    assert!(pieces.len() >= 3, "{pieces:?}");
    let mut heights: Vec<String> = pieces
        .iter()
        .flatten()
        .map(|p| format!("{:.0}", p.1))
        .collect();
    heights.sort_unstable();
    heights.dedup();
    assert!(heights.len() <= 4, "{heights:?}");
}

#[test]
fn a_nan_breaks_the_line() {
    let chart = |y1: f64| Chart {
        series: vec![Series::new(
            "",
            vec![0.0, 1.0, 2.0],
            vec![0.0, y1, 2.0],
            Style::line("#123456"),
        )],
        x_range: Some((0.0, 2.0)),
        y_range: Some((0.0, 2.0)),
        ..Chart::default()
    };
    let whole = polylines(&chart_svg(&chart(1.0), 300.0, 200.0), "#123456");
    assert_eq!(whole.len(), 1, "{whole:?}");
    assert_eq!(whole[0].len(), 3, "{whole:?}");
    // With the middle point missing nothing is left to join.
    let broken = polylines(&chart_svg(&chart(f64::NAN), 300.0, 200.0), "#123456");
    assert!(broken.is_empty(), "{broken:?}");
    // A gap between longer pieces splits the line in two.
    let mut gap = chart(1.0);
    gap.series[0].x = vec![0.0, 0.5, 1.0, 1.5, 2.0];
    gap.series[0].y = vec![0.0, 0.5, f64::NAN, 1.5, 2.0];
    let pieces = polylines(&chart_svg(&gap, 300.0, 200.0), "#123456");
    assert_eq!(pieces.iter().map(Vec::len).collect::<Vec<_>>(), [2, 2]);
}

// ---------------------------------------------------------------------------------------------
// Escaping and determinism
// ---------------------------------------------------------------------------------------------

#[test]
fn text_and_attributes_are_escaped() {
    let nasty = "a<b> & \"c\" 'd'\u{1}";
    let escaped = "a&lt;b&gt; &amp; &quot;c&quot; &apos;d&apos;";
    let mut chart = Chart::new(nasty, nasty, nasty);
    chart.series.push(Series::new(
        nasty,
        vec![0.0, 1.0],
        vec![0.0, 1.0],
        Style::line("\"red\" onload=\"x"),
    ));
    chart.hlines.push((
        0.5,
        Style::dashed("<blue>").with_dash("1 \"2"),
        nasty.into(),
    ));
    let svg = chart_svg(&chart, 500.0, 300.0);
    assert_valid_svg(&svg);
    assert!(svg.contains(escaped));
    assert!(!svg.contains("a<b>") && !svg.contains("onload=\"x"));
    assert!(!svg.contains('\u{1}'));

    let mut scene = cube_scene(10);
    scene.title = nasty.into();
    scene.axis_labels = [nasty.into(), "x&y".into(), "<z>".into()];
    scene.points[0].name = nasty.into();
    scene.polytopes[0].fill = "#abc\"".into();
    let svg = scene_svg(&scene, &View::default(), 500.0, 400.0);
    assert_valid_svg(&svg);
    assert!(svg.contains(escaped) && svg.contains("x&amp;y") && svg.contains("&lt;z&gt;"));
}

#[test]
fn output_is_deterministic() {
    let chart = time_chart();
    assert_eq!(
        chart_svg(&chart, 640.0, 400.0),
        chart_svg(&chart.clone(), 640.0, 400.0)
    );
    let charts = vec![chart.clone(), chart];
    assert_eq!(
        charts_svg(&charts, 2, 300.0, 200.0, "t"),
        charts_svg(&charts, 2, 300.0, 200.0, "t")
    );
    let scene = cube_scene(2000);
    let view = View {
        azimuth_deg: -60.0,
        elevation_deg: 30.0,
    };
    let a = scene_svg(&scene, &view, 600.0, 500.0);
    assert_eq!(a, scene_svg(&scene.clone(), &view, 600.0, 500.0));
    assert_ne!(
        a,
        scene_svg(&scene, &View::default(), 600.0, 500.0),
        "the view must matter"
    );
    let pair = vec![(scene.clone(), view), (scene, View::default())];
    assert_eq!(
        scenes_svg(&pair, 2, 300.0, 300.0, "x"),
        scenes_svg(&pair, 2, 300.0, 300.0, "x")
    );
    // Coordinates are written with at most 2 decimals.
    for (i, _) in a.match_indices('.') {
        let decimals = a[i + 1..].chars().take_while(char::is_ascii_digit).count();
        assert!(
            decimals <= 2,
            "long number near {:?}",
            &a[i.saturating_sub(10)..i + 10]
        );
    }
}

// ---------------------------------------------------------------------------------------------
// 3-D scenes
// ---------------------------------------------------------------------------------------------

#[test]
fn a_unit_cube_has_six_quadrilateral_faces_in_order() {
    let (normals, offsets, mut vertices) = cube(0.0, 1.0);
    // Duplicates and a non-finite vertex are ignored.
    vertices.push([1.0, 1.0, 1.0]);
    vertices.push([f64::NAN, 0.0, 0.0]);
    let faces = polytope_faces(&normals, &offsets, &vertices, 1e-9);
    assert_eq!(faces.len(), 6);
    for (face, (n, b)) in faces.iter().zip(normals.iter().zip(&offsets)) {
        assert_eq!(face.len(), 4, "{face:?}");
        for (i, v) in face.iter().enumerate() {
            let dot = n[0] * v[0] + n[1] * v[1] + n[2] * v[2];
            assert!((dot - b).abs() < 1e-12, "{v:?} not on facet {n:?}");
            let w = face[(i + 1) % face.len()];
            let differing = (0..3).filter(|&k| (v[k] - w[k]).abs() > 0.5).count();
            assert_eq!(differing, 1, "{v:?} and {w:?} do not share an edge");
        }
        // Counter-clockwise seen from outside: the polygon's normal is the facet's.
        let mut area = [0.0; 3];
        for (i, a) in face.iter().enumerate() {
            let c = face[(i + 1) % face.len()];
            area[0] += a[1] * c[2] - a[2] * c[1];
            area[1] += a[2] * c[0] - a[0] * c[2];
            area[2] += a[0] * c[1] - a[1] * c[0];
        }
        let along = area[0] * n[0] + area[1] * n[1] + area[2] * n[2];
        assert!(along > 0.0, "face {face:?} is clockwise around {n:?}");
    }
}

#[test]
fn facets_with_too_few_vertices_are_skipped() {
    let (mut normals, mut offsets, vertices) = cube(-1.0, 1.0);
    // A plane touching the cube in one corner and one through an edge only.
    normals.push([1.0, 1.0, 1.0]);
    offsets.push(3.0);
    normals.push([1.0, 1.0, 0.0]);
    offsets.push(2.0);
    normals.push([0.0, 0.0, 0.0]);
    offsets.push(0.0);
    let faces = polytope_faces(&normals, &offsets, &vertices, 1e-9);
    assert_eq!(faces.len(), 6);
    assert!(polytope_faces(&normals, &offsets, &[], 1e-9).is_empty());
    assert!(polytope_faces(&[], &[], &vertices, 1e-9).is_empty());
    // Mismatched lengths: only the pairs are used.
    assert_eq!(
        polytope_faces(&normals[..2], &offsets, &vertices, f64::NAN).len(),
        2
    );
}

#[test]
fn the_view_basis_is_orthonormal_and_z_is_up() {
    for (az, el) in [
        (35.0, 25.0),
        (0.0, 0.0),
        (-60.0, 30.0),
        (200.0, -40.0),
        (f64::NAN, 10.0),
    ] {
        let view = View {
            azimuth_deg: az,
            elevation_deg: el,
        };
        let b = view.basis();
        for i in 0..3 {
            for j in 0..3 {
                let d: f64 = (0..3).map(|k| b[i][k] * b[j][k]).sum();
                let expected = if i == j { 1.0 } else { 0.0 };
                assert!((d - expected).abs() < 1e-12, "{az} {el}: {b:?}");
            }
        }
        // right x up = toward the viewer (right-handed)
        let c = [
            b[0][1] * b[1][2] - b[0][2] * b[1][1],
            b[0][2] * b[1][0] - b[0][0] * b[1][2],
            b[0][0] * b[1][1] - b[0][1] * b[1][0],
        ];
        assert!((0..3).all(|k| (c[k] - b[2][k]).abs() < 1e-12));
        assert!(
            view.project([0.0, 0.0, 1.0])[1] >= 0.0,
            "+z must not point down"
        );
        assert!((0..3).all(|k| (view.direction()[k] - b[2][k]).abs() < 1e-15));
    }
    let front = View {
        azimuth_deg: 0.0,
        elevation_deg: 0.0,
    };
    let d = front.direction();
    assert!((d[0] - 1.0).abs() < 1e-12 && d[1].abs() < 1e-12 && d[2].abs() < 1e-12);
}

/// The byte offset at which the first element with `stroke="color"` starts.
fn first_use(svg: &str, color: &str) -> usize {
    svg.find(&format!(r#"stroke="{color}""#))
        .unwrap_or_else(|| panic!("{color} not drawn"))
}

#[test]
fn nearer_points_are_drawn_after_farther_ones() {
    for view in [
        View::default(),
        View {
            azimuth_deg: -60.0,
            elevation_deg: 30.0,
        },
        View {
            azimuth_deg: 200.0,
            elevation_deg: -45.0,
        },
        View {
            azimuth_deg: 90.0,
            elevation_deg: 89.0,
        },
    ] {
        let d = view.direction();
        let near = PointSet3::new("near", vec![d.map(|v| 5.0 * v)], "#00aa00");
        let far = PointSet3::new("far", vec![d.map(|v| -5.0 * v)], "#aa0000");
        let middle = PointSet3::new("mid", vec![[0.0; 3], [1.0, 2.0, 3.0]], "#0000aa");
        for order in [
            [&near, &far, &middle],
            [&far, &middle, &near],
            [&middle, &near, &far],
        ] {
            let scene = Scene3 {
                points: order.map(Clone::clone).to_vec(),
                ..Scene3::default()
            };
            let svg = scene_svg(&scene, &view, 400.0, 400.0);
            assert_valid_svg(&svg);
            // Skip the legend, drawn last.
            let body = &svg[..svg.find("<rect x=\"8\"").unwrap_or(svg.len())];
            let (n, f) = (first_use(body, "#00aa00"), first_use(body, "#aa0000"));
            assert!(f < n, "far drawn after near for {view:?}");
        }
    }
}

#[test]
fn points_inside_a_convex_polytope_lie_between_its_back_and_front_faces() {
    let (normals, offsets, vertices) = cube(-1.0, 1.0);
    let faces = polytope_faces(&normals, &offsets, &vertices, 1e-9);
    for view in [
        View::default(),
        View {
            azimuth_deg: 130.0,
            elevation_deg: -20.0,
        },
    ] {
        let mut centre = PointSet3::new("centre", vec![[0.2, -0.3, 0.1]], "#00ff00");
        centre.radius = 3.0;
        let scene = Scene3 {
            points: vec![centre],
            polytopes: vec![Polytope3::new("cube", faces.clone(), "#0000ff")],
            ..Scene3::default()
        };
        let svg = scene_svg(&scene, &view, 400.0, 400.0);
        assert_valid_svg(&svg);
        let point = first_use(&svg, "#00ff00");
        // Faces turned away from the viewer have dashed edges, the others solid ones.
        let face_tags: Vec<(usize, bool)> = svg
            .match_indices("<path d=\"")
            .filter(|(i, _)| {
                svg[*i..]
                    .split('>')
                    .next()
                    .is_some_and(|t| t.contains("fill-opacity"))
            })
            .map(|(i, _)| {
                (
                    i,
                    svg[i..]
                        .split('>')
                        .next()
                        .is_some_and(|t| t.contains("stroke-dasharray")),
                )
            })
            .collect();
        assert_eq!(face_tags.len(), 6);
        assert_eq!(
            face_tags.iter().filter(|f| f.1).count(),
            3,
            "3 back faces for {view:?}"
        );
        for (at, back) in face_tags {
            assert_eq!(
                at < point,
                back,
                "face at {at}, point at {point}, back: {back}"
            );
        }
    }
}

#[test]
fn nan_empty_and_absurd_scene_inputs_do_not_panic() {
    let mut nasty = cube_scene(50);
    nasty.points[0].points.push([f64::NAN, 0.0, 0.0]);
    nasty.points[1].points.push([f64::INFINITY; 3]);
    nasty.points[1].radius = f64::NAN;
    nasty.points[1].opacity = -3.0;
    nasty.points.push(PointSet3 {
        max_points: Some(0),
        ..PointSet3::new("none", vec![[0.0; 3]], "red")
    });
    nasty.polytopes[0]
        .faces
        .push(vec![[0.0; 3], [1.0, 0.0, 0.0]]);
    nasty.polytopes[0]
        .faces
        .push(vec![[0.0; 3], [f64::NAN; 3], [1.0, 1.0, 0.0]]);
    nasty.polytopes[0].fill_opacity = f64::NAN;
    nasty.paths[0].points.insert(1, [f64::NAN; 3]);
    nasty
        .paths
        .push(Path3::new("empty", vec![], Style::dashed("blue")));
    let single = Scene3 {
        points: vec![PointSet3::new("one", vec![[3.0, 3.0, 3.0]], "red")],
        ..Scene3::default()
    };
    let flat = Scene3 {
        points: vec![PointSet3::new(
            "flat",
            vec![[0.0, 0.0, 1.0], [1.0, 2.0, 1.0]],
            "red",
        )],
        ..Scene3::default()
    };
    let huge = Scene3 {
        points: vec![PointSet3::new(
            "huge",
            vec![[1e300, -1e300, 0.0], [-1e300, 1e300, 1.0]],
            "red",
        )],
        ..Scene3::default()
    };
    let views = [
        View::default(),
        View {
            azimuth_deg: f64::NAN,
            elevation_deg: f64::INFINITY,
        },
        View {
            azimuth_deg: 0.0,
            elevation_deg: 90.0,
        },
        View {
            azimuth_deg: 45.0,
            elevation_deg: -90.0,
        },
    ];
    for scene in [&nasty, &single, &flat, &huge, &Scene3::default()] {
        for view in &views {
            for (w, h) in [(500.0, 400.0), (f64::NAN, 0.0), (30.0, 30.0)] {
                assert_valid_svg(&scene_svg(scene, view, w, h));
            }
        }
    }
    assert_valid_svg(&scenes_svg(&[], 3, 300.0, 300.0, ""));
    let all: Vec<(Scene3, View)> = [nasty, single, flat, huge].into_iter().zip(views).collect();
    assert_valid_svg(&scenes_svg(&all, 0, 300.0, 300.0, "all"));
    assert_valid_svg(&scenes_svg(&all, 3, 300.0, 300.0, "(a) (b) (c)"));
}

#[test]
fn scene_coordinates_stay_inside_the_document() {
    let svg = scene_svg(&cube_scene(500), &View::default(), 500.0, 400.0);
    assert_valid_svg(&svg);
    for c in all_coordinates(&svg) {
        assert!((-20.0..=520.0).contains(&c), "coordinate {c}");
    }
}

#[test]
fn sixty_thousand_points_stay_small_and_thinning_is_deterministic() {
    let scene = cube_scene(60_000);
    let svg = scene_svg(&scene, &View::default(), 800.0, 700.0);
    assert_valid_svg(&svg);
    assert!(svg.len() < 5_000_000, "{} bytes", svg.len());

    let mut thin = scene.clone();
    for set in &mut thin.points {
        set.max_points = Some(1000);
    }
    let small = scene_svg(&thin, &View::default(), 800.0, 700.0);
    assert_valid_svg(&small);
    assert!(
        small.len() * 10 < svg.len(),
        "{} vs {} bytes",
        small.len(),
        svg.len()
    );
    assert_eq!(small, scene_svg(&thin, &View::default(), 800.0, 700.0));
    // A limit above the number of points changes nothing.
    let mut loose = scene;
    for set in &mut loose.points {
        set.max_points = Some(1_000_000);
    }
    assert_eq!(scene_svg(&loose, &View::default(), 800.0, 700.0), svg);
}

#[test]
fn legends_list_named_items_only() {
    let mut scene = cube_scene(20);
    scene.points[1].name.clear();
    let svg = scene_svg(&scene, &View::default(), 500.0, 400.0);
    assert!(svg.contains(">feasible<") && svg.contains(">P<") && svg.contains(">path<"));
    assert!(!svg.contains(">forbidden<"));
    let unnamed = Series::new("", vec![0.0, 1.0], vec![0.0, 1.0], Style::palette(1));
    let named = Series::new(
        "named",
        vec![0.0, 1.0],
        vec![1.0, 0.0],
        Style::points(PALETTE[2]),
    );
    let legend_box = r##"stroke="#BBBBBB""##;
    let chart = Chart {
        series: vec![unnamed.clone()],
        ..Chart::default()
    };
    assert!(!chart_svg(&chart, 400.0, 300.0).contains(legend_box));
    let chart = Chart {
        series: vec![unnamed, named],
        ..Chart::default()
    };
    let svg = chart_svg(&chart, 400.0, 300.0);
    assert_eq!(svg.matches(legend_box).count(), 1);
    assert_eq!(texts(&svg).iter().filter(|t| *t == "named").count(), 1);
    assert!(!texts(&svg).iter().any(String::is_empty));
}
