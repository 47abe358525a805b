//! `GridToLocal` is rigid: distances, covariance trace and determinant are preserved.

use proptest::prelude::*;
use relais_geodesy::GridToLocal;

proptest! {
    #[test]
    fn rigid_map_preserves_distances_and_covariances(
        angle in -360.0f64..360.0, t in (-1e3f64..1e3, -1e3f64..1e3),
        a in (-500.0f64..500.0, -500.0f64..500.0), b in (-500.0f64..500.0, -500.0f64..500.0),
        sx in 0.1f64..5.0, sy in 0.1f64..5.0, rho in -0.9f64..0.9,
    ) {
        let g = GridToLocal { origin: [658_000.0, 6_860_000.0], angle_deg: angle, t: [t.0, t.1] };
        let pa = g.apply(658_000.0 + a.0, 6_860_000.0 + a.1);
        let pb = g.apply(658_000.0 + b.0, 6_860_000.0 + b.1);
        let d_grid = (a.0 - b.0).hypot(a.1 - b.1);
        let d_local = (pa[0] - pb[0]).hypot(pa[1] - pb[1]);
        prop_assert!((d_grid - d_local).abs() < 1e-6);
        let c = [[sx * sx, rho * sx * sy], [rho * sx * sy, sy * sy]];
        let r = g.rotate_covariance(c);
        let (tr, det) = (|m: [[f64; 2]; 2]| m[0][0] + m[1][1], |m: [[f64; 2]; 2]| m[0][0] * m[1][1] - m[0][1] * m[1][0]);
        prop_assert!((tr(c) - tr(r)).abs() < 1e-9 * tr(c));
        prop_assert!((det(c) - det(r)).abs() < 1e-9 * tr(c) * tr(c));
        prop_assert!((r[0][1] - r[1][0]).abs() < 1e-12);
    }
}
