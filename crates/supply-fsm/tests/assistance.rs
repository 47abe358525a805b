//! The assistance error model: what it learns, what it predicts, how sure it says it is.

use relais_supply_fsm::{ErrorModel, ErrorPredictor, ErrorSettings, GP_FIT_EVERY};

/// A GPS error that drifts slowly along the walk (a Gauss–Markov-like sine), white fix
/// noise on top, and an orientation error that is a constant tilt; one sample a metre.
fn walk(n: usize) -> Vec<([f64; 5], [f64; 3], [f64; 3])> {
    let mut state = 0x2545_f491_4f6c_dd1du64;
    let mut noise = move || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    };
    (0..n)
        .map(|i| {
            let s = i as f64;
            let x = [s, 0.3 * s, 0.01, -0.02, 0.1 * s];
            let p = [
                1.2 + 0.6 * (s / 9.0).sin() + 0.2 * noise(),
                -0.8 + 0.4 * (s / 7.0).cos() + 0.2 * noise(),
                0.05 * noise(),
            ];
            (x, p, [0.01, -0.005, 0.02])
        })
        .collect()
}

#[test]
fn the_fitted_model_predicts_the_next_error_within_its_spread() {
    let data = walk(60);
    let mut model = ErrorPredictor::new(ErrorSettings::default()).unwrap();
    let mut inside = 0;
    let mut count = 0;
    for (k, (x, p, r)) in data.iter().enumerate() {
        if k >= 10 {
            let e = model.predict(x).unwrap();
            for a in 0..2 {
                count += 1;
                if (e.position[a] - p[a]).abs() <= 2.0 * e.position_std[a] {
                    inside += 1;
                }
            }
            assert!((e.rotation[2] - r[2]).abs() < 1e-3, "{e:?}");
        }
        model.push(*x, *p, *r);
    }
    // Fitted from the sixth-plus-fourth sample on, every GP_FIT_EVERY samples, both kernels.
    assert!(
        model.fits() >= 2 * (60 / GP_FIT_EVERY as u32 - 2),
        "{}",
        model.fits()
    );
    let (fitted, _) = model.kernels();
    assert_ne!(fitted, ErrorSettings::default().position_kernel);
    // About 95 % of errors within 2σ when the spread is honest.
    let share = inside as f64 / count as f64;
    assert!(share > 0.85, "{inside} of {count} within 2σ");
}

#[test]
fn the_fitted_spread_is_tighter_than_the_fixed_one_on_a_smooth_error() {
    let data = walk(60);
    let fixed_settings = {
        let mut s = ErrorSettings::default();
        s.fit = None;
        s
    };
    let mut fitted = ErrorPredictor::new(ErrorSettings::default()).unwrap();
    let mut fixed = ErrorPredictor::new(fixed_settings).unwrap();
    for (x, p, r) in &data {
        fitted.push(*x, *p, *r);
        fixed.push(*x, *p, *r);
    }
    let q = [60.0, 18.0, 0.01, -0.02, 6.0];
    let (a, b) = (fitted.predict(&q).unwrap(), fixed.predict(&q).unwrap());
    // The configured noise (σ 0.22 m) is above this walk's 0.06 m: the fit finds less.
    assert!(a.position_std[0] < b.position_std[0], "{a:?} vs {b:?}");
    assert_eq!(fixed.fits(), 0);
}

#[test]
fn the_window_mean_and_off_models() {
    let data = walk(12);
    let mut mean = {
        let mut s = ErrorSettings::default();
        s.model = ErrorModel::WindowMean;
        ErrorPredictor::new(s).unwrap()
    };
    let mut off = {
        let mut s = ErrorSettings::default();
        s.model = ErrorModel::Off;
        ErrorPredictor::new(s).unwrap()
    };
    assert!(mean.predict(&data[0].0).is_none(), "nothing learned yet");
    for (x, p, r) in &data {
        mean.push(*x, *p, *r);
        off.push(*x, *p, *r);
    }
    let last5: Vec<f64> = data[7..].iter().map(|(_, p, _)| p[0]).collect();
    let m = last5.iter().sum::<f64>() / 5.0;
    let e = mean.predict(&data[11].0).unwrap();
    assert!((e.position[0] - m).abs() < 1e-12, "{e:?} vs {m}");
    assert!(e.position_std[0] > 0.0);
    assert!(off.predict(&data[11].0).is_none());
}

#[test]
fn non_finite_samples_are_ignored_and_bad_kernels_refused() {
    let mut model = ErrorPredictor::new(ErrorSettings::default()).unwrap();
    model.push([f64::NAN, 0.0, 0.0, 0.0, 0.0], [1.0, 1.0, 0.0], [0.0; 3]);
    assert!(model.predict(&[0.0; 5]).is_none());
    let mut s = ErrorSettings::default();
    s.position_kernel.variance = -1.0;
    assert!(ErrorPredictor::new(s).is_none());
}
