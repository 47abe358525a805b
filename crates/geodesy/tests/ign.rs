//! IGN's published test values ("jeux d'essai") of technical notes NT/G 71 and NT/G 80,
//! each checked at the precision IGN prints.

// IGN prints its test angles rounded; they are used as printed.
#![allow(clippy::approx_constant)]

use relais_geodesy::{
    isometric_latitude, latitude_from_isometric, Ecef, Ellipsoid, Geodetic, LambertConic, Projected,
};

fn close(got: f64, want: f64, tol: f64) {
    assert!(
        (got - want).abs() <= tol,
        "got {got:.12}, want {want:.12} (tolerance {tol:e})"
    );
}

#[test]
fn alg0001_isometric_latitude() {
    let e = 0.081_991_889_98;
    close(
        isometric_latitude(0.872_664_626, e).unwrap(),
        1.005_526_536_49,
        1e-11,
    );
    close(
        isometric_latitude(-0.3, e).unwrap(),
        -0.302_616_900_63,
        1e-11,
    );
    close(
        isometric_latitude(0.199_989_033_70, e).unwrap(),
        0.200_000_000_009,
        1e-11,
    );
}

#[test]
fn alg0002_latitude_from_isometric() {
    let e = 0.081_991_889_98;
    close(
        latitude_from_isometric(1.005_526_536_48, e, 1e-11).unwrap(),
        0.872_664_626_00,
        1e-11,
    );
    close(
        latitude_from_isometric(-0.302_616_900_60, e, 1e-11).unwrap(),
        -0.299_999_999_97,
        1e-11,
    );
    close(
        latitude_from_isometric(0.2, e, 1e-11).unwrap(),
        0.199_989_033_69,
        1e-11,
    );
}

fn lambert_i() -> LambertConic {
    LambertConic::from_constants(
        0.082_483_256_8,
        0.760_405_966,
        11_603_796.976_7,
        0.040_792_344_33,
        600_000.0,
        5_657_616.674,
    )
    .unwrap()
}

#[test]
fn alg0003_forward() {
    let p = lambert_i().forward(0.872_664_626, 0.145_512_099).unwrap();
    close(p.x, 1_029_705.081_8, 1e-4);
    close(p.y, 272_723.851_0, 1e-4);
}

#[test]
fn alg0004_inverse() {
    let (lat, lon) = lambert_i()
        .inverse(&Projected {
            x: 1_029_705.083,
            y: 272_723.849,
        })
        .unwrap();
    close(lon, 0.145_512_099_25, 1e-11);
    close(lat, 0.872_664_625_67, 1e-11);
}

#[test]
fn alg0009_geodetic_to_cartesian() {
    let clarke = Ellipsoid::from_eccentricity(6_378_249.2, 0.082_483_256_79).unwrap();
    let cases = [
        (
            0.017_453_292_48,
            0.020_362_174_57,
            100.0,
            [6_376_064.695_5, 111_294.623_0, 128_984.725_0],
        ),
        (
            0.002_908_882_12,
            0.0,
            10.0,
            [6_378_232.214_9, 18_553.578_0, 0.0],
        ),
        (
            0.005_817_764_23,
            -0.031_997_703_00,
            2000.0,
            [6_376_897.536_9, 37_099.705_0, -202_730.907_0],
        ),
    ];
    for (lon, lat, h, want) in cases {
        let c = Ecef::from_geodetic(&clarke, &Geodetic::new(lat, lon, h).unwrap()).unwrap();
        close(c.x, want[0], 1e-4);
        close(c.y, want[1], 1e-4);
        close(c.z, want[2], 1e-4);
    }
}

#[test]
fn alg0012_cartesian_to_geodetic() {
    let clarke = Ellipsoid::from_eccentricity(6_378_249.2, 0.082_483_256_79).unwrap();
    let cases = [
        (
            [6_376_064.695, 111_294.623, 128_984.725],
            0.017_453_292_48,
            0.020_362_174_57,
            99.999_5,
        ),
        (
            [6_378_232.215, 18_553.578, 0.0],
            0.002_908_882_12,
            0.0,
            10.000_1,
        ),
        (
            [6_376_897.537, 37_099.705, -202_730.907],
            0.005_817_764_23,
            -0.031_997_703_01,
            2_000.000_1,
        ),
    ];
    for (xyz, lon, lat, h) in cases {
        let g = Ecef {
            x: xyz[0],
            y: xyz[1],
            z: xyz[2],
        }
        .to_geodetic(&clarke)
        .unwrap();
        close(g.longitude, lon, 1e-11);
        close(g.latitude, lat, 1e-11);
        close(g.height, h, 1e-4);
    }
}

#[test]
fn alg0019_tangent_constants() {
    let intl = Ellipsoid::from_eccentricity(6_378_388.0, 0.081_991_890).unwrap();
    let p = LambertConic::tangent(&intl, 0.181_128_088, 0.977_384_381, 1.0, 0.0, 0.0).unwrap();
    close(p.n(), 0.829_037_572_5, 1e-10);
    close(p.c(), 11_464_828.219_2, 1e-4);
    close(p.lambda_c(), 0.181_128_088, 1e-11);
    close(p.pole().x, 0.0, 1e-4);
    close(p.pole().y, 4_312_250.971_8, 1e-4);

    let clarke = Ellipsoid::from_eccentricity(6_378_249.2, 0.082_483_256_8).unwrap();
    let p = LambertConic::tangent(
        &clarke,
        0.040_792_344_33,
        0.863_937_98,
        0.999_877_34,
        600_000.0,
        200_000.0,
    )
    .unwrap();
    close(p.n(), 0.760_405_965_8, 1e-10);
    close(p.c(), 11_603_796.976_0, 1e-4);
    close(p.pole().x, 600_000.0, 1e-4);
    close(p.pole().y, 5_657_616.671_2, 1e-4);
}

#[test]
fn alg0021_prime_vertical_radius() {
    let intl = Ellipsoid::from_eccentricity(6_378_388.0, 0.081_991_890).unwrap();
    close(
        intl.prime_vertical_radius(0.977_384_381),
        6_393_174.975_5,
        1e-4,
    );
}

#[test]
fn alg0054_secant_constants() {
    let intl = Ellipsoid::from_eccentricity(6_378_388.0, 0.081_991_890).unwrap();
    let p =
        LambertConic::secant(&intl, 0.0, 0.0, -0.575_958_653, -0.785_398_163, 0.0, 0.0).unwrap();
    close(p.n(), -0.630_496_330, 1e-9);
    close(p.c(), -12_453_174.179_5, 1e-4);
    close(p.pole().y, -12_453_174.179_5, 1e-4);

    let p = LambertConic::secant(
        &intl,
        0.076_235_545_39,
        core::f64::consts::FRAC_PI_2,
        0.869_755_744,
        0.893_026_801,
        150_000.0,
        5_400_000.0,
    )
    .unwrap();
    close(p.n(), 0.771_642_186_7, 1e-10);
    close(p.c(), 11_565_915.829_4, 1e-4);
    close(p.lambda_c(), 0.076_235_545_39, 1e-11);
    close(p.pole().x, 150_000.0, 1e-4);
    close(p.pole().y, 5_400_000.0, 1e-4);
}
