//! A few lines of SVG writing: escaping, fixed-precision numbers and element helpers.
//!
//! Written by hand rather than with an SVG crate: the report needs rectangles, polygons,
//! polylines, paths and text, nothing that a crate would make shorter, and printing every
//! number with a fixed precision is what makes the bytes deterministic.

use std::fmt::Write;

/// A number with two decimals, the precision of every coordinate in the report.
pub fn num(x: f64) -> String {
    let x = if x.is_finite() { x } else { 0.0 };
    let s = format!("{x:.2}");
    // `-0.00` and `0.00` are the same point: print one of them.
    if s == "-0.00" { "0.00".to_string() } else { s }
}

/// Text escaped for an XML attribute or element.
pub fn esc(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    for c in text.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&apos;"),
            // Control characters are not allowed in XML 1.0.
            c if (c as u32) < 0x20 && c != '\n' && c != '\t' => out.push(' '),
            c => out.push(c),
        }
    }
    out
}

/// `text` cut to `max` characters, with an ellipsis when cut.
pub fn truncate(text: &str, max: usize) -> String {
    if text.chars().count() <= max {
        return text.to_string();
    }
    let mut out: String = text.chars().take(max.saturating_sub(1)).collect();
    out.push('…');
    out
}

/// Approximate width of `text` in a sans-serif font of `size` px (for layout only).
pub fn text_width(text: &str, size: f64) -> f64 {
    text.chars().count() as f64 * size * 0.6
}

/// The document being written.
#[derive(Default)]
pub struct Svg {
    out: String,
}

/// Where a text is anchored.
#[derive(Clone, Copy)]
pub enum Anchor {
    Start,
    Middle,
    End,
}

impl Anchor {
    fn as_str(self) -> &'static str {
        match self {
            Anchor::Start => "start",
            Anchor::Middle => "middle",
            Anchor::End => "end",
        }
    }
}

impl Svg {
    /// Appends markup as is (callers escape what they interpolate).
    pub fn raw(&mut self, markup: &str) {
        self.out.push_str(markup);
    }

    pub fn open_group(&mut self, attrs: &str) {
        let _ = writeln!(self.out, "<g {attrs}>");
    }

    pub fn close_group(&mut self) {
        self.out.push_str("</g>\n");
    }

    pub fn rect(&mut self, x: f64, y: f64, w: f64, h: f64, style: &str) {
        let _ = writeln!(
            self.out,
            "<rect x=\"{}\" y=\"{}\" width=\"{}\" height=\"{}\" {style}/>",
            num(x),
            num(y),
            num(w.max(0.0)),
            num(h.max(0.0))
        );
    }

    pub fn circle(&mut self, cx: f64, cy: f64, r: f64, style: &str) {
        let _ = writeln!(
            self.out,
            "<circle cx=\"{}\" cy=\"{}\" r=\"{}\" {style}/>",
            num(cx),
            num(cy),
            num(r.max(0.0))
        );
    }

    pub fn line(&mut self, (x1, y1): (f64, f64), (x2, y2): (f64, f64), style: &str) {
        let _ = writeln!(
            self.out,
            "<line x1=\"{}\" y1=\"{}\" x2=\"{}\" y2=\"{}\" {style}/>",
            num(x1),
            num(y1),
            num(x2),
            num(y2)
        );
    }

    /// A polygon (`closed`) or a polyline through `points`.
    pub fn poly(&mut self, points: &[(f64, f64)], closed: bool, style: &str) {
        let tag = if closed { "polygon" } else { "polyline" };
        let pts: Vec<String> = points
            .iter()
            .map(|(x, y)| format!("{},{}", num(*x), num(*y)))
            .collect();
        let _ = writeln!(self.out, "<{tag} points=\"{}\" {style}/>", pts.join(" "));
    }

    pub fn path(&mut self, d: &str, style: &str) {
        let _ = writeln!(self.out, "<path d=\"{d}\" {style}/>");
    }

    /// One line of text.
    pub fn text(&mut self, x: f64, y: f64, anchor: Anchor, style: &str, text: &str) {
        let _ = writeln!(
            self.out,
            "<text x=\"{}\" y=\"{}\" text-anchor=\"{}\" {style}>{}</text>",
            num(x),
            num(y),
            anchor.as_str(),
            esc(text)
        );
    }

    /// The document, once its size is known (the body is laid out first).
    pub fn finish(self, width: f64, height: f64) -> String {
        format!(
            "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n\
             <svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{w}\" height=\"{h}\" \
             viewBox=\"0 0 {w} {h}\" font-family=\"DejaVu Sans, Helvetica, Arial, sans-serif\">\n\
             {body}</svg>\n",
            w = num(width),
            h = num(height),
            body = self.out
        )
    }
}

/// Checks that `doc` is well-formed as far as this writer's output goes: every element
/// closed in order, attributes quoted, no stray `<` or `&`. The report's tests and the
/// CLI's use it on every picture (no XML parser is a dependency of the project).
pub fn check_well_formed(doc: &str) -> Result<(), String> {
    let mut open: Vec<&str> = Vec::new();
    let mut rest = doc;
    while let Some(lt) = rest.find('<') {
        check_text(&rest[..lt])?;
        let after = &rest[lt + 1..];
        let gt = after
            .find('>')
            .ok_or_else(|| format!("unclosed tag at {:?}", truncate(after, 40)))?;
        let tag = &after[..gt];
        rest = &after[gt + 1..];
        if tag.starts_with('?') || tag.starts_with('!') {
            continue;
        }
        if let Some(name) = tag.strip_prefix('/') {
            match open.pop() {
                Some(top) if top == name.trim() => {}
                top => return Err(format!("</{name}> closes {top:?}")),
            }
            continue;
        }
        if !tag.matches('"').count().is_multiple_of(2) || tag.contains('<') {
            return Err(format!("malformed tag <{}>", truncate(tag, 60)));
        }
        let name = tag.split_whitespace().next().unwrap_or("");
        if name.is_empty() {
            return Err("empty tag".to_string());
        }
        if !tag.ends_with('/') {
            open.push(name);
        }
    }
    check_text(rest)?;
    match open.as_slice() {
        [] => Ok(()),
        left => Err(format!("unclosed elements {left:?}")),
    }
}

fn check_text(text: &str) -> Result<(), String> {
    if text.contains('>') {
        return Err(format!("stray '>' in {:?}", truncate(text, 40)));
    }
    for (i, _) in text.match_indices('&') {
        let entity = &text[i..];
        let ok = ["&amp;", "&lt;", "&gt;", "&quot;", "&apos;"]
            .iter()
            .any(|e| entity.starts_with(e));
        if !ok {
            return Err(format!("stray '&' in {:?}", truncate(text, 40)));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_have_a_fixed_precision_and_no_negative_zero() {
        assert_eq!(num(1.0), "1.00");
        assert_eq!(num(-0.001), "0.00");
        assert_eq!(num(2.345678), "2.35");
        assert_eq!(num(f64::NAN), "0.00");
    }

    #[test]
    fn markup_characters_are_escaped() {
        assert_eq!(
            esc("a < b && c > \"d\" 'e'"),
            "a &lt; b &amp;&amp; c &gt; &quot;d&quot; &apos;e&apos;"
        );
        assert_eq!(esc("bell\u{7}"), "bell ");
    }

    #[test]
    fn the_well_formedness_check_finds_what_breaks_a_document() {
        assert_eq!(
            check_well_formed("<?xml v?>\n<svg a=\"1\"><g><rect/></g><text>a &amp; b</text></svg>"),
            Ok(())
        );
        assert!(check_well_formed("<svg><g></svg>").is_err());
        assert!(check_well_formed("<svg><text>a & b</text></svg>").is_err());
        assert!(check_well_formed("<svg><text>a < b</text></svg>").is_err());
        assert!(check_well_formed("<svg a=\"1><g/></svg>").is_err());
        assert!(check_well_formed("<svg>").is_err());
    }

    #[test]
    fn truncation_counts_characters_not_bytes() {
        assert_eq!(truncate("2DMap←laser", 20), "2DMap←laser");
        assert_eq!(truncate("abcdefgh", 5), "abcd…");
    }
}
