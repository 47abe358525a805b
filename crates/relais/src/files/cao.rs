//! ViSP's CAO wireframe format (version 1), as `vpMbTracker::loadCAOModel` reads it: a
//! `V1` header, `load("part.cao")` lines (paths relative to the including file), then
//! counted sections of 3D points (`x y z`), lines (`i j`), faces from lines (`n l1 … ln`),
//! faces from points (`n p1 … pn`), cylinders and circles. `#` starts a comment; whatever
//! follows a record on its line (ViSP's `name=…`, `useLod=…` parameters) is ignored.
//! Cylinders and circles are refused: relais draws and tracks straight edges only.

use super::FileError;
use std::path::{Path, PathBuf};

/// The segments and faces of a CAO model (W, metres).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Wireframe {
    /// Every 3D point of the model and its parts.
    pub points: Vec<[f64; 3]>,
    /// Edges: the lines and the faces' sides, each once.
    pub segments: Vec<[[f64; 3]; 2]>,
    /// Faces as polygons.
    pub faces: Vec<Vec<[f64; 3]>>,
}

/// Largest CAO file read, bytes (a `load()` of a device or a huge file is refused).
const MAX_FILE_BYTES: u64 = 64 << 20;
/// Deepest chain of `load()` includes.
const MAX_DEPTH: usize = 16;
/// Largest count a section may announce (a corrupt count must not allocate gigabytes).
const MAX_COUNT: usize = 1 << 20;

/// Reads a CAO file and the parts it loads.
///
/// # Errors
/// [`FileError`] naming the file and line.
pub fn read(path: &Path) -> Result<Wireframe, FileError> {
    let mut out = Wireframe::default();
    read_into(path, 0, &mut Vec::new(), &mut out)?;
    Ok(out)
}

fn fail(path: &Path, line: usize, what: impl Into<String>) -> FileError {
    FileError {
        path: path.to_path_buf(),
        field: if line > 0 {
            format!("line {line}")
        } else {
            String::new()
        },
        what: what.into(),
    }
}

/// The file's records: (line number, tokens before any comment), blank lines dropped.
fn records(text: &str) -> Vec<(usize, Vec<&str>)> {
    text.lines()
        .enumerate()
        .filter_map(|(i, l)| {
            let l = l.split('#').next().unwrap_or("");
            let tokens: Vec<&str> = l.split_whitespace().collect();
            (!tokens.is_empty()).then_some((i + 1, tokens))
        })
        .collect()
}

struct Cursor<'a> {
    path: &'a Path,
    records: Vec<(usize, Vec<&'a str>)>,
    next: usize,
}

impl<'a> Cursor<'a> {
    fn line(&self) -> usize {
        self.records
            .get(self.next)
            .or(self.records.last())
            .map_or(0, |r| r.0)
    }

    fn record(&mut self, what: &str) -> Result<(usize, Vec<&'a str>), FileError> {
        let r = self.records.get(self.next).cloned().ok_or_else(|| {
            fail(
                self.path,
                self.line(),
                format!("the file ends where {what} was expected"),
            )
        })?;
        self.next += 1;
        Ok(r)
    }

    /// A section's count; an absent trailing section counts 0.
    fn count(&mut self, section: &str, optional: bool) -> Result<usize, FileError> {
        if optional && self.next >= self.records.len() {
            return Ok(0);
        }
        let (line, tokens) = self.record(&format!("the number of {section}"))?;
        let n: usize = tokens[0].parse().map_err(|_| {
            fail(
                self.path,
                line,
                format!("`{}` is not a number of {section}", tokens[0]),
            )
        })?;
        if n > MAX_COUNT {
            return Err(fail(
                self.path,
                line,
                format!("{n} {section}: more than {MAX_COUNT}"),
            ));
        }
        Ok(n)
    }
}

fn number<T: std::str::FromStr>(
    path: &Path,
    line: usize,
    tokens: &[&str],
    i: usize,
) -> Result<T, FileError> {
    tokens.get(i).and_then(|t| t.parse().ok()).ok_or_else(|| {
        fail(
            path,
            line,
            format!("value {} missing or not a number", i + 1),
        )
    })
}

fn index(
    path: &Path,
    line: usize,
    tokens: &[&str],
    i: usize,
    len: usize,
    what: &str,
) -> Result<usize, FileError> {
    let k: usize = number(path, line, tokens, i)?;
    if k >= len {
        return Err(fail(
            path,
            line,
            format!("{what} index {k}, the file has {len}"),
        ));
    }
    Ok(k)
}

fn read_into(
    path: &Path,
    depth: usize,
    chain: &mut Vec<PathBuf>,
    out: &mut Wireframe,
) -> Result<(), FileError> {
    if depth > MAX_DEPTH {
        return Err(fail(
            path,
            0,
            format!("load() nested deeper than {MAX_DEPTH}"),
        ));
    }
    let canonical = path.canonicalize().unwrap_or_else(|_| path.to_path_buf());
    if chain.contains(&canonical) {
        return Err(fail(path, 0, "load() includes this file in itself"));
    }
    let meta = std::fs::metadata(path).map_err(|e| fail(path, 0, format!("cannot read: {e}")))?;
    if !meta.is_file() || meta.len() > MAX_FILE_BYTES {
        return Err(fail(
            path,
            0,
            format!("not a regular file of at most {MAX_FILE_BYTES} bytes"),
        ));
    }
    let text =
        std::fs::read_to_string(path).map_err(|e| fail(path, 0, format!("cannot read: {e}")))?;
    chain.push(canonical);
    let parsed = parse_text(&text, path, depth, chain, out);
    chain.pop();
    parsed
}

/// Parses CAO `text` as the file `path` (its `load()` paths are relative to it).
///
/// # Errors
/// [`FileError`] naming the file and line.
pub fn parse(text: &str, path: &Path) -> Result<Wireframe, FileError> {
    let mut out = Wireframe::default();
    let canonical = path.canonicalize().unwrap_or_else(|_| path.to_path_buf());
    parse_text(text, path, 0, &mut vec![canonical], &mut out)?;
    Ok(out)
}

fn parse_text(
    text: &str,
    path: &Path,
    depth: usize,
    chain: &mut Vec<PathBuf>,
    out: &mut Wireframe,
) -> Result<(), FileError> {
    let mut c = Cursor {
        path,
        records: records(text),
        next: 0,
    };
    let (line, header) = c.record("the V1 header")?;
    if header != ["V1"] {
        return Err(fail(
            path,
            line,
            "not a CAO file: the first line must be `V1`",
        ));
    }
    while let Some((line, tokens)) = c.records.get(c.next).cloned() {
        let joined = tokens.join(" ");
        if !joined.starts_with("load(") {
            break;
        }
        c.next += 1;
        let inner = joined
            .strip_prefix("load(")
            .and_then(|s| s.strip_suffix(')'))
            .map(|s| s.trim().trim_matches('"'))
            .filter(|s| !s.is_empty())
            .ok_or_else(|| fail(path, line, "load() takes a quoted path: load(\"part.cao\")"))?;
        let part = path.parent().unwrap_or(Path::new(".")).join(inner);
        read_into(&part, depth + 1, chain, out)?;
    }
    read_sections(&mut c, out)
}

fn read_sections(c: &mut Cursor<'_>, out: &mut Wireframe) -> Result<(), FileError> {
    let path = c.path;
    let n = c.count("points", false)?;
    let mut points = Vec::with_capacity(n);
    for _ in 0..n {
        let (line, t) = c.record("a point")?;
        let p = [
            number(path, line, &t, 0)?,
            number(path, line, &t, 1)?,
            number::<f64>(path, line, &t, 2)?,
        ];
        if !p.iter().all(|v: &f64| v.is_finite()) {
            return Err(fail(path, line, "a point must be finite"));
        }
        points.push(p);
    }
    let n = c.count("lines", false)?;
    let mut lines = Vec::with_capacity(n);
    for _ in 0..n {
        let (line, t) = c.record("a line")?;
        let (i, j) = (
            index(path, line, &t, 0, points.len(), "point")?,
            index(path, line, &t, 1, points.len(), "point")?,
        );
        lines.push((i, j));
    }
    let mut edges: Vec<(usize, usize)> = lines.clone();
    let n = c.count("faces from lines", false)?;
    for _ in 0..n {
        let (line, t) = c.record("a face from lines")?;
        let k: usize = number(path, line, &t, 0)?;
        if k < 3 || k > t.len().saturating_sub(1) {
            return Err(fail(
                path,
                line,
                format!("a face of {k} lines: 3 at least, all listed"),
            ));
        }
        let ls: Vec<(usize, usize)> = (1..=k)
            .map(|i| index(path, line, &t, i, lines.len(), "line").map(|l| lines[l]))
            .collect::<Result<_, _>>()?;
        edges.extend(&ls);
        let polygon = chain_lines(&ls)
            .ok_or_else(|| fail(path, line, "the face's lines do not form one closed loop"))?;
        out.faces.push(polygon.iter().map(|&i| points[i]).collect());
    }
    let n = c.count("faces from points", false)?;
    for _ in 0..n {
        let (line, t) = c.record("a face from points")?;
        let k: usize = number(path, line, &t, 0)?;
        if k < 3 || k > t.len().saturating_sub(1) {
            return Err(fail(
                path,
                line,
                format!("a face of {k} points: 3 at least, all listed"),
            ));
        }
        let ps: Vec<usize> = (1..=k)
            .map(|i| index(path, line, &t, i, points.len(), "point"))
            .collect::<Result<_, _>>()?;
        for w in 0..k {
            edges.push((ps[w], ps[(w + 1) % k]));
        }
        out.faces.push(ps.iter().map(|&i| points[i]).collect());
    }
    for section in ["cylinders", "circles"] {
        let line = c.line();
        if c.count(section, true)? > 0 {
            return Err(fail(
                path,
                line,
                format!("{section} are not supported: relais draws and tracks straight edges only"),
            ));
        }
    }
    let mut seen = std::collections::BTreeSet::new();
    for (i, j) in edges {
        if i != j && seen.insert((i.min(j), i.max(j))) {
            out.segments.push([points[i], points[j]]);
        }
    }
    out.points.extend(points);
    Ok(())
}

/// The vertex loop of a face given as lines, `None` unless they chain into one closed loop.
fn chain_lines(lines: &[(usize, usize)]) -> Option<Vec<usize>> {
    let mut loop_ = vec![lines[0].0, lines[0].1];
    let mut used = vec![false; lines.len()];
    used[0] = true;
    while loop_.len() <= lines.len() {
        let last = *loop_.last()?;
        let k =
            (0..lines.len()).find(|&k| !used[k] && (lines[k].0 == last || lines[k].1 == last))?;
        used[k] = true;
        let next = if lines[k].0 == last {
            lines[k].1
        } else {
            lines[k].0
        };
        loop_.push(next);
    }
    (loop_.first() == loop_.last() && used.iter().all(|u| *u)).then(|| {
        loop_.pop();
        loop_
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
        let p = dir.join(name);
        std::fs::write(&p, text).unwrap();
        p
    }

    fn scratch(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("relais-cao-{name}-{}", std::process::id()));
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    const CUBE: &str = "V1\n# 3D points\n8 # eight corners\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n0 0 1\n1 0 1\n1 1 1\n0 1 1\n\
# 3D lines\n0\n# faces from lines\n0\n# faces from points\n6\n4 0 1 2 3\n4 4 5 6 7 name=top useLod=true\n\
4 0 1 5 4\n4 1 2 6 5\n4 2 3 7 6\n4 3 0 4 7\n0 # cylinders\n0 # circles\n";

    #[test]
    fn a_cube_has_six_faces_and_twelve_edges() {
        let d = scratch("cube");
        let w = read(&write(&d, "cube.cao", CUBE)).unwrap();
        assert_eq!(w.points.len(), 8);
        assert_eq!(w.faces.len(), 6);
        assert_eq!(w.segments.len(), 12);
    }

    #[test]
    fn the_shared_visp_cube_reads_when_present() {
        let p =
            Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared/real/visp-cube/model.cao");
        if !p.exists() {
            eprintln!("SKIPPED: {} is absent", p.display());
            return;
        }
        let w = read(&p).unwrap();
        assert_eq!(
            (w.points.len(), w.faces.len(), w.segments.len()),
            (8, 6, 12)
        );
    }

    #[test]
    fn faces_from_lines_and_loaded_parts() {
        let d = scratch("parts");
        write(
            &d,
            "part.cao",
            "V1\n3\n0 0 0\n1 0 0\n0 1 0\n3\n0 1\n1 2\n2 0\n1\n3 0 1 2\n0\n",
        );
        let top = write(
            &d,
            "top.cao",
            "V1\nload(\"part.cao\")\n2\n5 5 5\n6 5 5\n1\n0 1\n0\n0\n",
        );
        let w = read(&top).unwrap();
        assert_eq!(w.points.len(), 5);
        assert_eq!(w.faces.len(), 1);
        assert_eq!(w.faces[0].len(), 3);
        assert_eq!(w.segments.len(), 4);
    }

    #[test]
    fn faults_name_the_file_and_line() {
        let d = scratch("faults");
        let e = |name: &str, text: &str| read(&write(&d, name, text)).unwrap_err();
        let x = e("a.cao", "V2\n");
        assert_eq!(x.field, "line 1");
        let x = e("b.cao", "V1\n2\n0 0 0\n1 x 0\n0\n0\n0\n");
        assert_eq!(x.field, "line 4");
        let x = e("c.cao", "V1\n2\n0 0 0\n1 0 0\n1\n0 7\n0\n0\n");
        assert!(x.what.contains("point index 7"), "{x}");
        let x = e("d.cao", "V1\n2\n0 0 0\n1 0 0\n0\n0\n0\n1\n0 1 0.05\n");
        assert!(x.what.contains("cylinders are not supported"), "{x}");
        let x = e("e.cao", "V1\n99999999999\n");
        assert!(x.what.contains("more than"), "{x}");
        let x = e("f.cao", "V1\n3\n0 0 0\n");
        assert!(x.what.contains("ends"), "{x}");
        let x = e("g.cao", "V1\nload(\"g.cao\")\n0\n0\n0\n0\n");
        assert!(x.what.contains("itself"), "{x}");
        let x = e("j.cao", "V1\nload(\"/dev/zero\")\n0\n0\n0\n0\n");
        assert!(x.what.contains("regular file"), "{x}");
        // The same part loaded twice is not a cycle.
        write(&d, "leaf.cao", "V1\n1\n0 0 0\n0\n0\n0\n");
        let twice = write(
            &d,
            "twice.cao",
            "V1\nload(\"leaf.cao\")\nload(\"leaf.cao\")\n0\n0\n0\n0\n",
        );
        assert_eq!(read(&twice).unwrap().points.len(), 2);
        let x = e("h.cao", "V1\nload(\"missing.cao\")\n0\n0\n0\n0\n");
        assert!(
            x.path.ends_with("missing.cao") && x.what.contains("cannot read"),
            "{x}"
        );
    }
}
