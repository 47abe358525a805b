//! Arbitrary bytes as each file of a scenario directory (scenario.json, model.json,
//! truth.csv, gps_truth.csv): a typed error or a scenario, never a panic.
#![no_main]

use libfuzzer_sys::fuzz_target;
use relais_sim::{ScenarioBytes, ScenarioFiles};
use std::sync::OnceLock;

fuzz_target!(|data: &[u8]| {
    let Some((&which, rest)) = data.split_first() else {
        return;
    };
    static VALID: OnceLock<(Vec<u8>, Vec<u8>)> = OnceLock::new();
    let (scenario, model) = VALID.get_or_init(|| {
        let files = relais::replay::default_scenario().expect("the embedded scenario parses");
        (
            serde_json::to_vec(&files.scenario).unwrap_or_default(),
            serde_json::to_vec(&files.model).unwrap_or_default(),
        )
    });
    let mut parts = [
        scenario.as_slice(),
        model.as_slice(),
        b"frame,t,x,y,z,qw,qx,qy,qz\n0,0,1,2,3,1,0,0,0\n".as_slice(),
        b"t,x,y,z,reported_x,reported_y,reported_z,sigma_m\n".as_slice(),
    ];
    parts[usize::from(which) % 4] = rest;
    let _ = ScenarioFiles::parse(&ScenarioBytes {
        scenario: parts[0],
        model: parts[1],
        truth: parts[2],
        gps_truth: parts[3],
        imu: &[],
        gps: &[],
    });
});
