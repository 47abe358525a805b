//! ViSP's `.cao` wireframe format (`vpMbTracker::loadCAOModel`): a version line (`V1`,
//! `V2`), `load("file.cao")` lines that include other models, then the points, the 3D
//! lines, the faces made of lines, the faces made of points, and (optionally, at the end)
//! the cylinders and the circles, each section a count followed by that many records.
//!
//! One record per line. A line whose first non-blank character is `#` is a comment, and
//! so is whatever follows a record's numbers (a trailing `# …` or `// …`), except the
//! parameters ViSP reads there (`name=…`, `useLod=…`, …), which are skipped. `V2` points
//! carry two more integers (an image position) after x y z, ignored here. Coordinates are
//! in the model's frame, metres.

use heapless::Vec;

/// A polygon of the model, in the order its file gave it (the outward normal by the
/// right-hand rule, as ViSP's visibility test reads it).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Face {
    /// First entry in [`CaoModel::face_indices`].
    pub first: u32,
    /// Entries: point indices of the polygon's vertices ([`FaceKind::Points`]) or indices
    /// of its lines ([`FaceKind::Lines`]).
    pub len: u32,
    /// What the entries index.
    pub kind: FaceKind,
}

/// What a [`Face`]'s entries index.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FaceKind {
    /// Vertices, consecutive ones (and the last with the first) joined by a segment.
    Points,
    /// 3D lines of [`CaoModel::lines`], each a segment of the face.
    Lines,
}

/// A cylinder: the points at the ends of its axis and its radius, m.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Cylinder {
    /// Axis end points (indices into [`CaoModel::points`]).
    pub axis: [u32; 2],
    /// Radius, m.
    pub radius: f64,
}

/// A circle: its radius (m), centre and two more points of its plane (indices).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Circle {
    /// Radius, m.
    pub radius: f64,
    /// Centre, then two points of the circle's plane (indices into [`CaoModel::points`]).
    pub points: [u32; 3],
}

/// A `.cao` model with room for `P` points, `L` lines, `F` faces and `I` face entries
/// (16 cylinders and 16 circles). Included files are merged in: their indices are
/// shifted by the points and lines before them.
#[derive(Debug, Clone, PartialEq)]
pub struct CaoModel<
    const P: usize = 512,
    const L: usize = 512,
    const F: usize = 256,
    const I: usize = 2048,
> {
    /// Points, model frame, m.
    pub points: Vec<[f64; 3], P>,
    /// 3D lines: pairs of point indices.
    pub lines: Vec<[u32; 2], L>,
    /// Faces, from lines and from points, in file order.
    pub faces: Vec<Face, F>,
    /// The faces' entries.
    pub face_indices: Vec<u32, I>,
    /// Cylinders.
    pub cylinders: Vec<Cylinder, 16>,
    /// Circles.
    pub circles: Vec<Circle, 16>,
}

/// What is wrong with a `.cao` text.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum CaoErrorKind {
    /// The first record is not `V<n>`.
    Header,
    /// The text ends inside a section.
    Truncated,
    /// A record has fewer numbers than its section needs, or one is not a number.
    BadRecord,
    /// A coordinate or radius is not finite (or a radius not positive).
    NotFinite,
    /// An index names a point or line that does not exist (in its own file).
    Index,
    /// A face with fewer than 2 entries (a 2-point face is a segment, as in ViSP).
    Degenerate,
    /// More than the model's capacity, or a count above 100 000.
    Capacity,
    /// A `load(…)` the resolver did not give, a cyclic one, or one nested too deep.
    Load,
}

/// A `.cao` error: what, and where (1-based line of the file it is in; `depth` 0 is the
/// top file, 1 a file it loads, …).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct CaoError {
    /// What.
    pub kind: CaoErrorKind,
    /// Line, 1-based.
    pub line: u32,
    /// Include depth of the file.
    pub depth: u8,
}

impl core::fmt::Display for CaoError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        let what = match self.kind {
            CaoErrorKind::Header => "expected a version line such as V1",
            CaoErrorKind::Truncated => "the file ends inside a section",
            CaoErrorKind::BadRecord => "a record with too few numbers, or one that is not a number",
            CaoErrorKind::NotFinite => "a coordinate or radius that is not a finite number",
            CaoErrorKind::Index => "an index to a point or line that does not exist",
            CaoErrorKind::Degenerate => "a face with fewer than 2 entries",
            CaoErrorKind::Capacity => "more points, lines or faces than the model holds",
            CaoErrorKind::Load => {
                "a load(...) that could not be resolved (missing, cyclic or too deep)"
            }
        };
        write!(f, "line {}", self.line)?;
        if self.depth > 0 {
            write!(f, " of a file loaded at depth {}", self.depth)?;
        }
        write!(f, ": {what}")
    }
}

impl core::error::Error for CaoError {}

/// The largest count a section may declare (ViSP's bound).
const MAX_COUNT: u64 = 100_000;
/// How deep `load(…)` may nest.
const MAX_DEPTH: u8 = 8;

/// The records of one file: non-blank, non-comment lines with their numbers.
struct Records<'a> {
    lines: core::str::Lines<'a>,
    line: u32,
    depth: u8,
}

impl<'a> Records<'a> {
    fn new(text: &'a str, depth: u8) -> Self {
        Records {
            lines: text.lines(),
            line: 0,
            depth,
        }
    }

    fn error(&self, kind: CaoErrorKind) -> CaoError {
        CaoError {
            kind,
            line: self.line,
            depth: self.depth,
        }
    }

    /// The next record, trimmed; `None` at the end.
    fn next(&mut self) -> Option<&'a str> {
        for l in self.lines.by_ref() {
            self.line += 1;
            let t = l.trim();
            if !t.is_empty() && !t.starts_with('#') {
                return Some(t);
            }
        }
        None
    }

    /// The next record, which must exist.
    fn expect(&mut self) -> Result<&'a str, CaoError> {
        self.next().ok_or(self.error(CaoErrorKind::Truncated))
    }

    /// A section's count, the next record.
    fn count(&mut self) -> Result<usize, CaoError> {
        let r = self.expect()?;
        self.count_in(r)
    }

    /// The count a record states.
    fn count_in(&self, record: &str) -> Result<usize, CaoError> {
        let mut t = record.split_whitespace();
        let n: u64 = t
            .next()
            .and_then(|v| v.parse().ok())
            .ok_or(self.error(CaoErrorKind::BadRecord))?;
        if n > MAX_COUNT {
            return Err(self.error(CaoErrorKind::Capacity));
        }
        Ok(n as usize)
    }
}

/// The first `n` whitespace-separated tokens of a record as numbers.
fn numbers<const N: usize>(r: &Records<'_>, record: &str) -> Result<[f64; N], CaoError> {
    let mut t = record.split_whitespace();
    let mut out = [0.0; N];
    for v in out.iter_mut() {
        *v = t
            .next()
            .and_then(|s| s.parse::<f64>().ok())
            .ok_or(r.error(CaoErrorKind::BadRecord))?;
    }
    Ok(out)
}

/// An index token: a non-negative integer below `bound`, shifted by `base`.
fn index(r: &Records<'_>, token: Option<&str>, bound: usize, base: usize) -> Result<u32, CaoError> {
    let i: u64 = token
        .and_then(|s| s.parse().ok())
        .ok_or(r.error(CaoErrorKind::BadRecord))?;
    if i as usize >= bound || i > u64::from(u32::MAX) {
        return Err(r.error(CaoErrorKind::Index));
    }
    u32::try_from(i as usize + base).map_err(|_| r.error(CaoErrorKind::Capacity))
}

/// The path of a `load("…")` record, if the record is one.
fn load_path(record: &str) -> Option<&str> {
    let rest = record
        .strip_prefix("load")?
        .trim_start()
        .strip_prefix('(')?;
    let rest = rest.trim_start().strip_prefix('"')?;
    let end = rest.find('"')?;
    Some(&rest[..end])
}

impl<const P: usize, const L: usize, const F: usize, const I: usize> CaoModel<P, L, F, I> {
    /// An empty model.
    pub const fn new() -> Self {
        CaoModel {
            points: Vec::new(),
            lines: Vec::new(),
            faces: Vec::new(),
            face_indices: Vec::new(),
            cylinders: Vec::new(),
            circles: Vec::new(),
        }
    }

    /// Parses a model that loads no other file.
    ///
    /// # Errors
    /// [`CaoError`] naming the line; a `load(…)` is [`CaoErrorKind::Load`].
    pub fn parse(text: &str) -> Result<Self, CaoError> {
        Self::parse_with(text, &mut |_: &str| None)
    }

    /// Parses a model whose `load("path")` lines `resolve` turns into the loaded file's
    /// text (`None`: not found). The same path loaded twice on one include chain is
    /// cyclic and an error.
    ///
    /// # Errors
    /// [`CaoError`] naming the line and the include depth.
    pub fn parse_with<'t>(
        text: &'t str,
        resolve: &mut dyn FnMut(&str) -> Option<&'t str>,
    ) -> Result<Self, CaoError> {
        let mut model = Self::new();
        let mut chain: Vec<&str, { MAX_DEPTH as usize }> = Vec::new();
        model.read(text, 0, resolve, &mut chain)?;
        Ok(model)
    }

    fn read<'t>(
        &mut self,
        text: &'t str,
        depth: u8,
        resolve: &mut dyn FnMut(&str) -> Option<&'t str>,
        chain: &mut Vec<&'t str, { MAX_DEPTH as usize }>,
    ) -> Result<(), CaoError> {
        let mut r = Records::new(text, depth);
        let header = r.expect().map_err(|_| r.error(CaoErrorKind::Header))?;
        let version = header
            .strip_prefix('V')
            .and_then(|v| v.split_whitespace().next())
            .and_then(|v| v.parse::<u32>().ok())
            .ok_or(r.error(CaoErrorKind::Header))?;
        // Included files, then this file's point count.
        let mut record = r.expect()?;
        while let Some(path) = load_path(record) {
            let err = r.error(CaoErrorKind::Load);
            if depth + 1 >= MAX_DEPTH || chain.contains(&path) {
                return Err(err);
            }
            let loaded = resolve(path).ok_or(err)?;
            chain.push(path).map_err(|_| err)?;
            self.read(loaded, depth + 1, resolve, chain)?;
            chain.pop();
            record = r.expect()?;
        }
        let point_base = self.points.len();
        let line_base = self.lines.len();
        for _ in 0..r.count_in(record)? {
            let rec = r.expect()?;
            let p = numbers::<3>(&r, rec)?;
            if version >= 2 {
                numbers::<5>(&r, rec)?;
            }
            if !p.iter().all(|v| v.is_finite()) {
                return Err(r.error(CaoErrorKind::NotFinite));
            }
            self.points
                .push(p)
                .map_err(|_| r.error(CaoErrorKind::Capacity))?;
        }
        let n_points = self.points.len() - point_base;
        self.read_lines(&mut r, n_points, point_base)?;
        let n_lines = self.lines.len() - line_base;
        self.read_faces(&mut r, FaceKind::Lines, n_lines, line_base)?;
        self.read_faces(&mut r, FaceKind::Points, n_points, point_base)?;
        self.read_round(&mut r, n_points, point_base)
    }

    fn read_lines(
        &mut self,
        r: &mut Records<'_>,
        n_points: usize,
        base: usize,
    ) -> Result<(), CaoError> {
        for _ in 0..r.count()? {
            let rec = r.expect()?;
            let mut t = rec.split_whitespace();
            let a = index(r, t.next(), n_points, base)?;
            let b = index(r, t.next(), n_points, base)?;
            self.lines
                .push([a, b])
                .map_err(|_| r.error(CaoErrorKind::Capacity))?;
        }
        Ok(())
    }

    fn read_faces(
        &mut self,
        r: &mut Records<'_>,
        kind: FaceKind,
        bound: usize,
        base: usize,
    ) -> Result<(), CaoError> {
        for _ in 0..r.count()? {
            let rec = r.expect()?;
            let mut t = rec.split_whitespace();
            let n: u64 = t
                .next()
                .and_then(|s| s.parse().ok())
                .ok_or(r.error(CaoErrorKind::BadRecord))?;
            let min = if kind == FaceKind::Points { 2 } else { 1 };
            if n < min {
                return Err(r.error(CaoErrorKind::Degenerate));
            }
            if n > MAX_COUNT {
                return Err(r.error(CaoErrorKind::Capacity));
            }
            let first = u32::try_from(self.face_indices.len())
                .map_err(|_| r.error(CaoErrorKind::Capacity))?;
            for _ in 0..n {
                let i = index(r, t.next(), bound, base)?;
                self.face_indices
                    .push(i)
                    .map_err(|_| r.error(CaoErrorKind::Capacity))?;
            }
            let face = Face {
                first,
                len: n as u32,
                kind,
            };
            self.faces
                .push(face)
                .map_err(|_| r.error(CaoErrorKind::Capacity))?;
        }
        Ok(())
    }

    /// The optional cylinder and circle sections (older files end before them).
    fn read_round(
        &mut self,
        r: &mut Records<'_>,
        n_points: usize,
        base: usize,
    ) -> Result<(), CaoError> {
        let radius = |r: &Records<'_>, token: Option<&str>| -> Result<f64, CaoError> {
            let v: f64 = token
                .and_then(|s| s.parse().ok())
                .ok_or(r.error(CaoErrorKind::BadRecord))?;
            if v.is_finite() && v > 0.0 {
                Ok(v)
            } else {
                Err(r.error(CaoErrorKind::NotFinite))
            }
        };
        for section in 0..2 {
            let Some(rec) = r.next() else {
                return Ok(());
            };
            for _ in 0..r.count_in(rec)? {
                let rec = r.expect()?;
                let mut t = rec.split_whitespace();
                let full = r.error(CaoErrorKind::Capacity);
                if section == 0 {
                    let a = index(r, t.next(), n_points, base)?;
                    let b = index(r, t.next(), n_points, base)?;
                    let c = Cylinder {
                        axis: [a, b],
                        radius: radius(r, t.next())?,
                    };
                    self.cylinders.push(c).map_err(|_| full)?;
                } else {
                    let radius = radius(r, t.next())?;
                    let c = index(r, t.next(), n_points, base)?;
                    let p = index(r, t.next(), n_points, base)?;
                    let q = index(r, t.next(), n_points, base)?;
                    let c = Circle {
                        radius,
                        points: [c, p, q],
                    };
                    self.circles.push(c).map_err(|_| full)?;
                }
            }
        }
        Ok(())
    }

    /// A face's entries (point or line indices, by its kind).
    pub fn entries(&self, face: &Face) -> &[u32] {
        let a = face.first as usize;
        self.face_indices
            .get(a..a + face.len as usize)
            .unwrap_or(&[])
    }
}

impl<const P: usize, const L: usize, const F: usize, const I: usize> Default
    for CaoModel<P, L, F, I>
{
    fn default() -> Self {
        Self::new()
    }
}
