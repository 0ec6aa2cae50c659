//! Mitsuba's curve files (for `linearcurve`): one control point per line, `x y z radius`, blank lines between
//! curves, each curve at least two points long.

use crate::scene::error::{LoadError, Position};
use std::path::Path;

/// The control points of a curve file (position and radius) and each curve's first point.
pub type CurveFile = (Vec<[f32; 4]>, Vec<usize>);

/// Parses a curve file's text; errors name `path` and the line.
pub fn parse_curves(text: &str, path: &Path) -> Result<CurveFile, LoadError> {
    let (mut points, mut curves) = (Vec::new(), Vec::new());
    let mut in_curve = false;
    let close = |curves: &[usize], points: &[[f32; 4]], line: usize| -> Result<(), LoadError> {
        match curves.last() {
            Some(&first) if points.len() - first < 2 => Err(LoadError::at(
                path,
                Position::Line(line as u32),
                "a curve needs at least two control points (curves are separated by blank lines)",
            )),
            _ => Ok(()),
        }
    };
    for (i, line) in text.lines().enumerate() {
        let fields: Vec<&str> = line.split_whitespace().collect();
        if fields.is_empty() {
            if in_curve {
                close(&curves, &points, i)?;
            }
            in_curve = false;
            continue;
        }
        let bad =
            || LoadError::at(path, Position::Line(i as u32 + 1), format!("expected x y z radius, found {line:?}"));
        if fields.len() != 4 {
            return Err(bad());
        }
        let mut p = [0f32; 4];
        for (v, f) in p.iter_mut().zip(&fields) {
            *v = f.parse().map_err(|_| bad())?;
        }
        if !p.iter().all(|v| v.is_finite()) || p[3] < 0.0 {
            let e = "a control point must be finite and its radius not negative";
            return Err(LoadError::at(path, Position::Line(i as u32 + 1), e));
        }
        if !in_curve {
            curves.push(points.len());
            in_curve = true;
        }
        points.push(p);
    }
    if curves.is_empty() {
        return Err(LoadError::file(path, "no control points (a curve file has lines of x y z radius)"));
    }
    close(&curves, &points, text.lines().count())?;
    Ok((points, curves))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn curves_are_split_at_blank_lines_and_errors_name_the_line() {
        let p = Path::new("c.txt");
        let (pts, curves) = parse_curves("-1 0 0 0.5\n 1 1.4 1.2 0.5\n\n\n-1 5 2 1\n-2 4 2 2\n4 1 2 5\n", p).unwrap();
        assert_eq!((pts.len(), curves), (5, vec![0, 2]));
        assert_eq!(pts[1], [1.0, 1.4, 1.2, 0.5]);
        let e = parse_curves("0 0 0 1\n1 1 1\n", p).unwrap_err().to_string();
        assert!(e.contains("c.txt:2") && e.contains("x y z radius"), "{e}");
        let e = parse_curves("0 0 0 1\n\n1 1 1 1\n2 2 2 1\n", p).unwrap_err().to_string();
        assert!(e.contains("c.txt:1") && e.contains("two control points"), "{e}");
        assert!(parse_curves("0 0 0 -1\n1 1 1 1\n", p).unwrap_err().to_string().contains("not negative"));
        assert!(parse_curves("0 0 nan 1\n1 1 1 1\n", p).unwrap_err().to_string().contains("finite"));
        assert!(parse_curves("\n \n", p).unwrap_err().to_string().contains("no control points"));
    }
}
