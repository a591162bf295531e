//! The report's PNG plots, drawn with plotters' bitmap backend and a bundled font (DejaVu Sans,
//! registered with plotters' ab_glyph renderer) so text draws on a machine without fontconfig.

use super::view::RunView;
use crate::pipeline::layout;
use crate::training::curve;
use anyhow::{anyhow, Context, Result};
use plotters::prelude::*;
use std::path::Path;

use crate::font::register_font;

fn pe<E: std::fmt::Debug>(e: E) -> anyhow::Error {
    anyhow!("drawing a plot: {e:?}")
}

/// The series legend in a white box, then the file written.
fn legend_and_present<'a, DB: DrawingBackend + 'a, CT: plotters::coord::CoordTranslate>(
    chart: &mut ChartContext<'a, DB, CT>,
    root: &DrawingArea<DB, plotters::coord::Shift>,
    position: SeriesLabelPosition,
) -> Result<bool> {
    chart
        .configure_series_labels()
        .position(position)
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .draw()
        .map_err(pe)?;
    root.present().map_err(pe)?;
    Ok(true)
}

/// Draws every plot the run has data for; returns (title, file name) pairs for the report.
pub fn draw_all(dir: &Path, view: &RunView) -> Result<Vec<(String, String)>> {
    register_font();
    let mut out = Vec::new();
    let mut put = |title: &str, file: &str, f: &dyn Fn(&Path) -> Result<bool>| -> Result<()> {
        // Draw to a temporary name and rename: a report never shows half a picture.
        let tmp = dir.join(format!(".{file}.tmp.png"));
        let cannot = || format!("cannot write {} (is {} writable?)", dir.join(file).display(), dir.display());
        if f(&tmp).with_context(cannot)? {
            gsl_io::persist(&tmp, &dir.join(file)).with_context(cannot)?;
            out.push((title.to_string(), file.to_string()));
        }
        Ok(())
    };
    put("Learning curves (training success rate)", layout::LEARNING_CURVES_PNG, &|p| {
        learning_curves(p, dir, view)
    })?;
    put("Success per variation, before and after fine-tuning", layout::SUCCESS_PER_VARIATION_PNG, &|p| {
        success_per_variation(p, view)
    })?;
    put("Feature plane of the selected variations, by group", layout::FEATURE_PLANE_PNG, &|p| {
        feature_plane(p, view)
    })?;
    put("Faucets of each group (surface point clouds, front view)", layout::GROUPS_GALLERY_PNG, &|p| {
        gallery(p, view)
    })?;
    put("Faucets of each group, with the robot", layout::GROUPS_FAUCETS_PNG, &|p| faucet_gallery(p, view))?;
    Ok(out)
}

/// Every faucet of every group rendered with the agent at the start of an episode (seed 0), in a
/// grid: a row per group.
fn faucet_gallery(path: &Path, view: &RunView) -> Result<bool> {
    use gsl_env::Env;
    let Some(p) = &view.partition else { return Ok(false) };
    let suite = std::sync::Arc::new(view.cfg.suite.load()?);
    p.check(Some(suite.len()), view.cfg.partition.k).map_err(|e| anyhow::anyhow!("partition.json: {e}"))?;
    let cols = p.groups.iter().map(Vec::len).max().unwrap_or(1).max(1);
    let (cell, label) = (160usize, 90usize);
    let (w, h) = (label + cell * cols, cell * p.k);
    let mut rgb = vec![255u8; 3 * w * h];
    let mut env = gsl_env::faucet::TurnFaucet::new(suite.clone(), view.cfg.task.clone());
    for (g, members) in p.groups.iter().enumerate() {
        for (j, &v) in members.iter().enumerate() {
            env.reset(0, v)?;
            // The arm beside the faucet; the fingertip is small and starts near it.
            let centre = gsl_env::render::faucet_center(&env);
            let cam = match view.cfg.task.agent {
                gsl_env::faucet::task::AgentKind::Panda => gsl_env::render::Camera::scene(centre),
                gsl_env::faucet::task::AgentKind::Fingertip => {
                    gsl_env::render::Camera::closeup(centre, gsl_env::render::faucet_front(&env))
                }
            };
            let f = crate::video::still(&env, &cam, cell, env.variation_id().unwrap_or("-"))?;
            let (x0, y0) = (label + j * cell, g * cell);
            for y in 0..cell {
                let row = &f.rgb[3 * y * cell..3 * (y + 1) * cell];
                let at = 3 * ((y0 + y) * w + x0);
                rgb[at..at + 3 * cell].copy_from_slice(row);
            }
        }
    }
    {
        let root = BitMapBackend::with_buffer(&mut rgb, (w as u32, h as u32)).into_drawing_area();
        for g in 0..p.k {
            let color = Palette99::pick(g).to_rgba();
            let at = (8, (g * cell + cell / 2 - 8) as i32);
            root.draw(&Text::new(format!("group {g}"), at, ("sans-serif", 16).into_font().color(&color)))
                .map_err(pe)?;
        }
        root.present().map_err(pe)?;
    }
    let frame = gsl_env::render::Frame { width: w, height: h, rgb };
    std::fs::write(path, crate::video::png_bytes(&frame)?)?;
    Ok(true)
}

fn learning_curves(path: &Path, dir: &Path, view: &RunView) -> Result<bool> {
    let series: Vec<(String, Vec<(f64, f64)>)> = view
        .phases
        .iter()
        .map(|(n, _)| n)
        .filter(|n| n.trains())
        .map(|n| {
            let pts = curve(&layout::phase_dir(dir, *n).join(layout::METRICS_FILE))
                .into_iter()
                .filter_map(|(s, sr, _)| Some((s as f64, sr?)))
                .collect();
            (n.name(), pts)
        })
        .filter(|(_, p): &(String, Vec<(f64, f64)>)| !p.is_empty())
        .collect();
    if series.is_empty() {
        return Ok(false);
    }
    let xmax = series.iter().flat_map(|(_, p)| p.iter().map(|q| q.0)).fold(1.0, f64::max);
    let root = BitMapBackend::new(path, (900, 500)).into_drawing_area();
    root.fill(&WHITE).map_err(pe)?;
    let mut chart = ChartBuilder::on(&root)
        .caption("training success rate (stochastic policy)", ("sans-serif", 20))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(50)
        // Room right of the last step for the legend, so it covers no curve.
        .build_cartesian_2d(0.0..xmax * LEGEND_ROOM, 0.0..1.0)
        .map_err(pe)?;
    chart
        .configure_mesh()
        .x_desc("environment steps")
        .y_desc("success rate")
        .x_label_formatter(&|v| if *v <= xmax { format!("{v:.0}") } else { String::new() })
        .draw()
        .map_err(pe)?;
    for (i, (name, pts)) in series.iter().enumerate() {
        let color = Palette99::pick(i).to_rgba();
        // A 5-update moving average: per-update rates over a few episodes are noisy.
        let smooth: Vec<(f64, f64)> = (0..pts.len())
            .map(|j| {
                let w = &pts[j.saturating_sub(4)..=j];
                (pts[j].0, w.iter().map(|p| p.1).sum::<f64>() / w.len() as f64)
            })
            .collect();
        chart
            .draw_series(LineSeries::new(smooth, color.stroke_width(2)))
            .map_err(pe)?
            .label(name.clone())
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2)));
    }
    legend_and_present(&mut chart, &root, SeriesLabelPosition::UpperRight)
}

/// How far an axis runs past its data to leave the legend an empty corner.
const LEGEND_ROOM: f64 = 1.35;
/// Success-rate axes run to this, the legend above the data's 1.0.
const SUCCESS_TOP: f64 = 1.35;

/// Tick labels of a count or rank axis: integers only, none past the data.
fn integer_tick(v: f64, max: f64) -> String {
    if (v - v.round()).abs() < 1e-6 && v <= max + 1e-6 {
        format!("{}", v.round() as i64)
    } else {
        String::new()
    }
}

/// Tick labels of a success-rate axis: 0 to 1 only (the headroom above holds the legend).
fn rate_tick(v: f64) -> String {
    if v <= 1.0 + 1e-9 {
        format!("{v:.1}")
    } else {
        String::new()
    }
}

fn success_per_variation(path: &Path, view: &RunView) -> Result<bool> {
    let Some(eval) = &view.eval else { return Ok(false) };
    let mut order: Vec<usize> = (0..eval.rows.len()).collect();
    order.sort_by(|&a, &b| eval.rows[a].success_rate.total_cmp(&eval.rows[b].success_rate));
    let n = order.len();
    let root = BitMapBackend::new(path, (900, 420)).into_drawing_area();
    root.fill(&WHITE).map_err(pe)?;
    let mut chart = ChartBuilder::on(&root)
        .caption("per-variation success (sorted by the generalist's)", ("sans-serif", 20))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(50)
        .build_cartesian_2d(0.0..n as f64, 0.0..SUCCESS_TOP)
        .map_err(pe)?;
    chart
        .configure_mesh()
        .x_desc("variation (rank)")
        .y_desc("success rate")
        .x_labels((n + 1).min(21))
        .x_label_formatter(&|v| integer_tick(*v, n as f64))
        .y_label_formatter(&|v| rate_tick(*v))
        .draw()
        .map_err(pe)?;
    let median = eval.stats.median;
    chart
        .draw_series(LineSeries::new([(0.0, median), (n as f64, median)], BLACK.mix(0.5)))
        .map_err(pe)?
        .label("generalist median")
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLACK.mix(0.5)));
    let selected = |v: usize| view.partition.as_ref().is_some_and(|p| p.selected.contains(&v));
    chart
        .draw_series(order.iter().enumerate().map(|(i, &r)| {
            let row = &eval.rows[r];
            let c = if selected(row.variation) { RGBColor(230, 150, 60) } else { RGBColor(170, 170, 170) };
            Rectangle::new([(i as f64 + 0.1, 0.0), (i as f64 + 0.9, row.success_rate)], c.filled())
        }))
        .map_err(pe)?
        .label("generalist (orange: selected)")
        .legend(|(x, y)| Rectangle::new([(x, y - 5), (x + 20, y + 5)], RGBColor(230, 150, 60).filled()));
    if let Some(fin) = &view.final_eval {
        chart
            .draw_series(order.iter().enumerate().filter_map(|(i, &r)| {
                let v = eval.rows[r].variation;
                fin.rate(v).map(|s| Circle::new((i as f64 + 0.5, s), 4, BLUE.filled()))
            }))
            .map_err(pe)?
            .label("fine-tuned")
            .legend(|(x, y)| Circle::new((x + 10, y), 4, BLUE.filled()));
    }
    legend_and_present(&mut chart, &root, SeriesLabelPosition::UpperLeft)
}

fn feature_plane(path: &Path, view: &RunView) -> Result<bool> {
    let Some(p) = &view.partition else { return Ok(false) };
    if p.reduced.is_empty() {
        return Ok(false); // groups from families: no feature plane
    }
    let xy: Vec<(f64, f64)> = p
        .reduced
        .iter()
        .map(|r| (r.first().copied().unwrap_or(0.0), r.get(1).copied().unwrap_or(0.0)))
        .collect();
    let (mut lo, mut hi) = ((f64::MAX, f64::MAX), (f64::MIN, f64::MIN));
    for &(x, y) in &xy {
        lo = (lo.0.min(x), lo.1.min(y));
        hi = (hi.0.max(x), hi.1.max(y));
    }
    let pad = |a: f64, b: f64| ((b - a) * 0.1).max(1e-3);
    let (px, py) = (pad(lo.0, hi.0), pad(lo.1, hi.1));
    let root = BitMapBackend::new(path, (700, 600)).into_drawing_area();
    root.fill(&WHITE).map_err(pe)?;
    let mut chart = ChartBuilder::on(&root)
        .caption(format!("{} groups ({}) in the PCA plane", p.k, p.method), ("sans-serif", 20))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(50)
        // Room right of the points for the legend.
        .build_cartesian_2d(
            lo.0 - px..hi.0 + px + (hi.0 - lo.0 + 2.0 * px) * (LEGEND_ROOM - 1.0),
            lo.1 - py..hi.1 + py,
        )
        .map_err(pe)?;
    let right = hi.0 + px;
    chart
        .configure_mesh()
        .x_desc("PC 1")
        .y_desc("PC 2")
        .x_label_formatter(&|v| if *v <= right { format!("{v:.2}") } else { String::new() })
        .draw()
        .map_err(pe)?;
    for g in 0..p.k {
        let color = Palette99::pick(g).to_rgba();
        let pts: Vec<(usize, (f64, f64))> =
            xy.iter().copied().enumerate().filter(|(i, _)| p.labels[*i] == g).collect();
        chart
            .draw_series(pts.iter().map(|&(_, q)| Circle::new(q, 6, color.filled())))
            .map_err(pe)?
            .label(format!("group {g} ({})", pts.len()))
            .legend(move |(x, y)| Circle::new((x + 10, y), 5, color.filled()));
        chart
            .draw_series(pts.iter().map(|&(i, q)| {
                Text::new(p.selected_ids[i].trim_start_matches("faucet-").to_string(), q, ("sans-serif", 11))
            }))
            .map_err(pe)?;
    }
    legend_and_present(&mut chart, &root, SeriesLabelPosition::UpperRight)
}

/// The paper's Figures 4–5: every faucet of every group, as its surface point cloud seen from
/// the front (x across, z up), shaded by depth.
fn gallery(path: &Path, view: &RunView) -> Result<bool> {
    let Some(p) = &view.partition else { return Ok(false) };
    let suite = view.cfg.suite.load()?;
    p.check(Some(suite.len()), view.cfg.partition.k).map_err(|e| anyhow::anyhow!("partition.json: {e}"))?;
    let cols = p.groups.iter().map(Vec::len).max().unwrap_or(1).max(1);
    let cell = 150u32;
    let root = BitMapBackend::new(path, (cell * cols as u32 + 90, cell * p.k as u32)).into_drawing_area();
    root.fill(&WHITE).map_err(pe)?;
    let (labels, grid) = root.split_horizontally(90);
    let rows = labels.split_evenly((p.k, 1));
    for (g, area) in rows.iter().enumerate() {
        let color = Palette99::pick(g).to_rgba();
        area.draw(&Text::new(
            format!("group {g}"),
            (8, cell as i32 / 2 - 8),
            ("sans-serif", 16).into_font().color(&color),
        ))
        .map_err(pe)?;
    }
    let cells = grid.split_evenly((p.k, cols));
    for (g, members) in p.groups.iter().enumerate() {
        for (j, &v) in members.iter().enumerate() {
            let area = &cells[g * cols + j];
            let Some(var) = suite.variations.get(v) else { continue };
            let mesh = crate::features::object_surface(&var.object);
            let Ok(pts) = gsl_pointcloud::sample_surface(&mesh, 1500, v as u64) else { continue };
            let (mut lo, mut hi) = ([f32::MAX; 3], [f32::MIN; 3]);
            for q in &pts {
                for a in 0..3 {
                    lo[a] = lo[a].min(q[a]);
                    hi[a] = hi[a].max(q[a]);
                }
            }
            let span = (hi[0] - lo[0]).max(hi[2] - lo[2]).max(1e-6);
            let size = cell as f32 - 30.0;
            let mut sorted = pts.clone();
            // Far points first, so near ones are drawn over them.
            sorted.sort_by(|a, b| b[1].total_cmp(&a[1]));
            for q in &sorted {
                let x = 15.0 + (q[0] - (lo[0] + hi[0]) / 2.0) / span * size + size / 2.0;
                let y = 15.0 + size / 2.0 - (q[2] - (lo[2] + hi[2]) / 2.0) / span * size;
                let depth = ((q[1] - lo[1]) / (hi[1] - lo[1]).max(1e-6)).clamp(0.0, 1.0);
                let shade = (40.0 + 170.0 * depth) as u8;
                area.draw(&Circle::new((x as i32, y as i32), 1, RGBColor(shade, shade, shade).filled()))
                    .map_err(pe)?;
            }
            area.draw(&Text::new(var.id.clone(), (4, cell as i32 - 14), ("sans-serif", 12))).map_err(pe)?;
        }
    }
    root.present().map_err(pe)?;
    Ok(true)
}

/// `gsl experiment`'s picture: each arm's specialist success on the selected faucets with its
/// 95% interval, mean action and sampled actions side by side; arms down the side, as rliable
/// draws interval estimates, so their names read horizontally.
pub fn experiment_plot(path: &Path, res: &crate::pipeline::experiment::ExperimentResults) -> Result<()> {
    register_font();
    let tmp = path.with_extension("tmp.png");
    // A fine-tune control shares its specialists with the arm it controls: not an arm here.
    let arms: Vec<_> = res.arms.iter().filter(|a| !a.arm.control).collect();
    let n = arms.len().max(1);
    let name = |a: &crate::pipeline::experiment::ArmSummary| {
        format!("{} ({} seed{})", a.arm, a.seeds, if a.seeds == 1 { "" } else { "s" })
    };
    let label_width = arms.iter().map(|a| name(a).len()).max().unwrap_or(8) as u32 * 7 + 10;
    // Row of arm i: the first arm at the top.
    let row = |i: usize| (n - 1 - i) as f64;
    {
        let root = BitMapBackend::new(&tmp, (label_width + 560, 140 + 44 * n as u32)).into_drawing_area();
        root.fill(&WHITE).map_err(pe)?;
        let mut chart = ChartBuilder::on(&root)
            .caption("Success on the selected faucets, 95% intervals", ("sans-serif", 18))
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(label_width)
            // An empty band below the last arm holds the legend, so it covers no interval.
            .build_cartesian_2d(0.0..1.0, -1.7..n as f64 - 0.5)
            .map_err(pe)?;
        chart
            .configure_mesh()
            .y_labels(4 * (n + 2)) // dense enough to land on every integer row; the rest print empty
            .y_label_formatter(&|y| {
                let r = y.round();
                if (y - r).abs() > 1e-6 || r < 0.0 || r as usize >= n {
                    return String::new();
                }
                arms.get(n - 1 - r as usize).map_or(String::new(), |a| name(a))
            })
            .x_desc("specialists' success rate (the continued generalist's for its arms)")
            .disable_y_mesh()
            .draw()
            .map_err(pe)?;
        for (det, dy, color, label) in
            [(true, 0.12, BLUE, "mean action"), (false, -0.12, RED, "sampled actions")]
        {
            let pts: Vec<(f64, crate::pipeline::stats::Interval)> = arms
                .iter()
                .enumerate()
                .filter_map(|(i, a)| {
                    let iv = if det { a.specialists_deterministic } else { a.specialists_stochastic };
                    iv.map(|iv| (row(i) + dy, iv))
                })
                .collect();
            chart
                .draw_series(pts.iter().filter(|(_, iv)| iv.low.is_finite()).flat_map(|&(y, iv)| {
                    let h = 0.05;
                    [
                        PathElement::new(vec![(iv.low, y), (iv.high, y)], color.stroke_width(2)),
                        PathElement::new(vec![(iv.low, y - h), (iv.low, y + h)], color.stroke_width(2)),
                        PathElement::new(vec![(iv.high, y - h), (iv.high, y + h)], color.stroke_width(2)),
                    ]
                }))
                .map_err(pe)?;
            chart
                .draw_series(pts.iter().map(|&(y, iv)| Circle::new((iv.estimate, y), 4, color.filled())))
                .map_err(pe)?
                .label(label)
                .legend(move |(x, y)| Circle::new((x + 10, y), 4, color.filled()));
        }
        legend_and_present(&mut chart, &root, SeriesLabelPosition::LowerRight)?;
    }
    gsl_io::persist(&tmp, path)?;
    Ok(())
}
