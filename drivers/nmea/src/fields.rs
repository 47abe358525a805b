//! Field readers for a split sentence. A field that is empty or absent (the sentence ends
//! before it) is `None`; a field that is present but not a value of its kind, or out of
//! its range, is `None` too and is recorded in [`BadFields`]: one bad field never takes
//! its neighbours with it, and never reaches a fix as a number.

/// Positions (from 1) of the fields a sentence held but that were malformed or out of
/// range; fields past the 31st are not recorded.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct BadFields(pub u32);

impl BadFields {
    /// Whether no field was bad.
    pub fn is_empty(self) -> bool {
        self.0 == 0
    }

    /// The bad positions, ascending.
    pub fn iter(self) -> impl Iterator<Item = usize> {
        (1..32).filter(move |i| self.0 & (1 << i) != 0)
    }

    /// How many.
    pub fn count(self) -> u32 {
        self.0.count_ones()
    }
}

/// Exact powers of ten as f64 (10²² is the largest below 2⁵³ · 2^k exactly representable).
const POW10: [f64; 23] = [
    1e0, 1e1, 1e2, 1e3, 1e4, 1e5, 1e6, 1e7, 1e8, 1e9, 1e10, 1e11, 1e12, 1e13, 1e14, 1e15, 1e16,
    1e17, 1e18, 1e19, 1e20, 1e21, 1e22,
];

/// Digits the mantissa keeps (below 2⁶⁴); the later ones are dropped.
const MANTISSA_DIGITS: u32 = 19;

/// A decimal number as NMEA writes them, `[+|-]digits[.digits]` (at least one digit,
/// no exponent, no `inf` or `nan`), without core's float parser and its 10 KiB of
/// tables. With at most 15 significant digits and 22 decimals (every NMEA field) the
/// value is the mantissa divided by an exact power of ten, one correctly rounded
/// division: the same f64 as `str::parse`. Longer inputs keep their first 19 digits
/// (relative error below 1e-18 from the digits, plus a rounding per further power of
/// ten).
pub(crate) fn decimal(text: &str) -> Option<f64> {
    let b = text.as_bytes();
    let (negative, digits) = match b.first()? {
        b'-' => (true, &b[1..]),
        b'+' => (false, &b[1..]),
        _ => (false, b),
    };
    let (mut mantissa, mut kept, mut scale, mut seen, mut point) = (0u64, 0u32, 0i32, false, false);
    for &c in digits {
        match c {
            b'0'..=b'9' => {
                seen = true;
                if kept < MANTISSA_DIGITS {
                    mantissa = mantissa * 10 + u64::from(c - b'0');
                    if mantissa > 0 {
                        kept += 1;
                    }
                    scale -= i32::from(point);
                } else if !point {
                    // A dropped digit before the point still counts a power of ten.
                    scale = scale.saturating_add(1);
                }
            }
            b'.' if !point => point = true,
            _ => return None,
        }
    }
    if !seen {
        return None;
    }
    let mut v = mantissa as f64;
    let mut e = scale;
    while e < 0 {
        let k = (-e).min(22);
        v /= POW10[k as usize];
        e += k;
    }
    while e > 0 {
        let k = e.min(22);
        v *= POW10[k as usize];
        e -= k;
    }
    Some(if negative { -v } else { v })
}

/// Fields a sentence is split into at most (GSV with four satellites and a signal id has
/// 20; the rest of a longer sentence is not read).
const MAX_FIELDS: usize = 32;

/// Reads typed fields from a sentence, recording the bad ones.
pub(crate) struct Fields<'a> {
    /// Field `i` (from 1) at index `i - 1`.
    split: [&'a str; MAX_FIELDS],
    count: usize,
    pub(crate) bad: BadFields,
}

impl<'a> Fields<'a> {
    /// The fields of a sentence's body (after the tag, without the checksum).
    pub(crate) fn new(body: &'a str) -> Self {
        let mut split = [""; MAX_FIELDS];
        let mut count = 0;
        for (slot, field) in split.iter_mut().zip(body.split(',')) {
            *slot = field;
            count += 1;
        }
        Fields {
            split,
            count,
            bad: BadFields::default(),
        }
    }

    /// The field's text when present and not empty.
    pub(crate) fn text(&self, i: usize) -> Option<&'a str> {
        let k = i.checked_sub(1).filter(|k| *k < self.count)?;
        Some(self.split[k].trim()).filter(|v| !v.is_empty())
    }

    pub(crate) fn mark(&mut self, i: usize) {
        if (1..32).contains(&i) {
            self.bad.0 |= 1 << i;
        }
    }

    /// A number within `lo ..= hi`.
    pub(crate) fn real(&mut self, i: usize, lo: f64, hi: f64) -> Option<f64> {
        let v = self.text(i)?;
        match decimal(v) {
            Some(x) if x.is_finite() && x >= lo && x <= hi => Some(x),
            _ => {
                self.mark(i);
                None
            }
        }
    }

    /// A whole number within `lo ..= hi` (leading zeros allowed).
    pub(crate) fn whole(&mut self, i: usize, lo: u32, hi: u32) -> Option<u32> {
        let v = self.text(i)?;
        match v.parse::<u32>() {
            Ok(x) if (lo..=hi).contains(&x) => Some(x),
            _ => {
                self.mark(i);
                None
            }
        }
    }

    /// A single letter among `allowed`.
    pub(crate) fn letter(&mut self, i: usize, allowed: &[u8]) -> Option<u8> {
        let v = self.text(i)?;
        match v.as_bytes() {
            [c] if allowed.contains(c) => Some(*c),
            _ => {
                self.mark(i);
                None
            }
        }
    }

    /// UTC time of day `hhmmss[.s…]` → seconds since midnight (second 60 for a leap
    /// second).
    pub(crate) fn time(&mut self, i: usize) -> Option<f64> {
        let v = self.text(i)?;
        let parsed = (|| {
            let b = v.as_bytes();
            if b.len() < 6 || !b[..6].iter().all(u8::is_ascii_digit) {
                return None;
            }
            let h: f64 = decimal(&v[0..2])?;
            let m: f64 = decimal(&v[2..4])?;
            let s: f64 = decimal(&v[4..])?;
            (h < 24.0 && m < 60.0 && (0.0..61.0).contains(&s)).then_some(h * 3600.0 + m * 60.0 + s)
        })();
        if parsed.is_none() {
            self.mark(i);
        }
        parsed
    }

    /// A latitude (`degree_digits` 2) or longitude (3): `[d]ddmm.mmmm` at `i` and its
    /// hemisphere letter at `i + 1` → signed degrees (north, east positive).
    pub(crate) fn coordinate(&mut self, i: usize, degree_digits: usize) -> Option<f64> {
        let (value, hemi) = (self.text(i), self.text(i + 1));
        let (positive, negative, max) = if degree_digits == 2 {
            (b'N', b'S', 90.0)
        } else {
            (b'E', b'W', 180.0)
        };
        let (value, hemi) = match (value, hemi) {
            (None, None) => return None,
            (Some(v), Some(h)) => (v, h),
            (Some(_), None) => {
                self.mark(i + 1);
                return None;
            }
            (None, Some(_)) => return None,
        };
        let magnitude = (|| {
            let deg: f64 = decimal(value.get(..degree_digits)?)?;
            let min: f64 = decimal(value.get(degree_digits..)?)?;
            let ok = value.as_bytes()[..degree_digits]
                .iter()
                .all(u8::is_ascii_digit)
                && (0.0..60.0).contains(&min);
            let v = deg + min / 60.0;
            (ok && v <= max).then_some(v)
        })();
        let Some(magnitude) = magnitude else {
            self.mark(i);
            return None;
        };
        match hemi.as_bytes() {
            [c] if *c == positive => Some(magnitude),
            [c] if *c == negative => Some(-magnitude),
            _ => {
                self.mark(i + 1);
                None
            }
        }
    }

    /// A date `ddmmyy` → (year, month, day); two-digit years are 1980–2079.
    pub(crate) fn date_ddmmyy(&mut self, i: usize) -> Option<(u16, u8, u8)> {
        let v = self.text(i)?;
        let parsed = (|| {
            let b = v.as_bytes();
            if b.len() != 6 || !b.iter().all(u8::is_ascii_digit) {
                return None;
            }
            let d: u8 = v[0..2].parse().ok()?;
            let m: u8 = v[2..4].parse().ok()?;
            let y: u16 = v[4..6].parse().ok()?;
            let year = if y < 80 { 2000 + y } else { 1900 + y };
            ((1..=31).contains(&d) && (1..=12).contains(&m)).then_some((year, m, d))
        })();
        if parsed.is_none() {
            self.mark(i);
        }
        parsed
    }
}

#[cfg(test)]
mod tests {
    use super::decimal;
    use proptest::prelude::*;

    proptest! {
        /// Up to 15 significant digits and 22 decimals (beyond any NMEA field), the
        /// value is core's, bit for bit.
        #[test]
        fn decimals_equal_core_parsing(
            int in "[0-9]{0,8}", frac in proptest::option::of("[0-9]{0,7}"), sign in "[+-]?",
        ) {
            let text = match &frac {
                Some(f) => format!("{sign}{int}.{f}"),
                None => format!("{sign}{int}"),
            };
            let core = text.parse::<f64>().ok();
            let digits = int.len() + frac.as_ref().map_or(0, String::len);
            prop_assert_eq!(decimal(&text).map(f64::to_bits), core.filter(|_| digits > 0).map(f64::to_bits), "{}", text);
        }

        /// Any text: a number only when core reads one too, and then within 1e-15.
        #[test]
        fn anything_else_is_refused_or_close(text in "[-+0-9.eEa-z ]{0,30}") {
            if let Some(v) = decimal(&text) {
                let core: f64 = text.parse().unwrap();
                prop_assert!((v - core).abs() <= 1e-15 * core.abs(), "{} {} {}", text, v, core);
            }
        }
    }

    #[test]
    fn fields_as_receivers_write_them() {
        assert_eq!(decimal("4807.038"), Some(4807.038));
        assert_eq!(decimal("01131.000"), Some(1131.0));
        assert_eq!(decimal("-0.0005"), Some(-0.0005));
        assert_eq!(decimal("12."), Some(12.0));
        assert_eq!(decimal(".5"), Some(0.5));
        for bad in ["", ".", "-", "1e5", "inf", "nan", "1.2.3", "1,5", " 1"] {
            assert_eq!(decimal(bad), None, "{bad:?}");
        }
        // A million digits: the power of ten saturates, no overflow; the value is infinite.
        let huge = "9".repeat(1_000_000);
        assert_eq!(decimal(&huge), Some(f64::INFINITY));
        // 25 digits: the first 19 kept.
        let long = decimal("1234567890123456789012345").unwrap();
        assert!((long - 1.234_567_890_123_456_8e24).abs() <= 1e9);
    }
}
