//! The attitude-only decoder against the full sample decoder.

use proptest::prelude::*;
use relais_mti::{
    Attitude, CoordinateFrame, DataId, ImuSample, MtData2Writer, Precision, Quantity,
};

/// One packet: (quantity index, frame index, precision index, values).
type Spec = (usize, usize, usize, [f64; 9], u64);

const QUANTITIES: [Quantity; 9] = [
    Quantity::SampleTimeFine,
    Quantity::SampleTime64,
    Quantity::PacketCounter,
    Quantity::Quaternion,
    Quantity::RotationMatrix,
    Quantity::EulerAngles,
    Quantity::Acceleration,
    Quantity::RateOfTurn,
    Quantity::Temperature,
];
const FRAMES: [CoordinateFrame; 3] = [
    CoordinateFrame::Enu,
    CoordinateFrame::Ned,
    CoordinateFrame::Nwu,
];
const PRECISIONS: [Precision; 4] = [
    Precision::Float32,
    Precision::Fp1220,
    Precision::Fp1632,
    Precision::Float64,
];

/// A payload of the packets `specs` (a quaternion normalised half the time, so both a
/// rotation and a refused one occur).
fn payload(specs: &[Spec]) -> Vec<u8> {
    let mut buf = vec![0u8; 1024];
    let mut w = MtData2Writer::new(&mut buf);
    for &(q, f, p, v, n) in specs {
        let quantity = QUANTITIES[q];
        let id = DataId::new(quantity, FRAMES[f], PRECISIONS[p]);
        let _ = match quantity {
            Quantity::SampleTimeFine | Quantity::SampleTime64 | Quantity::PacketCounter => {
                w.unsigned(id, n)
            }
            Quantity::Quaternion => {
                let norm = (v[..4].iter().map(|x| x * x).sum::<f64>()).sqrt().max(1e-9);
                let k = if n % 2 == 0 { 1.0 / norm } else { 1.0 };
                w.reals(id, &[v[0] * k, v[1] * k, v[2] * k, v[3] * k])
            }
            Quantity::RotationMatrix => {
                let r = nalgebra::Rotation3::from_euler_angles(v[0], v[1], v[2]);
                let m = r.matrix();
                let cells: Vec<f64> = (0..9).map(|i| m[(i % 3, i / 3)]).collect();
                w.reals(id, &cells)
            }
            Quantity::Temperature => w.reals(id, &v[..1]),
            _ => w.reals(id, &v[..3]),
        };
    }
    let n = w.len();
    buf.truncate(n);
    buf
}

proptest! {
    #[test]
    fn attitude_is_the_full_samples_time_and_orientation(
        specs in proptest::collection::vec(
            (0usize..9, 0usize..3, 0usize..4, proptest::array::uniform9(-1.5f64..1.5), 0u64..u64::from(u32::MAX)),
            0..8,
        ),
        cut in 0usize..4,
    ) {
        let mut bytes = payload(&specs);
        // Sometimes a truncated payload.
        let keep = bytes.len().saturating_sub(cut * 3);
        bytes.truncate(keep);
        match ImuSample::from_mtdata2(&bytes) {
            Ok(s) => {
                let a = Attitude::from_mtdata2(&bytes).unwrap();
                prop_assert_eq!(a.time_s, s.time_s());
                prop_assert_eq!(a.orientation, s.orientation);
            }
            Err(_) => {
                // Refused by the full decoder: the attitude decoder may accept (it does
                // not look inside the other packets), but never panics.
                let _ = Attitude::from_mtdata2(&bytes);
            }
        }
    }
}
