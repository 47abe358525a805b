//! Property tests: round trips and invariants over the whole valid domain.

use proptest::prelude::*;
use relais_geodesy::{Ecef, Ellipsoid, Error, Geodetic, LambertProjection, LocalFrame};

fn lambert_round_trip(projection: LambertProjection, lat: f64, lon: f64, h: f64, tol_deg: f64) {
    let g = Geodetic::from_degrees(lat, lon, h).unwrap();
    let (p, height) = projection.from_wgs84(&g).unwrap();
    let back = projection.to_wgs84(&p, height).unwrap();
    assert!(
        (back.latitude_deg() - lat).abs() < tol_deg,
        "lat {lat} -> {}",
        back.latitude_deg()
    );
    assert!(
        (back.longitude_deg() - lon).abs() < tol_deg,
        "lon {lon} -> {}",
        back.longitude_deg()
    );
    assert!((back.height - h).abs() < 1e-6);
}

proptest! {
    #[test]
    fn lambert93_round_trip(lat in 41.15f64..51.56, lon in -9.86f64..10.38, h in -100.0f64..5000.0) {
        lambert_round_trip(LambertProjection::lambert93(), lat, lon, h, 1e-10);
    }

    #[test]
    fn lambert2e_round_trip(lat in 42.33f64..51.14, lon in -4.87f64..8.23, h in -100.0f64..5000.0) {
        lambert_round_trip(LambertProjection::lambert2_etendu(), lat, lon, h, 1e-8);
    }

    #[test]
    fn ecef_round_trip(lat in -90.0f64..=90.0, lon in -180.0f64..180.0, h in -10_000.0f64..1.0e6) {
        let g = Geodetic::from_degrees(lat, lon, h).unwrap();
        let c = Ecef::from_geodetic(&Ellipsoid::WGS84, &g).unwrap();
        let back = c.to_geodetic(&Ellipsoid::WGS84).unwrap();
        prop_assert!((back.latitude - g.latitude).abs() < 1e-12);
        // Longitude is undefined at the poles.
        if lat.abs() < 89.9999 {
            prop_assert!((libm::remainder(back.longitude - g.longitude, 2.0 * core::f64::consts::PI)).abs() < 1e-12);
        }
        prop_assert!((back.height - h).abs() < 1e-6);
    }

    #[test]
    fn enu_round_trip_and_distance(
        olat in -80.0f64..80.0, olon in -180.0f64..180.0,
        dlat in -3.0f64..3.0, dlon in -3.0f64..3.0, h in -100.0f64..3000.0,
    ) {
        let origin = Geodetic::from_degrees(olat, olon, 50.0).unwrap();
        let frame = LocalFrame::new(Ellipsoid::WGS84, origin).unwrap();
        let p = Geodetic::from_degrees((olat + dlat).clamp(-89.0, 89.0), olon + dlon, h).unwrap();
        let enu = frame.to_enu(&p).unwrap();
        // The ENU rotation preserves distances to the origin.
        let a = Ecef::from_geodetic(&Ellipsoid::WGS84, &origin).unwrap();
        let b = Ecef::from_geodetic(&Ellipsoid::WGS84, &p).unwrap();
        let d_ecef = ((a.x - b.x).powi(2) + (a.y - b.y).powi(2) + (a.z - b.z).powi(2)).sqrt();
        let d_enu = (enu.east.powi(2) + enu.north.powi(2) + enu.up.powi(2)).sqrt();
        prop_assert!((d_ecef - d_enu).abs() < 1e-7);
        let back = frame.to_geodetic(&enu).unwrap();
        prop_assert!((back.latitude - p.latitude).abs() < 1e-12);
        prop_assert!((back.height - p.height).abs() < 1e-6);
    }

    #[test]
    fn outside_area_is_an_error_never_nan(lat in -90.0f64..=90.0, lon in -180.0f64..180.0) {
        for projection in [LambertProjection::lambert93(), LambertProjection::lambert2_etendu()] {
            let g = Geodetic::from_degrees(lat, lon, 0.0).unwrap();
            match projection.from_wgs84(&g) {
                Ok((p, h)) => {
                    prop_assert!(projection.area.contains(&g));
                    prop_assert!(p.x.is_finite() && p.y.is_finite() && h.is_finite());
                }
                Err(e) => {
                    let outside = matches!(e, Error::OutsideArea { .. });
                    prop_assert!(outside, "unexpected error {e:?}");
                }
            }
        }
    }
}

#[test]
fn invalid_inputs_are_typed_errors() {
    assert_eq!(
        Geodetic::from_degrees(f64::NAN, 0.0, 0.0),
        Err(Error::NonFinite)
    );
    assert!(matches!(
        Geodetic::from_degrees(91.0, 0.0, 0.0),
        Err(Error::LatitudeOutOfRange { .. })
    ));
    assert_eq!(
        Ecef {
            x: 0.1,
            y: 0.0,
            z: 0.0
        }
        .to_geodetic(&Ellipsoid::WGS84),
        Err(Error::NearEarthCentre)
    );
    let far = relais_geodesy::Projected { x: 1e12, y: -1e12 };
    assert!(LambertProjection::lambert93().to_wgs84(&far, 0.0).is_err());
    assert!(Ellipsoid::new(-1.0, 0.0).is_err());
}
