//! The model's segments and the faces they bound, and which of them a camera sees.
//!
//! Frames: the model's (W in relais), metres. A face's outward normal is the right-hand
//! rule over its vertices in file order (Newell's method, which also serves non-convex
//! and slightly non-planar polygons); the face is seen from the camera centre C when
//! n · (C − p) > 0 for a point p of it. A segment is seen when one of the faces it bounds
//! is, or when it bounds none (a line of the model alone).

use crate::cao::{CaoModel, FaceKind};
use heapless::Vec;

/// A segment of the wireframe.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Segment {
    /// End points, model frame, m.
    pub a: [f64; 3],
    /// See `a`.
    pub b: [f64; 3],
    /// The model points at its ends (indices into the `.cao` points).
    pub ends: [u32; 2],
    /// The faces it bounds (indices into [`Wireframe::faces`]), at most two.
    pub faces: [Option<u16>; 2],
}

/// A face's plane and polygon.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Plane {
    /// Outward unit normal, model frame.
    pub normal: [f64; 3],
    /// The centroid of its vertices, model frame, m.
    pub centroid: [f64; 3],
    /// Its vertices in order: `Wireframe::vertices[first..first + len]`.
    pub first: u32,
    /// See `first`.
    pub len: u32,
}

/// Why a wireframe could not be built.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum WireframeError {
    /// More segments or faces than the wireframe holds.
    Capacity,
    /// A face has no area (its vertices are collinear or coincide): no normal.
    DegenerateFace(u16),
    /// A face's entry names a point or line the model does not have.
    Index,
}

impl core::fmt::Display for WireframeError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            WireframeError::Capacity => {
                write!(f, "more segments or faces than the wireframe holds")
            }
            WireframeError::DegenerateFace(i) => write!(f, "face {i} has no area"),
            WireframeError::Index => write!(f, "a face names a point or line the model lacks"),
        }
    }
}

impl core::error::Error for WireframeError {}

/// The segments of a model (`S` at most), the planes of its faces (`F` at most) and
/// their polygons' vertices (`V` at most).
#[derive(Debug, Clone, PartialEq)]
pub struct Wireframe<const S: usize = 1024, const F: usize = 256, const V: usize = 2048> {
    /// Segments, each once (shared edges of two faces merged).
    pub segments: Vec<Segment, S>,
    /// Face planes, in the model's face order; `None` for a two-point face (a segment).
    pub faces: Vec<Option<Plane>, F>,
    /// The faces' polygon vertices, model frame, m.
    pub vertices: Vec<[f64; 3], V>,
}

fn sub(a: &[f64; 3], b: &[f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

fn dot(a: &[f64; 3], b: &[f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// Newell's normal and the centroid of a vertex loop; `None` without area.
fn plane(vertices: impl Iterator<Item = [f64; 3]> + Clone) -> Option<Plane> {
    let mut n = [0.0; 3];
    let mut c = [0.0; 3];
    let mut count = 0.0;
    let mut prev = vertices.clone().last()?;
    for v in vertices {
        n[0] += (prev[1] - v[1]) * (prev[2] + v[2]);
        n[1] += (prev[2] - v[2]) * (prev[0] + v[0]);
        n[2] += (prev[0] - v[0]) * (prev[1] + v[1]);
        for k in 0..3 {
            c[k] += v[k];
        }
        count += 1.0;
        prev = v;
    }
    let len = libm::sqrt(dot(&n, &n));
    if !(len > 1e-12) {
        return None;
    }
    Some(Plane {
        normal: n.map(|v| v / len),
        centroid: c.map(|v| v / count),
        first: 0,
        len: 0,
    })
}

impl<const S: usize, const F: usize, const V: usize> Wireframe<S, F, V> {
    /// The wireframe of a `.cao` model: every face's edges (faces from points: consecutive
    /// vertices and the closing pair; faces from lines: their lines), then the model's
    /// lines that bound no face.
    ///
    /// # Errors
    /// [`WireframeError`].
    pub fn from_cao<const P: usize, const L: usize, const G: usize, const I: usize>(
        model: &CaoModel<P, L, G, I>,
    ) -> Result<Self, WireframeError> {
        let mut w = Wireframe {
            segments: Vec::new(),
            faces: Vec::new(),
            vertices: Vec::new(),
        };
        let point = |i: u32| {
            model
                .points
                .get(i as usize)
                .copied()
                .ok_or(WireframeError::Index)
        };
        let line = |i: u32| {
            model
                .lines
                .get(i as usize)
                .copied()
                .ok_or(WireframeError::Index)
        };
        for (k, face) in model.faces.iter().enumerate() {
            let id = u16::try_from(k).map_err(|_| WireframeError::Capacity)?;
            let entries = model.entries(face);
            // The face's edges as point-index pairs.
            let mut edges: Vec<[u32; 2], 64> = Vec::new();
            match face.kind {
                FaceKind::Points => {
                    let n = entries.len();
                    if n < 2 {
                        return Err(WireframeError::Index);
                    }
                    let closing = if n > 2 { n } else { n - 1 };
                    for i in 0..closing {
                        let e = [entries[i], entries[(i + 1) % n]];
                        edges.push(e).map_err(|_| WireframeError::Capacity)?;
                    }
                }
                FaceKind::Lines => {
                    for &l in entries {
                        edges.push(line(l)?).map_err(|_| WireframeError::Capacity)?;
                    }
                }
            }
            let loop_ = vertex_loop(&edges);
            let vertices: Vec<[f64; 3], 128> =
                loop_.iter().map(|&i| point(i)).collect::<Result<_, _>>()?;
            let polygon = vertices.len() > 2;
            let p = if polygon {
                let mut p =
                    plane(vertices.iter().copied()).ok_or(WireframeError::DegenerateFace(id))?;
                p.first = u32::try_from(w.vertices.len()).map_err(|_| WireframeError::Capacity)?;
                p.len = vertices.len() as u32;
                for v in &vertices {
                    w.vertices.push(*v).map_err(|_| WireframeError::Capacity)?;
                }
                Some(p)
            } else {
                None
            };
            w.faces.push(p).map_err(|_| WireframeError::Capacity)?;
            for e in &edges {
                w.add(*e, point(e[0])?, point(e[1])?, p.map(|_| id))?;
            }
        }
        for l in &model.lines {
            if !w.segments.iter().any(|s| same(&s.ends, l)) {
                w.add(*l, point(l[0])?, point(l[1])?, None)?;
            }
        }
        Ok(w)
    }

    /// The wireframe of explicit segments and polygon faces (relais's `model.json`: W, m).
    /// A segment bounds a face when its two ends are consecutive vertices of the face's
    /// polygon (within `tolerance` m); the faces' edges that no segment gives are added.
    /// Points are numbered in order of appearance, merged within `tolerance`.
    ///
    /// # Errors
    /// [`WireframeError`].
    pub fn from_segments<'a>(
        segments: &[[[f64; 3]; 2]],
        faces: impl IntoIterator<Item = &'a [[f64; 3]]>,
        tolerance: f64,
    ) -> Result<Self, WireframeError> {
        let mut w = Wireframe {
            segments: Vec::new(),
            faces: Vec::new(),
            vertices: Vec::new(),
        };
        // Point numbering: the distinct points seen so far (their index is their number).
        let mut points: Vec<[f64; 3], S> = Vec::new();
        let number = |p: &[f64; 3], points: &mut Vec<[f64; 3], S>| -> Result<u32, WireframeError> {
            let near = |q: &[f64; 3]| (0..3).all(|k| (q[k] - p[k]).abs() <= tolerance);
            if let Some(i) = points.iter().position(near) {
                return Ok(i as u32);
            }
            points.push(*p).map_err(|_| WireframeError::Capacity)?;
            Ok((points.len() - 1) as u32)
        };
        for (k, poly) in faces.into_iter().enumerate() {
            let id = u16::try_from(k).map_err(|_| WireframeError::Capacity)?;
            let mut p = plane(poly.iter().copied()).ok_or(WireframeError::DegenerateFace(id))?;
            p.first = u32::try_from(w.vertices.len()).map_err(|_| WireframeError::Capacity)?;
            p.len = poly.len() as u32;
            for v in poly {
                w.vertices.push(*v).map_err(|_| WireframeError::Capacity)?;
            }
            w.faces
                .push(Some(p))
                .map_err(|_| WireframeError::Capacity)?;
            for i in 0..poly.len() {
                let (a, b) = (poly[i], poly[(i + 1) % poly.len()]);
                let ends = [number(&a, &mut points)?, number(&b, &mut points)?];
                w.add(ends, a, b, Some(id))?;
            }
        }
        for s in segments {
            let ends = [number(&s[0], &mut points)?, number(&s[1], &mut points)?];
            w.add(ends, s[0], s[1], None)?;
        }
        Ok(w)
    }

    /// Adds the edge `ends` of `face` (merged with the same edge of another face).
    fn add(
        &mut self,
        ends: [u32; 2],
        a: [f64; 3],
        b: [f64; 3],
        face: Option<u16>,
    ) -> Result<(), WireframeError> {
        if ends[0] == ends[1] {
            return Ok(());
        }
        if let Some(s) = self.segments.iter_mut().find(|s| same(&s.ends, &ends)) {
            if let (Some(f), None) = (face, s.faces[1]) {
                if s.faces[0] != Some(f) {
                    s.faces[1] = Some(f);
                }
            }
            return Ok(());
        }
        let seg = Segment {
            a,
            b,
            ends,
            faces: [face, None],
        };
        self.segments
            .push(seg)
            .map_err(|_| WireframeError::Capacity)
    }

    /// Whether a camera whose centre is `centre` (model frame, m) sees the face `k`
    /// from its front; a face without a plane (two points) always.
    pub fn face_visible(&self, k: u16, centre: &[f64; 3]) -> bool {
        match self.faces.get(usize::from(k)) {
            Some(Some(p)) => dot(&p.normal, &sub(centre, &p.centroid)) > 0.0,
            _ => true,
        }
    }

    /// Whether a camera whose centre is `centre` (model frame, m) sees `segment`: one of
    /// its faces is front-facing, or it bounds none.
    pub fn visible(&self, segment: &Segment, centre: &[f64; 3]) -> bool {
        match segment.faces {
            [None, None] => true,
            faces => faces
                .iter()
                .flatten()
                .any(|&f| self.face_visible(f, centre)),
        }
    }
}

/// The vertices of a face in order from its edges: each edge continues the loop from
/// the last vertex, whichever way the file wrote it (faces from lines need not orient
/// their lines); a vertex that closes the loop is not repeated.
fn vertex_loop(edges: &[[u32; 2]]) -> Vec<u32, 128> {
    let mut v: Vec<u32, 128> = Vec::new();
    for e in edges {
        let next = match v.last() {
            None => {
                let _ = v.push(e[0]);
                e[1]
            }
            Some(&last) if last == e[0] => e[1],
            Some(&last) if last == e[1] => e[0],
            Some(_) => {
                let _ = v.push(e[0]);
                e[1]
            }
        };
        if v.first() != Some(&next) && !v.contains(&next) {
            let _ = v.push(next);
        }
    }
    v
}

impl<const S: usize, const F: usize, const V: usize> Wireframe<S, F, V> {
    /// Whether a face other than `segment`'s own hides the model point `x` from the
    /// camera centre `eye` (both model frame, m): the segment from `eye` to `x` crosses
    /// the face's polygon before it reaches `x` (by more than `margin` m). Either side of
    /// a face hides: a closed model's back faces are behind its front ones anyway.
    pub fn hidden(&self, segment: &Segment, x: &[f64; 3], eye: &[f64; 3], margin: f64) -> bool {
        let ray = sub(x, eye);
        let length = libm::sqrt(dot(&ray, &ray));
        if !(length > margin) {
            return false;
        }
        self.faces.iter().enumerate().any(|(k, face)| {
            let Some(p) = face else {
                return false;
            };
            if segment.faces.contains(&u16::try_from(k).ok()) {
                return false;
            }
            let den = dot(&p.normal, &ray);
            if den.abs() < 1e-12 {
                return false;
            }
            let t = dot(&p.normal, &sub(&p.centroid, eye)) / den;
            if !(t > 0.0 && t * length < length - margin) {
                return false;
            }
            let q = [
                eye[0] + t * ray[0],
                eye[1] + t * ray[1],
                eye[2] + t * ray[2],
            ];
            let a = p.first as usize;
            self.vertices
                .get(a..a + p.len as usize)
                .is_some_and(|poly| inside_polygon(poly, &q, &p.normal))
        })
    }
}

/// Whether `q`, on the plane of the polygon `poly` (normal `n`), is inside it: the
/// crossing test in the coordinate plane the normal is most along.
fn inside_polygon(poly: &[[f64; 3]], q: &[f64; 3], n: &[f64; 3]) -> bool {
    let drop = if n[0].abs() >= n[1].abs() && n[0].abs() >= n[2].abs() {
        0
    } else if n[1].abs() >= n[2].abs() {
        1
    } else {
        2
    };
    let (i, j) = match drop {
        0 => (1, 2),
        1 => (0, 2),
        _ => (0, 1),
    };
    let mut inside = false;
    let mut prev = match poly.last() {
        Some(p) => p,
        None => return false,
    };
    for v in poly {
        if (v[j] > q[j]) != (prev[j] > q[j]) {
            let x = v[i] + (q[j] - v[j]) * (prev[i] - v[i]) / (prev[j] - v[j]);
            if q[i] < x {
                inside = !inside;
            }
        }
        prev = v;
    }
    inside
}

fn same(a: &[u32; 2], b: &[u32; 2]) -> bool {
    a == b || (a[0] == b[1] && a[1] == b[0])
}
