//! The `.cao` parser: ViSP's own cube, every section and comment form, includes, and
//! errors that name the line; random text never panics.

use proptest::prelude::*;
use relais_edges::{CaoErrorKind, CaoModel, FaceKind, Wireframe};

const VISP_CUBE: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../../../shared/real/visp-cube/model.cao"
);

#[test]
fn visp_s_cube_model_parses_into_twelve_edges_of_six_faces() {
    let Ok(text) = std::fs::read_to_string(VISP_CUBE) else {
        eprintln!("skipped: {VISP_CUBE} is not there (../shared beside the checkout)");
        return;
    };
    let model: CaoModel = CaoModel::parse(&text).unwrap();
    assert_eq!(model.points.len(), 8);
    assert_eq!(model.faces.len(), 6);
    assert!(model
        .faces
        .iter()
        .all(|f| f.kind == FaceKind::Points && f.len == 4));
    let wire: Wireframe = Wireframe::from_cao(&model).unwrap();
    assert_eq!(wire.segments.len(), 12);
    assert!(wire
        .segments
        .iter()
        .all(|s| s.faces[0].is_some() && s.faces[1].is_some()));
    // Outward normals: each face's normal points away from the cube's centre.
    let centre = [-0.042, 0.042, 0.042];
    for p in wire.faces.iter().flatten() {
        let d: f64 = (0..3)
            .map(|k| p.normal[k] * (p.centroid[k] - centre[k]))
            .sum();
        assert!(d > 0.0, "{p:?}");
    }
    // Seen from far along +z, +x and −y (outside the cube): three faces, nine edges.
    let eye = [1.0, -1.0, 1.0];
    let seen = wire
        .segments
        .iter()
        .filter(|s| wire.visible(s, &eye))
        .count();
    assert_eq!(seen, 9);
}

#[test]
fn every_section_comments_parameters_and_v2_points() {
    let text = "\
# a comment before the header
V2
# points (V2: two more integers each)
5
0 0 0 10 20   # trailing comment
1 0 0 11 21
1 1 0 12 22 // another style
0 1 0 13 23
0.5 0.5 1 0 0
# lines
2
0 4 name=\"spire\" useLod=false
2 4
# faces from lines
1
2 0 1 name=roof
# faces from points
2
4 0 1 2 3 minPolygonAreaThreshold=10
2 1 4
# cylinders
1
0 4 0.05
# circles
1
0.2 4 0 1
";
    let m: CaoModel = CaoModel::parse(text).unwrap();
    assert_eq!(m.points.len(), 5);
    assert_eq!(m.lines.as_slice(), &[[0, 4], [2, 4]]);
    assert_eq!(m.faces.len(), 3);
    assert_eq!(m.faces[0].kind, FaceKind::Lines);
    assert_eq!(m.entries(&m.faces[1]), &[0, 1, 2, 3]);
    assert_eq!(m.cylinders[0].radius, 0.05);
    assert_eq!(m.circles[0].points, [4, 0, 1]);
    let w: Wireframe = Wireframe::from_cao(&m).unwrap();
    // The square's 4 edges, the roof's 2 lines, the 2-point face 1–4: 7 segments.
    assert_eq!(w.segments.len(), 7);
    assert!(
        w.faces[2].is_none(),
        "a two-point face is a segment, no plane"
    );
}

#[test]
fn older_files_may_end_before_the_cylinders() {
    let m: CaoModel = CaoModel::parse("V1\n3\n0 0 0\n1 0 0\n0 1 0\n0\n0\n1\n3 0 1 2\n").unwrap();
    assert_eq!(m.faces.len(), 1);
    assert!(m.cylinders.is_empty() && m.circles.is_empty());
}

#[test]
fn loaded_files_are_merged_with_their_indices_shifted() {
    let part = "V1\n3\n0 0 5\n1 0 5\n0 1 5\n0\n0\n1\n3 0 1 2\n0\n0\n";
    let top = "V1\nload(\"part.cao\")\n3\n0 0 0\n1 0 0\n0 1 0\n1\n0 2\n0\n1\n3 0 1 2\n0\n0\n";
    let m: CaoModel =
        CaoModel::parse_with(top, &mut |p| (p == "part.cao").then_some(part)).unwrap();
    assert_eq!(m.points.len(), 6);
    assert_eq!(m.entries(&m.faces[0]), &[0, 1, 2]);
    assert_eq!(m.entries(&m.faces[1]), &[3, 4, 5]);
    assert_eq!(m.lines.as_slice(), &[[3, 5]]);
    // Without a resolver, or loading itself: an error on the load line.
    let e = CaoModel::<512, 512, 256, 2048>::parse(top).unwrap_err();
    assert_eq!((e.kind, e.line, e.depth), (CaoErrorKind::Load, 2, 0));
    let cyclic = "V1\nload(\"self.cao\")\n0\n0\n0\n0\n";
    let e = CaoModel::<512, 512, 256, 2048>::parse_with(cyclic, &mut |_| Some(cyclic)).unwrap_err();
    assert_eq!(e.kind, CaoErrorKind::Load);
}

#[test]
fn errors_name_the_line() {
    let cases: [(&str, CaoErrorKind, u32); 8] = [
        ("", CaoErrorKind::Header, 0),
        ("X1\n", CaoErrorKind::Header, 1),
        ("V1\n2\n0 0 0\n", CaoErrorKind::Truncated, 3),
        ("V1\n1\n0 zero 0\n", CaoErrorKind::BadRecord, 3),
        ("V1\n1\n0 inf 0\n0\n0\n0\n", CaoErrorKind::NotFinite, 3),
        ("V1\n2\n0 0 0\n1 1 1\n1\n0 2\n", CaoErrorKind::Index, 6),
        ("V1\n1\n0 0 0\n0\n0\n1\n1 0\n", CaoErrorKind::Degenerate, 7),
        ("V1\n200000\n", CaoErrorKind::Capacity, 2),
    ];
    for (text, kind, line) in cases {
        let e = CaoModel::<512, 512, 256, 2048>::parse(text).unwrap_err();
        assert_eq!((e.kind, e.line), (kind, line), "{text:?}: {e}");
        assert!(e.to_string().starts_with(&format!("line {line}")));
    }
    // Over the model's capacity.
    let e = CaoModel::<2, 4, 4, 8>::parse("V1\n3\n0 0 0\n1 0 0\n0 1 0\n").unwrap_err();
    assert_eq!((e.kind, e.line), (CaoErrorKind::Capacity, 5));
}

#[test]
fn a_face_without_area_is_refused_by_the_wireframe() {
    let m: CaoModel = CaoModel::parse("V1\n3\n0 0 0\n1 0 0\n2 0 0\n0\n0\n1\n3 0 1 2\n").unwrap();
    assert!(Wireframe::<1024, 256>::from_cao(&m).is_err());
}

proptest! {
    #[test]
    fn random_text_gives_a_model_or_an_error(lines in proptest::collection::vec("[ V0-9.#a-z\"()=-]{0,24}", 0..40)) {
        let text = lines.join("\n");
        if let Ok(m) = CaoModel::<64, 64, 64, 256>::parse(&text) {
            let _ = Wireframe::<256, 64>::from_cao(&m);
        }
    }
}

#[test]
fn a_face_in_front_hides_a_segment_behind_it_and_not_one_beside() {
    // A 2 × 2 m wall in the plane y = 0.5 and a 1 m line behind it at y = 1.
    let text = "V1\n6\n-1 0.5 -1\n1 0.5 -1\n1 0.5 1\n-1 0.5 1\n-0.5 1 0\n0.5 1 0\n1\n4 5\n0\n1\n4 0 1 2 3\n0\n0\n";
    let m: CaoModel = CaoModel::parse(text).unwrap();
    let w: Wireframe = Wireframe::from_cao(&m).unwrap();
    let line = w.segments.iter().find(|s| s.faces == [None, None]).unwrap();
    let x = [0.0, 1.0, 0.0];
    assert!(
        w.hidden(line, &x, &[0.0, -2.0, 0.0], 0.002),
        "straight behind the wall"
    );
    assert!(
        w.hidden(line, &x, &[3.0, -2.0, 0.0], 0.002),
        "the line of sight crosses the wall at x = 0.5"
    );
    assert!(
        !w.hidden(line, &x, &[10.0, -2.0, 0.0], 0.002),
        "it passes beside the wall (x = 1.67)"
    );
    assert!(
        !w.hidden(line, &x, &[0.0, 3.0, 0.0], 0.002),
        "seen from behind the line"
    );
    // The wall's own edges are not hidden by the wall.
    let edge = w.segments.iter().find(|s| s.faces[0].is_some()).unwrap();
    assert!(!w.hidden(edge, &edge.a, &[0.0, -2.0, 0.0], 0.002));
}

#[test]
fn model_json_segments_and_faces_make_a_wireframe() {
    // A unit square face (counter-clockwise from +z), one of its edges also given as a
    // segment, and a mast standing on a corner.
    let square: [[f64; 3]; 4] = [
        [0.0, 0.0, 0.0],
        [1.0, 0.0, 0.0],
        [1.0, 1.0, 0.0],
        [0.0, 1.0, 0.0],
    ];
    let segments = [
        [[1.0, 0.0, 0.0], [0.0, 0.0, 1e-9]],
        [[0.0, 0.0, 0.0], [0.0, 0.0, 2.0]],
    ];
    let w: Wireframe = Wireframe::from_segments(&segments, [&square[..]], 1e-6).unwrap();
    assert_eq!(w.segments.len(), 5, "the given edge merges with the face's");
    let mast = w.segments.iter().find(|s| s.faces == [None, None]).unwrap();
    assert_eq!(mast.b, [0.0, 0.0, 2.0]);
    let edge = &w.segments[0];
    assert!(w.visible(edge, &[0.5, 0.5, 3.0]) && !w.visible(edge, &[0.5, 0.5, -3.0]));
    let flat: [[f64; 3]; 3] = [[0.0; 3], [1.0, 0.0, 0.0], [2.0, 0.0, 0.0]];
    assert!(Wireframe::<16, 4, 16>::from_segments(&[], [&flat[..]], 1e-6).is_err());
}
