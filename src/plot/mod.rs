//! The HTML report (`--html report.html`): one self-contained page of SVG figures, readable offline, from a
//! report and the views behind it. The page carries a few lines of inline script that check it on load (every
//! figure drew marks, no script error) and record the result on `<body>` (`data-plots`, `data-drawn`,
//! `data-errors`), which the tests read through headless Chromium; nothing is fetched from the network.
//!
//! Figures of a calibration ([`calibration_page`]): per-view RMS, the residual vector of every corner, the
//! residual field, the coverage with each view's outline, the distortion's magnitude, the projection uncertainty
//! and the board poses seen from above. Their data are in `report.json` (`views[]`, `figures`,
//! `cameras[].uncertainty`).

pub mod svg;

use std::fmt::Write as _;

use crate::calib::figures::{CellGrid, ReportFigures};
use crate::calib::report::CalibReport;
use crate::calib::uncertainty::UncertaintyMap;
use crate::calib::CalibView;
use svg::{esc, num, ramp, Figure};

/// Width of a figure, picture units (CSS pixels).
const FIGURE_WIDTH: f64 = 760.0;
/// At most this many residual vectors are drawn (every k-th corner beyond it), to bound the page's size.
const MAX_ARROWS: usize = 40_000;

/// A page under construction.
pub struct Page {
    title: String,
    body: String,
    plots: usize,
}

impl Page {
    /// An empty page.
    pub fn new(title: &str) -> Self {
        Page { title: title.to_string(), body: String::new(), plots: 0 }
    }

    /// A heading.
    pub fn heading(&mut self, text: &str) {
        let _ = write!(self.body, "<h2>{}</h2>", esc(text));
    }

    /// A paragraph of plain text.
    pub fn paragraph(&mut self, text: &str) {
        let _ = write!(self.body, "<p>{}</p>", esc(text));
    }

    /// A two-column table of (name, value).
    pub fn table(&mut self, rows: &[(String, String)]) {
        self.body.push_str("<table>");
        for (k, v) in rows {
            let _ = write!(self.body, "<tr><th>{}</th><td>{}</td></tr>", esc(k), esc(v));
        }
        self.body.push_str("</table>");
    }

    /// A list of warnings (nothing when empty).
    pub fn warnings(&mut self, items: &[String]) {
        if items.is_empty() {
            return;
        }
        self.body.push_str(r#"<ul class="warn">"#);
        for w in items {
            let _ = write!(self.body, "<li>{}</li>", esc(w));
        }
        self.body.push_str("</ul>");
    }

    /// A figure with its caption.
    pub fn figure(&mut self, svg: String, caption: &str) {
        self.plots += 1;
        let _ = write!(self.body, "<figure>{svg}<figcaption>{}</figcaption></figure>", esc(caption));
    }

    /// The whole document.
    pub fn finish(self) -> String {
        format!(
            r#"<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>{title}</title>
<style>
body {{ font-family: sans-serif; margin: 1.5em auto; max-width: 800px; color: #222; }}
h1 {{ font-size: 1.4em; }} h2 {{ font-size: 1.15em; margin-top: 1.6em; border-bottom: 1px solid #ccc; }}
table {{ border-collapse: collapse; }} th, td {{ text-align: left; padding: 2px 10px 2px 0; font-variant-numeric: tabular-nums; }}
figure {{ margin: 1em 0; }} figcaption {{ font-size: 0.9em; color: #555; }}
ul.warn li {{ color: #8a4b00; }}
</style>
<script>
window.addEventListener('error', function () {{ var b = document.body; b.dataset.errors = String(Number(b.dataset.errors || 0) + 1); }});
window.addEventListener('load', function () {{
  var plots = document.querySelectorAll('svg[data-plot]'), drawn = 0;
  for (var i = 0; i < plots.length; i++) {{
    var g = plots[i].querySelector('g.marks'), box = plots[i].getBBox();
    if (g && g.childElementCount > 0 && box.width > 0 && box.height > 0) drawn++;
  }}
  document.body.dataset.plots = String(plots.length);
  document.body.dataset.drawn = String(drawn);
  if (!document.body.dataset.errors) document.body.dataset.errors = '0';
}});
</script></head>
<body data-expected="{plots}"><h1>{title}</h1>
{body}
<p style="font-size:0.8em;color:#777">rigcal {version}</p>
</body></html>
"#,
            title = esc(&self.title),
            plots = self.plots,
            body = self.body,
            version = env!("CARGO_PKG_VERSION"),
        )
    }
}

/// The largest finite value, or 1 when there is none (a colour scale's top).
fn top(values: impl Iterator<Item = f64>) -> f64 {
    values.filter(|v| v.is_finite()).fold(0.0, f64::max).max(1e-12)
}

/// A heat map of per-cell values over the image, with its legend.
fn heat_map(grid: &CellGrid, size: (u32, u32), values: &[Option<f64>], unit: &str, vmax: f64) -> Figure {
    let (w, h) = (f64::from(size.0), f64::from(size.1));
    let mut f = Figure::with_aspect(FIGURE_WIDTH, [-0.5, w - 0.5, -0.5, h - 0.5], true);
    f.axes("u (px)", "v (px)");
    for (k, v) in values.iter().enumerate() {
        let Some(v) = v else { continue };
        let c = grid.centre(k);
        let (hw, hh) = (grid.cell_px[0] / 2.0, grid.cell_px[1] / 2.0);
        f.rect(c.x - hw, c.y - hh, c.x + hw, c.y + hh, &ramp(v / vmax), Some(&format!("{} {unit}", num(*v, 4))));
    }
    f.legend(vmax, unit);
    f
}

/// The grid of an uncertainty map.
fn uncertainty_grid(m: &UncertaintyMap, size: (u32, u32)) -> CellGrid {
    CellGrid {
        cols: m.cols,
        rows: m.rows,
        cell_px: [f64::from(size.0) / m.cols as f64, f64::from(size.1) / m.rows as f64],
    }
}

/// The HTML report of a mono calibration: `report` (as written to report.json) and the views it was calibrated
/// from (their measured corners, in the report's view order; views without a board come after them in the report
/// and have none).
pub fn calibration_page(report: &CalibReport, views: &[CalibView]) -> String {
    calibration_page_with(report, views, None)
}

/// A section that heads a page: the page's title, the section's heading and its table rows.
pub type PageHead<'a> = (&'a str, &'a str, &'a [(String, String)]);

/// [`calibration_page`] headed by another section (`rigcal refit-water`: the refit's parameters, before the
/// calibration's summary).
pub fn calibration_page_with(report: &CalibReport, views: &[CalibView], head: Option<PageHead>) -> String {
    let cam = report.cameras.first();
    let title = match (head, cam) {
        (Some((t, _, _)), _) => t.to_string(),
        (None, Some(c)) => format!("rigcal calibration: {} ({} {}x{})", c.name, c.model, c.width, c.height),
        (None, None) => "rigcal calibration".to_string(),
    };
    let mut page = Page::new(&title);
    if let Some((_, heading, rows)) = head {
        page.heading(heading);
        page.table(rows);
    }
    let mut rows = vec![
        ("RMS".to_string(), format!("{} px over the used corners", num(report.rms_px, 4))),
        (
            "sigma".to_string(),
            format!("{} px per coordinate (residuals and degrees of freedom)", num(report.sigma_px, 4)),
        ),
        ("views".to_string(), format!("{} used of {}", report.views_used, report.views_total)),
        (
            "solver".to_string(),
            format!(
                "{} iterations, {}, {} ms",
                report.solver.iterations,
                report.solver.reason,
                num(report.solver.ms, 1)
            ),
        ),
    ];
    if let Some(best) = &report.best_model {
        rows.push(("best model".to_string(), best.clone()));
    }
    if let Some(c) = cam {
        for (name, v) in &c.params.0 {
            let sd = c.std.get(name).map_or(String::new(), |s| format!(" +- {}", num(s, 6)));
            rows.push((name.to_string(), format!("{}{sd}", num(*v, 6))));
        }
    }
    page.heading("Summary");
    page.table(&rows);
    page.warnings(&report.warnings);
    if !report.models.is_empty() {
        let rows: Vec<(String, String)> = report
            .models
            .iter()
            .map(|m| {
                let what = match (m.rms_px, &m.error) {
                    (Some(r), _) => format!(
                        "RMS {} px, sigma {} px, {} views, {} parameters{}",
                        num(r, 4),
                        num(m.sigma_px.unwrap_or(f64::NAN), 4),
                        m.views_used,
                        m.params,
                        if m.warnings.is_empty() { String::new() } else { format!(" ({})", m.warnings.join("; ")) }
                    ),
                    (None, Some(e)) => format!("failed: {e}"),
                    (None, None) => "failed".to_string(),
                };
                (m.model.clone(), what)
            })
            .collect();
        page.heading("Models compared");
        page.table(&rows);
    }

    page.heading("Per-view RMS");
    page.figure(view_bars(report), "RMS reprojection error of each view: used (teal), outliers (orange), not used (grey, at zero); hover a bar for its file.");

    let Some(cam) = cam else { return page.finish() };
    let size = (cam.width, cam.height);
    page.heading("Residuals");
    let (arrows, gain) = residual_arrows(report, views, size);
    page.figure(
        arrows,
        &format!(
            "Projected minus measured position of every used corner, magnified {}x, at the measured corner.",
            num(gain, 1)
        ),
    );
    if let Some(fig) = &report.figures {
        camera_maps(&mut page, "", fig, &cam.uncertainty, size);
    }
    page.heading("Board poses");
    page.figure(poses_from_above(report, views), "The camera (at the origin, looking along +z) and every used view's board, seen from above (x right, z forward), in the board's units.");
    page.finish()
}

/// The figures of one camera over its image, from its figure data and projection uncertainty (none: said so):
/// the residual field, the coverage with the views' outlines, the distortion magnitude and the uncertainty map at
/// the first distance of `uncertainty` (the others summarised in its caption). `camera` names it in the headings
/// and the figures' ids (empty for a mono calibration's page).
pub fn camera_maps(
    page: &mut Page,
    camera: &str,
    fig: &ReportFigures,
    uncertainty: &[UncertaintyMap],
    size: (u32, u32),
) {
    let (of, id) =
        if camera.is_empty() { (String::new(), String::new()) } else { (format!(", {camera}"), format!("-{camera}")) };
    page.figure(
        residual_field(fig, size, &id),
        "Residual field: RMS of the corners measured in each cell (colour) and their mean residual (arrows); empty cells saw no corner.",
    );
    page.heading(&format!("Coverage{of}"));
    let counts: Vec<Option<f64>> = fig.coverage.iter().map(|&c| (c > 0).then_some(c as f64)).collect();
    let mut f = heat_map(&fig.grid, size, &counts, "corners", top(counts.iter().flatten().copied()));
    for o in &fig.outlines {
        f.polyline(&o.hull_px, true, "#d95f02", "none", Some(&o.file));
    }
    page.figure(f.finish(&format!("coverage{id}"), &format!("Coverage{of}")), "Corners per cell, and the outline of each view's board: the calibration is measured inside the outlines and extrapolated outside them.");
    page.heading(&format!("Distortion{of}"));
    let vmax = top(fig.distortion_px.iter().flatten().copied());
    let f = heat_map(&fig.grid, size, &fig.distortion_px, "px", vmax);
    page.figure(f.finish(&format!("distortion{id}"), &format!("Distortion magnitude{of}")), "How far the model moves each pixel from where its pinhole part (fx, fy, cx, cy, skew) would image the same ray.");
    page.heading(&format!("Projection uncertainty{of}"));
    let Some(m) = uncertainty.first() else {
        page.paragraph("No projection uncertainty here: it comes from the calibration's solve (its own report and page show it); a calibration file carries no parameter covariance.");
        return;
    };
    let at =
        m.distance_m.map_or("at infinity".to_string(), |d| format!("at {} (the boards' median distance)", num(d, 3)));
    let vmax = top(m.std_px.iter().flatten().copied());
    let f = heat_map(&uncertainty_grid(m, size), size, &m.std_px, "px", vmax);
    let others: Vec<String> = uncertainty
        .iter()
        .skip(1)
        .map(|o| {
            let at = o.distance_m.map_or("at infinity".to_string(), |d| format!("at {}", num(d, 3)));
            format!(
                "{at}: centre {} px, max {} px",
                num(o.centre_px.unwrap_or(f64::NAN), 4),
                num(o.max_px.unwrap_or(f64::NAN), 4)
            )
        })
        .collect();
    page.figure(
        f.finish(&format!("uncertainty{id}"), &format!("Projection uncertainty{of}")),
        &format!(
            "1-sigma projection uncertainty (semi-major axis) {at}: centre {} px, max {} px. {}",
            num(m.centre_px.unwrap_or(f64::NAN), 4),
            num(m.max_px.unwrap_or(f64::NAN), 4),
            others.join("; ")
        ),
    );
}

/// One bar of [`rms_bars`].
pub struct Bar {
    /// Shown on hover.
    pub label: String,
    /// Its value, pixels (`None`: drawn as a stub, "no pose").
    pub value: Option<f64>,
    /// Fill colour.
    pub colour: &'static str,
}

/// Colours of bars: a good view, a flagged one, one not used.
pub const BAR_GOOD: &str = "#1b9e77";
/// A flagged view.
pub const BAR_FLAGGED: &str = "#d95f02";
/// A view not used.
pub const BAR_UNUSED: &str = "#999999";

/// A bar chart of per-view RMS values (`id` names the figure for the page's self-check).
pub fn rms_bars(id: &str, title: &str, x_label: &str, bars: &[Bar]) -> String {
    value_bars(id, title, x_label, "RMS", "px", bars)
}

/// A bar chart of per-view values of `quantity` in `unit` (a bar without a value is drawn as a stub, "no pose").
pub fn value_bars(id: &str, title: &str, x_label: &str, quantity: &str, unit: &str, bars: &[Bar]) -> String {
    let n = bars.len().max(1);
    let vmax = top(bars.iter().filter_map(|b| b.value)) * 1.1;
    let mut f = Figure::new(FIGURE_WIDTH, 260.0, [-0.5, n as f64 - 0.5, 0.0, vmax], false);
    f.axes(x_label, &format!("{quantity} ({unit})"));
    for (i, b) in bars.iter().enumerate() {
        let tip =
            format!("{}: {}", b.label, b.value.map_or("no pose".to_string(), |r| format!("{} {unit}", num(r, 4))));
        f.rect(i as f64 - 0.4, 0.0, i as f64 + 0.4, b.value.unwrap_or(vmax / 100.0), b.colour, Some(&tip));
    }
    f.finish(id, title)
}

/// Bars of each view's RMS.
fn view_bars(report: &CalibReport) -> String {
    let bars: Vec<Bar> = report
        .views
        .iter()
        .map(|v| Bar {
            label: v.file.clone(),
            value: v.rms_px,
            colour: match v.rms_px {
                Some(_) if v.used && !v.outlier => BAR_GOOD,
                Some(_) if v.used => BAR_FLAGGED,
                _ => BAR_UNUSED,
            },
        })
        .collect();
    rms_bars("view-rms", "Per-view RMS", "view", &bars)
}

/// The magnification of residual arrows: the 95th percentile residual drawn as 2 % of the image's width, rounded
/// down to 1, 2 or 5 times a power of ten.
fn arrow_gain(norms: &[f64], width: u32) -> f64 {
    let p95 = crate::stats::percentile(norms, 0.95).unwrap_or(1.0).max(1e-9);
    let g = 0.02 * f64::from(width) / p95;
    let mag = 10f64.powf(g.log10().floor());
    [5.0, 2.0, 1.0].iter().map(|m| m * mag).find(|v| *v <= g).unwrap_or(mag)
}

/// Residual vectors `(at, residual)` over an image of `size`, magnified; the figure and the magnification. At most
/// 40 000 arrows are drawn (every k-th beyond).
pub fn residual_vectors(id: &str, title: &str, size: (u32, u32), segs: &[([f64; 2], [f64; 2])]) -> (String, f64) {
    let (w, h) = (f64::from(size.0), f64::from(size.1));
    let norms: Vec<f64> = segs.iter().map(|s| s.1[0].hypot(s.1[1])).collect();
    let gain = arrow_gain(&norms, size.0);
    let stride = segs.len().div_ceil(MAX_ARROWS).max(1);
    let segs: Vec<_> = segs.iter().copied().step_by(stride).collect();
    let mut f = Figure::with_aspect(FIGURE_WIDTH, [-0.5, w - 0.5, -0.5, h - 0.5], true);
    f.axes("u (px)", "v (px)");
    f.arrows(&segs, gain, "#1b6fa8");
    let dots: Vec<[f64; 2]> = segs.iter().map(|s| s.0).collect();
    f.dots(&dots, 0.8, "#333");
    (f.finish(id, title), gain)
}

/// The residual of every used corner at its measured position.
fn residual_arrows(report: &CalibReport, views: &[CalibView], size: (u32, u32)) -> (String, f64) {
    let mut segs = Vec::new();
    for (rv, v) in report.views.iter().zip(views).filter(|(r, _)| r.used) {
        for (k, (p, r)) in v.image.iter().zip(&rv.residuals).enumerate() {
            if let Some(r) = r {
                if !rv.dropped_corners.contains(&k) {
                    segs.push(([p.x, p.y], *r));
                }
            }
        }
    }
    residual_vectors("residual-vectors", "Residual vectors", size, &segs)
}

/// The residual field.
fn residual_field(fig: &ReportFigures, size: (u32, u32), id: &str) -> String {
    let vmax = top(fig.residual_rms_px.iter().flatten().copied());
    let mut f = heat_map(&fig.grid, size, &fig.residual_rms_px, "px", vmax);
    let gain = 0.4 * fig.grid.cell_px[0] / vmax;
    let segs: Vec<([f64; 2], [f64; 2])> = fig
        .residual_mean_px
        .iter()
        .enumerate()
        .filter_map(|(k, m)| m.map(|m| (fig.grid.centre(k), m)))
        .map(|(c, m)| ([c.x, c.y], m))
        .collect();
    f.arrows(&segs, gain, "#ffffff");
    f.finish(&format!("residual-field{id}"), "Residual field")
}

/// The camera and the boards, seen from above.
fn poses_from_above(report: &CalibReport, views: &[CalibView]) -> String {
    let boards: Vec<(String, Vec<nalgebra::Vector3<f64>>)> = report
        .views
        .iter()
        .zip(views)
        .filter(|(r, _)| r.used)
        .filter_map(|(rv, v)| {
            let iso = rv.cam_from_board.as_ref()?.to_isometry();
            Some((rv.file.clone(), v.object.iter().map(|o| (iso * nalgebra::Point3::from(*o)).coords).collect()))
        })
        .collect();
    top_view(
        "board-poses",
        "Board poses seen from above",
        &[("camera".to_string(), nalgebra::Isometry3::identity())],
        &boards,
    )
}

/// Cameras (`ref_from_cam`: each drawn at its centre, its field of view a wedge along its z axis) and boards (their
/// points in the reference frame, drawn as the convex hull of their `(x, z)`) seen from above: x right, z forward.
pub fn top_view(
    id: &str,
    title: &str,
    cameras: &[(String, nalgebra::Isometry3<f64>)],
    boards: &[(String, Vec<nalgebra::Vector3<f64>>)],
) -> String {
    plan_view(id, title, ([0, 2], ["x", "z"]), cameras, boards)
}

/// [`top_view`] onto any two axes of the frame: `axes` gives their indices (0, 1, 2 for x, y, z) and labels (a
/// robot's base, z up, seen from above: `([0, 1], ["x (base)", "y (base)"])`).
pub fn plan_view(
    id: &str,
    title: &str,
    axes: ([usize; 2], [&str; 2]),
    cameras: &[(String, nalgebra::Isometry3<f64>)],
    boards: &[(String, Vec<nalgebra::Vector3<f64>>)],
) -> String {
    let ([a, b], [la, lb]) = axes;
    let outlines: Vec<(String, Vec<[f64; 2]>)> = boards
        .iter()
        .map(|(name, pts)| {
            let flat: Vec<nalgebra::Vector2<f64>> = pts.iter().map(|p| nalgebra::Vector2::new(p[a], p[b])).collect();
            (name.clone(), crate::calib::figures::convex_hull(&flat).iter().map(|p| [p.x, p.y]).collect())
        })
        .collect();
    let centres: Vec<[f64; 2]> =
        cameras.iter().map(|(_, c)| [c.translation.vector[a], c.translation.vector[b]]).collect();
    let all: Vec<[f64; 2]> = outlines.iter().flat_map(|o| o.1.iter().copied()).chain(centres.iter().copied()).collect();
    let (mut x0, mut x1, mut z0, mut z1) = (f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY);
    for p in &all {
        x0 = x0.min(p[0]);
        x1 = x1.max(p[0]);
        z0 = z0.min(p[1]);
        z1 = z1.max(p[1]);
    }
    let pad = 0.08 * (x1 - x0).max(z1 - z0).max(1e-6);
    let mut f = Figure::with_aspect(FIGURE_WIDTH * 0.8, [x0 - pad, x1 + pad, z0 - pad, z1 + pad], false);
    f.axes(la, lb);
    let s = 0.6 * pad;
    for (name, c) in cameras {
        // The wedge: the centre and two points ahead of it, left and right, in the camera's own frame.
        let at = |x: f64, z: f64| {
            let p = c * nalgebra::Point3::new(x, 0.0, z);
            [p[a], p[b]]
        };
        f.polyline(&[at(0.0, 0.0), at(-s, s), at(s, s)], true, "#333", "#cccccc", Some(name));
    }
    for (file, hull) in &outlines {
        f.polyline(hull, true, "#1b6fa8", "#1b6fa855", Some(file));
    }
    f.finish(id, title)
}
