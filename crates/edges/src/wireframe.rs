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

/// A face's plane.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Plane {
    /// Outward unit normal, model frame.
    pub normal: [f64; 3],
    /// The centroid of its vertices, model frame, m.
    pub centroid: [f64; 3],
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

/// The segments of a model (`S` at most) and the planes of its faces (`F` at most).
#[derive(Debug, Clone, PartialEq)]
pub struct Wireframe<const S: usize = 1024, const F: usize = 256> {
    /// Segments, each once (shared edges of two faces merged).
    pub segments: Vec<Segment, S>,
    /// Face planes, in the model's face order; `None` for a two-point face (a segment).
    pub faces: Vec<Option<Plane>, F>,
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
    })
}

impl<const S: usize, const F: usize> Wireframe<S, F> {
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
                Some(plane(vertices.iter().copied()).ok_or(WireframeError::DegenerateFace(id))?)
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

fn same(a: &[u32; 2], b: &[u32; 2]) -> bool {
    a == b || (a[0] == b[1] && a[1] == b[0])
}
