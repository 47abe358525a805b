//! The serial front end against a simulated MTi on a pseudo-terminal pair: configuration
//! exchange, a device Error, streaming samples, a timeout, and an unplugged cable.
#![cfg(unix)]

use relais_mti::{
    mid, CoordinateFrame, DataId, Decoder, Device, DeviceError, ErrorCode, Message, MtData2Writer,
    OutputConfiguration, OutputEntry, Precision, Quantity, BID_MASTER,
};
use serialport::{SerialPort, TTYPort};
use std::io::{Read, Write};
use std::time::{Duration, Instant};

fn frame(msg: &Message<'_>) -> Vec<u8> {
    let mut buf = vec![0u8; 2100];
    let n = msg.encode(BID_MASTER, &mut buf).unwrap();
    buf.truncate(n);
    buf
}

fn sample_frame(counter: u16) -> Vec<u8> {
    let mut payload = [0u8; 64];
    let mut w = MtData2Writer::new(&mut payload);
    let id = |q| DataId::new(q, CoordinateFrame::Enu, Precision::Float32);
    w.unsigned(id(Quantity::PacketCounter), counter.into())
        .unwrap();
    w.unsigned(id(Quantity::SampleTimeFine), u64::from(counter) * 100)
        .unwrap();
    w.reals(id(Quantity::Quaternion), &[1.0, 0.0, 0.0, 0.0])
        .unwrap();
    let n = w.len();
    frame(&Message::MtData2(&payload[..n]))
}

/// The simulated device: answers the host's requests, streams `samples` frames after
/// GoToMeasurement, then hangs up.
fn device(mut port: TTYPort, samples: u16) {
    let mut decoder = Decoder::new();
    let mut buf = [0u8; 256];
    let mut streaming = false;
    // It starts in measurement mode, streaming.
    for c in 0..5 {
        port.write_all(&sample_frame(c)).unwrap();
    }
    loop {
        let n = match port.read(&mut buf) {
            Ok(n) => n,
            Err(e) if e.kind() == std::io::ErrorKind::TimedOut => 0,
            Err(_) => return,
        };
        let mut requests = Vec::new();
        decoder.feed(&buf[..n], |f| requests.push((f.mid, f.data.to_vec())));
        for (m, data) in requests {
            let reply = match m {
                mid::GO_TO_CONFIG => frame(&Message::GoToConfigAck),
                mid::REQ_DID => frame(&Message::DeviceId(0x0370_0123)),
                mid::REQ_OUTPUT_CONFIGURATION => frame(&Message::Other {
                    mid: mid::OUTPUT_CONFIGURATION,
                    data: &data,
                }),
                mid::GO_TO_MEASUREMENT => {
                    streaming = true;
                    frame(&Message::GoToMeasurementAck)
                }
                _ => frame(&Message::Error(ErrorCode(0x04))),
            };
            port.write_all(&reply).unwrap();
        }
        if streaming {
            for c in 0..samples {
                port.write_all(&sample_frame(c)).unwrap();
            }
            // The cable is pulled once the host has had time to read (closing a
            // pseudo-terminal discards what is unread).
            std::thread::sleep(Duration::from_millis(300));
            return;
        }
    }
}

#[test]
fn configure_stream_and_survive_an_unplugged_cable() {
    let (mut master, mut slave) = TTYPort::pair().unwrap();
    master.set_timeout(Duration::from_millis(20)).unwrap();
    slave.set_timeout(Duration::from_millis(20)).unwrap();
    let sim = std::thread::spawn(move || device(master, 50));
    let mut dev = Device::new(slave);
    let t = Duration::from_secs(2);
    dev.go_to_config(t).unwrap();
    assert_eq!(dev.device_id(t).unwrap(), 0x0370_0123);
    let mut outputs = OutputConfiguration::new();
    for q in [
        Quantity::PacketCounter,
        Quantity::SampleTimeFine,
        Quantity::Quaternion,
    ] {
        let id = DataId::new(q, CoordinateFrame::Enu, Precision::Float32);
        outputs.push(OutputEntry { id, rate_hz: 100 }).unwrap();
    }
    assert_eq!(dev.set_output_configuration(&outputs, t).unwrap(), outputs);
    match dev.request(&Message::Reset, mid::RESET_ACK, t) {
        Err(DeviceError::Device(code)) => assert_eq!(code, ErrorCode(0x04)),
        other => panic!("{other:?}"),
    }
    dev.go_to_measurement(t).unwrap();
    for c in 0..50 {
        let s = dev.next_sample(t).unwrap();
        assert_eq!(s.packet_counter, Some(c));
        assert_eq!(s.time_s(), Some(f64::from(c) / 100.0));
    }
    sim.join().unwrap();
    let start = Instant::now();
    match dev.next_sample(Duration::from_secs(5)) {
        Err(DeviceError::Disconnected) => {}
        other => panic!("{other:?}"),
    }
    assert!(
        start.elapsed() < Duration::from_secs(2),
        "{:?}",
        start.elapsed()
    );
}

#[test]
fn a_silent_device_times_out() {
    let (_master, mut slave) = TTYPort::pair().unwrap();
    slave.set_timeout(Duration::from_millis(10)).unwrap();
    let mut dev = Device::new(slave);
    let start = Instant::now();
    match dev.go_to_config(Duration::from_millis(300)) {
        Err(DeviceError::Timeout) => {}
        other => panic!("{other:?}"),
    }
    let took = start.elapsed();
    assert!(
        took >= Duration::from_millis(300) && took < Duration::from_secs(2),
        "{took:?}"
    );
}
