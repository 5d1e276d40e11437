//! The ServoMotor plant — a DC motor position servo with saturation, an
//! input dead zone and Coulomb friction with stiction — and its FMI 2.0
//! Co-Simulation C API, on the shared `rsddpg-fmi2` machinery: one more
//! `rsddpg_fmi2::Model` implementation and one `export_fmi2!` line.
//!
//! Layers (dependencies point down), as in the quadrotor's `fmu/`:
//! - [`fmi2`]: the 34 exported `fmi2*` functions (one `export_fmi2!` line).
//! - [`instance`]: [`instance::Servo`], the plant as an FMI slave (sets,
//!   gets, the step, parameter checks at fmi2ExitInitializationMode, the
//!   FMU-state payload).
//! - [`model_description`]: `modelDescription.xml` from the table.
//! - [`package`]: the `.fmu` archive (`cargo xtask fmu`, through the
//!   `package-servo-motor` binary).
//! - [`variables`]: the one variable table and the GUID derived from it.
//! - [`model`]: the safe model (equations, stick/slip RK4, sensor noise).

pub mod fmi2;
pub mod instance;
pub mod model;
pub mod model_description;
pub mod package;
pub mod variables;

pub use model::{Model, ModelError, ParamError, Params};
