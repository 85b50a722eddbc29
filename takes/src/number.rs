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

/// A marker's position from the three cells at `first`, `first + 1`, `first + 2` (`cell`
/// gives a cell's text), scaled to mm: all three empty is a gap (NaN), some but not all
/// is refused. An error names the cell (its index) and the rule.
pub(crate) fn parse_xyz<'a>(
    cell: impl Fn(usize) -> &'a str,
    first: usize,
    scale: f64,
) -> Result<[f64; 3], (usize, String)> {
    let mut p = [f64::NAN; 3];
    let mut present = 0;
    for (k, v) in p.iter_mut().enumerate() {
        if let Some(x) = parse_cell(cell(first + k)).map_err(|r| (first + k, r))? {
            *v = x * scale;
            present += 1;
        }
    }
    match present {
        0 => Ok([f64::NAN; 3]),
        3 => Ok(p),
        _ => Err((
            first,
            format!("{present} of 3 coordinates filled; all or none must be"),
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
pub(crate) fn parse_plain_decimal(b: &[u8]) -> Option<f64> {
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

/// A cell as Motive writes it, `[-+]?d{1,7}(.d{1,7})?`: the `len` bytes that open `from`.
/// Eight bytes are classified and converted at a time (SWAR). `None` for any other cell,
/// which `parse_plain_decimal` then reads. The mantissa and the division
/// (`mantissa / scale`) are `parse_plain_decimal`'s, so the value is the same to the bit.
/// Inlined into the row loop: called, it returned the number through the stack, and the
/// caller's 16-byte load of the two 8-byte stores waited on a failed store forwarding —
/// two fifths of the row loop's time.
#[inline(always)]
pub(crate) fn motive_cell(from: &[u8], len: usize) -> Option<Decimal> {
    match from.get(..17) {
        Some(from) => motive_cell_in(from.try_into().expect("17 bytes"), len),
        None => motive_cell_padded(from, len),
    }
}

/// The last cells of a row: read from a copy padded with non-digits.
#[cold]
fn motive_cell_padded(from: &[u8], len: usize) -> Option<Decimal> {
    let mut padded = [0u8; 17];
    padded[..len.min(17)].copy_from_slice(&from[..len.min(17)]);
    motive_cell_in(&padded, len)
}

#[inline(always)]
fn motive_cell_in(from: &[u8; 17], len: usize) -> Option<Decimal> {
    let negative = from[0] == b'-';
    let sign = usize::from(negative || from[0] == b'+');
    if len > sign + 15 {
        return None;
    }
    let six = (sign + 8..=sign + 14).contains(&len) && from[len - 7] == b'.';
    if let Some(mantissa) = six.then(|| six_decimals(from, sign, len)).flatten() {
        let m = mantissa as i64 as f64;
        return Some(Decimal {
            mantissa: if negative { -m } else { m },
            scale: 1e6,
        });
    }
    let body = &from[sign..sign + 16];
    let whole = leading_digits(word(&body[..8]))?;
    let (mantissa, decimals) = if sign + whole.count == len {
        (whole.value, 0)
    } else if body[whole.count] == b'.' {
        let fraction = leading_digits(word(&body[whole.count + 1..whole.count + 9]))?;
        if sign + whole.count + 1 + fraction.count != len {
            return None;
        }
        let mantissa = whole.value * POWER_OF_TEN_U64[fraction.count] + fraction.value;
        (mantissa, fraction.count)
    } else {
        return None;
    };
    // Below 10^14, so the signed conversion (one instruction) is exact.
    let m = mantissa as i64 as f64;
    Some(Decimal {
        mantissa: if negative { -m } else { m },
        scale: POWERS_OF_TEN[decimals],
    })
}

/// A number as its digits give it, before the one division that makes its value, so that
/// the divisions of a value's cells are done together, two or four to a vector
/// instruction: one at a time, waiting on the division was a sixth of a take's parse. The
/// value is `mantissa / scale`, correctly rounded: `parse_plain_decimal`'s, since
/// −(m / s) = (−m) / s exactly.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Decimal {
    /// The digits as an integer, with the sign: exact below 2⁵³.
    pub mantissa: f64,
    /// 10 to the number of decimals.
    pub scale: f64,
}

impl Decimal {
    /// A value already made, or NaN for a missing one: divided by 1, it stays itself.
    pub fn exact(value: f64) -> Decimal {
        Decimal {
            mantissa: value,
            scale: 1.0,
        }
    }
}

/// The digits of `d{1,7}.dddddd` (Motive's `%.6f`, the dot already found at `len − 7`) as
/// an integer. Both parts' lengths follow from the dot, so both are converted at once,
/// neither waiting on the other's digit count.
#[inline(always)]
fn six_decimals(from: &[u8; 17], sign: usize, len: usize) -> Option<u64> {
    let whole = digits(word(&from[sign..sign + 8]), len - 7 - sign)?;
    let fraction = digits(word(&from[len - 6..len + 2]), 6)?;
    Some(whole * 1_000_000 + fraction)
}

/// The value of the first `count` (1 to 8) bytes of `w` (first byte lowest), if they are
/// all ASCII digits.
#[inline(always)]
fn digits(w: u64, count: usize) -> Option<u64> {
    const ZEROS: u64 = 0x3030_3030_3030_3030;
    // As in `leading_digits`: the lowest flag is exact, so none among the first `count`
    // bytes is flagged exactly when they are all digits.
    let non_digit =
        (w.wrapping_add(0x4646_4646_4646_4646) | w.wrapping_sub(ZEROS)) & 0x8080_8080_8080_8080;
    if non_digit & (u64::MAX >> (8 * (8 - count))) != 0 {
        return None;
    }
    Some(eight_digits(w.wrapping_sub(ZEROS) << (8 * (8 - count))))
}

/// Eight digit values (first byte lowest, most significant first) as one integer.
#[inline(always)]
fn eight_digits(v: u64) -> u64 {
    let v = v.wrapping_mul(10).wrapping_add(v >> 8);
    (((v & 0x0000_00FF_0000_00FF).wrapping_mul(100 + (1_000_000 << 32)))
        .wrapping_add(((v >> 16) & 0x0000_00FF_0000_00FF).wrapping_mul(1 + (10_000 << 32)))
        >> 32)
        & 0xFFFF_FFFF
}

const POWER_OF_TEN_U64: [u64; 8] = [1, 10, 100, 1_000, 10_000, 100_000, 1_000_000, 10_000_000];

#[inline(always)]
fn word(eight: &[u8]) -> u64 {
    let mut w = [0u8; 8];
    w.copy_from_slice(eight);
    u64::from_le_bytes(w)
}

struct Digits {
    value: u64,
    count: usize,
}

/// The 1 to 7 ASCII digits that open `w` (first byte lowest), if a non-digit follows them.
#[inline(always)]
fn leading_digits(w: u64) -> Option<Digits> {
    const ZEROS: u64 = 0x3030_3030_3030_3030;
    // A byte's high bit is set where it is not a digit; bytes below the first such byte
    // neither carry nor borrow, so the lowest flag is exact.
    let non_digit =
        (w.wrapping_add(0x4646_4646_4646_4646) | w.wrapping_sub(ZEROS)) & 0x8080_8080_8080_8080;
    let count = (non_digit.trailing_zeros() / 8) as usize;
    if count == 0 || count == 8 {
        return None;
    }
    // Digits to values, then shifted up so the 8 - count missing leading digits are zeros.
    Some(Digits {
        value: eight_digits(w.wrapping_sub(ZEROS) << (8 * (8 - count))),
        count,
    })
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

    #[test]
    fn eight_bytes_at_a_time_read_what_the_plain_reader_reads() {
        let mut x = 0.5772_f64;
        let mut cells = vec![
            "0.000000".to_string(),
            "-0.5".into(),
            "+2.25".into(),
            "1234567.1234567".into(),
            "7".into(),
            "-0000001.0000001".into(),
        ];
        for _ in 0..20_000 {
            x = (x * 7919.0 + 0.17).fract();
            let digits = (x * 1e6) as usize % 8;
            cells.push(format!(
                "{:.*}",
                digits,
                (x - 0.4) * 10f64.powi((x * 1e3) as i32 % 8)
            ));
        }
        let mut read = 0;
        for cell in &cells {
            let text = format!("{cell},0.000000,0.000000,0.000000");
            let plain = parse_plain_decimal(cell.as_bytes()).unwrap();
            for from in [text.as_bytes(), cell.as_bytes()] {
                if let Some(v) = motive_cell(from, cell.len()) {
                    let value = v.mantissa / v.scale;
                    assert_eq!(value.to_bits(), plain.to_bits(), "{cell}");
                    read += 1;
                }
            }
        }
        assert!(
            read > cells.len() * 18 / 10,
            "{read} of {}",
            2 * cells.len()
        );
        for other in [
            "12345678.5",
            "1.12345678",
            ".5",
            "5.",
            "-",
            "1e3",
            "1.5 ",
            "1.2.3",
            "\u{e9}1.5",
            "--1.5",
            "1e.000000",
            "-.000000",
            "12345678.000000",
            "1.00000x",
            "+-1.000000",
            "1 .000000",
        ] {
            let text = format!("{other},0.000000,0.000000,0.000000");
            assert!(
                motive_cell(text.as_bytes(), other.len()).is_none(),
                "{other}"
            );
            assert!(
                motive_cell(other.as_bytes(), other.len()).is_none(),
                "{other}"
            );
        }
    }
}
