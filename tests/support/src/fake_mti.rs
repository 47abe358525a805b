//! A simulated Xsens MTi for the serial front ends' tests: it speaks Xbus on any byte
//! port (in the tests, one end of a pseudo-terminal pair).

use relais_mti::{
    mid, CoordinateFrame, DataId, Decoder, ErrorCode, Message, MtData2Writer, Precision, Quantity,
    BID_MASTER,
};
use std::io::{ErrorKind, Read, Write};
use std::time::{Duration, Instant};

/// The device id the fake answers `ReqDID` with.
pub const DEVICE_ID: u32 = 0x0370_0123;

/// One encoded Xbus frame of `msg`.
pub fn frame(msg: &Message<'_>) -> Vec<u8> {
    let mut buf = vec![0u8; 2100];
    let n = msg.encode(BID_MASTER, &mut buf).unwrap_or(0);
    buf.truncate(n);
    buf
}

/// An MTData2 sample: packet counter `counter`, SampleTimeFine `counter` × 100 (10 kHz
/// ticks, so 100 Hz) and the identity quaternion.
pub fn sample_frame(counter: u16) -> Vec<u8> {
    let mut payload = [0u8; 64];
    let mut w = MtData2Writer::new(&mut payload);
    let id = |q| DataId::new(q, CoordinateFrame::Enu, Precision::Float32);
    let written = w
        .unsigned(id(Quantity::PacketCounter), counter.into())
        .and_then(|()| w.unsigned(id(Quantity::SampleTimeFine), u64::from(counter) * 100))
        .and_then(|()| w.reals(id(Quantity::Quaternion), &[1.0, 0.0, 0.0, 0.0]))
        .is_ok();
    let n = if written { w.len() } else { 0 };
    frame(&Message::MtData2(&payload[..n]))
}

/// How the fake behaves.
#[derive(Debug, Clone, Copy)]
pub struct FakeMti {
    /// Samples streamed as soon as it starts (a device powers up measuring).
    pub preamble: u16,
    /// After `GoToMeasurement`: stream this many samples, wait 300 ms (so the host
    /// reads them: closing a pseudo-terminal discards what is unread) and hang up.
    /// `None`: acknowledge and stay silent.
    pub on_measurement: Option<u16>,
    /// It stops serving (hangs up) after this long at the latest.
    pub lifetime: Duration,
}

impl FakeMti {
    /// Serves `port` until it hangs up: answers GoToConfig, ReqDID ([`DEVICE_ID`]),
    /// ReqOutputConfiguration (echoing the requested configuration) and GoToMeasurement,
    /// and anything else with Error 0x04 (invalid message). Reads that time out are
    /// waited through; a port error ends it.
    pub fn serve<P: Read + Write>(&self, port: &mut P) {
        let deadline = Instant::now() + self.lifetime;
        for c in 0..self.preamble {
            if port.write_all(&sample_frame(c)).is_err() {
                return;
            }
        }
        let mut decoder = Decoder::new();
        let mut buf = [0u8; 256];
        while Instant::now() < deadline {
            let n = match port.read(&mut buf) {
                Ok(n) => n,
                Err(e) if e.kind() == ErrorKind::TimedOut => 0,
                Err(_) => return,
            };
            let mut requests = Vec::new();
            decoder.feed(&buf[..n], |f| requests.push((f.mid, f.data.to_vec())));
            let mut measuring = false;
            for (m, data) in requests {
                let reply = match m {
                    mid::GO_TO_CONFIG => frame(&Message::GoToConfigAck),
                    mid::REQ_DID => frame(&Message::DeviceId(DEVICE_ID)),
                    mid::REQ_OUTPUT_CONFIGURATION => frame(&Message::Other {
                        mid: mid::OUTPUT_CONFIGURATION,
                        data: &data,
                    }),
                    mid::GO_TO_MEASUREMENT => {
                        measuring = true;
                        frame(&Message::GoToMeasurementAck)
                    }
                    _ => frame(&Message::Error(ErrorCode(0x04))),
                };
                if port.write_all(&reply).and_then(|()| port.flush()).is_err() {
                    return;
                }
            }
            if let (true, Some(samples)) = (measuring, self.on_measurement) {
                for c in 0..samples {
                    if port.write_all(&sample_frame(c)).is_err() {
                        return;
                    }
                }
                std::thread::sleep(Duration::from_millis(300));
                return;
            }
        }
    }
}
