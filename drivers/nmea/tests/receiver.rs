//! The std front end: a log read as a file, a receiver on a pseudo-terminal that goes
//! silent then away.
#![cfg(unix)]

use relais_nmea::{Receiver, ReceiverError};
use serialport::{SerialPort, TTYPort};
use std::io::Write;
use std::time::{Duration, Instant};

fn sentence(body: &str) -> String {
    let sum = body.bytes().fold(0u8, |a, b| a ^ b);
    format!("${body}*{sum:02X}\r\n")
}

fn epoch(t: &str) -> String {
    sentence(&format!(
        "GPGGA,{t},4807.038,N,01131.000,E,1,08,0.9,545.4,M,46.9,M,,"
    )) + &sentence(&format!("GPGST,{t},0.006,0.023,0.020,273.6,0.5,0.4,0.9"))
}

#[test]
fn a_file_yields_every_epoch_then_ends() {
    let text = epoch("123519") + "$GPGGA,cut\n" + &epoch("123520") + &epoch("123521");
    let mut rx = Receiver::new(text.as_bytes());
    let mut times = Vec::new();
    loop {
        match rx.next_fix(Duration::from_secs(1)) {
            Ok(f) => times.push(f.time_s.unwrap()),
            Err(ReceiverError::Ended) => break,
            Err(e) => panic!("{e}"),
        }
    }
    assert_eq!(times, [45319.0, 45320.0, 45321.0]);
    assert_eq!(rx.stats().accepted, 6);
}

#[test]
fn a_port_times_out_when_silent_and_ends_when_unplugged() {
    let (mut master, mut slave) = TTYPort::pair().unwrap();
    slave.set_timeout(Duration::from_millis(10)).unwrap();
    let mut rx = Receiver::new(slave);
    master
        .write_all((epoch("123519") + &epoch("123520")).as_bytes())
        .unwrap();
    let fix = rx.next_fix(Duration::from_secs(2)).unwrap();
    assert_eq!(fix.time_s, Some(45319.0));
    assert!(fix.covariance_ne.is_some());
    // The second epoch is complete only when the third begins: silence is a timeout.
    let start = Instant::now();
    assert!(matches!(
        rx.next_fix(Duration::from_millis(200)),
        Err(ReceiverError::Timeout)
    ));
    assert!(start.elapsed() < Duration::from_secs(1));
    drop(master);
    let start = Instant::now();
    // The held epoch comes out, then the end.
    assert_eq!(
        rx.next_fix(Duration::from_secs(5)).unwrap().time_s,
        Some(45320.0)
    );
    assert!(matches!(
        rx.next_fix(Duration::from_secs(5)),
        Err(ReceiverError::Ended)
    ));
    assert!(start.elapsed() < Duration::from_secs(2));
}

/// A port that never existed is an open error at once (not a silent wait until the
/// timeout); only a port that went away after opening is waited for.
#[test]
fn reconnecting_to_a_port_that_never_existed_says_so() {
    let mut rx = relais_nmea::Reconnecting::new(
        "/dev/relais-no-such-port",
        4800,
        Duration::from_millis(10),
        Duration::from_millis(50),
    );
    let start = Instant::now();
    assert!(matches!(
        rx.next_fix(Duration::from_millis(200)),
        Err(ReceiverError::Open(_))
    ));
    assert!(matches!(
        rx.next_sentence(Duration::from_millis(200)),
        Err(ReceiverError::Open(_))
    ));
    assert!(start.elapsed() < Duration::from_millis(150));
    assert_eq!(rx.reconnections(), 0);
}
