//! The serial front end against a simulated MTi on a pseudo-terminal pair: configuration
//! exchange, a device Error, streaming samples, a timeout, and an unplugged cable.
#![cfg(unix)]

use relais_mti::{
    mid, CoordinateFrame, DataId, Device, DeviceError, ErrorCode, Message, OutputConfiguration,
    OutputEntry, Precision, Quantity,
};
use relais_test_support::fake_mti::{FakeMti, DEVICE_ID};
use serialport::{SerialPort, TTYPort};
use std::time::{Duration, Instant};

#[test]
fn configure_stream_and_survive_an_unplugged_cable() {
    let (mut master, mut slave) = TTYPort::pair().unwrap();
    master.set_timeout(Duration::from_millis(20)).unwrap();
    slave.set_timeout(Duration::from_millis(20)).unwrap();
    let fake = FakeMti {
        preamble: 5,
        on_measurement: Some(50),
        lifetime: Duration::from_secs(10),
    };
    let sim = std::thread::spawn(move || fake.serve(&mut master));
    let mut dev = Device::new(slave);
    let t = Duration::from_secs(2);
    dev.go_to_config(t).unwrap();
    assert_eq!(dev.device_id(t).unwrap(), DEVICE_ID);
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
