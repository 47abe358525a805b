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
        match v.parse::<f64>() {
            Ok(x) if x.is_finite() && x >= lo && x <= hi => Some(x),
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
            let h: f64 = v[0..2].parse().ok()?;
            let m: f64 = v[2..4].parse().ok()?;
            let s: f64 = v[4..].parse().ok()?;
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
            let deg: f64 = value.get(..degree_digits)?.parse().ok()?;
            let min: f64 = value.get(degree_digits..)?.parse().ok()?;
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
