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

/// [`parse_cell`] on raw bytes, for the hot loop over frame rows.
pub(crate) fn parse_cell_bytes(cell: &[u8]) -> Result<Option<f64>, String> {
    if cell.is_empty() {
        return Ok(None);
    }
    if let Some(v) = parse_plain_decimal(cell) {
        return Ok(Some(v));
    }
    match std::str::from_utf8(cell) {
        Ok(text) => parse_cell(text),
        Err(_) => Err(format!(
            "`{}` is not a number (not UTF-8)",
            String::from_utf8_lossy(cell)
        )),
    }
}

/// Parses one numeric cell: empty → `None` (a missing value); otherwise a finite number.
/// NaN, infinities and numbers too large for f64 are refused, never passed on.
pub(crate) fn parse_cell(cell: &str) -> Result<Option<f64>, String> {
    if cell.is_empty() {
        return Ok(None);
    }
    if let Some(v) = parse_plain_decimal(cell.as_bytes()) {
        return Ok(Some(v));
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

pub(crate) const POWERS_OF_TEN: [f64; 16] = [
    1e0, 1e1, 1e2, 1e3, 1e4, 1e5, 1e6, 1e7, 1e8, 1e9, 1e10, 1e11, 1e12, 1e13, 1e14, 1e15,
];

/// Fast path for the plain decimals take files are made of (`-368.189453`): at most 15
/// digits, no exponent. The digits form an integer below 2⁵³ and 10^k is exact, so one
/// IEEE division gives the correctly rounded value — the same as `str::parse`.
fn parse_plain_decimal(b: &[u8]) -> Option<f64> {
    let (negative, digits) = match b.first()? {
        b'-' => (true, &b[1..]),
        b'+' => (false, &b[1..]),
        _ => (false, b),
    };
    let mut mantissa: u64 = 0;
    let mut count = 0;
    let mut decimals = None;
    for (i, &c) in digits.iter().enumerate() {
        match c {
            b'0'..=b'9' if count < 15 => {
                mantissa = mantissa * 10 + u64::from(c - b'0');
                count += 1;
            }
            b'.' if decimals.is_none() => decimals = Some(i),
            _ => return None,
        }
    }
    if count == 0 {
        return None;
    }
    let frac = decimals.map_or(0, |i| digits.len() - i - 1);
    let v = mantissa as f64 / POWERS_OF_TEN[frac];
    Some(if negative { -v } else { v })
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

    #[test]
    fn the_fast_path_agrees_with_std_parse() {
        let mut x = 0.2718_f64;
        for _ in 0..20_000 {
            x = (x * 7919.0 + 0.17).fract();
            for text in [
                format!("{:.6}", x * 3000.0 - 1500.0),
                format!("{:.3}", x * 10.0),
                format!("-{:.9}", x),
            ] {
                assert_eq!(
                    parse_cell(&text),
                    Ok(Some(text.parse::<f64>().unwrap())),
                    "{text}"
                );
            }
        }
        for text in [
            "0",
            "-0.5",
            "+2.",
            ".25",
            "1e3",
            "12345678901234567",
            "1.5E-3",
        ] {
            assert_eq!(
                parse_cell(text),
                Ok(Some(text.parse::<f64>().unwrap())),
                "{text}"
            );
        }
        assert!(
            parse_cell("-").is_err() && parse_cell(".").is_err() && parse_cell("1.2.3").is_err()
        );
    }
}
