//! `relais calib handeye | imu-camera | gps-camera`: sensor calibrations on JSON input.

use clap::{Args, Subcommand, ValueEnum};
use nalgebra::{Matrix3, Rotation3, Vector2, Vector3};
use relais_handeye::{
    hand_eye, imu_camera_gravity, imu_camera_thesis, register_thesis, register_umeyama,
    register_umeyama_2d, HandEyeMethod, OrientationPair, Rigid,
};
use serde_json::{json, Value};
use std::process::ExitCode;

/// `relais calib` subcommands. Rotations are nested 3×3 arrays of rows, metres, degrees
/// where named.
#[derive(Debug, Subcommand)]
pub enum CalibCommand {
    /// AX = XB hand-eye with OpenCV's calibrateHandEye names: input `{"R_gripper2base":
    /// [R...], "t_gripper2base": [[3]...], "R_target2cam": [R...], "t_target2cam":
    /// [[3]...]}`; output `{"R_cam2gripper": R, "t_cam2gripper": [3], "residual_rot_deg",
    /// "residual_t_m"}`.
    Handeye(HandeyeArgs),
    /// IMU ↔ camera rotation (methods thesis, gravity, shah, li): input `{"R_CW": [R...],
    /// "R_IG": [R...], "t_CW": [[3]...], "t_IG": [[3]...]}` (the translations optional; li
    /// needs them); output `{"R_CI": R, "R_GW": R, "theta_GW_deg", "theta_spread_deg",
    /// "residual_deg"}`.
    ImuCamera(ImuCameraArgs),
    /// GPS ↔ camera registration: input {"p_gps": [[x, y(, z)]...], "p_cam": [[...]...]};
    /// output {"R": R (2×2 for 2-D input), "t": [...], "scale", "rms_m": [per axis]}.
    GpsCamera(GpsCameraArgs),
}

/// Hand-eye solver.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum HandeyeSolver {
    /// Park & Martin (equal to OpenCV's PARK).
    Park,
    /// Tsai & Lenz with OpenCV 5's pair filter (17.25° to 116.4°): equal to its TSAI.
    Tsai,
    /// Horaud & Dornaika (quaternion eigenvector; equal to OpenCV's HORAUD).
    Horaud,
    /// Andreff et al. (Kronecker null space).
    Andreff,
    /// Daniilidis (dual quaternions; equal to OpenCV's DANIILIDIS).
    Daniilidis,
    /// Gravity-style vector alignment (Horn / Davenport q-method) of the unit motion axes.
    Gravity,
}

/// Arguments of `relais calib handeye`.
#[derive(Debug, Args)]
pub struct HandeyeArgs {
    /// JSON input file, or "-".
    file: String,
    /// Solver.
    #[arg(long, value_enum, default_value_t = HandeyeSolver::Park)]
    method: HandeyeSolver,
    /// Refine the rotation to the geodesic least-squares optimum (Gauss–Newton on SO(3))
    /// after the closed form.
    #[arg(long)]
    refine: bool,
}

/// IMU/camera solver.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum ImuSolver {
    /// The thesis's linear least squares on the vertical, projected onto SO(3).
    Thesis,
    /// Optimal rotation for the same vertical directions (gravity alignment).
    Gravity,
    /// Shah's robot-world / hand-eye closed form (equal to OpenCV's SHAH); R_GW is then a
    /// general rotation, reported as it is.
    Shah,
    /// Li, Wang & Wu's simultaneous linear solution (equal to OpenCV's LI).
    Li,
}

/// Arguments of `relais calib imu-camera`.
#[derive(Debug, Args)]
pub struct ImuCameraArgs {
    /// JSON input file, or "-".
    file: String,
    /// Solver.
    #[arg(long, value_enum, default_value_t = ImuSolver::Thesis)]
    method: ImuSolver,
    /// Refine R_CI and θ_GW to the geodesic least-squares optimum (thesis and gravity).
    #[arg(long)]
    refine: bool,
}

/// GPS/camera solver.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum GpsSolver {
    /// Normalised difference vectors + Cayley (the thesis, eq. 4.28–4.34).
    Thesis,
    /// Least-squares optimum (Umeyama).
    Umeyama,
}

/// Arguments of `relais calib gps-camera`.
#[derive(Debug, Args)]
pub struct GpsCameraArgs {
    /// JSON input file, or "-".
    file: String,
    /// Solver.
    #[arg(long, value_enum, default_value_t = GpsSolver::Umeyama)]
    method: GpsSolver,
    /// Also estimate a scale (Umeyama only).
    #[arg(long)]
    scale: bool,
}

fn read(file: &str) -> Result<String, String> {
    if file == "-" {
        std::io::read_to_string(std::io::stdin()).map_err(|e| format!("standard input: {e}"))
    } else {
        std::fs::read_to_string(file).map_err(|e| format!("{file}: {e}"))
    }
}

fn parse(text: &str) -> Result<Value, String> {
    serde_json::from_str(text).map_err(|e| e.to_string())
}

fn numbers(v: &Value, what: &str) -> Result<Vec<f64>, String> {
    v.as_array()
        .ok_or_else(|| format!("{what} must be an array of numbers"))?
        .iter()
        .map(|x| {
            x.as_f64()
                .ok_or_else(|| format!("{what} holds a non-number"))
        })
        .collect()
}

fn rotation(v: &Value, what: &str) -> Result<Rotation3<f64>, String> {
    let rows = v
        .as_array()
        .filter(|r| r.len() == 3)
        .ok_or_else(|| format!("{what} must be 3 rows"))?;
    let mut m = Matrix3::zeros();
    for (i, row) in rows.iter().enumerate() {
        let r = numbers(row, what)?;
        if r.len() != 3 {
            return Err(format!("{what} row {i} must hold 3 numbers"));
        }
        for j in 0..3 {
            m[(i, j)] = r[j];
        }
    }
    Ok(Rotation3::from_matrix_unchecked(m))
}

fn list<T>(
    v: &Value,
    name: &str,
    f: impl Fn(&Value, &str) -> Result<T, String>,
) -> Result<Vec<T>, String> {
    v[name]
        .as_array()
        .ok_or_else(|| format!("\"{name}\" is missing or not an array"))?
        .iter()
        .enumerate()
        .map(|(i, x)| f(x, &format!("\"{name}\"[{i}]")))
        .collect()
}

fn vec3(v: &Value, what: &str) -> Result<Vector3<f64>, String> {
    let a = numbers(v, what)?;
    if a.len() != 3 {
        return Err(format!("{what} must hold 3 numbers"));
    }
    Ok(Vector3::new(a[0], a[1], a[2]))
}

fn rows3(m: &Matrix3<f64>) -> Value {
    json!((0..3)
        .map(|i| (0..3).map(|j| m[(i, j)]).collect::<Vec<_>>())
        .collect::<Vec<_>>())
}

/// `relais calib handeye` on the JSON text of its input.
///
/// # Errors
/// A message for malformed input or a calibration error.
pub fn handeye_json(text: &str, method: HandeyeSolver, refine: bool) -> Result<Value, String> {
    let v = parse(text)?;
    crate::files::known_keys(
        &v,
        &[
            "R_gripper2base",
            "t_gripper2base",
            "R_target2cam",
            "t_target2cam",
        ],
        "",
    )?;
    let rg = list(&v, "R_gripper2base", rotation)?;
    let tg = list(&v, "t_gripper2base", vec3)?;
    let rc = list(&v, "R_target2cam", rotation)?;
    let tc = list(&v, "t_target2cam", vec3)?;
    if rg.len() != tg.len() || rc.len() != tc.len() {
        return Err("each R list needs a t list of the same length".into());
    }
    let g: Vec<Rigid> = rg
        .into_iter()
        .zip(tg)
        .map(|(r, t)| Rigid { r, t })
        .collect();
    let c: Vec<Rigid> = rc
        .into_iter()
        .zip(tc)
        .map(|(r, t)| Rigid { r, t })
        .collect();
    let method = match method {
        HandeyeSolver::Park => HandEyeMethod::Park,
        HandeyeSolver::Tsai => HandEyeMethod::Tsai {
            pair_range_deg: relais_handeye::TSAI_OPENCV_RANGE_DEG,
        },
        HandeyeSolver::Horaud => HandEyeMethod::Horaud,
        HandeyeSolver::Andreff => HandEyeMethod::Andreff,
        HandeyeSolver::Daniilidis => HandEyeMethod::Daniilidis,
        HandeyeSolver::Gravity => HandEyeMethod::AxisAlignment,
    };
    let mut x = hand_eye(&g, &c, method).map_err(|e| e.to_string())?;
    if refine {
        x = relais_handeye::refine_hand_eye(&g, &c, &x, 20).map_err(|e| e.to_string())?;
    }
    Ok(json!({
        "R_cam2gripper": rows3(x.cam2gripper.r.matrix()),
        "t_cam2gripper": x.cam2gripper.t.as_slice(),
        "residual_rot_deg": x.residual_rot_deg,
        "residual_t_m": x.residual_t_m,
    }))
}

/// `relais calib imu-camera` on the JSON text of its input.
///
/// # Errors
/// A message for malformed input or a calibration error.
pub fn imu_camera_json(text: &str, method: ImuSolver, refine: bool) -> Result<Value, String> {
    let v = parse(text)?;
    crate::files::known_keys(&v, &["R_CW", "R_IG", "t_CW", "t_IG"], "")?;
    if refine && matches!(method, ImuSolver::Shah | ImuSolver::Li) {
        return Err(
            "--refine refines the thesis and gravity solutions (R_CI, R_GW from rotations); \
             Shah's and Li's robot-world solutions are given as solved: drop --refine or use \
             --method thesis|gravity"
                .into(),
        );
    }
    let cw = list(&v, "R_CW", rotation)?;
    let ig = list(&v, "R_IG", rotation)?;
    if cw.len() != ig.len() {
        return Err(format!(
            "{} R_CW and {} R_IG: one of each per observation",
            cw.len(),
            ig.len()
        ));
    }
    let pairs: Vec<OrientationPair> = cw
        .into_iter()
        .zip(ig)
        .map(|(r_cw, r_ig)| OrientationPair { r_cw, r_ig })
        .collect();
    if matches!(method, ImuSolver::Shah | ImuSolver::Li) {
        // Translations are optional (zero when absent); Li's method needs them.
        let optional = |name: &str| -> Result<Vec<Vector3<f64>>, String> {
            if v.get(name).is_some() {
                let t = list(&v, name, vec3)?;
                if t.len() != pairs.len() {
                    return Err(format!("\"{name}\" needs one entry per observation"));
                }
                Ok(t)
            } else {
                Ok(vec![Vector3::zeros(); pairs.len()])
            }
        };
        let (t_cw, t_ig) = (optional("t_CW")?, optional("t_IG")?);
        if method == ImuSolver::Li && t_cw.iter().chain(&t_ig).all(|t| t.norm() == 0.0) {
            return Err(
                "Li's method needs translations (\"t_CW\", \"t_IG\"): rotations alone fix no scale"
                    .into(),
            );
        }
        let a: Vec<Rigid> = pairs
            .iter()
            .zip(&t_cw)
            .map(|(p, t)| Rigid { r: p.r_cw, t: *t })
            .collect();
        let b: Vec<Rigid> = pairs
            .iter()
            .zip(&t_ig)
            .map(|(p, t)| Rigid { r: p.r_ig, t: *t })
            .collect();
        let rw = if method == ImuSolver::Shah {
            relais_handeye::robot_world_shah(&a, &b)
        } else {
            relais_handeye::robot_world_li(&a, &b)
        }
        .map_err(|e| e.to_string())?;
        let r_gw = rw.x.r.inverse();
        let m = r_gw.matrix();
        return Ok(json!({
            "R_CI": rows3(rw.z.r.matrix()),
            "R_GW": rows3(m),
            "theta_GW_deg": (m[(1, 0)] - m[(0, 1)]).atan2(m[(0, 0)] + m[(1, 1)]).to_degrees(),
            "residual_deg": rw.residual_rot_deg,
        }));
    }
    let mut c = match method {
        ImuSolver::Thesis => imu_camera_thesis(&pairs),
        ImuSolver::Gravity | ImuSolver::Shah | ImuSolver::Li => imu_camera_gravity(&pairs),
    }
    .map_err(|e| e.to_string())?;
    if refine {
        c = relais_handeye::refine_imu_camera(&pairs, &c, 20).map_err(|e| e.to_string())?;
    }
    Ok(json!({
        "R_CI": rows3(c.r_ci.matrix()),
        "R_GW": rows3(c.r_gw.matrix()),
        "theta_GW_deg": c.theta_gw_deg,
        "theta_spread_deg": c.theta_spread_deg,
        "residual_deg": c.residual_deg,
    }))
}

/// `relais calib gps-camera` on the JSON text of its input.
///
/// # Errors
/// A message for malformed input or a registration error.
pub fn gps_camera_json(text: &str, method: GpsSolver, scale: bool) -> Result<Value, String> {
    let v = parse(text)?;
    crate::files::known_keys(&v, &["p_gps", "p_cam"], "")?;
    let gps = list(&v, "p_gps", numbers)?;
    let cam = list(&v, "p_cam", numbers)?;
    let dim = gps.first().map_or(0, Vec::len);
    if !(dim == 2 || dim == 3) || gps.iter().chain(&cam).any(|p| p.len() != dim) {
        return Err("every point needs the same 2 or 3 coordinates".into());
    }
    if scale && method == GpsSolver::Thesis {
        return Err("--scale needs --method umeyama (the thesis's method has no scale)".into());
    }
    if dim == 2 && method == GpsSolver::Umeyama {
        let g: Vec<Vector2<f64>> = gps.iter().map(|p| Vector2::new(p[0], p[1])).collect();
        let c: Vec<Vector2<f64>> = cam.iter().map(|p| Vector2::new(p[0], p[1])).collect();
        let r = register_umeyama_2d(&g, &c, scale).map_err(|e| e.to_string())?;
        return Ok(json!({
            "R": [[r.r[(0, 0)], r.r[(0, 1)]], [r.r[(1, 0)], r.r[(1, 1)]]],
            "t": r.t.as_slice(), "scale": r.scale, "rms_m": r.rms.as_slice(),
        }));
    }
    let lift = |p: &Vec<f64>| Vector3::new(p[0], p[1], if dim == 3 { p[2] } else { 0.0 });
    let g: Vec<Vector3<f64>> = gps.iter().map(lift).collect();
    let c: Vec<Vector3<f64>> = cam.iter().map(lift).collect();
    let r = match method {
        GpsSolver::Thesis => register_thesis(&g, &c),
        GpsSolver::Umeyama => register_umeyama(&g, &c, scale),
    }
    .map_err(|e| e.to_string())?;
    if dim == 2 {
        return Ok(json!({
            "R": [[r.r[(0, 0)], r.r[(0, 1)]], [r.r[(1, 0)], r.r[(1, 1)]]],
            "t": [r.t.x, r.t.y], "scale": r.scale, "rms_m": [r.rms.x, r.rms.y],
        }));
    }
    Ok(json!({"R": rows3(&r.r), "t": r.t.as_slice(), "scale": r.scale, "rms_m": r.rms.as_slice()}))
}

/// Runs `relais calib`.
pub fn run(command: &CalibCommand) -> ExitCode {
    let (name, result) = match command {
        CalibCommand::Handeye(a) => (
            "handeye",
            read(&a.file).and_then(|t| handeye_json(&t, a.method, a.refine)),
        ),
        CalibCommand::ImuCamera(a) => (
            "imu-camera",
            read(&a.file).and_then(|t| imu_camera_json(&t, a.method, a.refine)),
        ),
        CalibCommand::GpsCamera(a) => (
            "gps-camera",
            read(&a.file).and_then(|t| gps_camera_json(&t, a.method, a.scale)),
        ),
    };
    match result {
        Ok(v) => crate::print_result(&format!("relais calib {name}"), v),
        Err(e) => {
            eprintln!("relais calib {name}: {e}");
            ExitCode::FAILURE
        }
    }
}
