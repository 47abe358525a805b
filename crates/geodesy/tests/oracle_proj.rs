//! Agreement with PROJ 9 on vectors made by `fixtures/geodesy/make_vectors.py` (pyproj).

use relais_geodesy::{Ecef, Ellipsoid, Geodetic, LambertProjection, LocalFrame, Projected};
use serde_json::Value;

fn vectors() -> Value {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../fixtures/geodesy/proj_vectors.json"
    );
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

fn rows(v: &Value, key: &str) -> Vec<[f64; 6]> {
    v[key]["rows"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| {
            let r = r.as_array().unwrap();
            core::array::from_fn(|i| r[i].as_f64().unwrap())
        })
        .collect()
}

fn check_lambert(projection: LambertProjection, key: &str) {
    let v = vectors();
    let rows = rows(&v, key);
    assert!(rows.len() >= 100, "too few vectors for {key}");
    let mut worst = 0.0f64;
    for [lat, lon, h, x, y, z] in rows {
        let (p, height) = projection
            .from_wgs84(&Geodetic::from_degrees(lat, lon, h).unwrap())
            .unwrap();
        worst = worst
            .max((p.x - x).abs())
            .max((p.y - y).abs())
            .max((height - z).abs());
        // And PROJ's map coordinates back to WGS84.
        let g = projection.to_wgs84(&Projected { x, y }, z).unwrap();
        let back_m = (g.latitude_deg() - lat).abs() * 111_000.0
            + (g.longitude_deg() - lon).abs() * 111_000.0
            + (g.height - h).abs();
        worst = worst.max(back_m);
    }
    assert!(
        worst < 1e-3,
        "{key}: worst disagreement with PROJ {worst} m"
    );
}

#[test]
fn lambert93_agrees_with_proj_below_a_millimetre() {
    check_lambert(LambertProjection::lambert93(), "lambert93");
}

#[test]
fn lambert2_etendu_agrees_with_proj_below_a_millimetre() {
    check_lambert(LambertProjection::lambert2_etendu(), "lambert2e");
}

#[test]
fn enu_agrees_with_proj_topocentric_below_a_micrometre() {
    let v = vectors();
    let o = v["enu"]["origin"].as_array().unwrap();
    let origin = Geodetic::from_degrees(
        o[0].as_f64().unwrap(),
        o[1].as_f64().unwrap(),
        o[2].as_f64().unwrap(),
    )
    .unwrap();
    let frame = LocalFrame::new(Ellipsoid::WGS84, origin).unwrap();
    for [lat, lon, h, e, n, u] in rows(&v, "enu") {
        let enu = frame
            .to_enu(&Geodetic::from_degrees(lat, lon, h).unwrap())
            .unwrap();
        let err = (enu.east - e)
            .abs()
            .max((enu.north - n).abs())
            .max((enu.up - u).abs());
        assert!(
            err < 1e-6,
            "ENU differs from PROJ by {err} m at ({lat}, {lon}, {h})"
        );
    }
}

#[test]
fn ecef_agrees_with_proj_cart() {
    let v = vectors();
    for [lat, lon, h, x, y, z] in rows(&v, "ecef") {
        let g = Geodetic::from_degrees(lat, lon, h).unwrap();
        let c = Ecef::from_geodetic(&Ellipsoid::WGS84, &g).unwrap();
        let err = (c.x - x).abs().max((c.y - y).abs()).max((c.z - z).abs());
        assert!(err < 1e-6, "ECEF differs from PROJ by {err} m");
        let back = Ecef { x, y, z }.to_geodetic(&Ellipsoid::WGS84).unwrap();
        assert!((back.latitude_deg() - lat).abs() < 1e-11);
        assert!((back.height - h).abs() < 1e-6);
    }
}
