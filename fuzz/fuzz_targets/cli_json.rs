//! Arbitrary text into the JSON commands (`relais gp predict`, `relais calib handeye |
//! imu-camera | gps-camera`): a value or a message, never a panic, and no NaN in a value.
#![no_main]

#[path = "json.rs"]
mod json;

use json::no_nan;
use libfuzzer_sys::fuzz_target;
use relais::calib::{
    gps_camera_json, handeye_json, imu_camera_json, GpsSolver, HandeyeSolver, ImuSolver,
};
use relais::gp::predict_json;
use serde_json::Value;

fuzz_target!(|data: &[u8]| {
    let Some((&selector, rest)) = data.split_first() else {
        return;
    };
    let text = String::from_utf8_lossy(rest);
    let refine = selector & 0x80 != 0;
    let result = match selector % 8 {
        0 => predict_json(&text),
        1 => handeye_json(&text, HandeyeSolver::Park, refine),
        2 => handeye_json(&text, HandeyeSolver::Tsai, refine),
        3 => handeye_json(&text, HandeyeSolver::Daniilidis, refine),
        4 => imu_camera_json(&text, ImuSolver::Thesis, refine),
        5 => imu_camera_json(&text, ImuSolver::Shah, refine),
        6 => gps_camera_json(&text, GpsSolver::Thesis, false),
        _ => gps_camera_json(&text, GpsSolver::Umeyama, refine),
    };
    if let Ok(v) = result {
        assert!(no_nan(&v), "{v}");
    }
});
