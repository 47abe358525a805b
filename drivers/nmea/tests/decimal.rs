//! `f32_decimal`: an f32 parsed from the receiver's digits gives back those digits' f64.

use proptest::prelude::*;
use relais_nmea::f32_decimal;

proptest! {
    #[test]
    fn receiver_digits_come_back(int in 0u32..100_000, frac in 0u32..1000, digits in 0usize..4) {
        let text = match digits {
            0 => format!("{int}"),
            d => format!("{int}.{:0width$}", frac % 10u32.pow(d as u32), width = d),
        };
        let x: f32 = text.parse().unwrap();
        let want: f64 = text.parse().unwrap();
        // Up to 7 significant digits an f32 keeps the decimal exactly recoverable.
        if text.replace('.', "").trim_start_matches('0').len() <= 7 {
            prop_assert_eq!(f32_decimal(x), want, "{}", text);
        }
    }
}

#[test]
fn examples_and_non_finite_values() {
    assert_eq!(f32_decimal(218.1), 218.1);
    assert_eq!(f32_decimal(0.9), 0.9);
    assert_eq!(f32_decimal(545.4), 545.4);
    assert_eq!(f32_decimal(-12.25), -12.25);
    assert!(f32_decimal(f32::NAN).is_nan());
    assert_eq!(f32_decimal(f32::INFINITY), f64::INFINITY);
}
