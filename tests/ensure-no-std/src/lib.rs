//! Calls one entry point of every no_std crate so that each is linked into a `#![no_std]`
//! staticlib. No `extern crate alloc` anywhere: the alloc-free crates must not need it.
#![no_std]

use core::panic::PanicInfo;
use nalgebra::{Vector2, Vector3};

#[panic_handler]
fn panic(_info: &PanicInfo) -> ! {
    loop {}
}

/// Lambert-93 easting of a point, or NaN on error (the C caller checks).
#[no_mangle]
pub extern "C" fn relais_lambert93_x(lat_deg: f64, lon_deg: f64) -> f64 {
    relais_geodesy::Geodetic::from_degrees(lat_deg, lon_deg, 0.0)
        .and_then(|g| relais_geodesy::LambertProjection::lambert93().from_wgs84(&g))
        .map_or(f64::NAN, |(p, _)| p.x)
}

/// u pixel of a camera-frame point through the uEye preset.
#[no_mangle]
pub extern "C" fn relais_project_u(x: f64, y: f64, z: f64) -> f64 {
    let cam = relais_camera_model::Camera::ueye_ui_2220re();
    let u = cam
        .project(&Vector3::new(x, y, z))
        .map_or(f64::NAN, |p| p.x);
    let back = cam
        .undistort(&Vector2::new(u, 100.0))
        .map_or(f64::NAN, |n| n.x);
    u + 0.0 * back
}

/// Calibrates from 8 points passed as 24 + 16 doubles.
#[no_mangle]
pub extern "C" fn relais_calibrate_fx(world: &[f64; 24], pixels: &[f64; 16]) -> f64 {
    let w: [Vector3<f64>; 8] =
        core::array::from_fn(|i| Vector3::new(world[3 * i], world[3 * i + 1], world[3 * i + 2]));
    let p: [Vector2<f64>; 8] =
        core::array::from_fn(|i| Vector2::new(pixels[2 * i], pixels[2 * i + 1]));
    relais_camera_model::calibrate_dlt(&w, &p).map_or(f64::NAN, |c| c.decomposition.intrinsics.fx)
}

/// Number of inliers of a robust line fit over 32 points.
#[no_mangle]
pub extern "C" fn relais_line_inliers(points: &[[f64; 2]; 32], seed: u64) -> usize {
    let mut mask = [false; 32];
    let estimator = relais_ransac::LineEstimator::new(points);
    let config = relais_ransac::Config::new(0.1);
    let mut rng = relais_ransac::SplitMix64::new(seed);
    match relais_ransac::ransac(&estimator, &config, &mut rng, &mut mask) {
        Ok(Some(e)) => e.inlier_count,
        _ => 0,
    }
}

/// Camera-centre height of an OI pose from 6 correspondences (NaN on error).
#[no_mangle]
pub extern "C" fn relais_oi_centre_z(world: &[f64; 18], image: &[f64; 12]) -> f64 {
    let w: [Vector3<f64>; 6] =
        core::array::from_fn(|i| Vector3::new(world[3 * i], world[3 * i + 1], world[3 * i + 2]));
    let x: [Vector2<f64>; 6] =
        core::array::from_fn(|i| Vector2::new(image[2 * i], image[2 * i + 1]));
    let config = relais_pose_oi::OiConfig::default();
    relais_pose_oi::solve_oi(&w, &x, relais_pose_oi::Init::Auto, &config)
        .map_or(f64::NAN, |s| s.pose.camera_centre().z)
}

/// Number of SURF keypoints (at most 32) in a 64 × 64 image, with a caller-sized buffer.
#[no_mangle]
pub extern "C" fn relais_surf_count(
    pixels: &[u8; 4096],
    table: &mut [u32; 4225],
    buffer: &mut [f32; 16384],
) -> usize {
    let Ok(view) = relais_features::ImageView::new(pixels, 64, 64, 64) else {
        return 0;
    };
    let Ok(ii) = relais_features::IntegralImage::compute(&view, table) else {
        return 0;
    };
    let config = relais_features::surf::SurfConfig::default().with_octaves(2);
    relais_features::surf::detect::<32>(&ii, &config, buffer).map_or(0, |k| k.len())
}

/// x of one point tracked between two 32 × 32 images, pyramids in caller buffers (level 1
/// with its border and two rows: 3512 elements; level 0 is the image).
#[no_mangle]
pub extern "C" fn relais_klt_x(
    a: &[u8; 1024],
    b: &[u8; 1024],
    buf_a: &mut [f32; 4096],
    buf_b: &mut [f32; 4096],
) -> f32 {
    let (Ok(va), Ok(vb)) = (
        relais_features::ImageView::new(a, 32, 32, 32),
        relais_features::ImageView::new(b, 32, 32, 32),
    ) else {
        return f32::NAN;
    };
    let (Ok(pa), Ok(pb)) = (
        relais_klt::Pyramid::build(&va, 2, buf_a),
        relais_klt::Pyramid::build(&vb, 2, buf_b),
    ) else {
        return f32::NAN;
    };
    let mut out = [relais_klt::Track::default(); 1];
    let config = relais_klt::KltConfig::default();
    match relais_klt::track(&pa, &pb, &[[16.0, 16.0]], None, &config, &mut out) {
        Ok(()) => out[0].x,
        Err(_) => f32::NAN,
    }
}

/// Predicted error at `x` from a five-sample window (the thesis's size), no allocation.
#[no_mangle]
pub extern "C" fn relais_gp_mean(xs: &[[f64; 2]; 5], ys: &[f64; 5], x: &[f64; 2]) -> f64 {
    use relais_gp_predict::{GaussianProcess, GpConfig, Kernel, KernelKind};
    let kernel = Kernel::new(KernelKind::Matern52, 1.0, [3.0, 3.0], 0.05);
    let Ok(mut gp) = GaussianProcess::<5, 2, 1>::new(GpConfig::new(kernel)) else {
        return f64::NAN;
    };
    for (xi, yi) in xs.iter().zip(ys) {
        if gp.push(*xi, [*yi]).is_err() {
            return f64::NAN;
        }
    }
    gp.predict(x).map_or(f64::NAN, |p| p.mean[0])
}

/// Hand-eye rotation angle (degrees) from four stations given as rotation vectors and
/// translations, no allocation.
#[no_mangle]
pub extern "C" fn relais_hand_eye_angle(gripper: &[[f64; 6]; 4], target: &[[f64; 6]; 4]) -> f64 {
    use nalgebra::Rotation3;
    use relais_handeye::{hand_eye, HandEyeMethod, Rigid};
    let rigid = |v: &[f64; 6]| Rigid {
        r: Rotation3::from_scaled_axis(Vector3::new(v[0], v[1], v[2])),
        t: Vector3::new(v[3], v[4], v[5]),
    };
    let g = [rigid(&gripper[0]), rigid(&gripper[1]), rigid(&gripper[2]), rigid(&gripper[3])];
    let t = [rigid(&target[0]), rigid(&target[1]), rigid(&target[2]), rigid(&target[3])];
    hand_eye(&g, &t, HandEyeMethod::Park).map_or(f64::NAN, |x| x.cam2gripper.r.angle())
}

/// Sentences framed from a byte buffer (a sensor hub's UART ring), no allocation.
#[no_mangle]
pub extern "C" fn relais_nmea_count(bytes: &[u8; 512]) -> u64 {
    let mut framer = relais_nmea::Framer::<160>::new();
    for &b in bytes.iter() {
        let _ = framer.push(b);
    }
    framer.stats().accepted
}

/// Xbus frames decoded from a UART buffer, no allocation.
#[no_mangle]
pub extern "C" fn relais_mti_frames(bytes: &[u8; 256]) -> u64 {
    let mut decoder = relais_mti::Decoder::new();
    let mut n = 0u64;
    decoder.feed(bytes, |f| {
        n += 1;
        if let Ok(relais_mti::Message::MtData2(payload)) = relais_mti::Message::decode(&f) {
            if let Ok(s) = relais_mti::ImuSample::from_mtdata2(payload) {
                n += u64::from(s.packet_counter.unwrap_or(0));
            }
        }
    });
    n
}

/// The MTData2 writer at Fp16.32 and a legacy decode.
#[no_mangle]
pub extern "C" fn relais_mti_write(q: &[f64; 4], out: &mut [u8; 64]) -> usize {
    use relais_mti::{CoordinateFrame, DataId, MtData2Writer, Precision, Quantity};
    let mut w = MtData2Writer::new(out);
    let id = DataId::new(Quantity::Quaternion, CoordinateFrame::Enu, Precision::Fp1632);
    let written = w.reals(id, q).map_or(0, |_| w.len());
    let legacy = relais_mti::LegacyConfig::default();
    written + legacy.decode(&out[..18]).map_or(0, |s| usize::from(s.packet_counter.unwrap_or(0)))
}

/// The supervisor through one vision frame and one assistance frame.
#[no_mangle]
pub extern "C" fn relais_supply_fsm(t: f64, points: usize) -> u32 {
    use nalgebra::{Rotation3, Vector2, Vector3};
    use relais_supply_fsm::{GpsFix, Supervisor, SupervisorConfig, VisionResult};
    let calib = relais_handeye::ImuCamera::identity();
    let Ok(mut s) = Supervisor::new(SupervisorConfig::default(), &calib) else {
        return 0;
    };
    s.imu(t, Rotation3::identity());
    s.gps(GpsFix { t, xy: Vector2::zeros(), covariance: None });
    let pose = relais_pose_oi::Pose::new(Rotation3::identity(), Vector3::new(0.0, 0.0, -1.6));
    let a = s.frame(t, Some(VisionResult { pose: Some(pose), points, reprojection_mse: 1.0 }));
    let b = s.frame(t + 0.1, None);
    u32::from(a.pose.is_some()) + u32::from(b.pose.is_some())
}

/// Segments of a unit square's `.cao` model seen from `eye` (its plane's normal is +z),
/// or −1 when it does not parse.
#[no_mangle]
pub extern "C" fn relais_cao_visible_segments(eye: &[f64; 3]) -> i32 {
    let model = "V1\n4\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n0\n0\n1\n4 0 1 2 3\n0\n0\n";
    let Ok(m) = relais_edges::CaoModel::<8, 8, 4, 16>::parse(model) else {
        return -1;
    };
    let Ok(w) = relais_edges::Wireframe::<16, 4, 32>::from_cao(&m) else {
        return -1;
    };
    w.segments.iter().filter(|s| w.visible(s, eye)).count() as i32
}
