//! A synthetic outdoor scenario whose truth we know: a textured building, a perspective
//! renderer through the SPEC §1 camera model (distortion included), a walking user's
//! trajectory, the MTi and GPS as their real byte streams, and the failure events of
//! thesis §5.4.3. Deterministic for a seed.
//!
//! Frames: W world (X along the main façade, Y into the building, Z up, metres), C camera
//! (x right, y down, z forward), I IMU, G IMU global (magnetic north, west, up);
//! R_CW = R_CI R_IG R_GW.
//!
//! ```no_run
//! use relais_sim::{generate, Scenario};
//! let scenario = Scenario::default_with(7, 20.0)?;
//! let mut world = generate(&scenario, std::path::Path::new("/tmp/scenario"))?;
//! let mut frame = vec![0u8; 768 * 576];
//! world.render(12, &mut frame);
//! # Ok::<(), relais_sim::SimError>(())
//! ```

mod config;
mod events;
mod render;
mod rng;
mod scenario;
mod scene;
mod sensors;
mod texture;
mod trajectory;

pub use config::scenario_from_config;
pub use events::{effects_at, Event, EventKind};
pub use render::{Effects, Occluder, Renderer};
pub use rng::{GaussMarkov, Rng};
pub use scenario::{
    generate, lambert_to_world, pose_csv_cells, truth_csv, Calibration, CameraSpec, Estimable,
    InitScript, Model, ReferencePoint, Scenario, ScenarioBytes, ScenarioFiles, SimError, World,
    DETECTED_MARGIN_M, DETECTED_PER_FACADE, DETECTED_SPACING_PX, MAX_SIDE_PX,
};
pub use scene::{
    Building, Facade, FacadeSpec, Material, ModelPoint, Scene, TextureSpec, MAX_FACADES,
    MAX_WALL_AREA_M2,
};
pub use sensors::{
    gps_stream, imu_stream, quat, Extrinsics, GpsConfig, GpsTrace, GyroBiasStep, ImuConfig,
    MagneticPatch, SimulatedFix, SimulatedImu, MAX_TRACE_SAMPLES,
};
pub use texture::{Texture, Window, Wrap};
pub use trajectory::{Trajectory, TrajectoryConfig};
