//! Just enough SVG for the report's figures: a figure with its text alternative, axes
//! with ticks and units, and escaping. Coordinates are written to 0.1 px so the page
//! stays small and its bytes do not depend on float formatting noise.

use std::fmt::Write;

/// The rules the figures' classes need: in the report page's style, and in every figure
/// `plot` writes as a file of its own.
pub const FIGURE_STYLE: &str = r#"svg { font-family: "DejaVu Sans", Helvetica, Arial, sans-serif; font-size: 11px; overflow: visible; }
svg .frame { fill: none; stroke: #8c959f; stroke-width: 1; }
svg .tick { stroke: #8c959f; stroke-width: 1; }
svg .mid { text-anchor: middle; }
svg .end { text-anchor: end; }
svg .label { font-size: 11.5px; fill: #24292f; }
svg .tick.mid, svg .tick.end { fill: #57606a; stroke: none; font-size: 10px; }
svg .title { font-size: 12.5px; font-weight: bold; fill: #24292f; }
svg .small { font-size: 9.5px; fill: #57606a; }
svg .light { fill: #fff; }
svg .path { fill: none; stroke-width: 1.1; stroke-linejoin: round; }
"#;

/// One figure: an `<svg>` with a `<title>` and a `<desc>` that say what it shows, in
/// numbers, for readers who cannot see it.
pub struct Figure {
    width: f64,
    height: f64,
    title: String,
    desc: String,
    body: String,
}

impl Figure {
    pub fn new(width: f64, height: f64, title: &str, desc: &str) -> Figure {
        Figure {
            width,
            height,
            title: title.to_string(),
            desc: desc.to_string(),
            body: String::new(),
        }
    }

    /// Appends raw SVG markup (the caller escapes any text in it).
    pub fn push(&mut self, markup: &str) {
        self.body.push_str(markup);
    }

    pub fn text(&mut self, x: f64, y: f64, class: &str, text: &str) {
        let _ = write!(
            self.body,
            r#"<text x="{}" y="{}" class="{class}">{}</text>"#,
            px(x),
            px(y),
            escape(text)
        );
    }

    pub fn rect(&mut self, x: f64, y: f64, w: f64, h: f64, attrs: &str) {
        let _ = write!(
            self.body,
            r#"<rect x="{}" y="{}" width="{}" height="{}" {attrs}/>"#,
            px(x),
            px(y),
            px(w),
            px(h)
        );
    }

    /// A bitmap (a `data:` URI) stretched over `area` (left, top, width, height), its
    /// pixels kept square-edged.
    pub fn image(&mut self, area: (f64, f64, f64, f64), href: &str) {
        let _ = write!(
            self.body,
            r#"<image x="{}" y="{}" width="{}" height="{}" preserveAspectRatio="none" style="image-rendering:pixelated" href="{href}"/>"#,
            px(area.0),
            px(area.1),
            px(area.2),
            px(area.3)
        );
    }

    pub fn finish(self) -> String {
        self.svg("")
    }

    /// The figure as an SVG file of its own: its style inside it, on a white ground.
    pub fn standalone(self) -> String {
        let (w, h) = (self.width, self.height);
        let ground = format!(
            r##"<style>{FIGURE_STYLE}</style><rect width="{}" height="{}" fill="#fff"/>"##,
            px(w),
            px(h)
        );
        format!(
            "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n{}\n",
            self.svg(&ground)
        )
    }

    fn svg(self, head: &str) -> String {
        format!(
            r#"<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 {w} {h}" width="{w}" height="{h}" role="img"><title>{}</title><desc>{}</desc>{head}{}</svg>"#,
            escape(&self.title),
            escape(&self.desc),
            self.body,
            w = px(self.width),
            h = px(self.height),
        )
    }
}

/// A linear map from data to pixels.
#[derive(Debug, Clone, Copy)]
pub struct Scale {
    pub lo: f64,
    pub hi: f64,
    pub from: f64,
    pub to: f64,
}

impl Scale {
    pub fn at(&self, v: f64) -> f64 {
        let span = self.hi - self.lo;
        let t = if span > 0.0 {
            (v - self.lo) / span
        } else {
            0.5
        };
        self.from + (self.to - self.from) * t
    }
}

/// A plot area with its two scales; y grows upward.
#[derive(Debug, Clone, Copy)]
pub struct Axes {
    pub x: Scale,
    pub y: Scale,
}

impl Axes {
    /// The plot area `(left, top, width, height)` in pixels over data ranges `x` and `y`.
    pub fn new(area: (f64, f64, f64, f64), x: (f64, f64), y: (f64, f64)) -> Axes {
        let (left, top, width, height) = area;
        Axes {
            x: Scale {
                lo: x.0,
                hi: x.1,
                from: left,
                to: left + width,
            },
            y: Scale {
                lo: y.0,
                hi: y.1,
                from: top + height,
                to: top,
            },
        }
    }

    pub fn left(&self) -> f64 {
        self.x.from
    }

    pub fn right(&self) -> f64 {
        self.x.to
    }

    pub fn top(&self) -> f64 {
        self.y.to
    }

    pub fn bottom(&self) -> f64 {
        self.y.from
    }

    /// The frame, ticks and tick labels, and the two axis labels (with units).
    pub fn draw(&self, fig: &mut Figure, x_label: &str, y_label: &str) {
        self.draw_x(fig, x_label);
        self.draw_y(fig, y_label);
    }

    /// The plot area's outline.
    pub fn frame(&self, fig: &mut Figure) {
        let (l, r, t, b) = (self.left(), self.right(), self.top(), self.bottom());
        fig.rect(l, t, r - l, b - t, r#"class="frame""#);
    }

    /// The frame with the x axis's ticks and label only.
    pub fn draw_x(&self, fig: &mut Figure, x_label: &str) {
        self.frame(fig);
        let (l, r, b) = (self.left(), self.right(), self.bottom());
        for v in ticks(self.x.lo, self.x.hi, 6) {
            let x = self.x.at(v);
            fig.push(&format!(
                r#"<path class="tick" d="M{} {}v4"/>"#,
                px(x),
                px(b)
            ));
            fig.text(x, b + 14.0, "tick mid", &number(v));
        }
        fig.text((l + r) / 2.0, b + 29.0, "label mid", x_label);
    }

    /// The y axis's ticks and label (no frame).
    pub fn draw_y(&self, fig: &mut Figure, y_label: &str) {
        let (l, t, b) = (self.left(), self.top(), self.bottom());
        for v in ticks(self.y.lo, self.y.hi, 5) {
            let y = self.y.at(v);
            fig.push(&format!(
                r#"<path class="tick" d="M{} {}h-4"/>"#,
                px(l),
                px(y)
            ));
            fig.text(l - 6.0, y + 3.5, "tick end", &number(v));
        }
        fig.push(&format!(
            r#"<text class="label mid" transform="translate({} {}) rotate(-90)">{}</text>"#,
            px(l - 32.0),
            px((t + b) / 2.0),
            escape(y_label)
        ));
    }

    /// A path through `points` (data coordinates); `None` breaks the line.
    pub fn path(&self, points: impl IntoIterator<Item = Option<(f64, f64)>>) -> String {
        let mut d = String::new();
        let mut pen_down = false;
        for p in points {
            match p {
                Some((x, y)) => {
                    let op = if pen_down { 'L' } else { 'M' };
                    let _ = write!(d, "{op}{} {}", px(self.x.at(x)), px(self.y.at(y)));
                    pen_down = true;
                }
                None => pen_down = false,
            }
        }
        d
    }
}

/// Round tick values (1, 2 or 5 × 10^k apart) covering `lo..=hi`, about `n` of them.
pub fn ticks(lo: f64, hi: f64, n: usize) -> Vec<f64> {
    if hi <= lo || !lo.is_finite() || !hi.is_finite() {
        return vec![lo];
    }
    let raw = (hi - lo) / n as f64;
    let magnitude = 10f64.powf(raw.log10().floor());
    let step = [1.0, 2.0, 5.0, 10.0]
        .iter()
        .map(|m| m * magnitude)
        .find(|s| *s >= raw)
        .unwrap_or(10.0 * magnitude);
    let first = (lo / step).ceil() as i64;
    let last = (hi / step + 1e-9).floor() as i64;
    (first..=last).map(|k| k as f64 * step).collect()
}

/// A number as a tick or caption shows it: integers plain, others to two significant
/// decimals at most.
pub fn number(v: f64) -> String {
    if (v - v.round()).abs() < 1e-9 {
        format!("{}", v.round() as i64)
    } else if v.abs() >= 10.0 {
        format!("{v:.1}")
    } else {
        let s = format!("{v:.2}");
        s.trim_end_matches('0').to_string()
    }
}

/// A pixel coordinate to 0.1 px.
pub fn px(v: f64) -> String {
    let tenths = (v * 10.0).round() as i64;
    if tenths % 10 == 0 {
        format!("{}", tenths / 10)
    } else {
        format!("{:.1}", tenths as f64 / 10.0)
    }
}

/// Text for HTML and SVG: the five characters XML reserves, escaped.
pub fn escape(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    for c in text.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&#39;"),
            _ => out.push(c),
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ticks_are_round_and_inside_the_range() {
        let shown = |lo, hi| ticks(lo, hi, 5).into_iter().map(number).collect::<Vec<_>>();
        assert_eq!(shown(0.0, 60.0), ["0", "20", "40", "60"]);
        assert_eq!(shown(-43.0, 130.0), ["0", "50", "100"]);
        assert_eq!(shown(-61.0, 130.0), ["-50", "0", "50", "100"]);
        assert_eq!(shown(0.0, 1.0), ["0", "0.2", "0.4", "0.6", "0.8", "1"]);
    }

    #[test]
    fn numbers_and_pixels_print_short() {
        assert_eq!(number(40.0), "40");
        assert_eq!(number(0.25), "0.25");
        assert_eq!(number(0.2), "0.2");
        assert_eq!(px(12.04), "12");
        assert_eq!(px(12.06), "12.1");
        assert_eq!(px(-0.04), "0");
    }

    #[test]
    fn text_is_escaped_and_figures_carry_their_alternative() {
        assert_eq!(escape(r#"<a & "b">"#), "&lt;a &amp; &quot;b&quot;&gt;");
        let mut f = Figure::new(10.0, 10.0, "κ < 1", "two & three");
        f.text(1.0, 2.0, "c", "x<y");
        let svg = f.finish();
        assert!(svg.contains("<title>κ &lt; 1</title><desc>two &amp; three</desc>"));
        assert!(svg.contains(r#"<text x="1" y="2" class="c">x&lt;y</text>"#));
    }
}
