//! Tests of the SVG figures.

use super::*;
use crate::system::{Boundary, SimBox};

fn read(path: &Path) -> String {
    std::fs::read_to_string(path).unwrap()
}

/// The trimmed contents of every `<text>` element.
fn texts(svg: &str) -> Vec<String> {
    svg.split("<text")
        .skip(1)
        .filter_map(|t| {
            let body = &t[t.find('>')? + 1..];
            Some(body[..body.find("</text>")?].trim().to_string())
        })
        .collect()
}

fn has_text(svg: &str, text: &str) -> bool {
    texts(svg).iter().any(|t| t == text)
}

fn assert_svg(svg: &str, title: &str) {
    assert!(svg.starts_with("<svg"), "{}", &svg[..svg.len().min(80)]);
    assert!(svg.trim_end().ends_with("</svg>"));
    assert!(
        has_text(svg, title),
        "title '{title}' missing: {:?}",
        texts(svg)
    );
}

#[test]
fn line_chart_with_band_legend_and_dashes() {
    let d = tempfile::tempdir().unwrap();
    let p = d.path().join("iof.svg");
    let t: Vec<f64> = (0..50).map(|k| f64::from(k) * 2e-8).collect();
    let a = Series::new(
        "IOF",
        t.iter().map(|&t| (t, 1.0 - (-t / 3e-7).exp())).collect(),
    )
    .with_band(
        t.iter()
            .map(|&t| (t, 0.9 * (1.0 - (-t / 3e-7).exp()), 1.0))
            .collect(),
    );
    let b = Series::new("NBL", t.iter().map(|&t| (t, (-t / 3e-7).exp())).collect()).dashed();
    line_chart(
        &p,
        "IOF and NBL vs time",
        &Axis::linear("t (s)"),
        &Axis::linear("value"),
        &[a, b],
    )
    .unwrap();
    let s = read(&p);
    assert_svg(&s, "IOF and NBL vs time");
    assert!(has_text(&s, "IOF") && has_text(&s, "NBL"), "legend entries");
    assert!(s.contains("<polygon"), "band drawn as a filled polygon");
    assert!(has_text(&s, "t (s)"));
    assert!(!d.path().join(".iof.svg.tmp").exists());
}

#[test]
fn log_axes_with_zero_and_negative_values_do_not_panic() {
    let d = tempfile::tempdir().unwrap();
    let p = d.path().join("wp.svg");
    let s1 = Series::new(
        "rk4",
        vec![
            (0.0, 1.0),
            (1e-3, 0.0),
            (1e-2, 1e-4),
            (1e-1, 1e-6),
            (f64::NAN, 1.0),
            (1.0, -1.0),
        ],
    )
    .with_markers()
    .with_band(vec![(1e-3, 0.0, 1e-3), (1e-2, 1e-5, 1e-3)]);
    let s2 = Series::new("dopri5", vec![(2e-3, 3e-5), (2e-2, 3e-7)]).scatter();
    let s3 = Series::new("radau", vec![(5e-3, 3e-5), (5e-2, 3e-9)]).with_markers();
    line_chart(
        &p,
        "Work-precision",
        &Axis::log("wall time (s)"),
        &Axis::log("error"),
        &[s1, s2, s3],
    )
    .unwrap();
    let s = read(&p);
    assert_svg(&s, "Work-precision");
    for label in ["1e-6", "1e-4", "0.001", "0.1", "rk4", "dopri5", "radau"] {
        assert!(has_text(&s, label), "{label} missing: {:?}", texts(&s));
    }
    // All-zero data on a log axis: nothing drawable, still a chart.
    let z = Series::new("zeros", vec![(0.0, 0.0), (1.0, 0.0)]);
    line_chart(&p, "zeros", &Axis::log("x"), &Axis::log("y"), &[z]).unwrap();
    assert_svg(&read(&p), "zeros");
}

#[test]
fn empty_series_and_no_series_do_not_panic() {
    let d = tempfile::tempdir().unwrap();
    let p = d.path().join("empty.svg");
    line_chart(&p, "nothing", &Axis::linear("x"), &Axis::linear("y"), &[]).unwrap();
    assert_svg(&read(&p), "nothing");
    let e = Series::new("empty", vec![]).with_band(vec![]);
    let one = Series::new("one point", vec![(1.0, 2.0)]);
    line_chart(
        &p,
        "empty series",
        &Axis::linear("x"),
        &Axis::log("y"),
        &[e, one],
    )
    .unwrap();
    assert_svg(&read(&p), "empty series");
}

#[test]
fn explicit_ranges_clip_and_bad_ranges_fail_clearly() {
    let d = tempfile::tempdir().unwrap();
    let p = d.path().join("g.svg");
    let g = Series::new(
        "g(r)",
        (0..100)
            .map(|k| (f64::from(k) * 0.05, 1.0 + (f64::from(k)).sin()))
            .collect(),
    );
    let x = Axis::linear("r / d").with_range(0.0, 3.0);
    let y = Axis::linear("g").with_range(0.0, 1.5);
    line_chart(&p, "g(r)", &x, &y, std::slice::from_ref(&g)).unwrap();
    assert_svg(&read(&p), "g(r)");
    let bad = Axis::log("g").with_range(-1.0, 1.0);
    let e = line_chart(&p, "bad", &x, &bad, &[g])
        .unwrap_err()
        .to_string();
    assert!(e.contains("'g'") && e.contains("range"), "{e}");
}

#[test]
fn panels_hold_every_panel_title() {
    let d = tempfile::tempdir().unwrap();
    let p = d.path().join("fig2.svg");
    let mk = |k: usize| -> Panel {
        (
            format!("({}) panel", ['a', 'b', 'c'][k]),
            Axis::linear("t (µs)"),
            Axis::linear("IOF"),
            vec![Series::new(
                "mono",
                vec![(0.0, 0.0), (1.0, 0.5 + k as f64 * 0.1)],
            )],
        )
    };
    let figs = [mk(0), mk(1), mk(2)];
    panels(&p, "Figure 2", &figs, 2).unwrap();
    let s = read(&p);
    assert_svg(&s, "Figure 2");
    for t in ["(a) panel", "(b) panel", "(c) panel"] {
        assert!(has_text(&s, t), "{t}");
    }
    panels(&p, "no panels", &[], 0).unwrap();
    assert_svg(&read(&p), "no panels");
}

fn count(haystack: &str, needle: &str) -> usize {
    haystack.matches(needle).count()
}

#[test]
fn snapshot_has_one_circle_per_particle_to_scale() {
    let d = tempfile::tempdir().unwrap();
    let p = d.path().join("snapshot.svg");
    let side = 2e-6;
    let b = SimBox::new(side, Boundary::Periodic);
    let pts = vec![
        [5e-7, 5e-7],
        [1.5e-6, 1.5e-6],
        [-1e-7, 1e-6],
        [2.1e-6, 3e-7],
    ];
    let radii = vec![1e-7, 1e-7, 8e-8, 1.2e-7];
    let species = vec![0, 0, 1, 1];
    snapshot(&p, &pts, &radii, &species, &b, "Snapshot <t = 1 µs>").unwrap();
    let s = read(&p);
    assert_svg(&s, "Snapshot &lt;t = 1 µs&gt;");
    assert_eq!(count(&s, "<circle"), pts.len());
    // To scale: radius in pixels = R · 640 px / (1.04 · side), and every
    // centre inside the (periodic) box.
    let k = 640.0 / (1.04 * side);
    let rs: Vec<f64> = s
        .match_indices(" r=\"")
        .map(|(i, m)| {
            let rest = &s[i + m.len()..];
            rest[..rest.find('"').unwrap()].parse().unwrap()
        })
        .collect();
    for (r_px, r) in rs.iter().zip(&radii) {
        assert!((r_px - r * k).abs() < 1e-3, "{r_px} vs {}", r * k);
    }
    let cxs: Vec<f64> = s
        .match_indices("cx=\"")
        .map(|(i, m)| {
            let rest = &s[i + m.len()..];
            rest[..rest.find('"').unwrap()].parse().unwrap()
        })
        .collect();
    let (lo, hi) = (80.0 + 0.02 * side * k, 80.0 + 1.02 * side * k);
    assert!(cxs.iter().all(|&x| x >= lo - 1e-9 && x < hi), "{cxs:?}");
    assert!(s.contains("A: 2 particles") && s.contains("B: 2 particles"));

    // Open box: nothing wrapped, the view grows to hold everything.
    let o = SimBox::new(side, Boundary::Open);
    let far = vec![[5e-7, 5e-7], [6e-6, -1e-6], [f64::NAN, 0.0]];
    snapshot(&p, &far, &[1e-7; 3], &[0, 1, 2], &o, "open").unwrap();
    let s = read(&p);
    assert_eq!(count(&s, "<circle"), 2);
    assert!(s.contains("1 with a non-finite position"));
    assert!(snapshot(&p, &far, &[1e-7], &[0], &o, "bad").is_err());

    // 2000 particles: one circle each.
    let n = 2000;
    let many: Vec<[f64; 2]> = (0..n)
        .map(|i| [f64::from(i % 45) * 7.7e-7, f64::from(i / 45) * 7.7e-7])
        .collect();
    let big = SimBox::new(3.5e-5, Boundary::Periodic);
    let sp: Vec<u8> = (0..n).map(|i| (i % 2) as u8).collect();
    snapshot(&p, &many, &vec![1e-7; n as usize], &sp, &big, "N = 2000").unwrap();
    assert_eq!(count(&read(&p), "<circle"), n as usize);
}

/// Writes sample figures into `$CAPFILM_GALLERY` for looking at by eye:
/// `CAPFILM_GALLERY=/tmp/g cargo test --release gallery -- --ignored`.
#[test]
#[ignore]
fn gallery() {
    let Some(dir) = std::env::var_os("CAPFILM_GALLERY") else {
        return;
    };
    let dir = std::path::PathBuf::from(dir);
    std::fs::create_dir_all(&dir).unwrap();
    let t: Vec<f64> = (0..60).map(|k| f64::from(k) * 2e-8).collect();
    let iof = Series::new(
        "IOF",
        t.iter()
            .map(|&t| (t, 0.8 * (1.0 - (-t / 3e-7).exp())))
            .collect(),
    )
    .with_band(
        t.iter()
            .map(|&t| {
                (
                    t,
                    0.7 * (1.0 - (-t / 3e-7).exp()),
                    0.9 * (1.0 - (-t / 3e-7).exp()),
                )
            })
            .collect(),
    );
    let nbl = Series::new(
        "NBL",
        t.iter()
            .map(|&t| (t, 0.2 + 0.8 * (-t / 3e-7).exp()))
            .collect(),
    )
    .dashed();
    line_chart(
        &dir.join("lines.svg"),
        "IOF and NBL vs time",
        &Axis::linear("t (s)"),
        &Axis::linear("value"),
        &[iof.clone(), nbl.clone()],
    )
    .unwrap();
    let wp: Vec<Series> = ["euler", "rk4", "dopri5", "rosenbrock"]
        .iter()
        .enumerate()
        .map(|(k, name)| {
            let order = [1.0, 4.0, 5.0, 3.0][k];
            Series::new(
                *name,
                (0..6)
                    .map(|j| {
                        let h = 10f64.powf(-1.0 - 0.5 * f64::from(j));
                        (1e-3 / h * (1.0 + k as f64), h.powf(order))
                    })
                    .collect(),
            )
            .with_markers()
        })
        .collect();
    line_chart(
        &dir.join("wp.svg"),
        "Work-precision",
        &Axis::log("wall time (s)"),
        &Axis::log("error"),
        &wp,
    )
    .unwrap();
    let g = Series::new(
        "g(r)",
        (1..200)
            .map(|k| {
                let r = f64::from(k) * 0.02;
                (
                    r,
                    if r < 1.0 {
                        0.0
                    } else {
                        1.0 + (-(r - 1.0) * 2.0).exp() * (8.0 * r).cos()
                    },
                )
            })
            .collect(),
    );
    let figs: Vec<Panel> = vec![
        (
            "(a) IOF".into(),
            Axis::linear("t (s)"),
            Axis::linear("IOF"),
            vec![iof],
        ),
        (
            "(b) NBL".into(),
            Axis::linear("t (s)"),
            Axis::log("NBL"),
            vec![nbl],
        ),
        (
            "(c) g(r)".into(),
            Axis::linear("r / d").with_range(0.0, 3.0),
            Axis::linear("g"),
            vec![g],
        ),
    ];
    panels(&dir.join("panels.svg"), "Figure 2: mono 100 nm", &figs, 3).unwrap();
    let n = 2000;
    let side = 3.5e-5;
    let mut s: u64 = 12345;
    let mut rnd = || {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        (s >> 11) as f64 / (1u64 << 53) as f64
    };
    let pts: Vec<[f64; 2]> = (0..n)
        .map(|_| [rnd() * side * 1.1 - 0.05 * side, rnd() * side])
        .collect();
    let sp: Vec<u8> = (0..n).map(|i| (i % 2) as u8).collect();
    let radii: Vec<f64> = sp
        .iter()
        .map(|&s| if s == 0 { 8e-8 } else { 1.2e-7 })
        .collect();
    snapshot(
        &dir.join("snapshot.svg"),
        &pts,
        &radii,
        &sp,
        &SimBox::new(side, Boundary::Periodic),
        "binary 80/120 nm, t = 1 µs",
    )
    .unwrap();
    snapshot(
        &dir.join("snapshot_open.svg"),
        &[[0.0, 0.0], [3e-7, 1e-7], [1.4e-6, 1.0e-6]],
        &[1e-7; 3],
        &[0; 3],
        &SimBox::new(1e-6, Boundary::Open),
        "two particles",
    )
    .unwrap();
}
