//! Arbitrary floats into every geodesy entry point: no panic, and no NaN in an `Ok`.
#![no_main]

#[path = "floats.rs"]
mod floats;

use floats::{all_finite, floats};
use libfuzzer_sys::fuzz_target;
use relais_geodesy::{
    isometric_latitude, latitude_from_isometric, Ecef, Ellipsoid, Enu, Geodetic, LambertConic,
    LambertProjection, LocalFrame, Projected,
};

fuzz_target!(|data: &[u8]| {
    let v = floats::<12>(data);
    if let Ok(g) = Geodetic::from_degrees(v[0], v[1], v[2]) {
        for p in [
            LambertProjection::lambert93(),
            LambertProjection::lambert2_etendu(),
        ] {
            if let Ok((xy, h)) = p.from_wgs84(&g) {
                assert!(all_finite(&[xy.x, xy.y, h]));
            }
        }
        if let Ok(c) = Ecef::from_geodetic(&Ellipsoid::WGS84, &g) {
            assert!(all_finite(&[c.x, c.y, c.z]));
        }
        if let Ok(frame) = LocalFrame::new(Ellipsoid::WGS84, g) {
            if let Ok(e) = frame.to_geodetic(&Enu {
                east: v[3],
                north: v[4],
                up: v[5],
            }) {
                assert!(all_finite(&[e.latitude, e.longitude, e.height]));
            }
        }
    }
    for p in [
        LambertProjection::lambert93(),
        LambertProjection::lambert2_etendu(),
    ] {
        if let Ok(g) = p.to_wgs84(&Projected { x: v[3], y: v[4] }, v[5]) {
            assert!(all_finite(&[g.latitude, g.longitude, g.height]));
        }
    }
    if let Ok(g) = (Ecef {
        x: v[6],
        y: v[7],
        z: v[8],
    })
    .to_geodetic(&Ellipsoid::WGS84)
    {
        assert!(all_finite(&[g.latitude, g.longitude, g.height]));
    }
    let _ = isometric_latitude(v[9], v[10].abs().min(0.99));
    let _ = latitude_from_isometric(v[9], v[10], v[11]);
    if let Ok(e) = Ellipsoid::new(v[6], v[7]) {
        if let Ok(c) = LambertConic::secant(&e, v[8], v[9], v[10], v[11], v[0], v[1]) {
            if let Ok(xy) = c.forward(v[2], v[3]) {
                assert!(all_finite(&[xy.x, xy.y]));
                let _ = c.inverse(&xy);
            }
        }
        let _ = LambertConic::tangent(&e, v[8], v[9], v[10], v[11], v[0]);
    }
});
