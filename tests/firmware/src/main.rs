//! A sensor-hub firmware image: MTi (Xbus) and GPS (NMEA) bytes arrive in receive
//! buffers (filled by DMA on real hardware); the codecs decode them, fixes go through
//! WGS84 → Lambert-93 → W, and the supervisor produces the assistance pose (GP-corrected,
//! R_GW refined by the vision poses the host sends back) for the application processor.
//! `#![no_std]`, no allocator, its own panic handler.
#![no_std]
#![no_main]

use core::sync::atomic::{AtomicU32, AtomicU8, Ordering::Relaxed};

use nalgebra::{Rotation3, Vector2, Vector3};
use relais_geodesy::{Geodetic, LambertProjection};
use relais_handeye::ImuCamera;
use relais_mti::{Attitude, Decoder, Message};
use relais_nmea::{decode, FixAssembler, Framed, Framer};
use relais_pose_oi::Pose;
use relais_supply_fsm::{GpsFix, Supervisor, SupervisorConfig, VisionResult};

const RX: usize = 256;

/// Receive buffers (the DMA targets), the host's vision pose, the published pose; exported
/// so the compiler cannot assume what they hold.
#[no_mangle]
static IMU_RX: [AtomicU8; RX] = [const { AtomicU8::new(0) }; RX];
#[no_mangle]
static GPS_RX: [AtomicU8; RX] = [const { AtomicU8::new(0) }; RX];
#[no_mangle]
static RX_LEN: [AtomicU32; 2] = [const { AtomicU32::new(0) }; 2];
#[no_mangle]
static VISION_POSE: [AtomicU32; 8] = [const { AtomicU32::new(0) }; 8];
#[no_mangle]
static POSE_OUT: [AtomicU32; 8] = [const { AtomicU32::new(0) }; 8];

fn read_rx(buf: &[AtomicU8; RX], len: &AtomicU32, out: &mut [u8; RX]) -> usize {
    let n = (len.swap(0, Relaxed) as usize).min(RX);
    for (o, b) in out.iter_mut().zip(buf.iter()).take(n) {
        *o = b.load(Relaxed);
    }
    n
}

fn vision_from_host() -> Option<VisionResult> {
    let f = |i: usize| f64::from(f32::from_bits(VISION_POSE[i].load(Relaxed)));
    let points = VISION_POSE[7].load(Relaxed) as usize;
    if points == 0 {
        return None;
    }
    let r = Rotation3::from_scaled_axis(Vector3::new(f(0), f(1), f(2)));
    let pose = Pose::new(r, Vector3::new(f(3), f(4), f(5)));
    Some(VisionResult { pose: Some(pose), points, reprojection_mse: f(6) })
}

fn publish(pose: &Pose, source: u32) {
    let r = pose.r_cw.scaled_axis();
    let v = [r.x, r.y, r.z, pose.t_cw.x, pose.t_cw.y, pose.t_cw.z];
    for (slot, x) in POSE_OUT.iter().zip(v) {
        slot.store((x as f32).to_bits(), Relaxed);
    }
    POSE_OUT[7].store(source, Relaxed);
}

fn run() -> ! {
    let calib = ImuCamera::identity();
    let Ok(mut supervisor) = Supervisor::new(SupervisorConfig::default(), &calib) else {
        halt()
    };
    let mut mti = Decoder::new();
    let mut framer = Framer::<160>::new();
    let mut epochs = FixAssembler::new();
    let lambert = LambertProjection::lambert93();
    let origin = Vector2::new(660_000.0, 6_850_000.0);
    let mut chunk = [0u8; RX];
    let mut t = 0.0f64;
    loop {
        let n = read_rx(&IMU_RX, &RX_LEN[0], &mut chunk);
        let mut on_frame = |f: relais_mti::Frame<'_>| {
            if let Ok(Message::MtData2(payload)) = Message::decode(&f) {
                if let Ok(a) = Attitude::from_mtdata2(payload) {
                    if let (Some(o), Some(ts)) = (a.orientation, a.time_s) {
                        t = ts;
                        supervisor.imu(ts, o.r_ig.to_rotation_matrix());
                    }
                }
            }
        };
        if n == 0 {
            // Nothing received: a frame held back for the bytes after it is decided now.
            mti.idle(&mut on_frame);
        } else {
            mti.feed(&chunk[..n], &mut on_frame);
        }
        let n = read_rx(&GPS_RX, &RX_LEN[1], &mut chunk);
        for &b in &chunk[..n] {
            let Some(Framed::Sentence(line)) = framer.push(b) else {
                continue;
            };
            let Some(fix) = decode(line).ok().and_then(|d| epochs.push(&d)) else {
                continue;
            };
            let (Some(lat), Some(lon)) = (fix.lat, fix.lon) else {
                continue;
            };
            let Ok(g) = Geodetic::from_degrees(lat, lon, 0.0) else {
                continue;
            };
            if let Ok((p, _)) = lambert.from_wgs84(&g) {
                supervisor.gps(GpsFix {
                    t,
                    xy: Vector2::new(p.x, p.y) - origin,
                    covariance: fix.covariance_ne.map(|c| nalgebra::Matrix2::new(c[1][1], c[1][0], c[0][1], c[0][0])),
                });
            }
        }
        let out = supervisor.frame(t, vision_from_host());
        if let Some(p) = out.pose {
            publish(&p, out.source as u32);
        }
    }
}

fn halt() -> ! {
    loop {
        core::hint::spin_loop();
    }
}

#[panic_handler]
fn panic(_: &core::panic::PanicInfo<'_>) -> ! {
    halt()
}

/// The reset handler (bare metal) / entry point (host link check).
#[no_mangle]
pub extern "C" fn reset() -> ! {
    run()
}

/// The host's entry symbol.
#[no_mangle]
pub extern "C" fn _start() -> ! {
    run()
}

/// The reset vector, after the initial stack pointer.
#[link_section = ".vector_table.reset"]
#[no_mangle]
pub static RESET_VECTOR: extern "C" fn() -> ! = reset;
