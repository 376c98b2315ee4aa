//! Line charts of metric windows, in the style of the paper's Figure 7: the reward summed per
//! window (500 steps for DQN, 100 for DDPG), coverage over time, and collisions per 1,000 steps,
//! stacked, sharing the step axis. The viewer and the training dashboard draw the same charts.

use mdrl_learn::MetricRecord;
use web_sys::CanvasRenderingContext2d;

/// One chart: a title, a colour and how to read its value from a record.
struct Series {
    title: &'static str,
    colour: &'static str,
    value: fn(&MetricRecord) -> f32,
}

const SERIES: [Series; 3] = [
    Series {
        title: "reward per window",
        colour: "#2f6fdf",
        value: |r| r.reward_window,
    },
    Series {
        title: "coverage %",
        colour: "#3a9d5d",
        value: |r| r.coverage,
    },
    Series {
        title: "collisions per 1,000 steps",
        colour: "#d6453d",
        value: |r| r.collisions_per_1k,
    },
];

/// The value range of a chart: from 0 (or the least value, if negative) to the greatest, never
/// empty.
pub fn value_range(values: &[f32]) -> (f32, f32) {
    let low = values.iter().copied().fold(0.0_f32, f32::min);
    let high = values.iter().copied().fold(f32::NEG_INFINITY, f32::max);
    if !high.is_finite() || high <= low {
        (low, low + 1.0)
    } else {
        (low, high)
    }
}

/// Draws the three charts of `records` into a `width` × `height` canvas.
pub fn draw(ctx: &CanvasRenderingContext2d, records: &[MetricRecord], width: f64, height: f64) {
    ctx.clear_rect(0.0, 0.0, width, height);
    let band = height / SERIES.len() as f64;
    let last_step = records.last().map_or(1, |r| r.step.max(1)) as f64;
    for (i, series) in SERIES.iter().enumerate() {
        let top = i as f64 * band;
        let (left, right, plot_top, bottom) = (44.0, width - 8.0, top + 18.0, top + band - 16.0);
        ctx.set_fill_style_str("#333");
        ctx.set_font("12px system-ui, sans-serif");
        let _ = ctx.fill_text(series.title, left, top + 12.0);
        ctx.set_stroke_style_str("#bbb");
        ctx.set_line_width(1.0);
        ctx.begin_path();
        ctx.move_to(left, plot_top);
        ctx.line_to(left, bottom);
        ctx.line_to(right, bottom);
        ctx.stroke();
        let values: Vec<f32> = records.iter().map(series.value).collect();
        let (low, high) = value_range(&values);
        ctx.set_fill_style_str("#777");
        ctx.set_font("10px system-ui, sans-serif");
        let _ = ctx.fill_text(&format!("{high:.0}"), 2.0, plot_top + 8.0);
        let _ = ctx.fill_text(&format!("{low:.0}"), 2.0, bottom);
        let _ = ctx.fill_text(
            &format!("step {}", last_step as u64),
            right - 70.0,
            bottom + 12.0,
        );
        if records.is_empty() {
            let _ = ctx.fill_text(
                "no window closed yet",
                left + 8.0,
                (plot_top + bottom) / 2.0,
            );
            continue;
        }
        let x = |step: u64| left + (right - left) * step as f64 / last_step;
        let y = |v: f32| bottom - (bottom - plot_top) * f64::from((v - low) / (high - low));
        ctx.begin_path();
        for (k, (record, &v)) in records.iter().zip(&values).enumerate() {
            if k == 0 {
                ctx.move_to(x(record.step), y(v));
            } else {
                ctx.line_to(x(record.step), y(v));
            }
        }
        ctx.set_stroke_style_str(series.colour);
        ctx.set_line_width(1.5);
        ctx.stroke();
        if records.len() == 1 {
            ctx.set_fill_style_str(series.colour);
            ctx.fill_rect(x(records[0].step) - 2.0, y(values[0]) - 2.0, 4.0, 4.0);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ranges_start_at_zero_and_are_never_empty() {
        assert_eq!(value_range(&[]), (0.0, 1.0));
        assert_eq!(value_range(&[3.0, 7.0]), (0.0, 7.0));
        assert_eq!(value_range(&[-2.0, 5.0]), (-2.0, 5.0));
        assert_eq!(value_range(&[0.0, 0.0]), (0.0, 1.0));
    }
}
