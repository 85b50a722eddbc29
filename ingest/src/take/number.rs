//! Number formatting shared by the text writers.

/// Appends `v` with exactly six decimals (`-12.345600`), rounding half away from zero on
/// the value scaled by 10⁶ — Motive's precision. Much faster than `format!("{:.6}")` on the
/// millions of cells of a take. Values must be finite and below 9·10¹² in magnitude.
pub fn push_fixed6(line: &mut Vec<u8>, v: f64) {
    let scaled = (v * 1e6).round() as i64;
    if scaled < 0 {
        line.push(b'-');
    }
    let magnitude = scaled.unsigned_abs();
    push_u64(line, magnitude / 1_000_000);
    line.push(b'.');
    let frac = magnitude % 1_000_000;
    let mut div = 100_000;
    while div > 0 {
        line.push(b'0' + (frac / div % 10) as u8);
        div /= 10;
    }
}

fn push_u64(line: &mut Vec<u8>, mut n: u64) {
    let mut buf = [0u8; 20];
    let mut i = buf.len();
    loop {
        i -= 1;
        buf[i] = b'0' + (n % 10) as u8;
        n /= 10;
        if n == 0 {
            break;
        }
    }
    line.extend_from_slice(&buf[i..]);
}

/// Parses one numeric cell: empty → `None` (a missing value); otherwise a finite number.
/// NaN, infinities and numbers too large for f64 are refused, never passed on.
pub(crate) fn parse_cell(cell: &str) -> Result<Option<f64>, String> {
    if cell.is_empty() {
        return Ok(None);
    }
    let show = || {
        if cell.len() > 40 {
            format!(
                "{}… ({} characters)",
                &cell[..cell.char_indices().nth(40).map_or(cell.len(), |(i, _)| i)],
                cell.len()
            )
        } else {
            cell.to_string()
        }
    };
    match cell.parse::<f64>() {
        Ok(v) if v.is_finite() => Ok(Some(v)),
        Ok(_) => Err(format!("`{}` is not a finite number", show())),
        Err(_) => Err(format!("`{}` is not a number", show())),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn fixed(v: f64) -> String {
        let mut b = Vec::new();
        push_fixed6(&mut b, v);
        String::from_utf8(b).unwrap()
    }

    #[test]
    fn six_decimals_as_motive_writes_them() {
        assert_eq!(fixed(0.0), "0.000000");
        assert_eq!(fixed(-368.189453), "-368.189453");
        assert_eq!(fixed(1292.4616704), "1292.461670");
        assert_eq!(fixed(-0.0000004), "0.000000");
        assert_eq!(fixed(0.9999999), "1.000000");
        assert_eq!(fixed(120.0), "120.000000");
    }

    #[test]
    fn fixed_formatting_agrees_with_std_away_from_ties() {
        let mut x = 0.123456789_f64;
        for _ in 0..10_000 {
            x = (x * 7919.0 + 0.3).fract() * 4000.0 - 2000.0;
            let std = format!("{x:.6}");
            let std = if std == "-0.000000" {
                "0.000000".into()
            } else {
                std
            };
            assert_eq!(fixed(x), std, "{x}");
        }
    }
}
