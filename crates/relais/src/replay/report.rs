//! The replay's files: trajectory.csv, truth.tum / estimate.tum / ekf.tum, events.csv,
//! timings.csv, report.md with SVG plots, and frames with the wireframe overlaid.

use std::fmt::Write as _;
use std::path::Path;

use nalgebra::{UnitQuaternion, Vector3};
use relais_pose_oi::Pose;
use relais_sim::World;
use relais_supply_fsm::{Source, State};

use super::metrics::{Stats, Summary};
use super::Replay;

fn write(dir: &Path, name: &str, text: &str) -> Result<(), String> {
    std::fs::write(dir.join(name), text).map_err(|e| format!("{}: {e}", dir.join(name).display()))
}

/// A TUM line: t, camera centre, R_WC as (qx, qy, qz, qw).
pub(crate) fn tum(t: f64, p: &Pose) -> String {
    let c = p.camera_centre();
    let q = UnitQuaternion::from_rotation_matrix(&p.r_cw.inverse());
    format!(
        "{t:.3} {:.6} {:.6} {:.6} {:.9} {:.9} {:.9} {:.9}\n",
        c.x, c.y, c.z, q.i, q.j, q.k, q.w
    )
}

/// trajectory.csv's pose cells: the camera centre x, y, z and R_CW as qw, qx, qy, qz.
pub(crate) fn pose_cells(p: &Pose) -> String {
    relais_sim::pose_csv_cells(p, [4, 6])
}

/// A number for a CSV cell, empty when it is not finite.
pub(crate) fn f(v: f64) -> String {
    if v.is_finite() {
        format!("{v:.4}")
    } else {
        String::new()
    }
}

fn stats_row(name: &str, s: &Stats, unit: &str) -> String {
    format!(
        "| {name} | {} | {} | {} | {} {unit} |\n",
        s.n,
        f(s.mean),
        f(s.p95),
        f(s.max)
    )
}

/// A plotted series: name, colour, points.
pub(crate) type Series<'a> = (&'a str, &'a str, Vec<(f64, f64)>);

const STATE_COLOURS: [(State, &str); 4] = [
    (State::Initialisation, "#dddddd"),
    (State::VisionDominant, "#e6f2ff"),
    (State::AssistDominant, "#ffe6f7"),
    (State::Reinitialisation, "#fff2cc"),
];

/// A line plot with the states shaded behind it.
pub(crate) fn plot(
    title: &str,
    y_label: &str,
    y_max: f64,
    states: &[(f64, State)],
    series: &[Series<'_>],
) -> String {
    let (w, h, l, r, t, b) = (900.0, 300.0, 60.0, 20.0, 30.0, 40.0);
    let x_max = states.last().map_or(1.0, |s| s.0).max(1.0);
    let sx = |x: f64| l + (x / x_max) * (w - l - r);
    let sy = |y: f64| h - b - (y.min(y_max).max(0.0) / y_max) * (h - t - b);
    let mut s = format!("<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{w}\" height=\"{h}\" font-family=\"sans-serif\" font-size=\"12\">\n<text x=\"{l}\" y=\"18\" font-size=\"14\">{title}</text>\n");
    for win in states.windows(2) {
        let colour = STATE_COLOURS
            .iter()
            .find(|c| c.0 == win[0].1)
            .map_or("#fff", |c| c.1);
        let _ = writeln!(
            s,
            "<rect x=\"{:.1}\" y=\"{t}\" width=\"{:.1}\" height=\"{:.1}\" fill=\"{colour}\"/>",
            sx(win[0].0),
            sx(win[1].0) - sx(win[0].0),
            h - t - b
        );
    }
    let _ = writeln!(s, "<line x1=\"{l}\" y1=\"{}\" x2=\"{}\" y2=\"{}\" stroke=\"black\"/><line x1=\"{l}\" y1=\"{t}\" x2=\"{l}\" y2=\"{}\" stroke=\"black\"/>", h - b, w - r, h - b, h - b);
    for k in 0..=5 {
        let y = y_max * f64::from(k) / 5.0;
        let _ = writeln!(
            s,
            "<text x=\"{}\" y=\"{:.1}\" text-anchor=\"end\">{y:.1}</text>",
            l - 4.0,
            sy(y) + 4.0
        );
    }
    let steps = 6;
    for k in 0..=steps {
        let x = x_max * f64::from(k) / f64::from(steps);
        let _ = writeln!(
            s,
            "<text x=\"{:.1}\" y=\"{}\" text-anchor=\"middle\">{x:.0}</text>",
            sx(x),
            h - b + 16.0
        );
    }
    let _ = writeln!(s, "<text x=\"{}\" y=\"{}\" text-anchor=\"middle\">time (s)</text><text x=\"14\" y=\"{}\" transform=\"rotate(-90 14 {})\" text-anchor=\"middle\">{y_label}</text>", (l + w - r) / 2.0, h - 6.0, h / 2.0, h / 2.0);
    for (i, (name, colour, pts)) in series.iter().enumerate() {
        let mut path = String::new();
        let mut pen_up = true;
        for (x, y) in pts {
            if !y.is_finite() {
                pen_up = true;
                continue;
            }
            let _ = write!(
                path,
                "{}{:.1},{:.1} ",
                if pen_up { "M" } else { "L" },
                sx(*x),
                sy(*y)
            );
            pen_up = false;
        }
        let _ = writeln!(
            s,
            "<path d=\"{path}\" fill=\"none\" stroke=\"{colour}\" stroke-width=\"1.2\"/>"
        );
        let _ = writeln!(
            s,
            "<text x=\"{}\" y=\"{}\" fill=\"{colour}\">{name}</text>",
            w - r - 200.0,
            t + 14.0 + 14.0 * i as f64
        );
    }
    s.push_str("</svg>\n");
    s
}

/// Top view (x, y in W) of trajectories, equal axes, with the building's footprint.
pub(crate) fn top_view(footprint: &[[[f64; 3]; 2]], series: &[Series<'_>]) -> String {
    let all = series
        .iter()
        .flat_map(|s| s.2.iter())
        .chain(
            footprint
                .iter()
                .flat_map(|s| s.iter())
                .map(|p| (p[0], p[1]))
                .collect::<Vec<_>>()
                .iter(),
        )
        .copied()
        .filter(|p| p.0.is_finite() && p.1.is_finite())
        .collect::<Vec<_>>();
    let (x0, x1) = all
        .iter()
        .fold((f64::MAX, f64::MIN), |a, p| (a.0.min(p.0), a.1.max(p.0)));
    let (y0, y1) = all
        .iter()
        .fold((f64::MAX, f64::MIN), |a, p| (a.0.min(p.1), a.1.max(p.1)));
    let size = 600.0;
    let span = (x1 - x0).max(y1 - y0).max(1.0) * 1.05;
    let sx = |x: f64| 20.0 + (x - x0) / span * size;
    let sy = |y: f64| 20.0 + size - (y - y0) / span * size;
    let mut s = format!("<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{}\" height=\"{}\" font-family=\"sans-serif\" font-size=\"12\">\n", size + 40.0, size + 40.0);
    for seg in footprint {
        let _ = writeln!(s, "<line x1=\"{:.1}\" y1=\"{:.1}\" x2=\"{:.1}\" y2=\"{:.1}\" stroke=\"#444\" stroke-width=\"3\"/>", sx(seg[0][0]), sy(seg[0][1]), sx(seg[1][0]), sy(seg[1][1]));
    }
    for (i, (name, colour, pts)) in series.iter().enumerate() {
        for (x, y) in pts.iter().filter(|p| p.0.is_finite() && p.1.is_finite()) {
            let _ = writeln!(
                s,
                "<circle cx=\"{:.1}\" cy=\"{:.1}\" r=\"1.3\" fill=\"{colour}\"/>",
                sx(*x),
                sy(*y)
            );
        }
        let _ = writeln!(
            s,
            "<text x=\"30\" y=\"{}\" fill=\"{colour}\">{name}</text>",
            40.0 + 14.0 * i as f64
        );
    }
    let _ = writeln!(
        s,
        "<text x=\"30\" y=\"{}\">W x → (m), y ↑; 10 m = {:.0} px</text>",
        size + 30.0,
        10.0 / span * size
    );
    s.push_str("</svg>\n");
    s
}

pub(crate) fn draw_line(
    rgb: &mut [u8],
    w: usize,
    h: usize,
    a: (f64, f64),
    b: (f64, f64),
    colour: [u8; 3],
) {
    let n = ((b.0 - a.0).abs().max((b.1 - a.1).abs()).ceil() as usize).clamp(1, 4000);
    for i in 0..=n {
        let s = i as f64 / n as f64;
        let (x, y) = (a.0 + (b.0 - a.0) * s, a.1 + (b.1 - a.1) * s);
        for (dx, dy) in [(0, 0), (1, 0), (0, 1)] {
            let (xi, yi) = (x.round() as i64 + dx, y.round() as i64 + dy);
            if xi >= 0 && yi >= 0 && (xi as usize) < w && (yi as usize) < h {
                let o = 3 * (yi as usize * w + xi as usize);
                rgb[o..o + 3].copy_from_slice(&colour);
            }
        }
    }
}

fn overlay_png(
    world: &mut World,
    k: usize,
    pose: &Pose,
    colour: [u8; 3],
    path: &Path,
) -> Result<(), String> {
    let [w, h] = world.scenario.camera.size;
    let (w, h) = (w as usize, h as usize);
    let mut grey = vec![0u8; w * h];
    world.render(k, &mut grey);
    let mut rgb: Vec<u8> = grey.iter().flat_map(|g| [*g, *g, *g]).collect();
    let camera = *world.camera();
    for seg in &world.scene.wireframe {
        let (a, b) = (
            pose.transform(&Vector3::from(seg[0])),
            pose.transform(&Vector3::from(seg[1])),
        );
        if a.z < 0.5 || b.z < 0.5 {
            continue;
        }
        if let (Ok(pa), Ok(pb)) = (camera.project(&a), camera.project(&b)) {
            draw_line(&mut rgb, w, h, (pa.x, pa.y), (pb.x, pb.y), colour);
        }
    }
    write_rgb_png(path, &rgb, w, h)
}

/// Writes an 8-bit RGB image (rows of `w` pixels, 3 bytes each) as PNG.
pub(crate) fn write_rgb_png(path: &Path, rgb: &[u8], w: usize, h: usize) -> Result<(), String> {
    let file = std::fs::File::create(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let mut enc = png::Encoder::new(std::io::BufWriter::new(file), w as u32, h as u32);
    enc.set_color(png::ColorType::Rgb);
    enc.set_depth(png::BitDepth::Eight);
    let mut writer = enc.write_header().map_err(|e| e.to_string())?;
    writer.write_image_data(rgb).map_err(|e| e.to_string())
}

fn summary_md(s: &Summary, r: &Replay) -> String {
    let mut m = String::new();
    let _ = writeln!(
        m,
        "| quantity | n | mean | 95 % | max |\n|---|---|---|---|---|"
    );
    m += &stats_row("vision registration error (px)", &s.vision_px, "px");
    m += &stats_row("vision position error (m)", &s.vision_m, "m");
    m += &stats_row("assistance registration error (px)", &s.assistance_px, "px");
    m += &stats_row("assistance position error (m)", &s.assistance_m, "m");
    m += &stats_row(
        "output registration error, all frames (px)",
        &s.output_px,
        "px",
    );
    m += &stats_row(
        "Kalman-filter baseline registration error (px)",
        &s.ekf_px,
        "px",
    );
    m += &stats_row("Kalman-filter baseline position error (m)", &s.ekf_m, "m");
    m += &stats_row("KLT + RANSAC + OI per vision frame (ms)", &s.track_ms, "ms");
    m += &stats_row("re-initialisation attempt (ms)", &s.reinit_ms, "ms");
    let _ = writeln!(
        m,
        "\nFrames: {} (vision {}, assistance {}, hold {}); first pose at frame {:?}; availability after it (held poses not counted) {:.1} %; vision poses accepted with a registration error above 5 px: {}. Rendering the frames took {:.0} ms ({:.1} ms per frame, not part of the pipeline).",
        s.frames, s.by_source[0], s.by_source[1], s.by_source[2], s.first_pose, 100.0 * s.availability, s.false_acceptances, r.render_ms, r.render_ms / s.frames.max(1) as f64
    );
    let _ = writeln!(
        m,
        "\nUncertainty: the camera centre's normalised estimation error squared against the covariance reported with each pose (trajectory.csv's `nees`; χ² with 3 degrees of freedom when the covariance is honest: mean 3, 95 % of frames within 7.81). Successive frames share their errors (the same tracked points, the same filter state), so a run's frames are worth fewer independent ones (n / τ, τ the NEES series' integrated autocorrelation time); the run's mean NEES is tested against the bounds of that many.\n\n| frames | n | mean NEES | independent frames | 95 % bounds of their mean | within | bounds if all n were independent | share within χ²₃ 95 % |\n|---|---|---|---|---|---|---|---|"
    );
    for (name, n) in ["vision", "assistance"].iter().zip(&s.nees) {
        let within = n.mean >= n.effective_bounds.0 && n.mean <= n.effective_bounds.1;
        let _ = writeln!(
            m,
            "| {name} | {} | {} | {:.1} | {}–{} | {} | {}–{} | {} |",
            n.n,
            f2(n.mean),
            n.effective_n,
            f2(n.effective_bounds.0),
            f2(n.effective_bounds.1),
            if n.n == 0 {
                "–"
            } else if within {
                "yes"
            } else {
                "no"
            },
            f2(n.bounds.0),
            f2(n.bounds.1),
            if n.within_95.is_finite() {
                format!("{:.1} %", 100.0 * n.within_95)
            } else {
                "–".into()
            }
        );
    }
    let _ = writeln!(
        m,
        "\n| event | span (s) | vision lost | vision back after the end (s) |\n|---|---|---|---|"
    );
    for rec in &s.recoveries {
        let back = rec
            .back_after_s
            .map_or("never".to_string(), |b| format!("{b:+.1}"));
        let _ = writeln!(
            m,
            "| {} | {:.1}–{:.1} | {} | {back} |",
            rec.event,
            rec.span.0,
            rec.span.1,
            if rec.lost { "yes" } else { "no" }
        );
    }
    m
}

/// The header of timings.csv.
pub(crate) const TIMINGS_HEADER: &str =
    "t,state,sensors_ms,init_ms,track_ms,accept_ms,reinit_ms,locate_ms,fsm_ms,total_ms,vision_points\n";
/// The header of events.csv.
pub(crate) const EVENTS_HEADER: &str = "t,from,to,transition,reason\n";

/// A timings.csv line.
pub(crate) fn timings_row(t: f64, rec: &relais_localizer::FrameRecord) -> String {
    let tm = &rec.timings;
    format!(
        "{t:.3},{},{:.3},{:.3},{:.3},{:.3},{:.3},{:.3},{:.3},{:.3},{}\n",
        rec.output.state.name(),
        tm.sensors_ms,
        tm.init_ms,
        tm.track_ms,
        tm.accept_ms,
        tm.reinit_ms,
        tm.locate_ms,
        tm.fsm_ms,
        tm.total_ms,
        rec.vision_points
    )
}

/// The calibration in the loop against the truth.
fn self_calibration_md(c: &crate::replay::SelfCalibrationRow) -> String {
    let mut md = String::from(
        "\n## Calibration in the loop\n\n| quantity | found at (s) | error against the truth |\n|---|---|---|\n",
    );
    let none = |what: &str| format!("| {what} | not found by the end | |\n");
    if c.estimated[0] {
        md += &c.r_ci.map_or_else(
            || none("R_CI"),
            |(t, e, r)| format!("| R_CI | {t:.1} | {e:.2}° (residual {r:.2}° over the pairs) |\n"),
        );
    }
    if c.estimated[0] || c.estimated[1] {
        md += &c.r_gw.map_or_else(
            || none("R_GW"),
            |(t, e)| format!("| R_GW (initial; refined online after) | {t:.1} | {e:.2}° |\n"),
        );
    }
    if c.estimated[2] {
        md += &c.lambert_to_w.map_or_else(
            || none("Lambert-93 → W"),
            |(t, a, e0, e30, rms, n)| {
                format!(
                    "| Lambert-93 → W (last fit, {n} fixes, RMS {rms:.2} m) | {t:.1} | {a:.2}°; {e0:.2} m at the W origin, {e30:.2} m 30 m from it |\n"
                )
            },
        );
    }
    md
}

/// The events.csv lines of the frame's transitions (none: empty).
pub(crate) fn event_row(rec: &relais_localizer::FrameRecord) -> String {
    rec.transitions()
        .map(|tr| {
            format!(
                "{:.3},{},{},({}) {},{}\n",
                tr.t,
                tr.from.name(),
                tr.to.name(),
                tr.transition.number(),
                tr.transition.name(),
                tr.rejection.map_or("", |x| x.name())
            )
        })
        .collect()
}

/// A value with two decimals, "–" when not finite.
fn f2(v: f64) -> String {
    if v.is_finite() {
        format!("{v:.2}")
    } else {
        "–".into()
    }
}

/// trajectory.csv's uncertainty cells: σ of the camera centre's x, y, z (W, m) and of
/// the orientation (degrees); empty where there is none.
pub(crate) fn sigma_cells(u: Option<&relais_localizer::Uncertainty>) -> String {
    let Some(u) = u else {
        return ",,,".to_string();
    };
    let s = |i: usize| format!("{:.4}", u.centre_w[(i, i)].max(0.0).sqrt());
    let r = u
        .rotation_sigma_deg
        .map_or(String::new(), |r| format!("{r:.4}"));
    format!("{},{},{},{r}", s(0), s(1), s(2))
}

/// Writes every output file of a replay into `out`.
///
/// # Errors
/// A message naming the file that could not be written.
pub fn write_outputs(r: &Replay, out: &Path) -> Result<(), String> {
    std::fs::create_dir_all(out).map_err(|e| format!("{}: {e}", out.display()))?;
    write_tables(r, out)?;
    write_plots(r, out)?;
    let shown = write_frames(r, out)?;
    write_report_md(r, out, &shown)
}

/// trajectory.csv, the TUM files, events.csv and timings.csv.
fn write_tables(r: &Replay, out: &Path) -> Result<(), String> {
    let s = &r.files.scenario;
    let (mut traj, mut truth, mut est, mut ekf) = (
        String::from("t,x,y,z,qw,qx,qy,qz,source,state,registration_px,position_m,orientation_deg,assistance_px,ekf_px,sigma_x_m,sigma_y_m,sigma_z_m,sigma_rot_deg,nees\n"),
        String::new(),
        String::new(),
        String::new(),
    );
    let mut timings = String::from(TIMINGS_HEADER);
    let mut events = String::from(EVENTS_HEADER);
    for (k, (rec, m)) in r.records.iter().zip(&r.metrics).enumerate() {
        let t = s.frame_time(k);
        let o = &rec.output;
        truth += &tum(t, &r.files.truth[k]);
        if let Some(p) = o.pose {
            est += &tum(t, &p);
            let _ = writeln!(
                traj,
                "{t:.3},{},{},{},{},{},{},{},{},{},{}",
                pose_cells(&p),
                o.source.name(),
                o.state.name(),
                f(m.registration_px),
                f(m.position_m),
                f(m.orientation_deg),
                f(m.assistance_px),
                f(m.ekf_px),
                sigma_cells(rec.uncertainty.as_ref()),
                f(m.nees)
            );
        } else {
            let _ = writeln!(
                traj,
                "{t:.3},,,,,,,,{},{},,,,,,,,,,",
                o.source.name(),
                o.state.name()
            );
        }
        if let Some(p) = rec.ekf_pose {
            ekf += &tum(t, &p);
        }
        timings += &timings_row(t, rec);
        events += &event_row(rec);
    }
    write(out, "trajectory.csv", &traj)?;
    write(out, "truth.tum", &truth)?;
    write(out, "estimate.tum", &est)?;
    write(out, "ekf.tum", &ekf)?;
    write(out, "events.csv", &events)?;
    write(out, "timings.csv", &timings)?;
    Ok(())
}

/// The error plots and the top view.
fn write_plots(r: &Replay, out: &Path) -> Result<(), String> {
    let s = &r.files.scenario;
    let states: Vec<(f64, State)> = r
        .records
        .iter()
        .enumerate()
        .map(|(k, rec)| (s.frame_time(k), rec.output.state))
        .chain(core::iter::once((
            s.frame_time(r.records.len()),
            State::Initialisation,
        )))
        .collect();
    let ts = |k: usize| s.frame_time(k);
    let series = |get: fn(&super::FrameMetrics) -> f64| -> Vec<(f64, f64)> {
        r.metrics
            .iter()
            .enumerate()
            .map(|(k, m)| (ts(k), get(m)))
            .collect()
    };
    write(
        out,
        "registration.svg",
        &plot(
            "Registration error (mean over visible model points)",
            "px",
            50.0,
            &states,
            &[
                ("output", "#c00000", series(|m| m.registration_px)),
                (
                    "assistance (GP-corrected)",
                    "#c000c0",
                    series(|m| m.assistance_px),
                ),
                ("Kalman-filter baseline", "#008000", series(|m| m.ekf_px)),
            ],
        ),
    )?;
    write(
        out,
        "position.svg",
        &plot(
            "Camera position error",
            "m",
            4.0,
            &states,
            &[
                ("output", "#c00000", series(|m| m.position_m)),
                (
                    "assistance (GP-corrected)",
                    "#c000c0",
                    series(|m| m.assistance_m),
                ),
                ("Kalman-filter baseline", "#008000", series(|m| m.ekf_m)),
            ],
        ),
    )?;
    write(
        out,
        "orientation.svg",
        &plot(
            "Camera orientation error",
            "degrees",
            5.0,
            &states,
            &[("output", "#c00000", series(|m| m.orientation_deg))],
        ),
    )?;
    let centre = |p: &Pose| {
        let c = p.camera_centre();
        (c.x, c.y)
    };
    let by = |src: Source| -> Vec<(f64, f64)> {
        r.records
            .iter()
            .filter(|x| x.output.source == src)
            .filter_map(|x| x.output.pose.as_ref().map(centre))
            .collect()
    };
    let footprint: Vec<[[f64; 3]; 2]> = r
        .files
        .model
        .wireframe
        .iter()
        .filter(|seg| seg[0][2].abs() < 1e-6 && seg[1][2].abs() < 1e-6)
        .copied()
        .collect();
    write(
        out,
        "top_view.svg",
        &top_view(
            &footprint,
            &[
                (
                    "truth",
                    "#000000",
                    r.files.truth[..r.records.len()]
                        .iter()
                        .map(centre)
                        .collect(),
                ),
                ("vision", "#d00000", by(Source::Vision)),
                ("assistance", "#d000d0", by(Source::Assistance)),
                (
                    "Kalman-filter baseline",
                    "#00a000",
                    r.records
                        .iter()
                        .filter_map(|x| x.ekf_pose.as_ref().map(centre))
                        .collect(),
                ),
            ],
        ),
    )?;
    Ok(())
}

/// Frames with the wireframe drawn with the output pose; returns the frames drawn.
fn write_frames(r: &Replay, out: &Path) -> Result<Vec<usize>, String> {
    let s = &r.files.scenario;
    // Frames with the wireframe: red vision, magenta assistance (as in the thesis).
    let mut world = World::new(s.clone()).map_err(|e| e.to_string())?;
    let mut shown = Vec::new();
    let pick = |pred: &dyn Fn(usize, &relais_localizer::FrameRecord) -> bool| {
        r.records
            .iter()
            .enumerate()
            .find(|(k, x)| pred(*k, x))
            .map(|(k, _)| k)
    };
    let after = |t: f64| (t * s.fps) as usize;
    let candidates = [
        pick(&|k, x| k >= 5 && x.output.source == Source::Vision),
        pick(&|_, x| x.output.source == Source::Assistance),
        pick(&|k, x| k > after(24.0) && x.output.source == Source::Vision),
        pick(&|k, x| k > after(30.0) && x.output.source != Source::None),
    ];
    for k in candidates.into_iter().flatten() {
        if shown.contains(&k) {
            continue;
        }
        let rec = &r.records[k];
        if let Some(p) = rec.output.pose {
            let colour = if rec.output.source == Source::Vision {
                [255, 0, 0]
            } else {
                [255, 0, 255]
            };
            overlay_png(
                &mut world,
                k,
                &p,
                colour,
                &out.join(format!("frame_{k:04}.png")),
            )?;
            shown.push(k);
        }
    }
    Ok(shown)
}

/// report.md: the quality bars, the sensor streams, the transitions, plots and frames.
fn write_report_md(r: &Replay, out: &Path, shown: &[usize]) -> Result<(), String> {
    let s = &r.files.scenario;
    let sm = &r.summary;
    let mut md = String::from("# relais replay\n\n");
    let _ = writeln!(
        md,
        "Scenario: seed {}, {:.0} s at {} fps, {} model points, {} events. Replayed {} frames.\n",
        s.seed,
        s.duration_s,
        s.fps,
        r.files.model.points.len(),
        s.events.len(),
        sm.frames
    );
    md += "## Quality bars\n\n";
    md += &summary_md(sm, r);
    if let Some(c) = &r.self_calibration {
        md += &self_calibration_md(c);
    }
    md += &crate::streams::streams_md(&r.streams, s.duration_s);
    md +=
        "\n## Transitions\n\n| t (s) | from | to | transition | reason |\n|---|---|---|---|---|\n";
    for (t, a, b, name, reason) in &sm.transitions {
        let _ = writeln!(
            md,
            "| {t:.1} | {} | {} | {name} | {} |",
            a.name(),
            b.name(),
            reason.unwrap_or("")
        );
    }
    md += "\n## Plots\n\nStates shaded: grey initialisation, blue vision, pink assistance, yellow re-initialisation.\n\n![top view](top_view.svg)\n\n![registration](registration.svg)\n\n![position](position.svg)\n\n![orientation](orientation.svg)\n\n## Frames\n\nWireframe drawn with the output pose: red when it comes from vision, magenta from the assistance.\n\n";
    for k in shown {
        let _ = writeln!(
            md,
            "Frame {k} (t = {:.1} s, {}):\n\n![frame {k}](frame_{k:04}.png)\n",
            s.frame_time(*k),
            r.records[*k].output.source.name()
        );
    }
    md += "\n`evo_ape tum truth.tum estimate.tum` compares the trajectories; `ekf.tum` is the baseline.\n";
    write(out, "report.md", &md)
}
