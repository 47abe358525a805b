//! Speed and course over ground: from a valid RMC or VTG only, in m/s and degrees true.

use relais_nmea::{decode, FixAssembler, GpsFix};

fn sentence(body: &str) -> String {
    let sum = body.bytes().fold(0u8, |a, b| a ^ b);
    format!("${body}*{sum:02X}")
}

/// The fixes of `lines`, one sentence each.
fn fixes(lines: &[String]) -> Vec<GpsFix> {
    let mut asm = FixAssembler::new();
    let mut out = Vec::new();
    for l in lines {
        let d = decode(l).unwrap();
        out.extend(asm.push(&d));
    }
    out.extend(asm.finish());
    out
}

#[test]
fn rmc_and_vtg_give_the_ground_velocity_and_a_void_rmc_none() {
    let gga = |t: &str| {
        sentence(&format!(
            "GPGGA,{t},4807.038,N,01131.000,E,1,08,0.9,545.4,M,46.9,M,,"
        ))
    };
    let lines = [
        gga("123519"),
        sentence("GPRMC,123519,A,4807.038,N,01131.000,E,2.700,84.4,230394,003.1,W,A"),
        gga("123520"),
        sentence("GPRMC,123520,V,4807.038,N,01131.000,E,2.700,84.4,230394,003.1,W,N"),
        gga("123521"),
        sentence("GPVTG,054.7,T,034.4,M,005.5,N,010.2,K,A"),
    ];
    let f = fixes(&lines);
    assert_eq!(f.len(), 3);
    assert!((f[0].speed_m_s.unwrap() - 2.7 * 1852.0 / 3600.0).abs() < 1e-9);
    assert_eq!(f[0].course_deg, Some(84.4));
    assert_eq!(
        (f[1].speed_m_s, f[1].course_deg),
        (None, None),
        "a void RMC has no velocity"
    );
    assert!(
        (f[2].speed_m_s.unwrap() - 5.5 * 1852.0 / 3600.0).abs() < 1e-9,
        "knots first"
    );
    assert_eq!(f[2].course_deg, Some(54.7));
}

#[test]
fn a_stationary_receiver_gives_a_speed_without_a_course() {
    let lines = [sentence(
        "GPRMC,123519,A,4807.038,N,01131.000,E,0.0,,230394,,,A",
    )];
    let f = fixes(&lines);
    assert_eq!(f[0].speed_m_s, Some(0.0));
    assert_eq!(f[0].course_deg, None);
}
