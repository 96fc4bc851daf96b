//! Physics of a tracked vehicle skid-steering on hard ground with slip (Zou, Angeles, Hassani 2018,
//! sections 2.1-2.3, with the corrections of docs/model.md): parameters, terramechanics, friction,
//! Newton-Euler dynamics, a stiff error-controlled integrator, and the plant that ties them together.
//! Knows nothing of FMI or C. SI units throughout.

// `!(x > 0.0)` is used on purpose: it is also true for NaN.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod dynamics;
pub mod friction;
pub mod integrator;
pub mod params;
pub mod planar;
pub mod plant;
pub mod sensors;
pub mod terramechanics;

pub use dynamics::{Drive, Forces};
pub use integrator::{StepStats, Tolerances};
pub use params::{PlantParams, Regularisation, TerrainParams, VehicleParams};
pub use planar::{perp, rotate, PlanarState, Pose, Twist};
pub use plant::{state_rate, LastStep, Plant, PlantError, PlantOutputs, PlantState};
pub use sensors::{step_mean_noise_std, GpsHold, SensorMounting, SensorParams, StepMeans, ACC_SAMPLE_PERIOD};
